"""``index.html`` of a results folder: one page with everything a run (or an analysis) wrote.

* :func:`write_run_page` -- ``simulate``: the summary (verdict, times, errors, cost), a link
  to ``replay.html``, the plots and camera frames inline, the diagram's graph (SVG), the files.
* :func:`write_stability_page` -- ``analyze``: each part of the report as a table, the region
  of attraction's counts, the figures.
* :func:`write_compare_page` -- ``compare``: the per-law table, compare.png, the reasons.

Both build a :class:`drake_vs.html_page.Page`, which embeds every image: the page opens
offline and stays whole when moved.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from drake_vs.html_page import Page, Section

RUN_FIGURES = (("plot.png", "features, scene, camera path, twist and errors"),
               ("joints.png", "joint positions, velocities and torques"),
               ("tracking.png", "tracking the plan (seed Fig. 6.10): desired and tracked image paths, u/v errors, "
                                "object position errors and velocities"))


def write_run_page(result, out: Path, written=(), draw_diagram: bool = True) -> Path:
    """Write ``out/index.html`` for a simulate run (``result`` a SimulationResult); the
    figures and files are those in ``out`` (``written`` lists them in order, optionally).
    ``draw_diagram`` False (``--no-plot``) gives the diagram as DOT text instead of running
    Graphviz."""
    out = Path(out)
    s = result.summary
    # With ``written``, only this run's files are shown (not a previous run's left in the folder).
    this_run = {Path(p).resolve() for p in written} if written else None

    def shown(path: Path) -> bool:
        return path.exists() and (this_run is None or path.resolve() in this_run)

    page = Page(f"{s.scenario}: {s.verdict}", subtitle=s.reason)
    _summary_section(page.section("Summary"), result)
    if shown(out / "replay.html"):
        page.section("Replay").link("replay.html", "replay.html",
                                    "the run in 3-D (Meshcat): robot, target, camera frustum, rays and path; offline")
    figures = [(out / name, caption) for name, caption in RUN_FIGURES if shown(out / name)]
    if figures:
        section = page.section("Plots")
        for path, caption in figures:
            section.figure(path, f"{path.name}: {caption}")
    frames = sorted((f for f in out.glob("frame_*.png") if shown(f)), key=_frame_order)
    if frames:
        section = page.section("Camera frames", "what the camera saw: o detected dots, + desired features")
        for path in frames:
            section.figure(path, path.stem.replace("frame_", ""), width=420)
    _diagram_section(page.section("Diagram", "the Drake Diagram that ran (GetGraphvizString)"), result.loop.diagram,
                     draw=draw_diagram)
    files = [Path(p) for p in written] or sorted(p for p in out.iterdir() if p.is_file())
    page.section("Files").table(["file", "size"], [[p.name, _size(p)] for p in files if p.exists()])
    return page.write(out / "index.html")


def _summary_section(section: Section, result) -> None:
    s = result.summary
    rows = {
        "scenario": s.scenario,
        "scenario file": str(result.scenario.source),
        "verdict": s.verdict,
        "reason": s.reason,
        "stopped at t (s)": s.final_time,
        "||s - s*|| < 1e-3 at t (s)": s.time_error_below_1e_3,
        "||s - s*|| < 1e-6 at t (s)": s.time_error_below_1e_6,
        "final ||s - s*||": s.final_error_norm,
        "final translation error (m)": s.final_translation_error,
        "final rotation error (rad)": s.final_rotation_error,
        "wall time (s)": s.wall_time,
        "integrator steps": s.integrator_steps,
        "log rows": s.rows,
        "integrator": f"{s.integrator} (accuracy {s.accuracy:g})",
        "controller period (s)": s.controller_period,
        "depth mode": s.depth_mode,
    }
    section.key_values(rows, classes={"verdict": "ok" if s.converged else "bad"})
    law_keys = ("law", "pose_source", "final_law_error_norm", "pose_estimate")
    robot = {k: v for k, v in s.extra.items() if k not in law_keys}
    law = {k: v for k, v in s.extra.items() if k in law_keys}
    if robot:
        section.key_values({k.replace("_", " "): v for k, v in robot.items()}, title="Robot")
    if law:
        section.key_values({k.replace("_", " "): v for k, v in law.items()}, title="Law")


def _diagram_section(section: Section, diagram, draw: bool = True) -> None:
    from drake_vs.graph import normalized_graphviz

    dot_text = normalized_graphviz(diagram)
    dot = shutil.which("dot") if draw else None
    if dot is None:
        section.text("Not drawn (--no-plot): the graph as DOT text (drake-vs graph SCENARIO draws it)." if not draw
                     else "Graphviz's dot is not installed (apt-get install graphviz): the graph as DOT text.")
        section.pre(dot_text)
        return
    svg = subprocess.run([dot, "-Tsvg"], input=dot_text, capture_output=True, text=True, check=True).stdout
    section.svg(svg, f"{diagram.get_name()}: {len(diagram.GetSystems())} systems")


def _frame_order(path: Path):
    order = {"frame_start": 0, "frame_middle": 1, "frame_end": 2}
    return order.get(path.stem, 3), path.name


def _size(path: Path) -> str:
    n = path.stat().st_size
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.1f} kB"


# ---------------------------------------------------------------------------- analyze

STABILITY_FIGURES = (("eigenvalues.png", "closed-loop eigenvalues at the goal"),
                     ("lyapunov.png", "V = ||e||^2 / 2 and its rate along the run"),
                     ("region.png", "region of attraction: how each initial pose ended"),
                     ("certified.png", "certified region of attraction near the goal, over the sampled starts"))


def write_stability_page(report, out: Path, written=()) -> Path:
    """Write ``out/index.html`` for ``drake-vs analyze`` (``report`` a StabilityReport)."""
    out = Path(out)
    data = report.to_json_dict()
    local = data["local"]
    page = Page(f"Stability of {data['scenario']}",
                subtitle=f"law {data.get('law', 'ibvs')}, depth mode {data['depth_mode']}, gain {data['gain']:g} 1/s, "
                         f"period {data['period']:g} s")
    local_verdict = local["verdict"] if "verdict" in local else f"not analysed: {local.get('reason', '')}"
    overview = {"local conditions": local_verdict, "run": data["lyapunov"]["run_verdict"],
                "V decreasing along the run": data["lyapunov"]["decreasing_everywhere"]}
    for key in ("continuous_linearization", "sampled_linearization", "arm_linearization"):
        if key in data:
            overview[f"{key.replace('_', ' ')}: stable"] = data[key]["stable"]
    page.section("Summary").key_values(overview)
    for key, title in (("local", "Local conditions at the goal"),
                       ("continuous_linearization", "Continuous closed loop linearized at the goal"),
                       ("sampled_linearization", "Sampled loop (one-period map)"),
                       ("arm_linearization", "Arm-level linearization"),
                       ("lyapunov", "Lyapunov function along the run")):
        if key in data:
            page.section(title).key_values({k.replace("_", " "): _compact(v) for k, v in data[key].items()})
    region = getattr(report, "region", None)
    if region is not None:
        section = page.section("Region of attraction",
                               f"{len(region.records)} runs on {region.processes} processes in {region.wall_time:.1f} s")
        rows = [[mode, f"{100 * region.fraction_converged(mode):.1f}%",
                 ", ".join(f"{k} {v}" for k, v in region.counts(mode).items())] for mode in region.spec.depth_modes]
        section.table(["depth mode", "converged", "classes"], rows)
    certified = data.get("certified_region_of_attraction")
    if certified:
        rows = []
        for mode, c in certified.items():
            if not c["certified"]:
                rows.append([mode, "none: " + c["why_not"], "-", "-"])
                continue
            lo, hi = c["depth_ratio_interval"]
            sweep = c.get("sampled_sweep")
            rows.append([mode, f"<= {c['max_roll_deg']:.1f} deg", f"[{lo:.3f}, {hi:.3f}]",
                         f"{sweep['inside']} of {sweep['total']} inside, {sweep['inside_converged']} converged"
                         if sweep else "-"])
        page.section("Certified region of attraction", "an SOS-certified Lyapunov sublevel set of the continuous "
                     "IBVS loop near the goal, checked on samples of the true loop").table(
            ["depth mode", "roll about the optical axis", "depth ratio", "sampled starts"], rows)
    figures = [(out / name, caption) for name, caption in STABILITY_FIGURES if (out / name).exists()]
    if figures:
        section = page.section("Figures")
        for path, caption in figures:
            section.figure(path, f"{path.name}: {caption}")
    files = [Path(p) for p in written] or sorted(p for p in out.iterdir() if p.is_file())
    page.section("Files").table(["file", "size"], [[p.name, _size(p)] for p in files if p.exists()])
    return page.write(out / "index.html")


# ---------------------------------------------------------------------------- compare

COMPARE_HEADER = ["law", "verdict", "t(||s - s*|| < 1e-3) s", "t(pose < 1 mm, 1 mrad) s", "path (m)",
                  "straight line (m)", "max depth (m)", "min margin (px)", "left image at (s)", "peak |v| (m/s)",
                  "peak |w| (rad/s)"]


def write_compare_page(comparison, out: Path, written=()) -> Path:
    """Write ``out/index.html`` for ``drake-vs compare`` (``comparison`` a
    :class:`drake_vs.compare.Comparison`): the per-law table, compare.png, the reasons, the files."""
    out = Path(out)
    runs = [run.figures for run in comparison.runs]
    page = Page(f"{comparison.scenario.name}: servo laws compared",
                subtitle=", ".join(f"{f.law}: {f.verdict}" for f in runs))
    page.section("Per law", "every law from the scenario's start; path of the camera centre in the target frame").table(
        COMPARE_HEADER, [[f.law, f.verdict, f.time_error_below_1e_3, f.time_pose_within_1mm_1mrad, f.path_length,
                          f.straight_line_distance, f.max_depth, f.min_image_margin_px, f.left_image_time,
                          f.peak_linear_speed, f.peak_angular_speed] for f in runs])
    figure = out / "compare.png"
    if figure.exists():
        page.section("Figure").figure(figure, "image trajectories per law, camera paths, error norms")
    page.section("Reasons").table(["law", "reason"], [[f.law, f.reason] for f in runs])
    files = [Path(p) for p in written] or sorted(p for p in out.iterdir() if p.is_file())
    page.section("Files").table(["file", "size"], [[p.name, _size(p)] for p in files if p.exists()])
    return page.write(out / "index.html")


def _compact(value):
    """Complex pairs [re, im] as 'a+bj'; long lists shortened."""
    if isinstance(value, list) and value and all(isinstance(v, list) and len(v) == 2 for v in value):
        value = [f"{re:.4g}" + (f"{im:+.3g}j" if abs(im) > 1e-9 else "") for re, im in value]
    if isinstance(value, list) and len(value) > 12:
        value = value[:12] + [f"... ({len(value)} in all)"]
    return value
