"""The studies' ``drake-vs`` subcommands (``sweep``; ``study robustness``), kept here so that
``drake_vs/cli.py`` only registers them.  Nothing heavy is imported until a command runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _whole(low: int, high: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low}, {high}], got {value}")
        return value
    return parse


def _scheduler(text: str) -> str:
    if not text.startswith(("tcp://", "tls://", "ucx://", "inproc://")) or len(text) < 8:
        raise argparse.ArgumentTypeError(f"expected a Dask scheduler address such as tcp://HOST:8786, got {text!r}")
    return text


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    group = p.add_mutually_exclusive_group()
    group.add_argument("--processes", type=_whole(1, 256), default=None,
                       help="local process pool of N workers (default: all cores; 1 runs in this process)")
    group.add_argument("--dask-local", type=_whole(1, 256), default=None, metavar="N",
                       help="a Dask LocalCluster of N single-threaded workers")
    group.add_argument("--scheduler", type=_scheduler, default=None, metavar="URL",
                       help="an existing Dask cluster's scheduler, e.g. tcp://HOST:8786")


def executor_from(args):
    from drake_vs.studies import DaskExecutor, LocalPool

    if args.dask_local is not None:
        return DaskExecutor(local_workers=args.dask_local)
    if args.scheduler is not None:
        return DaskExecutor(scheduler=args.scheduler)
    return LocalPool(args.processes)


def add_parsers(sub) -> None:
    """Register ``sweep`` (and ``study``) on the ``drake-vs`` subparsers."""
    p = sub.add_parser("sweep", help="run a sweep spec (a scenario with parameter grids and/or distributions): "
                                     "sweep.parquet (or .csv), sweep.json, sweep.png")
    p.add_argument("spec", metavar="SPEC.yaml", help="the sweep spec (docs/studies.md)")
    p.add_argument("--out", type=Path, default=None, help="results folder (default: results/<spec name>/sweep); "
                                                          "a sweep started again there skips the runs done")
    p.add_argument("--csv", action="store_true", help="write the table as CSV (default: Parquet when pyarrow is there)")
    add_executor_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")


def sweep_command(args) -> int:
    from drake_vs.output_paths import results_folder
    from drake_vs.studies import ResultsTable, run_sweep
    from drake_vs.studies.executors import ExecutorError
    from drake_vs.studies.report import plot_sweep, write_sweep_json
    from drake_vs.studies.spec import load_sweep_spec

    spec = load_sweep_spec(args.spec)
    out = results_folder(args.out, Path(args.spec).stem, "sweep")
    runs = spec.runs()
    table = ResultsTable(out / ("sweep.csv" if args.csv else "sweep.parquet"))
    try:
        outcome = run_sweep(runs, executor_from(args), table=table, progress=not args.quiet)
    except ExecutorError as error:
        print(f"drake-vs: error: {error}", file=sys.stderr)
        return 2
    written = [outcome.table, write_sweep_json(spec, outcome, out / "sweep.json"),
               plot_sweep(spec, outcome, out / "sweep.png")]
    counts = ", ".join(f"{k} {v}" for k, v in sorted(outcome.counts().items()))
    print(f"sweep      {spec.scenario.name}: {len(runs)} runs over {', '.join(spec.swept)}")
    print(f"executor   {outcome.executor}: {outcome.executed} ran now in {outcome.wall_time:.1f} s "
          f"({outcome.runs_per_second:.1f} runs/s), {outcome.skipped} already in the table")
    print(f"verdicts   {counts}")
    errors = [r for r in outcome.records if r.get("error")]
    if errors:
        print(f"errors     {len(errors)} runs failed, e.g. {errors[0]['key']}: {errors[0]['error'].splitlines()[0]}")
    print(f"wrote      {', '.join(str(p) for p in written)}")
    return 0


COMMANDS = {"sweep": sweep_command}
