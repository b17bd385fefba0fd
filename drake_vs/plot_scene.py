"""The 3-D panels of plot.png: the scene (camera path, start and end camera frames, the end
frustum, the target) and a close-up of the camera's path (of the target's, when the target
is what moves: eye-to-hand).

Both keep an equal scale on the three axes (metres in the world frame W) so frames and
distances look as they are.  The scene panel's box is fitted to its contents axis by axis
(``set_box_aspect``), and both panels look along the normal of the plane the drawn points
spread least across (their smallest principal direction), so the motion is seen face-on
rather than end-on.  In the default demo the camera moves about 10 cm while the target is
50 cm away: the scene shows where it moved, the close-up how.
"""

from __future__ import annotations

import numpy as np

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.run_log import RunLog
from drake_vs.scene_geometry import frame_axes, frustum_corners_C, target_depth, transform

AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")  # x, y, z of a frame
PATH_COLOR = "0.3"  # dark grey: not one of the axes' colours


def draw_scene(ax, log: RunLog, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Camera path, start and end frames, the end pose's frustum (drawn about as wide as the
    target) and rays to the target points, and the target points (start and end when it
    moves).  Returns the points the box was fitted to: the path and the target."""
    p = log.pose_WC[:, 4:]
    targets = [transform(log.pose_WO[-1], log.p_OP)]
    moving = np.ptp(log.pose_WO[:, 4:], axis=0).max() > 1e-9
    if moving:
        targets.append(transform(log.pose_WO[0], log.p_OP))
        ax.plot(*log.pose_WO[:, 4:].T, color="C1", lw=1.5, label="target path")
        ax.scatter(*targets[1].T, color="gray", marker="s", s=14, depthshade=False, label="target (start)")
    ax.scatter(*targets[0].T, color="k", marker="s", s=14, depthshade=False,
               label="target" + (" (end)" if moving else ""))
    ax.plot(*p.T, color=PATH_COLOR, lw=2.5, label="camera path")
    for tip in targets[0]:
        ax.plot(*np.c_[p[-1], tip], color="gray", ls="--", lw=0.6)
    points = np.vstack([p, *targets])
    size = float(np.ptp(points, axis=0).max())
    depth = target_depth(log.pose_WC[-1], log.pose_WO[-1])
    if depth > 0:  # a frustum about as wide as the target, pointing at it
        width_at_depth = float(np.ptp(frustum_corners_C(intrinsics, 1.0)[:, 0]))
        target_width = float(np.ptp(log.p_OP, axis=0).max()) or 0.1 * size
        _draw_frustum(ax, log.pose_WC[-1], intrinsics, min(depth, 0.6 * target_width / width_at_depth))
    camera_fixed = np.ptp(log.pose_WC, axis=0).max() < 1e-9
    for k, label in (((0, "camera (fixed)"),) if camera_fixed else ((0, "start"), (-1, "end"))):
        _draw_frame(ax, log.pose_WC[k], 0.12 * size, label)
    _fit_box(ax, points, tight=True)
    _look_face_on(ax, points)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("scene (W): path, frames, end frustum and rays, target", fontsize=10)
    return points


def draw_camera_path(ax, log: RunLog) -> np.ndarray:
    """The path of what moves (the camera; the target when it moves more, as in eye-to-hand)
    coloured by time, its start and end frames, the optical axis along the way (camera), and
    the rays from the end pose towards the other end (cut at the box, with the distance
    written).  Returns the points the box was fitted to."""
    target_moves = np.ptp(log.pose_WO[:, 4:], axis=0).max() > np.ptp(log.pose_WC[:, 4:], axis=0).max()
    poses = log.pose_WO if target_moves else log.pose_WC
    p = poses[:, 4:]
    radius = 0.5 * max(float(np.ptp(p, axis=0).max()), 1e-3)
    ax.plot(*p.T, color=PATH_COLOR, lw=1.0, alpha=0.6)
    points = ax.scatter(*p.T, c=log.t, cmap="viridis", s=6, depthshade=False)
    ax.figure.colorbar(points, ax=ax, shrink=0.6, pad=0.15, label="t (s)")
    for k, label in ((0, "start"), (-1, "end")):
        _draw_frame(ax, poses[k], 0.5 * radius, label)
    if not target_moves:
        for k in np.linspace(0, len(log.t) - 1, min(8, len(log.t))).astype(int)[1:-1]:
            origin, tips = frame_axes(poses[k], 0.3 * radius)
            ax.plot(*np.c_[origin, tips[2]], color=AXIS_COLORS[2], lw=0.8, alpha=0.7)  # optical axis
    if target_moves:  # from the object's points to the fixed camera
        ends, origins = np.tile(log.pose_WC[-1, 4:], (log.num_points, 1)), transform(log.pose_WO[-1], log.p_OP)
        ax.scatter(*origins.T, color="k", marker="s", s=10, depthshade=False)
    else:  # from the camera to the target's points
        ends, origins = transform(log.pose_WO[-1], log.p_OP), np.tile(p[-1], (log.num_points, 1))
    rays = ends - origins
    distance = np.linalg.norm(rays, axis=1)
    reach = np.minimum(distance, 0.8 * radius)[:, None] * rays / np.maximum(distance, 1e-12)[:, None]
    for origin, tip in zip(origins, origins + reach):
        ax.plot(*np.c_[origin, tip], color="gray", ls="--", lw=0.8)
    other = "camera" if target_moves else "target"
    ax.text(*(origins + reach).mean(axis=0), f"to {other}\n{distance.mean():.2f} m", fontsize=7, color="dimgray")
    box = np.vstack([p, p - 0.2 * radius, p + 0.2 * radius])
    _fit_box(ax, box, tight=False, zoom=1.15)
    _look_face_on(ax, np.vstack([p, origins + reach]))
    what = "target path (the camera is fixed)" if target_moves else "camera path"
    ax.set_title(f"{what}, close-up ({2 * radius * 100:.3g} cm across)", fontsize=10)
    return box


def _draw_frame(ax, pose, length: float, label: str) -> None:
    origin, tips = frame_axes(pose, length)
    for tip, color in zip(tips, AXIS_COLORS):
        ax.plot(*np.c_[origin, tip], color=color, lw=2)
    ax.text(*origin, f" {label}", fontsize=8)


def _draw_frustum(ax, pose_WC, intrinsics: CameraIntrinsics, depth: float) -> np.ndarray:
    corners = transform(pose_WC, frustum_corners_C(intrinsics, depth))
    apex = np.asarray(pose_WC, dtype=float)[4:]
    for c in corners:
        ax.plot(*np.c_[apex, c], color="C2", lw=0.8)
    ring = np.vstack([corners, corners[:1]])
    ax.plot(*ring.T, color="C2", lw=0.8, label="frustum (end)")
    return corners


def _fit_box(ax, points: np.ndarray, tight: bool, zoom: float = 1.0) -> None:
    """Equal-scale limits around ``points``: per-axis extents (``tight``) or a cube."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center, extent = 0.5 * (lo + hi), (hi - lo) * 1.1
    largest = max(float(extent.max()), 1e-3)
    extent = np.maximum(extent, 0.4 * largest) if tight else np.full(3, largest)
    ax.set_xlim(center[0] - extent[0] / 2, center[0] + extent[0] / 2)
    ax.set_ylim(center[1] - extent[1] / 2, center[1] + extent[1] / 2)
    ax.set_zlim(center[2] - extent[2] / 2, center[2] + extent[2] / 2)
    ax.set_box_aspect(extent, zoom=zoom)
    ax.set_xlabel("x_W (m)", fontsize=8)
    ax.set_ylabel("y_W (m)", fontsize=8)
    ax.set_zlabel("z_W (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.locator_params(nbins=4)


def _look_face_on(ax, points: np.ndarray) -> None:
    """Look along the points' smallest principal direction (from above, at 15 to 45 degrees
    of elevation so the view stays 3-D), so the spread they have shows."""
    centred = points - points.mean(axis=0)
    if len(points) < 3 or not np.any(centred):
        return
    normal = np.linalg.svd(centred, full_matrices=False)[2][-1]
    if normal[2] < 0:
        normal = -normal
    elevation = np.degrees(np.arcsin(np.clip(normal[2], -1.0, 1.0)))
    azimuth = np.degrees(np.arctan2(normal[1], normal[0]))
    ax.view_init(elev=min(max(elevation, 15.0), 45.0), azim=azimuth)
