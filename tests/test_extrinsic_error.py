"""The extrinsic calibration error of an eye-to-hand cell (sensor.calibration_error.extrinsic_rotation_deg):
the controller's IK believes the camera at X_WC Rot(r) while the true camera projects.  Checked
against the Jacobian identity J_believed = Ad(R)^-1 J_true, the arm's realized twist, the
nominal run (zero error) and the closed loop (the goal is still reached; only the path moves)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_vs.arm_model import ArmModel
from drake_vs.scenario import (
    ScenarioError,
    believed_camera_mount,
    load_scenario,
    scenario_from_yaml,
    scenario_to_yaml,
    scenario_with,
)
from drake_vs.simulation import simulate

FIELD = "sensor.calibration_error.extrinsic_rotation_deg"
E2H = load_scenario("puma_eye_to_hand")
#: 5 deg about an axis across the optical axis and along it.
R_DEG = [3.0, -2.4, 3.2]


def rotation(r_deg) -> np.ndarray:
    """Rot(r) independently of drake_vs (scipy's rotation vector)."""
    return Rotation.from_rotvec(np.radians(r_deg)).as_matrix()


def block(R) -> np.ndarray:
    return np.block([[R, np.zeros((3, 3))], [np.zeros((3, 3)), R]])


@pytest.mark.parametrize("name,value,message", [
    ("tutorial4pts", [0.0, 0.0, 1.0], r"extrinsic_rotation_deg: \[0.0, 0.0, 1.0\]: an extrinsic error needs an "
                                      r"eye-to-hand arm \(robot.mount: eye_to_hand\)"),
    ("puma_eye_in_hand", [1.0, 0.0, 0.0], r"robot.mount: eye_in_hand has none \(a hand-eye X_EC error is not modelled\)"),
    ("puma_eye_to_hand", [200.0, 0.0, 0.0], r"extrinsic_rotation_deg\[0\]: 200 deg is outside its range \[-180, 180\] deg"),
    ("puma_eye_to_hand", [150.0, 150.0, 0.0], r"a rotation of 212.132 deg: give the same rotation with an angle of at "
                                              r"most 180 deg"),
    ("puma_eye_to_hand", [1.0, 0.0], r"needs a rotation vector \[rx, ry, rz\]"),
])
def test_the_field_is_refused_where_it_means_nothing_or_out_of_range(name, value, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_with(load_scenario(name), **{FIELD: value})


def test_a_zero_rotation_is_accepted_anywhere_and_the_field_survives_yaml():
    for name in ("tutorial4pts", "puma_eye_in_hand"):
        scenario_with(load_scenario(name), **{FIELD: [0.0, 0.0, 0.0]})
    s = scenario_with(E2H, **{FIELD: R_DEG})
    back = scenario_from_yaml(scenario_to_yaml(s))
    assert back.sensor.calibration_error.extrinsic_rotation_deg == R_DEG


def test_the_believed_camera_is_the_true_one_turned_about_its_centre():
    s = scenario_with(E2H, **{FIELD: R_DEG})
    true = E2H.robot.camera_mount(E2H.where("robot")).X_parent_C
    believed = believed_camera_mount(s).X_parent_C
    np.testing.assert_allclose(believed.translation(), true.translation(), atol=0)
    np.testing.assert_allclose(believed.rotation().matrix(), true.rotation().matrix() @ rotation(R_DEG), atol=1e-15)
    assert believed_camera_mount(E2H).X_parent_C.IsExactlyEqualTo(true)


def test_the_believed_relative_jacobian_is_the_true_one_turned_back():
    """J_rel_believed(q) = Ad(R^-1) J_rel(q): X_C'O = R^-1 X_CO for the believed frame C'."""
    s = scenario_with(E2H, **{FIELD: R_DEG})
    true_arm = ArmModel(E2H.robot.camera_mount(E2H.where("robot")))
    believed_arm = ArmModel(believed_camera_mount(s))
    R = rotation(R_DEG)
    q0 = E2H.robot.q_initial()
    for dq in (np.zeros(6), np.radians([5.0, -3.0, 4.0, 10.0, -7.0, 12.0])):
        J = true_arm.relative_twist_jacobian(true_arm.context_at(q0 + dq))
        J_b = believed_arm.relative_twist_jacobian(believed_arm.context_at(q0 + dq))
        np.testing.assert_allclose(J_b, block(R.T) @ J, atol=1e-12)


def test_no_extrinsic_error_is_the_nominal_run():
    short = scenario_with(E2H, **{"simulation.duration": 1.0})
    nominal = simulate(short).log.columns()
    zero = simulate(scenario_with(short, **{FIELD: [0.0, 0.0, 0.0]})).log.columns()
    turned = simulate(scenario_with(short, **{FIELD: R_DEG})).log.columns()
    assert nominal.keys() == zero.keys()
    for name in nominal:
        np.testing.assert_array_equal(zero[name], nominal[name], err_msg=name)
    assert np.abs(turned["p_CO_x"] - nominal["p_CO_x"]).max() > 1e-4  # the test can tell a difference


def test_the_arm_realizes_the_commanded_twist_turned_from_the_believed_to_the_true_camera():
    """At the first frame (q_d = q0) the IK solves J_believed qdot = alpha xi, so the true
    relative twist is J_rel(q0) qdot = alpha [R v; R w]."""
    s = scenario_with(E2H, **{FIELD: R_DEG, "simulation.duration": 0.1})
    result = simulate(s)
    log, arm = result.log, result.loop.robot.arm
    qdot = np.array([log.extra_columns[f"qdot_cmd{j}"][0] for j in range(6)])
    xi = log.twist[0]
    realized = arm.relative_twist_jacobian(arm.context_at(E2H.robot.q_initial())) @ qdot
    predicted = block(rotation(R_DEG)) @ xi
    alpha = realized @ predicted / (predicted @ predicted)
    assert 0.5 < alpha <= 1.0 + 1e-9
    np.testing.assert_allclose(realized, alpha * predicted, atol=1e-12 * np.abs(xi).max())
    assert np.abs(realized - alpha * xi).max() > 1e-2 * np.abs(xi).max()  # not the commanded twist itself


@pytest.mark.parametrize("law", ["ibvs", "pbvs"])
def test_a_small_error_still_reaches_the_goal_and_moves_only_the_path(law):
    """The goal is taught and measured in the camera frame: the end point stays (both laws), the
    path bends.  What moves is the base-frame position the controller would compute."""
    s = scenario_with(E2H, **{"controller.law": law})
    nominal = simulate(s)
    turned = simulate(scenario_with(s, **{FIELD: R_DEG}))
    assert nominal.summary.verdict == turned.summary.verdict == "converged"
    goal = nominal.loop.geometry.X_CO_desired.translation()
    assert np.linalg.norm(turned.log.p_CO[-1] - goal) < 5e-5
    K = min(len(nominal.log.t), len(turned.log.t))
    deviation = np.linalg.norm(turned.log.p_CO[:K] - nominal.log.p_CO[:K], axis=1).max()
    assert 1e-3 < deviation < 0.05
