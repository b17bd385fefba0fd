"""Arm-level linearization: plant, controllers and camera together, at the goal.

* Visual computed torque (continuous plant, continuous law): Drake ``Linearize`` of the whole
  Diagram (AutoDiffXd through the MultibodyPlant, the camera chain and the law), checked by
  central differences of the time derivatives and by the closed form: with an exact model
  and J_s of full column rank the law gives ``qddot = -Kd qdot - Kp dq``, so the 12
  eigenvalues are the roots of ``s^2 + Kd s + Kp`` (each six times).
* Resolved-rate control (IBVS, differential IK at the frame rate, computed torque at 1 kHz
  on a discrete plant): a hybrid discrete system, so its one-frame map (from one camera frame
  to the next) is measured by simulating one frame from perturbed states (central
  differences).  Its eigenvalues must lie inside the unit circle; the slowest should be near
  the kinematic ``1 - lambda T`` when the joint loop is much faster than the visual loop.

The equilibrium is the configuration ``q*`` with ``X_CO(q*) = X_CO_desired``
(:func:`drake_vs.arm_model.solve_configuration`), at rest, with the torque holding it
against gravity.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import Linearize

from drake_vs.analysis.linearization import finite_difference_state_matrix
from drake_vs.analysis.local import sorted_eigenvalues
from drake_vs.arm_model import solve_configuration
from drake_vs.loops import Loop, build_arm_loop
from drake_vs.loops.arm_parts import set_commanded_displacement
from drake_vs.scenario import Scenario, checked_transform, scenario_with


@dataclass(frozen=True)
class ArmLinearization:
    """Result of :func:`linearize_arm_loop`.

    Attributes:
        kind: ``continuous`` (eigenvalues in 1/s) or ``one_frame_map`` (eigenvalues of the
            map over one frame period; stable inside the unit circle).
        q_star: the equilibrium configuration (rad).
        eigenvalues: sorted by real part.
        stable: all real parts < 0 (continuous) or all |mu| < 1 (map).
        closed_form: the expected eigenvalues, when there is a closed form (continuous).
        max_abs_drake_minus_finite_difference: continuous kind only.
        slowest: the slowest eigenvalue (largest real part, or largest modulus).
        time_constant: of the slowest mode (s).
        state_names: what each state is.
        note: how the linearized loop differs from the scenario's, if it does.
    """

    kind: str
    q_star: np.ndarray
    eigenvalues: np.ndarray
    stable: bool
    closed_form: np.ndarray | None
    max_abs_drake_minus_finite_difference: float | None
    slowest: complex
    time_constant: float
    state_names: list
    note: str = ""


def equilibrium_configuration(loop: Loop) -> np.ndarray:
    X_CO = checked_transform(loop.scenario.where("poses.X_CO_desired"), loop.scenario.poses.X_CO_desired)
    return solve_configuration(loop.robot.arm, X_CO, loop.robot.q_initial)


def linearize_arm_loop(scenario: Scenario, step: float = 1e-6) -> ArmLinearization:
    if scenario.sensor.kind == "rendered":
        # Rendered centroids are quantized to the pixel grid: differences of 1e-5 through them
        # see no feedback at all.  Linearize the same loop with the ideal camera.
        ideal = scenario_with(scenario, **{"sensor.kind": "ideal", "sensor.pixel_noise": 0.0})
        return replace(linearize_arm_loop(ideal, step), note=(
            "linearized with the ideal camera: the rendered camera's centroids are quantized by the pixel "
            "grid, so finite differences through them see no feedback; the extractor tracks the ideal "
            "projection within 0.3 px (tests/test_rendered_loop.py)"))
    r = scenario.robot
    if r.control == "visual_computed_torque":
        s = scenario_with(scenario, **{"robot.plant_time_step": 0.0})
        loop = build_arm_loop(s, continuous_torque_law=True)
        q_star = equilibrium_configuration(loop)
        context = loop.diagram.CreateDefaultContext()
        plant, model = loop.robot.plant, loop.robot.model_instance
        plant_context = plant.GetMyMutableContextFromRoot(context)
        plant.SetPositions(plant_context, model, q_star)
        plant.SetVelocities(plant_context, model, np.zeros(6))
        A = Linearize(loop.diagram, context, equilibrium_check_tolerance=1e-6).A()
        A_fd = finite_difference_state_matrix(loop.diagram, context, step)
        eig = sorted_eigenvalues(np.linalg.eigvals(A))
        roots = np.roots([1.0, r.feature_kd, r.feature_kp]).astype(complex)
        closed = sorted_eigenvalues(np.repeat(roots, 6))
        slowest = complex(eig[np.argmax(eig.real)])
        return ArmLinearization(
            kind="continuous", q_star=q_star, eigenvalues=eig, stable=bool(np.all(eig.real < 0)),
            closed_form=closed, max_abs_drake_minus_finite_difference=float(np.abs(A - A_fd).max()),
            slowest=slowest, time_constant=float(-1.0 / slowest.real) if slowest.real < 0 else float("inf"),
            state_names=[f"q{j}" for j in range(6)] + [f"v{j}" for j in range(6)],
        )
    return one_frame_map(scenario)


def one_frame_map(scenario: Scenario, step: float = 1e-5) -> ArmLinearization:
    """The resolved-rate loop's map over one frame period, by central differences of simulated
    frames around the equilibrium (the discrete plant's q, v, the commanded displacement and
    the held joint rate: 24 states)."""
    if not scenario.robot.plant_time_step > 0:
        scenario = scenario_with(scenario, **{"robot.plant_time_step": scenario.robot.torque_period})
    loop = build_arm_loop(scenario)
    q_star = equilibrium_configuration(loop)
    T = scenario.controller.period
    n = 6
    robot = loop.robot
    plant, model, ik, commanded = robot.plant, robot.model_instance, robot.ik, robot.commanded_position

    def set_state(context, z):
        plant_context = plant.GetMyMutableContextFromRoot(context)
        plant.SetPositions(plant_context, model, z[:n])
        plant.SetVelocities(plant_context, model, z[n:2 * n])
        set_commanded_displacement(commanded, commanded.GetMyMutableContextFromRoot(context), z[2 * n:3 * n] - robot.q_initial)
        ik.set_joint_velocity_command(ik.GetMyMutableContextFromRoot(context), z[3 * n:4 * n])

    def get_state(context):
        x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context), model)
        q_d = commanded.get_output_port().Eval(commanded.GetMyContextFromRoot(context))
        rate = ik.joint_velocity_command_output.Eval(ik.GetMyContextFromRoot(context))
        return np.concatenate([x, q_d, rate])

    def frame(z):
        simulator = Simulator(loop.diagram)
        context = simulator.get_mutable_context()
        set_state(context, z)
        simulator.Initialize()
        simulator.AdvanceTo(T)
        return get_state(simulator.get_context())

    z0 = np.concatenate([q_star, np.zeros(n), q_star, np.zeros(n)])
    M = np.zeros((4 * n, 4 * n))
    for j in range(4 * n):
        dz = np.zeros(4 * n)
        dz[j] = step
        M[:, j] = (frame(z0 + dz) - frame(z0 - dz)) / (2 * step)
    eig = sorted_eigenvalues(np.linalg.eigvals(M))
    slowest = complex(eig[np.argmax(np.abs(eig))])
    radius = abs(slowest)
    return ArmLinearization(
        kind="one_frame_map", q_star=q_star, eigenvalues=eig, stable=bool(radius < 1.0), closed_form=None,
        max_abs_drake_minus_finite_difference=None, slowest=slowest,
        time_constant=float(-T / np.log(radius)) if 0 < radius < 1 else float("inf"),
        state_names=[f"q{j}" for j in range(n)] + [f"v{j}" for j in range(n)]
        + [f"q_d{j}" for j in range(n)] + [f"qdot_cmd{j}" for j in range(n)],
    )
