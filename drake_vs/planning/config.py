"""The planner's parameters (YAML-loadable dataclasses; units in each field's name or doc).

The seed's values were lost in extraction (its Kalman covariances, weights, limits and
envelope widths); the defaults here are engineering choices, explained in docs/planning.md.
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed

from drake_vs.planning.kalman import MODELS, SmootherModel

PROPAGATIONS = ("kinematic", "model")


class PlanningConfigError(ValueError):
    """A planning configuration with a bad value; names the field."""


@dataclass
class SmootherConfig:
    """One Kalman smoother: ``kind`` random_walk or constant_velocity, process and measurement
    noise variances (the seed's scalars of ``q I`` and ``r I``)."""

    kind: str = "constant_velocity"
    process_noise: float = 1.0
    measurement_noise: float = 1.0

    def model(self) -> SmootherModel:
        return SmootherModel(self.kind, self.process_noise, self.measurement_noise)


@dataclass
class PlanningConfig:
    """Parameters of :func:`drake_vs.planning.make_plan`.

    Attributes:
        moving_average: apply the 3-point moving average before resampling.
        feature_smoother: per-feature smoother (pixels; q in px^2/s^3 for constant velocity).
        position_smoother: object position smoother (m).
        velocity_smoother: object twist smoother (m/s and rad/s).
        feature_weight: alpha_n, cost per pixel of feature error (one value, or one per feature).
        linear_velocity_weight: alpha_upsilon, cost per m/s of linear velocity error.
        angular_velocity_weight: alpha_omega, cost per rad/s of angular velocity error.
        image_envelope_slack_weight: cost per pixel of image-envelope slack (I-2, elastic).
        cartesian_envelope_slack_weight: cost per metre of Cartesian-envelope slack (C-2, elastic).
        envelope_margin_px: widening of the image envelope on each side (px).
        envelope_margin_m: widening of the Cartesian envelope on each side (m).
        image_margin_px: the field of view (I-3): features stay this far inside the image (px).
        linear_velocity_limit: |upsilon_i| limits (m/s), 3 values (C-3).
        angular_velocity_limit: |omega_i| limits (rad/s), 3 values (C-3).
        joint_limit_margin_deg: the joint limits (R-2) are the arm's, this much inside (deg).
        q_start_deg: joint angles at the plan's start (deg); default: the arm holding the
            object at the demonstrations' mean start pose (solved near the cell's q_guess).
        propagation: ``kinematic`` (each step starts from the arm's exact kinematics at the
            planned joint angles) or ``model`` (from the previous step's variables, the seed's
            chain of Euler steps).  See docs/planning.md.
        solver_tolerance: Clarabel's tol_gap_abs, tol_gap_rel and tol_feas.
        solver_iterative_refinement: Clarabel's iterative refinement of each KKT solve.  Off by
            default: it halves Clarabel's time on this problem (benchmarks/bench_planning.py:
            1.3 ms against 2.3 ms per step) and every constraint group still holds to 1e-8.
    """

    moving_average: bool = True
    feature_smoother: SmootherConfig = field(default_factory=lambda: SmootherConfig(
        "constant_velocity", 3.0e3, 4.0))
    position_smoother: SmootherConfig = field(default_factory=lambda: SmootherConfig(
        "constant_velocity", 1.0e-3, 1.0e-6))
    velocity_smoother: SmootherConfig = field(default_factory=lambda: SmootherConfig(
        "constant_velocity", 3.0e-1, 1.0e-3))
    feature_weight: list[float] = field(default_factory=lambda: [1.0])
    linear_velocity_weight: float = 100.0
    angular_velocity_weight: float = 10.0
    image_envelope_slack_weight: float = 100.0
    cartesian_envelope_slack_weight: float = 1.0e5
    envelope_margin_px: float = 2.0
    envelope_margin_m: float = 0.002
    image_margin_px: float = 10.0
    linear_velocity_limit: list[float] = field(default_factory=lambda: [0.2, 0.2, 0.2])
    angular_velocity_limit: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])
    joint_limit_margin_deg: float = 0.0
    q_start_deg: list[float] | None = None
    propagation: str = "kinematic"
    solver_tolerance: float = 1e-9
    solver_iterative_refinement: bool = False


def validate_config(config: PlanningConfig, num_points: int, where: str = "planning") -> None:
    """Raise :class:`PlanningConfigError` naming the first bad field."""
    def fail(name, why):
        raise PlanningConfigError(f"{where}: {name}: {why}")

    for name in ("feature_smoother", "position_smoother", "velocity_smoother"):
        s = getattr(config, name)
        if s.kind not in MODELS:
            fail(f"{name}.kind", f"'{s.kind}' is not one of {', '.join(MODELS)}")
        for part in ("process_noise", "measurement_noise"):
            if not getattr(s, part) > 0:
                fail(f"{name}.{part}", f"must be a positive variance, got {getattr(s, part)}")
    if len(config.feature_weight) not in (1, num_points):
        fail("feature_weight", f"give 1 or {num_points} values (one per feature), got {len(config.feature_weight)}")
    for name in ("linear_velocity_weight", "angular_velocity_weight", "image_envelope_slack_weight",
                 "cartesian_envelope_slack_weight", "envelope_margin_px", "envelope_margin_m",
                 "image_margin_px", "joint_limit_margin_deg"):
        if not getattr(config, name) >= 0:
            fail(name, f"must be >= 0, got {getattr(config, name)}")
    if min(config.feature_weight) < 0:
        fail("feature_weight", f"weights must be >= 0, got {config.feature_weight}")
    for name in ("linear_velocity_limit", "angular_velocity_limit"):
        values = getattr(config, name)
        if len(values) != 3 or min(values) <= 0:
            fail(name, f"need 3 positive limits, got {values}")
    if config.q_start_deg is not None and len(config.q_start_deg) != 6:
        fail("q_start_deg", f"need 6 joint angles, got {len(config.q_start_deg)}")
    if config.propagation not in PROPAGATIONS:
        fail("propagation", f"'{config.propagation}' is not one of {', '.join(PROPAGATIONS)}")
    if not 0 < config.solver_tolerance < 1e-3:
        fail("solver_tolerance", f"must be in (0, 1e-3), got {config.solver_tolerance}")


def load_planning_config(path: str | Path) -> PlanningConfig:
    """A :class:`PlanningConfig` from YAML (unknown keys are errors naming the file)."""
    try:
        return yaml_load_typed(schema=PlanningConfig, filename=str(path))
    except (RuntimeError, ValueError, TypeError) as exc:
        raise PlanningConfigError(f"{path}: {exc}") from exc
