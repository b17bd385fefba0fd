"""Pose estimation from pixels: exact recovery, the error under pixel noise against the
Gauss-Newton covariance, warm starts, believed intrinsics, the reasons of invalid inputs, and
the P3P multi-start of four non-coplanar points (no wrong local minimum on random views)."""

import numpy as np
import pose_views
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from servo_geometry import BOX, PUMA_OBJECT, SQUARE, measure, random_view

from drake_vs import kernels
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose import EstimatorOptions, PoseTarget, estimate_pose
from drake_vs.pose.refine import refine_pose_python

from conftest import homogeneous

K = CameraIntrinsics(800.0, 800.0, 319.5, 239.5, 640, 480)
#: Non-square pixels, skew and an off-centre principal point.
K_ODD = CameraIntrinsics(612.0, 655.0, 301.0, 250.0, 640, 480, skew=3.5)

TARGETS = {
    "square": (SQUARE, 0.75),
    "puma_object": (PUMA_OBJECT, 0.3),
    "box6": (BOX, 0.6),
    "box5": (BOX[:5], 0.6),
    "box4": (BOX[[0, 1, 2, 4]], 0.6),
}


def _pixels(T_CO, points, intrinsics=K):
    return intrinsics.normalized_to_pixel(measure(T_CO, points).features.reshape(-1, 2))


def _errors(estimate, T_CO):
    """(position error m, rotation error rad) by Drake's rotations."""
    R_err = RotationMatrix(estimate.R_CO.T @ T_CO[:3, :3]).ToAngleAxis().angle()
    return np.linalg.norm(estimate.p_CO - T_CO[:3, 3]), R_err


@pytest.mark.parametrize("name", list(TARGETS))
@pytest.mark.parametrize("intrinsics", [K, K_ODD], ids=["square_pixels", "odd_pixels"])
def test_exact_pixels_give_the_pose(rng, name, intrinsics):
    points, distance = TARGETS[name]
    target = PoseTarget(points)
    for _ in range(20):
        T_CO = random_view(rng, distance=distance)
        estimate = estimate_pose(_pixels(T_CO, points, intrinsics), None, target, intrinsics)
        assert estimate.valid, estimate.reason
        kind = target.geometry().kind
        assert estimate.start == ("homography" if kind == "coplanar" else "p3p" if len(points) <= 5 else "epnp")
        position, rotation = _errors(estimate, T_CO)
        assert position < 1e-9 and rotation < 1e-9
        assert estimate.rms < 1e-9
        np.testing.assert_allclose(RigidTransform(RotationMatrix(estimate.R_CO), estimate.p_CO).GetAsMatrix4(), T_CO,
                                   atol=1e-9)


def test_puma_object_at_its_scenario_start():
    """The 5-dot object of puma_eye_to_hand at its desired pose (0.3 m, facing the camera)
    and at its start: cMo = (0.03, 0.02, 0.36) m, rotated by theta-u (8, -6, 25) deg."""
    target = PoseTarget(PUMA_OBJECT)
    desired = homogeneous(RotationMatrix(RollPitchYaw(np.radians([180.0, 0, 0]))).matrix(), [0, 0, 0.3])
    tu = np.radians([8.0, -6.0, 25.0])
    turn = RotationMatrix(AngleAxis(np.linalg.norm(tu), tu / np.linalg.norm(tu))).matrix()
    start = homogeneous(turn @ desired[:3, :3], [0.03, 0.02, 0.36])
    for T_CO in (desired, start):
        estimate = estimate_pose(_pixels(T_CO, PUMA_OBJECT), None, target, K)
        assert estimate.valid and max(_errors(estimate, T_CO)) < 1e-9


def _view(name):
    if name == "puma_object at its goal":  # puma_eye_to_hand: 0.3 m, facing the camera (weakly observable tilt)
        return PUMA_OBJECT, homogeneous(RotationMatrix.MakeXRotation(np.pi).matrix(), [0.0, 0.0, 0.3])
    points, distance = TARGETS[name]
    return points, random_view(np.random.default_rng(11), distance=distance)


@pytest.mark.parametrize("name", ["square", "puma_object", "box6", "puma_object at its goal"])
def test_pixel_noise_error_matches_the_gauss_newton_covariance(name):
    """0.1 px Gaussian noise (seeded): every estimate is valid, and the measured RMS pose error
    over 300 trials is within 20 % of the first-order prediction sigma^2 (J^T J)^-1 (the
    Cramer-Rao bound for Gaussian pixel noise)."""
    rng = np.random.default_rng(7)
    points, T_CO = _view(name)
    target = PoseTarget(points)
    uv = _pixels(T_CO, points)
    exact = estimate_pose(uv, None, target, K)
    covariance = 0.1**2 * np.linalg.inv(exact.jacobian.T @ exact.jacobian)  # body perturbation [dp; dtheta] in C
    deltas = []
    for _ in range(300):
        estimate = estimate_pose(uv + rng.normal(scale=0.1, size=uv.shape), None, target, K)
        assert estimate.valid, estimate.reason
        R_d = estimate.R_CO @ T_CO[:3, :3].T  # left perturbation: R = exp([dtheta]x) R_true
        aa = RotationMatrix(R_d).ToAngleAxis()
        dtheta = aa.angle() * aa.axis()
        dp = estimate.p_CO - R_d @ T_CO[:3, 3]
        deltas.append(np.concatenate([dp, dtheta]))
    deltas = np.array(deltas)
    measured = np.sqrt((deltas**2).mean(axis=0))
    predicted = np.sqrt(np.diag(covariance))
    np.testing.assert_allclose(measured, predicted, rtol=0.2)


def test_warm_start_converges_to_the_same_pose(rng):
    target = PoseTarget(BOX)
    T_CO = random_view(rng, distance=0.6)
    uv = _pixels(T_CO, BOX)
    cold = estimate_pose(uv, None, target, K)
    nudged = cold.pose_CO + np.array([0.0, 0.02, -0.01, 0.01, 0.01, -0.02, 0.03])
    warm = estimate_pose(uv, None, target, K, initial_pose=nudged)
    assert warm.valid and warm.start == "warm"
    np.testing.assert_allclose(warm.pose_CO, cold.pose_CO, atol=1e-12)
    # A warm start behind the camera falls back to the linear start.
    behind = np.array([1.0, 0, 0, 0, 0, 0, -1.0])
    fallback = estimate_pose(uv, None, target, K, initial_pose=behind)
    assert fallback.valid and fallback.start == "epnp"
    np.testing.assert_allclose(fallback.pose_CO, cold.pose_CO, atol=1e-12)


def test_the_estimate_uses_the_intrinsics_it_is_given(rng):
    """Pixels of the true camera read with believed intrinsics 10 % off: a valid estimate,
    centimetres off, that leaves a reprojection residual no pose removes; re-projected with
    the believed intrinsics its pixels match the RMS it reports."""
    believed = CameraIntrinsics(880.0, 880.0, 319.5 * 1.1, 239.5 * 1.1, 640, 480)
    target = PoseTarget(BOX)
    T_CO = random_view(rng, distance=0.6)
    uv = _pixels(T_CO, BOX)
    estimate = estimate_pose(uv, None, target, believed)
    assert estimate.valid and _errors(estimate, T_CO)[0] > 1e-2
    T_est = homogeneous(estimate.R_CO, estimate.p_CO)
    rms = np.sqrt(((_pixels(T_est, BOX, believed) - uv) ** 2).sum(axis=1).mean())
    assert rms == pytest.approx(estimate.rms, rel=1e-9) and rms > 0.1


def _collinear_view():
    """The square seen edge-on: the camera in the target's plane (its x axis along O's x)."""
    R_CO = RotationMatrix.MakeXRotation(np.pi / 2).matrix()  # O's z axis along C's -y: the plane contains C's z
    return homogeneous(R_CO, [0.0, 0.0, 0.75])


@pytest.mark.parametrize("case,reason", [
    ("three_valid", "3 usable points, a pose needs at least 4"),
    ("nan_pixel", "3 usable points"),
    ("collinear_model", "target points are collinear"),
    ("edge_on", "image points are collinear"),
    ("straddling", "in front of the camera"),
    ("rms_bound", "exceeds max_rms"),
])
def test_bad_inputs_are_invalid_with_their_reason(rng, case, reason):
    points, valid, options = SQUARE, None, EstimatorOptions()
    T_CO = random_view(rng, distance=0.75)
    uv = _pixels(T_CO, points)
    if case == "three_valid":
        valid = np.array([1.0, 1.0, 0.0, 1.0])
    elif case == "nan_pixel":
        uv[2, 0] = np.nan
    elif case == "collinear_model":
        points = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.35, 0, 0]])
        uv = _pixels(T_CO, points)
    elif case == "edge_on":
        uv = _pixels(_collinear_view(), points)
    elif case == "straddling":
        # A tilted plane that crosses the camera's z = 0 plane: two points in front, two behind.
        T = homogeneous(RotationMatrix.MakeYRotation(1.4).matrix(), [0.0, 0.0, 0.02])
        p_C = points @ T[:3, :3].T + T[:3, 3]
        assert (p_C[:, 2] > 0).any() and (p_C[:, 2] < 0).any()
        uv = K.normalized_to_pixel(p_C[:, :2] / p_C[:, 2:])
    elif case == "rms_bound":
        uv = uv + rng.normal(scale=2.0, size=uv.shape)
        points = np.vstack([points, [[0.0, 0.0, 0.0]]])
        uv = np.vstack([uv, _pixels(T_CO, points[4:]) + 5.0])
        options = EstimatorOptions(max_rms=0.5)
    estimate = estimate_pose(uv, valid, PoseTarget(points), K, options=options)
    assert not estimate.valid
    assert reason in estimate.reason
    assert np.isfinite(estimate.pose_CO).all() and estimate.rms == np.inf


def test_bad_arguments():
    with pytest.raises(ValueError, match="N >= 4 points"):
        PoseTarget(SQUARE[:3])
    with pytest.raises(ValueError, match="non-finite entries in rows \\[1\\]"):
        PoseTarget(np.vstack([SQUARE[:1], [[np.nan, 0, 0]], SQUARE[2:]]))
    with pytest.raises(ValueError, match="3 pixel pairs for a target of 4 points"):
        estimate_pose(np.zeros(6), None, PoseTarget(SQUARE), K)


# -- four non-coplanar points: the P3P multi-start (tests/pose_views.py draws the cases)

#: Cases per check: random targets in a 0.2 m cube (clearly non-coplanar), random orientations,
#: 0.4-1.2 m away, every point in the image.  Before the P3P multi-start, EPnP's start ended
#: 40 of 400 such 4-point views with exact pixels and 43 of 400 with 0.3 px of noise in a wrong
#: minimum (benchmarks/pose_minima.py).
VIEW_CASES = 300


def test_p3p_solutions_contain_the_true_pose():
    """Every 4-point view: among the P3P solutions of its four triples, one is the true pose
    to 1e-8 (before any refinement), and the best-ranked start is it."""
    from drake_vs.pose.p3p import ranked_starts

    K2 = pose_views.K.pixel_jacobian
    for points, R, p, uv, _ in pose_views.cases(3, 4, VIEW_CASES, 0.0):
        xy = (uv - [pose_views.K.cx, pose_views.K.cy]) @ np.linalg.inv(K2).T
        R_starts, p_starts, cost, behind = ranked_starts(points, PoseTarget(points).geometry().triangles, xy, K2, 3)
        assert max(pose_views.pose_error(R_starts[0], p_starts[0], R, p)) < 1e-8
        assert cost[0] < 1e-12 and cost[0] <= cost.min() and behind > 1e-6


def test_four_noncoplanar_points_exact_pixels_give_the_pose():
    """300 random 4-point non-coplanar views, exact pixels: every estimate is valid, starts from
    P3P, and recovers the pose to 1e-9 (m and rad) with an RMS below 1e-9 px."""
    count = 0
    for points, R, p, uv, _ in pose_views.cases(21, 4, VIEW_CASES, 0.0):
        estimate = estimate_pose(uv, None, PoseTarget(points), pose_views.K)
        assert estimate.valid and estimate.start == "p3p", estimate.reason
        assert max(pose_views.pose_error(estimate.R_CO, estimate.p_CO, R, p)) < 1e-9
        assert estimate.rms < 1e-9
        count += 1
    assert count == VIEW_CASES


@pytest.mark.parametrize("k", [4, 5, 6])
def test_noisy_pixels_end_in_no_wrong_minimum(k):
    """300 random k-point non-coplanar views with 0.3 px of Gaussian noise: every estimate is
    valid and none is in a wrong minimum.  A wrong minimum: an RMS more than 1e-3 px above that
    of Gauss-Newton started from the true pose (the minimum nearest the truth), or a pose more
    than 1e-6 (m, rad) from that minimum's (measured: at most 3e-8, the convergence tolerance;
    a wrong minimum was centimetres to radians away) with an RMS not below it.  Also every RMS
    is below 3 sigma (measured at most 0.56 px)."""
    sigma = 0.3
    K2 = pose_views.K.pixel_jacobian
    for points, R, p, _, uv in pose_views.cases(100 + k, k, VIEW_CASES, sigma):
        estimate = estimate_pose(uv, None, PoseTarget(points), pose_views.K)
        assert estimate.valid, estimate.reason
        xy = (uv - [pose_views.K.cx, pose_views.K.cy]) @ np.linalg.inv(K2).T
        reference = refine_pose_python(R, p, points, xy, K2, 100)
        assert estimate.rms <= reference.rms + pose_views.WRONG_MINIMUM_RMS_MARGIN
        if estimate.rms >= reference.rms - 1e-9:
            assert max(pose_views.pose_error(estimate.R_CO, estimate.p_CO, reference.R_CO, reference.p_CO)) < 1e-6
        assert estimate.rms < 3 * sigma


@pytest.mark.skipif(kernels.active() is None, reason="the compiled kernels are not built")
def test_compiled_and_python_multi_start_agree():
    """The multi-start with the compiled P3P starts and refinement against the pure-Python one,
    on 4- and 5-point views with exact, noisy and badly scaled pixels (the EPnP start retried):
    the same start, the iterations within one (the compiled P3P's roots come from SciPy's LAPACK,
    the Python ones from NumPy's: a start a few ulps apart can converge one iteration sooner),
    the pose to 1e-10, the RMS to 1e-9 relative."""
    for k in (4, 5):
        for points, _, _, uv, noisy in pose_views.cases(7, k, 60, 0.3):
            target = PoseTarget(points)
            for pixels in (uv, noisy, noisy * 1.01):
                compiled = estimate_pose(pixels, None, target, pose_views.K)
                with kernels.python_only():
                    python = estimate_pose(pixels, None, target, pose_views.K)
                assert compiled.start == python.start
                assert abs(compiled.iterations - python.iterations) <= 1
                np.testing.assert_allclose(compiled.pose_CO, python.pose_CO, rtol=0, atol=1e-10)
                assert compiled.rms == pytest.approx(python.rms, rel=1e-9, abs=1e-12)


def _a_wrong_minimum(seed):
    """``(points, uv, pose)``: a 4-point view with 0.3 px of noise and a converged local minimum of
    its reprojection error other than the best one (RMS above 1 px), from a lesser P3P start."""
    from drake_vs.pose.p3p import ranked_starts

    K2 = pose_views.K.pixel_jacobian
    for points, _, _, _, uv in pose_views.cases(seed, 4, 200, 0.3):
        xy = (uv - [pose_views.K.cx, pose_views.K.cy]) @ np.linalg.inv(K2).T
        R_starts, p_starts, _, _ = ranked_starts(points, PoseTarget(points).geometry().triangles, xy, K2, 8)
        for R0, p0 in zip(R_starts[1:], p_starts[1:]):
            local = refine_pose_python(R0, p0, points, xy, K2, 100)
            if local.converged and local.reason is None and 2.0 < local.rms < 50.0:
                from drake_vs.features.rotation import quaternion_from_rotation_matrix
                return points, uv, np.concatenate([quaternion_from_rotation_matrix(local.R_CO), local.p_CO])
    raise AssertionError("no wrong minimum found")


def test_four_point_warm_starts():
    """A warm start near the pose is kept (no multi-start: the tracker's case) and converges to
    the cold estimate; a warm start in a wrong local minimum (RMS above retry_rms) runs the
    multi-start, which wins."""
    points, uv, wrong = _a_wrong_minimum(5)
    target = PoseTarget(points)
    cold = estimate_pose(uv, None, target, pose_views.K)
    assert cold.valid and cold.start == "p3p" and cold.rms < 1.0
    nudged = cold.pose_CO + np.array([0.0, 0.01, -0.005, 0.005, 0.002, -0.003, 0.004])
    warm = estimate_pose(uv, None, target, pose_views.K, initial_pose=nudged)
    assert warm.valid and warm.start == "warm"
    np.testing.assert_allclose(warm.pose_CO, cold.pose_CO, atol=1e-7)
    stuck = estimate_pose(uv, None, target, pose_views.K, initial_pose=wrong,
                          options=EstimatorOptions(retry_rms=np.inf))
    assert stuck.valid and stuck.start == "warm" and stuck.rms > 2.0  # the minimum the warm start is in
    retried = estimate_pose(uv, None, target, pose_views.K, initial_pose=wrong)
    assert retried.valid and retried.start == "p3p"
    np.testing.assert_allclose(retried.pose_CO, cold.pose_CO, atol=1e-12)


BOX4 = BOX[[0, 1, 2, 4]]


@pytest.mark.parametrize("case,reason", [
    ("three_valid", "3 usable points, a pose needs at least 4"),
    ("nan_pixel", "3 usable points"),
    ("edge_on", "image points are collinear"),
    ("straddling", "no pose puts every point in front of the camera"),
    ("rms_bound", "exceeds max_rms"),
])
def test_four_noncoplanar_bad_inputs_are_invalid_with_their_reason(rng, case, reason):
    valid, options = None, EstimatorOptions()
    T_CO = random_view(rng, distance=0.6)
    uv = _pixels(T_CO, BOX4)
    if case == "three_valid":
        valid = np.array([1.0, 0.0, 1.0, 1.0])
    elif case == "nan_pixel":
        uv[1, 1] = np.nan
    elif case == "edge_on":
        uv = np.array([[100.0, 100.0], [200.0, 150.0], [300.0, 200.0], [400.0, 250.0]])
    elif case == "straddling":
        # Turned 80 deg about y around a point beside the camera: points on both sides of its z = 0 plane.
        T = homogeneous(RotationMatrix.MakeYRotation(1.4).matrix(), [0.0, 0.0, 0.02])
        p_C = BOX4 @ T[:3, :3].T + T[:3, 3]
        assert (p_C[:, 2] > 0).any() and (p_C[:, 2] < 0).any()
        uv = K.normalized_to_pixel(p_C[:, :2] / p_C[:, 2:])
    elif case == "rms_bound":
        uv[0] += [20.0, -15.0]  # an outlier: with 2 residual degrees of freedom, partly absorbed
        options = EstimatorOptions(max_rms=0.5)
    estimate = estimate_pose(uv, valid, PoseTarget(BOX4), K, options=options)
    assert not estimate.valid
    assert reason in estimate.reason
    assert np.isfinite(estimate.pose_CO).all() and estimate.rms == np.inf
