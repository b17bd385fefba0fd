"""``drake-vs compare``: the servo laws from the same start, side by side.

:func:`compare_laws` runs a scenario once per law (``controller.law`` set per run, every other
field as the scenario gives it) and measures each run (:class:`LawFigures`):

* the verdict and its reason;
* the first time ``||s - s*|| < 1e-3`` (the image error, normalized, comparable across laws)
  and the first time the camera is within 1 mm and 1 mrad of the desired pose (the true pose);
* the camera path length (the camera centre in the target frame O: the motion relative to the
  target, which is what moves in an eye-to-hand cell) against the straight-line distance from
  the start to the desired camera centre;
* the largest depth of a target point reached (retreat) against the largest initial depth;
* the smallest image margin in px of any point (distance to the nearest border of the true
  camera's image ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``; negative: the point left the image)
  and when it first became negative;
* the peak ``|v|`` (m/s) and ``|w|`` (rad/s) commanded.

:func:`write_comparison` writes ``compare.json`` (strict JSON), ``compare.md``, ``compare.png``
(the image trajectories per law side by side, the 3-D camera paths overlaid, the error norms)
and ``index.html``.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from drake_vs.run_log import first_time_below
from drake_vs.scenario import Scenario, ScenarioError, scenario_with
from drake_vs.scenario.controller import LAWS
from drake_vs.se3 import pose_vector_from_rigid_transform, rotation_matrix_from_quaternion
from drake_vs.strict_json import write_json

#: The pose counts as reached within these (m, rad).
POSE_TOLERANCE = (1e-3, 1e-3)
#: The image error counts as small below this (normalized units).
ERROR_THRESHOLD = 1e-3


@dataclass
class LawFigures:
    """What :func:`compare_laws` measures of one law's run (see the module docstring); times
    in s (None: never), lengths and depths in m, margins in px, speeds in m/s and rad/s."""

    law: str
    verdict: str
    reason: str
    final_time: float
    time_error_below_1e_3: float | None
    time_pose_within_1mm_1mrad: float | None
    final_translation_error: float
    final_rotation_error: float
    path_length: float
    straight_line_distance: float
    path_ratio: float | None
    max_depth: float
    initial_max_depth: float
    min_image_margin_px: float
    min_image_margin_time: float
    left_image_time: float | None
    peak_linear_speed: float
    peak_angular_speed: float


@dataclass
class LawRun:
    """One law's run: its figures and the arrays :func:`plot_comparison` draws."""

    figures: LawFigures
    t: np.ndarray
    pixels: np.ndarray  # (K, N, 2) true pixels
    camera_centre: np.ndarray  # (K, 3) p_OC, the camera centre in the target frame
    error_norm: np.ndarray  # (K,) ||s - s*||


@dataclass
class Comparison:
    scenario: Scenario
    runs: list[LawRun]
    desired_pixels: np.ndarray  # (N, 2) the true camera's pixels at the desired pose
    image_size: tuple[int, int]
    goal_centre: np.ndarray  # (3,) p_OC*

    def to_json_dict(self) -> dict:
        return {"scenario": self.scenario.name, "source": str(self.scenario.source),
                "thresholds": {"error_norm": ERROR_THRESHOLD, "pose_translation_m": POSE_TOLERANCE[0],
                               "pose_rotation_rad": POSE_TOLERANCE[1]},
                "laws": {run.figures.law: asdict(run.figures) for run in self.runs}}


def parse_laws(text: str) -> tuple[str, ...]:
    """``"ibvs,pbvs"`` -> ``("ibvs", "pbvs")``; an unknown or repeated law is a ScenarioError."""
    laws = tuple(x.strip() for x in text.split(",") if x.strip())
    unknown = [law for law in laws if law not in LAWS]
    if unknown or not laws:
        raise ScenarioError(f"--laws: unknown law(s) {', '.join(unknown) or '(none given)'}; expected a comma-"
                            f"separated list of {', '.join(LAWS)}")
    if len(set(laws)) != len(laws):
        raise ScenarioError(f"--laws: a law is given twice in '{text}'")
    return laws


def check_comparable(scenario: Scenario) -> None:
    """Refuse, with the reason, a scenario the laws cannot all drive."""
    robot = scenario.robot
    if robot is not None and not robot.resolved_rate:
        scenario.where("robot.control").fail(
            "compare runs each law through the resolved-rate loop; this scenario uses visual computed torque "
            "(an image-space law of its own), so only ibvs applies")


def image_margins(pixels: np.ndarray, width: int, height: int, depths: np.ndarray) -> np.ndarray:
    """(K, N) distance in px of each point's image to the nearest border of the image
    ``[-0.5, W - 0.5] x [-0.5, H - 0.5]`` (negative outside; -inf behind the camera)."""
    u, v = pixels[..., 0], pixels[..., 1]
    margin = np.minimum.reduce([u + 0.5, width - 0.5 - u, v + 0.5, height - 0.5 - v])
    return np.where(depths > 0, margin, -np.inf)


def true_pixels(log, intrinsics) -> np.ndarray:
    """(K, N, 2) the true camera's pixels of the target points from the logged poses."""
    pose_CO = log.pose_CO
    R = rotation_matrix_from_quaternion(pose_CO[:, :4])
    p_CP = np.einsum("kij,nj->kni", R, log.p_OP) + pose_CO[:, None, 4:]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = p_CP[..., :2] / p_CP[..., 2:3]
    return intrinsics.normalized_to_pixel(xy.reshape(-1, 2)).reshape(xy.shape)


def measure(result, law: str) -> LawRun:
    """The figures of one simulated run (a SimulationResult)."""
    log, summary, loop = result.log, result.summary, result.loop
    K = loop.intrinsics
    sampled = loop.sampled
    depths = log.depths
    pixels = true_pixels(log, K)
    margins = image_margins(pixels, K.width, K.height, depths)
    row_margin = margins.min(axis=1)
    k_min = int(np.argmin(row_margin))
    outside = np.flatnonzero(row_margin < 0)
    desired = pose_vector_from_rigid_transform(loop.geometry.X_CO_desired)
    pose_CO = log.pose_CO
    translation_error = np.linalg.norm(pose_CO[:, 4:] - desired[4:], axis=1)
    rotation_error = _rotation_angles(pose_CO[:, :4], desired[:4])
    within = np.flatnonzero((translation_error < POSE_TOLERANCE[0]) & (rotation_error < POSE_TOLERANCE[1]))
    centres = camera_centres_in_target(pose_CO)
    path = float(np.linalg.norm(np.diff(centres, axis=0), axis=1).sum())
    straight = float(np.linalg.norm(camera_centres_in_target(desired[None, :])[0] - centres[0]))
    figures = LawFigures(
        law=law, verdict=summary.verdict, reason=summary.reason, final_time=summary.final_time,
        time_error_below_1e_3=first_time_below(log.t, log.error_norm, ERROR_THRESHOLD, not sampled),
        time_pose_within_1mm_1mrad=float(log.t[within[0]]) if within.size else None,
        final_translation_error=float(translation_error[-1]), final_rotation_error=float(rotation_error[-1]),
        path_length=path, straight_line_distance=straight, path_ratio=path / straight if straight > 0 else None,
        max_depth=float(np.max(depths)), initial_max_depth=float(np.max(depths[0])),
        min_image_margin_px=float(row_margin[k_min]), min_image_margin_time=float(log.t[k_min]),
        left_image_time=float(log.t[outside[0]]) if outside.size else None,
        peak_linear_speed=float(np.linalg.norm(log.twist[:, :3], axis=1).max()),
        peak_angular_speed=float(np.linalg.norm(log.twist[:, 3:], axis=1).max()))
    return LawRun(figures, log.t, pixels, centres, log.error_norm)


def camera_centres_in_target(pose_CO: np.ndarray) -> np.ndarray:
    """(K, 3) p_OC, the camera centre in the target frame O, from pose vectors of O in C: the
    camera's path relative to the target (the same as in W for a static target, and what moves
    when the camera is fixed and the arm carries the target)."""
    R_CO = rotation_matrix_from_quaternion(pose_CO[:, :4])
    return -np.einsum("kji,kj->ki", R_CO, pose_CO[:, 4:])


def _rotation_angles(q, q_desired) -> np.ndarray:
    """Angles (rad) between each unit quaternion of q (K, 4) and q_desired (4)."""
    dot = np.abs(q @ q_desired) / (np.linalg.norm(q, axis=1) * np.linalg.norm(q_desired))
    return 2.0 * np.arccos(np.clip(dot, -1.0, 1.0))


def compare_laws(scenario: Scenario, laws=LAWS, progress=None) -> Comparison:
    """Run ``scenario`` once per law (see the module docstring).  ``progress(message)``, if
    given, is told when each law starts and how it ended."""
    from drake_vs.simulation import simulate

    check_comparable(scenario)
    runs = []
    for i, law in enumerate(laws):
        if progress is not None:
            progress(f"compare {scenario.name}: {law} ({i + 1}/{len(laws)}) ...")
        result = simulate(scenario_with(scenario, **{"controller.law": law}))
        run = measure(result, law)
        runs.append(run)
        if progress is not None:
            f = run.figures
            progress(f"compare {scenario.name}: {law}: {f.verdict} at t = {f.final_time:.3g} s "
                     f"(wall {result.summary.wall_time:.2g} s)")
    loop = result.loop
    K = loop.intrinsics
    desired = pose_vector_from_rigid_transform(loop.geometry.X_CO_desired)
    return Comparison(scenario, runs, K.normalized_to_pixel(_true_desired_features(loop)), (K.width, K.height),
                      camera_centres_in_target(desired[None, :])[0])


def _true_desired_features(loop) -> np.ndarray:
    X = loop.geometry.X_CO_desired
    p = (X.rotation().matrix() @ loop.point_camera.p_OP.T).T + X.translation()
    return p[:, :2] / p[:, 2:3]


# ----------------------------------------------------------------------------- outputs


def _fmt(x, digits=3) -> str:
    if x is None:
        return "never"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def markdown(comparison: Comparison) -> str:
    """compare.md: one row per law."""
    lines = [f"# {comparison.scenario.name}: servo laws compared", "",
             f"Scenario `{comparison.scenario.source}`; every law from the same start.", "",
             "| law | verdict | t(\\|\\|s - s*\\|\\| < 1e-3) s | t(pose < 1 mm, 1 mrad) s | path / straight line (m) "
             "| max depth (initial) m | min image margin px (at t s) | left the image at t s | peak \\|v\\| m/s "
             "| peak \\|w\\| rad/s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for run in comparison.runs:
        f = run.figures
        lines.append(
            f"| {f.law} | {f.verdict} | {_fmt(f.time_error_below_1e_3)} | {_fmt(f.time_pose_within_1mm_1mrad)} | "
            f"{f.path_length:.4g} / {f.straight_line_distance:.4g} | {f.max_depth:.4g} ({f.initial_max_depth:.4g}) | "
            f"{f.min_image_margin_px:.4g} ({f.min_image_margin_time:.3g}) | {_fmt(f.left_image_time)} | "
            f"{f.peak_linear_speed:.3g} | {f.peak_angular_speed:.3g} |")
    lines += ["", "Reasons:", ""]
    lines += [f"- **{run.figures.law}**: {run.figures.reason}" for run in comparison.runs]
    return "\n".join(lines) + "\n"


def plot_comparison(comparison: Comparison, path: Path) -> Path:
    """compare.png: a row of image trajectories (one panel per law), then the 3-D camera paths
    overlaid and the error norms."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = comparison.runs
    n = len(runs)
    W, H = comparison.image_size
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig = plt.figure(figsize=(4.0 * max(n, 2), 8.0))
    grid = fig.add_gridspec(2, max(n, 2))
    for i, run in enumerate(runs):
        ax = fig.add_subplot(grid[0, i])
        ax.add_patch(plt.Rectangle((-0.5, -0.5), W, H, fill=False, color="k", lw=1))
        for j in range(run.pixels.shape[1]):
            ax.plot(run.pixels[:, j, 0], run.pixels[:, j, 1], color=colors[j % len(colors)], lw=1)
            ax.plot(*run.pixels[0, j], "o", color=colors[j % len(colors)], ms=4)
        ax.plot(comparison.desired_pixels[:, 0], comparison.desired_pixels[:, 1], "k+", ms=9)
        f = run.figures
        ax.set_title(f"{f.law}: {f.verdict}", fontsize=10)
        ax.set_xlim(-0.25 * W, 1.25 * W)
        ax.set_ylim(1.25 * H, -0.25 * H)
        ax.set_aspect("equal")
        ax.set_xlabel("u (px)")
        if i == 0:
            ax.set_ylabel("v (px)")
    half = max(n, 2) // 2
    ax3 = fig.add_subplot(grid[1, :half], projection="3d")
    for i, run in enumerate(runs):
        c = run.camera_centre
        ax3.plot(c[:, 0], c[:, 1], c[:, 2], color=colors[i % len(colors)], label=run.figures.law)
        ax3.scatter(*c[0], color=colors[i % len(colors)], s=10)
    goal = comparison.goal_centre
    ax3.scatter(*goal, color="k", marker="x", s=30, label="desired")
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.set_title("camera paths in the target frame (p_OC)", fontsize=10)
    ax3.legend(fontsize=8)
    ax = fig.add_subplot(grid[1, half:])
    for i, run in enumerate(runs):
        ax.semilogy(run.t, np.maximum(run.error_norm, 1e-16), color=colors[i % len(colors)], label=run.figures.law)
    ax.axhline(ERROR_THRESHOLD, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("||s - s*|| (normalized)")
    ax.set_title("image error", fontsize=10)
    ax.legend(fontsize=8)
    fig.suptitle(f"{comparison.scenario.name}: the laws from the same start")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def write_comparison(comparison: Comparison, out: Path, plot: bool = True) -> list[Path]:
    """compare.json, compare.md, compare.png (unless ``plot`` is False) and index.html in ``out``."""
    from drake_vs.report_pages import write_compare_page

    out = Path(out)
    written = [out / "compare.json", out / "compare.md"]
    write_json(written[0], comparison.to_json_dict())
    text = markdown(comparison)
    written[1].write_text(text)
    if plot:
        written.append(plot_comparison(comparison, out / "compare.png"))
    written.append(write_compare_page(comparison, out, written))
    return written


def stderr_progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
