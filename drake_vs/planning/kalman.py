"""Rauch-Tung-Striebel smoothing of M demonstrations into one reference (seed 001 section 6.4.4).

The observation at step k stacks the same quantity (a feature's (u, v), the object's position,
its twist) from all M demonstrations: ``y_k = [h; ...; h] x_k + noise`` with measurement
covariance ``r I`` (the seed's scalar x identity).  Two state models per coordinate:

* ``random_walk`` (the notes' minimal [R] model): ``x_{k+1} = x_k + w``, ``Q = q`` (the seed's
  scalar x identity over the coordinates);
* ``constant_velocity``: state (value, rate), ``x_{k+1} = [[1, dt], [0, 1]] x_k + w`` with the
  exact discretization of white acceleration noise of intensity q,
  ``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``.  A random walk lags a ramp near the ends of the
  record (where the smoother is one-sided) by about ``slope * (1 - g) / g`` with g its gain; a
  demonstration that ends while still moving would get a biased goal.  This model does not
  (docs/planning.md gives the figures).

With scalar covariances and every coordinate observed the same way, the coordinates are
independent and share one covariance recursion, and stacking M equal observations of
variance r is the same as observing their mean with variance r/M (Woodbury).  So the
recursion runs once on s x s matrices (s = 1 or 2) and the means of all coordinates (every
feature, every axis) are updated together as arrays: one smoother per feature as the seed
has, vectorized.  The prior is ``x_0 ~ N([mean of y_0; 0], diag(100 r/M, 100 r/(M dt^2)))``,
weaker than one frame's data.  Tests check the result against the batch least-squares
solution of the same model (which the RTS smoother equals) to 1e-9.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MODELS = ("random_walk", "constant_velocity")
PRIOR_SCALE = 100.0


@dataclass(frozen=True)
class SmootherModel:
    """A smoother's model: ``kind`` in :data:`MODELS`, process noise q and measurement noise r
    (variances in the quantity's units: q per step for a random walk, an acceleration
    intensity per second^3 for constant velocity)."""

    kind: str = "constant_velocity"
    process_noise: float = 1.0
    measurement_noise: float = 1.0

    def __post_init__(self):
        if self.kind not in MODELS:
            raise ValueError(f"smoother model '{self.kind}' is not one of {', '.join(MODELS)}")
        for name in ("process_noise", "measurement_noise"):
            if not getattr(self, name) > 0:
                raise ValueError(f"smoother {name} must be a positive variance, got {getattr(self, name)}")

    def matrices(self, dt: float):
        """``(F, h, Q)``: transition (s x s), observation row (s,), process covariance (s x s)."""
        q = self.process_noise
        if self.kind == "random_walk":
            return np.eye(1), np.ones(1), np.array([[q]])
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Q = q * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
        return F, np.array([1.0, 0.0]), Q

    def prior(self, y0_mean: np.ndarray, num_observations: int, dt: float):
        """``(m0, P0)``: prior mean (s, D) and covariance (s x s) of the first state."""
        r = self.measurement_noise / num_observations
        s = 1 if self.kind == "random_walk" else 2
        m0 = np.zeros((s,) + y0_mean.shape)
        m0[0] = y0_mean
        P0 = PRIOR_SCALE * r * np.diag([1.0, 1.0 / dt**2][:s])
        return m0, P0


@dataclass(frozen=True)
class Smoothed:
    """Smoother output: ``mean`` (K, ...) the smoothed values, ``rate`` (K, ...) their rates
    (constant-velocity model, else None), ``variance`` (K,) the smoothed variance of a value
    (the same for every coordinate)."""

    mean: np.ndarray
    rate: np.ndarray | None
    variance: np.ndarray


def rts_smooth(observations, model: SmootherModel, dt: float, prior=None) -> Smoothed:
    """Smooth ``observations`` (M, K, ...) of one quantity from M demonstrations.

    Returns the smoothed mean over the trailing shape (e.g. (K, N, 2) for features).
    ``prior`` = ``(m0, P0)`` overrides :meth:`SmootherModel.prior`.
    """
    y = np.asarray(observations, dtype=float)
    M, K = y.shape[:2]
    shape = y.shape[2:]
    y_bar = y.mean(axis=0).reshape(K, -1)          # (K, D): M observations of variance r = their mean, r/M
    r = model.measurement_noise / M
    F, h, Q = model.matrices(dt)
    m0, P0 = prior if prior is not None else model.prior(y_bar[0], M, dt)
    m0 = np.asarray(m0, dtype=float).reshape(len(h), -1)
    s = len(h)
    m_f = np.empty((K, s, y_bar.shape[1]))        # filtered means
    P_f = np.empty((K, s, s))
    P_p = np.empty((K, s, s))                      # predicted covariances
    m_pred, P_pred = m0, np.asarray(P0, dtype=float)
    for k in range(K):
        if k:
            m_pred = F @ m_f[k - 1]
            P_pred = F @ P_f[k - 1] @ F.T + Q
        P_p[k] = P_pred
        Ph = P_pred @ h
        gain = Ph / (h @ Ph + r)                    # (s,)
        m_f[k] = m_pred + np.outer(gain, y_bar[k] - h @ m_pred)
        P_f[k] = P_pred - np.outer(gain, Ph)
    m_s = m_f.copy()
    P_s = P_f.copy()
    for k in range(K - 2, -1, -1):
        G = P_f[k] @ F.T @ np.linalg.inv(P_p[k + 1])
        m_s[k] = m_f[k] + G @ (m_s[k + 1] - F @ m_f[k])
        P_s[k] = P_f[k] + G @ (P_s[k + 1] - P_p[k + 1]) @ G.T
    mean = m_s[:, 0].reshape((K,) + shape)
    rate = m_s[:, 1].reshape((K,) + shape) if s == 2 else None
    return Smoothed(mean=mean, rate=rate, variance=P_s[:, 0, 0].copy())
