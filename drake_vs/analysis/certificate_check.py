"""Sampled checks of a sublevel set ``{x^T P x <= rho}`` against the true (rational) IBVS loop.

The SOS certificate (:mod:`drake_vs.analysis.sos_level`) is a proof for the Taylor model only.
These checks evaluate the exact closed loop (:meth:`IbvsErrorDynamics.vector_field`) on dense
samples of the set -- half on its boundary, half uniform in its volume, plus the roll and depth
axes where the reported sizes are measured -- and shrink rho until no sample fails:

* ``dV/dt >= 0`` (or the law undefined: a point behind the camera, ``L_hat`` singular);
* with intrinsics, a target point outside the image (``image_margin`` px from the border), the
  test the simulation's ``features_lost`` verdict applies.

A sample is evidence, not proof: the set is certified for the true loop only at the samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.analysis.error_dynamics import IbvsErrorDynamics
from drake_vs.intrinsics import CameraIntrinsics

#: Roll (index 5) and depth (index 2) axes: sampled densely because the report quotes them.
REPORTED_AXES = (2, 5)


@dataclass(frozen=True)
class SampledCheck:
    """The outcome of :func:`shrink_to_true_loop`.

    Attributes:
        rho: the largest level (<= the one given) at which no sample failed.
        reason: why it shrank (``""`` if it did not).
        rates: ``dV/dt / V`` (1/s) of the true loop at the samples of the final set.
        rounds: checks run (1 if nothing failed).
    """

    rho: float
    reason: str
    rates: np.ndarray
    rounds: int

    @property
    def worst_rate(self) -> float:
        return float(np.max(self.rates))


def sample_unit_set(P: np.ndarray, samples: int, seed: int, axis_radii: int = 50) -> np.ndarray:
    """(K, 6) points z with ``z^T P z <= 1``: ``samples // 2`` on the boundary, the rest uniform
    inside, then ``axis_radii`` radii on both signs of each of the REPORTED_AXES."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(samples, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = np.ones(samples)
    r[samples // 2:] = rng.uniform(size=samples - samples // 2) ** (1.0 / 6.0)
    L = np.linalg.cholesky(P)
    z = np.linalg.solve(L.T, (u * r[:, None]).T).T  # z^T P z = r^2
    radii = np.linspace(1.0 / axis_radii, 1.0, axis_radii)
    axes = []
    for i in REPORTED_AXES:
        e = np.eye(6)[i] / np.sqrt(P[i, i])
        axes += [np.outer(radii, e), np.outer(radii, -e)]
    return np.concatenate([z] + axes)


def rates(P: np.ndarray, x: np.ndarray, field) -> np.ndarray:
    """(K,) ``dV/dt / V = 2 x^T P f(x) / x^T P x`` at the points x (K, 6) of a vector field
    ``field(x) -> (K, 6)`` (NaN where it is NaN)."""
    f = field(x)
    return 2.0 * np.einsum("ki,ij,kj->k", x, P, f) / np.einsum("ki,ij,kj->k", x, P, x)


def out_of_view(dynamics: IbvsErrorDynamics, x: np.ndarray, intrinsics: CameraIntrinsics | None,
                margin: float = 0.0) -> np.ndarray:
    """(K,) whether some target point is behind the camera or outside the image at x (K, 6)."""
    if intrinsics is None:
        return np.zeros(len(x), bool)
    p = dynamics.points_in_camera(x)
    in_front = p[..., 2] > 0
    Z = np.where(in_front, p[..., 2], 1.0)
    uv = intrinsics.normalized_to_pixel(p[..., :2] / Z[..., None])
    return ~np.all(intrinsics.in_image(uv, margin) & in_front, axis=1)


def _failures(dynamics, P, x, intrinsics, margin):
    r = rates(P, x, dynamics.vector_field)
    return ~(r < 0), out_of_view(dynamics, x, intrinsics, margin), r


def shrink_to_true_loop(dynamics: IbvsErrorDynamics, P: np.ndarray, rho: float, unit_samples: np.ndarray,
                        intrinsics: CameraIntrinsics | None = None, margin: float = 0.0, max_rounds: int = 20,
                        scanned: int = 256, radii: int = 64) -> SampledCheck:
    """Shrink rho until every sample ``sqrt(rho) z`` (z in ``unit_samples``) passes on the true loop.

    Each round checks every sample; if some fail, the rays of the ``scanned`` failing samples of
    least V are scanned on ``radii`` radii for their first failure, rho is set just inside the
    nearest one, and the next round re-checks every sample at the new level.
    """
    reasons: list[str] = []
    unit = unit_samples / np.sqrt(np.einsum("ki,ij,kj->k", unit_samples, P, unit_samples))[:, None]
    fractions = np.linspace(0.0, 1.0, radii + 1)[1:]
    for round_ in range(1, max_rounds + 1):
        x = np.sqrt(rho) * unit_samples
        bad_rate, bad_view, r = _failures(dynamics, P, x, intrinsics, margin)
        bad = bad_rate | bad_view
        if not bad.any():
            reason = " and ".join(dict.fromkeys(reasons))
            return SampledCheck(rho=rho, reason=reason + " at sampled points" if reason else "", rates=r,
                                rounds=round_)
        V = np.einsum("ki,ij,kj->k", x, P, x)
        worst = np.flatnonzero(bad)[np.argsort(V[bad])[:scanned]]
        rays = np.sqrt(rho) * fractions[:, None, None] * unit[worst][None, :, :]  # (radii, B, 6)
        ray_rate, ray_view, _ = _failures(dynamics, P, rays.reshape(-1, 6), intrinsics, margin)
        ray_bad = (ray_rate | ray_view).reshape(radii, len(worst))
        first = np.where(ray_bad.any(axis=0), ray_bad.argmax(axis=0), radii)
        level = np.where(first > 0, fractions[np.maximum(first - 1, 0)], 0.5 * fractions[0]) ** 2 * rho
        level = np.minimum(level, V[worst])
        j = int(np.argmin(level))
        reasons.append("a point leaves the image" if bad_view[worst[j]] and not bad_rate[worst[j]] else
                       "dV/dt >= 0 or the law undefined on the true loop")
        rho = float(level[j]) * (1.0 - 1e-3)
    raise RuntimeError(f"the sampled check of the true loop did not settle in {max_rounds} rounds (rho = {rho:.3g})")
