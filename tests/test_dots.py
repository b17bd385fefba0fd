"""Coloured dot detection and tracking (drake_vs.dots) on synthetic anti-aliased images.

The discs are drawn by :func:`drake_vs.dots.draw_dots` with exact-ish coverage per pixel
(8 x 8 supersampling), so the true centroid of each disc is its centre to ~1e-3 px.
"""

import numpy as np
import pytest

from drake_vs.dots import (
    DEFAULT_DOT_COLORS,
    DotDetector,
    DotDetectorParams,
    DotImageError,
    check_dot_colors,
    check_image,
    classify_colors,
    detect_dots,
    dot_hues,
    draw_dots,
    sample_depths,
    tracking_windows,
)

H, W = 480, 640
COLORS = DEFAULT_DOT_COLORS[:5]


def shading(gx=0.3, gy=-0.15, base=0.85):
    """A linear illumination gradient across the image (multiplicative)."""
    cc, rr = np.meshgrid(np.arange(W), np.arange(H))
    return base + gx * (cc / W - 0.5) + gy * (rr / H - 0.5)


def pattern(angle=0.0, centre=((W - 1) / 2, (H - 1) / 2), scale=1.0):
    """Five dot centres (u, v) at irregular positions, rotated by ``angle`` about ``centre``."""
    base = np.array([[-120.3, -80.7], [95.55, -70.2], [10.1, 20.9], [-100.8, 110.35], [130.45, 90.6]]) * scale
    c, s = np.cos(angle), np.sin(angle)
    return base @ np.array([[c, s], [-s, c]]) + np.asarray(centre)


def test_centroids_are_sub_pixel_under_shading_and_noise(rng):
    centres = pattern()
    radii = np.array([5.0, 7.3, 9.0, 10.5, 12.0])
    tint = np.array([0.9, 0.75, 1.0, 0.8, 0.95])[:, None]  # darker and lighter dots
    image = draw_dots((H, W), centres, radii, COLORS * tint, shading=shading(), noise_std=2.0, rng=rng)
    found = detect_dots(image, COLORS)
    assert found.valid.all(), found.summary()
    assert found.reasons == ("",) * 5
    error = np.linalg.norm(found.centroids - centres, axis=1)
    assert error.max() < 0.05, error
    # The coverage-weighted area is the disc area to a few percent.
    np.testing.assert_allclose(found.areas, np.pi * radii ** 2, rtol=0.05)
    np.testing.assert_allclose(found.radii, radii, rtol=0.03)


def test_pixel_convention_pixel_centres_at_integers():
    image = draw_dots((60, 80), [[40.0, 25.0]], 6.0, COLORS[:1])
    found = detect_dots(image, COLORS[:1])
    np.testing.assert_allclose(found.centroids[0], [40.0, 25.0], atol=0.01)  # not (40.5, 25.5)


def test_rgb_and_rgba_give_the_same_result(rng):
    image = draw_dots((H, W), pattern(), 8.0, COLORS, shading=shading(), noise_std=1.0, rng=rng)
    a = detect_dots(image, COLORS)
    b = detect_dots(np.ascontiguousarray(image[:, :, :3]), COLORS)
    np.testing.assert_array_equal(a.centroids, b.centroids)


def test_identity_is_the_colour(rng):
    # Six dots drawn in a shuffled order and positions: each index is found at its own colour's disc.
    colors = DEFAULT_DOT_COLORS
    centres = np.array([[100.2, 100.7], [300.4, 90.1], [520.9, 120.3], [110.5, 380.6], [320.3, 360.2], [530.6, 390.8]])
    order = rng.permutation(6)
    image = draw_dots((H, W), centres[order], 9.0, colors[order] * 0.85, shading=shading(), noise_std=2.0, rng=rng)
    found = detect_dots(image, colors)
    assert found.valid.all(), found.summary()
    np.testing.assert_allclose(found.centroids[order], centres[order], atol=0.05)
    # The colour of the palette need not be the rendered one exactly: hue is what counts.
    shaded = detect_dots(image, (colors.astype(float) * 0.6).astype(np.uint8))
    np.testing.assert_allclose(shaded.centroids, found.centroids, atol=1e-9)


def test_tracking_through_a_90_degree_rotation_keeps_identities(rng):
    detector = DotDetector(COLORS)
    radii = np.array([6.0, 7.0, 8.0, 9.0, 10.0])
    previous = None
    angles = np.radians(np.arange(0.0, 90.1, 3.0))
    for k, angle in enumerate(angles):
        centres = pattern(angle)
        image = draw_dots((H, W), centres, radii, COLORS, shading=shading(), noise_std=2.0, rng=rng)
        found = detector.detect(image, previous)
        assert found.valid.all(), f"at {np.degrees(angle):.0f} deg: {found.summary()}"
        np.testing.assert_allclose(found.centroids, centres, atol=0.05)
        assert found.searched_full_image.all() == (k == 0)  # windows after the first frame
        previous = found
    # After the quarter turn every dot sits where its predecessor in the pattern order was not:
    # identities followed the colours, not the positions.
    np.testing.assert_allclose(previous.centroids, pattern(np.pi / 2), atol=0.05)


def test_windowed_tracking_measures_what_the_full_frame_search_measures(rng):
    """Tracking classifies and labels only the windows around the previous centroids; each dot's
    centroid and area are those the whole-image search finds in the same frame."""
    detector = DotDetector(COLORS)
    radii = np.array([5.0, 7.5, 9.0, 11.0, 14.0])
    previous = None
    for k, angle in enumerate(np.radians(np.arange(0.0, 30.0, 1.5))):
        image = draw_dots((H, W), pattern(angle), radii, COLORS, shading=shading(), noise_std=2.0, rng=rng)
        full = detector.detect(image)
        if previous is not None:
            windowed = detector.detect(image, previous)
            assert windowed.valid.all() and not windowed.searched_full_image.any(), windowed.summary()
            np.testing.assert_allclose(windowed.centroids, full.centroids, rtol=0, atol=1e-9)
            np.testing.assert_allclose(windowed.areas, full.areas, rtol=1e-12)
        previous = full


def test_tracking_windows_are_around_the_previous_centroids():
    image = draw_dots((H, W), pattern(), 8.0, COLORS)
    params = DotDetectorParams(window_radius_factor=3.0, window_margin=8.0)
    found = detect_dots(image, COLORS, params)
    windows = tracking_windows(found, (H, W), params)
    half = 3.0 * 8.0 + 8.0
    for (r0, r1, c0, c1), (u, v) in zip(windows, found.centroids):
        assert r0 <= v - half + 1 and r1 >= v + half and c0 <= u - half + 1 and c1 >= u + half
        assert r1 - r0 <= 2 * half + 6 and c1 - c0 <= 2 * half + 6


def test_dot_leaving_the_image_is_invalid_with_a_reason():
    detector = DotDetector(COLORS)
    centres = pattern()
    previous = None
    reasons = []
    for u in np.arange(centres[4, 0], W + 20.0, 6.0):  # dot 4 moves right, out of the image
        centres[4, 0] = u
        found = detector.detect(draw_dots((H, W), centres, 8.0, COLORS), previous)
        assert found.valid[:4].all(), found.summary()
        if u + 8.0 < W - 3:
            assert found.valid[4], f"u = {u}: {found.summary()}"
        else:
            assert not found.valid[4] and np.isnan(found.centroids[4]).all()
            reasons.append(found.reasons[4])
        previous = found
    assert any("touches the image border" in r for r in reasons), reasons
    assert "not found" in reasons[-1], reasons[-1]
    assert reasons[-1].startswith("dot 4 (RGB (255, 0, 255))")


def test_merging_dots_are_invalid():
    detector = DotDetector(COLORS)
    centres = pattern()
    previous = detector.detect(draw_dots((H, W), centres, 9.0, COLORS))
    assert previous.valid.all()
    # Dot 1 walks onto dot 2 (drawn over it).
    target = centres[2].copy()
    seen = []
    for s in np.linspace(0.0, 1.0, 40):
        centres[1] = (1 - s) * pattern()[1] + s * (target + [12.0, 0.0])
        found = detector.detect(draw_dots((H, W), centres, 9.0, COLORS), previous)
        seen.append(found)
        previous = found
    last = seen[-1]
    assert not last.valid[2] and not last.valid[1], last.summary()
    assert "merges with dot 1" in last.reasons[2] and "merges with dot 2" in last.reasons[1]
    assert last.valid[[0, 3, 4]].all()
    # While they were apart, both were valid.
    assert seen[0].valid.all()


def test_area_jump_is_invalid():
    detector = DotDetector(COLORS)
    radii = np.full(5, 6.0)
    previous = detector.detect(draw_dots((H, W), pattern(), radii, COLORS))
    radii[3] = 10.0  # area x 2.8 in one frame
    found = detector.detect(draw_dots((H, W), pattern(), radii, COLORS), previous)
    assert not found.valid[3] and "area jumped" in found.reasons[3], found.summary()
    assert found.valid[[0, 1, 2, 4]].all()
    # Next frame the dot is searched over the whole image again and found.
    again = detector.detect(draw_dots((H, W), pattern(), radii, COLORS), found)
    assert again.valid.all() and again.searched_full_image[3] and not again.searched_full_image[0]


def test_missing_dot_is_invalid():
    centres = pattern()
    image = draw_dots((H, W), centres[[0, 1, 3, 4]], 8.0, COLORS[[0, 1, 3, 4]])
    found = detect_dots(image, COLORS)
    assert found.valid.tolist() == [True, True, False, True, True]
    assert "not found: no pixel of its colour in the image" in found.reasons[2]
    assert np.isnan(found.centroids[2]).all() and np.isnan(found.areas[2])


def test_two_blobs_of_one_colour_are_ambiguous_not_guessed():
    centres = np.vstack([pattern(), [[600.0, 40.0]]])
    image = draw_dots((H, W), centres, 8.0, np.vstack([COLORS, COLORS[:1]]))
    found = detect_dots(image, COLORS)
    assert not found.valid[0] and "ambiguous: 2 blobs" in found.reasons[0]
    assert found.valid[1:].all()


def test_small_specks_are_ignored_and_reported():
    centres = np.vstack([pattern(), [[600.0, 40.0]]])
    radii = np.r_[np.full(5, 8.0), 1.2]  # a speck of dot 0's colour: below min_area
    found = detect_dots(draw_dots((H, W), centres, radii, np.vstack([COLORS, COLORS[:1]])), COLORS)
    assert found.valid.all()
    alone = detect_dots(draw_dots((H, W), [[600.0, 40.0], [300.0, 200.0]], [1.2, 8.0], COLORS[:2]), COLORS[:2])
    assert not alone.valid[0] and "too small" in alone.reasons[0]


def test_jump_outside_the_window_is_invalid_then_reacquired():
    detector = DotDetector(COLORS)
    centres = pattern()
    previous = detector.detect(draw_dots((H, W), centres, 8.0, COLORS))
    centres[0] += [150.0, 60.0]  # far outside its window
    found = detector.detect(draw_dots((H, W), centres, 8.0, COLORS), previous)
    assert not found.valid[0] and "not found" in found.reasons[0] and "tracking window" in found.reasons[0]
    again = detector.detect(draw_dots((H, W), centres, 8.0, COLORS), found)
    assert again.valid.all()
    np.testing.assert_allclose(again.centroids[0], centres[0], atol=0.05)


@pytest.mark.parametrize("image, message", [
    (np.zeros((480, 640, 4), np.uint8), "image is all black"),
    (np.full((480, 640, 3), 128, np.uint8), "image is uniform (all pixels equal RGB (128, 128, 128))"),
    (np.zeros((0, 640, 4), np.uint8), "image is empty"),
    (np.zeros((480, 640), np.uint8), "must be H x W x 3"),
    (np.zeros((480, 640, 3), np.float32), "must be uint8"),
])
def test_images_without_anything_to_detect_raise_clearly(image, message):
    with pytest.raises(DotImageError, match="nothing to detect|must be") as info:
        detect_dots(image, COLORS)
    assert message in str(info.value)
    assert isinstance(info.value, ValueError)


def test_uniform_alpha_does_not_hide_content():
    image = draw_dots((H, W), pattern(), 8.0, COLORS)
    image[:, :, 3] = 0
    assert check_image(image) is not None


def test_colour_validation():
    with pytest.raises(ValueError, match="apart in hue"):
        check_dot_colors([[255, 0, 0], [255, 60, 0]])  # red and red-orange: 14 deg apart
    with pytest.raises(ValueError, match="too dark or unsaturated"):
        check_dot_colors([[255, 0, 0], [200, 200, 190]])  # grey is the plate's colour
    with pytest.raises(ValueError, match="N x 3"):
        check_dot_colors([1, 2, 3])
    assert check_dot_colors(DEFAULT_DOT_COLORS).dtype == np.uint8


def test_classification_ignores_plate_background_and_dark_pixels():
    hues = dot_hues(DEFAULT_DOT_COLORS)
    pixels = np.array([[[215, 215, 215], [204, 229, 255], [20, 0, 0], [0, 0, 0], [250, 250, 250],
                        [200, 30, 30], [60, 120, 60], [230, 230, 20], [200, 100, 200]]], dtype=np.uint8)
    labels = classify_colors(pixels, hues, DotDetectorParams())
    # plate, VTK's light-blue background, too dark, black, white; red, darker green, yellow, a mix of
    # magenta with the plate (still magenta's hue, saturation 0.5).
    assert labels.tolist() == [[-1, -1, -1, -1, -1, 0, 1, 3, 4]]


def test_params_are_validated():
    with pytest.raises(ValueError, match="min_area"):
        DotDetectorParams(min_area=50, max_area=10)
    with pytest.raises(ValueError, match="hue_tolerance_deg"):
        DotDetectorParams(hue_tolerance_deg=0)


def test_sample_depths():
    centres = pattern()
    found = detect_dots(draw_dots((H, W), centres, 8.0, COLORS), COLORS)
    cc, rr = np.meshgrid(np.arange(W), np.arange(H))
    depth = (0.5 + 1e-4 * cc + 2e-4 * rr).astype(np.float32)[:, :, None]  # a tilted plane
    depth[int(centres[1, 1]), int(centres[1, 0])] = np.inf  # too far: ignored
    z = sample_depths(depth, found)
    np.testing.assert_allclose(z, 0.5 + 1e-4 * centres[:, 0] + 2e-4 * centres[:, 1], atol=2e-4)
    found_missing = detect_dots(draw_dots((H, W), centres[:4], 8.0, COLORS[:4]), COLORS)
    assert np.isnan(sample_depths(depth, found_missing)[4])
    assert np.isnan(sample_depths(np.zeros((H, W), np.float32), found)).all()  # 0 = too close
