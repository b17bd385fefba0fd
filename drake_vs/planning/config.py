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
    """A planning configuration with a bad value: ``field`` names it (dotted, e.g.
    ``feature_smoother.kind``), ``message`` says what is wrong and gives the value (a scenario's
    ``planning`` section maps the field to its own dotted path)."""

    def __init__(self, field: str | None, message: str, where: str = "planning"):
        super().__init__(f"{where}: {field}: {message}" if field else f"{where}: {message}")
        self.field = field
        self.message = message


def check_range(fail, name: str, value, low: float, high: float, unit: str = "", low_open: bool = False,
                high_open: bool = False) -> None:
    """``fail(name, message)`` unless ``low <= value <= high`` (``<`` on an open side).  The
    ranges are the documented ones (docs/scenarios.md): what a real set-up can have."""
    above = value > low if low_open else value >= low
    below = value < high if high_open else value <= high
    if not (above and below):
        left, right = "(" if low_open else "[", ")" if high_open else "]"
        fail(name, f"must be in {left}{low:g}, {high:g}{right}{' ' + unit if unit else ''}, got {value}")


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


#: The documented range (low, high, unit) of each smoother's variances, by smoother (docs/scenarios.md).
SMOOTHER_RANGES = {
    "feature_smoother": {"process_noise": (1e-12, 1e12, "px^2/s^3 (constant velocity) or px^2 (random walk)"),
                         "measurement_noise": (1e-12, 1e6, "px^2")},
    "position_smoother": {"process_noise": (1e-18, 1e6, "m^2/s^3 or m^2"),
                          "measurement_noise": (1e-18, 1.0, "m^2")},
    "velocity_smoother": {"process_noise": (1e-18, 1e6, "(m/s)^2/s^3 or (m/s)^2"),
                          "measurement_noise": (1e-18, 100.0, "(m/s)^2")},
}
#: The documented range (low, high, unit) of the scalar fields.
RANGES = {
    "linear_velocity_weight": (0.0, 1e8, "per m/s"),
    "angular_velocity_weight": (0.0, 1e8, "per rad/s"),
    "image_envelope_slack_weight": (0.0, 1e8, "per px"),
    "cartesian_envelope_slack_weight": (0.0, 1e10, "per m"),
    "envelope_margin_px": (0.0, 1000.0, "px"),
    "envelope_margin_m": (0.0, 1.0, "m"),
    "joint_limit_margin_deg": (0.0, 90.0, "deg"),
    "solver_tolerance": (1e-14, 1e-3, ""),
}
FEATURE_WEIGHT_RANGE = (0.0, 1e8, "per px")
LINEAR_LIMIT_RANGE = (0.0, 10.0, "m/s")       # open below: a zero limit forbids all motion
ANGULAR_LIMIT_RANGE = (0.0, 50.0, "rad/s")
JOINT_ANGLE_RANGE = (-720.0, 720.0, "deg")


def validate_config(config: PlanningConfig, num_points: int, image_size: tuple[int, int] | None = None,
                    where: str = "planning") -> None:
    """Raise :class:`PlanningConfigError` naming the first bad field.  ``image_size`` (width,
    height, px) bounds ``image_margin_px`` below half the smaller side."""
    def fail(name, why):
        raise PlanningConfigError(name, why, where)

    for name, ranges in SMOOTHER_RANGES.items():
        s = getattr(config, name)
        if s.kind not in MODELS:
            fail(f"{name}.kind", f"'{s.kind}' is not one of {', '.join(MODELS)}")
        for part, (low, high, unit) in ranges.items():
            check_range(fail, f"{name}.{part}", getattr(s, part), low, high, f"{unit} (a positive variance)")
    if len(config.feature_weight) not in (1, num_points):
        fail("feature_weight", f"give 1 or {num_points} values (one per feature), got {len(config.feature_weight)}")
    for w in config.feature_weight:
        check_range(fail, "feature_weight", w, *FEATURE_WEIGHT_RANGE)
    for name, (low, high, unit) in RANGES.items():
        check_range(fail, name, getattr(config, name), low, high, unit)
    half = None if image_size is None else min(image_size) / 2.0
    check_range(fail, "image_margin_px", config.image_margin_px, 0.0, 1000.0 if half is None else half, "px",
                high_open=half is not None)
    for name, (low, high, unit) in (("linear_velocity_limit", LINEAR_LIMIT_RANGE),
                                    ("angular_velocity_limit", ANGULAR_LIMIT_RANGE)):
        values = getattr(config, name)
        if len(values) != 3:
            fail(name, f"need 3 limits (x, y, z), got {values}")
        for v in values:
            check_range(fail, name, v, low, high, unit, low_open=True)
    if config.q_start_deg is not None:
        if len(config.q_start_deg) != 6:
            fail("q_start_deg", f"need 6 joint angles, got {len(config.q_start_deg)}")
        for q in config.q_start_deg:
            check_range(fail, "q_start_deg", q, *JOINT_ANGLE_RANGE)
    if config.propagation not in PROPAGATIONS:
        fail("propagation", f"'{config.propagation}' is not one of {', '.join(PROPAGATIONS)}")


def load_planning_config(path: str | Path) -> PlanningConfig:
    """A :class:`PlanningConfig` from YAML (unknown keys are errors naming the file)."""
    try:
        return yaml_load_typed(schema=PlanningConfig, filename=str(path))
    except (RuntimeError, ValueError, TypeError) as exc:
        raise PlanningConfigError(None, str(exc), str(path)) from exc
