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
    """Labels of 2M random RGB values and of every colour around the saturation / value
    thresholds (the float32 tests that decide a label).  (All 2^24 colours were checked for
    the 4-, 5- and 6-colour palettes when the kernel was written.)"""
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
