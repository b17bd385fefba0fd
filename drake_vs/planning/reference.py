"""The reference a plan follows: Kalman-smoothed features, object positions and twists, and the
demonstrated envelopes around them (seed 001 sections 6.4.4 and 6.4.5, constraints I-2, C-2).

Envelope (eqs. 6.17-6.20 and 6.25-6.28): at each step, the M demonstrated samples of a
quantity (a feature's (u, v), the object's position) have a covariance whose eigenvectors
(rows of ``E``) are the principal directions of the demonstrations' spread.  A value ``x`` is
inside the envelope when every coordinate of ``eta = E (x - x_ref)`` lies between the smallest
and largest of ``E (x_m - x_ref)`` over the demonstrations m (per coordinate, as the seed's
min/max "performed separately"), optionally widened by a margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_vs.planning.config import PlanningConfig
from drake_vs.planning.kalman import rts_smooth
from drake_vs.planning.preprocess import AlignedDemonstrations


@dataclass(frozen=True)
class Envelope:
    """Principal-axes bounds over K steps of G groups of d coordinates.

    Attributes:
        E: (K, G, d, d) rotations; row i of ``E[k, g]`` is principal direction i.
        lower, upper: (K, G, d) bounds on ``E (x - x_ref)``.
    """

    E: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def coordinates(self, x, x_ref) -> np.ndarray:
        """``eta = E (x - x_ref)`` for x, x_ref of shape (K, G, d)."""
        return np.einsum("kgij,kgj->kgi", self.E, np.asarray(x) - np.asarray(x_ref))

    def excess(self, x, x_ref) -> np.ndarray:
        """(K, G, d) how far each coordinate of eta lies outside [lower, upper] (0 inside)."""
        eta = self.coordinates(x, x_ref)
        return np.maximum(0.0, np.maximum(self.lower - eta, eta - self.upper))


def principal_envelope(samples: np.ndarray, reference: np.ndarray, margin: float = 0.0) -> Envelope:
    """Envelope of ``samples`` (M, K, G, d) around ``reference`` (K, G, d)."""
    samples = np.asarray(samples, dtype=float)
    centred = samples - samples.mean(axis=0)
    covariance = np.einsum("mkgi,mkgj->kgij", centred, centred) / max(len(samples), 1)
    _, V = np.linalg.eigh(covariance)                 # columns: eigenvectors
    E = np.swapaxes(V, -1, -2)
    eta = np.einsum("kgij,mkgj->mkgi", E, samples - reference)
    return Envelope(E=E, lower=eta.min(axis=0) - margin, upper=eta.max(axis=0) + margin)


@dataclass(frozen=True)
class Reference:
    """What the SOCP tracks, on the aligned time axis.

    Attributes:
        t: (K,) times (s); ``period`` dt (s).
        features: (K, N, 2) smoothed feature pixels r_ref.
        p_CO: (K, 3) smoothed object positions (m).
        twists: (K, 6) smoothed object twists ``[upsilon; omega]`` in C (m/s, rad/s).
        feature_envelope: I-2 (G = N features, d = 2).
        position_envelope: C-2 (G = 1, d = 3).
        X_CO_start: the demonstrations' mean start pose (chordal mean of the rotations).
        aligned: the preprocessed demonstrations it was made from.
    """

    t: np.ndarray
    period: float
    features: np.ndarray
    p_CO: np.ndarray
    twists: np.ndarray
    feature_envelope: Envelope
    position_envelope: Envelope
    X_CO_start: RigidTransform
    aligned: AlignedDemonstrations

    @property
    def num_steps(self) -> int:
        return len(self.t)


def mean_rotation(R: np.ndarray) -> np.ndarray:
    """Chordal L2 mean of rotations (M, 3, 3): the rotation nearest to their sum."""
    U, _, Vt = np.linalg.svd(R.sum(axis=0))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def make_reference(aligned: AlignedDemonstrations, config: PlanningConfig) -> Reference:
    """Smooth the aligned demonstrations and build the envelopes."""
    if not aligned.has_pose:
        raise ValueError("planning needs the object's pose in every demonstration (p_CO and theta_u_CO "
                         "columns), or estimated from the features (drake_vs.planning.pose_estimation.with_estimated_poses)")
    dt = aligned.period
    features = rts_smooth(aligned.features, config.feature_smoother.model(), dt).mean
    p_CO = rts_smooth(aligned.p_CO, config.position_smoother.model(), dt).mean
    twists = rts_smooth(aligned.twists, config.velocity_smoother.model(), dt).mean
    feature_envelope = principal_envelope(aligned.features, features, config.envelope_margin_px)
    position_envelope = principal_envelope(aligned.p_CO[:, :, None, :], p_CO[:, None, :], config.envelope_margin_m)
    X_CO_start = RigidTransform(RotationMatrix(mean_rotation(aligned.R_CO[:, 0])), p_CO[0])
    return Reference(t=aligned.t, period=dt, features=features, p_CO=p_CO, twists=twists,
                     feature_envelope=feature_envelope, position_envelope=position_envelope,
                     X_CO_start=X_CO_start, aligned=aligned)
