"""Where a simulation's time goes, by system and by kind of code, from a py-spy raw profile.

Run (py-spy from PyPI; --native shows the C++ frames):

    py-spy record --native -r 1000 --format raw -o /tmp/loop.txt -- \\
        python benchmarks/bench_kernel_loop.py --spin 30
    python benchmarks/pyspy_breakdown.py /tmp/loop.txt [--inside AdvanceTo]

Only samples whose stack contains ``--inside`` (default ``Simulator<double>::AdvanceTo``) are
counted.  Each is attributed to the innermost frame that belongs to a system's callback
(drake_vs/systems/*, the benchmark prototypes, the StopMonitor) or to "Drake framework" when no
Python callback is on the stack, and classified by its innermost frame: compiled kernel, NumPy,
pydrake binding layer (nanobind), Drake C++, Python interpreter/glue.
"""

from __future__ import annotations

import argparse
import re
from collections import Counter, defaultdict

#: (pattern on a frame, system name); the first that matches the innermost system frame wins.
SYSTEM_FRAMES = [
    (r"Judge\.", "Judge (publish)"),
    (r"StopMonitor|simulation\.py", "StopMonitor (Simulator monitor)"),
    (r"_calc_projection|point_camera\.py", "PointCamera"),
    (r"_update_twist|_compute_law|compute_law|ibvs_controller\.py", "IbvsController"),
    (r"_calc_pose_hold|_update_hold|free_camera\.py", "FreeCamera"),
    (r"arm_frame_poses\.py", "ArmFramePoses"),
    (r"resolved_rate_ik\.py", "ResolvedRateIK"),
    (r"visual_computed_torque\.py", "VisualComputedTorque"),
    (r"feature_extractor\.py", "FeatureExtractor"),
]


def kind_of(frame: str) -> str:
    if "_native" in frame:
        return "compiled kernel"
    if re.search(r"numpy|_multiarray|openblas|lapack|scipy", frame, re.I):
        return "NumPy/SciPy"
    if re.search(r"nanobind|pydrake/|\.so\)$", frame) and "libdrake.so" not in frame:
        return "pydrake bindings"
    if "libdrake.so" in frame:
        return "Drake C++"
    if re.search(r"\.py:\d+\)", frame):
        return "Python glue"
    return "interpreter/libc"


def breakdown(path: str, inside: str):
    by_system: dict[str, Counter] = defaultdict(Counter)
    total = 0
    for line in open(path):
        stack, _, count = line.rstrip("\n").rpartition(" ")
        if inside not in stack:
            continue
        n = int(count)
        frames = stack.split(";")
        frames = frames[next(i for i, f in enumerate(frames) if inside in f):]
        system = "Drake framework (events, loggers, caching)"
        for frame in reversed(frames):
            hit = next((name for pattern, name in SYSTEM_FRAMES if re.search(pattern, frame)), None)
            if hit:
                system = hit
                break
        by_system[system][kind_of(frames[-1])] += n
        total += n
    return by_system, total


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("profile")
    parser.add_argument("--inside", default="Simulator<double>::AdvanceTo")
    args = parser.parse_args()
    by_system, total = breakdown(args.profile, args.inside)
    kinds = ["compiled kernel", "NumPy/SciPy", "pydrake bindings", "Drake C++", "Python glue", "interpreter/libc"]
    print(f"{total} samples inside {args.inside}")
    print(f"{'system':44s} {'share':>6s}  " + "  ".join(f"{k[:12]:>12s}" for k in kinds))
    for system, counts in sorted(by_system.items(), key=lambda item: -sum(item[1].values())):
        n = sum(counts.values())
        print(f"{system:44s} {100 * n / total:5.1f}%  " + "  ".join(f"{100 * counts[k] / total:11.1f}%" for k in kinds))
    totals = Counter()
    for counts in by_system.values():
        totals.update(counts)
    print(f"{'all':44s} {100.0:5.1f}%  " + "  ".join(f"{100 * totals[k] / total:11.1f}%" for k in kinds))


if __name__ == "__main__":
    main()
