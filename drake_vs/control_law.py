"""The image-based visual servoing law ``v = -lambda L^+ (s - s*)`` as a plain function, and its
tracking form with feed-forward ``v = L^+ (xi_dot - lambda (s - xi))`` (seed 001 section 6.5).

Everything is in normalized image coordinates and the camera frame C: features
``s = (x0, y0, x1, y1, ...)``, depths Z (m), and the output camera twist ``[v; w]``
(m/s, rad/s) expressed in C.

Depth modes (ViSP's ``vpServo::CURRENT / DESIRED / MEAN``):

* ``current``: ``L_hat = L(s, Z)``, the interaction matrix at the current features and depths;
* ``desired``: ``L_hat = L(s*, Z*)``, constant, at the desired features and depths;
* ``mean``:    ``L_hat = (L(s, Z) + L(s*, Z*)) / 2``;
* ``constant``: ``L_hat = L(s, Z_c)`` with one assumed depth ``Z_c`` for every point (no
  depth measurement; Corke's ``IBVS(depth=Z_c)``).

Pseudo-inverses: ``plain`` is the Moore-Penrose inverse; ``damped`` is
``(L^T L + mu^2 I)^-1 L^T``, bounded near singularities at the price of a bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from pydrake.math import inv

from drake_vs._lapack import dgesdd as _dgesdd  # direct LAPACK (scipy's): see pseudo_inverse_apply
from drake_vs.interaction import interaction_matrix_from_features

#: Fewest features for which a 6-DOF point-based law is defined.
MIN_FEATURES = 3


class DepthMode(str, Enum):
    CURRENT = "current"
    DESIRED = "desired"
    MEAN = "mean"
    CONSTANT = "constant"


class PseudoInverse(str, Enum):
    PLAIN = "plain"
    DAMPED = "damped"


class SingularInteractionMatrixError(ArithmeticError):
    """The interaction matrix has lost rank, so the IBVS law is undefined."""


class LawParameterError(ValueError):
    """A control-law parameter out of its range; ``parameter`` names it (a scenario's
    controller section maps it to its field)."""

    def __init__(self, owner: str, parameter: str, message: str):
        super().__init__(f"{owner}.{parameter}: {message}")
        self.parameter = parameter
        self.message = message


def _enum_member(enum, value, owner: str, parameter: str, what: str):
    try:
        return enum(value)
    except ValueError:
        raise LawParameterError(owner, parameter, f"unknown {what}'{value}'; expected one of "
                                f"{[m.value for m in enum]}") from None


@dataclass(frozen=True)
class IbvsParameters:
    """Parameters of the IBVS law, checked here once (a scenario's ``controller`` section
    builds them and reports a bad value under its field name).

    Attributes:
        gain: lambda (1/s), > 0.
        depth_mode: which interaction matrix to invert (current / desired / mean / constant).
        constant_depth: the assumed depth (m) of the ``constant`` mode.
        pseudo_inverse: ``plain`` (Moore-Penrose) or ``damped``.
        damping: mu of the damped pseudo-inverse (dimensionless, >= 0).
        max_linear_speed: bound on |v| (m/s) or None.
        max_angular_speed: bound on |w| (rad/s) or None.
        period: 0 for the continuous law, else the sample period T (s).
    """

    gain: float
    depth_mode: DepthMode = DepthMode.CURRENT
    pseudo_inverse: PseudoInverse = PseudoInverse.PLAIN
    damping: float = 0.0
    max_linear_speed: float | None = None
    max_angular_speed: float | None = None
    period: float = 0.0
    constant_depth: float | None = None

    def __post_init__(self):
        owner = type(self).__name__
        if not self.gain > 0:
            raise LawParameterError(owner, "gain", f"must be positive (lambda, 1/s), got {self.gain}")
        object.__setattr__(self, "depth_mode", _enum_member(DepthMode, self.depth_mode, owner, "depth_mode",
                                                            "depth mode "))
        object.__setattr__(self, "pseudo_inverse", _enum_member(PseudoInverse, self.pseudo_inverse, owner,
                                                                "pseudo_inverse", ""))
        if self.depth_mode is DepthMode.CONSTANT and not (self.constant_depth is not None and self.constant_depth > 0):
            raise LawParameterError(owner, "constant_depth", "depth 'constant' needs a positive assumed depth in "
                                    f"metres, got {self.constant_depth}")
        if not self.period >= 0:
            raise LawParameterError(owner, "period", "must be 0 (continuous) or a positive sample time in s, got "
                                    f"{self.period}")
        if not self.damping >= 0:
            raise LawParameterError(owner, "damping", f"must be >= 0, got {self.damping}")
        for name in ("max_linear_speed", "max_angular_speed"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise LawParameterError(owner, name, f"must be positive or omitted, got {value}")

    @property
    def sampled(self) -> bool:
        return self.period > 0


def estimated_interaction_matrix(s, Z, s_desired, Z_desired, depth_mode: DepthMode,
                                 constant_depth: float | None = None):
    """The interaction matrix ``L_hat`` the controller inverts, for a depth mode
    (``constant_depth`` in metres is used by the ``constant`` mode only)."""
    if not isinstance(depth_mode, DepthMode):
        depth_mode = DepthMode(depth_mode)
    if depth_mode is DepthMode.CURRENT:
        return interaction_matrix_from_features(s, Z)
    if depth_mode is DepthMode.CONSTANT:  # IbvsParameters checks constant_depth
        return interaction_matrix_from_features(s, np.full(len(Z), constant_depth))
    L_desired = interaction_matrix_from_features(s_desired, Z_desired)
    if depth_mode is DepthMode.DESIRED:
        return L_desired
    if depth_mode is DepthMode.MEAN:
        return 0.5 * (interaction_matrix_from_features(s, Z) + L_desired)
    raise ValueError(f"unknown depth mode {depth_mode!r}; expected one of {[m.value for m in DepthMode]}")


def pseudo_inverse_apply(L, e, kind: PseudoInverse = PseudoInverse.PLAIN, damping: float = 0.0):
    """``(L^+ e, condition_number)`` for a 2N x 6 matrix L and a 2N vector e.

    Float inputs use one LAPACK SVD (``dgesdd``, called directly: on these tiny matrices
    NumPy's wrappers cost 2-3 times more than the factorization).  ``plain`` is the
    Moore-Penrose inverse, dropping singular values below ``max(shape) * eps * sigma_max``
    like ``numpy.linalg.pinv``; ``damped`` weights each singular direction by
    ``sigma / (sigma^2 + damping^2)``.  The condition number is ``sigma_max / sigma_min``
    over the min(2N, 6) singular values (inf when rank-deficient).

    ``dtype=object`` inputs (AutoDiffXd) use the normal equations
    ``(L^T L + damping^2 I)^-1 L^T e`` (full column rank needed) and return a NaN condition.
    """
    if not isinstance(kind, PseudoInverse):
        kind = PseudoInverse(kind)
    if L.dtype == object or e.dtype == object:
        LtL = L.T @ L
        if kind == PseudoInverse.DAMPED:
            LtL = LtL + (damping * damping) * np.eye(L.shape[1])
        return inv(LtL) @ (L.T @ e), float("nan")
    u, sigma, vt, info = _dgesdd(L, full_matrices=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"SVD of the interaction matrix did not converge (LAPACK info {info})")
    largest, smallest = float(sigma[0]), float(sigma[-1])
    condition = largest / smallest if smallest > 0 else float("inf")
    if kind is PseudoInverse.DAMPED:
        return np.dot(np.dot(e, u) * (sigma / (sigma * sigma + damping * damping)), vt), condition
    cutoff = max(L.shape) * _EPS * largest
    if smallest > cutoff:
        return np.dot(np.dot(e, u) / sigma, vt), condition
    keep = sigma > cutoff
    return np.dot(np.dot(e, u) * np.where(keep, 1.0 / np.where(keep, sigma, 1.0), 0.0), vt), condition


_EPS = np.finfo(float).eps


def saturate_twist(V_C, max_linear_speed: float | None, max_angular_speed: float | None):
    """Scale the whole camera twist ``V_C = [v; w]`` by one factor (keeping its direction in
    R^6) so that ``|v| <= max_linear_speed`` and ``|w| <= max_angular_speed`` (``None``: no bound)."""
    twist = V_C
    if max_linear_speed is None and max_angular_speed is None:
        return twist
    if np.asarray(twist).dtype == object:  # AutoDiffXd (Linearize): the same factor, differentiated
        return _saturate_autodiff(np.asarray(twist), max_linear_speed, max_angular_speed)
    factor = 1.0
    # |v| and |w| summed in a fixed order (BLAS's dot may fuse multiply-adds): the compiled law
    # computes the same bits.
    vx, vy, vz, wx, wy, wz = (float(entry) for entry in twist)
    if max_linear_speed is not None:
        n = math.sqrt(vx * vx + vy * vy + vz * vz)
        if n > max_linear_speed:
            factor = min(factor, max_linear_speed / n)
    if max_angular_speed is not None:
        n = math.sqrt(wx * wx + wy * wy + wz * wz)
        if n > max_angular_speed:
            factor = min(factor, max_angular_speed / n)
    return twist * factor if factor < 1.0 else twist


def _saturate_autodiff(twist: np.ndarray, max_linear_speed: float | None, max_angular_speed: float | None):
    """:func:`saturate_twist` for AutoDiffXd entries: the binding bound is chosen on the values,
    and the factor ``bound / |part|`` keeps its derivatives (the saturated law's Jacobian)."""
    from pydrake.math import sqrt as ad_sqrt

    best, factor = 1.0, None
    for part, bound in ((twist[:3], max_linear_speed), (twist[3:], max_angular_speed)):
        if bound is None:
            continue
        n = float(np.linalg.norm([entry.value() for entry in part]))
        if n > bound and bound / n < best:
            best, factor = bound / n, bound / ad_sqrt(sum(entry * entry for entry in part))
    return twist if factor is None else twist * factor


def ibvs_twist(
    s,
    Z,
    s_desired,
    Z_desired,
    gain: float,
    depth_mode: DepthMode = DepthMode.CURRENT,
    pseudo_inverse: PseudoInverse = PseudoInverse.PLAIN,
    damping: float = 0.0,
    max_linear_speed: float | None = None,
    max_angular_speed: float | None = None,
    constant_depth: float | None = None,
    feature_velocity=None,
):
    """Camera twist ``[v; w]`` (in C) of the IBVS law ``-gain * L_hat^+ (s - s*)``, or with a
    feed-forward ``feature_velocity`` the tracking law of seed 001 section 6.5,
    ``L_hat^+ (xi_dot - gain (s - xi))`` (``s_desired`` is then xi(t)).

    Args:
        s, s_desired: (2N,) current and desired normalized features.
        Z, Z_desired: (N,) current and desired depths (m).
        gain: lambda (1/s), positive.
        constant_depth: the assumed depth (m) of the ``constant`` depth mode.
        feature_velocity: None, or (2N,) xi_dot, the desired features' rate (normalized
            coordinates per second).  It is applied as ``L_hat^+ xi_dot`` added to
            ``-gain L_hat^+ e`` before the saturation, so a zero feed-forward gives the
            regulating law's twist bit for bit.

    Returns:
        ``(V_C, condition_number)``: the (saturated) camera twist ``[v; w]`` of C relative to
        the target, expressed in C (m/s, rad/s), and cond(L_hat).
    """
    e = s - s_desired if isinstance(s, np.ndarray) else np.asarray(s) - np.asarray(s_desired)
    L_hat = estimated_interaction_matrix(s, Z, s_desired, Z_desired, depth_mode, constant_depth)
    direction, condition = pseudo_inverse_apply(L_hat, e, pseudo_inverse, damping)
    twist = -gain * direction
    if feature_velocity is not None:
        twist = twist + pseudo_inverse_apply(L_hat, np.asarray(feature_velocity), pseudo_inverse, damping)[0]
    return saturate_twist(twist, max_linear_speed, max_angular_speed), condition
