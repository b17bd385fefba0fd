"""Eye-to-hand kinematics of the planner, each checked against another formulation: the
object-twist interaction matrix (I-1) by finite differences of the exact rigid motion, the
object Jacobian (R-1) by the seed's flange-Jacobian form (6.33) with the plain DH model, the
fast IK against drake_vs.arm_model.solve_configuration, and the homography pose."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_vs import puma560
from drake_vs.arm_model import solve_configuration
from drake_vs.planning.kinematics import ObjectKinematics, object_interaction_matrix_pixels, solve_object_configuration
from drake_vs.planning.pose_estimation import PoseEstimationError, estimate_object_poses
from drake_vs.planning.synthetic import SIX_POINTS
from drake_vs.planning.workcell import eye_to_hand_workcell
from drake_vs.scenario import ScenarioError, shipped_scenario_path
from drake_vs.se3 import skew


@pytest.fixture(scope="module")
def cell():
    return eye_to_hand_workcell(points_O=SIX_POINTS)


@pytest.fixture(scope="module")
def kinematics(cell):
    return ObjectKinematics(cell.arm(), cell.intrinsics, cell.points_O)


def _exp_so3(w):
    a = np.linalg.norm(w)
    if a == 0:
        return np.eye(3)
    k = skew(w / a)
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def test_object_interaction_matrix_matches_finite_differences(cell):
    R_CO = RotationMatrix(RollPitchYaw(np.radians([170.0, -25.0, 10.0]))).matrix()
    p_CO = np.array([0.03, -0.02, 0.38])
    twist = np.array([0.04, -0.03, 0.02, 0.3, -0.5, 0.2])

    def pixels(h):
        # The object moved by the constant twist for h seconds: p += h upsilon, R = exp(h[omega]x) R.
        R = _exp_so3(h * twist[3:]) @ R_CO
        P = (cell.points_O @ R.T) + p_CO + h * twist[:3]
        return cell.intrinsics.normalized_to_pixel(P[:, :2] / P[:, 2:]).ravel()

    P = cell.points_O @ R_CO.T + p_CO
    L = object_interaction_matrix_pixels(pixels(0.0).reshape(-1, 2), P[:, 2], cell.points_O @ R_CO.T, cell.intrinsics)
    h = 1e-6
    numeric = (pixels(h) - pixels(-h)) / (2 * h)
    np.testing.assert_allclose(L @ twist, numeric, rtol=1e-7, atol=1e-6)


def test_object_jacobian_matches_the_seeds_flange_jacobian_form(cell, kinematics):
    """eq. (6.33): qdot = J^+ [[I, [R_BE r_EO]x], [0, I]] blockdiag(R_BC, R_BC) v_o, with the
    flange Jacobian J of the plain DH model (the world is the base frame here)."""
    q = cell.q_guess
    state = kinematics.state(q)
    X_BE = puma560.dh_forward_kinematics(q)
    r_EO_B = X_BE[:3, :3] @ cell.X_EO.translation()
    R_BC = cell.X_WC.rotation().matrix()
    grasp = np.block([[np.eye(3), skew(r_EO_B)], [np.zeros((3, 3)), np.eye(3)]])
    to_base = np.kron(np.eye(2), R_BC)
    qdot_seed_map = np.linalg.pinv(puma560.dh_geometric_jacobian(q)) @ grasp @ to_base
    np.testing.assert_allclose(np.linalg.pinv(state.J_o), qdot_seed_map, atol=1e-9)


def test_object_jacobian_matches_finite_differences_of_the_pose(cell, kinematics):
    q = cell.q_guess + np.radians([3, -2, 4, 5, -6, 7])
    J = kinematics.state(q).J_o
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        a, b = kinematics.state(q + dq).X_CO, kinematics.state(q - dq).X_CO
        upsilon = (a.translation() - b.translation()) / (2 * h)
        dR = (a.rotation().matrix() - b.rotation().matrix()) / (2 * h) @ kinematics.state(q).X_CO.rotation().matrix().T
        omega = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[:, j], np.r_[upsilon, omega], atol=1e-7)


def test_fast_configuration_solver_agrees_with_arm_model(cell, kinematics):
    target = kinematics.state(cell.q_guess + np.radians([4, -3, 5, -6, 8, 10])).X_CO
    q_fast = solve_object_configuration(kinematics, target, cell.q_guess)
    q_ref = solve_configuration(kinematics.arm, target, cell.q_guess, tolerance=1e-10)
    np.testing.assert_allclose(q_fast, q_ref, atol=1e-8)
    assert np.allclose(kinematics.state(q_fast).X_CO.GetAsMatrix4(), target.GetAsMatrix4(), atol=1e-10)


def test_unreachable_pose_is_reported(cell, kinematics):
    far = RigidTransform(RotationMatrix(), [0.0, 0.0, 3.0])
    with pytest.raises(RuntimeError, match="no convergence"):
        solve_object_configuration(kinematics, far, cell.q_guess, max_iterations=10)


def test_estimated_poses_are_exact_on_noise_free_pixels(cell):
    R = np.array([RotationMatrix(RollPitchYaw(np.radians([180 + a, -30 + 2 * a, a]))).matrix() for a in range(5)])
    p = np.array([[0.01 * a, -0.02, 0.35 + 0.01 * a] for a in range(5)])
    P = np.einsum("kij,nj->kni", R, cell.points_O) + p[:, None]
    pixels = cell.intrinsics.normalized_to_pixel(P[..., :2] / P[..., 2:])
    p_est, R_est = estimate_object_poses(pixels, cell.points_O, cell.intrinsics)
    np.testing.assert_allclose(p_est, p, atol=1e-12)
    np.testing.assert_allclose(R_est, R, atol=1e-10)
    # drake_vs.pose's estimator (EPnP) also takes an object whose points are not coplanar.
    bent = cell.points_O.copy()
    bent[0, 2] = 0.01
    P = np.einsum("kij,nj->kni", R, bent) + p[:, None]
    p_est, R_est = estimate_object_poses(cell.intrinsics.normalized_to_pixel(P[..., :2] / P[..., 2:]), bent,
                                         cell.intrinsics)
    np.testing.assert_allclose(p_est, p, atol=1e-12)
    np.testing.assert_allclose(R_est, R, atol=1e-10)
    with pytest.raises(PoseEstimationError, match=r"frame 2: .*collinear"):
        edge_on = pixels.copy()
        edge_on[2, :, 1] = 240.0  # the plane seen edge-on: the image points on a line
        estimate_object_poses(edge_on, cell.points_O, cell.intrinsics)


def test_workcell_errors_name_the_file_and_field(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(shipped_scenario_path("puma_eye_in_hand").read_text())
    with pytest.raises(ScenarioError, match=r"s\.yaml: robot\.mount: planning needs an eye_to_hand"):
        eye_to_hand_workcell(path)
