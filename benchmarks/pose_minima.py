"""Wrong local minima of the cold pose estimate on random non-coplanar targets (accuracy, not speed).

Run:  python benchmarks/pose_minima.py [--count 400] [--sigma 0.3] [--seed 1] [--points 4 5 6]
      (DRAKE_VS_KERNELS=python for the pure-Python refinement)

For each point count, ``--count`` seeded cases of tests/pose_views.py (a random target in a
0.2 m cube, clearly non-coplanar, seen from a random orientation 0.4 to 1.2 m away, every point
in the image), estimated cold (no warm start) from the exact pixels and from pixels with
Gaussian noise of ``--sigma`` px.  Counted as failures:

* exact pixels: an invalid estimate, or a position error above 1e-9 m, a rotation error above
  1e-9 rad or an RMS above 1e-9 px;
* noisy pixels: an invalid estimate, or a wrong minimum: an RMS more than 1e-3 px above that
  of the Gauss-Newton refinement started from the true pose (also shown: the estimates with an
  RMS above 3 sigma, and the worst RMS).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from pose_views import WRONG_MINIMUM_RMS_MARGIN, K, cases, pose_error, reference_rms  # noqa: E402

from drake_vs.pose import PoseTarget, estimate_pose  # noqa: E402


def count(k: int, n: int, sigma: float, seed: int) -> dict:
    exact_bad, noisy_invalid, wrong, above, worst, starts = 0, 0, 0, 0, 0.0, {}
    examples = []
    for i, (points, R, p, uv, noisy) in enumerate(cases(seed, k, n, sigma)):
        target = PoseTarget(points)
        e = estimate_pose(uv, None, target, K)
        if not e.valid or max(pose_error(e.R_CO, e.p_CO, R, p)) > 1e-9 or e.rms > 1e-9:
            exact_bad += 1
            examples.append((i, "exact", e.reason, e.rms))
        e = estimate_pose(noisy, None, target, K)
        starts[e.start] = starts.get(e.start, 0) + 1
        if not e.valid:
            noisy_invalid += 1
            examples.append((i, "noisy", e.reason, e.rms))
            continue
        reference = reference_rms(R, p, points, noisy)
        if e.rms > reference + WRONG_MINIMUM_RMS_MARGIN:
            wrong += 1
            examples.append((i, "noisy", f"wrong minimum (reference {reference:.3g} px)", e.rms))
        above += e.rms > 3 * sigma
        worst = max(worst, e.rms)
    return dict(exact_bad=exact_bad, noisy_invalid=noisy_invalid, wrong=wrong, above=above, worst=worst,
                starts=starts, examples=examples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=400)
    parser.add_argument("--sigma", type=float, default=0.3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--points", type=int, nargs="+", default=[4, 5, 6])
    parser.add_argument("--examples", action="store_true", help="list the failing cases")
    args = parser.parse_args()
    print(f"{args.count} cases per point count, seed {args.seed}, noise {args.sigma} px")
    for k in args.points:
        r = count(k, args.count, args.sigma, args.seed + k)
        print(f"  {k} points: exact pixels {r['exact_bad']} wrong; noisy: {r['noisy_invalid']} invalid, "
              f"{r['wrong']} wrong minima, {r['above']} with RMS > 3 sigma (worst {r['worst']:.3g} px); "
              f"starts {r['starts']}")
        if args.examples:
            for example in r["examples"]:
                print("    case %d (%s): %s, RMS %.3g px" % example)


if __name__ == "__main__":
    main()
