"""The target model a pose estimator matches the image against, and its per-subset geometry.

``p_OP`` (N x 3, metres) are the target points in O.  For each subset of usable points (a
mask), :meth:`PoseTarget.geometry` classifies them (collinear, coplanar or general), and
precomputes what the linear starts need: the plane frame and the in-plane coordinates for
the homography, the control points and barycentric weights for EPnP.  The result depends only
on the model and the mask, so it is memoized.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from drake_vs.pose.p3p import TriangleModel, triangle_model, triples

#: Relative singular-value threshold below which a point set is flat (coplanar) or a line.
DEFAULT_FLATNESS_TOLERANCE = 1e-6


@dataclass(frozen=True)
class TargetGeometry:
    """The geometry of a subset of the target points.

    Attributes:
        points: (k, 3) the points in O (m).
        kind: ``collinear``, ``coplanar`` or ``general``.
        centroid: (3,) their centroid in O.
        plane_basis: (3, 3) columns ``e1, e2, e3``: a right-handed frame P of O whose e1, e2
            span the points' best plane (principal axes) and whose origin is the centroid.
        plane_coordinates: (k, 2) the points' (e1, e2) coordinates in P (m).
        control_points: (4, 3) EPnP control points in O (centroid and principal axes).
        alphas: (k, 4) barycentric weights: ``points = alphas @ control_points``.
        plane_scale: the factor taking ``plane_coordinates`` to a mean distance sqrt(2) from
            the centroid (Hartley's normalization of the homography's DLT).
        control_distances: (6,) squared distances between the control points (EPnP).

    The P3P model of the point triples, :attr:`triangles`, is computed on first use.
    """

    points: np.ndarray
    kind: str
    centroid: np.ndarray
    plane_basis: np.ndarray
    plane_coordinates: np.ndarray
    control_points: np.ndarray
    alphas: np.ndarray
    plane_scale: float
    control_distances: np.ndarray

    @functools.cached_property
    def triangles(self) -> TriangleModel:
        """The P3P model (:class:`~drake_vs.pose.p3p.TriangleModel`) of the point triples the
        multi-start uses: all of them for up to 6 points, else those of 6 well-spread points
        (farthest-point sampling from the point farthest from the centroid): at most 20."""
        return triangle_model(self.points, spread_triples(self.points))


class PoseTarget:
    """A target model (N points in O) with memoized per-mask geometry."""

    def __init__(self, p_OP, flatness_tolerance: float = DEFAULT_FLATNESS_TOLERANCE):
        p = np.array(p_OP, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 4:
            raise ValueError(f"PoseTarget: p_OP must be an N x 3 array of N >= 4 points, got shape {p.shape}")
        if not np.isfinite(p).all():
            raise ValueError(f"PoseTarget: p_OP has non-finite entries in rows {sorted({int(i) for i in np.argwhere(~np.isfinite(p))[:, 0]})}")
        self.p_OP = p
        self.flatness_tolerance = float(flatness_tolerance)
        self._cache: dict[bytes, TargetGeometry] = {}

    @property
    def num_points(self) -> int:
        return self.p_OP.shape[0]

    def geometry(self, mask=None) -> TargetGeometry:
        """The geometry of the points selected by a boolean mask (None: all)."""
        key = b"" if mask is None else np.asarray(mask, dtype=bool).tobytes()
        geometry = self._cache.get(key)
        if geometry is None:
            points = self.p_OP if mask is None else self.p_OP[np.asarray(mask, dtype=bool)]
            geometry = self._cache.setdefault(key, _geometry(points, self.flatness_tolerance))
        return geometry


def _geometry(points, tolerance) -> TargetGeometry:
    centroid = points.mean(axis=0)
    centred = points - centroid
    _, sigma, vt = np.linalg.svd(centred, full_matrices=True)
    sigma = np.concatenate([sigma, np.zeros(3 - sigma.size)])
    scale = sigma[0] if sigma[0] > 0 else 1.0
    if sigma[1] <= tolerance * scale:
        kind = "collinear"
    elif sigma[2] <= tolerance * scale:
        kind = "coplanar"
    else:
        kind = "general"
    basis = vt.T.copy()
    if np.linalg.det(basis) < 0:
        basis[:, 2] = -basis[:, 2]
    plane_coordinates = centred @ basis[:, :2]
    control_points = centroid + np.vstack([np.zeros(3), (sigma / np.sqrt(len(points)))[:, None] * vt])
    alphas = np.full((len(points), 4), np.nan)
    if kind == "general":
        rest = np.linalg.solve((control_points[1:] - centroid).T, centred.T).T
        alphas = np.column_stack([1.0 - rest.sum(axis=1), rest])
    spread = np.sqrt((plane_coordinates ** 2).sum(axis=1)).mean()
    plane_scale = np.sqrt(2.0) / spread if spread > 0 else 1.0
    a, b = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]).T
    distances = ((control_points[a] - control_points[b]) ** 2).sum(axis=1)
    return TargetGeometry(points, kind, centroid, basis, plane_coordinates, control_points, alphas, plane_scale,
                          distances)


def spread_triples(points, most: int = 6) -> np.ndarray:
    """The index triples of ``points`` (k, 3) for P3P: all of them when k <= ``most``, else the
    triples of ``most`` points picked by farthest-point sampling."""
    if len(points) <= most:
        return triples(len(points))
    chosen = [int(np.argmax(((points - points.mean(axis=0)) ** 2).sum(axis=1)))]
    distance = ((points - points[chosen[0]]) ** 2).sum(axis=1)
    while len(chosen) < most:
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, ((points - points[chosen[-1]]) ** 2).sum(axis=1))
    return np.array(sorted(chosen))[triples(most)]
