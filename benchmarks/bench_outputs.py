"""What a run's results folder and live views cost, next to the run itself.

Run:  python benchmarks/bench_outputs.py [--scenario tutorial4pts] [--duration 10] [--repeat 3]

For one scenario, on one core: the simulation's wall time (``simulate``, plain and with the
live Meshcat views attached), then each writer of ``write_results`` on that run: log.csv and
summary.json, plot.png (and joints.png), replay.html (Meshcat started, the log replayed into a
recording, ``StaticHtml``), index.html (with the diagram through Graphviz).  Best of
``--repeat``; ratios to the plain simulation in the same run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from drake_vs import load_scenario, scenario_with, simulate

from _timing import pin_to_one_core


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="tutorial4pts")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    pin_to_one_core()
    from drake_vs.meshcat_view import write_replay
    from drake_vs.plotting import plot_run
    from drake_vs.report_pages import write_run_page
    from drake_vs.views import RunViews

    scenario = scenario_with(load_scenario(args.scenario), **{"simulation.duration": args.duration,
                                                              "simulation.stop_tolerance": 0.0})
    result = simulate(scenario)
    t_sim = best(lambda: simulate(scenario), args.repeat)
    views = RunViews(scenario, meshcat=True)

    def viewed():
        simulate(scenario, **views.hooks())

    t_viewed = best(viewed, args.repeat)
    out = Path(tempfile.mkdtemp(prefix="bench_outputs_"))
    rows = [
        ("simulate (build + run)", t_sim),
        ("simulate with --meshcat views", t_viewed),
        ("log.csv + summary.json", best(lambda: (result.log.write_csv(out / "log.csv"),
                                                 result.summary.write_json(out / "summary.json")), args.repeat)),
        ("plot.png", best(lambda: plot_run(result.log, result.loop.believed_intrinsics, out / "plot.png"), args.repeat)),
        ("replay.html", best(lambda: write_replay(result, out / "replay.html"), args.repeat)),
        ("index.html", best(lambda: write_run_page(result, out), args.repeat)),
    ]
    print(f"{args.scenario}: {result.summary.rows} log rows, {args.duration:g} s simulated; best of {args.repeat}, one core")
    for name, seconds in rows:
        print(f"  {name:32s} {seconds * 1e3:9.1f} ms  ({seconds / t_sim:5.2f} x simulate)")
    size = (out / "replay.html").stat().st_size / 1e6, (out / "index.html").stat().st_size / 1e6
    print(f"  replay.html {size[0]:.2f} MB, index.html {size[1]:.2f} MB")


if __name__ == "__main__":
    main()
