"""Preprocessing of demonstrations as in seed 001's Experiment 1: a 3-point moving average,
then linear resampling of every demonstration to the length of the longest one (no time
warping, which would change the velocity profiles), then the object's velocities.

[R] choices (the seed gives none of these details):

* The moving average keeps the first and last samples (a centred 3-point mean has no
  neighbours there; keeping them keeps the demonstrated start and goal).
* Each demonstration is resampled at K_max points evenly spread over its own time span, and
  all are then put on the common axis ``t_k = k dt`` with ``dt`` the longest demonstration's
  mean frame period: a shorter demonstration is slowed down to the common length.
* Orientations are averaged and interpolated as unit quaternions made sign-continuous along
  the record (``q_k . q_{k-1} >= 0``), then renormalized: theta-u vectors cannot be averaged
  near an angle of pi, where they jump from +pi u to -pi u (an object facing the camera is
  there), and between adjacent frames the normalized mean is the geodesic one to far below
  the noise.
* Object velocities (the seed's "differentiating the pose") are forward differences of the
  resampled poses: ``upsilon_k = (p_{k+1} - p_k)/dt`` and ``omega_k = theta_u(R_{k+1} R_k^T)/dt``
  in the camera frame, the twist that carries frame k to frame k+1 under the planner's Euler
  step (C-1).  The last sample repeats the one before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.planning.demonstrations import Demonstration
from drake_vs.se3 import quaternion_from_theta_u, rotation_matrix_from_quaternion


@dataclass(frozen=True)
class AlignedDemonstrations:
    """M demonstrations on one time axis (after smoothing and resampling).

    Attributes:
        t: (K,) common times ``k dt`` (s).
        period: dt (s).
        features: (M, K, N, 2) pixels.
        p_CO: (M, K, 3) object positions in C (m), or None.
        R_CO: (M, K, 3, 3) object orientations in C, or None.
        twists: (M, K, 6) object twists ``[upsilon; omega]`` in C (m/s, rad/s), or None.
    """

    t: np.ndarray
    period: float
    features: np.ndarray
    p_CO: np.ndarray | None
    R_CO: np.ndarray | None
    twists: np.ndarray | None

    @property
    def num_demonstrations(self) -> int:
        return self.features.shape[0]

    @property
    def num_steps(self) -> int:
        return len(self.t)

    @property
    def num_points(self) -> int:
        return self.features.shape[2]

    @property
    def has_pose(self) -> bool:
        return self.p_CO is not None


def moving_average_3(x: np.ndarray) -> np.ndarray:
    """Centred 3-point moving average along axis 0; the first and last samples are kept."""
    x = np.asarray(x, dtype=float)
    y = x.copy()
    y[1:-1] = (x[:-2] + x[1:-1] + x[2:]) / 3.0
    return y


def resample_linear(t: np.ndarray, values: np.ndarray, num: int) -> np.ndarray:
    """``values`` (K, ...) sampled at increasing ``t`` (K,), linearly interpolated at ``num``
    times evenly spread over ``[t[0], t[-1]]`` (all trailing columns at once)."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    tau = np.linspace(t[0], t[-1], num)
    i = np.clip(np.searchsorted(t, tau, side="right") - 1, 0, len(t) - 2)
    w = ((tau - t[i]) / (t[i + 1] - t[i])).reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - w) * values[i] + w * values[i + 1]


def theta_u_of_rotations(R: np.ndarray) -> np.ndarray:
    """(K, 3) theta-u vectors (angle in [0, pi] times the axis) of rotations (K, 3, 3), batched
    (SciPy's rotation vectors: the same quantity as :func:`drake_vs.se3.theta_u_from_rotation_matrix`)."""
    from scipy.spatial.transform import Rotation  # on first use: scipy.spatial costs ~0.1 s to import

    return Rotation.from_matrix(np.asarray(R, dtype=float)).as_rotvec()


def continuous_quaternions(theta_u: np.ndarray) -> np.ndarray:
    """(K, 4) unit quaternions of theta-u vectors (K, 3), signs chosen so consecutive ones have a
    non-negative dot product (q and -q are the same rotation)."""
    q = quaternion_from_theta_u(theta_u)
    flips = np.r_[False, np.einsum("ki,ki->k", q[1:], q[:-1]) < 0]
    return q * np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)[:, None]


def object_twists(p_CO: np.ndarray, R_CO: np.ndarray, period: float) -> np.ndarray:
    """(K, 6) forward-difference twists ``[upsilon; omega]`` in C of a sampled pose path."""
    upsilon = np.diff(p_CO, axis=0) / period
    dR = np.einsum("kij,klj->kil", R_CO[1:], R_CO[:-1])  # R_{k+1} R_k^T
    omega = theta_u_of_rotations(dR) / period
    twists = np.hstack([upsilon, omega])
    return np.vstack([twists, twists[-1:]])


def align_demonstrations(demonstrations: list[Demonstration], smooth: bool = True) -> AlignedDemonstrations:
    """Moving-average (if ``smooth``), resample to the longest, and differentiate the poses."""
    if not demonstrations:
        raise ValueError("align_demonstrations: no demonstrations")
    n = demonstrations[0].num_points
    for d in demonstrations:
        if d.num_points != n:
            raise ValueError(f"{d.source}: {d.num_points} features, but {demonstrations[0].source} has {n}")
    with_pose = all(d.has_pose for d in demonstrations)
    longest = max(demonstrations, key=lambda d: d.num_frames)
    K = longest.num_frames
    period = float(longest.t[-1] - longest.t[0]) / (K - 1)
    average = moving_average_3 if smooth else (lambda x: np.asarray(x, dtype=float))
    features, positions, rotations = [], [], []
    for d in demonstrations:
        features.append(resample_linear(d.t, average(d.features), K))
        if with_pose:
            positions.append(resample_linear(d.t, average(d.p_CO), K))
            quaternions = resample_linear(d.t, average(continuous_quaternions(d.theta_u_CO)), K)
            rotations.append(rotation_matrix_from_quaternion(quaternions))
    p_CO = np.array(positions) if with_pose else None
    R_CO = np.array(rotations) if with_pose else None
    twists = np.array([object_twists(p, R, period) for p, R in zip(positions, rotations)]) if with_pose else None
    return AlignedDemonstrations(t=np.arange(K) * period, period=period, features=np.array(features),
                                 p_CO=p_CO, R_CO=R_CO, twists=twists)
