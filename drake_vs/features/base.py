"""What every feature set shares: the measurement, the goal, and the generic law.

A *feature set* (ViSP's ``vpBasicFeature`` idea, without hidden state) is a frozen description
of which features are stacked (e.g. which points are valid, which pair of points gives an
angle).  Its methods are pure functions of a :class:`Measurement` and a :class:`Goal`:

* ``value(m, g)``: the current features s;
* ``desired(g)``: the desired features s* (a set built for a measurement's valid mask uses it);
* ``error(s, s_star)``: ``e = s - s*``, with theta-u parts composed as rotations;
* ``interaction(s, depth)``: ``L(s)`` with ``de/dt = L [v; w]`` for a static target and the
  camera twist ``[v; w]`` of C expressed in C;
* ``depth(m, g)`` / ``desired_depth(m, g)``: the depth argument ``interaction`` needs (per-point
  depths, one reference depth, or None), and ``constant_depth(depth, value)`` the same with an
  assumed depth (ViSP's and Corke's constant-depth law).

The generic law :func:`pseudo_inverse_twist` is ``v = -lambda L_hat^+ e`` with ``L_hat`` chosen by
the depth mode (ViSP's ``vpServo::CURRENT / DESIRED / MEAN``, plus ``constant``).  Everything
works on float arrays and on ``dtype=object`` arrays of AutoDiffXd.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from drake_vs._lapack import dgesdd  # SciPy's, without importing scipy.linalg (start-up)
from drake_vs.control_law import DepthMode, PseudoInverse, pseudo_inverse_apply


class FeatureUnavailable(ValueError):
    """A feature set cannot be computed from this measurement (the law then stops the camera)."""


@dataclass(frozen=True)
class Measurement:
    """What the controller measures at one sample.

    Attributes:
        features: (2N,) normalized image coordinates ``x0, y0, x1, ...`` of the target points.
        depths: (N,) depths Z of the points in C (m); may be estimates.
        valid: (N,) bool mask of usable points, or None for all.
        pose_CO: (7,) pose vector ``[qw, qx, qy, qz, px, py, pz]`` of the target frame O in C
            (measured, estimated or true), or None when the law needs no pose.
        pose_valid: whether ``pose_CO`` can be used.
    """

    features: np.ndarray
    depths: np.ndarray
    valid: np.ndarray | None = None
    pose_CO: np.ndarray | None = None
    pose_valid: bool = True


@dataclass(frozen=True)
class Goal:
    """What the controller servos to.

    Attributes:
        features: (2N,) desired normalized features s* of the points.
        depths: (N,) desired depths Z* (m).
        pose_CO: (7,) pose vector of O in the desired camera frame C* (``X_C*O``), or None.
        feature_velocity: (2N,) the desired features' rate xi_dot (normalized coordinates per
            second), the feed-forward of the tracking law (point IBVS), or None (regulation).
    """

    features: np.ndarray
    depths: np.ndarray
    pose_CO: np.ndarray | None = None
    feature_velocity: np.ndarray | None = None


class FeatureSet(Protocol):
    """The interface every feature set implements (see the module docstring)."""

    def value(self, m: Measurement, g: Goal) -> np.ndarray: ...

    def desired(self, g: Goal) -> np.ndarray: ...

    def error(self, s, s_star) -> np.ndarray: ...

    def interaction(self, s, depth) -> np.ndarray: ...

    def depth(self, m: Measurement, g: Goal): ...

    def desired_depth(self, m: Measurement, g: Goal): ...

    def constant_depth(self, depth, value: float): ...


def estimated_interaction(feature_set: FeatureSet, s, depth, s_star, depth_star, depth_mode: DepthMode,
                          constant_depth: float | None = None) -> np.ndarray:
    """``L_hat`` of a feature set for a depth mode: ``L(s, Z)``, ``L(s*, Z*)``, their mean, or
    ``L(s, Z_c)`` with the assumed depth ``Z_c`` (``constant_depth``, m)."""
    depth_mode = DepthMode(depth_mode)
    if depth_mode is DepthMode.CURRENT:
        return feature_set.interaction(s, depth)
    if depth_mode is DepthMode.DESIRED:
        return feature_set.interaction(s_star, depth_star)
    if depth_mode is DepthMode.MEAN:
        return 0.5 * (feature_set.interaction(s, depth) + feature_set.interaction(s_star, depth_star))
    return feature_set.interaction(s, feature_set.constant_depth(depth, constant_depth))


def pseudo_inverse_twist(feature_set: FeatureSet, m: Measurement, g: Goal, gain: float,
                         depth_mode: DepthMode = DepthMode.CURRENT,
                         pseudo_inverse: PseudoInverse = PseudoInverse.PLAIN, damping: float = 0.0,
                         constant_depth: float | None = None):
    """``(v, condition)``: the generic law ``v = -gain L_hat^+ e`` on a feature set (before any
    saturation), and cond(L_hat) (NaN for AutoDiffXd inputs)."""
    s = feature_set.value(m, g)
    s_star = feature_set.desired(g)
    e = feature_set.error(s, s_star)
    L_hat = estimated_interaction(feature_set, s, feature_set.depth(m, g), s_star, feature_set.desired_depth(m, g),
                                  depth_mode, constant_depth)
    direction, condition = pseudo_inverse_apply(L_hat, e, pseudo_inverse, damping)
    return -gain * direction, condition


def condition_number(L) -> float:
    """``sigma_max / sigma_min`` of a float matrix (inf when singular); NaN for AutoDiffXd."""
    if L.dtype == object:
        return float("nan")
    sigma = dgesdd(L, compute_uv=0)[1]
    return float(sigma[0] / sigma[-1]) if sigma[-1] > 0 else float("inf")


def values(a) -> np.ndarray:
    """Float values of a float or AutoDiffXd array (derivatives dropped)."""
    a = np.asarray(a)
    if a.dtype != object:
        return a
    return np.array([v.value() if hasattr(v, "value") else float(v) for v in a.reshape(-1)]).reshape(a.shape)
