"""``controller``: the visual-servoing law and its parameters.

The law is purely a field of this section (``law: ibvs | pbvs | hybrid | partitioned``): a
sweep may set ``controller.law`` per run, and each law reads the fields it uses and ignores the
others (``pbvs_translation`` is read by pbvs, ``reference_point`` by hybrid, ``gain_wz`` and
``gain_vz`` by partitioned, ``pose_source`` and ``discretization`` by pbvs and hybrid).

Gain and period (``RANGES`` and :data:`MAX_GAIN_TIMES_PERIOD`): a sampled law's error obeys
``e_{k+1} = (1 - lambda T) e_k`` near the goal (exactly so for pbvs / hybrid with the exact-hold
discretization), so the loop is stable only while the pole ``1 - lambda T`` is inside the unit
circle, ``0 < lambda T < 2``.  ``lambda T`` is accepted up to 4: between 2 and 4 the run
diverges, which a gain study may want to show; beyond 4 (e.g. a gain of 100 /s at 25 Hz, or a
period given in milliseconds) it is a numerical explosion, not a test, and the scenario is
refused.  The same bound applies to ``gain_wz`` and ``gain_vz``.
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass

from drake_vs.control_law import IbvsParameters, LawParameterError
from drake_vs.scenario.errors import Where
from drake_vs.scenario.ranges import Range, check_ranges

LAWS = ("ibvs", "pbvs", "hybrid", "partitioned")
PBVS_TRANSLATIONS = ("camera_in_desired", "target_in_camera")
POSE_SOURCES = ("estimated", "true")
DISCRETIZATIONS = ("continuous", "exact_hold")
#: The laws that use the pose of the target in the camera (estimated or true).
POSE_LAWS = ("pbvs", "hybrid")
#: lambda T of a sampled law: the one-period map near the goal is I - lambda T L^+ L, stable for
#: lambda T < 2 (when L^+ L = I).  Up to 4 is accepted, so that a scenario can show the sampled
#: loop going unstable; beyond that the "law" is a numerical explosion, not a test.
MAX_GAIN_TIMES_PERIOD = 4.0

#: A gain up to 1000 1/s and a speed bound up to 1 km/s, 1000 rad/s; a sample time of at least
#: 1 us (0: continuous) and at most a day (the duration bounds it too: Scenario.validate); an
#: assumed depth within 10 km.  The sampled loop's gains are bounded by MAX_GAIN_TIMES_PERIOD.
RANGES = {
    "gain": Range(0, 1e3, low_open=True, unit="1/s"),
    "gain_wz": Range(0, 1e3, low_open=True, unit="1/s"),
    "gain_vz": Range(0, 1e3, low_open=True, unit="1/s"),
    "constant_depth": Range(0, 1e4, low_open=True, unit="m"),
    "period": Range(1e-6, 86400, unit="s", zero_allowed=True),
    "damping": Range(0, 1e6),
    "max_linear_speed": Range(0, 1e3, low_open=True, unit="m/s"),
    "max_angular_speed": Range(0, 1e3, low_open=True, unit="rad/s"),
}
#: Range of each coordinate of a ``reference_point`` given as a point in O.
REFERENCE_POINT_RANGE = Range(-1e4, 1e4, unit="m")

#: IbvsParameters' names for the fields of this section.
_PARAMETER_FIELDS = {"depth_mode": "depth"}


@dataclass
class ControllerConfig:
    """Law parameters.  ``period`` 0 is the continuous law, else the sample time (s).
    The IBVS values are checked by the law's own parameter class (:class:`IbvsParameters`);
    the others here (see docs/scenarios.md)."""

    law: str = "ibvs"
    gain: float = 0.5
    depth: str = "current"
    constant_depth: float | None = None
    period: float = 0.04
    pseudo_inverse: str = "plain"
    damping: float = 0.0
    max_linear_speed: float | None = None
    max_angular_speed: float | None = None
    pbvs_translation: str = "camera_in_desired"
    #: hybrid: None (the centroid of the target points), a point index, or [x, y, z] in O (m).
    reference_point: list[float] | int | None = None
    #: estimated | true (YAML reads a bare ``true`` as the boolean: both mean the true pose).
    pose_source: bool | str = "estimated"
    gain_wz: float | None = None
    gain_vz: float | None = None
    discretization: str = "continuous"

    @property
    def uses_pose(self) -> bool:
        """Whether the law needs the pose of the target in the camera (pbvs, hybrid)."""
        return self.law in POSE_LAWS

    @property
    def true_pose(self) -> bool:
        """``pose_source: true``: the law gets the ideal pose from the geometry."""
        return self.pose_source is True or self.pose_source == "true"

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

    def servo_parameters(self, where: Where, period: float | None = None, exact_hold: bool = True):
        """The :class:`~drake_vs.features.ServoParameters` of this section (``period``
        overrides the section's; ``exact_hold`` False drops the exact-hold discretization, for a
        law that a differential IK samples).  Fields a law does not use are not passed."""
        from drake_vs.features import ServoParameters  # the features package imports pydrake math

        p = self.ibvs_parameters(where, period)
        law = self.law
        changes = dict(law=law)
        if law == "pbvs":
            changes["pbvs_translation"] = self.pbvs_translation
        if law == "hybrid" and self.reference_point is not None:
            changes["reference_point"] = self.reference_point
        if law == "partitioned":
            changes.update(gain_wz=self.gain_wz, gain_vz=self.gain_vz)
        if law in POSE_LAWS and self.discretization == "exact_hold" and exact_hold and p.period > 0:
            changes["discretization"] = "exact_hold"
        try:
            return ServoParameters.from_ibvs(p, **changes)
        except ValueError as error:  # validate() checks every combination first: a bug if reached
            where.fail(str(error))

    def validate(self, where: Where, num_points: int | None = None) -> None:
        """Check every field once, naming it; ``num_points`` (the target's) bounds an index
        ``reference_point``."""
        _choice(where, "law", self.law, LAWS)
        check_ranges(self, where, RANGES)
        self.ibvs_parameters(where)
        _choice(where, "pbvs_translation", self.pbvs_translation, PBVS_TRANSLATIONS)
        if self.pose_source is not True:
            _choice(where, "pose_source", self.pose_source, POSE_SOURCES)
        _choice(where, "discretization", self.discretization, DISCRETIZATIONS)
        if self.period > 0:
            for name in ("gain", "gain_wz", "gain_vz"):
                gain = getattr(self, name)
                if gain is not None and gain * self.period > MAX_GAIN_TIMES_PERIOD:
                    where.field(name).fail(
                        f"{name} * period = {gain:g} * {self.period:g} = {gain * self.period:g} exceeds "
                        f"{MAX_GAIN_TIMES_PERIOD:g}: the sampled loop's one-period map I - lambda T L^+ L is unstable "
                        "beyond lambda T = 2 (lower the gain or the period)")
        if self.law == "pbvs" and self.depth == "constant":
            where.field("depth").fail("'constant' does not apply to law pbvs (its interaction matrix has no depth)")
        if self.law in POSE_LAWS and self.discretization == "exact_hold":
            if self.period <= 0:
                where.field("discretization").fail("'exact_hold' needs a sampled law (period > 0)")
            if self.depth != "current" or self.pseudo_inverse != "plain":
                where.field("discretization").fail("'exact_hold' is a closed form on the current pose: it needs "
                                                   "depth 'current' and pseudo_inverse 'plain'")
        self._validate_reference_point(where.field("reference_point"), num_points)

    def _validate_reference_point(self, where: Where, num_points: int | None) -> None:
        point = self.reference_point
        if point is None:
            return
        if isinstance(point, bool):
            where.fail(f"expected a point index or [x, y, z] (m), got {point}")
        if isinstance(point, int):
            if point < 0 or (num_points is not None and point >= num_points):
                where.fail(f"point index {point} is not one of the target's points 0 .. "
                           f"{'N - 1' if num_points is None else num_points - 1}")
            return
        if len(point) != 3:
            where.fail(f"a point in O is [x, y, z] (m), got {len(point)} numbers")
        for i, x in enumerate(point):
            REFERENCE_POINT_RANGE.check(Where(where.source, f"{where.path}[{i}]"), x)


def _choice(where: Where, name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        where.field(name).fail(f"unknown value '{value}'; expected one of {', '.join(choices)}")
