"""The ``drake-vs`` command line.

    drake-vs simulate [SCENARIO] [--out DIR] [--meshcat] [--realtime] [--quiet]
                                                 run a scenario (default: the shipped default)
    drake-vs graph SCENARIO [--out FILE]         export the diagram graph (DOT, SVG, PNG)
    drake-vs diagrams [--out DIR]                regenerate the graphs of all shipped scenarios
    drake-vs analyze SCENARIO [--out DIR]        stability report (local, linearized, Lyapunov, region of attraction)
    drake-vs compare SCENARIO [--laws ibvs,pbvs,hybrid,partitioned] [--out DIR]
                                                 every servo law from the same start: compare.json/.md/.png
    drake-vs plan SCENARIO_OR_DEMOS [--out DIR]  plan from demonstrations: plan.csv, plan.json, plan.png
    drake-vs list                                list the shipped scenarios
    drake-vs sweep SPEC.yaml [--out DIR]         a sweep spec: sweep.parquet, sweep.json, sweep.png
    drake-vs study robustness SCENARIO           robustness to calibration errors (robustness.md, .csv, .json, .png)

A SCENARIO is a YAML file or the name of a shipped scenario.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from drake_vs.cli_arguments import number_in, whole_number

# One BLAS thread for the command (read by OpenBLAS when NumPy loads, which happens after this
# line: drake_vs imports NumPy lazily).  The commands' linear algebra is on small matrices, and
# their parallelism is processes (sweeps, studies), which inherit it; OpenBLAS's pool costs about
# 20 ms of every start and its idle threads spin.  A user's own setting is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

DEFAULT_SCENARIO = "puma_rendered"
#: Largest region sweep `drake-vs analyze` starts (about 17 min on one process at 50 ms a run).
MAX_SWEEP_RUNS = 20_000


# Commands import what they use when they run: ``drake-vs list`` should not pay for rendering or
# plotting imports (matplotlib alone is ~0.45 s).


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="drake-vs", description="Visual servoing simulated as Drake diagrams.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="simulate a scenario and write log.csv, summary.json, plot.png")
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help=f"scenario file or shipped name (default: {DEFAULT_SCENARIO})")
    p.add_argument("--out", type=Path, default=None, help="results folder (default: results/<scenario name>)")
    p.add_argument("--no-plot", action="store_true",
                   help="skip the drawings (plot.png, joints.png, camera frames, the replay page replay.html, the "
                        "diagram drawn by Graphviz): "
                        "log.csv, summary.json and index.html only")
    p.add_argument("--wall-time-limit", type=_positive_seconds, default=None, metavar="SECONDS",
                   help="stop the run (verdict interrupted, results written) after this much wall time")
    # --- views (drake_vs.views): live Meshcat, real-time pacing, progress bar ---
    p.add_argument("--meshcat", action="store_true",
                   help="show the run live in Meshcat (prints its URL): robot, target, camera frustum, rays, path")
    p.add_argument("--realtime", action="store_true", help="pace the simulation at real time (target realtime rate 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")

    p = sub.add_parser("graph", help="export the diagram of a scenario as Graphviz DOT (and SVG/PNG)")
    p.add_argument("scenario")
    p.add_argument("--out", type=Path, default=None, help="output file (default: <scenario name>.dot)")

    p = sub.add_parser("diagrams", help="regenerate the exported graphs of all shipped scenarios")
    p.add_argument("--out", type=Path, default=Path("diagrams"))

    sub.add_parser("list", help="list the shipped scenarios")

    p = sub.add_parser("analyze", help="stability report: local conditions, linearization, Lyapunov, region of attraction")
    p.add_argument("scenario")
    p.add_argument("--out", type=Path, default=None, help="report folder (default: results/<scenario name>/stability)")
    p.add_argument("--no-sweep", action="store_true", help="skip the region-of-attraction sweep")
    p.add_argument("--no-certificate", action="store_true", help="skip the certified region of attraction")
    p.add_argument("--rolls", type=whole_number(1, 361), default=13,
                   help="grid: rotations about the optical axis from 0 to 180 deg (1 to 361)")
    p.add_argument("--depths", type=whole_number(1, 101), default=7, help="grid: initial/desired depth ratios from 0.6 to 1.8 (1 to 101)")
    p.add_argument("--samples", type=whole_number(0, 100_000), default=0,
                   help="extra random initial poses (roll, depth, tilt, offset; 0 to 100000)")
    p.add_argument("--seed", type=whole_number(0, 2**63 - 1), default=0, help="seed of the random initial poses")
    p.add_argument("--depth-modes", type=_depth_modes, default="current,desired,mean",
                   help="comma-separated depth modes to sweep (current, desired, mean, constant)")
    p.add_argument("--tolerance", type=number_in(1e-15, 0.1), default=None,
                   help="sweep stop tolerance in [1e-15, 0.1] (default: the scenario's)")
    p.add_argument("--processes", type=whole_number(1, 256), default=None, help="sweep processes (default: all cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")

    p = sub.add_parser("compare", help="run each servo law from the same start: compare.json, compare.md, compare.png")
    p.add_argument("scenario")
    p.add_argument("--laws", default="ibvs,pbvs,hybrid,partitioned",
                   help="comma-separated laws to run (ibvs, pbvs, hybrid, partitioned; default: all)")
    p.add_argument("--out", type=Path, default=None, help="results folder (default: results/<scenario name>/compare)")
    p.add_argument("--no-plot", action="store_true", help="skip compare.png")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")

    p = sub.add_parser("plan", help="plan from demonstrations (a planning scenario, or a demonstrations CSV with "
                                    "--scenario): plan.csv, plan.json, plan.png")
    p.add_argument("source", metavar="SCENARIO_OR_DEMOS",
                   help="a scenario with a demonstrations section (file or shipped name), or a demonstrations CSV")
    p.add_argument("--scenario", default=None,
                   help="with a demonstrations CSV: the eye-to-hand scenario giving the camera, the arm and the "
                        "planning parameters")
    p.add_argument("--out", type=Path, default=None, help="plan folder (default: results/<name>/plan)")
    p.add_argument("--no-plot", action="store_true", help="skip plan.png")

    from drake_vs.studies.commands import add_parsers as add_study_parsers

    add_study_parsers(sub)  # sweep, study (drake_vs/studies/commands.py)

    args = parser.parse_args(argv)
    try:
        from drake_vs.output_paths import OutputPathError
        from drake_vs.scenario import ScenarioError

        try:
            return _COMMANDS[args.command](args)
        except (ScenarioError, OutputPathError) as exc:
            print(f"drake-vs: error: {exc}", file=sys.stderr)
            return 2
    except KeyboardInterrupt:  # before or after a run (a run itself stops with the verdict "interrupted")
        print("drake-vs: interrupted", file=sys.stderr)
        return 130
    except Exception as error:  # a bug: one line for the user, the traceback with DRAKE_VS_DEBUG=1
        if os.environ.get("DRAKE_VS_DEBUG"):
            raise
        print(f"drake-vs: internal error: {type(error).__name__}: {str(error)[:500]} (run again with "
              "DRAKE_VS_DEBUG=1 for the traceback, and please report it)", file=sys.stderr)
        return 1


def _depth_modes(text: str) -> tuple[str, ...]:
    modes = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in modes if m not in ("current", "desired", "mean", "constant")]
    if not modes or bad:
        raise argparse.ArgumentTypeError(f"expected depth modes among current, desired, mean, constant, got {text!r}")
    return modes


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not 0 < value < 1e7:
        raise argparse.ArgumentTypeError(f"must be in (0, 1e7) s, got {text}")
    return value


def _simulate(args) -> int:
    from drake_vs.output_paths import results_folder
    from drake_vs.outputs import format_summary, write_results
    from drake_vs.scenario import load_scenario, tracks
    from drake_vs.simulation import simulate
    from drake_vs.verdicts import Verdict
    from drake_vs.views import RunViews

    scenario = load_scenario(args.scenario)
    out = results_folder(args.out, scenario.name)  # checked before the run, not after it
    if tracks(scenario) != "none":  # plan now (once), with a progress bar on a terminal
        from drake_vs.progress import StepProgress
        from drake_vs.scenario_planning import tracking_plan

        progress = StepProgress("planning")
        try:
            tracking_plan(scenario, progress=None if args.quiet else progress)
        finally:
            progress.close()
    views = RunViews(scenario, meshcat=args.meshcat, realtime=args.realtime, quiet=args.quiet)
    if views.url:
        print(f"meshcat    {views.url}  (live while the run goes; replay.html keeps it)", flush=True)
    result = simulate(scenario, wall_time_limit=args.wall_time_limit, **views.hooks())
    views.close()
    written = write_results(result, out, plot=not args.no_plot, replay=not args.no_plot)
    print(format_summary(result))
    if scenario.demonstrations is not None and tracks(scenario) == "none":
        print(f"note       this scenario plans (drake-vs plan {args.scenario}) but planning.track is none: this run is "
              f"plain IBVS regulation to poses.X_CO_desired")
    print(f"wrote      {', '.join(str(p) for p in written)}")
    print(f"open       {out / 'index.html'}")
    views.hold()
    return 130 if result.summary.verdict == Verdict.INTERRUPTED.value else 0


def _graph(args) -> int:
    from drake_vs.graph import export_graph
    from drake_vs.loops import build_loop
    from drake_vs.output_paths import output_file
    from drake_vs.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    out = output_file(args.out, scenario.name, ".dot")
    loop = build_loop(scenario)
    for path in export_graph(loop.diagram, out):
        print(f"wrote {path}")
    return 0


def _diagrams(args) -> int:
    from drake_vs.diagrams import regenerate_diagrams

    for path in regenerate_diagrams(args.out):
        print(f"wrote {path}")
    return 0


def _list(args) -> int:
    from drake_vs.scenario import load_scenario, shipped_scenario_names

    for name in shipped_scenario_names():
        print(f"{name:24s} {load_scenario(name).description.strip()[:100]}")
    return 0


def _analyze(args) -> int:
    import numpy as np

    from drake_vs.analysis.region import SweepSpec
    from drake_vs.analysis.report import analyze, write_report
    from drake_vs.output_paths import results_folder
    from drake_vs.progress import CountingStream, on_terminal
    from drake_vs.report_pages import write_stability_page
    from drake_vs.scenario import ScenarioError, load_scenario

    scenario = load_scenario(args.scenario)
    spec = None if args.no_sweep else SweepSpec(
        rolls_deg=tuple(np.linspace(0.0, 180.0, args.rolls)), depth_ratios=tuple(np.linspace(0.6, 1.8, args.depths)),
        random_samples=args.samples, seed=args.seed, depth_modes=args.depth_modes,
        stop_tolerance=args.tolerance)
    if spec is not None:
        runs = len(spec.perturbations()) * len(spec.depth_modes)
        if runs > MAX_SWEEP_RUNS:
            raise ScenarioError(f"analyze: the region sweep would start {runs} runs (about {runs * 0.05 / 60:.0f} "
                                f"min on one process) and the bound is {MAX_SWEEP_RUNS}; lower --rolls, --depths, "
                                "--samples or the number of --depth-modes")
    out = results_folder(args.out, scenario.name, "stability")
    progress = CountingStream("region sweep") if on_terminal() and not args.quiet else None
    report = analyze(scenario, spec, processes=args.processes, progress=progress, certificate=not args.no_certificate)
    written = write_report(report, out)
    written.append(write_stability_page(report, out, written))
    print(report.markdown())
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def _compare(args) -> int:
    from drake_vs.compare import compare_laws, markdown, parse_laws, stderr_progress, write_comparison
    from drake_vs.output_paths import results_folder
    from drake_vs.scenario import load_scenario

    laws = parse_laws(args.laws)
    scenario = load_scenario(args.scenario)
    out = results_folder(args.out, scenario.name, "compare")  # checked before the runs
    comparison = compare_laws(scenario, laws, progress=None if args.quiet else stderr_progress)
    written = write_comparison(comparison, out, plot=not args.no_plot)
    print(markdown(comparison))
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def _plan(args) -> int:
    from drake_vs.planning import (
        DemonstrationFileError,
        PlanningConfigError,
        PlanningError,
        read_demonstrations,
        write_plan,
    )
    from drake_vs.planning.pose_estimation import PoseEstimationError
    from drake_vs.progress import StepProgress
    from drake_vs.scenario import ScenarioError, load_scenario
    from drake_vs.scenario_planning import (
        demonstrations_scenario_error,
        format_plan_summary,
        is_demonstrations_file,
        plan_scenario,
    )

    progress = StepProgress("planning")
    try:
        if is_demonstrations_file(args.source):
            if args.scenario is None:
                raise demonstrations_scenario_error(args.source)
            demonstrations, name = read_demonstrations(args.source), Path(args.source).stem
            result = plan_scenario(load_scenario(args.scenario), demonstrations, progress=progress)
        else:
            if args.scenario is not None:
                raise ScenarioError(f"--scenario {args.scenario}: only with a demonstrations CSV; "
                                    f"{args.source} is a scenario (it gives its own camera and arm)")
            scenario = load_scenario(args.source)
            result, name = plan_scenario(scenario, progress=progress), scenario.name
    except (DemonstrationFileError, PlanningConfigError, PoseEstimationError) as exc:
        print(f"drake-vs: error: {exc}", file=sys.stderr)
        return 2
    except PlanningError as exc:
        print(f"drake-vs: planning failed: {exc}", file=sys.stderr)
        return 1
    finally:
        progress.close()
    out = args.out if args.out is not None else Path("results") / name / "plan"
    try:
        written = write_plan(result.plan, out, plot=not args.no_plot)
    except OSError as exc:
        print(f"drake-vs: error: cannot write the plan into {out}: {exc}", file=sys.stderr)
        return 2
    print(format_plan_summary(result, name))
    print(f"wrote      {', '.join(str(p) for p in written.values())}")
    return 0


_COMMANDS = {"analyze": _analyze, "compare": _compare, "plan": _plan, "simulate": _simulate, "graph": _graph, "diagrams": _diagrams, "list": _list}


def _study_command(args) -> int:
    from drake_vs.studies.commands import COMMANDS

    return COMMANDS[args.command](args)


_COMMANDS.update(dict.fromkeys(("sweep", "study"), _study_command))

if __name__ == "__main__":
    sys.exit(main())
