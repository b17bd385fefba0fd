"""Coloured circular dots: detection and tracking in RGB(A) images (numpy + scipy.ndimage).

The target is a light, unsaturated plate (white / grey) carrying N circular dots, each of a
distinct, saturated colour.  **A dot's identity is its colour**: dot ``i`` is the one blob whose
hue matches ``colors[i]``.  Nothing else (position, order, neighbours) is used to assign
identities, so a rotated, mirrored or partly hidden pattern cannot swap two dots; a colour
that is seen twice or not at all makes that dot invalid for the frame (reported, never guessed).

Pixel convention (the one of :mod:`drake_vs.intrinsics`): pixel (row ``r``, column ``c``) has its
centre at ``u = c, v = r``; the image spans ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.

Colour classification (per pixel, robust to shading)
----------------------------------------------------
With ``max``/``min`` the largest/smallest of the pixel's R, G, B (0..255):

* **bright enough**: ``max >= min_value`` (dark / black pixels carry no colour);
* **saturated enough**: ``(max - min) >= min_saturation * max`` (the HSV saturation; this
  rejects the grey plate, white highlights and the light-blue VTK background);
* **hue within ``hue_tolerance_deg`` of the dot's hue**, the hue being the direction of the
  pixel's chroma vector ``(R - (G + B)/2, sqrt(3)/2 (G - B))``.  Hue is unchanged by shading
  (``k * RGB``) and by mixing with white or grey light, which is what Lambertian shading,
  ambient light and anti-aliasing with the plate do to a dot's colour.

A pixel gets the colour of the nearest hue when that one is within the tolerance.  The dot
colours must be saturated and at least ``2 * hue_tolerance_deg`` apart in hue
(:func:`check_dot_colors`).

Blobs, centroid and area
------------------------
The pixels of colour ``i`` are grouped into 8-connected components (``scipy.ndimage.label``);
the components whose pixel count is in ``[min_area, max_area]`` are the candidates.  For the
one candidate blob, the *support* is the blob grown by ``edge_band`` pixels (chessboard
distance <= ``edge_band``), less the pixels of other colours and of other blobs of its colour.
Each support pixel's weight is its *coverage* ``alpha``, from the linear unmixing
``P ~ a D + b B`` of the pixel's RGB ``P`` into the dot colour ``D`` (mean RGB of the blob's
pixels) and the plate colour ``B`` (median RGB of the 2-pixel ring just outside the support):

    alpha = clip(a / (a + b), 0, 1),   area = sum(alpha),
    (u, v) = sum(alpha * (c, r)) / sum(alpha)   over the support.

``alpha`` does not change when a pixel is scaled by shading, so the pixels inside the dot weigh
~1 whatever the illumination gradient across it, and the anti-aliased edge pixels weigh their
coverage of the dot: the centroid is sub-pixel (< 0.02 px typical, < 0.05 px worst seen, on
anti-aliased discs of radius 3-15 px with 2-4 grey levels of noise and strong gradients).  The
edge pixels averaged into ``D`` scale every ``alpha`` by one common factor (clipped at 1), which
biases the area slightly but not the centroid.  Without a ring (or a plate of the dot's colour)
the blob counts as a binary mask.  A specular highlight (white added to the dot) would lower
``alpha`` where it is; Drake's default VTK materials have none.  On a renderer that does not
anti-alias (VTK), each edge pixel is all-or-nothing and the centroid carries that aliasing error
(~0.05 px RMS per axis for radii of 5-15 px).

Validity (each reason is a string in :attr:`DotDetections.reasons`)
-------------------------------------------------------------------
A dot is invalid for the frame when: no candidate blob of its colour is in its search region;
more than one is (ambiguous); its blob comes closer than ``border_margin`` pixels to the image
border (it may be cut off); its blob reaches the edge of its tracking window (it moved further
than the window allows); its blob touches (within ``merge_distance`` px) 3 or more pixels of
another dot's colour (two dots merging / overlapping); or its area changed by more than
``max_area_change`` times since the previous frame in which it was valid.

Tracking
--------
:func:`detect_dots` with ``previous=None`` searches the whole image for every dot.  With the
detections of the previous frame, a dot that was valid there is searched only in a square window
of half-size ``window_radius_factor * radius + window_margin`` pixels around its previous
centroid (``radius = sqrt(area / pi)``); a dot that was invalid there is searched over the whole
image again (re-acquisition).  The colour classification is computed only inside the windows
when no dot needs the whole image.

When every dot is tracked in a window and the compiled kernels are active (see
:mod:`drake_vs.kernels`; on x86-64 the CPU needs AVX2 and FMA), the per-frame work runs compiled
(``DotTracker``, ``drake_vs/kernels/src/dots.hpp``): the same windows, classification, blob search
and coverage-weighted centroid in the same float32 arithmetic, so the centroids and areas are
this module's to the last bit (tests/test_dots_kernel.py).  A dot it does not find valid (lost,
ambiguous, at the border or the window edge, merged, area jump) is handed to this module's
code, which decides and words the reason; full-image searches always run here.  The float32
order it copies is that of NumPy's OpenBLAS kernels on x86-64 with AVX-512, so each detector
first probes it on two synthetic frames and keeps this module's path if the bits differ
(another CPU or BLAS build).

Images that cannot contain dots raise :class:`DotImageError` (a ``ValueError``): zero-size,
all black, uniform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_vs.dot_colors import DEFAULT_DOT_COLORS  # noqa: F401  (re-exported)
from drake_vs.verdicts import RunError

_SQRT3_2 = math.sqrt(3.0) / 2.0
_EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)
#: Pixels of another dot's colour near a blob that make it "merged" (fewer are noise).
_MERGE_MIN_PIXELS = 3


class DotImageError(RunError, ValueError):
    """An image that cannot hold any dot (empty, all black, uniform, wrong type)."""


class UniformImageError(DotImageError):
    """A uniform, not black, image: a working camera looking at nothing (the background)."""


@dataclass(frozen=True)
class DotDetectorParams:
    """Parameters of the dot detector and tracker (pixels and 0..255 colour levels).

    Attributes:
        hue_tolerance_deg: largest hue difference (degrees) between a pixel and a dot colour.
        min_saturation: smallest HSV saturation ``(max - min) / max`` of a dot pixel (0..1).
        min_value: smallest ``max(R, G, B)`` of a dot pixel (0..255).
        min_area, max_area: accepted pixel counts of a dot's colour-matched blob.
        edge_band: width (px) of the band around a blob whose pixels count by coverage.
        border_margin: a blob with a pixel closer than this to the image border is invalid.
        merge_distance: a blob within this many px of (3 or more) pixels of another dot's colour
            is invalid (merged).
        max_area_change: largest accepted ratio between a dot's areas in consecutive frames.
        window_radius_factor, window_margin: tracking window half-size is
            ``window_radius_factor * radius + window_margin`` (px).
    """

    hue_tolerance_deg: float = 20.0
    min_saturation: float = 0.35
    min_value: float = 40.0
    min_area: float = 10.0
    max_area: float = 40000.0
    edge_band: int = 2
    border_margin: int = 2
    merge_distance: int = 2
    max_area_change: float = 2.0
    window_radius_factor: float = 3.0
    window_margin: float = 8.0

    @property
    def chroma_prefilter(self) -> int:
        """The integer chroma (max - min of R, G, B) below which a pixel cannot pass the
        saturation and value tests (a cheap necessary condition)."""
        return max(1, int(math.floor(self.min_saturation * self.min_value)))

    @property
    def cos_hue_tolerance(self) -> float:
        return math.cos(math.radians(self.hue_tolerance_deg))

    def __post_init__(self):
        if not 0.0 < self.hue_tolerance_deg < 90.0:
            raise ValueError(f"dot detector: hue_tolerance_deg must be in (0, 90), got {self.hue_tolerance_deg}")
        if not 0.0 < self.min_saturation < 1.0:
            raise ValueError(f"dot detector: min_saturation must be in (0, 1), got {self.min_saturation}")
        if not 0.0 <= self.min_value < 255.0:
            raise ValueError(f"dot detector: min_value must be in [0, 255), got {self.min_value}")
        if not 1.0 <= self.min_area <= self.max_area:
            raise ValueError(f"dot detector: need 1 <= min_area <= max_area, got {self.min_area}, {self.max_area}")
        for name in ("edge_band", "border_margin", "merge_distance"):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise ValueError(f"dot detector: {name} must be a non-negative integer, got {value}")
        if not self.max_area_change > 1.0:
            raise ValueError(f"dot detector: max_area_change must be > 1, got {self.max_area_change}")
        if not (self.window_radius_factor >= 1.0 and self.window_margin >= 0.0):
            raise ValueError("dot detector: need window_radius_factor >= 1 and window_margin >= 0, got "
                             f"{self.window_radius_factor}, {self.window_margin}")


@dataclass(frozen=True, eq=False)
class DotDetections:
    """What one frame says about each of the N dots (index = colour index).

    Attributes:
        centroids: (N, 2) ``(u, v)`` in pixels (pixel centres at integers); NaN where invalid.
        areas: (N,) coverage-weighted areas in px^2; NaN where invalid.
        valid: (N,) bool.
        reasons: N strings, ``""`` for a valid dot, else why it is invalid.
        searched_full_image: (N,) bool, whether the dot was searched over the whole image
            (first frame or re-acquisition) rather than in its tracking window.
    """

    centroids: np.ndarray
    areas: np.ndarray
    valid: np.ndarray
    reasons: tuple
    searched_full_image: np.ndarray

    @property
    def num_dots(self) -> int:
        return len(self.valid)

    @property
    def radii(self) -> np.ndarray:
        """(N,) radius ``sqrt(area / pi)`` of each dot's blob in px (NaN where invalid)."""
        return np.sqrt(self.areas / np.pi)

    def summary(self) -> str:
        """One line per invalid dot, or ``"all N dots valid"``."""
        bad = [f"dot {i}: {r}" for i, r in enumerate(self.reasons) if r]
        return "; ".join(bad) if bad else f"all {self.num_dots} dots valid"


def check_image(image) -> np.ndarray:
    """Return ``image`` as an (H, W, 3 or 4) uint8 array, or raise :class:`DotImageError`
    saying what is wrong (zero size, wrong shape or type, all black, uniform)."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise DotImageError(f"image must be H x W x 3 (RGB) or H x W x 4 (RGBA), got shape {image.shape}")
    if image.dtype != np.uint8:
        raise DotImageError(f"image must be uint8 (0..255 per channel), got dtype {image.dtype}")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise DotImageError(f"image is empty (size {image.shape[1]} x {image.shape[0]} px): nothing to detect")
    rgb = image[:, :, :3]
    first = rgb[0, 0]
    # One row decides cheaply that almost every real image is not uniform.
    if (rgb[image.shape[0] // 2] == first).all() and (rgb == first).all():
        if not first.any():
            raise DotImageError("image is all black (every pixel is 0): nothing to detect "
                                "(is the scene lit and the camera looking at it?)")
        raise UniformImageError(f"image is uniform (all pixels equal RGB {tuple(int(x) for x in first)}): "
                                "nothing to detect")
    return image


def dot_hues(colors) -> np.ndarray:
    """Unit chroma directions (N, 2) of RGB colours (N, 3) (the hue as a vector)."""
    c = np.asarray(colors, dtype=float).reshape(-1, 3)
    v = np.stack([c[:, 0] - 0.5 * (c[:, 1] + c[:, 2]), _SQRT3_2 * (c[:, 1] - c[:, 2])], axis=1)
    norm = np.linalg.norm(v, axis=1)
    return v / np.where(norm > 0, norm, 1.0)[:, None]


def check_dot_colors(colors, params: DotDetectorParams | None = None) -> np.ndarray:
    """Validate dot colours: an (N, 3) array of saturated RGB colours, pairwise at least
    ``2 * hue_tolerance_deg`` apart in hue.  Returns them as uint8; raises ValueError."""
    params = params or DotDetectorParams()
    c = np.asarray(colors)
    if c.ndim != 2 or c.shape[1] != 3 or c.shape[0] < 1:
        raise ValueError(f"dot colours must be an N x 3 array of RGB values, got shape {c.shape}")
    if not (np.all(c >= 0) and np.all(c <= 255)):
        raise ValueError("dot colours must be RGB values in 0..255")
    if c.shape[0] > 127:
        raise ValueError(f"at most 127 dot colours, got {c.shape[0]}")
    c = c.astype(np.uint8)
    cf = c.astype(float)
    mx, mn = cf.max(axis=1), cf.min(axis=1)
    for i in np.flatnonzero((mx < params.min_value) | (mx - mn < params.min_saturation * np.maximum(mx, 1e-9))):
        raise ValueError(f"dot colour {i} {tuple(int(x) for x in c[i])} is too dark or unsaturated to be "
                         f"told from the plate (need max >= {params.min_value:g} and saturation >= "
                         f"{params.min_saturation:g})")
    hues = dot_hues(c)
    angles = np.degrees(np.arccos(np.clip(hues @ hues.T, -1.0, 1.0)))
    np.fill_diagonal(angles, 360.0)
    i, j = np.unravel_index(np.argmin(angles), angles.shape)
    if angles[i, j] < 2.0 * params.hue_tolerance_deg:
        raise ValueError(f"dot colours {i} {tuple(int(x) for x in c[i])} and {j} {tuple(int(x) for x in c[j])} "
                         f"are only {angles[i, j]:.1f} deg apart in hue; they must be at least "
                         f"2 * hue_tolerance_deg = {2 * params.hue_tolerance_deg:g} deg apart")
    return c


def _hue_projection(hues) -> np.ndarray:
    """3 x (2 + N) float32 matrix taking RGB to the chroma vector and its N hue projections."""
    to_chroma = np.array([[1.0, 0.0], [-0.5, _SQRT3_2], [-0.5, -_SQRT3_2]])
    return np.concatenate([to_chroma, to_chroma @ np.asarray(hues, dtype=float).T], axis=1).astype(np.float32)


def classify_colors(rgb, hues, params: DotDetectorParams) -> np.ndarray:
    """Colour label per pixel of an (h, w, >=3) uint8 region: the index of the dot colour whose
    hue is nearest, for bright and saturated pixels whose hue is within the tolerance, else -1.

    ``hues`` are the dot colours' :func:`dot_hues`.  Returns int8 (h, w).  The rules are in
    the module docstring.
    """
    return _classify(rgb, _hue_projection(hues), params)


def _classify(rgb, projection, params: DotDetectorParams) -> np.ndarray:
    h, w = rgb.shape[:2]
    flat = np.ascontiguousarray(rgb).reshape(-1, rgb.shape[2])
    r, g, b = flat[:, 0], flat[:, 1], flat[:, 2]
    mx = np.maximum(r, g)
    np.maximum(mx, b, out=mx)
    chroma = np.minimum(r, g)
    np.minimum(chroma, b, out=chroma)
    np.subtract(mx, chroma, out=chroma)  # max - min
    labels = np.full(h * w, -1, dtype=np.int8)
    # Cheap integer pre-filter (a necessary condition), then the exact tests on the survivors.
    idx = np.flatnonzero(chroma >= params.chroma_prefilter)
    if idx.size:
        X = flat[idx, :3].astype(np.float32) @ projection  # chroma vector, then its hue projections
        proj = X[:, 2:]
        best = proj.argmax(axis=1)
        mxs = mx[idx].astype(np.float32)
        keep = ((mxs >= params.min_value) & (chroma[idx] >= params.min_saturation * mxs)
                & (proj[np.arange(idx.size), best]
                   >= params.cos_hue_tolerance * np.hypot(X[:, 0], X[:, 1])))
        labels[idx[keep]] = best[keep]
    return labels.reshape(h, w)


def _square(radius: int) -> np.ndarray:
    return np.ones((2 * radius + 1, 2 * radius + 1), dtype=bool)


def _pad(params):
    """Pixels around a blob that its measurement looks at (edge band, ring, merge test)."""
    return params.edge_band + max(params.merge_distance, 2) + 1


def _measure_blob(rgb, labels, comp, k, row0, col0, params):
    """Merge test, then the coverage-weighted centroid and area of one blob.

    ``rgb`` and ``labels`` are a padded crop around the blob, ``comp`` its pixel mask in the
    crop, ``(row0, col0)`` the crop's origin in the image.  Returns ``(u, v, area, other)``:
    ``other`` is the index of another dot's colour found within ``merge_distance`` px of the
    blob (then nothing is measured), else -1.
    """
    # Chessboard distance to the blob: 0 on it, d on the d-th ring of its 3x3 dilations.
    from scipy import ndimage  # on first use: a run without images does not import it

    dist = ndimage.distance_transform_cdt(~comp, metric="chessboard")
    if params.merge_distance > 0:
        near = labels[dist <= params.merge_distance]
        near = near[(near >= 0) & (near != k)]
        if near.size >= _MERGE_MIN_PIXELS:
            return math.nan, math.nan, math.nan, int(np.bincount(near).argmax())
    h, w = comp.shape
    foreign = (labels >= 0) & ~comp  # other colours, and other blobs of this colour
    support = (dist <= params.edge_band) & ~foreign
    ring = ((dist > params.edge_band) & (dist <= params.edge_band + 2) & ~foreign).reshape(-1)
    pixels = rgb[:, :, :3].astype(np.float32).reshape(-1, 3)
    ring_px = pixels[ring]
    weights = None
    if ring_px.shape[0]:
        comp_flat = comp.reshape(-1).astype(np.float32)
        D = (comp_flat @ pixels) / comp_flat.sum()  # mean dot colour
        half = ring_px.shape[0] // 2
        B = np.partition(ring_px, half, axis=0)[half]  # median plate colour
        # Least squares P ~ a D + b B through the 2 x 2 normal equations; alpha = a / (a + b).
        dd, db, bb = float(D @ D), float(D @ B), float(B @ B)
        det = dd * bb - db * db
        if det > 1e-6 * (dd + bb) ** 2:
            ab = pixels @ np.stack([(bb * D - db * B) / det, (dd * B - db * D) / det], axis=1)
            alpha = np.clip(ab[:, 0] / np.maximum(ab[:, 0] + ab[:, 1], 1e-6), 0.0, 1.0).reshape(h, w)
            weights = np.where(support, alpha, np.float32(0.0))
    if weights is None:  # no plate around, or a plate of the dot's colour: a binary mask
        weights = comp.astype(np.float32)
    area = float(weights.sum())
    u = float(weights.sum(axis=0) @ np.arange(w, dtype=np.float32)) / area
    v = float(weights.sum(axis=1) @ np.arange(h, dtype=np.float32)) / area
    return col0 + u, row0 + v, area, -1


def _color_name(colors, i):
    return f"dot {i} (RGB {tuple(int(x) for x in colors[i])})"


def _invalid(reason):
    return math.nan, math.nan, math.nan, reason


def _find_dot(rgb, labels, k, region, colors, params, prev_area, windowed):
    """Search dot ``k`` in ``region = (r0, r1, c0, c1)`` (half-open) of the full-image arrays
    ``rgb``/``labels``.  Returns ``(u, v, area, reason)``, reason "" when valid."""
    H, W = labels.shape
    r0, r1, c0, c1 = region
    where = f"its tracking window u in [{c0}, {c1 - 1}], v in [{r0}, {r1 - 1}]" if windowed else "the image"
    mask = labels[r0:r1, c0:c1] == k
    if r0 >= r1 or c0 >= c1 or not mask.any():
        return _invalid(f"not found: no pixel of its colour in {where}")
    from scipy import ndimage

    comps, n = ndimage.label(mask, structure=_EIGHT_CONNECTED)
    counts = np.bincount(comps.reshape(-1), minlength=n + 1)[1:] if n > 1 else np.array([np.count_nonzero(mask)])
    ok = np.flatnonzero((counts >= params.min_area) & (counts <= params.max_area))
    if ok.size == 0:
        biggest = int(counts.max())
        size = "too small" if biggest < params.min_area else "too large"
        return _invalid(f"not found: the largest blob of its colour in {where} has {biggest} px, {size} "
                        f"(area must be in [{params.min_area:g}, {params.max_area:g}] px)")
    if ok.size > 1:
        return _invalid(f"ambiguous: {ok.size} blobs of its colour in {where} pass the area test "
                        f"({', '.join(str(int(counts[j])) for j in ok)} px)")
    j = ok[0] + 1
    blob = mask if n == 1 else comps == j
    rows_hit, cols_hit = np.flatnonzero(blob.any(axis=1)), np.flatnonzero(blob.any(axis=0))
    br0, br1 = r0 + int(rows_hit[0]), r0 + int(rows_hit[-1]) + 1
    bc0, bc1 = c0 + int(cols_hit[0]), c0 + int(cols_hit[-1]) + 1
    m = params.border_margin
    if br0 < m or bc0 < m or br1 > H - m or bc1 > W - m:
        return _invalid(f"touches the image border (blob spans u in [{bc0}, {bc1 - 1}], v in [{br0}, {br1 - 1}], "
                        f"closer than border_margin = {m} px to the edge of the {W} x {H} image): "
                        "it may be cut off")
    if windowed and ((br0 == r0 and r0 > 0) or (bc0 == c0 and c0 > 0) or (br1 == r1 and r1 < H)
                     or (bc1 == c1 and c1 < W)):
        return _invalid(f"reaches the edge of {where}: it moved further than the window allows or grew "
                        "(searched over the whole image next frame)")
    pad = _pad(params)
    pr0, pr1 = max(br0 - pad, 0), min(br1 + pad, H)
    pc0, pc1 = max(bc0 - pad, 0), min(bc1 + pad, W)
    comp = np.zeros((pr1 - pr0, pc1 - pc0), dtype=bool)
    comp[br0 - pr0:br1 - pr0, bc0 - pc0:bc1 - pc0] = blob[br0 - r0:br1 - r0, bc0 - c0:bc1 - c0]
    u, v, area, other = _measure_blob(rgb[pr0:pr1, pc0:pc1], labels[pr0:pr1, pc0:pc1], comp, k, pr0, pc0, params)
    if other >= 0:
        return _invalid(f"merges with {_color_name(colors, other)}: its blob touches that colour "
                        f"(within merge_distance = {params.merge_distance} px)")
    if prev_area is not None and np.isfinite(prev_area) and prev_area > 0:
        ratio = area / prev_area
        if not 1.0 / params.max_area_change <= ratio <= params.max_area_change:
            return _invalid(f"area jumped from {prev_area:.1f} to {area:.1f} px in one frame (ratio {ratio:.2f}, "
                            f"limit {params.max_area_change:g}): merged or partly hidden")
    return u, v, area, ""


def tracking_windows(previous: DotDetections, image_shape, params: DotDetectorParams) -> np.ndarray:
    """Search regions ``(r0, r1, c0, c1)`` (rows then columns, half-open, clipped to the image)
    around the previous centroids, (N, 4) int; rows of -1 for dots that were invalid."""
    H, W = image_shape
    out = np.full((previous.num_dots, 4), -1, dtype=np.int64)
    ok = np.asarray(previous.valid, dtype=bool)
    if ok.any():
        uv = previous.centroids[ok]
        half = np.ceil(params.window_radius_factor * np.sqrt(previous.areas[ok] / np.pi) + params.window_margin)
        out[ok, 0] = np.clip(np.floor(uv[:, 1] - half), 0, H)
        out[ok, 1] = np.clip(np.ceil(uv[:, 1] + half) + 1, 0, H)
        out[ok, 2] = np.clip(np.floor(uv[:, 0] - half), 0, W)
        out[ok, 3] = np.clip(np.ceil(uv[:, 0] + half) + 1, 0, W)
    return out


class DotDetector:
    """Detects and tracks the dots of one palette (see the module docstring for the rules).

    Holds only constants (validated colours, hue projections, parameters), no per-frame state:
    the tracking state is the ``previous`` detections passed to :meth:`detect`.

    Args:
        colors: (N, 3) RGB dot colours; dot ``i`` is the blob of colour ``colors[i]``.
        params: detector parameters (defaults: :class:`DotDetectorParams`).
    """

    def __init__(self, colors, params: DotDetectorParams | None = None, compiled: bool = True):
        self.params = params or DotDetectorParams()
        self.colors = check_dot_colors(colors, self.params)
        self.colors.flags.writeable = False
        self.num_dots = self.colors.shape[0]
        self._projection = _hue_projection(dot_hues(self.colors))
        self._tracker = _compiled_tracker(self._projection, self.params) if compiled else None
        self._all_valid = ("",) * self.num_dots
        if self._tracker is not None and not _tracker_reproduces_python(self):
            self._tracker = None

    @property
    def compiled(self) -> bool:
        """Whether tracking frames run the compiled ``DotTracker`` (decided at construction:
        ``compiled=True``, :func:`drake_vs.kernels.active`, and the probe of the module docstring)."""
        return self._tracker is not None

    def classify(self, rgb) -> np.ndarray:
        """Colour labels (h, w) int8 of an (h, w, 3|4) uint8 region (see :func:`classify_colors`)."""
        return _classify(rgb, self._projection, self.params)

    def detect(self, image, previous: DotDetections | None = None) -> DotDetections:
        """Detect (``previous=None``) or track the dots in an RGB(A) uint8 image.

        Args:
            image: (H, W, 3) or (H, W, 4) uint8 (alpha is ignored).
            previous: the detections of the previous frame (tracking windows, area-jump test);
                None searches the whole image for every dot.

        Raises:
            DotImageError: the image is empty, all black, uniform or not uint8 RGB(A).
            ValueError: ``previous`` is for a different number of dots.
        """
        compiled = None
        if previous is not None and self._tracker is not None:
            compiled = self._track_compiled(image, previous)
            if compiled is not None and compiled[2].all():  # nothing else is left to decide
                return self._tracked(*compiled)
        image = check_image(image)
        n, params = self.num_dots, self.params
        if previous is not None and previous.num_dots != n:
            raise ValueError(f"previous detections are for {previous.num_dots} dots, the detector has {n} colours")
        H, W = image.shape[:2]
        if previous is None:
            windows = np.full((n, 4), -1, dtype=np.int64)
        else:
            windows = tracking_windows(previous, (H, W), params)
        full = windows[:, 0] < 0
        centroids = np.full((n, 2), np.nan)
        areas = np.full(n, np.nan)
        tracked = np.zeros(n, dtype=bool)  # measured by the compiled tracker
        regions = None
        if full.any():
            labels = self.classify(image)
            regions = self._colour_boxes(labels)
        elif self._tracker is not None:  # compiled; the dots it did not find valid are decided below
            centroids, areas, tracked = (compiled if compiled is not None
                                         else self._tracker.track(image, windows, previous.areas))
            labels = None if tracked.all() else self._window_labels(image, windows)
        else:  # classify only inside the windows, grown by the blob measurement's padding
            labels = self._window_labels(image, windows)
        reasons = []
        for k in range(n):
            if tracked[k]:
                reasons.append("")
                continue
            region = regions[k] if full[k] else tuple(int(x) for x in windows[k])
            prev_area = previous.areas[k] if previous is not None and previous.valid[k] else None
            u, v, area, reason = _find_dot(image, labels, k, region, self.colors, params, prev_area,
                                           windowed=not full[k])
            centroids[k] = u, v
            areas[k] = area
            reasons.append(f"{_color_name(self.colors, k)} {reason}" if reason else "")
        valid = np.array([not r for r in reasons])
        for a in (centroids, areas, valid, full):
            a.flags.writeable = False
        return DotDetections(centroids=centroids, areas=areas, valid=valid, reasons=tuple(reasons),
                             searched_full_image=full)

    def _track_compiled(self, image, previous):
        """The compiled tracker's ``(centroids, areas, tracked)`` in the windows of
        :func:`tracking_windows` (it computes them, the same numbers), or None when this frame
        is not one it tracks: every dot valid at the previous frame, and an image that
        :func:`check_image` passes as it is (the checks here are its own, the uniform-image one
        in the tracker: an image whose middle row is uniform is left to check_image)."""
        if not (type(image) is np.ndarray and image.ndim == 3 and image.dtype == np.uint8
                and image.shape[2] in (3, 4) and image.shape[0] and image.shape[1]):
            return None
        valid, centroids, areas = previous.valid, previous.centroids, previous.areas
        # (float64 as detect makes them: tracking_windows computes in their precision.)
        if (len(valid) != self.num_dots or not valid.all() or centroids.dtype != np.float64
                or areas.dtype != np.float64):
            return None
        return self._tracker.track_previous(image, centroids, areas)

    def _tracked(self, centroids, areas, tracked):
        """The detections of a frame in which the compiled tracker found every dot valid."""
        full = np.zeros(self.num_dots, dtype=bool)
        for a in (centroids, areas, tracked, full):
            a.flags.writeable = False
        return DotDetections(centroids=centroids, areas=areas, valid=tracked, reasons=self._all_valid,
                             searched_full_image=full)

    def _window_labels(self, image, windows):
        """Colour labels of the tracking windows grown by the blob measurement's padding (-1
        elsewhere)."""
        H, W = image.shape[:2]
        labels = np.full((H, W), -1, dtype=np.int8)
        pad = _pad(self.params)
        for r0, r1, c0, c1 in windows:
            r0, c0, r1, c1 = max(r0 - pad, 0), max(c0 - pad, 0), min(r1 + pad, H), min(c1 + pad, W)
            labels[r0:r1, c0:c1] = self.classify(image[r0:r1, c0:c1])
        return labels

    def _colour_boxes(self, labels):
        """Per colour, the bounding box (r0, r1, c0, c1) of its pixels in a full-image label map
        (an empty box when it has none): full-image searches then label only that box."""
        rows, cols = np.nonzero(labels >= 0)
        which = labels[rows, cols]
        boxes = []
        for k in range(self.num_dots):
            sel = which == k
            if sel.any():
                rk, ck = rows[sel], cols[sel]
                boxes.append((int(rk.min()), int(rk.max()) + 1, int(ck.min()), int(ck.max()) + 1))
            else:
                boxes.append((0, 0, 0, 0))
        return boxes


def _compiled_tracker(projection, params: DotDetectorParams):
    """The compiled ``DotTracker`` for these constants, or None when the kernels are not active."""
    from drake_vs import kernels

    module = kernels.active()
    p = params
    if module is None or not module.dot_tracker_supported() or max(p.merge_distance, p.edge_band + 2) > 254:
        return None  # (distances to a blob are bytes there)
    return module.DotTracker(projection, float(p.min_saturation), float(p.min_value), p.cos_hue_tolerance,
                             p.chroma_prefilter, float(p.min_area),
                             float(p.max_area), int(p.edge_band), int(p.border_margin), int(p.merge_distance),
                             float(p.max_area_change), float(p.window_radius_factor), float(p.window_margin))


_PROBE_VERDICTS: dict = {}


def _tracker_reproduces_python(detector: DotDetector) -> bool:
    """Whether the compiled tracker computes the Python path's bits on this machine.

    Its float32 sums copy the order of the OpenBLAS kernels NumPy runs on x86-64 with AVX-512
    (see dots.hpp); another CPU or BLAS build may round NumPy's side differently, and then the
    compiled centroids would not be the reference's.  A probe decides once per set of detector
    constants: two synthetic frames of the detector's dots (sub-pixel centres, noise), the second
    tracked from the first by both paths, must give the same centroids, areas and validity bit
    for bit; otherwise the Python path is kept."""
    key = (detector.colors.tobytes(), repr(detector.params))
    if key not in _PROBE_VERDICTS:
        n = detector.num_dots
        rng = np.random.default_rng(0)
        centers = np.column_stack([40.0 + 50.0 * np.arange(n) + rng.uniform(0, 1, n), 60.0 + rng.uniform(-20, 20, n)])
        frames = [draw_dots((120, 50 * n + 40), centers + shift, 9.3, detector.colors, noise_std=2.0, rng=rng)
                  for shift in (0.0, np.array([0.37, -0.61]))]
        tracker, detector._tracker = detector._tracker, None
        try:
            previous = detector.detect(frames[0])
            expected = detector.detect(frames[1], previous)
            detector._tracker = tracker
            got = detector.detect(frames[1], previous)
        except Exception:  # noqa: BLE001  (a probe that cannot run: keep the reference)
            got = expected = None
        finally:
            detector._tracker = tracker
        _PROBE_VERDICTS[key] = (got is not None and bool(expected.valid.all())
                                and np.array_equal(got.centroids, expected.centroids)
                                and np.array_equal(got.areas, expected.areas)
                                and np.array_equal(got.valid, expected.valid))
    return _PROBE_VERDICTS[key]


def detect_dots(image, colors, params: DotDetectorParams | None = None,
                previous: DotDetections | None = None) -> DotDetections:
    """Detect (``previous=None``) or track the N coloured dots of ``colors`` in an RGB(A) image.

    A pure function: ``DotDetector(colors, params).detect(image, previous)``; see
    :class:`DotDetector` and the module docstring for the rules.
    """
    return DotDetector(colors, params).detect(image, previous)


def sample_depths(depth, detections: DotDetections, radius_fraction: float = 0.7) -> np.ndarray:
    """Depth of each valid dot: the median of the valid depth pixels (finite, > 0) within
    ``radius_fraction * radius`` of its centroid.

    Args:
        depth: (H, W) or (H, W, 1) float depth image (metres; Drake marks too-far pixels inf and
            too-close ones 0).
        detections: the dots.
        radius_fraction: how much of the blob radius to sample (stay off its anti-aliased edge).

    Returns:
        (N,) depths in metres, NaN for invalid dots or dots without a valid depth pixel.
    """
    depth = np.asarray(depth)
    if depth.ndim == 3:
        depth = depth[:, :, 0]
    H, W = depth.shape
    out = np.full(detections.num_dots, np.nan)
    for k in np.flatnonzero(detections.valid):
        u, v = detections.centroids[k]
        rad = max(radius_fraction * math.sqrt(detections.areas[k] / math.pi), 0.5)
        r0, r1 = max(int(math.floor(v - rad)), 0), min(int(math.ceil(v + rad)) + 1, H)
        c0, c1 = max(int(math.floor(u - rad)), 0), min(int(math.ceil(u + rad)) + 1, W)
        if r0 >= r1 or c0 >= c1:
            continue
        rr, cc = np.ogrid[r0:r1, c0:c1]
        patch = depth[r0:r1, c0:c1]
        sel = patch[((rr - v) ** 2 + (cc - u) ** 2 <= rad * rad) & np.isfinite(patch) & (patch > 0)]
        if sel.size:
            out[k] = float(np.median(sel))
    return out


def draw_dots(shape, centers, radii, colors, plate=(215, 215, 215), background=None, plate_box=None,
              shading=None, noise_std=0.0, rng=None, supersample: int = 8) -> np.ndarray:
    """Synthetic RGBA uint8 image of anti-aliased discs on a plate, for tests and benchmarks.

    Each disc's per-pixel coverage is the fraction of a ``supersample x supersample`` grid of
    sub-pixel points inside it (pixel (r, c) spans ``[c - 0.5, c + 0.5] x [r - 0.5, r + 0.5]``),
    so the coverage-weighted centroid of disc ``i`` is ``centers[i]`` to about 1e-3 px.  Later
    discs are drawn over earlier ones.

    Args:
        shape: ``(H, W)``.
        centers: (N, 2) disc centres ``(u, v)`` in pixels.
        radii: (N,) or scalar radii in pixels.
        colors: (N, 3) RGB disc colours.
        plate: RGB of the plate.
        background: RGB outside ``plate_box`` (``(u0, v0, u1, v1)``); None: the plate fills the image.
        shading: None, or an (H, W) multiplicative illumination map (e.g. a gradient).
        noise_std: standard deviation of additive Gaussian noise (0..255 levels).
        rng: numpy Generator for the noise.
        supersample: sub-samples per pixel side.
    """
    H, W = shape
    centers = np.atleast_2d(np.asarray(centers, dtype=float))
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (centers.shape[0],))
    colors = np.asarray(colors, dtype=float).reshape(-1, 3)
    img = np.empty((H, W, 3), dtype=float)
    img[:] = np.asarray(plate, dtype=float)
    if background is not None and plate_box is not None:
        u0, v0, u1, v1 = plate_box
        cc, rr = np.meshgrid(np.arange(W), np.arange(H))
        outside = (cc < u0) | (cc > u1) | (rr < v0) | (rr > v1)
        img[outside] = np.asarray(background, dtype=float)
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    for (u, v), rad, col in zip(centers, radii, colors):
        r0, r1 = max(int(math.floor(v - rad - 1)), 0), min(int(math.ceil(v + rad + 1)) + 1, H)
        c0, c1 = max(int(math.floor(u - rad - 1)), 0), min(int(math.ceil(u + rad + 1)) + 1, W)
        if r0 >= r1 or c0 >= c1:
            continue
        sy = (np.arange(r0, r1)[:, None] + offsets[None, :]).reshape(-1)  # (h*s,)
        sx = (np.arange(c0, c1)[:, None] + offsets[None, :]).reshape(-1)  # (w*s,)
        inside = ((sy[:, None] - v) ** 2 + (sx[None, :] - u) ** 2) <= rad * rad
        cover = inside.reshape(r1 - r0, supersample, c1 - c0, supersample).mean(axis=(1, 3))
        patch = img[r0:r1, c0:c1]
        patch[:] = cover[:, :, None] * col + (1.0 - cover[:, :, None]) * patch
    if shading is not None:
        img *= np.asarray(shading, dtype=float)[:, :, None]
    if noise_std > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        img += rng.normal(0.0, noise_std, size=img.shape)
    out = np.empty((H, W, 4), dtype=np.uint8)
    out[:, :, :3] = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    out[:, :, 3] = 255
    return out
