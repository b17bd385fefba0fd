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
estimate from the desired image: :func:`~drake_vs.loops.parts.desired_pose_vector`), the
ServoController's: ``kernels.pose_law``'s compiled ``PoseLaw`` looped over the active runs in
C++ (``batch_update``: each run's twist, condition and error the single law's bits), the Python
law run by run without the kernels.  Its configurations: :func:`pose_law_batchable`.  A run
whose estimate is not the common case (a lost point, a degenerate view, a refinement that stops
early) gets the single ``estimate_pose``'s result; an invalid pose commands a zero twist with an
infinite condition and a zero error, as the ServoController does.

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
from drake_vs.features import Goal, Law, Measurement, ServoParameters, feature_set_for, servo_law
from drake_vs.features.base import FeatureUnavailable
from drake_vs.features.laws import Form
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose import EstimatorOptions, PoseTarget, estimate_pose


def pose_law_batchable(parameters: ServoParameters) -> str | None:
    """None when :class:`BatchedPoseServo` computes this law, else why not: the closed forms
    of pbvs (depth modes current and desired) and hybrid (a reference point that is not one of
    the target points: that one reads its image features), as ``kernels.pose_law`` compiles them."""
    p = parameters
    checks = (
        (p.law in (Law.PBVS, Law.HYBRID), f"its law is {p.law.value}"),
        (p.form is Form.CLOSED and p.pseudo_inverse is PseudoInverse.PLAIN, "its pose law is not the closed form"),
        (p.law is not Law.PBVS or p.depth_mode in (DepthMode.CURRENT, DepthMode.DESIRED),
         f"its pose law's depth mode is {p.depth_mode.value}"),
        (p.law is not Law.HYBRID or not isinstance(p.reference_point, int),
         "its hybrid reference point is a target point"),
    )
    for ok, why in checks:
        if not ok:
            return why
    return None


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
        # The law: kernels.pose_law's PoseLaw (batch_update), else the Python law per run.
        self._feature_set = feature_set_for(parameters, None, None, self.target.p_OP)
        self._law_kernel = (kernels.pose_law(n, parameters, self.target.p_OP)
                            if native is not None and not isinstance(parameters.reference_point, int) else None)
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
        # The linear starts: four points on arrays (homography_starts), the others (and the views
        # it leaves) one by one with the single homography.
        ok = np.zeros(len(common_at), dtype=bool)
        R0s, p0s = np.zeros((len(common_at), 3, 3)), np.zeros((len(common_at), 3))
        if n == 4 and self.fast_start and len(common_at):
            good, R_array, p_array = homography_starts(g, xy[common_at])
            if R_array is not None:
                ok, R0s[good], p0s[good] = good, R_array[good], p_array[good]
        for i in np.flatnonzero(~ok).tolist():
            j = int(common_at[i])
            status, R0, p0 = self._native.homography_pose(xy[j], g.plane_coordinates, float(g.plane_scale),
                                                          g.plane_basis, g.centroid)
            if status == 0:
                ok[i], R0s[i], p0s[i] = True, R0, p0
            else:
                other_at.append(j)
        starts_at, R0_list, p0_list = common_at[ok], R0s[ok], p0s[ok]
        if len(starts_at):  # the Gauss-Newton refinement: the compiled kernel, all the views in one call
            at = starts_at
            R_b, p_b, rms, converged, reason = self._native.refine_pose_batch(
                R0_list, p0_list, g.points, xy[at], self._K2[rows[at]], int(o.max_iterations),
                float(o.tolerance), float(o.min_depth), float(o.relative_cost_tolerance))
            max_rms = math.inf if o.max_rms is None else float(o.max_rms)
            good = (reason == 0) & (converged > 0.5) & np.isfinite(rms) & (rms <= max_rms)
            other_at += at[~good].tolist()
            refined = rows[at[good]]
            if len(refined):
                poses[refined, :4] = _quaternion_from_rotation(R_b[good])
                poses[refined, 4:] = p_b[good]
                valid[refined] = True
        for j in other_at:  # the single estimate, whose result (and reason) is the reference
            b = int(rows[j])
            single = estimate_pose(uv[j].reshape(-1), seen[j].astype(float), self.target, self.believed[b], None, o)
            poses[b], valid[b] = single.pose_CO, single.valid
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
        condition), each row the single ServoController's: the compiled ``PoseLaw`` looped over
        the runs in C++ (the single law's bits), or the Python law run by run without the kernels."""
        B = self.batch
        twists, errors = np.zeros((B, 6)), np.zeros((B, 6))
        conditions = np.full(B, np.inf)
        if self._law_kernel is not None:
            active = np.zeros(B)
            active[rows] = 1.0
            self._law_kernel.batch_update(poses, valid.astype(float), self.desired_poses_CO, active, twists, conditions,
                                          errors)
            return twists, conditions, errors
        n = self.num_points
        for b in np.asarray(rows).tolist():
            m = Measurement(np.zeros(2 * n), np.ones(n), None, poses[b], bool(valid[b]))
            g = Goal(np.zeros(2 * n), np.ones(n), self.desired_poses_CO[b])
            twists[b], conditions[b], _ = servo_law(self.parameters, m, g, self.target.p_OP, self._feature_set)
            if valid[b]:
                try:
                    errors[b] = self._feature_set.error(self._feature_set.value(m, g), self._feature_set.desired(g))
                except FeatureUnavailable:
                    pass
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

