"""Issue 12's targets, this checkout against a baseline checkout, in one run.

Run:  python benchmarks/bench_hot_paths.py [--baseline DIR] [--repeat 3] [--json out.json]

Each figure is measured in a fresh subprocess (``python bench_hot_paths.py --worker NAME``)
with ``PYTHONPATH`` set to this checkout or to ``--baseline`` (a source tree of the code before
the change, e.g. ``git archive <commit> | tar -x -C DIR``, with the compiled extension copied
in), the two interleaved, best (smallest) of ``--repeat`` rounds.  CPU time of the process
(user + system), not wall time, so that the other jobs on a shared machine weigh less; the
load average is printed with the results.  Workers:

* ``kinematic``: tutorial4pts, ``Simulator.AdvanceTo(30 s)`` with early stopping off, per
  controller sample (751 samples) (target <= 20 us);
* ``startup``: the whole ``drake-vs simulate tutorial4pts --no-plot`` process (target <= 0.5 s);
* ``arm``: puma_eye_in_hand (discrete plant), 5 simulated seconds, as a real-time factor
  (target >= 50x); ``arm_1hz`` the same with the camera, law and IK at 1 Hz (the all-C++
  1 kHz torque loop and plant, i.e. the floor the frame-rate work sits on);
* ``demo``: puma_rendered (the default demo), 2 simulated seconds, real-time factor (target >= 2x);
* ``dots``: dot tracking, 5 dots on 640x480 synthetic frames, median ms per frame (target <= 0.2 ms).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHECKOUT = HERE.parent


def _advance_cpu(name, duration, changes=None):
    sys.path.insert(0, str(HERE))
    from drake_vs import load_scenario, scenario_with
    from drake_vs.loops import build_loop

    from _timing import unbounded_simulator

    scenario = scenario_with(load_scenario(name), **{"simulation.duration": duration,
                                                     "simulation.stop_tolerance": 0.0, **(changes or {})})
    simulator = unbounded_simulator(build_loop(scenario))
    start = time.process_time()
    simulator.AdvanceTo(duration)
    return time.process_time() - start


def worker(name: str) -> float:
    if name == "kinematic":
        return _advance_cpu("tutorial4pts", 30.0) / 751 * 1e6  # us per sample
    if name == "arm":
        return 5.0 / _advance_cpu("puma_eye_in_hand", 5.0)  # x real time
    if name == "arm_1hz":
        return 5.0 / _advance_cpu("puma_eye_in_hand", 5.0, {"controller.period": 1.0})
    if name == "demo":
        return 2.0 / _advance_cpu("puma_rendered", 2.0)
    if name == "dots":
        import numpy as np

        sys.path.insert(0, str(HERE))
        from bench_feature_extractor import COLORS, synthetic_frames

        from drake_vs.dots import DotDetector

        frames = synthetic_frames(80)
        detector = DotDetector(COLORS)
        previous = detector.detect(frames[0])
        times = []
        for image in frames[1:]:
            start = time.process_time()
            previous = detector.detect(image, previous)
            times.append(time.process_time() - start)
        return 1e3 * float(np.median(times))
    raise SystemExit(f"unknown worker {name!r}")


def measure(name: str, source: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(source))
    if name == "startup":
        with tempfile.TemporaryDirectory() as out:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run([sys.executable, "-m", "drake_vs.cli", "simulate", "tutorial4pts", "--no-plot", "--quiet",
                            "--out", out], env=env, cwd=out, check=True, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", name], env=env,
                          capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


ROWS = [  # name, label, unit, target, better
    ("kinematic", "tutorial4pts, per controller sample", "us", 20.0, "lower"),
    ("startup", "drake-vs simulate tutorial4pts --no-plot, CPU", "s", 0.5, "lower"),
    ("arm", "puma_eye_in_hand, discrete plant", "x real time", 50.0, "higher"),
    ("arm_1hz", "  the same, camera/law/IK at 1 Hz (1 kHz loop floor)", "x real time", None, "higher"),
    ("demo", "puma_rendered (default demo)", "x real time", 2.0, "higher"),
    ("dots", "dot tracking, 5 dots, 640x480", "ms/frame", 0.2, "lower"),
]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--baseline", type=Path, default=None, help="source tree of the code before the change")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--only", nargs="*", default=None, help="measure only these rows")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    if args.worker:
        print(worker(args.worker))
        return
    rows = [r for r in ROWS if args.only is None or r[0] in args.only]
    sources = {"now": CHECKOUT} | ({"before": args.baseline.resolve()} if args.baseline else {})
    load_start = os.getloadavg()
    results = {}
    for name, _, _, _, better in rows:
        pick = min if better == "lower" else max
        values = {key: [] for key in sources}
        for _ in range(args.repeat):
            for key, source in sources.items():
                values[key].append(measure(name, source))
        results[name] = {key: pick(v) for key, v in values.items()}
        print(f"{name}: " + ", ".join(f"{k} {v:.4g}" for k, v in results[name].items()), flush=True)
    load_end = os.getloadavg()
    print(f"\nload average (1, 5, 15 min) at start {load_start}, at end {load_end}; {os.cpu_count()} cores")
    print("| work | before | now | target | unit |\n|---|---|---|---|---|")
    for name, label, unit, target, _ in rows:
        r = results[name]
        before = f"{r['before']:.3g}" if "before" in r else "-"
        print(f"| {label} | {before} | {r['now']:.3g} | {target if target is not None else '-'} | {unit} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"results": results, "load": [load_start, load_end]}, indent=2))


if __name__ == "__main__":
    main()
