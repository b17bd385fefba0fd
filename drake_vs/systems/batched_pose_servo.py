"""The batched pose-based laws (pbvs, hybrid) with their pose estimate: B runs of the sampled
free-camera loop's ``PoseEstimator`` (direct feedthrough) and ``ServoController`` in one system
(see :mod:`drake_vs.systems.batched_camera` and :mod:`drake_vs.studies.batched`).

.. pydrake_system::

    name: BatchedPoseServo
    input_ports:
    - features
    - visible
    - active
    output_ports:
    - camera_twist
    - interaction_condition
    - law_error
    - pose_valid

Inputs: ``features`` (2NB: each run's normalized features through its believed intrinsics, as
the :class:`~drake_vs.systems.batched_camera.BatchedPointCamera` gives them), ``visible`` (NB,
0/1) and ``active`` (B, the judge's).  Per run, as the single loop: the pixels
``K_b (x, y)`` (the PointCamera's ``pixels``, believed intrinsics ``K_b``), the estimate of the
pose ``X_CO`` from them (``estimate_pose`` with ``K_b``, a cold start at every sample: the
homography of the coplanar target, then Gauss-Newton, each step the compiled kernel the single
estimate calls), and the law's closed form against the run's desired pose ``X_C*O`` (B x 7, the
estimate from the desired image: :func:`~drake_vs.loops.parts.desired_pose_vector`):

* pbvs (``camera_in_desired``): ``e = (p_C*C, theta u of R_C*C)``, ``v = -lambda R_C*C^T p_C*C``,
  ``w = -lambda theta u``, cond(L) = (theta/2) / sin(theta/2);
* hybrid (2.5-D, the target's centroid): ``e = (x - x*, y - y*, log(Z/Z*), theta u)``,
  ``w = -lambda theta u``, ``v = -L_v^-1 (lambda e_t + L_w w)``; its ``interaction_condition``
  is cond(L) where it may reach the judge's singular bound, else an upper bound of it (see
  :func:`_condition_bounds`: only the judge reads it, and only against that bound).

(:mod:`drake_vs.features.pose`, :mod:`drake_vs.features.hybrid`: the same scalar formulas,
applied to arrays of B.)  A run whose estimate is not the common case (a lost point, a
degenerate view, a refinement that stops early) gets the single ``estimate_pose``'s result;
an invalid pose commands a zero twist with an infinite condition and a zero error, as the
ServoController does.

Outputs: ``camera_twist`` (6B, ``[v; w]`` in each camera frame, m/s and rad/s) and
``interaction_condition`` (B): discrete state, computed at initialization and at every ``k T``
for the active runs; ``law_error`` (6B) and ``pose_valid`` (B, 0/1) of the current inputs (the
ServoController's ``feature_error`` and the estimator's ``pose_valid``, for the judge).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_vs import kernels
from drake_vs.control_law import DepthMode, PseudoInverse
from drake_vs.features import Law, ServoParameters
from drake_vs.features.laws import Discretization, Form
from drake_vs.features.pose import PbvsTranslation
from drake_vs.features.rotation import _SMALL_ANGLE_SQUARED
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose import EstimatorOptions, PoseTarget, estimate_pose
from drake_vs.systems.run_judge import SINGULAR_CONDITION


def pose_law_batchable(parameters: ServoParameters) -> str | None:
    """None when :class:`BatchedPoseServo` computes this law, else why not."""
    p = parameters
    checks = (
        (p.law in (Law.PBVS, Law.HYBRID), f"its law is {p.law.value}"),
        (p.form is Form.CLOSED and p.pseudo_inverse is PseudoInverse.PLAIN, "its pose law is not the closed form"),
        (p.depth_mode is DepthMode.CURRENT, f"its pose law's depth mode is {p.depth_mode.value}"),
        (p.discretization is Discretization.CONTINUOUS, f"its pose law's discretization is {p.discretization.value}"),
        (p.max_linear_speed is None and p.max_angular_speed is None, "its pose law has speed limits"),
        (p.law is not Law.PBVS or p.pbvs_translation is PbvsTranslation.CAMERA_IN_DESIRED,
         f"its pbvs translation is {p.pbvs_translation.value}"),
        (p.law is not Law.HYBRID or p.reference_point is None, "its hybrid reference point is not the centroid"),
    )
    for ok, why in checks:
        if not ok:
            return why
    return None


# -- the scalar formulas of drake_vs.features.rotation, on arrays (one entry per run)

def _quaternion_product(w1, x1, y1, z1, w2, x2, y2, z2):
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def _theta_u(w, x, y, z):
    """theta u (3 arrays) of quaternions (``theta_u_from_quaternion``)."""
    flip = w < 0
    w, x, y, z = (np.where(flip, -c, c) for c in (w, x, y, z))
    s2 = x * x + y * y + z * z
    small = s2 < _SMALL_ANGLE_SQUARED
    s = np.sqrt(np.where(small, 1.0, s2))
    k = np.where(small, (2.0 / w) * (1.0 - s2 / (3.0 * w * w)), 2.0 * np.arctan2(s, w) / s)
    return k * x, k * y, k * z


def _rotation(w, x, y, z):
    """(B, 3, 3) rotations of quaternions (``rotation_from_quaternion``)."""
    s = 2.0 / (w * w + x * x + y * y + z * z)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    return np.stack([1.0 - (yy + zz), xy - wz, xz + wy, xy + wz, 1.0 - (xx + zz), yz - wx,
                     xz - wy, yz + wx, 1.0 - (xx + yy)], axis=1).reshape(-1, 3, 3)


def _quaternion_from_rotation(R):
    """(B, 4) unit quaternions, w >= 0, of rotations (B, 3, 3) (``quaternion_from_rotation_matrix``,
    Shepperd's pivot per run)."""
    r = [[R[:, i, j] for j in range(3)] for i in range(3)]
    trace = r[0][0] + r[1][1] + r[2][2]
    k = np.argmax(np.stack([trace, r[0][0], r[1][1], r[2][2]], axis=1), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s0 = 2.0 * np.sqrt(1.0 + trace)
        s1 = 2.0 * np.sqrt(1.0 + r[0][0] - r[1][1] - r[2][2])
        s2 = 2.0 * np.sqrt(1.0 - r[0][0] + r[1][1] - r[2][2])
        s3 = 2.0 * np.sqrt(1.0 - r[0][0] - r[1][1] + r[2][2])
        cases = [
            [0.25 * s0, (r[2][1] - r[1][2]) / s0, (r[0][2] - r[2][0]) / s0, (r[1][0] - r[0][1]) / s0],
            [(r[2][1] - r[1][2]) / s1, 0.25 * s1, (r[0][1] + r[1][0]) / s1, (r[0][2] + r[2][0]) / s1],
            [(r[0][2] - r[2][0]) / s2, (r[0][1] + r[1][0]) / s2, 0.25 * s2, (r[1][2] + r[2][1]) / s2],
            [(r[1][0] - r[0][1]) / s3, (r[0][2] + r[2][0]) / s3, (r[1][2] + r[2][1]) / s3, 0.25 * s3],
        ]
    q = np.empty((len(k), 4))
    for case, values in enumerate(cases):
        rows = k == case
        q[rows] = np.stack(values, axis=1)[rows]
    return np.where(q[:, :1] < 0, -q, q)


def _transform_point(pose, p):
    """``R p + t`` (B, 3) for pose vectors (B, 7) and one point p (3,) (``transform_point``)."""
    w, x, y, z, tx, ty, tz = pose.T
    a, b, c = (float(v) for v in p)
    k = 2.0 / (w * w + x * x + y * y + z * z)
    cx, cy, cz = y * c - z * b, z * a - x * c, x * b - y * a
    dx, dy, dz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    return np.stack([a + k * (w * cx + dx) + tx, b + k * (w * cy + dy) + ty, c + k * (w * cz + dz) + tz], axis=1)


def _theta_u_interactions(a, b, c):
    """(B, 3, 3) ``L_thetau`` of theta-u vectors (``theta_u_interaction``'s entries, written out)."""
    t2 = a * a + b * b + c * c
    small = t2 < 1e-4
    safe = np.where(small, 1.0, t2)
    h = 0.5 * np.sqrt(safe)
    k = np.where(small, 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 / 30240.0), (1.0 - h * np.cos(h) / np.sin(h)) / safe)
    ha, hb, hc = 0.5 * a, 0.5 * b, 0.5 * c
    kab, kac, kbc = k * a * b, k * a * c, k * b * c
    return np.stack([1.0 + k * (a * a - t2), kab - hc, kac + hb, kab + hc, 1.0 + k * (b * b - t2), kbc - ha,
                     kac - hb, kbc + ha, 1.0 + k * (c * c - t2)], axis=1).reshape(-1, 3, 3)


_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])


def nearest_rotations(M, iterations: int = 30):
    """(R, 3, 3) rotations nearest to matrices ``M`` (R, 3, 3) of positive determinant (their
    polar factors, :func:`drake_vs.pose.linear.nearest_rotation`'s ``U V^T``), by the scaled
    Newton iteration ``X <- (g X + X^-T / g) / 2``, ``g = (|X^-1|_F / |X|_F)^(1/2)`` (Higham),
    until it no longer moves (quadratic convergence: 5 to 8 iterations here)."""
    X = np.array(M, dtype=float)
    for _ in range(iterations):
        # det(X) X^-T: its column j is the cross product of X's columns j + 1 and j + 2
        P, Q = X[:, :, _NEXT], X[:, :, _AFTER]
        cofactor = P[:, _NEXT, :] * Q[:, _AFTER, :] - P[:, _AFTER, :] * Q[:, _NEXT, :]
        det = (X[:, :, 0] * cofactor[:, :, 0]).sum(axis=1)[:, None, None]
        inverse_T = cofactor / det
        gamma = np.sqrt(np.sqrt((inverse_T * inverse_T).sum(axis=(1, 2)) / (X * X).sum(axis=(1, 2))))[:, None, None]
        new = 0.5 * (gamma * X + inverse_T / gamma)
        change = np.abs(new - X).max()
        X = new
        if not change > 4e-16:
            break
    return X


def homography_starts(geometry, xy):
    """``(ok (R,), R_CO (R, 3, 3), p_CO (R, 3))``: :func:`drake_vs.pose.linear.homography_pose`
    for R views (``xy`` (R, 4, 2) normalized) of a coplanar target of four points, on arrays:
    the same Hartley-normalized DLT, whose 8 x 9 system has, for four points, its null vector
    solved for exactly (``h9 = 1``, then scaled to a unit vector, as the SVD's; the sign and
    the scale do not matter below), the same decomposition, the nearest rotation by SVD.  A
    start equal to the single one's to rounding (the Gauss-Newton that follows does not see
    the difference).  ``ok`` False where the single function would raise (or the solve is not
    clean): those views take the single function."""
    Rn, k = len(xy), xy.shape[1]
    mean = xy.sum(axis=1) / k
    d = xy - mean[:, None, :]
    spread = np.sqrt((d * d).sum(axis=2)).sum(axis=1) / k
    ok = spread > 0
    sx, sa = np.sqrt(2.0) / np.where(ok, spread, 1.0), geometry.plane_scale
    x = d * sx[:, None, None]
    ab = geometry.plane_coordinates * sa
    A = np.zeros((Rn, 2 * k, 9))
    A[:, 0::2, 0:2] = A[:, 1::2, 3:5] = ab
    A[:, 0::2, 2] = A[:, 1::2, 5] = 1.0
    A[:, 0::2, 6:9] = -x[:, :, :1] * A[:, 0::2, 0:3]
    A[:, 1::2, 6:9] = -x[:, :, 1:] * A[:, 0::2, 0:3]
    h = np.ones((Rn, 9))
    try:
        h[:, :8] = np.linalg.solve(A[:, :, :8], -A[:, :, 8:])[:, :, 0]
    except np.linalg.LinAlgError:
        return np.zeros(Rn, dtype=bool), None, None
    h /= np.sqrt((h * h).sum(axis=1))[:, None]
    residual = np.abs(np.einsum("bij,bj->bi", A, h)).max(axis=1)
    ok &= np.isfinite(h).all(axis=1) & (residual < 1e-9 * np.abs(A).max(axis=(1, 2)))
    Hn = h.reshape(-1, 3, 3) * np.array([sa, sa, 1.0])
    H = Hn.copy()
    H[:, :2] = Hn[:, :2] / sx[:, None, None] + mean[:, :, None] * Hn[:, 2:3]
    depth = np.einsum("kj,bj->bk", geometry.plane_coordinates, H[:, 2, :2]) + H[:, 2, 2:3]
    flip = depth.sum(axis=1) < 0
    H[flip], depth[flip] = -H[flip], -depth[flip]
    ok &= (depth > 0).all(axis=1)
    h1, h2 = H[:, :, 0], H[:, :, 1]
    scale = 2.0 / (np.sqrt((h1 * h1).sum(axis=1)) + np.sqrt((h2 * h2).sum(axis=1)))
    M = np.empty((Rn, 3, 3))
    M[:, :, 0], M[:, :, 1] = scale[:, None] * h1, scale[:, None] * h2
    M[:, :, 2] = np.cross(M[:, :, 0], M[:, :, 1])
    M = np.where(ok[:, None, None], M, np.eye(3))
    R_CO = nearest_rotations(M) @ geometry.plane_basis.T
    p_CO = scale[:, None] * H[:, :, 2] - R_CO @ geometry.centroid
    return ok, R_CO, p_CO


def _condition_bounds(L, a, b, c):
    """(R,) cond(L) of the hybrid law's block-triangular L (R, 6, 6) (``L_v`` with ``-a`` on its
    diagonal and ``b``, ``c`` above it, then ``L_w``, ``L_thetau``), or the upper bound
    ``|L|_F |L^-1|_F`` of it where that bound is below :data:`SINGULAR_CONDITION` / 10: the
    condition is only compared with SINGULAR_CONDITION (the judge's singular verdict; a finite
    value: the law acts), and L^-1 has a closed form, where the SVD of each L costs ten times
    more.  The exact value (SVD) elsewhere."""
    C = L[:, 3:, 3:]
    P, Q = C[:, :, _NEXT], C[:, :, _AFTER]
    cofactor = P[:, _NEXT, :] * Q[:, _AFTER, :] - P[:, _AFTER, :] * Q[:, _NEXT, :]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        C_inverse = cofactor.transpose(0, 2, 1) / (C[:, :, 0] * cofactor[:, :, 0]).sum(axis=1)[:, None, None]
        A_inverse = np.zeros((len(L), 3, 3))
        A_inverse[:, 0, 0] = A_inverse[:, 1, 1] = A_inverse[:, 2, 2] = -1.0 / a
        A_inverse[:, 0, 2], A_inverse[:, 1, 2] = -b / (a * a), -c / (a * a)
        corner = A_inverse @ L[:, :3, 3:] @ C_inverse
        inverse2 = (A_inverse ** 2).sum(axis=(1, 2)) + (C_inverse ** 2).sum(axis=(1, 2)) + (corner ** 2).sum(axis=(1, 2))
        bound = np.sqrt((L * L).sum(axis=(1, 2)) * inverse2)
    exact = ~(bound < 0.1 * SINGULAR_CONDITION)
    if exact.any():
        sigma = np.linalg.svd(L[exact], compute_uv=False)
        with np.errstate(divide="ignore"):
            bound[exact] = np.where(sigma[:, -1] > 0, sigma[:, 0] / sigma[:, -1], np.inf)
    return bound


class BatchedPoseServo(LeafSystem):
    """See the module docstring.  ``p_OP`` (N, 3) m in O; ``believed`` the B intrinsics the
    runs' controllers believe; ``desired_poses_CO`` (B, 7) their ``X_C*O``; ``parameters`` a
    sampled pose law that :func:`pose_law_batchable` accepts."""

    def __init__(self, p_OP, believed, desired_poses_CO, parameters: ServoParameters,
                 options: EstimatorOptions = EstimatorOptions()):
        super().__init__()
        why = pose_law_batchable(parameters)
        if why is not None or not parameters.sampled:
            raise ValueError(f"BatchedPoseServo: {why or 'a sampled law is needed (controller.period > 0)'}")
        self.parameters, self.options = parameters, options
        self.target = PoseTarget(np.asarray(p_OP, dtype=float))
        self.geometry = self.target.geometry(None)
        self.believed: list[CameraIntrinsics] = list(believed)
        self.desired_poses_CO = np.array(desired_poses_CO, dtype=float).reshape(-1, 7)
        self.batch = b = len(self.believed)
        self.num_points = n = self.target.num_points
        if len(self.desired_poses_CO) != b:
            raise ValueError(f"BatchedPoseServo: {len(self.desired_poses_CO)} desired poses for {b} runs")
        # Per run: the believed pixel map K_b (PointCamera's pixels) and the estimate's inverse.
        self._K2_T = np.stack([k.pixel_jacobian.T for k in self.believed])
        self._c = np.stack([np.array([k.cx, k.cy]) for k in self.believed])
        self._K2 = np.stack([k.pixel_jacobian for k in self.believed])
        self._K2_list = list(self._K2)
        self._K2_inverse_T = np.stack([np.linalg.inv(k.pixel_jacobian).T for k in self.believed])
        native = kernels.active()
        self._native = native if native is not None and native.uses_scipy_lapack() else None
        #: Four points: the homography starts computed on arrays (:func:`homography_starts`);
        #: False: the compiled single-view homography for each run.
        self.fast_start = True
        if parameters.law is Law.HYBRID:
            self._reference = self.target.p_OP.mean(axis=0)
            p_DP = _transform_point(self.desired_poses_CO, self._reference)
            self._Z_star = p_DP[:, 2]
            self._x_star, self._y_star = p_DP[:, 0] / p_DP[:, 2], p_DP[:, 1] / p_DP[:, 2]
        self.features_input = self.DeclareVectorInputPort("features", 2 * n * b)
        self.visible_input = self.DeclareVectorInputPort("visible", n * b)
        self.active_input = self.DeclareVectorInputPort("active", b)
        self._law = self.DeclareCacheEntry(
            "batched_pose_law", ValueProducer(allocate=lambda: Value[object](()), calc=self._calc_law),
            {self.features_input.ticket(), self.visible_input.ticket(), self.active_input.ticket()})
        self._twist_state = self.DeclareDiscreteState(6 * b)
        self._condition_state = self.DeclareDiscreteState(b)
        self.DeclarePeriodicDiscreteUpdateEvent(parameters.period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.camera_twist_output = self.DeclareStateOutputPort("camera_twist", self._twist_state)
        self.interaction_condition_output = self.DeclareStateOutputPort("interaction_condition", self._condition_state)
        deps = {self._law.ticket()}
        self.law_error_output = self.DeclareVectorOutputPort(
            "law_error", 6 * b, lambda c, out: out.SetFromVector(self._law.Eval(c)[2].reshape(-1)), deps)
        self.pose_valid_output = self.DeclareVectorOutputPort(
            "pose_valid", b, lambda c, out: out.SetFromVector(self._law.Eval(c)[3]), deps)

    # -- the pose estimate
    def pixels(self, features) -> np.ndarray:
        """(B, N, 2) pixels of the features (B, 2N) through each run's believed intrinsics."""
        return np.matmul(np.asarray(features).reshape(self.batch, self.num_points, 2), self._K2_T) + self._c[:, None, :]

    def estimate(self, features, visible, rows) -> tuple[np.ndarray, np.ndarray]:
        """``(poses (B, 7), valid (B) bool)``: each run's ``estimate_pose`` in ``rows`` (others:
        identity, invalid)."""
        B, n = self.batch, self.num_points
        poses = np.zeros((B, 7))
        poses[:, 0] = 1.0
        valid = np.zeros(B, dtype=bool)
        if len(rows) == 0:
            return poses, valid
        # Only the rows asked for (the active runs), each computed as the single run does.
        c = self._c[rows][:, None, :]
        uv = np.matmul(np.asarray(features).reshape(B, n, 2)[rows], self._K2_T[rows]) + c
        seen = np.asarray(visible).reshape(B, n)[rows] > 0.5
        xy = np.matmul(uv - c, self._K2_inverse_T[rows])
        common = (seen & np.isfinite(uv).all(axis=2)).all(axis=1)
        common &= (self.geometry.kind == "coplanar") & (self._native is not None)
        d = xy - xy.sum(axis=1, keepdims=True) / n  # _flatness, per run
        sxx, sxy, syy = (d[:, :, 0] * d[:, :, 0]).sum(1), (d[:, :, 0] * d[:, :, 1]).sum(1), (d[:, :, 1] * d[:, :, 1]).sum(1)
        half_trace, gap = 0.5 * (sxx + syy), np.hypot(0.5 * (sxx - syy), sxy)
        largest, smallest = half_trace + gap, np.maximum(half_trace - gap, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            flatness = np.where(largest > 0, np.sqrt(smallest / largest), 0.0)
        common &= flatness > self.options.collinearity_tolerance
        g, o = self.geometry, self.options
        common_at = np.flatnonzero(common)  # positions in rows
        other_at = np.flatnonzero(~common).tolist()
        # The linear starts: four points on arrays (homography_starts), else one by one.
        ok, R0s, p0s = [False] * len(common_at), None, None
        if n == 4 and self.fast_start and len(common_at):
            good, R0s, p0s = homography_starts(g, xy[common_at])
            if R0s is not None:
                ok, R0s, p0s = good.tolist(), list(R0s), list(p0s)
        refine, points = self._native.refine_pose if self._native is not None else None, g.points
        K2 = self._K2_list
        limits = (int(o.max_iterations), float(o.tolerance), float(o.min_depth), float(o.relative_cost_tolerance))
        max_rms, isfinite = math.inf if o.max_rms is None else float(o.max_rms), math.isfinite
        xy_at, row_of = list(xy), rows.tolist()
        refined, R_refined, p_refined = [], [], []
        for i, j in enumerate(common_at.tolist()):  # the Gauss-Newton refinement: the compiled kernel, per run
            if ok[i]:
                R0, p0 = R0s[i], p0s[i]
            else:
                status, R0, p0 = self._native.homography_pose(xy_at[j], g.plane_coordinates, float(g.plane_scale),
                                                              g.plane_basis, g.centroid)
                if status != 0:
                    other_at.append(j)
                    continue
            R_b, p_b, rms, _, converged, reason, _, _ = refine(R0, p0, points, xy_at[j], K2[row_of[j]], *limits)
            if reason == 0 and converged and isfinite(rms) and rms <= max_rms:
                refined.append(row_of[j])
                R_refined.append(R_b)
                p_refined.append(p_b)
            else:
                other_at.append(j)
        for j in other_at:  # the single estimate, whose result (and reason) is the reference
            b = row_of[j]
            single = estimate_pose(uv[j].reshape(-1), seen[j].astype(float), self.target, self.believed[b], None, o)
            poses[b], valid[b] = single.pose_CO, single.valid
        if refined:
            poses[refined, :4] = _quaternion_from_rotation(np.array(R_refined))
            poses[refined, 4:] = np.array(p_refined)
            valid[refined] = True
        return poses, valid

    def estimate_reason(self, b: int, features, visible) -> str:
        """Why run b's estimate from these inputs is invalid ("" when valid): the single estimate's words."""
        n = self.num_points
        uv = self.pixels(features)[b].reshape(-1)
        estimate = estimate_pose(uv, np.asarray(visible, float).reshape(self.batch, n)[b], self.target,
                                 self.believed[b], None, self.options)
        return estimate.reason or ""

    # -- the law
    def law(self, poses, valid, rows):
        """``(twists (B, 6), conditions (B), errors (B, 6))`` of the law on the poses (rows
        ``rows`` only; the others and the invalid poses: zero twist and error, infinite
        condition)."""
        B = self.batch
        twists, errors = np.zeros((B, 6)), np.zeros((B, 6))
        conditions = np.full(B, np.inf)
        acting = np.zeros(B, dtype=bool)
        acting[rows] = True
        acting &= valid
        if not acting.any():
            return twists, conditions, errors
        pose, desired = poses[acting], self.desired_poses_CO[acting]
        gain = self.parameters.gain
        if self.parameters.law is Law.PBVS:
            q_DC = _quaternion_product(*desired[:, :4].T, pose[:, 0], -pose[:, 1], -pose[:, 2], -pose[:, 3])
            R_DC = _rotation(*q_DC)
            p_DC = desired[:, 4:7] - np.einsum("bij,bj->bi", R_DC, pose[:, 4:7])
            tu = np.stack(_theta_u(*q_DC), axis=1)
            v = -gain * np.einsum("bi,bij->bj", p_DC, R_DC)
            half = 0.5 * np.sqrt((tu * tu).sum(axis=1))
            with np.errstate(invalid="ignore", divide="ignore"):
                condition = np.where(half > 1e-8, half / np.sin(half), 1.0)
            twists[acting] = np.concatenate([v, -gain * tu], axis=1)
            conditions[acting] = condition
            errors[acting] = np.concatenate([p_DC, tu], axis=1)
            return twists, conditions, errors
        # hybrid: the reference point (the centroid) in C and C*
        p_CP = _transform_point(pose, self._reference)
        Z, Zs = p_CP[:, 2], self._Z_star[acting]
        front = (Z > 0) & (Zs > 0)  # else FeatureUnavailable: zero twist, infinite condition, zero error
        Z = np.where(front, Z, 1.0)
        x, y = p_CP[:, 0] / Z, p_CP[:, 1] / Z
        xs, ys = self._x_star[acting], self._y_star[acting]
        tu = _theta_u(*_quaternion_product(*desired[:, :4].T, pose[:, 0], -pose[:, 1], -pose[:, 2], -pose[:, 3]))
        with np.errstate(invalid="ignore", divide="ignore"):
            e2 = np.log(Z / np.where(front, Zs, 1.0))
        e0, e1 = x - xs, y - ys
        a, bb, c = 1.0 / Z, x / Z, y / Z
        Lw = [x * y, -(1.0 + x * x), y, 1.0 + y * y, -x * y, -x, -y, x]
        wx, wy, wz = (-gain * t for t in tu)
        r0 = gain * e0 + Lw[0] * wx + Lw[1] * wy + Lw[2] * wz
        r1 = gain * e1 + Lw[3] * wx + Lw[4] * wy + Lw[5] * wz
        r2 = gain * e2 + Lw[6] * wx + Lw[7] * wy
        ia = 1.0 / a
        twist = np.stack([ia * (r0 + bb * ia * r2), ia * (r1 + c * ia * r2), ia * r2, wx, wy, wz], axis=1)
        L = np.zeros((len(Z), 6, 6))
        L[:, 0, 0] = L[:, 1, 1] = L[:, 2, 2] = -a
        L[:, 0, 2], L[:, 1, 2] = bb, c
        L[:, :3, 3:] = np.stack(Lw + [np.zeros_like(x)], axis=1).reshape(-1, 3, 3)
        L[:, 3:, 3:] = _theta_u_interactions(*tu)
        condition = _condition_bounds(np.where(front[:, None, None], L, np.eye(6)), a, bb, c)
        error = np.stack([e0, e1, e2, *tu], axis=1)
        twists[acting] = np.where(front[:, None], twist, 0.0)
        conditions[acting] = np.where(front, condition, np.inf)
        errors[acting] = np.where(front[:, None], error, 0.0)
        return twists, conditions, errors

    def _calc_law(self, context, value):
        # the inputs' values as views (EvalBasicVector: no copy; only read here)
        features = self.features_input.EvalBasicVector(context).get_value()
        visible = self.visible_input.EvalBasicVector(context).get_value()
        rows = np.flatnonzero(self.active_input.EvalBasicVector(context).get_value() > 0.5)
        poses, valid = self.estimate(features, visible, rows)
        twists, conditions, errors = self.law(poses, valid, rows)
        value.set_value((twists, conditions, errors, valid.astype(float), rows))

    def _update(self, context, discrete_state):
        twists, conditions, _, _, rows = self._law.Eval(context)
        if len(rows) == 0:
            return
        b = self.batch
        twist_state = discrete_state.get_mutable_vector(self._twist_state)
        all_twists = twist_state.get_value().reshape(b, 6).copy()
        all_twists[rows] = twists[rows]
        twist_state.SetFromVector(all_twists.reshape(-1))
        condition_state = discrete_state.get_mutable_vector(self._condition_state)
        all_conditions = condition_state.get_value().copy()
        all_conditions[rows] = conditions[rows]
        condition_state.SetFromVector(all_conditions)

