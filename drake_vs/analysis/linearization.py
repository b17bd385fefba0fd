"""The kinematic IBVS loop linearized at its equilibrium (the desired pose).

Continuous law.  The Diagram's state is the FreeCamera's ``[q_WC; p_WC]`` (7).  Drake's
``Linearize`` (AutoDiffXd through the scalar-templated systems) and a central finite
difference of the time derivatives both give the 7 x 7 matrix A.  Restricted to the 6-D
tangent space of camera-body perturbations ``X_WC = X_WC* exp(xi^)``, ``xi = [dp_C; dtheta_C]``,
it must equal the closed form ``-lambda L_hat^+ L*``; the seventh direction is the
quaternion's norm, held at 1 by the FreeCamera's correction term (eigenvalue
``-2 * QUATERNION_NORM_GAIN``), not a property of the loop.

Sampled law with period T (zero-order hold, no delay).  Over one period
``xi_{k+1} = (I - lambda T L_hat^+ L*) xi_k``: eigenvalues ``mu_i = 1 - lambda T sigma_i``
with ``sigma_i = eig(L_hat^+ L*)``, stable iff every ``|mu_i| < 1``, i.e.
``lambda < 2 Re(sigma_i) / (T |sigma_i|^2)`` for all i; with ``L_hat = L*`` (sigma = 1) this
is the textbook bound ``lambda T < 2``.  The actual Diagram's one-period map is measured by
simulating one period from perturbed poses (central differences) and compared with it.

Every law: the loop is the scenario's (``controller.law``).  The closed forms hold with the
law's own ``(L*, L_hat)`` (:func:`~drake_vs.analysis.local.law_goal_matrices`): for pbvs and
hybrid ``L_hat^+ L* = I``, so the six eigenvalues are -lambda (and ``1 - lambda T`` sampled),
exactly with the true pose or an estimate from exact intrinsics.  The partitioned law has no
such closed form: its eigenvalues are Drake's (continuous) and the simulated map's (sampled),
and the report says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import Linearize

from drake_vs.analysis.local import law_goal_matrices, sorted_eigenvalues
from drake_vs.loops import Loop, build_free_camera_loop
from drake_vs.scenario import Scenario, scenario_with, servo_parameters
from drake_vs.se3 import (
    compose_pose_with_increment,
    pose_vector_from_rigid_transform,
    quaternion_conjugate,
    quaternion_left_matrix,
    relative_pose_vectors,
    rotation_matrix_from_quaternion,
    se3_exp_pose_increment,
    theta_u_from_quaternion,
)
from drake_vs.systems.free_camera import QUATERNION_NORM_GAIN


def tangent_maps(pose_WC) -> tuple[np.ndarray, np.ndarray]:
    """``(E, P)``: E (7 x 6) maps a body perturbation ``xi = [dp_C; dtheta_C]`` to the change
    of the pose vector ``[q; p_W]``; P (6 x 7) is its left inverse that ignores the quaternion
    norm direction (``P E = I``, ``P q = 0``)."""
    q = np.asarray(pose_WC[:4], dtype=float)
    R = rotation_matrix_from_quaternion(q)
    E = np.zeros((7, 6))
    E[:4, 3:] = 0.5 * quaternion_left_matrix(q)[:, 1:]
    E[4:, :3] = R
    P = np.zeros((6, 7))
    P[:3, 4:] = R.T
    P[3:, :4] = 2.0 * quaternion_left_matrix(quaternion_conjugate(q))[1:, :]
    return E, P


@dataclass(frozen=True)
class ContinuousLinearization:
    """Linearization of the continuous closed loop at the desired pose.

    Attributes:
        A_drake, A_finite_difference: the Diagram's 7 x 7 state matrix by AutoDiff and by
            central differences.
        A_tangent_drake, A_tangent_finite_difference: the same restricted to the 6-D tangent
            (camera body coordinates ``[dp_C; dtheta_C]``).
        A_closed_form: ``-lambda L_hat^+ L*``, or None for a law without that form.
        eigenvalues: of ``A_tangent_drake`` (1/s), sorted by real part.
        eigenvalues_full: of ``A_drake`` (includes the quaternion-norm mode).
        quaternion_norm_eigenvalue: ``-2 * QUATERNION_NORM_GAIN``.
        slowest_time_constant: ``1 / min(-Re(eigenvalues))`` (s); inf if not stable.
        stable: every tangent eigenvalue has a negative real part.
    """

    A_drake: np.ndarray
    A_finite_difference: np.ndarray
    A_tangent_drake: np.ndarray
    A_tangent_finite_difference: np.ndarray
    A_closed_form: np.ndarray | None
    eigenvalues: np.ndarray
    eigenvalues_full: np.ndarray
    quaternion_norm_eigenvalue: float
    slowest_time_constant: float
    stable: bool

    @property
    def drake_vs_finite_difference(self) -> float:
        return float(np.abs(self.A_tangent_drake - self.A_tangent_finite_difference).max())

    @property
    def drake_vs_closed_form(self) -> float:
        """max |A_Drake - closed form| (NaN without a closed form)."""
        if self.A_closed_form is None:
            return float("nan")
        return float(np.abs(self.A_tangent_drake - self.A_closed_form).max())


def finite_difference_state_matrix(diagram, context, step: float = 1e-6) -> np.ndarray:
    """``d xdot / d x`` of a Diagram's continuous state at ``context``, by central differences
    of ``EvalTimeDerivatives`` (the check on Drake's AutoDiff ``Linearize``)."""
    x0 = context.get_continuous_state_vector().CopyToVector()
    A = np.zeros((x0.size, x0.size))
    work = context.Clone()
    for j in range(x0.size):
        columns = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[j] += sign * step
            work.SetContinuousState(x)
            columns.append(diagram.EvalTimeDerivatives(work).CopyToVector())
        A[:, j] = (columns[0] - columns[1]) / (2 * step)
    return A


def _equilibrium_context(loop: Loop):
    context = loop.diagram.CreateDefaultContext()
    camera = loop.free_camera.camera
    camera.set_pose(camera.GetMyMutableContextFromRoot(context), pose_vector_from_rigid_transform(loop.geometry.X_WC_desired))
    return context


def loop_goal_matrices(scenario: Scenario, loop: Loop):
    """``(L*, L_hat)`` of the scenario's law at the goal of ``loop`` (None: no closed form)."""
    pose = loop.controller.pose
    pose_star = pose.desired_pose_CO if pose is not None else pose_vector_from_rigid_transform(loop.geometry.X_CO_desired)
    return law_goal_matrices(servo_parameters(scenario), loop.desired_features, loop.desired_depths, pose_star,
                             loop.point_camera.p_OP)


def linearize_continuous_loop(scenario: Scenario, step: float = 1e-6) -> ContinuousLinearization:
    """Linearize the continuous-law loop of ``scenario`` (a sampled scenario is analysed in
    its continuous limit, T -> 0) at the desired pose."""
    continuous = scenario_with(scenario, **{"controller.period": 0.0})
    loop = build_free_camera_loop(continuous)
    context = _equilibrium_context(loop)
    A_drake = Linearize(loop.diagram, context, equilibrium_check_tolerance=1e-9).A()

    x0 = context.get_continuous_state_vector().CopyToVector()
    A_fd = finite_difference_state_matrix(loop.diagram, context, step)

    E, P = tangent_maps(x0)
    A_tan = P @ A_drake @ E
    A_tan_fd = P @ A_fd @ E
    params = servo_parameters(continuous)
    matrices = loop_goal_matrices(continuous, loop)
    A_closed = None if matrices is None else -params.gain * np.linalg.pinv(matrices[1]) @ matrices[0]
    eig = sorted_eigenvalues(np.linalg.eigvals(A_tan))
    stable = bool(np.all(eig.real < 0))
    return ContinuousLinearization(
        A_drake=A_drake, A_finite_difference=A_fd, A_tangent_drake=A_tan, A_tangent_finite_difference=A_tan_fd,
        A_closed_form=A_closed, eigenvalues=eig, eigenvalues_full=sorted_eigenvalues(np.linalg.eigvals(A_drake)),
        quaternion_norm_eigenvalue=-2.0 * QUATERNION_NORM_GAIN,
        slowest_time_constant=float(1.0 / -eig.real.max()) if stable else float("inf"),
        stable=stable,
    )


@dataclass(frozen=True)
class SampledLinearization:
    """The sampled loop's one-period map at the desired pose.

    Attributes:
        period: T (s); gain: lambda (1/s).
        map_simulated: 6 x 6 Jacobian of the Diagram's one-period map (central differences).
        map_closed_form: ``I - lambda T L_hat^+ L*`` (None for a law without that form).
        eigenvalues: of the closed-form map (else of the simulated one); spectral_radius: max |mu|.
        stable: spectral radius < 1.
        gain_bound: largest lambda keeping every |mu| < 1 (this scenario's L_hat, L*; None
            without a closed form).
        textbook_gain_bound: ``2 / T`` (L_hat = L*).
        contraction_time_constant: ``-T / ln(spectral radius)`` (s).
    """

    period: float
    gain: float
    map_simulated: np.ndarray
    map_closed_form: np.ndarray | None
    eigenvalues: np.ndarray
    spectral_radius: float
    stable: bool
    gain_bound: float | None
    textbook_gain_bound: float
    contraction_time_constant: float

    @property
    def simulated_vs_closed_form(self) -> float:
        """max |simulated - closed-form map| (NaN without a closed form)."""
        if self.map_closed_form is None:
            return float("nan")
        return float(np.abs(self.map_simulated - self.map_closed_form).max())


def _body_perturbation(pose_star, pose) -> np.ndarray:
    """xi ~ [dp_C; theta_u] of ``X* ^-1 X`` (first-order body coordinates)."""
    rel = relative_pose_vectors(pose_star[None, :], pose[None, :])[0]
    return np.concatenate([rel[4:], theta_u_from_quaternion(rel[:4])])


def one_period_map(scenario: Scenario, step: float = 1e-6) -> np.ndarray:
    """6 x 6 Jacobian of the sampled Diagram's map ``xi_k -> xi_{k+1}`` at the goal, by
    simulating one period from ``X* exp(+-step e_j^)``."""
    loop = build_free_camera_loop(scenario)
    camera = loop.free_camera.camera
    T = scenario.controller.period
    pose_star = pose_vector_from_rigid_transform(loop.geometry.X_WC_desired)
    J = np.zeros((6, 6))
    for j in range(6):
        ends = []
        for sign in (1.0, -1.0):
            xi = np.zeros(6)
            xi[j] = sign * step
            q, p = se3_exp_pose_increment(xi, 1.0)
            start = compose_pose_with_increment(pose_star, q, p)
            simulator = Simulator(loop.diagram)
            context = simulator.get_mutable_context()
            camera.set_pose(camera.GetMyMutableContextFromRoot(context), start)
            simulator.Initialize()
            simulator.AdvanceTo(T)
            end = camera.camera_pose_output.Eval(camera.GetMyContextFromRoot(context))
            ends.append(_body_perturbation(pose_star, np.asarray(end)))
        J[:, j] = (ends[0] - ends[1]) / (2 * step)
    return J


def sampled_gain_bound(sigma: np.ndarray, period: float) -> float:
    """Largest gain with ``|1 - gain T sigma_i| < 1`` for all i (inf if none binds; 0 if some
    sigma has a non-positive real part)."""
    sigma = np.asarray(sigma, dtype=complex)
    if np.any(sigma.real <= 0):
        return 0.0
    return float(np.min(2.0 * sigma.real / (period * np.abs(sigma) ** 2)))


def linearize_sampled_loop(scenario: Scenario) -> SampledLinearization:
    if not scenario.controller.period > 0:
        raise ValueError(f"{scenario.source}: controller.period: the sampled analysis needs a period > 0")
    params = servo_parameters(scenario)
    loop = build_free_camera_loop(scenario)
    matrices = loop_goal_matrices(scenario, loop)
    T = params.period
    simulated = one_period_map(scenario)
    if matrices is None:
        M, bound = None, None
        mu = sorted_eigenvalues(np.linalg.eigvals(simulated))
    else:
        L_star, L_hat = matrices
        sigma = np.linalg.eigvals(np.linalg.pinv(L_hat) @ L_star)
        M = np.eye(6) - params.gain * T * np.linalg.pinv(L_hat) @ L_star
        mu = sorted_eigenvalues(np.linalg.eigvals(M))
        bound = sampled_gain_bound(sigma, T)
    radius = float(np.abs(mu).max())
    return SampledLinearization(
        period=T, gain=params.gain, map_simulated=simulated, map_closed_form=M,
        eigenvalues=mu, spectral_radius=radius, stable=radius < 1.0,
        gain_bound=bound, textbook_gain_bound=2.0 / T,
        contraction_time_constant=float(-T / np.log(radius)) if 0 < radius < 1 else float("inf"),
    )
