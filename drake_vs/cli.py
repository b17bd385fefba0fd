"""The ``drake-vs`` command line.

    drake-vs simulate [SCENARIO] [--out DIR]     run a scenario (default: the shipped default)
    drake-vs graph SCENARIO [--out FILE]         export the diagram graph (DOT, SVG, PNG)
    drake-vs diagrams [--out DIR]                regenerate the graphs of all shipped scenarios
    drake-vs analyze SCENARIO [--out DIR]        stability report (local, linearized, Lyapunov, region of attraction)
    drake-vs plan SCENARIO_OR_DEMOS [--out DIR]  plan from demonstrations: plan.csv, plan.json, plan.png
    drake-vs list                                list the shipped scenarios

A SCENARIO is a YAML file or the name of a shipped scenario.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DEFAULT_SCENARIO = "puma_rendered"


# Commands import what they use when they run: ``drake-vs list`` should not pay for rendering or
# plotting imports (matplotlib alone is ~0.45 s).


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="drake-vs", description="Visual servoing simulated as Drake diagrams.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="simulate a scenario and write log.csv, summary.json, plot.png")
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help=f"scenario file or shipped name (default: {DEFAULT_SCENARIO})")
    p.add_argument("--out", type=Path, default=None, help="results folder (default: results/<scenario name>)")
    p.add_argument("--no-plot", action="store_true", help="skip plot.png")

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
    p.add_argument("--rolls", type=int, default=13, help="grid: rotations about the optical axis from 0 to 180 deg")
    p.add_argument("--depths", type=int, default=7, help="grid: initial/desired depth ratios from 0.6 to 1.8")
    p.add_argument("--samples", type=int, default=0, help="extra random initial poses (roll, depth, tilt, offset)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random initial poses")
    p.add_argument("--depth-modes", default="current,desired,mean", help="comma-separated depth modes to sweep")
    p.add_argument("--tolerance", type=float, default=None, help="sweep stop tolerance (default: the scenario's)")
    p.add_argument("--processes", type=int, default=None, help="sweep processes (default: all cores)")

    p = sub.add_parser("plan", help="plan from demonstrations (a planning scenario, or a demonstrations CSV with "
                                    "--scenario): plan.csv, plan.json, plan.png")
    p.add_argument("source", metavar="SCENARIO_OR_DEMOS",
                   help="a scenario with a demonstrations section (file or shipped name), or a demonstrations CSV")
    p.add_argument("--scenario", default=None,
                   help="with a demonstrations CSV: the eye-to-hand scenario giving the camera, the arm and the "
                        "planning parameters")
    p.add_argument("--out", type=Path, default=None, help="plan folder (default: results/<name>/plan)")
    p.add_argument("--no-plot", action="store_true", help="skip plan.png")

    args = parser.parse_args(argv)
    from drake_vs.scenario import ScenarioError

    try:
        return _COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"drake-vs: error: {exc}", file=sys.stderr)
        return 2


def _simulate(args) -> int:
    from drake_vs.outputs import format_summary, write_results
    from drake_vs.scenario import load_scenario
    from drake_vs.simulation import simulate

    scenario = load_scenario(args.scenario)
    result = simulate(scenario)
    out = args.out if args.out is not None else Path("results") / result.scenario.name
    written = write_results(result, out, plot=not args.no_plot)
    print(format_summary(result))
    if scenario.demonstrations is not None:
        print(f"note       this scenario plans (drake-vs plan {args.scenario}); tracking the plan comes with issue 10 "
              f"phase 2b: this run is plain IBVS regulation to poses.X_CO_desired")
    print(f"wrote      {', '.join(str(p) for p in written)}")
    return 0


def _graph(args) -> int:
    from drake_vs.graph import export_graph
    from drake_vs.loops import build_loop
    from drake_vs.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    loop = build_loop(scenario)
    out = args.out if args.out is not None else Path(f"{scenario.name}.dot")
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
    from drake_vs.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    spec = None if args.no_sweep else SweepSpec(
        rolls_deg=tuple(np.linspace(0.0, 180.0, args.rolls)), depth_ratios=tuple(np.linspace(0.6, 1.8, args.depths)),
        random_samples=args.samples, seed=args.seed, depth_modes=tuple(args.depth_modes.split(",")),
        stop_tolerance=args.tolerance)
    report = analyze(scenario, spec, processes=args.processes, progress=sys.stderr)
    out = args.out if args.out is not None else Path("results") / scenario.name / "stability"
    written = write_report(report, out)
    print(report.markdown())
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


_COMMANDS = {"analyze": _analyze, "plan": _plan, "simulate": _simulate, "graph": _graph, "diagrams": _diagrams, "list": _list}

if __name__ == "__main__":
    sys.exit(main())
