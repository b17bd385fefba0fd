"""The pose-based and partitioned laws in closed loop on a free camera: straight lines and
geometric decay under an exact hold, exponential decay of the continuous laws (SciPy's ODE
solver), and the rot180z geometry where IBVS retreats and the others do not (Drake diagrams)."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RotationMatrix
from scipy.integrate import solve_ivp
from servo_geometry import BOX, SQUARE, goal_of, measure
from servo_loops import build_drake_loop, camera_centre, drake_loop, sampled_loop

from drake_vs.features import HybridFeatures, PoseFeatures, ServoParameters, servo_law

from conftest import homogeneous

GAIN, PERIOD = 0.5, 0.04


def _tutorial_start():
    """tutorial4pts: cMo = (0.15, -0.1, 1.0) m, theta-u (10, -10, 50) deg; goal (0, 0, 0.75) m."""
    tu = np.radians([10.0, -10.0, 50.0])
    R = RotationMatrix(AngleAxis(np.linalg.norm(tu), tu / np.linalg.norm(tu))).matrix()
    return homogeneous(R, [0.15, -0.1, 1.0]), homogeneous(np.eye(3), [0.0, 0.0, 0.75])


def _path_length(points):
    return np.linalg.norm(np.diff(points, axis=0), axis=1).sum()


def test_pbvs_camera_in_desired_moves_on_a_straight_line_with_geometric_decay():
    T_CO, T_DO = _tutorial_start()
    steps = 300
    parameters = ServoParameters(law="pbvs", gain=GAIN, period=PERIOD, discretization="exact_hold")
    poses, errors, _ = sampled_loop(parameters, T_CO, T_DO, SQUARE, steps, PoseFeatures("camera_in_desired"))
    centres = np.array([camera_centre(T) for T in poses])
    assert _path_length(centres) / np.linalg.norm(centres[-1] - centres[0]) - 1 < 1e-6
    goal = camera_centre(T_DO)
    np.testing.assert_allclose(np.linalg.norm(centres - goal, axis=1),
                               np.linalg.norm(centres[0] - goal) * (1 - GAIN * PERIOD) ** np.arange(steps + 1), rtol=1e-9)
    np.testing.assert_allclose(errors, errors[0] * (1 - GAIN * PERIOD) ** np.arange(steps + 1)[:, None], atol=1e-12)


def test_pbvs_continuous_form_under_a_hold_scales_rotation_exactly_but_bends_the_path():
    """The continuous closed form held over T: theta-u scales by exactly (1 - lambda T) (w keeps
    its axis) but the held screw takes the centre off the line (measured: path / chord - 1 is
    about 4.5e-6 on tutorial4pts at lambda T = 0.02)."""
    T_CO, T_DO = _tutorial_start()
    parameters = ServoParameters(law="pbvs", gain=GAIN, period=PERIOD)
    poses, errors, _ = sampled_loop(parameters, T_CO, T_DO, SQUARE, 300, PoseFeatures())
    np.testing.assert_allclose(errors[:, 3:], errors[0, 3:] * (1 - GAIN * PERIOD) ** np.arange(301)[:, None], atol=1e-12)
    centres = np.array([camera_centre(T) for T in poses])
    excess = _path_length(centres) / np.linalg.norm(centres[-1] - centres[0]) - 1
    assert 1e-7 < excess < 1e-4


@pytest.mark.parametrize("law,feature_set", [
    ("target_in_camera", PoseFeatures("target_in_camera")),
    ("hybrid", HybridFeatures.for_target(SQUARE)),
    ("hybrid index", HybridFeatures.for_target(SQUARE, 1)),
])
def test_exact_hold_decays_geometrically(law, feature_set):
    T_CO, T_DO = _tutorial_start()
    kwargs = dict(law="pbvs", pbvs_translation="target_in_camera") if law == "target_in_camera" else dict(
        law="hybrid", reference_point=1 if "index" in law else None)
    parameters = ServoParameters(gain=GAIN, period=PERIOD, discretization="exact_hold", **kwargs)
    poses, errors, _ = sampled_loop(parameters, T_CO, T_DO, SQUARE, 200, feature_set)
    np.testing.assert_allclose(errors, errors[0] * (1 - GAIN * PERIOD) ** np.arange(201)[:, None], atol=1e-12)
    if law == "target_in_camera":  # O's origin on a straight line in C (hence in the image)
        origins = np.array([T[:3, 3] for T in poses])
        assert _path_length(origins) / np.linalg.norm(origins[-1] - origins[0]) - 1 < 1e-9


def _continuous_errors(parameters, T_CO, T_DO, points, feature_set, times):
    """Integrate the camera pose under the continuous law (DOP853, rtol 1e-13) and return the
    feature set's error at ``times``.  State: X_WC = X_CO^-1 as (quaternion, position)."""
    goal = goal_of(T_DO, points)

    def pose_of(x):
        q = x[:4] / np.linalg.norm(x[:4])
        R_WC = RotationMatrix(Quaternion(q)).matrix()
        return homogeneous(R_WC.T, -R_WC.T @ x[4:]), R_WC

    def rate(_, x):
        T, R_WC = pose_of(x)
        twist, _, _ = servo_law(parameters, measure(T, points), goal, points)
        v, w = twist[:3], twist[3:]
        qw, qx, qy, qz = x[:4]
        q_dot = 0.5 * np.array([-qx * w[0] - qy * w[1] - qz * w[2], qw * w[0] + qy * w[2] - qz * w[1],
                                qw * w[1] + qz * w[0] - qx * w[2], qw * w[2] + qx * w[1] - qy * w[0]])
        return np.concatenate([q_dot, R_WC @ v])

    T_WC = np.linalg.inv(T_CO)
    x0 = np.concatenate([RotationMatrix(T_WC[:3, :3]).ToQuaternion().wxyz(), T_WC[:3, 3]])
    solution = solve_ivp(rate, (0, times[-1]), x0, method="DOP853", t_eval=times, rtol=1e-13, atol=1e-13)
    errors = []
    for x in solution.y.T:
        m = measure(pose_of(x)[0], points)
        errors.append(feature_set.error(feature_set.value(m, goal), feature_set.desired(goal)))
    return np.array(errors)


@pytest.mark.parametrize("variant", ["camera_in_desired", "target_in_camera"])
def test_continuous_pbvs_error_is_exponential(variant):
    T_CO, T_DO = _tutorial_start()
    times = np.linspace(0.0, 6.0, 13)
    errors = _continuous_errors(ServoParameters(law="pbvs", gain=GAIN, pbvs_translation=variant), T_CO, T_DO, SQUARE,
                                PoseFeatures(variant), times)
    np.testing.assert_allclose(errors, errors[0] * np.exp(-GAIN * times)[:, None], atol=1e-8)


@pytest.mark.parametrize("reference", [None, 4])
def test_continuous_hybrid_log_depth_ratio_and_theta_u_are_exponential(reference):
    T_CO, T_DO = _tutorial_start()
    T_DO = homogeneous(RotationMatrix.MakeYRotation(0.2).matrix(), [0.02, 0.0, 0.6])
    times = np.linspace(0.0, 6.0, 13)
    feature_set = HybridFeatures.for_target(BOX, reference)
    errors = _continuous_errors(ServoParameters(law="hybrid", gain=GAIN, reference_point=reference), T_CO, T_DO, BOX,
                                feature_set, times)
    assert abs(errors[0, 2]) > 0.1 and np.linalg.norm(errors[0, 3:]) > 0.5
    np.testing.assert_allclose(errors, errors[0] * np.exp(-GAIN * times)[:, None], atol=1e-8)


def _rot180z():
    """rot180z.yaml: cMo rotated 180 deg about the optical axis at 0.75 m; goal (0, 0, 0.75)."""
    return homogeneous(RotationMatrix.MakeZRotation(np.pi).matrix(), [0.0, 0.0, 0.75]), \
        homogeneous(np.eye(3), [0.0, 0.0, 0.75])


@pytest.mark.parametrize("law,kwargs,pose_source", [
    ("pbvs", {}, "true"),
    ("pbvs", dict(pbvs_translation="target_in_camera"), "true"),
    ("hybrid", {}, "true"),
    ("pbvs", {}, "estimated"),
    ("hybrid", {}, "estimated"),
])
def test_rot180z_converges_without_retreat(law, kwargs, pose_source):
    T_CO, T_DO = _rot180z()
    run = drake_loop(ServoParameters(law=law, gain=GAIN, period=PERIOD, **kwargs), T_CO, T_DO, SQUARE, 24.0,
                     pose_source)
    initial_depth = run.depths[0].max()
    assert run.depths.max() <= initial_depth + 1e-9
    assert np.abs(run.features[-1] - run.desired_features).max() < 1e-4


def test_rot180z_partitioned_converges_with_a_bounded_excursion():
    """The partitioned law keeps the depth from running away (v_z follows the polygon's area,
    which a turn about the optical axis does not change) but its four-DOF part is not decoupled
    from the large turn: measured, the largest depth is 0.848 m (1.13 x the initial 0.75 m) and
    the camera comes as close as 0.32 m (a point's image reaches v = 500 px, outside the 480-row
    image, which this ideal loop ignores).  A 1e-4 rad tilt makes the start generic (the exact
    half-turn is a symmetric, unstable path whose departure round-off would decide)."""
    T_CO, T_DO = _rot180z()
    T_CO[:3, :3] = T_CO[:3, :3] @ RotationMatrix.MakeXRotation(1e-4).matrix()
    run = drake_loop(ServoParameters(law="partitioned", gain=GAIN, period=PERIOD), T_CO, T_DO, SQUARE, 32.0)
    assert run.depths.max() < 1.2 * run.depths[0].max()
    assert np.abs(run.features[-1] - run.desired_features).max() < 1e-4


def test_rot180z_ibvs_retreats():
    T_CO, T_DO = _rot180z()
    run = drake_loop(ServoParameters(law="ibvs", gain=GAIN, period=PERIOD), T_CO, T_DO, SQUARE, 8.0)
    assert run.depths.max() > 3 * run.depths[0].max()


def _tangent_maps(pose_WC):
    """E (7 x 6): a camera body perturbation [dp_C; dtheta_C] -> d[q; p_W]; P (6 x 7) its left
    inverse that ignores the quaternion norm (written out here, independent of the analysis)."""
    w, x, y, z = pose_WC[:4]
    Q = np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])  # q ⊗ (.)
    R = RotationMatrix(Quaternion(pose_WC[:4])).matrix()
    E = np.zeros((7, 6))
    E[:4, 3:] = 0.5 * Q[:, 1:]
    E[4:, :3] = R
    P = np.zeros((6, 7))
    P[:3, 4:] = R.T
    P[3:, :4] = 2.0 * Q.T[1:, :]
    return E, P


@pytest.mark.parametrize("law,kwargs,pose_source", [
    ("pbvs", {}, "true"),
    ("pbvs", dict(pbvs_translation="target_in_camera"), "true"),
    ("pbvs", {}, "estimated"),
    ("hybrid", {}, "true"),
    ("hybrid", {}, "estimated"),
])
def test_drake_linearization_at_the_goal_has_every_rate_at_minus_lambda(law, kwargs, pose_source):
    """Linearize (AutoDiffXd through FreeCamera, PointCamera, RelativePose or PoseEstimator and
    ServoController) at the goal: the pose-based laws have the six eigenvalues -lambda (their
    closed loop is de/dt = -lambda e with an invertible de/dxi)."""
    from pydrake.systems.primitives import Linearize

    T_CO, T_DO = _tutorial_start()
    diagram, camera, _, _, _ = build_drake_loop(ServoParameters(law=law, gain=GAIN, **kwargs), T_CO, T_DO, BOX,
                                                pose_source, log_period=1.0)
    context = diagram.CreateDefaultContext()
    goal_pose = np.concatenate([[1.0, 0, 0, 0], [0.0, 0.0, -0.75]])  # X_WC* = X_C*O^-1 (O = W, R = I)
    camera.set_pose(camera.GetMyMutableContextFromRoot(context), goal_pose)
    A = Linearize(diagram, context, equilibrium_check_tolerance=1e-9).A()
    E, P = _tangent_maps(goal_pose)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(P @ A @ E).real), np.full(6, -GAIN), atol=1e-9)
