"""The default demo: the Puma loop closed through rendered pixels."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_vs import Verdict, load_scenario, scenario_with, simulate
from drake_vs.camera_frames import save_camera_frames
from drake_vs.loops import build_loop

from conftest import assert_png_drawn

DEMO = load_scenario("puma_rendered")
# A start with dot 1 (green) cut by the right border: cMo = (0.14, -0.03, 0.62) m, 36 deg.
EDGE_START = [24.223, 45.101, -198.908, 36.781, 66.101, -50.597]


@pytest.fixture(scope="module")
def demo():
    return simulate(DEMO)


def _first_frame(scenario):
    loop = build_loop(scenario)
    simulator = Simulator(loop.diagram)
    simulator.Initialize()  # the extractor samples at initialization
    context = simulator.get_context()
    fe, cam = loop.rendered.extractor, loop.point_camera
    return (loop, fe.pixels_output.Eval(fe.GetMyContextFromRoot(context)).reshape(-1, 2),
            cam.pixels_output.Eval(cam.GetMyContextFromRoot(context)).reshape(-1, 2),
            fe.valid_output.Eval(fe.GetMyContextFromRoot(context)),
            fe.detections_output.Eval(fe.GetMyContextFromRoot(context)))


def test_rendered_centroids_agree_with_the_ideal_projection_in_the_arm_diagram():
    """Within 0.3 px RMS at 640x480 (measured ~0.1 px: the disc tilted 36 deg shifts its image
    centroid by ~0.1 px from the projected centre, and VTK does not anti-alias)."""
    _, measured, ideal, valid, _ = _first_frame(DEMO)
    assert valid.all()
    rms = np.sqrt(np.mean(np.sum((measured - ideal) ** 2, axis=1)))
    assert rms < 0.3, rms


def test_demo_converges_within_a_pixel_and_millimetres(demo, tmp_path):
    s = demo.summary
    assert s.verdict == Verdict.CONVERGED, s.reason
    K = demo.loop.intrinsics
    final_px = demo.log.pixels[-1].reshape(-1, 2)
    desired_px = K.normalized_to_pixel(demo.loop.desired_features.reshape(-1, 2))
    assert np.abs(final_px - desired_px).max() < 1.0
    assert s.final_translation_error < 3e-3 and s.final_rotation_error < 5e-3
    # What the extractor measured agrees with the truth all along the run.
    log = demo.log
    true = np.column_stack([log.extra_columns[f"{c}_true{i}"] for i in range(4) for c in "xy"])
    assert np.abs(log.features - true).max() * K.fx < 0.5
    # The frames: start, middle, end.
    written = save_camera_frames(demo, tmp_path)
    assert [p.name for p in written] == ["frame_start.png", "frame_middle.png", "frame_end.png"]
    for p in written:
        assert_png_drawn(p, size=(640, 480))


def test_a_dot_cut_by_the_border_is_invalid_and_stops_the_run_with_a_verdict():
    s = scenario_with(DEMO, **{"robot.q_initial_deg": EDGE_START})
    _, _, _, valid, detections = _first_frame(s)
    assert valid.tolist() == [1.0, 0.0, 1.0, 1.0]
    assert "border" in detections.reasons[1]
    r = simulate(s)
    assert r.summary.verdict == Verdict.FEATURES_LOST
    assert "dot 1" in r.summary.reason and "border" in r.summary.reason and r.summary.final_time == 0.0


def test_continue_mode_servos_on_three_dots_until_the_fourth_returns():
    s = scenario_with(DEMO, **{"robot.q_initial_deg": EDGE_START, "simulation.on_feature_loss": "continue",
                               "simulation.duration": 2.0})
    r = simulate(s)
    valid = r.log.extra_columns["valid1"]
    assert valid[0] == 0.0 and valid[-1] == 1.0  # re-detected once fully inside the image
    assert r.log.error_norm[-1] < 0.6 * r.log.error_norm[np.argmax(valid > 0.5)]
    assert r.summary.verdict == Verdict.TIME_OUT


def test_tracking_keeps_dot_identities_through_a_quarter_turn_about_the_optical_axis():
    """Joint 6 turns the flange camera about its optical axis: 90 deg in 3 deg frames."""
    loop = build_loop(DEMO)
    context = loop.diagram.CreateDefaultContext()
    plant, model = loop.robot.plant, loop.robot.model_instance
    plant_context = plant.GetMyMutableContextFromRoot(context)
    fe, cam = loop.rendered.extractor, loop.point_camera
    fe_context = fe.GetMyMutableContextFromRoot(context)
    cam_context = cam.GetMyContextFromRoot(context)
    q = np.radians([0.0, 45.0, -180.0, 0.0, 45.0, 0.0])  # the goal: dots near the image corners
    first = None
    for step, angle in enumerate(np.radians(np.arange(0.0, 90.1, 3.0))):
        q[5] = angle
        plant.SetPositions(plant_context, model, q)
        sample = fe.measure(fe_context)
        fe_context.get_mutable_abstract_state(fe._state_index).set_value(sample)  # what its update does
        assert sample.valid.all(), sample.detections.summary()
        if step > 0:
            assert not sample.detections.searched_full_image.any()  # followed in windows, not re-found
        ideal = cam.pixels_output.Eval(cam_context).reshape(-1, 2)
        np.testing.assert_allclose(sample.pixels.reshape(-1, 2), ideal, atol=0.5)  # each dot its own point
        first = ideal if first is None else first
    # A quarter turn moved every dot to where a neighbour was (the square maps onto itself).
    moved = ideal
    assert min(np.linalg.norm(moved[0] - first[j]) for j in (1, 3)) < 2.0


@pytest.mark.parametrize("depth_source", ["image", "model"])
def test_rendered_log_rows_pair_each_frame_with_its_twist_and_depths(depth_source):
    """Row k: the features of frame k, their measured depths, and the twist the law computes
    from them (what the IK applies at t_k + latency); the duration is not a whole number of
    frames, so the last row is a frame too."""
    s = scenario_with(DEMO, **{"simulation.duration": 0.52, "sensor.depth_source": depth_source})
    r = simulate(s)
    log = r.log
    assert log.t[-1] == pytest.approx(15 / 30) and r.summary.final_time == pytest.approx(15 / 30)
    depths = np.column_stack([log.extra_columns[f"Z_measured{i}"] for i in range(4)])
    assert np.isfinite(depths).all()
    for k in range(len(log.t)):
        twist, _ = r.loop.controller.system.law_on(log.features[k], depths[k], r.loop.desired_features, r.loop.desired_depths)
        np.testing.assert_allclose(log.twist[k], twist, atol=1e-12)
    true = np.column_stack([log.extra_columns[f"{c}_true{i}"] for i in range(4) for c in "xy"])
    assert np.abs(log.features - true).max() * r.loop.intrinsics.fx < 0.5  # frame k, not k - 1
    if depth_source == "model":
        np.testing.assert_allclose(depths, log.depths, atol=1e-12)


def test_target_out_of_view_is_a_verdict_not_a_crash():
    q = np.array(DEMO.robot.q_initial_deg)
    q[0] += 40.0  # the camera swings away: only background (a uniform image)
    r = simulate(scenario_with(DEMO, **{"robot.q_initial_deg": q.tolist()}))
    assert r.summary.verdict == Verdict.FEATURES_LOST and "nothing in view" in r.summary.reason


def test_arm_linearization_of_the_rendered_demo_uses_the_ideal_camera():
    from drake_vs.analysis.arm import linearize_arm_loop

    lin = linearize_arm_loop(DEMO)
    assert lin.stable and abs(lin.slowest) == pytest.approx(1 - 0.5 / 30, abs=1e-3)
    assert "ideal camera" in lin.note


def test_pixel_noise_leaves_the_error_at_the_noise_floor():
    sigma = 0.5  # px on every centroid, every frame
    s = scenario_with(DEMO, **{"sensor.pixel_noise": sigma, "sensor.noise_seed": 3, "simulation.duration": 12.0})
    r = simulate(s)
    floor = np.sqrt(2 * 4) * sigma / r.loop.intrinsics.fx  # ||noise|| over 8 coordinates
    late = r.log.t > 10.0
    assert np.median(r.log.error_norm[late]) < 2.0 * floor
    assert r.summary.final_translation_error < 5e-3
    again = simulate(s)  # reproducible from the seed
    np.testing.assert_array_equal(again.log.features, r.log.features)


def test_pbvs_through_the_rendered_camera_reaches_the_goal_and_reports_the_pose_error():
    """PBVS on the pose estimated from the rendered dots (believed intrinsics): measured, the
    run converges at 18.9 s with the camera 1.9e-5 m and 3.2e-4 rad from the desired pose and
    a reprojection RMS of 0.005 px at the goal."""
    result = simulate(scenario_with(DEMO, **{"controller.law": "pbvs"}))
    s = result.summary
    assert s.verdict == Verdict.CONVERGED, s.reason
    assert s.final_translation_error < 1e-3 and s.final_rotation_error < 2e-3
    estimate = s.extra["pose_estimate"]
    assert estimate["invalid_rows"] == 0 and estimate["final_reprojection_rms_px"] < 0.1
    # The last row's law error is the one the judge judged (its reason, printed to 3 digits):
    # row k holds frame k's error, though the law acts on it a latency after the frame.
    judged = float(s.reason.split("||e|| = ")[1].split(" ")[0])
    assert s.extra["law"] == "pbvs" and judged < DEMO.simulation.stop_tolerance
    assert s.extra["final_law_error_norm"] == pytest.approx(judged, rel=5e-3)
    law_e = np.column_stack([v for k, v in result.log.columns().items() if k.startswith("law_e")])
    assert np.linalg.norm(law_e[-1]) == pytest.approx(judged, rel=5e-3)
