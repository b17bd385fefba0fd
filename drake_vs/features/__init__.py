"""Visual features and the servo laws built on them, as pure functions (no hidden state).

A feature set (ViSP's ``vpBasicFeature`` idea) computes, from a :class:`Measurement` and a
:class:`Goal`, its value s, its desired value s*, its error e (theta-u parts composed as
rotations) and its interaction matrix L (``de/dt = L [v; w]``, the camera twist in C).
A law (:func:`servo_law`) is a feature set plus ``v = -lambda L_hat^+ e`` and, where the
theory gives one, its closed form.  See ``docs/servo_laws.md`` for the equations and references.

Every function takes float arrays or ``dtype=object`` arrays of AutoDiffXd.
"""

from drake_vs.features.base import (
    FeatureSet,
    FeatureUnavailable,
    Goal,
    Measurement,
    estimated_interaction,
    pseudo_inverse_twist,
)
from drake_vs.features.exact_hold import exact_hold_twist
from drake_vs.features.hybrid import HybridFeatures
from drake_vs.features.laws import Discretization, Form, Law, ServoParameters, feature_set_for, servo_law
from drake_vs.features.partitioned import PartitionedFeatures, partitioned_twist
from drake_vs.features.points import MIN_POINTS, PointFeatures, points_twist
from drake_vs.features.pose import PbvsTranslation, PoseFeatures

__all__ = [
    "Discretization", "FeatureSet", "FeatureUnavailable", "Form", "Goal", "HybridFeatures", "Law", "MIN_POINTS",
    "Measurement", "PartitionedFeatures", "PbvsTranslation", "PointFeatures", "PoseFeatures", "ServoParameters",
    "estimated_interaction", "exact_hold_twist", "feature_set_for", "partitioned_twist", "points_twist",
    "pseudo_inverse_twist", "servo_law",
]
