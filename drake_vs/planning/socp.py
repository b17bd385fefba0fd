"""The second-order cone program solved at each planning step (seed 001 section 6.4.6),
built once with Drake's ``MathematicalProgram`` and updated in place for every step.

At step k (time t_k, step dt) the known state is the features ``xi_k`` (px), the object's
position ``p_k`` (m) and the joint angles ``q_k`` (rad), with the pixel interaction matrix
``L_k`` (2N x 6) and the object Jacobian's pseudo-inverse ``J_k^+`` (6 x 6).  Decision variables:

    v = [upsilon; omega]   the object twist in C over [t_k, t_k+1)            (6)
    s                      the features at t_k+1 (px)                         (2N)
    p                      the object position at t_k+1 (m)                   (3)
    q                      the joint angles at t_k+1 (rad)                    (6)
    tau_n, tau_v, tau_w    cone epigraph variables                            (N + 2)
    sigma_I, sigma_C       envelope slacks, >= 0                              (2N + 3)

    minimize  sum_n alpha_n tau_n + alpha_v tau_v + alpha_w tau_w + w_I sum sigma_I + w_C sum sigma_C
    cones     (tau_n, s_n - r_ref,n(t_k+1)) in L3,  (tau_v, upsilon - upsilon_ref(t_k)) in L4,
              (tau_w, omega - omega_ref(t_k)) in L4                                    (6.48-6.49)
    I-1       s = xi_k + dt L_k v                                        (forward Euler, 6.16)
    I-2       lo_n - sigma_n <= E_n (s_n - r_ref,n) <= hi_n + sigma_n    (elastic envelope, 6.19)
    I-3       u_min <= u_n <= u_max, v_min <= v_n <= v_max               (field of view, 6.21)
    C-1       p = p_k + dt upsilon                                        (6.24)
    C-2       mu_lo - sigma_C <= E_p (p - p_ref) <= mu_hi + sigma_C      (elastic envelope, 6.27)
    C-3       v_min <= v <= v_max                                         (6.29)
    R-1       q = q_k + dt J_k^+ v                                        (rigid grasp, 6.34)
    R-2       q_min <= q <= q_max                                         (6.35)

[R] the envelopes are elastic: their slack is penalized (an exact L1 penalty, zero whenever
the envelope can be met), because the field of view (hard) may require leaving every
demonstration, as in Simulation 1.  The other inequalities are hard.  The seed's "excess and
slack variables" are the standard-form conversion of these inequalities, which Drake does for
the solver.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

#: The hard inequality groups (the only ones that can make a step infeasible).
HARD_GROUPS = ("I-3", "C-3", "R-2")
GROUP_NAMES = {
    "I-1": "image dynamics", "I-2": "image envelope", "I-3": "field of view",
    "C-1": "position update", "C-2": "Cartesian envelope", "C-3": "velocity limits",
    "R-1": "grasp joint rates", "R-2": "joint limits", "cones": "cost cones",
}


@dataclass(frozen=True)
class Bounds:
    """Constant bounds: ``image_lower/upper`` (2,) px for (u, v); ``twist_lower/upper`` (6,)
    m/s and rad/s; ``joint_lower/upper`` (6,) rad."""

    image_lower: np.ndarray
    image_upper: np.ndarray
    twist_lower: np.ndarray
    twist_upper: np.ndarray
    joint_lower: np.ndarray
    joint_upper: np.ndarray


@dataclass(frozen=True)
class Weights:
    """``features`` (N,) per px; ``linear`` per m/s; ``angular`` per rad/s; slack weights per px, m."""

    features: np.ndarray
    linear: float
    angular: float
    image_slack: float
    cartesian_slack: float


@dataclass(frozen=True)
class StepData:
    """The known parameters of one step (shapes for N features)."""

    dt: float
    features: np.ndarray          # xi_k (2N,) px
    p_CO: np.ndarray              # p_k (3,)
    q: np.ndarray                 # q_k (6,)
    L: np.ndarray                 # (2N, 6) px per (m/s, rad/s)
    J_pinv: np.ndarray            # (6, 6)
    reference_features: np.ndarray  # r_ref(t_k+1) (2N,)
    reference_position: np.ndarray  # p_ref(t_k+1) (3,)
    reference_twist: np.ndarray     # v_ref(t_k) (6,)
    feature_E: np.ndarray         # (N, 2, 2)
    feature_lower: np.ndarray     # (N, 2)
    feature_upper: np.ndarray
    position_E: np.ndarray        # (3, 3)
    position_lower: np.ndarray    # (3,)
    position_upper: np.ndarray


@dataclass(frozen=True)
class StepSolution:
    """A solved step: the variables' values and the solver's report."""

    twist: np.ndarray
    features: np.ndarray
    p_CO: np.ndarray
    q: np.ndarray
    tau: np.ndarray               # (N + 2,): tau_1..tau_N, tau_v, tau_w
    image_slack: np.ndarray       # (2N,)
    cartesian_slack: np.ndarray   # (3,)
    cost: float
    success: bool
    status: str
    solve_time: float             # wall time of Solve (s)
    solver_time: float            # the solver's own report (s)
    iterations: int
    solver_status: str = ""       # Clarabel's own status (e.g. Solved, PrimalInfeasible)


@dataclass(frozen=True)
class ProblemSize:
    variables: int
    lorentz_cones: int
    linear_equality_rows: int
    linear_inequality_rows: int
    bounding_box_rows: int

    def as_dict(self) -> dict:
        return dict(variables=self.variables, lorentz_cones=self.lorentz_cones,
                    linear_equality_rows=self.linear_equality_rows,
                    linear_inequality_rows=self.linear_inequality_rows,
                    bounding_box_rows=self.bounding_box_rows)


class StepProgram:
    """The step SOCP for N features, built once; :meth:`solve` updates it for a step.

    ``hard_groups`` selects which of :data:`HARD_GROUPS` are imposed (all by default; the
    infeasibility diagnosis drops them one at a time).
    """

    def __init__(self, num_points: int, bounds: Bounds, weights: Weights, tolerance: float = 1e-9,
                 hard_groups=HARD_GROUPS, iterative_refinement: bool = False):
        n = num_points
        self.num_points = n
        prog = self.prog = MathematicalProgram()
        self.v = prog.NewContinuousVariables(6, "v")
        self.s = prog.NewContinuousVariables(2 * n, "s")
        self.p = prog.NewContinuousVariables(3, "p")
        self.q = prog.NewContinuousVariables(6, "q")
        self.tau = prog.NewContinuousVariables(n + 2, "tau")
        self.sigma_I = prog.NewContinuousVariables(2 * n, "sigma_I")
        self.sigma_C = prog.NewContinuousVariables(3, "sigma_C")
        I2n, I3, I6 = np.eye(2 * n), np.eye(3), np.eye(6)
        self.image_dynamics = prog.AddLinearEqualityConstraint(np.hstack([I2n, np.zeros((2 * n, 6))]),
                                                               np.zeros(2 * n), np.r_[self.s, self.v])
        self.image_envelope = prog.AddLinearConstraint(np.zeros((4 * n, 4 * n)), -np.ones(4 * n), np.ones(4 * n),
                                                       np.r_[self.s, self.sigma_I])
        self.position_update = prog.AddLinearEqualityConstraint(np.hstack([I3, np.zeros((3, 3))]), np.zeros(3),
                                                                np.r_[self.p, self.v[:3]])
        self.cartesian_envelope = prog.AddLinearConstraint(np.zeros((6, 6)), -np.ones(6), np.ones(6),
                                                           np.r_[self.p, self.sigma_C])
        self.grasp = prog.AddLinearEqualityConstraint(np.hstack([I6, np.zeros((6, 6))]), np.zeros(6),
                                                      np.r_[self.q, self.v])
        self.image_lower, self.image_upper = np.tile(bounds.image_lower, n), np.tile(bounds.image_upper, n)
        self.field_of_view = None
        if "I-3" in hard_groups:
            self.field_of_view = prog.AddBoundingBoxConstraint(self.image_lower, self.image_upper, self.s)
        if "C-3" in hard_groups:
            prog.AddBoundingBoxConstraint(bounds.twist_lower, bounds.twist_upper, self.v)
        if "R-2" in hard_groups:
            prog.AddBoundingBoxConstraint(bounds.joint_lower, bounds.joint_upper, self.q)
        prog.AddBoundingBoxConstraint(0.0, np.inf, self.sigma_I)
        prog.AddBoundingBoxConstraint(0.0, np.inf, self.sigma_C)
        self._add_cones_and_costs(weights)
        self.solver = ClarabelSolver()
        self.options = SolverOptions()
        for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            self.options.SetOption(self.solver.id(), name, tolerance)
        self.options.SetOption(self.solver.id(), "iterative_refinement_enable", int(iterative_refinement))
        self._make_update_templates()

    def _make_update_templates(self) -> None:
        """The arrays :meth:`update` fills in, with their constant parts (identity and slack
        columns, infinite one-sided bounds, the block-diagonal pattern of the envelope)."""
        n = self.num_points
        n2, inf = 2 * n, np.inf
        t = self._t = SimpleNamespace()
        t.image_A = np.hstack([np.eye(n2), np.zeros((n2, 6))])
        t.blocks = np.zeros((n2, n2))
        t.envelope_A = np.zeros((2 * n2, 2 * n2))
        t.envelope_A[:n2, n2:] = np.eye(n2)
        t.envelope_A[n2:, n2:] = -np.eye(n2)
        t.envelope_lower = np.r_[np.zeros(n2), np.full(n2, -inf)]
        t.envelope_upper = np.r_[np.full(n2, inf), np.zeros(n2)]
        t.position_A = np.hstack([np.eye(3), np.zeros((3, 3))])
        t.cartesian_A = np.zeros((6, 6))
        t.cartesian_A[:3, 3:] = np.eye(3)
        t.cartesian_A[3:, 3:] = -np.eye(3)
        t.cartesian_lower = np.r_[np.zeros(3), np.full(3, -inf)]
        t.cartesian_upper = np.r_[np.full(3, inf), np.zeros(3)]
        t.grasp_A = np.hstack([np.eye(6), np.zeros((6, 6))])
        t.cone_offsets = np.zeros((n, 3))
        t.twist_offsets = np.zeros((2, 4))
        t.eye3, t.eye4 = np.eye(3), np.eye(4)
        i, a, b = np.meshgrid(np.arange(n), np.arange(2), np.arange(2), indexing="ij")
        self._block_rows, self._block_cols = (2 * i + a).ravel(), (2 * i + b).ravel()  # block-diagonal entries

    def _add_cones_and_costs(self, weights: Weights) -> None:
        prog, n = self.prog, self.num_points
        self.feature_cones = [prog.AddLorentzConeConstraint(np.eye(3), np.zeros(3),
                                                            np.r_[self.tau[i], self.s[2 * i:2 * i + 2]])
                              for i in range(n)]
        self.linear_cone = prog.AddLorentzConeConstraint(np.eye(4), np.zeros(4), np.r_[self.tau[n], self.v[:3]])
        self.angular_cone = prog.AddLorentzConeConstraint(np.eye(4), np.zeros(4), np.r_[self.tau[n + 1], self.v[3:]])
        prog.AddLinearCost(np.r_[weights.features, weights.linear, weights.angular], self.tau)
        prog.AddLinearCost(np.full(2 * n, weights.image_slack), self.sigma_I)
        prog.AddLinearCost(np.full(3, weights.cartesian_slack), self.sigma_C)

    def size(self) -> ProblemSize:
        prog = self.prog
        rows = lambda bindings: sum(b.evaluator().num_constraints() for b in bindings)  # noqa: E731
        return ProblemSize(
            variables=prog.num_vars(),
            lorentz_cones=len(prog.lorentz_cone_constraints()),
            linear_equality_rows=rows(prog.linear_equality_constraints()),
            linear_inequality_rows=rows(prog.linear_constraints()),
            bounding_box_rows=rows(prog.bounding_box_constraints()),
        )

    def set_image_bounds(self, lower=None, upper=None) -> None:
        """Per-coordinate I-3 bounds (2N,) px for the next solves; None restores the constant ones."""
        if self.field_of_view is not None:
            self.field_of_view.evaluator().set_bounds(self.image_lower if lower is None else lower,
                                                      self.image_upper if upper is None else upper)

    def update(self, d: StepData) -> None:
        """Set the coefficients of every step-dependent binding from ``d`` (into preallocated
        arrays: this runs once per step, and small NumPy calls cost about a microsecond each)."""
        n2 = 2 * self.num_points
        t = self._t
        t.image_A[:, n2:] = d.L
        t.image_A[:, n2:] *= -d.dt
        self.image_dynamics.evaluator().UpdateCoefficients(t.image_A, d.features)
        blocks = t.blocks
        blocks[self._block_rows, self._block_cols] = d.feature_E.ravel()
        A = t.envelope_A
        A[:n2, :n2] = blocks
        A[n2:, :n2] = blocks
        shift = blocks @ d.reference_features
        np.add(d.feature_lower.ravel(), shift, out=t.envelope_lower[:n2])
        np.add(d.feature_upper.ravel(), shift, out=t.envelope_upper[n2:])
        self.image_envelope.evaluator().UpdateCoefficients(A, t.envelope_lower, t.envelope_upper)
        t.position_A[:, 3:] = -d.dt * np.eye(3)
        self.position_update.evaluator().UpdateCoefficients(t.position_A, d.p_CO)
        B = t.cartesian_A
        B[:3, :3] = d.position_E
        B[3:, :3] = d.position_E
        shift = d.position_E @ d.reference_position
        np.add(d.position_lower, shift, out=t.cartesian_lower[:3])
        np.add(d.position_upper, shift, out=t.cartesian_upper[3:])
        self.cartesian_envelope.evaluator().UpdateCoefficients(B, t.cartesian_lower, t.cartesian_upper)
        t.grasp_A[:, 6:] = d.J_pinv
        t.grasp_A[:, 6:] *= -d.dt
        self.grasp.evaluator().UpdateCoefficients(t.grasp_A, d.q)
        offsets = t.cone_offsets
        offsets[:, 1:] = -d.reference_features.reshape(-1, 2)
        for cone, b in zip(self.feature_cones, offsets):
            cone.evaluator().UpdateCoefficients(t.eye3, b)
        t.twist_offsets[0, 1:] = -d.reference_twist[:3]
        t.twist_offsets[1, 1:] = -d.reference_twist[3:]
        self.linear_cone.evaluator().UpdateCoefficients(t.eye4, t.twist_offsets[0])
        self.angular_cone.evaluator().UpdateCoefficients(t.eye4, t.twist_offsets[1])

    def solve(self, d: StepData) -> StepSolution:
        """Update for ``d`` and solve with Clarabel (never raises on failure: see ``success``)."""
        self.update(d)
        start = time.perf_counter()
        result = self.solver.Solve(self.prog, None, self.options)
        elapsed = time.perf_counter() - start
        details = result.get_solver_details()
        x = lambda var: result.GetSolution(var)  # noqa: E731
        return StepSolution(
            twist=x(self.v), features=x(self.s), p_CO=x(self.p), q=x(self.q), tau=x(self.tau),
            image_slack=x(self.sigma_I), cartesian_slack=x(self.sigma_C), cost=float(result.get_optimal_cost()),
            success=bool(result.is_success()), status=str(result.get_solution_result()).split(".")[-1],
            solve_time=elapsed, solver_time=float(details.solve_time), iterations=int(details.iterations),
            solver_status=str(details.status))
