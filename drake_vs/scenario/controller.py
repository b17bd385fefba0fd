"""``controller``: the visual-servoing law and its parameters."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass

from drake_vs.control_law import IbvsParameters, LawParameterError
from drake_vs.scenario.errors import Where

LAWS = ("ibvs",)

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
        self.ibvs_parameters(where)
