"""``drake-vs compare``: every law from the same start, its figures and its files."""

import json

import numpy as np
import pytest

from drake_vs.cli import main
from drake_vs.compare import compare_laws, image_margins, parse_laws
from drake_vs.scenario import ScenarioError, load_scenario

from conftest import assert_png_drawn


@pytest.fixture(scope="module")
def out_of_view(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    return out, main(["compare", "pbvs_out_of_view", "--laws", "ibvs,pbvs", "--out", str(out)])


def test_pbvs_drives_points_out_of_the_image_where_ibvs_keeps_them(out_of_view, capsys):
    """The shipped pbvs_out_of_view pair: measured, PBVS's point 1 leaves the image at 0.6 s
    (15 px beyond the border) and the run stops; IBVS converges at 26.2 s, its points 133 px or
    more inside the border all along (it retreats to 2.98 m on the way: the price)."""
    out, code = out_of_view
    assert code == 0
    data = json.loads((out / "compare.json").read_text())
    ibvs, pbvs = data["laws"]["ibvs"], data["laws"]["pbvs"]
    assert ibvs["verdict"] == "converged" and ibvs["min_image_margin_px"] > 0 and ibvs["left_image_time"] is None
    assert pbvs["verdict"] == "features_lost" and pbvs["min_image_margin_px"] < 0
    assert 0 < pbvs["left_image_time"] <= pbvs["final_time"]
    assert ibvs["max_depth"] > pbvs["max_depth"]  # IBVS's price: it retreats
    assert ibvs["time_error_below_1e_3"] < ibvs["final_time"] and pbvs["time_error_below_1e_3"] is None


def test_compare_writes_its_files_and_shows_progress(out_of_view):
    out, _ = out_of_view
    text = (out / "compare.md").read_text()
    assert "| ibvs | converged |" in text and "| pbvs | features_lost |" in text
    assert_png_drawn(out / "compare.png")
    assert "compare.png" in (out / "index.html").read_text() or (out / "index.html").stat().st_size > 10000
    json.loads((out / "compare.json").read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))


def test_compare_reports_progress_per_law_on_stderr(tmp_path, capsys):
    code = main(["compare", "rot180z", "--laws", "pbvs,hybrid", "--out", str(tmp_path), "--no-plot"])
    err = capsys.readouterr().err
    assert code == 0
    assert "compare rot180z: pbvs (1/2)" in err and "compare rot180z: hybrid: converged" in err
    data = json.loads((tmp_path / "compare.json").read_text())
    for law in ("pbvs", "hybrid"):  # no retreat, and a pure turn: the camera centre does not move
        f = data["laws"][law]
        assert f["verdict"] == "converged" and f["max_depth"] <= f["initial_max_depth"] + 1e-9
        assert f["path_length"] < 1e-9 and f["straight_line_distance"] < 1e-12 and f["path_ratio"] is None
        assert f["time_pose_within_1mm_1mrad"] is not None
    assert not (tmp_path / "compare.png").exists()


@pytest.mark.parametrize("argv,message", [
    (["compare", "rot180z", "--laws", "ibvs,pbvz"], "--laws: unknown law(s) pbvz"),
    (["compare", "rot180z", "--laws", "ibvs,ibvs"], "--laws: a law is given twice"),
    (["compare", "puma_dynamic_vs"], "robot.control: compare runs each law through the resolved-rate loop"),
    (["compare", "no_such_scenario"], "no scenario file or shipped scenario named"),
])
def test_compare_bad_input_is_one_clear_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_image_margins_are_the_distance_to_the_nearest_border():
    pixels = np.array([[[10.0, 200.0], [639.0, 5.0], [-3.0, 100.0], [320.0, 240.0]]])
    depths = np.array([[1.0, 1.0, 1.0, -1.0]])
    margins = image_margins(pixels, 640, 480, depths)
    np.testing.assert_allclose(margins[0, :3], [10.5, 0.5, -2.5])
    assert margins[0, 3] == -np.inf


def test_parse_laws():
    assert parse_laws("ibvs, hybrid") == ("ibvs", "hybrid")
    with pytest.raises(ScenarioError, match="none given"):
        parse_laws(",")


def test_compare_on_an_arm_runs_every_law():
    """puma_eye_to_hand (shortened): every law through the resolved-rate loop; the camera is
    fixed in W, so its path is measured relative to the target the arm carries."""
    from drake_vs.scenario import scenario_with

    s = scenario_with(load_scenario("puma_eye_to_hand"), **{"simulation.duration": 1.0})
    comparison = compare_laws(s)
    assert [r.figures.law for r in comparison.runs] == ["ibvs", "pbvs", "hybrid", "partitioned"]
    for run in comparison.runs:
        f = run.figures
        assert f.verdict == "time_out" and f.min_image_margin_px > 0 and f.peak_linear_speed > 0
        assert 0 < f.path_length and f.straight_line_distance > 0.05
        assert np.ptp(run.camera_centre, axis=0).max() > 0.01


def test_camera_centres_in_the_target_frame():
    """p_OC = -R_CO^T p_CO, checked against the inverse of a RigidTransform."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from drake_vs.compare import camera_centres_in_target
    from drake_vs.se3 import pose_vector_from_rigid_transform

    X_CO = RigidTransform(RollPitchYaw(0.3, -0.2, 1.1), [0.1, -0.2, 0.9])
    p_OC = camera_centres_in_target(pose_vector_from_rigid_transform(X_CO)[None, :])[0]
    np.testing.assert_allclose(p_OC, X_CO.inverse().translation(), atol=1e-15)
