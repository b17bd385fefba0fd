"""The arm-side LeafSystems on their own: fixed inputs by port name, outputs against
references computed another way."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator

from drake_vs import load_scenario, puma560
from drake_vs.arm_model import EYE_IN_HAND, EYE_TO_HAND, ArmModel, Mount
from drake_vs.interaction import interaction_matrix_from_features
from drake_vs.projection import project_points
from drake_vs.se3 import rigid_transform_from_pose_vector
from drake_vs.systems.arm_frame_poses import ArmFramePoses
from drake_vs.systems.resolved_rate_ik import IK_OK, IK_STUCK, ResolvedRateIK
from drake_vs.systems.visual_computed_torque import VisualComputedTorque

from conftest import autodiff_and_finite_difference_jacobians


def _mount_of(scenario):
    return scenario.robot.camera_mount(scenario.where("robot"))


X_EC = RigidTransform(RollPitchYaw(0, 0, -np.pi / 2), [0, 0, 0.1])
EYE_IN_HAND_MOUNT = Mount(EYE_IN_HAND, X_EC, RigidTransform(RollPitchYaw(-np.pi / 2, 0, -np.pi / 2), [1.196, -0.150, 0.657]))
P_OP = np.array([[-0.075, -0.075, 0.0], [0.075, -0.075, 0.0], [0.075, 0.075, 0.0], [-0.075, 0.075, 0.0]])


def test_arm_frame_poses_against_dh_kinematics(rng):
    arm = ArmModel(EYE_IN_HAND_MOUNT)
    system = ArmFramePoses(arm)
    context = system.CreateDefaultContext()
    q = puma560.Q_READY + rng.uniform(-0.3, 0.3, 6)
    system.GetInputPort("robot_state").FixValue(context, np.r_[q, np.zeros(6)])
    X_WC = rigid_transform_from_pose_vector(system.GetOutputPort("camera_pose").Eval(context))
    expected = puma560.dh_forward_kinematics(q) @ X_EC.GetAsMatrix4()  # base at the world origin
    np.testing.assert_allclose(X_WC.GetAsMatrix4(), expected, atol=1e-12)
    X_WO = rigid_transform_from_pose_vector(system.GetOutputPort("target_pose").Eval(context))
    np.testing.assert_allclose(X_WO.GetAsMatrix4(), EYE_IN_HAND_MOUNT.X_parent_O.GetAsMatrix4(), atol=1e-12)


def _ik_after_one_sample(arm, q, twist, period=0.1):
    ik = ResolvedRateIK(arm, period)
    simulator = Simulator(ik)
    context = simulator.get_mutable_context()
    ik.GetInputPort("camera_twist").FixValue(context, twist)
    ik.GetInputPort("commanded_position").FixValue(context, q)
    simulator.AdvanceTo(0.5 * period)  # the sample at t = 0
    return (ik.GetOutputPort("joint_velocity_command").Eval(context),
            ik.GetOutputPort("ik_status").Eval(context)[0], ik.GetOutputPort("ik_scaling").Eval(context)[0])


def test_resolved_rate_realizes_the_twist_away_from_limits():
    arm = ArmModel(EYE_IN_HAND_MOUNT)
    twist = np.array([0.01, -0.02, 0.015, 0.05, -0.03, 0.1])
    qdot, status, alpha = _ik_after_one_sample(arm, puma560.Q_READY, twist)
    J = arm.relative_twist_jacobian(arm.context_at(puma560.Q_READY))
    np.testing.assert_allclose(qdot, np.linalg.solve(J, twist), atol=1e-6)  # square, full rank: unique
    assert status == IK_OK and alpha == pytest.approx(1.0, abs=1e-6)


def test_resolved_rate_scales_down_at_velocity_and_position_limits():
    arm = ArmModel(EYE_IN_HAND_MOUNT)
    J = arm.relative_twist_jacobian(arm.context_at(puma560.Q_READY))
    fast = 20 * J @ np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.3])  # needs 6 rad/s on joint 6 (limit 5.7)
    qdot, status, alpha = _ik_after_one_sample(arm, puma560.Q_READY, fast)
    assert np.all(np.abs(qdot) <= arm.velocity_limits + 1e-9)
    np.testing.assert_allclose(J @ qdot, alpha * fast, atol=1e-6)  # same direction, scaled
    assert 0.5 < alpha < 1.0
    # Joint 5 at its upper limit, commanded further up: the IK cannot keep the direction.
    q = puma560.Q_READY.copy()
    q[4] = arm.joint_limits[4, 1]
    up = arm.relative_twist_jacobian(arm.context_at(q)) @ np.array([0, 0, 0, 0, 1.0, 0])
    qdot, status, alpha = _ik_after_one_sample(arm, q, up)
    assert q[4] + 0.1 * qdot[4] <= arm.joint_limits[4, 1] + 1e-9
    assert status == IK_STUCK and alpha < 0.01


@pytest.mark.parametrize("kind", [EYE_IN_HAND, EYE_TO_HAND])
def test_visual_computed_torque_produces_the_commanded_feature_acceleration(kind, rng):
    """tau applied to the plant gives qddot with J_s qddot + Jdot_s qdot = -Kd e' - Kp e (in the
    range of J_s), checked by finite differences of the features along the resulting motion."""
    mount = EYE_IN_HAND_MOUNT if kind == EYE_IN_HAND else _mount_of(load_scenario("puma_eye_to_hand"))
    arm = ArmModel(mount)
    q = puma560.Q_READY + rng.uniform(-0.05, 0.05, 6)
    qdot = rng.uniform(-0.2, 0.2, 6)
    kp, kd = 4.0, 3.0

    def measure(qq):
        X_CO = arm.X_CO(arm.context_at(qq))
        xy, Z = project_points(P_OP @ X_CO.rotation().matrix().T + X_CO.translation())
        return xy.reshape(-1), Z

    s, Z = measure(q)
    s_star = s + rng.normal(scale=0.02, size=8)
    vct = VisualComputedTorque(arm, 4, kp, kd)
    context = vct.CreateDefaultContext()
    for name, value in (("features", s), ("depths", Z), ("desired_features", s_star), ("robot_state", np.r_[q, qdot])):
        vct.GetInputPort(name).FixValue(context, value)
    tau = vct.GetOutputPort("actuation").Eval(context)
    # Drake clamps actuation at the effort limits: the identity below holds only inside them.
    assert np.all(np.abs(tau) < arm.torque_limits), (tau, arm.torque_limits)
    # The plant's forward dynamics under tau (the same model, with damping and rotor inertia).
    plant = arm.plant
    plant_context = arm.context_at(q, qdot)
    plant.get_actuation_input_port().FixValue(plant_context, tau)
    qddot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[6:]
    # Feature acceleration by central differences along q(t) = q + qdot t + qddot t^2 / 2.
    h = 1e-4
    s_plus, _ = measure(q + h * qdot + 0.5 * h * h * qddot)
    s_minus, _ = measure(q - h * qdot + 0.5 * h * h * qddot)
    e_ddot = (s_plus - 2 * s + s_minus) / (h * h)
    J_s = interaction_matrix_from_features(s, Z) @ arm.relative_twist_jacobian(arm.context_at(q))
    e_dot = J_s @ qdot
    target = -kd * e_dot - kp * (s - s_star)
    P = J_s @ np.linalg.pinv(J_s)  # what 6 joints can produce in an 8-D feature space
    np.testing.assert_allclose(P @ e_ddot, P @ target, atol=2e-4 * np.abs(target).max() + 1e-6)
    np.testing.assert_allclose(vct.GetOutputPort("camera_twist").Eval(context),
                               arm.relative_twist_jacobian(arm.context_at(q)) @ qdot, atol=1e-12)


def test_visual_computed_torque_autodiff_copy_agrees(rng):
    arm = ArmModel(EYE_IN_HAND_MOUNT)
    vct = VisualComputedTorque(arm, 4, 4.0, 4.0)
    ad = vct.ToAutoDiffXd()
    q = puma560.Q_READY
    inputs = {"features": rng.uniform(-0.2, 0.2, 8), "depths": rng.uniform(0.4, 0.6, 4),
              "desired_features": rng.uniform(-0.2, 0.2, 8), "robot_state": np.r_[q, rng.uniform(-0.1, 0.1, 6)]}
    c1, c2 = vct.CreateDefaultContext(), ad.CreateDefaultContext()
    for name, value in inputs.items():
        vct.GetInputPort(name).FixValue(c1, value)
        ad.GetInputPort(name).FixValue(c2, value)
    tau_ad = np.array([v.value() for v in ad.GetOutputPort("actuation").Eval(c2)])
    np.testing.assert_allclose(tau_ad, vct.GetOutputPort("actuation").Eval(c1), rtol=1e-6, atol=1e-6)
    # d tau / d x by AutoDiff against central differences (the law itself takes a 1e-6 forward
    # difference for Jdot, so the outer step is larger and the tolerance looser).
    J_ad, J_fd = autodiff_and_finite_difference_jacobians(vct, inputs, "robot_state", "actuation", step=1e-5)
    np.testing.assert_allclose(J_ad, J_fd, atol=1e-4 * np.abs(J_fd).max())


def test_commanded_position_is_bit_for_bit_an_integrator_plus_the_start(rng):
    """The arm loop's q_d (one AffineSystem) against what it replaced, Drake's
    DiscreteTimeIntegrator plus an Adder of the constant q0, in one diagram driven by the same
    held joint rates (changing every 33 steps, signs and magnitudes mixed): equal bit for bit
    at every one of 2000 steps."""
    from pydrake.systems.framework import DiagramBuilder, LeafSystem
    from pydrake.systems.primitives import Adder, ConstantVectorSource, DiscreteTimeIntegrator, LogVectorOutput

    from drake_vs.loops.arm_parts import commanded_position_system, set_commanded_displacement

    h, n = 0.001, 6
    q0 = rng.uniform(-3, 3, n)
    rates = rng.normal(0, 1, (70, n)) * np.logspace(-6, 0, n)

    class HeldRates(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorOutputPort("rate", n, lambda c, out: out.SetFromVector(
                rates[min(int(round(c.get_time() / h)) // 33, len(rates) - 1)]))

    builder = DiagramBuilder()
    rate = builder.AddSystem(HeldRates())
    new = builder.AddSystem(commanded_position_system(q0, h))
    builder.Connect(rate.get_output_port(), new.get_input_port())
    integral = builder.AddSystem(DiscreteTimeIntegrator(n, h))
    builder.Connect(rate.get_output_port(), integral.get_input_port())
    start, old = builder.AddSystem(ConstantVectorSource(q0)), builder.AddSystem(Adder(2, n))
    builder.Connect(start.get_output_port(), old.get_input_port(0))
    builder.Connect(integral.get_output_port(), old.get_input_port(1))
    logs = [LogVectorOutput(system.get_output_port(), builder, publish_period=h) for system in (new, old)]
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(2.0)
    context = simulator.get_context()
    new_log, old_log = (log.FindLog(context) for log in logs)
    assert new_log.data().shape == (n, 2001)
    np.testing.assert_array_equal(new_log.sample_times(), old_log.sample_times())
    np.testing.assert_array_equal(new_log.data(), old_log.data())
    assert np.all(new_log.data()[:, -1] != q0)
    # Setting the integral (the arm analysis' one-frame map) sets q_d = q0 + it.
    mutable = simulator.get_mutable_context()
    set_commanded_displacement(new, new.GetMyMutableContextFromRoot(mutable), np.arange(n))
    np.testing.assert_array_equal(new.get_output_port().Eval(new.GetMyContextFromRoot(mutable)), q0 + np.arange(n))
