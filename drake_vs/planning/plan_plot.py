"""plan.png in the layout of seed 001's Fig. 6.5, with its conventions: demonstrations thin
solid (one line style per demonstration), references thick dashed, plans thick solid; start
= square, end = cross; image panels boxed, in pixels (v downwards).

(a) the demonstrated object paths in 3-D (camera frame C), with the object's features at the
    start and end of the first demonstration, and the planned path;
(b) the demonstrations' feature paths in the image;
(c) the Kalman references (dashed) against the plan (thick), with the field-of-view bounds;
(d) the planned object velocity against the reference velocity.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

STYLES = ["-", "--", ":", "-.", (0, (5, 1)), (0, (1, 1)), (0, (3, 1, 1, 1))]


def _image_axes(ax, plan, title):
    K = plan.workcell.intrinsics
    ax.add_patch(plt.Rectangle((-0.5, -0.5), K.width, K.height, fill=False, color="k", lw=1.5))
    margin = plan.config.image_margin_px if plan.config else None
    if margin:
        ax.add_patch(plt.Rectangle((-0.5 + margin, -0.5 + margin), K.width - 2 * margin, K.height - 2 * margin,
                                   fill=False, color="gray", ls=":", lw=1.0, label="field-of-view bound"))
    ax.set_xlim(-0.5 - 0.08 * K.width, K.width * 1.08)
    ax.set_ylim(K.height * 1.08, -0.5 - 0.12 * K.height)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title, fontsize=10)
    for spine in ax.spines.values():
        spine.set_linewidth(2.0)


def _ends(ax, xy, color):
    ax.plot(*xy[0], "s", color=color, mfc="none", ms=6)
    ax.plot(*xy[-1], "x", color=color, ms=7)


def _panel_demonstrations_3d(ax, plan, demos):
    if demos is not None:
        for m in range(demos.num_demonstrations):
            p = demos.p_CO[m]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color="k", lw=0.8, ls=STYLES[m % len(STYLES)], label=f"demo {m}")
            ax.scatter(*p[0], marker="s", color="k", facecolors="none")
            ax.scatter(*p[-1], marker="x", color="k")
        if plan.workcell is not None:
            for k in (0, -1):
                P = demos.p_CO[0, k] + plan.workcell.points_O @ demos.R_CO[0, k].T
                ax.scatter(P[:, 0], P[:, 1], P[:, 2], color="C2", s=8)
                for axis, c in zip(demos.R_CO[0, k].T, ("r", "g", "b")):
                    ax.quiver(*demos.p_CO[0, k], *(0.03 * axis), color=c, lw=1.0)
    ax.plot(*plan.p_CO.T, color="C3", lw=2.5, label="plan")
    ax.set_xlabel("x_C (m)")
    ax.set_ylabel("y_C (m)")
    ax.set_zlabel("z_C (m)")
    ax.set_title("(a) demonstrated object paths (camera frame)", fontsize=10)
    ax.legend(fontsize=7)


def _panel_demonstrated_images(ax, plan, demos, colors):
    _image_axes(ax, plan, "(b) demonstrated feature paths")
    if demos is None:
        return
    for m in range(demos.num_demonstrations):
        for i in range(plan.num_points):
            uv = demos.features[m, :, i]
            ax.plot(uv[:, 0], uv[:, 1], color=colors[i], lw=0.8, ls=STYLES[m % len(STYLES)])
            _ends(ax, uv, colors[i])


def _panel_plan_image(ax, plan, colors):
    _image_axes(ax, plan, "(c) Kalman references (dashed) and plan (thick)")
    for i in range(plan.num_points):
        ax.plot(*plan.reference_features[:, i].T, color=colors[i], lw=1.8, ls="--")
        ax.plot(*plan.features[:, i].T, color=colors[i], lw=2.8, label=f"feature {i}")
        _ends(ax, plan.features[:, i], colors[i])
    ax.legend(fontsize=7, loc="lower right")


def _panel_velocity(ax, plan):
    labels = ["$\\upsilon_x$", "$\\upsilon_y$", "$\\upsilon_z$", "$\\omega_x$", "$\\omega_y$", "$\\omega_z$"]
    for j in range(6):
        unit = " (m/s)" if j < 3 else " (rad/s)"
        ax.step(plan.t, plan.twists[:, j], where="post", lw=2.2, color=f"C{j}", label=labels[j] + unit)
        ax.plot(plan.t, plan.reference_twists[:, j], lw=1.2, ls="--", color=f"C{j}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("object velocity in C")
    ax.set_title("(d) planned object velocity (thick) and reference (dashed)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)


def plot_plan(plan, path: str | Path) -> Path:
    """Write the four panels of ``plan`` to ``path`` (the demonstrations' panels need the
    in-memory reference of a plan just made; a loaded plan leaves them empty)."""
    demos = plan.reference.aligned if plan.reference is not None else None
    colors = plt.cm.tab10(np.arange(plan.num_points) % 10)
    fig = plt.figure(figsize=(14, 10.5))
    fig.suptitle(f"plan: {plan.num_steps} steps of {plan.period * 1e3:.1f} ms, {plan.solver}", fontsize=11)
    _panel_demonstrations_3d(fig.add_subplot(2, 2, 1, projection="3d"), plan, demos)
    _panel_demonstrated_images(fig.add_subplot(2, 2, 2), plan, demos, colors)
    _panel_plan_image(fig.add_subplot(2, 2, 3), plan, colors)
    _panel_velocity(fig.add_subplot(2, 2, 4), plan)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
