"""Speed of the region-of-attraction sweep and of the sweep engine's executors.

Run:  python benchmarks/bench_region.py [--runs 1000] [--throughput-runs 200] [--json out.json]

1. The sweep: ``--runs`` random initial poses of tutorial4pts (roll 0-180 deg, depth ratio
   0.6-1.8, tilt +-30 deg, offsets +-0.1 m; seed 0), current depth, the scenario's stop
   tolerance: batched (one diagram, one core) against per-run in this process (one core).  The
   two must give every run the same verdict.
2. The engine's throughput (runs/s) on the first ``--throughput-runs`` of those runs: the local
   pool with 1 and 2 workers, a 2-worker Dask LocalCluster (worker processes; their start-up,
   which imports pydrake, is included), and batched.
"""

from __future__ import annotations

import argparse
import json
import time

from drake_vs import load_scenario
from drake_vs.analysis.region import SweepSpec, region_runs, run_sweep
from drake_vs.studies import DaskExecutor, LocalPool
from drake_vs.studies import run_sweep as run_engine
from drake_vs.studies.batched import BatchedExecutor


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--throughput-runs", type=int, default=200)
    parser.add_argument("--skip-per-run", action="store_true", help="only the batched sweep in part 1")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    scenario = load_scenario("tutorial4pts")
    spec = SweepSpec(rolls_deg=(), depth_ratios=(), random_samples=args.runs, seed=0, depth_modes=("current",))
    out: dict = {"runs": args.runs}
    batched = run_sweep(scenario, spec, executor=BatchedExecutor(), progress=None)
    out["batched_s"] = batched.wall_time
    print(f"{args.runs} runs batched (one diagram, 1 core): {batched.wall_time:7.2f} s  "
          f"({batched.wall_time / args.runs * 1e3:.2f} ms/run); counts {batched.counts('current')}")
    if not args.skip_per_run:
        serial = run_sweep(scenario, spec, processes=1, progress=None)
        same = [(r.index, r.run_class, r.reason) for r in serial.records] == \
            [(r.index, r.run_class, r.reason) for r in batched.records]
        out.update(per_run_s=serial.wall_time, speedup=serial.wall_time / batched.wall_time, same_verdicts=same)
        print(f"{args.runs} runs per run (1 process):          {serial.wall_time:7.2f} s  "
              f"({serial.wall_time / args.runs * 1e3:.2f} ms/run); batched is x{serial.wall_time / batched.wall_time:.1f}; "
              f"same verdicts and reasons: {same}")

    runs, _ = region_runs(scenario, SweepSpec(rolls_deg=(), depth_ratios=(), random_samples=args.throughput_runs,
                                              seed=0, depth_modes=("current",)))
    throughput = {}
    for name, executor in (("local pool, 1 worker", LocalPool(1)), ("local pool, 2 workers", LocalPool(2)),
                           ("Dask LocalCluster, 2 workers", DaskExecutor(local_workers=2)),
                           ("batched", BatchedExecutor())):
        start = time.perf_counter()
        outcome = run_engine(runs, executor, progress=False)
        wall = time.perf_counter() - start
        throughput[name] = len(runs) / wall
        print(f"engine, {name:30s} {len(runs) / wall:8.1f} runs/s  ({wall:.1f} s for {len(runs)} runs); "
              f"counts {outcome.counts()}")
    out["throughput_runs_per_s"] = throughput
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
