"""The studies' ``drake-vs`` subcommands (``sweep``; ``study robustness``), kept here so that
``drake_vs/cli.py`` only registers them.  Nothing heavy is imported until a command runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_vs.cli_arguments import whole_number


def _scheduler(text: str) -> str:
    if not text.startswith(("tcp://", "tls://", "ucx://", "inproc://")) or len(text) < 8:
        raise argparse.ArgumentTypeError(f"expected a Dask scheduler address such as tcp://HOST:8786, got {text!r}")
    return text


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    group = p.add_mutually_exclusive_group()
    group.add_argument("--processes", type=whole_number(1, 256), default=None,
                       help="local process pool of N workers (default: all cores; 1 runs in this process)")
    group.add_argument("--dask-local", type=whole_number(1, 256), default=None, metavar="N",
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
    """Register ``sweep`` and ``study`` on the ``drake-vs`` subparsers."""
    p = sub.add_parser("sweep", help="run a sweep spec (a scenario with parameter grids and/or distributions): "
                                     "sweep.parquet (or .csv), sweep.json, sweep.png")
    p.add_argument("spec", metavar="SPEC.yaml", help="the sweep spec (docs/studies.md)")
    p.add_argument("--out", type=Path, default=None, help="results folder (default: results/<spec name>/sweep); "
                                                          "a sweep started again there skips the runs done")
    p.add_argument("--csv", action="store_true", help="write the table as CSV (default: Parquet when pyarrow is there)")
    add_executor_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    add_study_parsers(sub)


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


def _percent_list(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated percentages such as 0,5,10, got {text!r}") from None
    if not values or any(not 0 <= v < 100 for v in values):
        raise argparse.ArgumentTypeError(f"percentages must be in [0, 100), got {text!r}")
    return values


def _degree_list(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated angles in degrees such as 0,1,2,5, got {text!r}") \
            from None
    if not values or any(not 0 <= v <= 180 for v in values):
        raise argparse.ArgumentTypeError(f"rotation angles must be in [0, 180] deg, got {text!r}")
    return values


def _law_list(text: str) -> list[str]:
    laws = [v.strip() for v in text.split(",") if v.strip()]
    if not laws:
        raise argparse.ArgumentTypeError(f"expected comma-separated laws such as ibvs,pbvs, got {text!r}")
    return laws


def add_study_parsers(sub) -> None:
    p = sub.add_parser("study", help="studies over many runs: robustness (to calibration errors)")
    studies = p.add_subparsers(dest="study", required=True)
    r = studies.add_parser("robustness", help="robustness of each law to calibration errors of the intrinsics "
                                              "(the seed's Table 6.1) and, eye-to-hand, of the camera's orientation "
                                              "(Table 6.3): robustness.md, .csv, .json, .png")
    r.add_argument("scenario", help="scenario file or shipped name (free camera or arm)")
    r.add_argument("--errors", type=_percent_list, default=None, metavar="PERCENTS",
                   help="error levels eps in percent (default 0,5,10,20,40,80; 0 is the nominal run)")
    r.add_argument("--extrinsic-errors", type=_degree_list, default=None, metavar="DEGREES",
                   help="eye-to-hand only: extrinsic error levels, the believed camera-to-base transform turned by "
                        "this many degrees about a random axis per trial (0 is the nominal run); alone, the study "
                        "has no intrinsic levels unless --errors is also given")
    r.add_argument("--laws", type=_law_list, default=None,
                   help="controller.law values (default ibvs,pbvs,hybrid: those this build has)")
    r.add_argument("--trials", type=whole_number(1, 10_000), default=50, help="trials (sign draws) per level (default 50)")
    r.add_argument("--seed", type=whole_number(0, 2**63 - 1), default=0, help="seed of the error signs")
    r.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                   help="override simulation.duration of every run")
    r.add_argument("--out", type=Path, default=None, help="results folder (default: results/<scenario>/robustness)")
    add_executor_arguments(r)
    r.add_argument("--no-batch", action="store_true",
                   help="run every run on the executor, one by one (default: the runs of each law the batched "
                        "free-camera diagram holds, ibvs, pbvs, hybrid, run as one batch in this process; with "
                        "--processes N the batches are shared between N processes)")
    r.add_argument("--quiet", action="store_true", help="no progress bar on stderr")


def study_command(args) -> int:
    from drake_vs.output_paths import results_folder
    from drake_vs.scenario import load_scenario, scenario_with
    from drake_vs.studies.robustness import (
        DEFAULT_ERRORS_PERCENT,
        DEFAULT_LAWS,
        check_extrinsic,
        robustness_markdown,
        run_robustness,
        write_robustness,
    )

    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario_with(scenario, **{"simulation.duration": args.duration})
    if args.extrinsic_errors:
        check_extrinsic(scenario)  # before the results folder is made
    out = results_folder(args.out, scenario.name, "robustness")
    errors = args.errors if args.errors is not None else [] if args.extrinsic_errors else DEFAULT_ERRORS_PERCENT
    explicit = args.processes is not None or args.dask_local is not None or args.scheduler is not None
    study = run_robustness(scenario, args.laws or DEFAULT_LAWS, errors, args.trials, args.seed,
                           executor_from(args) if explicit else None,
                           progress=not args.quiet, laws_requested=args.laws is not None,
                           extrinsic_deg=args.extrinsic_errors, batch=not args.no_batch)
    written = write_robustness(study, out)
    print(robustness_markdown(study))
    print(f"wrote      {', '.join(str(p) for p in written)}")
    return 0


COMMANDS = {"sweep": sweep_command, "study": study_command}
