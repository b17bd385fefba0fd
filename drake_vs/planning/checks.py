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


def _box_violation(x, lower, upper) -> float:
    return float(np.max(np.maximum(0.0, np.maximum(lower - x, x - upper)), initial=0.0))


def _box_active(x, lower, upper) -> bool:
    return bool(np.min(np.minimum(x - lower, upper - x), initial=np.inf) <= ACTIVE_TOLERANCE)


def _envelope_excess(x, x_ref, E, lower, upper, slack) -> np.ndarray:
    eta = np.einsum("gij,gj->gi", E, x - x_ref)
    return np.maximum(0.0, np.maximum(lower - slack - eta, eta - upper - slack))


def step_violations(d: StepData, sol: StepSolution, bounds: Bounds) -> dict[str, float]:
    """Largest violation per group (see :data:`UNITS`); 0 when the group holds exactly."""
    n = len(d.features) // 2
    s = sol.features
    v = sol.twist
    feature_errors = np.linalg.norm((s - d.reference_features).reshape(n, 2), axis=1)
    cone_gaps = np.r_[feature_errors - sol.tau[:n],
                      np.linalg.norm(v[:3] - d.reference_twist[:3]) - sol.tau[n],
                      np.linalg.norm(v[3:] - d.reference_twist[3:]) - sol.tau[n + 1]]
    return {
        "I-1": float(np.max(np.abs(s - d.features - d.dt * d.L @ v))),
        "I-2": float(np.max(_envelope_excess(s.reshape(n, 2), d.reference_features.reshape(n, 2), d.feature_E,
                                             d.feature_lower, d.feature_upper, sol.image_slack.reshape(n, 2)))),
        "I-3": _box_violation(s.reshape(n, 2), bounds.image_lower, bounds.image_upper),
        "C-1": float(np.max(np.abs(sol.p_CO - d.p_CO - d.dt * v[:3]))),
        "C-2": float(np.max(_envelope_excess(sol.p_CO[None], d.reference_position[None], d.position_E[None],
                                             d.position_lower[None], d.position_upper[None],
                                             sol.cartesian_slack[None]))),
        "C-3 linear": _box_violation(v[:3], bounds.twist_lower[:3], bounds.twist_upper[:3]),
        "C-3 angular": _box_violation(v[3:], bounds.twist_lower[3:], bounds.twist_upper[3:]),
        "R-1": float(np.max(np.abs(sol.q - d.q - d.dt * d.J_pinv @ v))),
        "R-2": _box_violation(sol.q, bounds.joint_lower, bounds.joint_upper),
        "cones": float(max(0.0, np.max(cone_gaps))),
        "slack negative": float(max(0.0, -min(sol.image_slack.min(), sol.cartesian_slack.min()))),
    }


def active_groups(d: StepData, sol: StepSolution, bounds: Bounds) -> list[str]:
    """The hard groups binding at the solution, and the envelopes whose slack is in use."""
    active = []
    if _box_active(sol.features.reshape(-1, 2), bounds.image_lower, bounds.image_upper):
        active.append("I-3")
    if _box_active(sol.twist, bounds.twist_lower, bounds.twist_upper):
        active.append("C-3")
    if _box_active(sol.q, bounds.joint_lower, bounds.joint_upper):
        active.append("R-2")
    if sol.image_slack.max() > ACTIVE_TOLERANCE:
        active.append("I-2")
    if sol.cartesian_slack.max() > ACTIVE_TOLERANCE * 1e-3:
        active.append("C-2")
    return active
