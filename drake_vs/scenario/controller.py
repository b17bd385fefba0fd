"""``controller``: the visual-servoing law and its parameters."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass

from drake_vs.control_law import IbvsParameters, LawParameterError
from drake_vs.scenario.errors import Where
from drake_vs.scenario.ranges import Range, check_ranges

LAWS = ("ibvs",)

#: A gain up to 1000 1/s and a speed bound up to 1 km/s, 1000 rad/s; a sample time of at least
#: 1 us (0: continuous) and at most a day (the duration bounds it too: Scenario.validate); an
#: assumed depth within 10 km.  The sampled loop's gain is bounded by MAX_GAIN_TIMES_PERIOD.
RANGES = {
    "gain": Range(0, 1e3, low_open=True, unit="1/s"),
    "constant_depth": Range(0, 1e4, low_open=True, unit="m"),
    "period": Range(1e-6, 86400, unit="s", zero_allowed=True),
    "damping": Range(0, 1e6),
    "max_linear_speed": Range(0, 1e3, low_open=True, unit="m/s"),
    "max_angular_speed": Range(0, 1e3, low_open=True, unit="rad/s"),
}

#: lambda T of a sampled law: the one-period map of IBVS near the goal is I - lambda T L^+ L,
#: stable for lambda T < 2 (when L^+ L = I).  Up to 4 is accepted, so that a scenario can show
#: the sampled loop going unstable; beyond that the "law" is a numerical explosion, not a test.
MAX_GAIN_TIMES_PERIOD = 4.0

#: IbvsParameters' names for the fields of this section.
_PARAMETER_FIELDS = {"depth_mode": "depth"}


@dataclass
class ControllerConfig:
    """Law parameters.  ``period`` 0 is the continuous law, else the sample time (s).
    Values are checked by the law's own parameter class (:class:`IbvsParameters`)."""

    law: str = "ibvs"
    gain: float = 0.5
    depth: str = "current"
    constant_depth: float | None = None
    period: float = 0.04
    pseudo_inverse: str = "plain"
    damping: float = 0.0
    max_linear_speed: float | None = None
    max_angular_speed: float | None = None

    def ibvs_parameters(self, where: Where, period: float | None = None) -> IbvsParameters:
        """The law's parameters (``period`` overrides the section's, e.g. 0 for a law the
        differential IK samples); a bad value is an error naming its field."""
        try:
            return IbvsParameters(
                gain=self.gain, depth_mode=self.depth, pseudo_inverse=self.pseudo_inverse, damping=self.damping,
                max_linear_speed=self.max_linear_speed, max_angular_speed=self.max_angular_speed,
                period=self.period if period is None else period, constant_depth=self.constant_depth)
        except LawParameterError as error:
            where.field(_PARAMETER_FIELDS.get(error.parameter, error.parameter)).fail(error.message)

    def validate(self, where: Where) -> None:
        if self.law not in LAWS:
            where.field("law").fail(f"unknown law '{self.law}'; expected 'ibvs'")
        check_ranges(self, where, RANGES)
        if self.period > 0 and self.gain * self.period > MAX_GAIN_TIMES_PERIOD:
            where.field("gain").fail(
                f"gain * period = {self.gain:g} * {self.period:g} = {self.gain * self.period:g} exceeds "
                f"{MAX_GAIN_TIMES_PERIOD:g}: the sampled loop's one-period map I - lambda T L^+ L is unstable beyond "
                "lambda T = 2 (lower the gain or the period)")
        self.ibvs_parameters(where)
