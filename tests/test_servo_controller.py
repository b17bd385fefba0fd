"""ServoController on its own: inputs fixed by port name, outputs against references computed
another way (IbvsController itself, Drake's RigidTransform algebra, NumPy solves of the
interaction matrices written out in the test)."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator, Simulator_
from servo_geometry import BOX, SQUARE, goal_of, measure, random_view

from drake_vs.features import ServoParameters
from drake_vs.systems import IbvsController
from drake_vs.systems.ibvs_controller import IbvsParameters
from drake_vs.systems.servo_controller import ServoController


def _fix(system, context, **values):
    for name, value in values.items():
        system.GetInputPort(name).FixValue(context, value)


def _point_inputs(rng, n):
    s = rng.uniform(-0.3, 0.3, 2 * n)
    return dict(features=s, depths=rng.uniform(0.5, 2.0, n),
                desired_features=s + rng.normal(scale=0.05, size=2 * n), desired_depths=rng.uniform(0.5, 2.0, n))


IBVS_CASES = [
    dict(gain=0.8),
    dict(gain=0.8, depth_mode="desired"),
    dict(gain=0.8, depth_mode="mean"),
    dict(gain=0.8, depth_mode="constant", constant_depth=0.9),
    dict(gain=3.0, pseudo_inverse="damped", damping=0.05, max_linear_speed=0.02, max_angular_speed=0.1),
]


@pytest.mark.parametrize("kwargs", IBVS_CASES)
@pytest.mark.parametrize("period", [0.0, 0.04])
def test_ibvs_law_gives_exactly_ibvs_controllers_twists(rng, kwargs, period):
    n = 5
    ibvs = IbvsController(n, IbvsParameters(period=period, **kwargs))
    servo = ServoController(n, ServoParameters(law="ibvs", period=period, **kwargs))
    for trial in range(20):
        inputs = _point_inputs(rng, n)
        if trial % 3 == 1:
            inputs["feature_valid"] = (rng.uniform(size=n) > 0.3).astype(float)
        if trial % 3 == 2:
            inputs["feature_valid"] = np.ones(n)
            inputs["depths"][1] = np.nan  # a missing depth measurement
        outputs = []
        for system in (ibvs, servo):
            simulator = Simulator(system)
            context = simulator.get_mutable_context()
            _fix(system, context, **inputs)
            simulator.Initialize()
            outputs.append([system.GetOutputPort(name).Eval(context).copy()
                            for name in ("camera_twist", "feature_error", "interaction_condition")])
        for a, b in zip(*outputs):
            np.testing.assert_array_equal(a, b)


def _pose_inputs(rng, points):
    T_CO, T_DO = random_view(rng), random_view(rng, tilt=0.3)
    m, g = measure(T_CO, points), goal_of(T_DO, points)
    return T_CO, T_DO, dict(features=m.features, depths=m.depths, desired_features=g.features,
                            desired_depths=g.depths, pose_CO=m.pose_CO, desired_pose_CO=g.pose_CO)


def _drake_pbvs(T_CO, T_DO, gain, variant):
    """PBVS by Drake's RigidTransform algebra: X_C*C = X_C*O X_CO^-1."""
    X_CO, X_DO = RigidTransform(T_CO), RigidTransform(T_DO)
    X_DC = X_DO @ X_CO.inverse()
    aa = X_DC.rotation().ToAngleAxis()
    tu = aa.angle() * aa.axis()
    w = -gain * tu
    if variant == "camera_in_desired":
        v = -gain * X_DC.rotation().inverse().multiply(X_DC.translation())
    else:
        p, p_star = X_CO.translation(), X_DO.translation()
        v = gain * (p - p_star) + np.cross(p, w)
    return np.concatenate([v, w])


@pytest.mark.parametrize("variant", ["camera_in_desired", "target_in_camera"])
def test_pbvs_against_drake_rigid_transforms(rng, variant):
    controller = ServoController(4, ServoParameters(law="pbvs", gain=0.7, pbvs_translation=variant))
    context = controller.CreateDefaultContext()
    for _ in range(10):
        T_CO, T_DO, inputs = _pose_inputs(rng, SQUARE)
        _fix(controller, context, **inputs)
        np.testing.assert_allclose(controller.camera_twist_output.Eval(context), _drake_pbvs(T_CO, T_DO, 0.7, variant),
                                   atol=1e-12)
        e = controller.feature_error_output.Eval(context)
        assert e.shape == (6,)
        X_DC = RigidTransform(T_DO) @ RigidTransform(T_CO).inverse()
        np.testing.assert_allclose(np.linalg.norm(e[3:]), X_DC.rotation().ToAngleAxis().angle(), atol=1e-12)


def _hybrid_reference(T_CO, T_DO, p_OP, gain):
    """2.5-D law from the interaction matrix written out and a NumPy solve: v = -gain L^-1 e."""
    p, p_d = T_CO[:3, :3] @ p_OP + T_CO[:3, 3], T_DO[:3, :3] @ p_OP + T_DO[:3, 3]
    x, y, Z = p[0] / p[2], p[1] / p[2], p[2]
    X_DC = RigidTransform(T_DO) @ RigidTransform(T_CO).inverse()
    aa = X_DC.rotation().ToAngleAxis()
    theta, u = aa.angle(), aa.axis()
    e = np.concatenate([[x - p_d[0] / p_d[2], y - p_d[1] / p_d[2], np.log(Z / p_d[2])], theta * u])
    U = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    sinc = lambda a: np.sinc(a / np.pi)
    L = np.zeros((6, 6))
    L[:3, :3] = np.array([[-1, 0, x], [0, -1, y], [0, 0, -1]]) / Z
    L[:3, 3:] = [[x * y, -(1 + x * x), y], [1 + y * y, -x * y, -x], [-y, x, 0]]
    L[3:, 3:] = np.eye(3) + theta / 2 * U + (1 - sinc(theta) / sinc(theta / 2) ** 2) * U @ U
    return -gain * np.linalg.solve(L, e), np.linalg.cond(L)


def test_hybrid_against_the_written_out_interaction_matrix(rng):
    controller = ServoController(6, ServoParameters(law="hybrid", gain=0.6), target_points=BOX)
    context = controller.CreateDefaultContext()
    for _ in range(10):
        T_CO, T_DO, inputs = _pose_inputs(rng, BOX)
        _fix(controller, context, **inputs)
        expected, cond = _hybrid_reference(T_CO, T_DO, BOX.mean(axis=0), 0.6)
        np.testing.assert_allclose(controller.camera_twist_output.Eval(context), expected, atol=1e-12)
        assert controller.interaction_condition_output.Eval(context)[0] == pytest.approx(cond, rel=1e-9)


def _partitioned_reference(inputs, gain, gain_wz, gain_vz):
    """The partitioned law from its definition, with NumPy (square target: hull = all 4 points
    in order, the farthest desired pair by brute force)."""
    s, Z, s_d = inputs["features"], inputs["depths"], inputs["desired_features"]
    xy, xy_d = s.reshape(-1, 2), s_d.reshape(-1, 2)
    n = len(Z)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    i, j = max(pairs, key=lambda ij: np.linalg.norm(xy_d[ij[0]] - xy_d[ij[1]]))
    angle = lambda q: np.arctan2(q[j, 1] - q[i, 1], q[j, 0] - q[i, 0])
    area = lambda q: 0.5 * abs(sum(q[k, 0] * q[(k + 1) % n, 1] - q[(k + 1) % n, 0] * q[k, 1] for k in range(n)))
    L = np.vstack([[[-1 / z, 0, x / z, x * y, -(1 + x * x), y], [0, -1 / z, y / z, 1 + y * y, -x * y, -x]]
                   for (x, y), z in zip(xy, Z)])
    h = 1e-7  # d log sigma / d v_z: the area's rate along v_z, by a central difference of the points' motion
    rate = L[:, 2].reshape(-1, 2)
    L_sigma_vz = (np.log(np.sqrt(area(xy + h * rate))) - np.log(np.sqrt(area(xy - h * rate)))) / (2 * h)
    d_theta = (angle(xy) - angle(xy_d) + np.pi) % (2 * np.pi) - np.pi
    w_z = gain_wz * d_theta
    v_z = -gain_vz * np.log(np.sqrt(area(xy) / area(xy_d))) / L_sigma_vz
    rest = -np.linalg.pinv(L[:, [0, 1, 3, 4]]) @ (gain * (s - s_d) + L[:, 2] * v_z + L[:, 5] * w_z)
    return np.array([rest[0], rest[1], v_z, rest[2], rest[3], w_z])


def test_partitioned_against_its_definition(rng):
    controller = ServoController(4, ServoParameters(law="partitioned", gain=0.5, gain_wz=0.8, gain_vz=0.3))
    context = controller.CreateDefaultContext()
    for _ in range(10):
        _, _, inputs = _pose_inputs(rng, SQUARE)
        del inputs["pose_CO"], inputs["desired_pose_CO"]
        _fix(controller, context, **inputs)
        np.testing.assert_allclose(controller.camera_twist_output.Eval(context),
                                   _partitioned_reference(inputs, 0.5, 0.8, 0.3), atol=1e-8)
        assert controller.feature_error_output.Eval(context).shape == (10,)


def test_invalid_pose_stops_the_camera_and_says_why(rng):
    controller = ServoController(4, ServoParameters(law="pbvs", gain=0.5))
    context = controller.CreateDefaultContext()
    _, _, inputs = _pose_inputs(rng, SQUARE)
    _fix(controller, context, pose_valid=[0.0], **inputs)
    np.testing.assert_array_equal(controller.camera_twist_output.Eval(context), np.zeros(6))
    assert controller.interaction_condition_output.Eval(context)[0] == float("inf")
    assert controller.stop_reason(context) == "the pose is not valid"
    np.testing.assert_array_equal(controller.feature_error_output.Eval(context), np.zeros(6))
    controller.GetInputPort("pose_valid").FixValue(context, [1.0])
    assert controller.stop_reason(context) is None
    assert np.abs(controller.camera_twist_output.Eval(context)).max() > 0


def test_hybrid_with_a_lost_reference_point_stops(rng):
    controller = ServoController(4, ServoParameters(law="hybrid", gain=0.5, reference_point=2), target_points=SQUARE)
    context = controller.CreateDefaultContext()
    _, _, inputs = _pose_inputs(rng, SQUARE)
    _fix(controller, context, feature_valid=[1, 1, 1, 1.0], **inputs)
    assert np.abs(controller.camera_twist_output.Eval(context)).max() > 0
    _fix(controller, context, feature_valid=[1, 1, 0, 1.0])
    np.testing.assert_array_equal(controller.camera_twist_output.Eval(context), np.zeros(6))
    assert controller.stop_reason(context) == "hybrid (2.5-D): the reference point 2 is not valid in the image"


def test_partitioned_with_lost_points(rng):
    controller = ServoController(6, ServoParameters(law="partitioned", gain=0.5))
    context = controller.CreateDefaultContext()
    _, _, inputs = _pose_inputs(rng, BOX)
    del inputs["pose_CO"], inputs["desired_pose_CO"]
    _fix(controller, context, feature_valid=[1, 1, 0, 1, 1, 1.0], **inputs)
    e = controller.feature_error_output.Eval(context)
    assert e.shape == (14,) and e[4] == e[5] == 0.0 and np.abs(e[:4]).min() > 0
    _fix(controller, context, feature_valid=[1, 0, 0, 1, 0, 0.0])
    np.testing.assert_array_equal(controller.camera_twist_output.Eval(context), np.zeros(6))
    assert "at least 3" in controller.stop_reason(context)


@pytest.mark.parametrize("law", ["ibvs", "pbvs", "hybrid", "partitioned"])
@pytest.mark.parametrize("period", [0.0, 0.1])
def test_autodiff_copy_agrees(rng, law, period):
    controller = ServoController(6, ServoParameters(law=law, gain=0.5, period=period), target_points=BOX)
    ad = controller.ToAutoDiffXd()
    _, _, inputs = _pose_inputs(rng, BOX)
    if law in ("ibvs", "partitioned"):
        del inputs["pose_CO"], inputs["desired_pose_CO"]
    outputs = []
    for system, make_simulator in ((controller, Simulator), (ad, Simulator_[AutoDiffXd])):
        simulator = make_simulator(system)
        context = simulator.get_mutable_context()
        _fix(system, context, **inputs)
        simulator.Initialize()
        outputs.append([[getattr(v, "value", lambda v=v: v)() for v in system.GetOutputPort(name).Eval(context)]
                        for name in ("camera_twist", "feature_error")])
    for a, b in zip(*outputs):
        np.testing.assert_allclose(a, b, atol=1e-14)


def test_sampled_law_holds_its_twist(rng):
    controller = ServoController(4, ServoParameters(law="hybrid", gain=0.5, period=0.1), target_points=SQUARE)
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    T_CO, T_DO, inputs = _pose_inputs(rng, SQUARE)
    _fix(controller, context, **inputs)
    simulator.Initialize()
    first = controller.camera_twist_output.Eval(context).copy()
    np.testing.assert_allclose(first, _hybrid_reference(T_CO, T_DO, SQUARE.mean(axis=0), 0.5)[0], atol=1e-12)
    _, _, changed = _pose_inputs(rng, SQUARE)
    simulator.AdvanceTo(0.05)
    _fix(controller, context, **changed)
    simulator.AdvanceTo(0.099)
    np.testing.assert_array_equal(controller.camera_twist_output.Eval(context), first)
    simulator.AdvanceTo(0.1001)
    assert np.abs(controller.camera_twist_output.Eval(context) - first).max() > 1e-6


@pytest.mark.parametrize("kwargs,match", [
    (dict(law="bogus"), "law 'bogus'"), (dict(law="pbvs", gain=0.0), "gain must be positive"),
    (dict(law="pbvs", depth_mode="constant", constant_depth=1.0), "does not apply"),
    (dict(law="partitioned", gain_wz=-1.0), "gain_wz"),
    (dict(law="ibvs", discretization="exact_hold", period=0.1), "pose-based"),
    (dict(law="pbvs", discretization="exact_hold"), "sampled"),
    (dict(law="hybrid", discretization="exact_hold", period=0.1, pseudo_inverse="damped"), "closed form"),
    (dict(law="pbvs", reference_point=1), "hybrid law only"),
    (dict(law="pbvs", pbvs_translation="sideways"), "pbvs_translation 'sideways'"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ServoParameters(**kwargs)


def test_constructor_checks():
    with pytest.raises(ValueError, match="at least 3 points"):
        ServoController(2, ServoParameters())
    with pytest.raises(ValueError, match="needs target_points"):
        ServoController(4, ServoParameters(law="hybrid"))
    with pytest.raises(ValueError, match="reference_point index 7"):
        ServoController(4, ServoParameters(law="hybrid", reference_point=7), target_points=SQUARE)
    pbvs = ServoController(4, ServoParameters(law="pbvs"))
    assert pbvs.GetInputPort("pose_CO").size() == 7 and not ServoController(4, ServoParameters()).HasInputPort("pose_CO")
