"""What a tracking run (a planning scenario that executes its plan) measured, and tracking.png in
the layout of seed 001's Fig. 6.10.

Image errors are pixels: the measured features through the controller's (believed) intrinsics
minus the tracked path xi(t) (the log's ``xi_u*``, ``xi_v*`` columns: the plan's pixels, or the
raw Kalman reference's).  Object position errors are the object's position in the camera frame
(``p_CO``, the true one) minus the tracked path's position at the same time (the plan's
``p_CO``, or the reference's, linearly interpolated and held after the end), in metres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _tracked(tracking):
    plan = tracking.plan
    if tracking.source == "plan":
        return plan.features, plan.p_CO, plan.twists
    return plan.reference_features, plan.reference_p_CO, plan.reference_twists


def image_errors(log) -> tuple[np.ndarray, np.ndarray]:
    """``(pixels (K, N, 2), errors (K, N, 2))``: measured pixels and their error against xi(t)."""
    cols, K, n = log.extra_columns, len(log.t), log.num_points
    xi = np.stack([np.column_stack([cols[f"xi_u{i}"], cols[f"xi_v{i}"]]) for i in range(n)], axis=1)
    pixels = log.pixels.reshape(K, n, 2)
    return pixels, pixels - xi


def planned_positions(tracking, t: np.ndarray) -> np.ndarray:
    """(K, 3) the tracked path's object position in C at times ``t`` (held after its end)."""
    plan_t = tracking.plan.t
    p = _tracked(tracking)[1]
    return np.column_stack([np.interp(t, plan_t, p[:, j]) for j in range(3)])


def tracking_metrics(loop, log) -> dict:
    """The tracking figures of a run (summary.json's ``tracking``): pixels (px) and metres.

    ``rms_px``: RMS over the samples up to the plan's end of every coordinate's error;
    ``max_px`` the largest feature error (``max_n ||e_n||``) up to the plan's end; ``final_px``
    the largest at the last sample; ``final_position_error_m`` ``||p_CO - p_plan(end)||`` at the
    last sample; ``rms_position_error_m`` over the plan; ``lowest_margin_px``: the smallest
    distance of a measured feature to the image border (negative: it left the image)."""
    tracking = loop.tracking
    pixels, errors = image_errors(log)
    norms = np.linalg.norm(errors, axis=2).max(axis=1)
    during = log.t <= tracking.end_time + 1e-9
    position_errors = log.p_CO - planned_positions(tracking, log.t)
    K = loop.believed_intrinsics
    margins = np.minimum.reduce([pixels[..., 0] + 0.5, K.width - 0.5 - pixels[..., 0],
                                 pixels[..., 1] + 0.5, K.height - 0.5 - pixels[..., 1]])
    at_end = int(np.searchsorted(log.t, tracking.end_time + 1e-9)) - 1
    return {
        "source": tracking.source,
        "plan_end_s": tracking.end_time,
        "gains_per_s": list(tracking.gains),
        "switch_fraction": tracking.switch_fraction,
        "rms_px": float(np.sqrt(np.mean(errors[during] ** 2))) if during.any() else float("nan"),
        "max_px": float(norms[during].max()) if during.any() else float("nan"),
        "at_plan_end_px": float(norms[at_end]) if at_end >= 0 else float("nan"),
        "final_px": float(norms[-1]),
        "rms_position_error_m": float(np.sqrt(np.mean(np.sum(position_errors[during] ** 2, axis=1))))
        if during.any() else float("nan"),
        "final_position_error_m": float(np.linalg.norm(position_errors[-1])),
        "final_position_error_xyz_m": position_errors[-1].tolist(),
        "lowest_margin_px": float(margins.min()),
        "tracked_until_plan_end": bool(log.t[-1] >= tracking.end_time - 1e-9),
        **_true_image_errors(loop, log, during),
    }


def _true_image_errors(loop, log, during) -> dict:
    """A rendered run's image errors of the true projections (the point camera's record, log
    columns ``x_true*``, ``y_true*``) rather than of the dot tracker's measurements."""
    cols, n = log.extra_columns, log.num_points
    if "x_true0" not in cols:
        return {}
    true = np.stack([np.column_stack([cols[f"x_true{i}"], cols[f"y_true{i}"]]) for i in range(n)], axis=1)
    xi = np.stack([np.column_stack([cols[f"xi_u{i}"], cols[f"xi_v{i}"]]) for i in range(n)], axis=1)
    errors = loop.believed_intrinsics.normalized_to_pixel(true) - xi
    norms = np.linalg.norm(errors, axis=2).max(axis=1)
    return {"true_rms_px": float(np.sqrt(np.mean(errors[during] ** 2))) if during.any() else float("nan"),
            "true_final_px": float(norms[-1])}


def format_tracking(metrics: dict) -> str:
    """One line for the terminal."""
    m = metrics
    return (f"tracking   {m['source']} ({m['plan_end_s']:.2f} s): RMS {m['rms_px']:.3f} px, max {m['max_px']:.3f} px "
            f"during the plan; final {m['final_px']:.3f} px, object {m['final_position_error_m'] * 1e3:.3f} mm from "
            f"the plan's end; lowest margin to the image border {m['lowest_margin_px']:.1f} px")


def _angular_rates(theta_u: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(K-1, 3) ``theta_u(R_k+1 R_k^T) / dt``: the angular velocity in C over each interval."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec(theta_u)
    return (R[1:] * R[:-1].inv()).as_rotvec() / np.diff(t)[:, None]


def plot_tracking(result, path: Path) -> Path:
    """tracking.png: (a) desired (dashed) against tracked (solid) image paths, boxed, in pixels
    (dotted: the plan's field-of-view bound);
    (b) u and (c) v errors per feature; (d) x/y/z object position errors; (e) linear and (f)
    angular object velocity in C, tracked (finite differences of the logged pose) against the
    planned twist (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    loop, log = result.loop, result.log
    tracking = loop.tracking
    K = loop.believed_intrinsics
    pixels, errors = image_errors(log)
    desired_pixels, _, twists = _tracked(tracking)
    t, n = log.t, log.num_points
    colors = plt.cm.tab10(np.arange(n) % 10)
    fig, axes = plt.subplots(2, 3, figsize=(17, 9.5))
    metrics = tracking_metrics(loop, log)
    fig.suptitle(f"{result.summary.scenario}: tracking the {tracking.source} ({result.summary.verdict}); "
                 f"RMS {metrics['rms_px']:.3f} px during the plan, final {metrics['final_px']:.3f} px, "
                 f"{metrics['final_position_error_m'] * 1e3:.2f} mm", fontsize=11)

    ax = axes[0, 0]
    ax.add_patch(plt.Rectangle((-0.5, -0.5), K.width, K.height, fill=False, color="k", lw=1.5))
    margin = tracking.plan.config.image_margin_px if tracking.plan.config is not None else None
    if margin:  # the plan's field of view (I-3)
        ax.add_patch(plt.Rectangle((-0.5 + margin, -0.5 + margin), K.width - 2 * margin, K.height - 2 * margin,
                                   fill=False, color="gray", ls=":", lw=1.0))
    for i in range(n):
        ax.plot(desired_pixels[:, i, 0], desired_pixels[:, i, 1], "--", color=colors[i], lw=2.0)
        ax.plot(pixels[:, i, 0], pixels[:, i, 1], "-", color=colors[i], lw=1.0, label=f"feature {i}")
        ax.plot(*pixels[0, i], "s", color=colors[i], mfc="none", ms=6)
        ax.plot(*pixels[-1, i], "x", color=colors[i], ms=7)
    ax.set_xlim(-0.5 - 0.08 * K.width, K.width * 1.08)
    ax.set_ylim(K.height * 1.08, -0.5 - 0.12 * K.height)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(f"(a) desired {tracking.source} (dashed) and tracked paths (square start, cross end)", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    for spine in ax.spines.values():
        spine.set_linewidth(2.0)

    for ax, j, name in ((axes[0, 1], 0, "u"), (axes[0, 2], 1, "v")):
        for i in range(n):
            ax.plot(t, errors[:, i, j], color=colors[i], lw=1.0, label=f"feature {i}")
        ax.axvline(tracking.end_time, color="gray", ls=":", lw=1.0)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"{name} - {name}_desired (px)")
        ax.set_title(f"({'b' if j == 0 else 'c'}) {name} error per feature (dotted: the plan's end)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 1].legend(fontsize=7, loc="best")

    ax = axes[1, 0]
    position_errors = (log.p_CO - planned_positions(tracking, t)) * 1e3
    for j, axis in enumerate("xyz"):
        ax.plot(t, position_errors[:, j], lw=1.2, label=axis)
    ax.axvline(tracking.end_time, color="gray", ls=":", lw=1.0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("p_CO - p_desired (mm)")
    ax.set_title("(d) object position error in C", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    plan_t = tracking.plan.t
    mid = 0.5 * (t[1:] + t[:-1]) if len(t) > 1 else t
    linear = np.diff(log.p_CO, axis=0) / np.diff(t)[:, None] if len(t) > 1 else np.zeros((0, 3))
    angular = _angular_rates(log.theta_u_CO, t) if len(t) > 1 else np.zeros((0, 3))
    for ax, measured, planned, unit, label in ((axes[1, 1], linear, twists[:, :3], "m/s", "(e) linear"),
                                                (axes[1, 2], angular, twists[:, 3:], "rad/s", "(f) angular")):
        for j, axis in enumerate("xyz"):
            ax.plot(mid, measured[:, j], color=f"C{j}", lw=1.0, label=f"{axis} tracked")
            ax.step(plan_t, planned[:, j], where="post", color=f"C{j}", ls="--", lw=1.5, label=f"{axis} desired")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(unit)
        ax.set_title(f"{label} object velocity in C: tracked (finite differences) and desired (dashed)", fontsize=9)
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
