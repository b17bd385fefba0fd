"""Planning from demonstrations: preprocessing, Kalman references, one SOCP per step, the plan.

``make_plan(demonstrations, config, workcell=...)`` runs the pipeline of seed 001 section 6.4:

1. :func:`~drake_vs.planning.preprocess.align_demonstrations` (moving average, resampling, velocities);
2. :func:`~drake_vs.planning.reference.make_reference` (RTS smoothers, envelopes);
3. the start: the arm holding the object at the demonstrations' mean start pose;
4. for k = 0 .. K-2 the step SOCP (:mod:`drake_vs.planning.socp`), each step's solution checked
   group by group (:mod:`drake_vs.planning.checks`); a failed step raises :class:`PlanningError`
   naming the step and the groups without which it is feasible.

Propagation between steps ([R], docs/planning.md): ``kinematic`` (default) starts step k+1 from
the arm's exact kinematics at the planned joint angles q_{k+1} (features, position, depths and
Jacobians all consistent with one rigid pose, so the plan is an image path the arm can really
produce); ``model`` starts it from the step's own variables (s, p, q), the seed's chain of
Euler steps, in which features, position and joints drift apart by the accumulated Euler
error.  Either way each step's SOCP solution satisfies every constraint to the solver's
tolerance; with ``kinematic`` the plan rows are the realized poses, which differ from the
step's linear prediction by the one-step linearization error (``realization_gap``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drake_vs.planning.checks import active_by_step, violations_by_step
from drake_vs.planning.config import PlanningConfig, validate_config
from drake_vs.planning.demonstrations import Demonstration
from drake_vs.planning.kinematics import ObjectKinematics, ObjectState, solve_object_configuration
from drake_vs.planning.pose_estimation import with_estimated_poses
from drake_vs.planning.preprocess import align_demonstrations, theta_u_of_rotations
from drake_vs.planning.reference import Reference, make_reference
from drake_vs.planning.socp import GROUP_NAMES, HARD_GROUPS, Bounds, StepData, StepProgram, Weights
from drake_vs.planning.workcell import Workcell, eye_to_hand_workcell

SOLVER_NAME = "Clarabel"
#: Re-solves of a step whose realized features leave the field of view (kinematic propagation).
MAX_FOV_RETRIES = 4


class PlanningError(RuntimeError):
    """A plan that cannot be made; names the step and the constraint groups at fault."""


@dataclass(frozen=True)
class StepRecord:
    """What one step's SOCP reported and how well its solution satisfies each group."""

    status: str
    solve_time: float
    solver_time: float
    iterations: int
    cost: float
    violations: dict
    active: list
    image_slack: float            # largest I-2 slack (px)
    cartesian_slack: float        # largest C-2 slack (m)
    predicted_features: np.ndarray  # the SOCP's s (2N,) px
    realization_gap: float        # max |s - realized features at q_k+1| (px)
    fov_retries: int = 0          # re-solves with a tightened I-3 (see _solve_step)
    solver_status: str = ""       # Clarabel's own status


@dataclass(frozen=True)
class Plan:
    """A plan: one row per step k (time ``t_k``).

    Attributes:
        t: (K,) s.
        features: (K, N, 2) feature pixels.
        twists: (K, 6) object twist ``[upsilon; omega]`` in C held over [t_k, t_k+1) (m/s,
            rad/s); the last row is zero (the plan ends at rest).
        p_CO: (K, 3) object position in C (m); theta_u_CO (K, 3) its orientation (rad).
        depths: (K, N) feature depths (m).
        q: (K, 6) joint angles (rad).
        reference_features: (K, N, 2) the Kalman reference features (px).
        reference_p_CO: (K, 3) and reference_twists: (K, 6) the reference position and twist.
        steps: K-1 step records (empty for a plan loaded from disk).
        problem_size: the step SOCP's size (dict).
        config, workcell: what it was made with.
        reference: the full Kalman reference with envelopes and the aligned demonstrations
            (None for a plan loaded from disk).
        metadata: for a loaded plan, its plan.json.
    """

    t: np.ndarray
    features: np.ndarray
    twists: np.ndarray
    p_CO: np.ndarray
    theta_u_CO: np.ndarray
    depths: np.ndarray
    q: np.ndarray
    reference_features: np.ndarray
    reference_p_CO: np.ndarray
    reference_twists: np.ndarray
    steps: list = field(default_factory=list)
    problem_size: dict = field(default_factory=dict)
    config: PlanningConfig | None = None
    workcell: Workcell | None = None
    reference: Reference | None = None
    solver: str = SOLVER_NAME
    metadata: dict = field(default_factory=dict)

    @property
    def num_steps(self) -> int:
        return len(self.t)

    @property
    def num_points(self) -> int:
        return self.features.shape[1]

    @property
    def period(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def max_violations(self) -> dict[str, float]:
        """Largest violation per group over all steps."""
        keys = self.steps[0].violations.keys() if self.steps else []
        return {g: max(s.violations[g] for s in self.steps) for g in keys}


def planning_bounds(config: PlanningConfig, workcell: Workcell, arm) -> Bounds:
    """The constant bounds: field of view ``image_margin_px`` inside the image (whose border is
    at -0.5 and width - 0.5 px), the velocity limits, the arm's joint limits less the margin."""
    K = workcell.intrinsics
    m = config.image_margin_px
    lin = np.asarray(config.linear_velocity_limit, dtype=float)
    ang = np.asarray(config.angular_velocity_limit, dtype=float)
    margin = np.radians(config.joint_limit_margin_deg)
    return Bounds(
        image_lower=np.array([-0.5 + m, -0.5 + m]),
        image_upper=np.array([K.width - 0.5 - m, K.height - 0.5 - m]),
        twist_lower=-np.r_[lin, ang], twist_upper=np.r_[lin, ang],
        joint_lower=arm.joint_limits[:, 0] + margin, joint_upper=arm.joint_limits[:, 1] - margin)


def planning_weights(config: PlanningConfig, num_points: int) -> Weights:
    return Weights(features=np.resize(np.asarray(config.feature_weight, dtype=float), num_points),
                   linear=config.linear_velocity_weight, angular=config.angular_velocity_weight,
                   image_slack=config.image_envelope_slack_weight,
                   cartesian_slack=config.cartesian_envelope_slack_weight)


def make_plan(demonstrations: list[Demonstration], config: PlanningConfig | None = None, *,
              workcell: Workcell | None = None, progress: Callable[[int, int], None] | None = None) -> Plan:
    """Plan from demonstrations in ``workcell`` (default: the shipped eye-to-hand cell; its
    object points must be the demonstrations' features, in order).  Demonstrations without the
    object's pose get it estimated from their features (:mod:`~drake_vs.planning.pose_estimation`).
    ``progress(done, total)`` is called after each step's SOCP."""
    config = config or PlanningConfig()
    workcell = workcell or eye_to_hand_workcell()
    n = workcell.num_points
    validate_config(config, n, (workcell.intrinsics.width, workcell.intrinsics.height))
    if demonstrations and demonstrations[0].num_points != n:
        raise PlanningError(f"{demonstrations[0].source}: {demonstrations[0].num_points} features, but the work "
                            f"cell's object has {n} points")
    if n < 3:
        raise PlanningError(f"planning needs at least 3 features (the object twist has 6 components), got {n}")
    if not all(d.has_pose for d in demonstrations):
        demonstrations = with_estimated_poses(demonstrations, workcell.points_O, workcell.intrinsics)
    reference = make_reference(align_demonstrations(demonstrations, config.moving_average), config)
    arm = workcell.arm()
    kinematics = ObjectKinematics(arm, workcell.intrinsics, workcell.points_O)
    bounds = planning_bounds(config, workcell, arm)
    q0 = _start_configuration(config, workcell, kinematics, reference, bounds)
    program = StepProgram(n, bounds, planning_weights(config, n), config.solver_tolerance,
                          iterative_refinement=config.solver_iterative_refinement)
    rows, steps = _run_steps(program, kinematics, reference, bounds, config, q0, progress)
    return _assemble(rows, steps, reference, program, config, workcell)


def _start_configuration(config, workcell, kinematics, reference, bounds) -> np.ndarray:
    if config.q_start_deg is not None:
        q0 = np.radians(np.asarray(config.q_start_deg, dtype=float))
    else:
        try:
            q0 = solve_object_configuration(kinematics, reference.X_CO_start, workcell.q_guess)
        except RuntimeError as exc:
            raise PlanningError(f"start: the arm cannot hold the object at the demonstrations' mean start pose "
                                f"p_CO = {np.round(reference.X_CO_start.translation(), 4).tolist()} m ({exc})") from None
    outside = np.flatnonzero((q0 < bounds.joint_lower) | (q0 > bounds.joint_upper))
    if outside.size:
        j = outside[0]
        raise PlanningError(
            f"start: joint {j + 1} at {np.degrees(q0[j]):.2f} deg is outside the planning joint limits "
            f"[{np.degrees(bounds.joint_lower[j]):.2f}, {np.degrees(bounds.joint_upper[j]):.2f}] deg (R-2)")
    return q0


def _step_data(ref: Reference, k: int, features, p_CO, q, L, J_o) -> StepData:
    fe, pe = ref.feature_envelope, ref.position_envelope
    return StepData(
        dt=ref.period, features=np.ravel(features), p_CO=np.asarray(p_CO), q=np.asarray(q), L=L,
        J_pinv=np.linalg.pinv(J_o), reference_features=ref.features[k + 1].ravel(),
        reference_position=ref.p_CO[k + 1], reference_twist=ref.twists[k],
        feature_E=fe.E[k + 1], feature_lower=fe.lower[k + 1], feature_upper=fe.upper[k + 1],
        position_E=pe.E[k + 1, 0], position_lower=pe.lower[k + 1, 0], position_upper=pe.upper[k + 1, 0])


def _model_state(kinematics: ObjectKinematics, features, p_CO, q) -> ObjectState:
    """The ``model`` propagation's state: the chained features and position, with the
    orientation, Jacobian and depths of the joint angles' pose."""
    exact = kinematics.state(q)
    depths = p_CO[2] + exact.r_C[:, 2]
    return ObjectState(q=exact.q, X_CO=exact.X_CO, pixels=np.reshape(features, (-1, 2)), depths=depths,
                       r_C=exact.r_C, J_o=exact.J_o)


def _run_steps(program, kinematics, ref, bounds, config, q0, progress=None):
    intrinsics = kinematics.intrinsics
    state = kinematics.state(q0)
    position = state.p_CO.copy()
    rows, solved = [(state, position, None)], []
    for k in range(ref.num_steps - 1):
        data = _step_data(ref, k, state.pixels, position, state.q, state.interaction_matrix(intrinsics), state.J_o)
        sol, realized, retries, fov_excess = _solve_step(program, kinematics, data, config.propagation)
        if not sol.success:
            raise PlanningError(diagnose_failed_step(k, ref, data, sol, bounds, program))
        if config.propagation == "kinematic":
            next_state, position = realized, realized.p_CO.copy()
        else:
            next_state, position = _model_state(kinematics, sol.features, sol.p_CO, sol.q), sol.p_CO.copy()
        gap = float(np.max(np.abs(sol.features - realized.pixels.ravel())))
        solved.append((data, sol, retries, fov_excess, gap))
        rows.append((next_state, position, sol.twist))
        state = next_state
        if progress is not None:
            progress(k + 1, ref.num_steps - 1)
    return rows, _step_records(solved, bounds)


def _step_records(solved, bounds) -> list[StepRecord]:
    """Check every step's solution, group by group, all steps at once."""
    data, solutions = [s[0] for s in solved], [s[1] for s in solved]
    violations = violations_by_step(data, solutions, bounds)
    violations["I-3 realized"] = np.array([s[3] for s in solved])
    active = active_by_step(solutions, bounds)
    return [StepRecord(
        status=sol.status, solve_time=sol.solve_time, solver_time=sol.solver_time, iterations=sol.iterations,
        cost=sol.cost, violations={g: float(v[k]) for g, v in violations.items()}, active=active[k],
        image_slack=float(sol.image_slack.max()), cartesian_slack=float(sol.cartesian_slack.max()),
        predicted_features=sol.features, realization_gap=gap, fov_retries=retries, solver_status=sol.solver_status)
        for k, (_, sol, retries, _, gap) in enumerate(solved)]


def _solve_step(program: StepProgram, kinematics, data: StepData, propagation: str):
    """Solve one step; with ``kinematic`` propagation, if the realized features (the exact
    projection at the planned q) leave the field of view by the linearization error, solve
    again with those coordinates' I-3 bounds moved inward by the excess (up to
    :data:`MAX_FOV_RETRIES` times).  Returns (solution, realized state, retries, remaining
    realized excess in px)."""
    lower, upper = program.image_lower.copy(), program.image_upper.copy()
    retries = 0
    while True:
        sol = program.solve(data)
        if not sol.success:
            break
        realized = kinematics.state(sol.q)
        features = realized.pixels.ravel() if propagation == "kinematic" else sol.features
        below = np.maximum(0.0, program.image_lower - features)
        above = np.maximum(0.0, features - program.image_upper)
        excess = float(max(below.max(), above.max()))
        if excess == 0.0 or propagation != "kinematic" or retries == MAX_FOV_RETRIES:
            break
        lower, upper = lower + below + 1e-6 * (below > 0), upper - above - 1e-6 * (above > 0)
        program.set_image_bounds(lower, upper)
        retries += 1
    program.set_image_bounds()
    if not sol.success:
        return sol, None, retries, np.inf
    return sol, realized, retries, excess


def diagnose_failed_step(k, ref, data, sol, bounds, program) -> str:
    """The error message of a failed step: its status, and which hard groups (I-3, C-3, R-2),
    each dropped alone, make it feasible again (those are the likely-violated ones)."""
    t0, t1 = ref.t[k], ref.t[k + 1]
    head = (f"planning step {k} (t = {t0:.4f} s -> {t1:.4f} s): {SOLVER_NAME} returned {sol.status} "
            f"({sol.solver_status}) after {sol.iterations} iterations")
    relievers = []
    for group in HARD_GROUPS:
        trial = StepProgram(program.num_points, bounds, _weights_of(program), hard_groups=set(HARD_GROUPS) - {group})
        if trial.solve(data).success:
            relievers.append(f"{group} {GROUP_NAMES[group]}")
    n = program.num_points
    lower, upper = np.tile(bounds.image_lower, n), np.tile(bounds.image_upper, n)
    outside_fov = float(np.max(np.maximum(0, np.maximum(lower - data.features, data.features - upper))))
    context = (f"; at t_k the features are {outside_fov:.3g} px outside the field of view" if outside_fov > 0 else "")
    if relievers:
        return f"{head}; feasible again without: {', '.join(relievers)} (the likely-violated group(s)){context}"
    return (f"{head}; no single group of {', '.join(f'{g} {GROUP_NAMES[g]}' for g in HARD_GROUPS)} explains it: "
            f"they conflict jointly{context}")


def _weights_of(program: StepProgram) -> Weights:
    # Weights do not affect feasibility; the diagnosis only needs some.
    n = program.num_points
    return Weights(features=np.ones(n), linear=1.0, angular=1.0, image_slack=1.0, cartesian_slack=1.0)


def _assemble(rows, steps, ref, program, config, workcell) -> Plan:
    states = [r[0] for r in rows]
    twists = np.array([r[2] for r in rows[1:]] + [np.zeros(6)])
    return Plan(
        t=ref.t.copy(),
        features=np.array([s.pixels for s in states]),
        twists=twists,
        p_CO=np.array([r[1] for r in rows]),
        theta_u_CO=theta_u_of_rotations([s.X_CO.rotation().matrix() for s in states]),
        depths=np.array([s.depths for s in states]),
        q=np.array([s.q for s in states]),
        reference_features=ref.features, reference_p_CO=ref.p_CO, reference_twists=ref.twists,
        steps=steps,
        problem_size=program.size().as_dict(),
        config=config, workcell=workcell, reference=ref)
