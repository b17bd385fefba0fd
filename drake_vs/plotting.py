"""The textbook panels of a visual-servoing run, written to plot.png.

1. feature trajectories in the image plane (pixels), start (o), end (x) and desired (+);
2. the scene in 3-D (world frame W): camera path, start and end frames, end frustum, target;
3. the camera path close up (coloured by time), with its frames and the rays to the target
   (panels 2 and 3: :mod:`drake_vs.plot_scene`);
4. the commanded camera twist over time;
5. the feature errors over time (and ||s - s*|| on a log scale).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_vs.intrinsics import CameraIntrinsics  # noqa: E402
from drake_vs.plot_scene import draw_camera_path, draw_scene  # noqa: E402
from drake_vs.run_log import TWIST_COLUMNS, RunLog  # noqa: E402


def plot_run(log: RunLog, intrinsics: CameraIntrinsics, path: Path, title: str = "") -> None:
    """Write the five-panel figure of a run to ``path`` (PNG)."""
    fig = plt.figure(figsize=(18, 10))
    grid = fig.add_gridspec(2, 6)
    if title:
        fig.suptitle(title)
    n = log.num_points
    colors = plt.cm.tab10(np.arange(n) % 10)

    ax = fig.add_subplot(grid[0, 0:2])
    uv = log.pixels.reshape(len(log.t), n, 2)
    uv_star = intrinsics.normalized_to_pixel(log.desired_features.reshape(n, 2))
    for i in range(n):
        ax.plot(uv[:, i, 0], uv[:, i, 1], color=colors[i], lw=1.2, label=f"point {i}")
        ax.plot(uv[0, i, 0], uv[0, i, 1], "o", color=colors[i], mfc="none")
        ax.plot(uv[-1, i, 0], uv[-1, i, 1], "x", color=colors[i])
        ax.plot(uv_star[i, 0], uv_star[i, 1], "+", color="k", ms=10)
    ax.add_patch(plt.Rectangle((-0.5, -0.5), intrinsics.width, intrinsics.height, fill=False, ls="--", color="gray"))
    ax.set_xlim(-0.5 - 0.05 * intrinsics.width, intrinsics.width * 1.05)
    ax.set_ylim(intrinsics.height * 1.05, -0.5 - 0.05 * intrinsics.height)  # v grows downwards
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title("image features (o start, x end, + desired)")
    ax.legend(fontsize=7, loc="best")

    draw_scene(fig.add_subplot(grid[0, 2:4], projection="3d"), log, intrinsics)
    draw_camera_path(fig.add_subplot(grid[0, 4:6], projection="3d"), log)

    ax = fig.add_subplot(grid[1, 0:3])
    for j, name in enumerate(TWIST_COLUMNS):
        style = "-" if j < 3 else "--"
        unit = "m/s" if j < 3 else "rad/s"
        ax.step(log.t, log.twist[:, j], style, where="post", label=f"{name} ({unit})", lw=1.2)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("camera twist in C")
    ax.set_title("commanded camera twist [v; w]")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(grid[1, 3:6])
    e = log.error
    for i in range(n):
        ax.plot(log.t, e[:, 2 * i], "-", color=colors[i], lw=1, label=f"x{i} - x{i}*")
        ax.plot(log.t, e[:, 2 * i + 1], "--", color=colors[i], lw=1, label=f"y{i} - y{i}*")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("feature error (normalized)")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    norm = np.maximum(log.error_norm, 1e-300)
    ax2.semilogy(log.t, norm, color="k", lw=1.8, label="||s - s*||")
    ax2.set_ylabel("||s - s*|| (log)")
    ax.set_title("feature errors")
    ax.legend(fontsize=6, ncol=2, loc="upper right")
    ax2.legend(fontsize=7, loc="lower left")

    fig.tight_layout(rect=(0, 0, 1, 0.96))  # room for the title
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_joints(log: RunLog, path: Path, joint_limits=None, torque_limits=None, title: str = "") -> None:
    """Joint positions (deg), velocities (deg/s) and torques (N m) over time, with limits."""
    cols = log.extra_columns
    n = sum(1 for k in cols if k.startswith("q") and k[1:].isdigit())
    if n == 0:
        return
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    colors = plt.cm.tab10(np.arange(n) % 10)
    for j in range(n):
        axes[0].plot(log.t, np.degrees(cols[f"q{j}"]), color=colors[j], label=f"joint {j + 1}")
        axes[1].plot(log.t, np.degrees(cols[f"qdot{j}"]), color=colors[j])
        if f"qdot_cmd{j}" in cols:
            axes[1].step(log.t, np.degrees(cols[f"qdot_cmd{j}"]), where="post", color=colors[j], ls=":", lw=0.8)
        axes[2].plot(log.t, cols[f"tau{j}"], color=colors[j])
        if torque_limits is not None:
            axes[2].axhline(torque_limits[j], color=colors[j], ls="--", lw=0.6)
            axes[2].axhline(-torque_limits[j], color=colors[j], ls="--", lw=0.6)
    if joint_limits is not None:
        span = np.degrees(np.array([[cols[f"q{j}"].min(), cols[f"q{j}"].max()] for j in range(n)]))
        for j in range(n):
            for limit in np.degrees(joint_limits[j]):
                if span[j, 0] - 20 < limit < span[j, 1] + 20:  # only limits near the motion
                    axes[0].axhline(limit, color=colors[j], ls="--", lw=0.6)
    axes[0].set_ylabel("q (deg)")
    axes[1].set_ylabel("qdot (deg/s)  (dotted: IK command)")
    axes[2].set_ylabel("torque (N m)  (dashed: limits)")
    axes[2].set_xlabel("t (s)")
    axes[0].legend(fontsize=7, ncol=3)
    for ax in axes:
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
