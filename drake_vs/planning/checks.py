"""Independent checks of a solved step: each constraint group re-evaluated on the solution
(from the step's data, not from the solver's report), as the largest violation in the group's
unit, plus the envelope slack used and whether each hard group is active (binding).
"""

from __future__ import annotations

import numpy as np

from drake_vs.planning.socp import Bounds, StepData, StepSolution

#: group -> unit of its violation.
UNITS = {
    "I-1": "px", "I-2": "px", "I-3": "px", "C-1": "m", "C-2": "m",
    "C-3 linear": "m/s", "C-3 angular": "rad/s", "R-1": "rad", "R-2": "rad",
    "cones": "cost units (px, m/s, rad/s)", "slack negative": "px or m",
    "I-3 realized": "px",   # the field of view on the realized features (planner.py)
}
#: A hard bound counts as active (binding) when the solution is within this fraction of the
#: bound's scale (1 px, 1 m/s, 1 rad) of it.
ACTIVE_TOLERANCE = 1e-5


def _stack(items, name) -> np.ndarray:
    return np.array([getattr(item, name) for item in items])


def _box_excess(x, lower, upper) -> np.ndarray:
    """(S,) largest excess of x (S, ..., d) over per-coordinate bounds (d,)."""
    excess = np.maximum(0.0, np.maximum(lower - x, x - upper))
    return excess.reshape(len(x), -1).max(axis=1)


def _box_active(x, lower, upper) -> np.ndarray:
    margin = np.minimum(x - lower, upper - x)
    return margin.reshape(len(x), -1).min(axis=1) <= ACTIVE_TOLERANCE


def _envelope_excess(x, x_ref, E, lower, upper, slack) -> np.ndarray:
    """(S,) largest excess beyond slack of ``eta = E (x - x_ref)``; x (S, G, d), E (S, G, d, d)."""
    eta = np.einsum("sgij,sgj->sgi", E, x - x_ref)
    excess = np.maximum(0.0, np.maximum(lower - slack - eta, eta - upper - slack))
    return excess.reshape(len(x), -1).max(axis=1)


def violations_by_step(data: list[StepData], solutions: list[StepSolution], bounds: Bounds) -> dict[str, np.ndarray]:
    """Largest violation per group (see :data:`UNITS`) of every step, as arrays (S,), all steps
    at once; 0 where the group holds exactly."""
    S = len(data)
    s, v, tau = _stack(solutions, "features"), _stack(solutions, "twist"), _stack(solutions, "tau")
    p, q = _stack(solutions, "p_CO"), _stack(solutions, "q")
    slack_I, slack_C = _stack(solutions, "image_slack"), _stack(solutions, "cartesian_slack")
    dt = _stack(data, "dt")[:, None]
    xi, r_ref, v_ref = _stack(data, "features"), _stack(data, "reference_features"), _stack(data, "reference_twist")
    n = s.shape[1] // 2
    feature_errors = np.linalg.norm((s - r_ref).reshape(S, n, 2), axis=2)
    cone_gaps = np.column_stack([feature_errors - tau[:, :n],
                                 np.linalg.norm(v[:, :3] - v_ref[:, :3], axis=1) - tau[:, n],
                                 np.linalg.norm(v[:, 3:] - v_ref[:, 3:], axis=1) - tau[:, n + 1]])
    L, J_pinv = _stack(data, "L"), _stack(data, "J_pinv")
    return {
        "I-1": np.abs(s - xi - dt * np.einsum("sij,sj->si", L, v)).max(axis=1),
        "I-2": _envelope_excess(s.reshape(S, n, 2), r_ref.reshape(S, n, 2), _stack(data, "feature_E"),
                                _stack(data, "feature_lower"), _stack(data, "feature_upper"), slack_I.reshape(S, n, 2)),
        "I-3": _box_excess(s.reshape(S, n, 2), bounds.image_lower, bounds.image_upper),
        "C-1": np.abs(p - _stack(data, "p_CO") - dt * v[:, :3]).max(axis=1),
        "C-2": _envelope_excess(p[:, None], _stack(data, "reference_position")[:, None],
                                _stack(data, "position_E")[:, None], _stack(data, "position_lower")[:, None],
                                _stack(data, "position_upper")[:, None], slack_C[:, None]),
        "C-3 linear": _box_excess(v[:, :3], bounds.twist_lower[:3], bounds.twist_upper[:3]),
        "C-3 angular": _box_excess(v[:, 3:], bounds.twist_lower[3:], bounds.twist_upper[3:]),
        "R-1": np.abs(q - _stack(data, "q") - dt * np.einsum("sij,sj->si", J_pinv, v)).max(axis=1),
        "R-2": _box_excess(q, bounds.joint_lower, bounds.joint_upper),
        "cones": np.maximum(0.0, cone_gaps.max(axis=1)),
        "slack negative": np.maximum(0.0, -np.minimum(slack_I.min(axis=1), slack_C.min(axis=1))),
    }


def active_by_step(solutions: list[StepSolution], bounds: Bounds) -> list[list[str]]:
    """Per step: the hard groups binding at the solution, and the envelopes whose slack is used."""
    S = len(solutions)
    flags = {
        "I-3": _box_active(_stack(solutions, "features").reshape(S, -1, 2), bounds.image_lower, bounds.image_upper),
        "C-3": _box_active(_stack(solutions, "twist"), bounds.twist_lower, bounds.twist_upper),
        "R-2": _box_active(_stack(solutions, "q"), bounds.joint_lower, bounds.joint_upper),
        "I-2": _stack(solutions, "image_slack").max(axis=1) > ACTIVE_TOLERANCE,
        "C-2": _stack(solutions, "cartesian_slack").max(axis=1) > ACTIVE_TOLERANCE * 1e-3,
    }
    return [[g for g, f in flags.items() if f[k]] for k in range(S)]


def step_violations(d: StepData, sol: StepSolution, bounds: Bounds) -> dict[str, float]:
    """:func:`violations_by_step` of one step, as floats."""
    return {g: float(v[0]) for g, v in violations_by_step([d], [sol], bounds).items()}
