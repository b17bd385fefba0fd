"""``simulation``: how long and how to run, and when to stop."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field

from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_vs.scenario.errors import Where
from drake_vs.scenario.ranges import Range, check_ranges

CAMERA_MOTIONS = ("exact_hold", "integrate")

#: At most 11.6 days simulated; a tolerance on normalized features between 1e-15 and 0.1 (about
#: 80 px at 800 px focal length); time steps of at least 1 us.
RANGES = {
    "duration": Range(1e-6, 1e6, unit="s"),
    "stop_tolerance": Range(1e-15, 0.1, zero_allowed=True),
    "max_depth_ratio": Range(1, 1e6, low_open=True),
    "log_period": Range(1e-6, 1e6, unit="s", zero_allowed=True),
    "max_steps": Range(1, 1e10),
}
INTEGRATOR_RANGES = {
    "accuracy": Range(1e-14, 1),
    "max_step_size": Range(1e-6, 1e6, unit="s"),
    "target_realtime_rate": Range(0, 1e3),
}
FEATURE_LOSS_POLICIES = ("stop", "continue")


def default_integrator() -> SimulatorConfig:
    """Drake's SimulatorConfig with this project's default accuracy (1e-6, Drake's is 1e-4)."""
    return SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-6, max_step_size=0.1)


@dataclass
class SimulationConfig:
    """How to run.

    Attributes:
        duration: simulated time limit (s).
        stop_tolerance: stop, converged, once ||s - s*|| < this (normalized units).
        integrator: Drake's ``SimulatorConfig`` (integration_scheme, accuracy, max_step_size,
            use_error_control, target_realtime_rate; start_time must stay 0).
        camera_motion: for a sampled law, ``exact_hold`` (closed-form pose over each held
            period, no integration) or ``integrate`` (the FreeCamera ODE through the
            integrator).  A continuous law always integrates.
        max_depth_ratio: the run is diverged (camera retreat) when a point's depth exceeds
            this times the largest initial or desired depth.
        on_feature_loss: ``stop`` (end the run when a feature leaves the image or goes
            behind the camera) or ``continue`` (servo on the visible ones while >= 3).
        image_margin: pixels from the border inside which a feature counts as lost.
        log_period: for a continuous law, log every step (0) or at this period (s).
        max_steps: a run that would take more simulator steps (or controller samples) than
            this is refused before it starts, with its estimated cost (raise it to run it).
    """

    duration: float = 30.0
    stop_tolerance: float = 1e-6
    integrator: SimulatorConfig = field(default_factory=default_integrator)
    camera_motion: str = "exact_hold"
    max_depth_ratio: float = 10.0
    on_feature_loss: str = "stop"
    image_margin: float = 0.0
    log_period: float = 0.0
    max_steps: int = 20_000_000

    def validate(self, where: Where, image_size: tuple[int, int]) -> None:
        if not self.duration > 0:
            where.field("duration").fail(f"must be positive (s), got {self.duration}")
        if not self.stop_tolerance >= 0:
            where.field("stop_tolerance").fail(f"must be >= 0 (0: never stop as converged), got {self.stop_tolerance}")
        integrator = where.field("integrator")
        schemes = GetIntegrationSchemes()
        if self.integrator.integration_scheme not in schemes:
            integrator.field("integration_scheme").fail(
                f"unknown integrator '{self.integrator.integration_scheme}'; expected one of {', '.join(schemes)}")
        if not self.integrator.accuracy > 0:
            integrator.field("accuracy").fail(f"must be positive, got {self.integrator.accuracy}")
        if not self.integrator.max_step_size > 0:
            integrator.field("max_step_size").fail(f"must be positive (s), got {self.integrator.max_step_size}")
        if self.integrator.start_time != 0.0:
            integrator.field("start_time").fail(f"runs start at t = 0, got {self.integrator.start_time}")
        if not self.integrator.target_realtime_rate >= 0:
            integrator.field("target_realtime_rate").fail(
                f"must be >= 0 (0: as fast as possible), got {self.integrator.target_realtime_rate}")
        if self.camera_motion not in CAMERA_MOTIONS:
            where.field("camera_motion").fail(f"unknown '{self.camera_motion}'; expected 'exact_hold' or 'integrate'")
        if self.on_feature_loss not in FEATURE_LOSS_POLICIES:
            where.field("on_feature_loss").fail(f"unknown '{self.on_feature_loss}'; expected 'stop' or 'continue'")
        if not self.max_depth_ratio > 1:
            where.field("max_depth_ratio").fail(f"must be > 1, got {self.max_depth_ratio}")
        if not self.log_period >= 0:
            where.field("log_period").fail(f"must be >= 0 (s), got {self.log_period}")
        half = min(image_size) / 2
        if not 0 <= self.image_margin < half:
            where.field("image_margin").fail(f"must be in [0, {half:g}) px, got {self.image_margin}")
        check_ranges(self, where, RANGES)
        check_ranges(self.integrator, integrator, INTEGRATOR_RANGES)
        if self.log_period > self.duration:
            where.field("log_period").fail(f"{self.log_period:g} s is longer than the duration {self.duration:g} s")
