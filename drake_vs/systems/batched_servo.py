"""The batched IBVS law and run judge: B runs of the sampled free-camera loop's controller and
judge in one system each (see :mod:`drake_vs.systems.batched_camera`).

.. pydrake_system::

    name: BatchedIbvsController
    input_ports:
    - features
    - depths
    - active
    output_ports:
    - camera_twist
    - interaction_condition

.. pydrake_system::

    name: BatchedRunJudge
    input_ports:
    - features
    - depths
    - visible
    - camera_twist
    - interaction_condition
    - law_error (pose laws)
    - pose_valid (pose laws)
    output_ports:
    - active

``BatchedIbvsController``: the sampled :class:`~drake_vs.systems.ibvs_controller.IbvsController`
(``v = -lambda L_hat^+ (s - s*)``, every depth mode, plain or damped pseudo-inverse, speed
limits) for B runs with one goal ``s*`` (2N, normalized), ``Z*`` (N, m), or a goal per run
(``s*`` B x 2N, ``Z*`` B x N: runs whose controllers believe different intrinsics).  Discrete
state: the held twists (6B, ``[v; w]`` in each camera frame, m/s and rad/s) and condition
numbers (B), computed at initialization and at every ``k T`` from the features measured then,
for the runs still active.

``BatchedRunJudge``: the :class:`~drake_vs.systems.run_judge.RunJudge`'s visual checks for B
runs (one ``s*`` for all, or one per run), in its order (non-finite, features lost, camera
retreat, converged, local minimum, singular; for a pose law: non-finite, features lost, camera
retreat, pose invalid, law error non-finite, converged on the law's error, singular), at every
``k T``.  Its discrete state per run (see :data:`JUDGE_COLUMNS`) says
whether the run is still ``active`` (the output the other systems mask with), how it ended
(:data:`VERDICT_CODES`) and when, and what the reason names (errors, twist, condition, depths,
visibility).  Unlike the RunJudge it updates state (a discrete update at ``k T``, simultaneous
with the camera's and the law's, which read the state of before: exactly the single loop's
order, where the judge's publish at ``k T`` precedes the updates).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_vs import kernels
from drake_vs.control_law import DepthMode, IbvsParameters, PseudoInverse
from drake_vs.interaction import _MONOMIALS_TO_ROWS
from drake_vs.systems.run_judge import LOCAL_MINIMUM_RATIO, SINGULAR_CONDITION, JudgeRules

_EPS = np.finfo(float).eps
_QUAD_I = np.array([0, 0, 1])
_QUAD_J = np.array([1, 0, 1])


def batched_interaction_matrices(xy, Z):
    """(B, 2N, 6) interaction matrices of B sets of N points: ``xy`` (B, N, 2) normalized,
    ``Z`` (B, N) m; the monomial product of :func:`drake_vs.interaction.interaction_matrix_from_features`."""
    inv_z = (1.0 / Z)[:, :, None]
    M = np.concatenate((np.ones_like(inv_z), inv_z, xy * inv_z, xy[:, :, _QUAD_I] * xy[:, :, _QUAD_J], xy), axis=2)
    return (M @ _MONOMIALS_TO_ROWS).reshape(len(xy), -1, 6)


def batched_ibvs_twists(s, Z, s_star, Z_star, p: IbvsParameters, L_star=None):
    """``(twists (B, 6), conditions (B,))`` of :func:`drake_vs.control_law.ibvs_twist` for B
    measurements ``s`` (B, 2N), ``Z`` (B, N) and one goal (``s_star`` (2N), ``L_star`` (2N, 6)
    the interaction matrix at it) or one per run (``s_star`` (B, 2N), ``L_star`` (B, 2N, 6)).
    Rows whose matrix is not finite get NaN twists and conditions (the judge then ends them as
    non-finite)."""
    B = len(s)
    xy = s.reshape(B, -1, 2)
    e = s - s_star
    mode = p.depth_mode
    if L_star is not None:
        L_star = np.broadcast_to(L_star, (B, s.shape[1], 6))
    if mode is DepthMode.DESIRED:
        L = L_star
    elif mode is DepthMode.CONSTANT:
        L = batched_interaction_matrices(xy, np.full_like(Z, p.constant_depth))
    else:
        L = batched_interaction_matrices(xy, Z)
        if mode is DepthMode.MEAN:
            L = 0.5 * (L + L_star)
    twists = np.full((B, 6), np.nan)
    conditions = np.full(B, np.nan)
    ok = np.isfinite(L).all(axis=(1, 2)) & np.isfinite(e).all(axis=1)
    if not ok.any():
        return twists, conditions
    L, e = L[ok], e[ok]
    u, sigma, vt = np.linalg.svd(L, full_matrices=False)
    largest, smallest = sigma[:, 0], sigma[:, -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        conditions[ok] = np.where(smallest > 0, largest / smallest, np.inf)
    eu = np.einsum("bi,bij->bj", e, u)
    if p.pseudo_inverse is PseudoInverse.DAMPED:
        weighted = eu * (sigma / (sigma * sigma + p.damping * p.damping))
    else:
        cutoff = (max(L.shape[1:]) * _EPS * largest)[:, None]
        keep = sigma > cutoff
        weighted = np.where(keep, eu / np.where(keep, sigma, 1.0), 0.0)
    twist = -p.gain * np.einsum("bj,bjk->bk", weighted, vt)
    factor = np.ones(len(twist))
    if p.max_linear_speed is not None:
        n = np.linalg.norm(twist[:, :3], axis=1)
        factor = np.where(n > p.max_linear_speed, np.minimum(factor, p.max_linear_speed / np.where(n > 0, n, 1)), factor)
    if p.max_angular_speed is not None:
        n = np.linalg.norm(twist[:, 3:], axis=1)
        factor = np.where(n > p.max_angular_speed, np.minimum(factor, p.max_angular_speed / np.where(n > 0, n, 1)),
                          factor)
    twists[ok] = np.where((factor < 1.0)[:, None], twist * factor[:, None], twist)
    return twists, conditions


class BatchedIbvsController(LeafSystem):
    """See the module docstring.  ``parameters`` must be a sampled law (``period`` > 0)."""

    def __init__(self, num_points: int, batch: int, parameters: IbvsParameters, desired_features, desired_depths,
                 lapack_svd: bool = False):
        super().__init__()
        if not parameters.sampled:
            raise ValueError("BatchedIbvsController: a sampled law is needed (controller.period > 0)")
        self.num_points, self.batch, self.parameters = n, b, _ = int(num_points), int(batch), parameters
        self.desired_features, self.desired_depths, self._per_run_goal = _goal(desired_features, desired_depths, n, b)
        # (2N, 6), or (B, 2N, 6) for a goal per run
        L_star = batched_interaction_matrices(self.desired_features.reshape(-1, n, 2),
                                              self.desired_depths.reshape(-1, n))
        self._L_star = L_star if self._per_run_goal else L_star[0]
        # The compiled single-run law looped over the batch, else batched_ibvs_twists (NumPy's
        # batched SVD).  The compiled loop factorizes with the one-sided Jacobi SVD (about 1e-15
        # from the single runs, 2.5x faster on the 1000-run sweep) or, with lapack_svd, with
        # SciPy's LAPACK as the single-run law does (each twist then the single run's bit for bit).
        self._law_kernel = kernels.ibvs_law(n, parameters) if kernels.active() is not None else None
        self.lapack_svd = bool(lapack_svd)
        self.features_input = self.DeclareVectorInputPort("features", 2 * n * b)
        self.depths_input = self.DeclareVectorInputPort("depths", n * b)
        self.active_input = self.DeclareVectorInputPort("active", b)
        self._twist_state = self.DeclareDiscreteState(6 * b)
        self._condition_state = self.DeclareDiscreteState(b)
        self.DeclarePeriodicDiscreteUpdateEvent(parameters.period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.camera_twist_output = self.DeclareStateOutputPort("camera_twist", self._twist_state)
        self.interaction_condition_output = self.DeclareStateOutputPort("interaction_condition", self._condition_state)

    def _update(self, context, discrete_state):
        if self._law_kernel is not None:  # each active run's twist, as the single-run law computes it
            self._law_kernel.batch_update(
                self.features_input.EvalBasicVector(context).get_value(),
                self.depths_input.EvalBasicVector(context).get_value(), self.desired_features, self.desired_depths,
                self.active_input.EvalBasicVector(context).get_value(),
                discrete_state.get_mutable_vector(self._twist_state).get_mutable_value(),
                discrete_state.get_mutable_vector(self._condition_state).get_mutable_value(),
                jacobi=not self.lapack_svd)
            return
        active = self.active_input.Eval(context) > 0.5
        if not active.any():
            return
        n, b = self.num_points, self.batch
        s = self.features_input.Eval(context).reshape(b, 2 * n)[active]
        Z = self.depths_input.Eval(context).reshape(b, n)[active]
        if self._per_run_goal:
            s_star = self.desired_features.reshape(b, 2 * n)[active]
            Z_star, L_star = self.desired_depths.reshape(b, n)[active], self._L_star[active]
        else:
            s_star, Z_star, L_star = self.desired_features, self.desired_depths, self._L_star
        twists, conditions = batched_ibvs_twists(s, Z, s_star, Z_star, self.parameters, L_star)
        twist_state = discrete_state.get_mutable_vector(self._twist_state)
        all_twists = twist_state.get_value().reshape(b, 6).copy()
        all_twists[active] = twists
        twist_state.SetFromVector(all_twists.reshape(-1))
        condition_state = discrete_state.get_mutable_vector(self._condition_state)
        all_conditions = condition_state.get_value().copy()
        all_conditions[active] = conditions
        condition_state.SetFromVector(all_conditions)


def _goal(desired_features, desired_depths, n: int, b: int):
    """``(s* flat, Z* flat, per_run)``: one goal (s* 2N, Z* N) for every run, or, when either is
    given as a 2-D array, one per run (B x 2N and B x N; a 1-D one is repeated for every run)."""
    s_star = np.asarray(desired_features, dtype=float)
    Z_star = np.asarray(desired_depths, dtype=float)
    per_run = s_star.ndim == 2 or Z_star.ndim == 2
    try:
        if not per_run:
            return s_star.reshape(2 * n), Z_star.reshape(n), False
        s_star = np.broadcast_to(s_star.reshape(-1, 2 * n), (b, 2 * n))
        Z_star = np.broadcast_to(Z_star.reshape(-1, n), (b, n))
    except ValueError:
        raise ValueError(f"a batch's goal: s* must be 2N = {2 * n} or B x 2N = {b} x {2 * n}, Z* N = {n} or "
                         f"B x N, got shapes {s_star.shape} and {Z_star.shape}") from None
    return np.ascontiguousarray(s_star).reshape(-1), np.ascontiguousarray(Z_star).reshape(-1), True


#: How a batched run ended (0: still running; a run still running at the end timed out).
VERDICT_CODES = {1: "diverged", 2: "features_lost", 3: "diverged", 4: "converged", 5: "local_minimum",
                 6: "singular", 7: "pose_invalid", 8: "diverged"}
NON_FINITE, LOST, RETREAT, CONVERGED, LOCAL_MINIMUM, SINGULAR, POSE_INVALID, LAW_NON_FINITE = range(1, 9)
#: The judge's state columns per run (then the N depths and the N visibility flags of the sample
#: that ended it).  ``law_error2``: a pose law's ||e||^2 (0 for ibvs).
JUDGE_COLUMNS = ("active", "code", "stop_time", "rows", "last_error_norm", "time_below_1e_3", "time_below_1e_6",
                 "error2", "twist2", "condition", "law_error2")


class BatchedRunJudge(LeafSystem):
    """See the module docstring.  ``rules`` as the RunJudge's (``stop_on_loss`` must be True: a
    batch stops a run at its first lost feature); ``depth_limits`` (B,) the camera-retreat bound
    of each run (m); ``period`` T (s); ``pose_law``: the judge of a pose-based law (pbvs,
    hybrid) with an estimated pose, which also has the inputs ``law_error`` (6B, the law's
    error e) and ``pose_valid`` (B) and checks, as the RunJudge with ``law_error`` and a pose,
    after the camera retreat: an invalid pose, a non-finite law error, and convergence on
    ``||e||`` (while the law acts: a finite condition) instead of ``||s - s*||``."""

    def __init__(self, num_points: int, batch: int, rules: JudgeRules, desired_features, depth_limits, period: float,
                 pose_law: bool = False):
        super().__init__()
        if not rules.stop_on_loss:
            raise ValueError("BatchedRunJudge: simulation.on_feature_loss 'continue' is not batched")
        self.num_points, self.batch, self.rules = n, b, _ = int(num_points), int(batch), rules
        s_star, _, per_run = _goal(desired_features, np.zeros(n), n, b)
        #: s*: (2N,) for every run, or (B, 2N) one per run
        self.desired_features = s_star.reshape(b, 2 * n) if per_run else s_star
        self.depth_limits = np.asarray(depth_limits, dtype=float).reshape(b)
        self._factor2 = (LOCAL_MINIMUM_RATIO * rules.gain) ** 2
        self.width = len(JUDGE_COLUMNS) + 2 * n
        self.col = {name: i for i, name in enumerate(JUDGE_COLUMNS)}
        initial = np.zeros((b, self.width))
        initial[:, self.col["active"]] = 1.0
        initial[:, [self.col["stop_time"], self.col["time_below_1e_3"], self.col["time_below_1e_6"]]] = np.nan
        self.features_input = self.DeclareVectorInputPort("features", 2 * n * b)
        self.depths_input = self.DeclareVectorInputPort("depths", n * b)
        self.visible_input = self.DeclareVectorInputPort("visible", n * b)
        self.camera_twist_input = self.DeclareVectorInputPort("camera_twist", 6 * b)
        self.interaction_condition_input = self.DeclareVectorInputPort("interaction_condition", b)
        self.pose_law = bool(pose_law)
        self.law_error_input = self.pose_valid_input = None
        if self.pose_law:
            self.law_error_input = self.DeclareVectorInputPort("law_error", 6 * b)
            self.pose_valid_input = self.DeclareVectorInputPort("pose_valid", b)
        self._state = self.DeclareDiscreteState(initial.reshape(-1))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._judge)
        self.active_output = self.DeclareVectorOutputPort(
            "active", b, lambda c, out: out.SetFromVector(self.table(c)[:, 0]),
            prerequisites_of_calc={self.all_state_ticket()})

    def table(self, context) -> np.ndarray:
        """(B, width) judge state (columns :data:`JUDGE_COLUMNS`, then depths, then visibility)."""
        return context.get_discrete_state(self._state).get_value().reshape(self.batch, self.width)

    def ended_count(self, context) -> int:
        """How many runs the judge has ended so far."""
        return int(np.count_nonzero(self.table(context)[:, 0] <= 0.5))

    def all_done(self, context) -> bool:
        return self.ended_count(context) == self.batch

    def _judge(self, context, discrete_state):
        table = self.table(context).copy()
        active = np.flatnonzero(table[:, 0] > 0.5)
        if active.size == 0:
            return
        n, b, c, rules = self.num_points, self.batch, self.col, self.rules
        t = context.get_time()
        s = self.features_input.EvalBasicVector(context).get_value().reshape(b, 2 * n)[active]
        Z = self.depths_input.EvalBasicVector(context).get_value().reshape(b, n)[active]
        twist = self.camera_twist_input.EvalBasicVector(context).get_value().reshape(b, 6)[active]
        visible = self.visible_input.EvalBasicVector(context).get_value().reshape(b, n)[active]
        condition = self.interaction_condition_input.EvalBasicVector(context).get_value()[active]
        e = s - (self.desired_features[active] if self.desired_features.ndim == 2 else self.desired_features)
        error2 = np.einsum("bi,bi->b", e, e)
        twist2 = np.einsum("bi,bi->b", twist, twist)
        finite_Z = np.isfinite(Z)
        any_finite = finite_Z.any(axis=1)  # the RunJudge's nanmax(Z) where a depth is finite, else 0
        depth_max = np.where(any_finite, np.nanmax(np.where(any_finite[:, None], Z, 0.0), axis=1), 0.0)
        norm = np.linalg.norm(e, axis=1)
        rows = table[active]
        rows[:, c["rows"]] += 1
        rows[:, c["last_error_norm"]] = norm
        for column, threshold in (("time_below_1e_3", 1e-3), ("time_below_1e_6", 1e-6)):
            first = np.isnan(rows[:, c[column]]) & (norm < threshold)
            rows[first, c[column]] = t
        if rules.local_minimum:
            visible = np.where(finite_Z, visible, 0.0)
        code = np.zeros(len(active))
        undecided = code == 0

        def decide(condition_holds, value):
            nonlocal undecided
            hit = undecided & condition_holds
            code[hit] = value
            undecided = undecided & ~hit

        decide(~np.isfinite(error2 + twist2 + depth_max), NON_FINITE)
        decide(visible.min(axis=1) < 0.5, LOST)
        decide(depth_max > self.depth_limits[active], RETREAT)
        if self.pose_law:
            law_error = self.law_error_input.EvalBasicVector(context).get_value().reshape(b, 6)[active]
            law_error2 = np.einsum("bi,bi->b", law_error, law_error)
            decide(self.pose_valid_input.EvalBasicVector(context).get_value()[active] < 0.5, POSE_INVALID)
            decide(~np.isfinite(law_error2), LAW_NON_FINITE)
            decide(np.isfinite(condition) & (law_error2 < rules.tolerance * rules.tolerance), CONVERGED)
            rows[:, c["law_error2"]] = law_error2
        else:
            decide(error2 < rules.tolerance * rules.tolerance, CONVERGED)
        if rules.local_minimum:
            decide(twist2 < self._factor2 * error2, LOCAL_MINIMUM)
        decide(~(condition < SINGULAR_CONDITION), SINGULAR)
        ended = code > 0
        rows[ended, c["active"]] = 0.0
        rows[ended, c["code"]] = code[ended]
        rows[ended, c["stop_time"]] = t
        rows[:, c["error2"]] = error2
        rows[:, c["twist2"]] = twist2
        rows[:, c["condition"]] = condition
        k = len(JUDGE_COLUMNS)
        rows[:, k:k + n] = Z
        rows[:, k + n:] = visible
        table[active] = rows
        discrete_state.get_mutable_vector(self._state).SetFromVector(table.reshape(-1))
