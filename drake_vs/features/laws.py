"""Servo laws: a feature set, ``v = -lambda L_hat^+ e``, and its closed form where there is one.

=============  ==========================================  ===================================
law            feature set                                 closed form (``form='closed'``)
=============  ==========================================  ===================================
``ibvs``       :class:`~.points.PointFeatures`             ``control_law.ibvs_twist`` itself
``pbvs``       :class:`~.pose.PoseFeatures` (2 variants)   ``v = -lambda R^T t`` or
                                                           ``lambda e_t + [p_CO]x w``;
                                                           ``w = -lambda theta u``
``hybrid``     :class:`~.hybrid.HybridFeatures`            ``w = -lambda theta u``,
                                                           ``v = -L_v^-1 (lambda e_t + L_w w)``
``partitioned``  :class:`~.partitioned.PartitionedFeatures`  the partitioned law
=============  ==========================================  ===================================

``form='pseudo_inverse'`` uses the generic ``-lambda L_hat^+ e`` on the same feature set instead
(identical to the closed form for pbvs and hybrid, where L_hat is invertible; for partitioned it
is the stacked law, a different one).  The closed form is used with the plain pseudo-inverse
only; ``pseudo_inverse='damped'`` always goes through the generic law.

A law that cannot be evaluated (fewer than 3 usable points, an invalid pose, a collapsed
polygon) returns a zero twist and an infinite condition number, as ``IbvsController`` does:
the camera stops and the run's monitor reports why (:func:`servo_law` also returns the reason).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from drake_vs.control_law import DepthMode, PseudoInverse, saturate_twist
from drake_vs.features.base import FeatureUnavailable, Goal, Measurement, pseudo_inverse_twist
from drake_vs.features.exact_hold import exact_hold_twist
from drake_vs.features.hybrid import HybridFeatures
from drake_vs.features.partitioned import PartitionedFeatures, partitioned_twist
from drake_vs.features.points import MIN_POINTS, PointFeatures, points_twist, usable_points
from drake_vs.features.pose import PbvsTranslation, PoseFeatures


class Law(str, Enum):
    IBVS = "ibvs"
    PBVS = "pbvs"
    HYBRID = "hybrid"
    PARTITIONED = "partitioned"


class Form(str, Enum):
    CLOSED = "closed"
    PSEUDO_INVERSE = "pseudo_inverse"


class Discretization(str, Enum):
    """How a sampled law's held twist is computed: ``continuous`` evaluates the continuous law
    at the sample (ViSP's and the textbook's way); ``exact_hold`` (pbvs, hybrid) makes the
    error scale by exactly ``1 - lambda T`` per period (:mod:`~.exact_hold`)."""

    CONTINUOUS = "continuous"
    EXACT_HOLD = "exact_hold"


@dataclass(frozen=True)
class ServoParameters:
    """Parameters of every servo law (the IBVS ones keep ``IbvsParameters``' names and meaning).

    Attributes:
        law: ibvs | pbvs | hybrid | partitioned.
        gain: lambda (1/s), > 0.
        depth_mode: current | desired | mean | constant (constant: not for pbvs).
        constant_depth: the assumed depth (m) of the ``constant`` mode.
        pseudo_inverse: plain | damped; damping: mu of the damped one (>= 0).
        max_linear_speed, max_angular_speed: bounds on |v| (m/s), |w| (rad/s), or None.
        period: 0 for the continuous law, else the sample period T (s).
        pbvs_translation: camera_in_desired | target_in_camera (pbvs only).
        reference_point: hybrid only: None (centroid of the target points), a point index, or
            a point [x, y, z] in O (m).
        gain_wz, gain_vz: partitioned only: the rates (1/s) of theta_z and log sigma; None: gain.
        form: closed | pseudo_inverse (see the module docstring).
        discretization: continuous | exact_hold (sampled pbvs / hybrid only).
    """

    law: Law = Law.IBVS
    gain: float = 0.5
    depth_mode: DepthMode = DepthMode.CURRENT
    constant_depth: float | None = None
    pseudo_inverse: PseudoInverse = PseudoInverse.PLAIN
    damping: float = 0.0
    max_linear_speed: float | None = None
    max_angular_speed: float | None = None
    period: float = 0.0
    pbvs_translation: PbvsTranslation = PbvsTranslation.CAMERA_IN_DESIRED
    reference_point: int | tuple | None = None
    gain_wz: float | None = None
    gain_vz: float | None = None
    form: Form = Form.CLOSED
    discretization: Discretization = Discretization.CONTINUOUS

    def __post_init__(self):
        for name, kind in (("law", Law), ("depth_mode", DepthMode), ("pseudo_inverse", PseudoInverse),
                           ("pbvs_translation", PbvsTranslation), ("form", Form), ("discretization", Discretization)):
            try:
                object.__setattr__(self, name, kind(getattr(self, name)))
            except ValueError:
                raise ValueError(f"servo {name} {getattr(self, name)!r} is not one of {[k.value for k in kind]}") from None
        if isinstance(self.reference_point, list):
            object.__setattr__(self, "reference_point", tuple(self.reference_point))
        self._check()

    def _check(self):
        def fail(message):
            raise ValueError(f"servo law {self.law.value}: {message}")

        for name in ("gain", "gain_wz", "gain_vz"):
            value = getattr(self, name)
            if (value is not None or name == "gain") and not (value is not None and value > 0):
                fail(f"{name} must be positive, got {value}")
        if self.depth_mode is DepthMode.CONSTANT:
            if self.law is Law.PBVS:
                fail("depth mode 'constant' does not apply (the PBVS interaction matrix has no depth)")
            if not (self.constant_depth is not None and self.constant_depth > 0):
                fail(f"depth mode 'constant' needs a positive constant_depth, got {self.constant_depth}")
        if not self.damping >= 0:
            fail(f"damping must be non-negative, got {self.damping}")
        if not self.period >= 0:
            fail(f"period must be 0 (continuous) or positive, got {self.period}")
        for name in ("max_linear_speed", "max_angular_speed"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                fail(f"{name} must be positive or None, got {value}")
        if self.discretization is Discretization.EXACT_HOLD:
            if self.law not in (Law.PBVS, Law.HYBRID):
                fail("discretization 'exact_hold' needs a pose-based law (pbvs or hybrid)")
            if not self.period > 0:
                fail("discretization 'exact_hold' needs a sampled law (period > 0)")
            if self.depth_mode is not DepthMode.CURRENT:
                fail("discretization 'exact_hold' uses the current pose: depth mode must be 'current'")
            if self.form is not Form.CLOSED or self.pseudo_inverse is not PseudoInverse.PLAIN:
                fail("discretization 'exact_hold' is a closed form: it needs form 'closed' and pseudo_inverse 'plain'")
        if self.reference_point is not None and self.law is not Law.HYBRID:
            fail("reference_point applies to the hybrid law only")

    @property
    def sampled(self) -> bool:
        return self.period > 0

    @property
    def uses_pose(self) -> bool:
        """Whether the law needs ``pose_CO`` and ``X_C*O`` (pbvs and hybrid)."""
        return self.law in (Law.PBVS, Law.HYBRID)

    @classmethod
    def from_ibvs(cls, ibvs_parameters, **changes) -> "ServoParameters":
        """The servo parameters of an ``IbvsParameters`` (law ibvs unless ``changes`` say so)."""
        p = ibvs_parameters
        fields = dict(gain=p.gain, depth_mode=p.depth_mode, constant_depth=p.constant_depth,
                      pseudo_inverse=p.pseudo_inverse, damping=p.damping, max_linear_speed=p.max_linear_speed,
                      max_angular_speed=p.max_angular_speed, period=p.period)
        fields.update(changes)
        return cls(**fields)


def feature_set_for(parameters: ServoParameters, m: Measurement, g: Goal, target_points=None):
    """The feature set of a law for this measurement (its valid mask) and goal.

    ``target_points`` (N x 3, m, in O) is needed by the hybrid law (its reference point)."""
    law = parameters.law
    if law is Law.IBVS:
        return PointFeatures.for_measurement(m)
    if law is Law.PBVS:
        return PoseFeatures(parameters.pbvs_translation)
    if law is Law.HYBRID:
        if target_points is None:
            raise ValueError("servo law hybrid: needs the target points (p_OP) for its reference point")
        return HybridFeatures.for_target(target_points, parameters.reference_point)
    return PartitionedFeatures.for_goal(m, g)


def servo_law(parameters: ServoParameters, m: Measurement, g: Goal, target_points=None, feature_set=None,
              gain=None):
    """``(twist, condition, reason)``: the law's saturated camera twist ``[v; w]`` (in C), the
    condition number of the inverted matrix (inf when the law cannot act, NaN when not computed
    for AutoDiffXd), and None or the reason the camera is stopped.

    ``feature_set`` may be passed when the caller built it already (e.g. a hybrid set, which
    depends only on the parameters and the target).  ``gain`` (1/s) replaces
    ``parameters.gain`` (a tracking controller's scheduled gain); a goal with a
    ``feature_velocity`` (point IBVS only) gives the tracking law ``L_hat^+ (xi_dot - gain e)``."""
    p = parameters
    if (g.feature_velocity is not None or gain is not None) and p.law is not Law.IBVS:
        raise ValueError(f"servo law {p.law.value}: the tracking law (a feed-forward feature velocity, a "
                         "scheduled gain) is defined for law ibvs only")
    if p.law is Law.IBVS:
        twist, condition = points_twist(m, g, p.gain if gain is None else gain, p.depth_mode, p.pseudo_inverse, p.damping,
                                        p.max_linear_speed, p.max_angular_speed, p.constant_depth)
        valid = usable_points(m)
        if valid is not None and valid.sum() < MIN_POINTS:
            return twist, condition, f"{int(valid.sum())} usable points, the law needs at least {MIN_POINTS}"
        return twist, condition, None
    zero = np.zeros(6, dtype=m.features.dtype if p.law is Law.PARTITIONED else _pose_dtype(m))
    if p.uses_pose and not m.pose_valid:
        return zero, float("inf"), "the pose is not valid"
    try:
        fs = feature_set if feature_set is not None else feature_set_for(p, m, g, target_points)
        twist, condition = _unsaturated(p, fs, m, g)
    except FeatureUnavailable as error:
        return zero, float("inf"), str(error)
    return saturate_twist(twist, p.max_linear_speed, p.max_angular_speed), condition, None


def _unsaturated(p: ServoParameters, fs, m: Measurement, g: Goal):
    closed = p.form is Form.CLOSED and p.pseudo_inverse is PseudoInverse.PLAIN
    if p.law is Law.PARTITIONED and p.form is Form.CLOSED:
        return partitioned_twist(fs, m, g, p.gain, p.gain_wz or p.gain, p.gain_vz or p.gain, p.depth_mode,
                                 p.pseudo_inverse, p.damping, p.constant_depth)
    if closed and p.discretization is Discretization.EXACT_HOLD:
        twist = exact_hold_twist(fs, m, g, p.gain, p.period)
        return twist, fs.closed_form_twist(m, g, p.gain, p.depth_mode)[1]
    if closed and p.law is Law.PBVS:
        result = fs.closed_form_twist(m, g, p.gain, p.depth_mode)
        if result is not None:
            return result
    if closed and p.law is Law.HYBRID:
        return fs.closed_form_twist(m, g, p.gain, p.depth_mode, p.constant_depth)
    return pseudo_inverse_twist(fs, m, g, p.gain, p.depth_mode, p.pseudo_inverse, p.damping, p.constant_depth)


def _pose_dtype(m: Measurement):
    return m.pose_CO.dtype if m.pose_CO is not None else float
