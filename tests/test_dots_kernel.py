"""The compiled dot tracker (kernels ``DotTracker``, drake_vs/kernels/src/dots.hpp) against the
Python reference (drake_vs.dots with ``compiled=False``): same labels, centroids, areas,
validity and reasons, frame after frame, on synthetic and VTK-rendered images.

The compiled tracker measures only the dots it finds valid in their windows; the others (lost,
ambiguous, at the border or the window edge, merged, area jump) go back to the Python code, so
the cases below check both that the valid ones are bit-identical and that every invalid outcome
is handed back (same reason as the reference).
"""

import numpy as np
import pytest

from drake_vs import kernels
from drake_vs.dots import DEFAULT_DOT_COLORS, DotDetector, DotDetectorParams, _classify, draw_dots

pytestmark = pytest.mark.skipif(kernels.active() is None, reason="compiled kernels not active")

H, W = 480, 640
COLORS = DEFAULT_DOT_COLORS[:5]
BASE = np.array([[-120.3, -80.7], [95.55, -70.2], [10.1, 20.9], [-100.8, 110.35], [130.45, 90.6]])


def shading():
    cc, rr = np.meshgrid(np.arange(W), np.arange(H))
    return 0.85 + 0.3 * (cc / W - 0.5) - 0.15 * (rr / H - 0.5)


def frame(centres, radii=12.0, colors=COLORS, noise=2.0, seed=0):
    return draw_dots((H, W), centres, radii, colors, shading=shading(), noise_std=noise,
                     rng=np.random.default_rng(seed))


def same_detections(a, b):
    assert np.array_equal(a.valid, b.valid), (a.summary(), b.summary())
    assert a.reasons == b.reasons
    assert np.array_equal(a.searched_full_image, b.searched_full_image)
    # Bit-identical where valid (the bound asked for is 1e-12 px); NaN in the same places.
    np.testing.assert_allclose(a.centroids, b.centroids, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.areas, b.areas, rtol=0, atol=1e-12)
    assert np.array_equal(a.centroids, b.centroids, equal_nan=True)
    assert np.array_equal(a.areas, b.areas, equal_nan=True)


def track_both(frames, colors=COLORS, params=None):
    """Track ``frames`` with the reference and the compiled detector; compare every frame.
    Returns the reference's detections."""
    py, cc = DotDetector(colors, params, compiled=False), DotDetector(colors, params)
    assert cc.compiled and not py.compiled
    prev_py = prev_cc = None
    out = []
    for image in frames:
        prev_py, prev_cc = py.detect(image, prev_py), cc.detect(image, prev_cc)
        same_detections(prev_py, prev_cc)
        out.append(prev_py)
    return out


def test_python_only_and_compiled_false_use_the_reference():
    with kernels.python_only():
        assert not DotDetector(COLORS).compiled
    assert not DotDetector(COLORS, compiled=False).compiled
    assert DotDetector(COLORS).compiled


@pytest.mark.parametrize("n", [4, 5, 6])
def test_classification_matches_on_random_and_near_threshold_colours(n):
    """Labels of 2M random RGB values, of every colour around the saturation / value thresholds
    and of colours on the hue tolerance (the float32 tests that decide a label), in every
    image layout.  (All 2^24 colours were checked for the 4-, 5- and 6-colour palettes, RGB,
    RGBA and RGB views of RGBA, when the kernel was written and when it was vectorized.)"""
    det = DotDetector(DEFAULT_DOT_COLORS[:n])
    rng = np.random.default_rng(n)
    rgb = rng.integers(0, 256, (1024, 2048, 3)).astype(np.uint8)
    assert np.array_equal(det._tracker.classify(rgb), _classify(rgb, det._projection, det.params))
    # Colours whose max is at the value threshold or whose chroma is at the saturation one.
    mx = np.arange(30, 256)
    lo = np.arange(0, 256)
    M, L = np.meshgrid(mx, lo, indexing="ij")
    keep = L <= M
    M, L = M[keep], L[keep]
    mid = (M + L) // 2
    grid = np.concatenate([np.stack(p, axis=1) for p in
                           [(M, L, mid), (M, mid, L), (L, M, mid), (mid, M, L), (L, mid, M), (mid, L, M)]])
    grid = grid.astype(np.uint8).reshape(1, -1, 3)
    assert np.array_equal(det._tracker.classify(grid), _classify(grid, det._projection, det.params))
    # Bright, saturated colours whose hue is within 1e-5 (relative) of the tolerance: the
    # kernel's exact hypotf test (it decides the others with a margin).  They sit on the
    # boundary and float32 rounds them to one side: out at 20 degrees, in at 12.
    labelled = []
    for params in (det.params, DotDetectorParams(hue_tolerance_deg=12.0)):
        close = DotDetector(DEFAULT_DOT_COLORS[:n], params)
        edge = near_hue_tolerance(close)
        assert len(edge) > 20
        for colours in (rgb.reshape(-1, 3)[:200_000], np.repeat(edge, 8, axis=0)):  # 8 each: whole AVX2 batches
            image = colours.reshape(1, -1, 3)
            expected = _classify(image, close._projection, params)
            labelled.append((expected >= 0).mean())
            for layout in layouts(image):  # the 4-byte-pixel (gathered) path and the strided one
                assert np.array_equal(close._tracker.classify(layout), expected)
    assert labelled[1] < 0.5 < labelled[3]


def near_hue_tolerance(det):
    """The RGB colours (uint8, k x 3) passing the value and saturation tests whose best hue
    projection is within 1e-5 (relative) of cos(hue_tolerance) times their chroma."""
    g, b = np.meshgrid(np.arange(256.0), np.arange(256.0), indexing="ij")
    c = float(np.float32(det.params.cos_hue_tolerance))
    found = []
    for r in range(40, 256, 12):  # a sample is enough
        rgb = np.stack([np.full_like(g, r), g, b], axis=-1).reshape(-1, 3)
        X = rgb @ det._projection.astype(np.float64)
        xb, chroma2 = X[:, 2:].max(axis=1), X[:, 0] ** 2 + X[:, 1] ** 2
        mx, mn = rgb.max(axis=1), rgb.min(axis=1)
        ok = (mx >= det.params.min_value) & (mx - mn >= det.params.min_saturation * mx) & (xb >= 0)
        found.append(rgb[ok & (np.abs(xb ** 2 - c * c * chroma2) <= 1e-5 * chroma2)])
    return np.concatenate(found).astype(np.uint8)


def layouts(rgb):
    """The image ``rgb`` (h, w, 3) as arrays of other layouts, all of the same pixels: RGBA, the
    RGB channels of RGBA (4 bytes a pixel, not contiguous), a crop of a larger image, rows in
    reverse order (negative strides) and Fortran order."""
    h, w = rgb.shape[:2]
    rgba = np.concatenate([rgb, np.full((h, w, 1), 255, np.uint8)], axis=2)
    big = np.zeros((h + 6, w + 9, 4), np.uint8)
    big[3:3 + h, 5:5 + w] = rgba
    flipped = np.ascontiguousarray(rgba[::-1])
    return [rgb, rgba, rgba[:, :, :3], big[3:3 + h, 5:5 + w], big[3:3 + h, 5:5 + w, :3], flipped[::-1],
            np.asfortranarray(rgba)]


def test_moving_sub_pixel_dots_are_bit_identical():
    frames = []
    for k in range(25):
        a = np.radians(0.5 * k)
        R = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
        centres = BASE @ R + [(W - 1) / 2 + 0.37 * k, (H - 1) / 2 - 0.21 * k]
        frames.append(frame(centres, radii=[5.0, 7.3, 9.0, 10.5, 12.0], seed=k))
    found = track_both(frames)
    assert all(d.valid.all() for d in found)
    assert not any(d.searched_full_image.any() for d in found[1:])
    # The compiled tracker measured them itself (nothing handed back to Python).
    from drake_vs.dots import tracking_windows

    det = DotDetector(COLORS)
    centroids, areas, tracked = det._tracker.track(frames[5], tracking_windows(found[4], (H, W), det.params),
                                                   found[4].areas)
    assert tracked.all()
    assert np.array_equal(centroids, found[5].centroids) and np.array_equal(areas, found[5].areas)


def test_no_noise_no_shading_and_rgb_images():
    images = [draw_dots((H, W), BASE + [(W - 1) / 2 + 0.25 * k, (H - 1) / 2], 10.0, COLORS) for k in range(4)]
    track_both(images)
    track_both([np.ascontiguousarray(im[:, :, :3]) for im in images])


def test_a_dot_jumping_out_of_its_window_is_handed_back():
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    moved = centres.copy()
    moved[2] += [40.0, 0.0]  # beyond the window edge
    moved[3] += [80.0, 30.0]  # out of the window altogether
    found = track_both([frame(centres), frame(moved, seed=1), frame(moved, seed=2), frame(moved, seed=3)])
    assert not found[1].valid[2] and "edge" in found[1].reasons[2]
    assert not found[1].valid[3] and "not found" in found[1].reasons[3]
    assert found[2].searched_full_image[2] and found[3].valid.all()


def test_a_dot_leaving_the_image():
    frames = [frame(BASE + [(W - 1) / 2 + 5.0 * k, (H - 1) / 2]) for k in range(0, 40, 3)]
    found = track_both(frames)
    assert any("border" in r for d in found for r in d.reasons)


def test_a_lost_dot_and_its_reacquisition():
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    some = [0, 1, 3, 4]
    lost = draw_dots((H, W), centres[some], 12.0, COLORS[some], shading=shading(), noise_std=2.0,
                     rng=np.random.default_rng(5))
    found = track_both([frame(centres), lost, lost, frame(centres, seed=6), frame(centres, seed=7)])
    assert not found[1].valid[2] and found[4].valid.all()


def test_touching_dots_and_two_blobs_of_one_colour():
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    frames = []
    for k in range(12):  # dot 1 walks into dot 4
        c = centres.copy()
        c[1] = centres[1] + k / 11 * (centres[4] - centres[1] - [0.0, 23.0])
        frames.append(frame(c, seed=k))
    found = track_both(frames)
    assert any("merges" in r for d in found for r in d.reasons)
    # A second blob of dot 0's colour appears in its window: ambiguous.
    c = centres.copy()
    twin = np.vstack([c, c[0] + [25.0, 0.0]])
    found = track_both([frame(c), frame(twin, colors=np.vstack([COLORS, COLORS[:1]]), seed=1)])
    assert "ambiguous" in found[1].reasons[0]


def test_area_jump_and_parameters():
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    radii = np.full(5, 8.0)
    grown = radii.copy()
    grown[0] = 13.0
    found = track_both([frame(centres, radii), frame(centres, grown, seed=1)])
    assert "area jumped" in found[1].reasons[0]
    params = DotDetectorParams(edge_band=1, merge_distance=0, border_margin=4, hue_tolerance_deg=15.0,
                               min_area=30.0, window_radius_factor=2.0, window_margin=4.0)
    track_both([frame(centres + 0.3 * k, radii, seed=k) for k in range(5)], params=params)


def test_vtk_rendered_frames():
    pytest.importorskip("pydrake")
    from test_feature_extractor import RENDER_COLORS, K, build_render_scene, look_at

    diagram, plant, camera, fe = build_render_scene(K)
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    sensor = diagram.GetSubsystemByName(
        [s.get_name() for s in diagram.GetSystems() if "RgbdSensor" in type(s).__name__][0])
    frames = []
    for k in range(8):
        eye = [0.01 + 0.002 * k, -0.005 + 0.001 * k, 0.5 - 0.01 * k]
        plant.SetFreeBodyPose(plant_context, camera, look_at(eye, target=(0.003 * k, 0.0, 0.0)))
        image = sensor.color_image_output_port().Eval(sensor.GetMyContextFromRoot(context))
        frames.append(np.array(image.data, copy=True))
    found = track_both(frames, colors=RENDER_COLORS)
    assert all(d.valid.all() for d in found)


def test_a_tracker_that_does_not_reproduce_numpy_here_is_not_used(monkeypatch):
    """The compiled tracker copies NumPy's float32 summation order on this CPU; a detector probes
    it once and keeps the Python path if the bits differ (a tracker off by 1e-9 px here)."""
    from drake_vs import dots

    real = dots._compiled_tracker

    class OffByAHair:
        def __init__(self, tracker):
            self.tracker = tracker

        def track(self, image, windows, previous_areas):
            centroids, areas, tracked = self.tracker.track(image, windows, previous_areas)
            return centroids + 1e-9, areas, tracked

        def track_previous(self, image, previous_centroids, previous_areas):
            found = self.tracker.track_previous(image, previous_centroids, previous_areas)
            return found if found is None else (found[0] + 1e-9, found[1], found[2])

    assert DotDetector(COLORS).compiled  # the real tracker passes the probe on this machine
    monkeypatch.setattr(dots, "_PROBE_VERDICTS", {})
    monkeypatch.setattr(dots, "_compiled_tracker", lambda *args: OffByAHair(real(*args)))
    detector = DotDetector(COLORS)
    assert not detector.compiled
    assert dots._PROBE_VERDICTS and not any(dots._PROBE_VERDICTS.values())
    previous = detector.detect(frame(BASE + [W / 2, H / 2]))
    reference = DotDetector(COLORS, compiled=False)
    same_detections(detector.detect(frame(BASE + [W / 2 + 0.4, H / 2 - 0.3], seed=1), previous),
                    reference.detect(frame(BASE + [W / 2 + 0.4, H / 2 - 0.3], seed=1), previous))


def test_windows_are_tracking_windows():
    """The tracker computes the windows itself (track_previous): tracking_windows' numbers, on
    centroids and areas of every kind (off the image, at its border, on integers and halves,
    tiny and huge dots)."""
    from drake_vs.dots import DotDetections, tracking_windows

    rng = np.random.default_rng(3)
    for params in (DotDetectorParams(), DotDetectorParams(window_radius_factor=2.0, window_margin=4.5)):
        det = DotDetector(COLORS, params)
        for shape in ((480, 640), (7, 5), (1000, 33)):
            n = 2000
            uv = np.concatenate([rng.uniform(-100, max(shape) + 100, (n // 2, 2)),
                                 np.round(rng.uniform(-10, max(shape) + 10, (n // 2, 2)) * 2) / 2])
            areas = np.exp(rng.uniform(np.log(1e-3), np.log(1e6), n))
            areas[:10] = [0.0, 1.0, np.pi, 100 * np.pi, 452.389, 1e-300, 1e300, 10.0, 40000.0, 2.5]
            previous = DotDetections(centroids=uv, areas=areas, valid=np.ones(n, bool), reasons=("",) * n,
                                     searched_full_image=np.zeros(n, bool))
            assert np.array_equal(det._tracker.windows(uv, areas, *shape), tracking_windows(previous, shape, params))
        bad = np.array([[np.nan, 3.0], [3.0, np.inf], [5.0, 5.0]])
        assert (det._tracker.windows(bad, np.array([1.0, 1.0, np.nan]), 480, 640) == -1).all()


def test_image_layouts_are_bit_identical():
    """RGB, RGBA, the RGB channels of RGBA, crops of a larger image, negative strides, Fortran
    order: the tracker reads them in place; centroids, areas and verdicts are the reference's.
    Dots near the right and bottom edges put crops on the last column (an RGB view's last
    pixel is read byte by byte)."""
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    centres[4] = [W - 16.3, H - 15.6]
    centres[0] = [15.2, 14.7]
    frames = [frame(centres + [0.31 * k, -0.17 * k], radii=[6.0, 8.0, 10.0, 11.0, 12.0], seed=k) for k in range(4)]
    reference = track_both(frames)
    assert all(d.valid.all() for d in reference)
    det = DotDetector(COLORS)
    per_layout = list(zip(*[layouts(np.ascontiguousarray(f[:, :, :3])) for f in frames]))
    for layout_frames in per_layout:
        found = track_both(list(layout_frames))
        for a, b in zip(found, reference):
            same_detections(a, b)
        # Measured by the compiled tracker itself, in place.
        got = det._tracker.track_previous(layout_frames[2], reference[1].centroids, reference[1].areas)
        assert got[2].all() and np.array_equal(got[0], reference[2].centroids)


def test_blobs_near_the_window_edge_with_colours_beyond_it():
    """A dot that jumps almost to its window's edge: its measurement crop reaches past the
    window (the tracker labels that part apart); specks of other dots' colours there, inside
    or beyond merge_distance, decide merges and are left out of the ring, as in the reference."""
    rng = np.random.default_rng(11)
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    first = frame(centres)
    beyond = 0
    for trial in range(40):
        k = trial % 5
        angle = rng.uniform(0, 2 * np.pi)
        jump = rng.uniform(26.0, 33.0)  # the window's half-size is 44 px, the radius 12
        direction = np.array([np.cos(angle), np.sin(angle)])
        direction /= np.abs(direction).max()  # along the square window's edge
        moved = centres.copy()
        moved[k] = centres[k] + jump * direction
        image = frame(moved, seed=trial)
        # Specks (2 x 2) of another dot's colour just beyond the moved blob, on its far side.
        for _ in range(3):
            other = (k + 1 + rng.integers(4)) % 5
            at = moved[k] + (12.0 + rng.uniform(0.5, 6.0)) * direction + rng.uniform(-10, 10, 2) * direction[::-1]
            r, c = int(round(at[1])), int(round(at[0]))
            image[r:r + 2, c:c + 2, :3] = COLORS[other]
        previous = DotDetector(COLORS, compiled=False).detect(first)
        py = DotDetector(COLORS, compiled=False).detect(image, previous)
        cc = DotDetector(COLORS).detect(image, previous)
        same_detections(py, cc)
        window = DotDetector(COLORS)._tracker.windows(previous.centroids, previous.areas, H, W)[k]
        if py.valid[k]:
            u, v = py.centroids[k]
            beyond += min(u - window[2], window[3] - 1 - u, v - window[0], window[1] - 1 - v) < 12 + 5
    assert beyond >= 5  # crops past the window were measured


def test_specks_and_small_blobs_of_dot_colours():
    """Salt noise of the dots' colours in and around the windows: single pixels, 2 x 2 specks
    (merges), blobs just under and over min_area (ambiguous), over many frames."""
    rng = np.random.default_rng(5)
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    frames = []
    for k in range(12):
        image = frame(centres + [0.4 * k, 0.25 * k], seed=k)
        for _ in range(15 * k):  # none on the first frame: every dot is tracked from it
            r, c = (centres[rng.integers(5)][::-1] + rng.uniform(-45, 45, 2)).astype(int)
            size = rng.choice([1, 1, 1, 2, 2, 3, 3, 4]) if rng.uniform() < 0.3 else rng.choice([1, 2])
            image[r:r + size, c:c + size, :3] = COLORS[rng.integers(5)] * rng.uniform(0.6, 1.0)
        frames.append(image)
    found = track_both(frames)
    reasons = " ".join(r for d in found for r in d.reasons)
    assert "merges" in reasons or "ambiguous" in reasons
    assert sum(d.valid.sum() for d in found[1:]) > 10


def test_explicit_windows_of_every_size_against_the_reference():
    """DotTracker.track in windows of any size and place (thinner than one AVX2 step, at the
    image's edges and corners): a dot it tracks is the reference's, bit for bit; one it does
    not track is invalid in the reference."""
    from drake_vs.dots import _find_dot

    rng = np.random.default_rng(2)
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    centres[3] = [7.5, H - 9.2]
    image = frame(centres, radii=[6.0, 12.0, 9.0, 5.0, 12.0])
    det = DotDetector(COLORS)
    ref = DotDetector(COLORS, compiled=False)
    tracked_any = 0
    for trial in range(150):
        windows = np.empty((5, 4), np.int64)
        for k in range(5):
            half = rng.integers(1, 50, 2)
            u, v = centres[k] + rng.uniform(-15, 15, 2)
            windows[k] = [int(v) - half[0], int(v) + half[0] + rng.integers(0, 3),
                          int(u) - half[1], int(u) + half[1] + rng.integers(0, 3)]
        windows[:, :2] = np.clip(windows[:, :2], 0, H)
        windows[:, 2:] = np.clip(windows[:, 2:], 0, W)
        areas = np.where(rng.uniform(size=5) < 0.3, np.nan, np.pi * np.array([6.0, 12.0, 9.0, 5.0, 12.0]) ** 2)
        centroids, got_areas, tracked = det._tracker.track(image, windows, areas)
        labels = ref._window_labels(image, windows)
        for k in range(5):
            region = tuple(int(x) for x in windows[k])
            if region[0] >= region[1] or region[2] >= region[3]:
                assert not tracked[k]
                continue
            prev = None if np.isnan(areas[k]) else areas[k]
            u, v, area, reason = _find_dot(image, labels, k, region, COLORS, ref.params, prev, windowed=True)
            if tracked[k]:
                assert reason == "" and (u, v, area) == (centroids[k, 0], centroids[k, 1], got_areas[k])
                tracked_any += 1
            else:
                assert reason
    assert tracked_any > 100


def test_images_the_tracker_does_not_decide():
    """A frame whose middle row is uniform goes through check_image (it is not uniform: tracked
    as usual); a uniform, black or wrongly typed frame raises the reference's error, as does a
    previous frame of the wrong number of dots; lists are images too."""
    from drake_vs.dots import DotImageError, UniformImageError

    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    image = frame(centres)
    previous = DotDetector(COLORS).detect(image)
    striped = frame(centres + 0.3, seed=1)
    striped[H // 2, :, :3] = striped[0, 0, :3]
    py, cc = DotDetector(COLORS, compiled=False), DotDetector(COLORS)
    same_detections(py.detect(striped, previous), cc.detect(striped, previous))
    class Frame(np.ndarray):
        pass

    same_detections(py.detect(striped.view(Frame), previous), cc.detect(striped.view(Frame), previous))
    for bad, error in [(np.full((H, W, 4), 200, np.uint8), UniformImageError), (np.zeros((H, W, 3), np.uint8), DotImageError),
                       (image.astype(np.float32), DotImageError), (image[:, :, :2], DotImageError),
                       (np.zeros((0, W, 4), np.uint8), DotImageError), (image[:2, :2].tolist(), DotImageError)]:
        with pytest.raises(error) as expected:
            py.detect(bad, previous)
        with pytest.raises(error) as got:
            cc.detect(bad, previous)
        assert str(got.value) == str(expected.value)
    three = DotDetector(COLORS[:3])
    with pytest.raises(ValueError, match="previous detections are for 5 dots"):
        three.detect(image, previous)
    # A previous frame of float32 numbers is one detect never makes: the reference decides.
    from drake_vs.dots import DotDetections

    single = DotDetections(centroids=previous.centroids.astype(np.float32), areas=previous.areas.astype(np.float32),
                           valid=previous.valid, reasons=previous.reasons, searched_full_image=previous.searched_full_image)
    same_detections(py.detect(image, single), cc.detect(image, single))


def test_distance_parameters_beyond_a_byte_keep_the_python_path():
    assert not DotDetector(COLORS, DotDetectorParams(merge_distance=300)).compiled
    assert DotDetector(COLORS, DotDetectorParams(merge_distance=20, edge_band=5)).compiled
    params = DotDetectorParams(merge_distance=20, edge_band=5)
    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    track_both([frame(centres + 0.2 * k, seed=k) for k in range(3)], params=params)


@pytest.mark.parametrize("side", ["left", "right", "top", "bottom"])
def test_a_merge_decided_by_pixels_beyond_the_window(side):
    """A blob one pixel short of its window's edge and a speck of another dot's colour just
    past the edge, within merge_distance of it: the tracker labels the part of the blob's
    crop outside its window to see the merge (and to keep the speck out of the ring when it
    is further away)."""
    from drake_vs.dots import _classify, tracking_windows

    centres = BASE + [(W - 1) / 2, (H - 1) / 2]
    ref = DotDetector(COLORS, compiled=False)
    previous = ref.detect(frame(centres))
    k = 2
    r0, r1, c0, c1 = tracking_windows(previous, (H, W), ref.params)[k]
    axis, sign = {"left": (0, -1), "right": (0, 1), "top": (1, -1), "bottom": (1, 1)}[side]
    for shift in np.arange(20.0, 40.0, 0.125):  # move dot k until its blob ends 1 px short of the window edge
        moved = centres.copy()
        moved[k, axis] += sign * shift
        image = frame(moved, seed=1)
        blob = _classify(image[r0:r1, c0:c1], ref._projection, ref.params) == k
        rows, cols = np.flatnonzero(blob.any(axis=1)), np.flatnonzero(blob.any(axis=0))
        edge = {"left": cols[0] - 1, "right": (c1 - c0) - 2 - cols[-1], "top": rows[0] - 1,
                "bottom": (r1 - r0) - 2 - rows[-1]}[side]
        if edge == 0:
            break
    else:
        pytest.fail("no shift puts the blob 1 px short of the window edge")
    v, u = int(round(moved[k, 1])), int(round(moved[k, 0]))
    # 4 x 2 px past the window on that side (4 at distance 2 from the blob), then 2 px further.
    outside = {"left": (slice(v - 2, v + 2), slice(c0 - 2, c0)), "right": (slice(v - 2, v + 2), slice(c1, c1 + 2)),
               "top": (slice(r0 - 2, r0), slice(u - 2, u + 2)), "bottom": (slice(r1, r1 + 2), slice(u - 2, u + 2))}[side]
    for gap, verdict in ((0, "merges"), (2, "")):
        speck = image.copy()
        rs, cs = outside
        if gap:
            step = sign * gap
            rs = slice(rs.start + step, rs.stop + step) if axis == 1 else rs
            cs = slice(cs.start + step, cs.stop + step) if axis == 0 else cs
        speck[rs, cs, :3] = COLORS[0]
        py, cc = ref.detect(speck, previous), DotDetector(COLORS).detect(speck, previous)
        same_detections(py, cc)
        assert verdict in py.reasons[k] and (py.valid[k] == (verdict == ""))
