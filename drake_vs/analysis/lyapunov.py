"""The Lyapunov candidate ``V = ||e||^2 / 2`` along a simulated run.

Continuous law: ``dV/dt = e^T de/dt = e^T L(s, Z) v`` with the true interaction matrix (the
target is static), evaluated at every logged row.  Sampled law: the one-step change
``V_{k+1} - V_k``.  Where V fails to decrease the loop is not (yet) in a region where V
certifies convergence: typically early in runs with large rotations, or on the way to a
local minimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.interaction import interaction_rows
from drake_vs.run_log import RunLog

#: Increases smaller than this fraction of V are rounding, not growth.
RELATIVE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class LyapunovCheck:
    """V along a run.

    Attributes:
        t: (K,) times; V: (K,) values.
        rate: (K,) dV/dt (continuous) or (K-1,) V_{k+1} - V_k (sampled), aligned with ``t``.
        increasing: boolean mask of ``rate`` where V grows (beyond rounding).
        intervals: [(t_start, t_end)] where V grows, merged over consecutive rows.
        max_relative_increase: max of rate / V over the increasing rows (0 if none).
        decreasing_everywhere: no row where V grows.
    """

    t: np.ndarray
    V: np.ndarray
    rate: np.ndarray
    increasing: np.ndarray
    intervals: list
    max_relative_increase: float
    decreasing_everywhere: bool
    kind: str


def lyapunov_along_run(log: RunLog, sampled: bool, error: np.ndarray | None = None) -> LyapunovCheck:
    """V of the image error ``s - s*``, or of ``error`` (K x m: another law's error e, whose
    continuous rate is then the difference quotient of V between logged rows)."""
    e = log.error if error is None else error
    V = 0.5 * np.einsum("ki,ki->k", e, e)
    if sampled or error is not None:
        rate = np.diff(V) if sampled else np.diff(V) / np.diff(log.t)
        times = log.t[:-1]
        scale = V[:-1]
        kind = "one-step change V(k+1) - V(k)" if sampled else "dV/dt (difference quotient between logged rows)"
    else:
        L = _batched_interaction(log.features, log.depths, log.num_points)  # (K, 2N, 6)
        rate = np.einsum("ki,kij,kj->k", e, L, log.twist)
        times = log.t
        scale = V
        kind = "dV/dt = e^T L v"
    increasing = rate > RELATIVE_TOLERANCE * np.maximum(scale, 1e-300)
    intervals = []
    for k in np.flatnonzero(increasing):
        end = times[min(k + 1, len(times) - 1)] if sampled else times[k]
        if intervals and (k - 1) in intervals[-1][2]:
            intervals[-1][1] = end
            intervals[-1][2].add(k)
        else:
            intervals.append([times[k], end, {k}])
    rel = rate[increasing] / np.maximum(scale[increasing], 1e-300) if increasing.any() else np.zeros(0)
    return LyapunovCheck(
        t=times, V=V, rate=rate, increasing=increasing,
        intervals=[(float(a), float(b)) for a, b, _ in intervals],
        max_relative_increase=float(rel.max()) if rel.size else 0.0,
        decreasing_everywhere=not bool(increasing.any()),
        kind=kind,
    )


def _batched_interaction(features: np.ndarray, depths: np.ndarray, n: int) -> np.ndarray:
    """(K, 2N, 6) interaction matrices of K rows, vectorized over rows and points."""
    return interaction_rows(features[:, 0::2], features[:, 1::2], depths).reshape(features.shape[0], 2 * n, 6)
