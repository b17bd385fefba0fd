"""Batched free cameras and their ideal projection: B runs of the free-camera loop in one state
vector, for sweeps (:mod:`drake_vs.studies.batched`).

.. pydrake_system::

    name: BatchedFreeCamera
    input_ports:
    - camera_twist
    - active
    output_ports:
    - camera_pose

.. pydrake_system::

    name: BatchedPointCamera
    input_ports:
    - camera_pose
    output_ports:
    - features
    - depths
    - visible

``BatchedFreeCamera`` is B copies of :class:`~drake_vs.systems.free_camera.FreeCamera` with the
exact zero-order hold (``hold_period`` T): discrete state ``[poses (B x 7); t_k]``, the pose of
each camera C_b in W held at the last sample ``t_k``; the output is
``X_WC_b(t) = X_WC_b(t_k) exp((t - t_k) V_b^)`` for the twist input ``V_b = [v; w]`` (m/s, rad/s,
in C_b), and the held pose for a run whose ``active`` input is 0 (a run that has ended stays
where it ended).  Pose vectors are ``[qw, qx, qy, qz, px, py, pz]``, stacked run after run
(input ``camera_twist`` 6B, ``active`` B, output ``camera_pose`` 7B).

``BatchedPointCamera`` is B copies of :class:`~drake_vs.systems.point_camera.PointCamera` with
a constant target pose ``X_WO``: features (2NB, normalized, run after run, each run's points
interleaved ``x0, y0, x1, ...``; believed intrinsics as in the PointCamera: one for every run,
or one per run, ``K_believed,b^-1 K_true (x, y)``), depths (NB, m) and visible (NB, 0/1).  The
true camera (what is visible) is the same for every run.

The arithmetic is the single systems' formulas (:mod:`drake_vs.se3`'s scalar kernels applied
to arrays of B), so a batch follows each single run to rounding.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_vs.intrinsics import CameraIntrinsics, pixel_maps
from drake_vs.projection import DEFAULT_MIN_DEPTH
from drake_vs.se3 import (
    SERIES_ANGLE,
    exp_coefficients_series,
    hamilton_product,
    increment_from_coefficients,
    rotate_by_quaternion,
    rotation_matrix_entries,
)


def exp_pose_increments(V, dt: float):
    """``(q (B, 4), p (B, 3))``: :func:`drake_vs.se3.se3_exp_pose_increment` for B twists ``V``
    (B, 6) over one ``dt`` (s), the series below :data:`~drake_vs.se3.SERIES_ANGLE` as there."""
    vx, vy, vz, wx, wy, wz = V.T
    ax, ay, az = wx * dt, wy * dt, wz * dt
    ux, uy, uz = vx * dt, vy * dt, vz * dt
    a2 = ax * ax + ay * ay + az * az
    series = a2 < SERIES_ANGLE * SERIES_ANGLE
    sh_s, ch_s, c2_s = exp_coefficients_series(a2)
    safe = np.where(series, 1.0, a2)
    a = np.sqrt(safe)
    sh = np.where(series, sh_s, np.sin(0.5 * a) / a)
    ch = np.where(series, ch_s, np.cos(0.5 * a))
    c2 = np.where(series, c2_s, (a - np.sin(a)) / (safe * a))
    q, p = increment_from_coefficients(ax, ay, az, ux, uy, uz, sh, ch, c2)
    return np.stack(q, axis=1), np.stack(p, axis=1)


def compose_poses(poses, q, p):
    """:func:`drake_vs.se3.compose_pose_with_increment` for B poses (B, 7) and increments."""
    w1, x1, y1, z1 = poses[:, 0], poses[:, 1], poses[:, 2], poses[:, 3]
    n = 1.0 / np.sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1)
    w1, x1, y1, z1 = w1 * n, x1 * n, y1 * n, z1 * n
    rx, ry, rz = rotate_by_quaternion(w1, x1, y1, z1, p[:, 0], p[:, 1], p[:, 2])
    qw, qx, qy, qz = hamilton_product(w1, x1, y1, z1, q[:, 0], q[:, 1], q[:, 2], q[:, 3])
    return np.stack((qw, qx, qy, qz, poses[:, 4] + rx, poses[:, 5] + ry, poses[:, 6] + rz), axis=1)


def relative_rotations_and_positions(poses_WA, pose_WB):
    """:func:`drake_vs.se3.relative_rotation_and_position` for B poses of A (B, 7) and one pose
    of B (7): ``(R_AB (B, 3, 3), p_AB (B, 3))``."""
    aw, ax, ay, az, apx, apy, apz = poses_WA.T
    bw, bx, by, bz, bpx, bpy, bpz = pose_WB
    entries = rotation_matrix_entries(*hamilton_product(aw, -ax, -ay, -az, bw, bx, by, bz))
    R = np.stack(entries, axis=1).reshape(-1, 3, 3)
    n = 1.0 / np.sqrt(aw * aw + ax * ax + ay * ay + az * az)
    p = np.stack(rotate_by_quaternion(aw * n, -ax * n, -ay * n, -az * n, bpx - apx, bpy - apy, bpz - apz), axis=1)
    return R, p


class BatchedFreeCamera(LeafSystem):
    """See the module docstring.  ``initial_poses_WC`` (B, 7); ``hold_period`` T (s)."""

    def __init__(self, initial_poses_WC, hold_period: float):
        super().__init__()
        poses = np.array(initial_poses_WC, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 7 or len(poses) < 1:
            raise ValueError(f"BatchedFreeCamera: initial_poses_WC must be B x 7, got shape {poses.shape}")
        if not hold_period > 0:
            raise ValueError(f"BatchedFreeCamera: hold_period must be positive, got {hold_period}")
        poses[:, :4] /= np.linalg.norm(poses[:, :4], axis=1, keepdims=True)
        self.initial_poses_WC, self.hold_period = poses, float(hold_period)
        self.batch = b = len(poses)
        self.camera_twist_input = self.DeclareVectorInputPort("camera_twist", 6 * b)
        self.active_input = self.DeclareVectorInputPort("active", b)
        self._state = self.DeclareDiscreteState(np.append(poses.reshape(-1), 0.0))
        self.DeclarePeriodicDiscreteUpdateEvent(hold_period, 0.0, self._update)
        self.camera_pose_output = self.DeclareVectorOutputPort(
            "camera_pose", 7 * b, self._calc_pose,
            prerequisites_of_calc={self.all_state_ticket(), self.time_ticket(),
                                   self.camera_twist_input.ticket(), self.active_input.ticket()})

    def poses_at(self, context) -> np.ndarray:
        """(B, 7) camera poses at the context's time."""
        held = context.get_discrete_state(self._state).get_value()
        poses = held[:-1].reshape(-1, 7)
        dt = context.get_time() - held[-1]
        if dt == 0.0:
            return poses.copy()
        active = self.active_input.EvalBasicVector(context).get_value() > 0.5
        out = poses.copy()
        if active.any():
            twists = self.camera_twist_input.EvalBasicVector(context).get_value().reshape(-1, 6)[active]
            q, p = exp_pose_increments(twists, dt)
            out[active] = compose_poses(poses[active], q, p)
        return out

    def _calc_pose(self, context, output):
        output.SetFromVector(self.poses_at(context).reshape(-1))

    def _update(self, context, discrete_state):
        pose = self.camera_pose_output.Eval(context)
        discrete_state.get_mutable_vector(self._state).SetFromVector(np.append(pose, context.get_time()))

    def set_poses(self, context, poses_WC) -> None:
        """Set the (B, 7) camera poses in this system's context."""
        context.SetDiscreteState(self._state, np.append(np.asarray(poses_WC, float).reshape(-1), context.get_time()))


class BatchedPointCamera(LeafSystem):
    """See the module docstring.  ``p_OP`` (N, 3) in O; ``pose_WO`` the target's constant pose
    vector; ``batch`` B; intrinsics, ``min_depth`` and ``image_margin`` as the PointCamera's;
    ``believed_intrinsics`` as the PointCamera's (None: none), or a sequence of B of them, one
    per run (an entry None or ``intrinsics`` itself: that run has no calibration error)."""

    def __init__(self, p_OP, intrinsics: CameraIntrinsics, pose_WO, batch: int, min_depth=DEFAULT_MIN_DEPTH,
                 image_margin: float = 0.0, believed_intrinsics=None):
        super().__init__()
        self.p_OP = np.array(p_OP, dtype=float)
        if self.p_OP.ndim != 2 or self.p_OP.shape[1] != 3 or len(self.p_OP) < 1:
            raise ValueError(f"BatchedPointCamera: p_OP must be an N x 3 array, got shape {self.p_OP.shape}")
        self.pose_WO = np.asarray(pose_WO, dtype=float)
        self.intrinsics, self.believed_intrinsics = intrinsics, believed_intrinsics
        self.min_depth, self.image_margin = float(min_depth), float(image_margin)
        self.batch, n = int(batch), len(self.p_OP)
        self.num_points = n
        self.camera_pose_input = self.DeclareVectorInputPort("camera_pose", 7 * self.batch)
        self._projection = self.DeclareCacheEntry(
            "projection", ValueProducer(allocate=lambda: Value[object](()), calc=self._calc_projection),
            {self.camera_pose_input.ticket()})
        deps = {self._projection.ticket()}
        self.features_output = self.DeclareVectorOutputPort(
            "features", 2 * n * self.batch, lambda c, out: out.SetFromVector(self._projection.Eval(c)[0]), deps)
        self.depths_output = self.DeclareVectorOutputPort(
            "depths", n * self.batch, lambda c, out: out.SetFromVector(self._projection.Eval(c)[1]), deps)
        self.visible_output = self.DeclareVectorOutputPort(
            "visible", n * self.batch, lambda c, out: out.SetFromVector(self._projection.Eval(c)[2]), deps)
        per_run = believed_intrinsics is not None and not isinstance(believed_intrinsics, CameraIntrinsics)
        maps = pixel_maps(intrinsics, self.image_margin, None if per_run else believed_intrinsics)
        self._K2_T, self._principal_point = maps.K2_T, maps.principal_point
        self._uv_centre, self._uv_inverse_half_size = maps.uv_centre, maps.uv_inverse_half_size
        self._calibration_A_T, self._calibration_b = maps.calibration_A_T, maps.calibration_b
        #: Per-run calibration: the runs with a believed map (indices), their A^T (R, 2, 2) and b (R, 2).
        self._calibrated_runs = None
        if per_run:
            believed = list(believed_intrinsics)
            if len(believed) != self.batch:
                raise ValueError(f"BatchedPointCamera: {len(believed)} believed intrinsics for a batch of {self.batch}")
            runs = [i for i, k in enumerate(believed) if k is not None and k is not intrinsics]
            if runs:
                run_maps = [pixel_maps(intrinsics, self.image_margin, believed[i]) for i in runs]
                self._calibrated_runs = np.array(runs)
                self._calibration_A_T = np.stack([m.calibration_A_T for m in run_maps])
                self._calibration_b = np.stack([m.calibration_b for m in run_maps])

    def project(self, poses_WC):
        """``(xy (B, N, 2), Z (B, N), visible (B, N) bool)`` for camera poses (B, 7)."""
        R, p = relative_rotations_and_positions(np.asarray(poses_WC).reshape(-1, 7), self.pose_WO)
        p_CP = np.einsum("bij,nj->bni", R, self.p_OP) + p[:, None, :]
        Z = p_CP[:, :, 2]
        in_front = Z > self.min_depth
        xy = p_CP[:, :, :2] / np.where(in_front, Z, self.min_depth)[:, :, None]
        box = np.abs((xy @ self._K2_T + self._principal_point - self._uv_centre) * self._uv_inverse_half_size)
        visible = (box <= 1.0).all(axis=2) & in_front
        if self._calibrated_runs is not None:  # K_believed,b^-1 K_true (x, y) per run (the PointCamera's product)
            runs = self._calibrated_runs
            if len(xy) != self.batch:
                raise ValueError(f"BatchedPointCamera.project: per-run calibration needs all {self.batch} poses")
            xy = xy.copy()
            xy[runs] = np.matmul(xy[runs], self._calibration_A_T) + self._calibration_b[:, None, :]
        elif self._calibration_A_T is not None:
            xy = xy @ self._calibration_A_T + self._calibration_b
        return xy, Z, visible

    def _calc_projection(self, context, value):
        xy, Z, visible = self.project(self.camera_pose_input.EvalBasicVector(context).get_value())
        value.set_value((xy.reshape(-1), Z.reshape(-1), visible.reshape(-1).astype(float)))
