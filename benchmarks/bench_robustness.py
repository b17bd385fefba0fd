"""Speed of the robustness study (``drake-vs study robustness tutorial4pts``: 3 laws x 5 error
levels x ``--trials`` trials, plus the 3 nominal runs) on each of its paths.

Run:  python benchmarks/bench_robustness.py [--trials 50] [--laws ibvs,pbvs,hybrid] [--skip-per-run] [--json out.json]

* ``per run``: every run on a local pool of ``--processes`` workers (``batch=False``: the path
  of before the batched laws; ``drake-vs study robustness --no-batch``);
* ``batched, 1 process``: each law's runs in one batched diagram, one after the other, in this
  process (``--processes 1``);
* ``batched``: the laws' batches shared between this process and the pool's others (the
  default of ``drake-vs study robustness``).

Each line gives the study's wall time (nominal runs included; start-up, writing the outputs
excluded) and the CPU seconds of this process.  The batched records must be the per-run ones
(verdicts and reasons equal, numbers to 1e-9): checked when the per-run path runs.  The
machine is shared: read the CPU figures along with the wall times.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from drake_vs import load_scenario
from drake_vs.studies import LocalPool, comparable
from drake_vs.studies.robustness import DEFAULT_ERRORS_PERCENT, run_robustness


def _close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-9 * max(1.0, abs(b))
    return a == b


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--laws", default="ibvs,pbvs,hybrid")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--skip-per-run", action="store_true", help="only the batched paths")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    scenario = load_scenario("tutorial4pts")
    laws = args.laws.split(",")
    paths = [("batched", LocalPool(args.processes), True), ("batched, 1 process", LocalPool(1), True)]
    if not args.skip_per_run:
        paths.append((f"per run ({args.processes} processes)", LocalPool(args.processes), False))
    out: dict = {"trials": args.trials, "laws": laws, "paths": {}}
    studies = {}
    for name, executor, batch in paths:
        start, cpu = time.perf_counter(), time.process_time()
        study = run_robustness(scenario, laws, DEFAULT_ERRORS_PERCENT, args.trials, 0, executor=executor,
                               progress=False, batch=batch)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        studies[name] = study
        out["paths"][name] = {"wall_s": wall, "cpu_s_this_process": cpu, "executor": study.executor}
        print(f"{name:28s} {len(study.records)} runs: {wall:6.1f} s wall, {cpu:6.1f} s CPU here  ({study.executor})")
    if not args.skip_per_run:
        per_run = studies[paths[-1][0]]
        for name in (paths[0][0], paths[1][0]):
            same = all(comparable(a).keys() == comparable(b).keys() and
                       all(_close(v, comparable(b)[k]) for k, v in comparable(a).items())
                       for a, b in zip(studies[name].records, per_run.records))
            out["paths"][name]["same_records_as_per_run"] = same
            print(f"{name}: the per-run records (verdicts, reasons; numbers to 1e-9): {same}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
