"""The continuous IBVS closed loop of the free camera in 6-D pose-error coordinates: exact
(rational) vector field and its Taylor polynomial.

Frames: O the target, C the camera, C* the camera at the goal (``X_C*O = X_CO_desired``).  The
pose error is the camera's pose in the goal camera frame, ``X_C*C = X_C*O X_CO^-1 = (R, t)``,
and its coordinates are

    x = (t / d, theta_u(R))        (dimensionless, radians)

with ``d`` a length scale (m; by default the distance from the goal camera to the target
origin), so a depth error of 10 % and a rotation of 0.1 rad weigh alike.  Theta-u is a chart of
SO(3) valid for rotation angles below pi; ``x = 0`` is the goal.

The camera moves with the body twist ``[v; w]`` (in C): ``dR/dt = R [w]x`` and ``dt/dt = R v``,
hence ``d(t/d)/dt = R v / d`` and ``d(theta u)/dt = J_r^-1(theta u) w`` with the SO(3) right
Jacobian inverse.  The target points in the camera are ``p_CP = R^T (p_C*P - t)`` and the law is
``[v; w] = -lambda L_hat^+ (s - s*)`` (:mod:`drake_vs.control_law`), with ``L_hat`` at the current,
desired or mean depths (or a constant assumed depth).

:meth:`IbvsErrorDynamics.vector_field` evaluates ``dx/dt`` exactly (vectorized over points);
:meth:`IbvsErrorDynamics.taylor_model` gives its Taylor polynomial at the goal to any degree by
truncated power-series arithmetic (:mod:`drake_vs.analysis.taylor`), the pseudo-inverse
``(L_hat^T L_hat)^-1 L_hat^T`` included.  Its linear part is ``D (-lambda L_hat^+ L*) D^-1`` with
``D = diag(I/d, I)``: the closed form of :mod:`drake_vs.analysis.linearization` in these units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from scipy.spatial.transform import Rotation

from drake_vs.analysis.taylor import (
    JetSpace,
    exp_coefficients,
    matrix_power_series,
    right_jacobian_inverse_coefficients,
    skew_jet,
)
from drake_vs.control_law import DepthMode, estimated_interaction_matrix
from drake_vs.interaction import interaction_matrix_from_features, interaction_rows


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class TaylorModel:
    """``dx/dt ~ F(x)``: the degree-``degree`` Taylor polynomial of the closed loop at the goal.

    Attributes:
        space: the monomial basis (:class:`~drake_vs.analysis.taylor.JetSpace`, 6 variables).
        coefficients: (6, M) coefficients of each component of ``dx/dt``.
    """

    space: JetSpace
    coefficients: np.ndarray

    @property
    def degree(self) -> int:
        return self.space.degree

    @property
    def A(self) -> np.ndarray:
        """(6, 6) Jacobian at the goal (the linear part)."""
        return self.space.linear_part(self.coefficients)

    def __call__(self, x) -> np.ndarray:
        """(K, 6) model ``dx/dt`` at the points ``x`` (K, 6)."""
        return self.space.evaluate(self.coefficients, x)


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class IbvsErrorDynamics:
    """The closed loop ``dx/dt = f(x)`` of the free camera under continuous IBVS.

    Attributes:
        p_OP: (N, 3) target points in the target frame O (m).
        X_CO_desired: the goal pose of the target in the camera (``cMo*``).
        gain: lambda (1/s).
        depth_mode: ``current``, ``desired``, ``mean`` or ``constant``.
        constant_depth: the assumed depth (m) of the ``constant`` mode.
        length_scale: d (m) of the translation coordinates; None: ``|p_C*O|``.
    """

    p_OP: np.ndarray
    X_CO_desired: RigidTransform
    gain: float
    depth_mode: str = "current"
    constant_depth: float | None = None
    length_scale: float | None = None
    p_CstarP: np.ndarray = field(init=False, repr=False)
    s_star: np.ndarray = field(init=False, repr=False)
    Z_star: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        p_OP = np.asarray(self.p_OP, dtype=float)
        if p_OP.ndim != 2 or p_OP.shape[1] != 3 or len(p_OP) < 3:
            raise ValueError(f"p_OP: expected an (N, 3) array of N >= 3 target points, got shape {p_OP.shape}")
        if not self.gain > 0:
            raise ValueError(f"gain: the IBVS gain must be positive, got {self.gain}")
        mode = DepthMode(self.depth_mode).value
        if mode == DepthMode.CONSTANT.value and not (self.constant_depth is not None and self.constant_depth > 0):
            raise ValueError(f"constant_depth: depth mode 'constant' needs a positive depth (m), got {self.constant_depth}")
        p = self.X_CO_desired.multiply(p_OP.T).T
        if np.any(p[:, 2] <= 0):
            raise ValueError(f"X_CO_desired: target points behind the camera at the goal (Z = {p[:, 2]})")
        d = self.length_scale if self.length_scale is not None else float(np.linalg.norm(self.X_CO_desired.translation()))
        if not d > 0:
            raise ValueError(f"length_scale: must be positive, got {d}")
        object.__setattr__(self, "p_OP", p_OP)
        object.__setattr__(self, "depth_mode", mode)
        object.__setattr__(self, "length_scale", float(d))
        object.__setattr__(self, "p_CstarP", p)
        object.__setattr__(self, "s_star", (p[:, :2] / p[:, 2:]).reshape(-1))
        object.__setattr__(self, "Z_star", p[:, 2].copy())

    # ------------------------------------------------------------------ geometry

    @property
    def L_star(self) -> np.ndarray:
        return interaction_matrix_from_features(self.s_star, self.Z_star)

    @property
    def L_hat_star(self) -> np.ndarray:
        return estimated_interaction_matrix(self.s_star, self.Z_star, self.s_star, self.Z_star,
                                            DepthMode(self.depth_mode), self.constant_depth)

    @property
    def A_closed_form(self) -> np.ndarray:
        """``D (-lambda L_hat^+ L*) D^-1``, ``D = diag(I/d, I)``: the linearization at the goal."""
        D = np.diag([1 / self.length_scale] * 3 + [1.0] * 3)
        return D @ (-self.gain * np.linalg.pinv(self.L_hat_star) @ self.L_star) @ np.linalg.inv(D)

    def coordinates(self, R_CO, p_CO) -> np.ndarray:
        """(K, 6) coordinates x of the poses ``X_CO = (R_CO, p_CO)`` ((K, 3, 3), (K, 3))."""
        R_CO = np.asarray(R_CO, dtype=float).reshape(-1, 3, 3)
        p_CO = np.asarray(p_CO, dtype=float).reshape(-1, 3)
        R_star = self.X_CO_desired.rotation().matrix()
        R = np.einsum("ij,kjl->kil", R_star, np.transpose(R_CO, (0, 2, 1)))  # R_C*C = R_C*O R_OC
        t = self.X_CO_desired.translation()[None, :] - np.einsum("kij,kj->ki", R, p_CO)
        r = Rotation.from_matrix(R).as_rotvec()  # theta-u, angle in [0, pi]
        return np.concatenate([t / self.length_scale, r], axis=1)

    def coordinates_of_transforms(self, X_COs) -> np.ndarray:
        """(K, 6) coordinates of a sequence of RigidTransforms ``X_CO``."""
        X_COs = list(X_COs)
        return self.coordinates([X.rotation().matrix() for X in X_COs], [X.translation() for X in X_COs])

    def X_CO(self, x) -> RigidTransform:
        """The pose ``X_CO`` at the coordinates x (6,)."""
        x = np.asarray(x, dtype=float)
        R = rodrigues(x[None, 3:])[0]
        R_star = self.X_CO_desired.rotation().matrix()
        return RigidTransform(_orthonormal(R.T @ R_star),
                              R.T @ (self.X_CO_desired.translation() - self.length_scale * x[:3]))

    def points_in_camera(self, x) -> np.ndarray:
        """(K, N, 3): ``p_CP = R^T (p_C*P - t)`` at the points x (K, 6)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        return self._points_in_camera(x, rodrigues(x[:, 3:]))

    def _points_in_camera(self, x, R) -> np.ndarray:
        q = self.p_CstarP[None, :, :] - self.length_scale * x[:, None, :3]
        return q @ R  # row n: (R^T q_n)^T

    # ------------------------------------------------------------------ dynamics

    def vector_field(self, x) -> np.ndarray:
        """(K, 6) exact ``dx/dt`` at the points x (K, 6); rows are NaN where the loop is undefined
        there (a point at or behind the camera, a rotation of pi or more, a singular ``L_hat``)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        R = rodrigues(x[:, 3:])
        p = self._points_in_camera(x, R)
        Z = p[..., 2]
        valid = np.all(Z > 1e-9, axis=1) & (np.linalg.norm(x[:, 3:], axis=1) < np.pi)
        Z = np.where(valid[:, None], Z, 1.0)
        xn, yn = p[..., 0] / Z, p[..., 1] / Z
        K, N = Z.shape
        L = interaction_rows(xn, yn, Z).reshape(K, 2 * N, 6)
        mode = DepthMode(self.depth_mode)
        if mode is DepthMode.CURRENT:
            L_hat = L
        elif mode is DepthMode.DESIRED:
            L_hat = np.broadcast_to(self.L_star, L.shape)
        elif mode is DepthMode.MEAN:
            L_hat = 0.5 * (L + self.L_star)
        else:
            L_hat = interaction_rows(xn, yn, np.full_like(Z, self.constant_depth)).reshape(K, 2 * N, 6)
        e = np.stack([xn, yn], axis=-1).reshape(K, 2 * N) - self.s_star
        # Full column rank: L_hat^+ e solves the normal equations (a batched 6 x 6 solve costs a
        # tenth of a batched SVD); rank is judged from the eigenvalues of L_hat^T L_hat.
        L_hat_T = np.swapaxes(L_hat, 1, 2)
        M = L_hat_T @ L_hat
        eig = np.linalg.eigvalsh(M)
        valid &= eig[:, 0] > 1e-12 * eig[:, -1]
        M[~valid] = np.eye(6)
        twist = -self.gain * np.linalg.solve(M, L_hat_T @ e[..., None])[..., 0]
        out = np.concatenate([(R @ twist[:, :3, None])[..., 0] / self.length_scale,
                              (right_jacobian_inverse(x[:, 3:]) @ twist[:, 3:, None])[..., 0]], axis=1)
        out[~valid] = np.nan
        return out

    def taylor_model(self, degree: int = 3) -> TaylorModel:
        """The degree-``degree`` Taylor polynomial of :meth:`vector_field` at the goal."""
        space = JetSpace(6, degree)
        X = space.variables()
        tau, r = X[:3], X[3:]
        S = skew_jet(space, r)
        R = matrix_power_series(space, exp_coefficients(degree), S)
        q = space.constant(self.p_CstarP) - self.length_scale * tau[None, :, :]      # (N, 3, M)
        p = space.matmul(q, R)                                                       # rows (R^T q_i)^T
        inv_z = space.reciprocal(p[:, 2])
        xn, yn = space.mul(p[:, 0], inv_z), space.mul(p[:, 1], inv_z)
        L = _interaction_jets(space, xn, yn, inv_z)
        mode = DepthMode(self.depth_mode)
        if mode is DepthMode.DESIRED:
            L_hat = space.constant(self.L_star)
        elif mode is DepthMode.MEAN:
            L_hat = 0.5 * (L + space.constant(self.L_star))
        elif mode is DepthMode.CONSTANT:
            L_hat = _interaction_jets(space, xn, yn, space.constant(np.full(len(xn), 1.0 / self.constant_depth)))
        else:
            L_hat = L
        e = np.stack([xn, yn], axis=1).reshape(-1, space.size) - space.constant(self.s_star)
        L_hat_T = np.transpose(L_hat, (1, 0, 2))
        twist = -self.gain * space.matmul(space.inverse(space.matmul(L_hat_T, L_hat)),
                                          space.matmul(L_hat_T, e[:, None, :]))[:, 0]
        dtau = space.matmul(R, twist[:3, None, :])[:, 0] / self.length_scale
        J_inv = matrix_power_series(space, right_jacobian_inverse_coefficients(degree), S)
        dr = space.matmul(J_inv, twist[3:, None, :])[:, 0]
        return TaylorModel(space, np.concatenate([dtau, dr], axis=0))


def _interaction_jets(space: JetSpace, xn, yn, inv_z) -> np.ndarray:
    """(2N, 6, M) interaction matrix of jets (rows x0, y0, x1, ...)."""
    one = space.constant(np.ones(len(xn)))
    xy = space.mul(xn, yn)
    row_x = [-inv_z, 0 * inv_z, space.mul(xn, inv_z), xy, -(one + space.mul(xn, xn)), yn]
    row_y = [0 * inv_z, -inv_z, space.mul(yn, inv_z), one + space.mul(yn, yn), -xy, -xn]
    return np.stack([np.stack(row_x, axis=1), np.stack(row_y, axis=1)], axis=1).reshape(-1, 6, space.size)


def _batched_skew(r) -> np.ndarray:
    zero = np.zeros(len(r))
    return np.stack([np.stack([zero, -r[:, 2], r[:, 1]], -1), np.stack([r[:, 2], zero, -r[:, 0]], -1),
                     np.stack([-r[:, 1], r[:, 0], zero], -1)], axis=1)


def rodrigues(r) -> np.ndarray:
    """(K, 3, 3) ``exp([r]x)`` of theta-u vectors r (K, 3)."""
    r = np.asarray(r, dtype=float).reshape(-1, 3)
    theta = np.linalg.norm(r, axis=1)
    small = theta < 1e-6
    th = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6, np.sin(th) / th)
    b = np.where(small, 0.5 - theta**2 / 24, (1.0 - np.cos(th)) / th**2)
    S = _batched_skew(r)
    return np.eye(3) + a[:, None, None] * S + b[:, None, None] * (S @ S)


def right_jacobian_inverse(r) -> np.ndarray:
    """(K, 3, 3) ``J_r^-1(r) = I + [r]x/2 + (1/theta^2 - (1 + cos theta)/(2 theta sin theta)) [r]x^2``:
    ``d(theta u)/dt = J_r^-1 w`` for ``dR/dt = R [w]x`` (angles below pi)."""
    r = np.asarray(r, dtype=float).reshape(-1, 3)
    theta = np.linalg.norm(r, axis=1)
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(small, 1.0 / 12 + theta**2 / 720, 1.0 / th**2 - (1 + np.cos(th)) / (2 * th * np.sin(th)))
    S = _batched_skew(r)
    return np.eye(3) + 0.5 * S + c[:, None, None] * (S @ S)


def _orthonormal(R) -> np.ndarray:
    from pydrake.math import RotationMatrix

    u, _, vt = np.linalg.svd(R)
    return RotationMatrix(u @ vt)
