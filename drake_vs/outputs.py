"""Write a run's results folder: log.csv, summary.json, plot.png, replay.html, index.html."""

from __future__ import annotations

from pathlib import Path

from drake_vs.simulation import SimulationResult


def write_results(result: SimulationResult, out: Path, plot: bool = True, replay: bool = True,
                  page: bool = True) -> list[Path]:
    """Write the results of a run into folder ``out`` (created); returns the files written:
    log.csv, summary.json, the plots (``plot``), replay.html (``replay``: the run in Meshcat,
    offline) and index.html (``page``: one page with all of it; its diagram drawn by Graphviz
    only with ``plot``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    result.log.write_csv(out / "log.csv")
    written.append(out / "log.csv")
    result.summary.write_json(out / "summary.json")
    written.append(out / "summary.json")
    if plot:  # matplotlib (~0.45 s to import) only when a plot is written
        from drake_vs.camera_frames import save_camera_frames
        from drake_vs.plotting import plot_joints, plot_run

        s = result.summary
        title = f"{s.scenario}: {s.verdict} at t = {s.final_time:.2f} s (||s - s*|| = {s.final_error_norm:.2e})"
        plot_run(result.log, result.loop.believed_intrinsics, out / "plot.png", title=title)
        written.append(out / "plot.png")
        robot = result.loop.robot
        if robot is not None:
            plot_joints(result.log, out / "joints.png", robot.arm.joint_limits, robot.torque_limits, title=title)
            written.append(out / "joints.png")
        if result.loop.tracking is not None:  # drake_vs.tracking_report: seed Fig. 6.10's layout
            from drake_vs.tracking_report import plot_tracking

            written.append(plot_tracking(result, out / "tracking.png"))
        written += save_camera_frames(result, out)
    if replay:  # drake_vs.meshcat_view
        from drake_vs.meshcat_view import write_replay

        written.append(write_replay(result, out / "replay.html"))
    if page:  # drake_vs.report_pages
        from drake_vs.report_pages import write_run_page

        written.append(write_run_page(result, out, written, draw_diagram=plot))
    return written


def format_summary(result: SimulationResult) -> str:
    """A few lines for the terminal."""
    s = result.summary
    lines = [
        f"scenario   {s.scenario}  ({result.scenario.source})",
        f"verdict    {s.verdict}: {s.reason}",
        f"time       stopped at t = {s.final_time:.3f} s; ||e|| < 1e-3 at "
        f"{_fmt_time(s.time_error_below_1e_3)}, < 1e-6 at {_fmt_time(s.time_error_below_1e_6)}",
        f"final      ||s - s*|| = {s.final_error_norm:.3e}; pose error {s.final_translation_error:.3e} m, "
        f"{s.final_rotation_error:.3e} rad",
        f"cost       {s.wall_time * 1e3:.1f} ms wall for {s.final_time:.2f} s simulated; {s.integrator_steps} steps "
        + (f"({s.integrator}, accuracy {s.accuracy:g})" if result.loop.diagram.num_continuous_states() else
           "(all-discrete diagram: no integration)") + f", {s.rows} log rows",
    ]
    if s.extra.get("robot"):
        e = s.extra
        lines.append(
            f"robot      {e['robot']} {e['mount']}, {e['control']}, {e['plant']} plant; joint limits hit: "
            f"{e['joint_limits_hit'] or 'none'}; torque limits hit: {e['torque_limits_hit'] or 'none'}")
    if s.extra.get("law"):
        e = s.extra
        line = f"law        {e['law']}" + (f" ({e['pose_source']} pose)" if "pose_source" in e else "")
        norm = e["final_law_error_norm"]
        line += f"; final ||e|| of the law = {'none (the law could not act)' if norm is None else f'{norm:.3e}'}"
        estimate = e.get("pose_estimate")
        if estimate:
            rms = estimate["final_reprojection_rms_px"]
            line += (f"; pose estimate: final RMS {'invalid' if rms is None else f'{rms:.3g} px'}, "
                     f"{estimate['invalid_rows']} invalid rows")
        lines.append(line)
    if s.extra.get("tracking"):
        from drake_vs.tracking_report import format_tracking

        lines.append(format_tracking(s.extra["tracking"]))
    return "\n".join(lines)


def _fmt_time(t):
    return "never" if t is None else f"{t:.3f} s"
