"""The robustness study: its error model, its metrics (checked against the run summaries and a
direct RMS), its outputs, and laws refused cleanly."""

import json

import numpy as np
import pytest

from drake_vs.cli import main
from drake_vs.scenario import ScenarioError, believed_intrinsics, load_scenario, make_intrinsics, scenario_with
from drake_vs.simulation import simulate
from drake_vs.studies import LocalPool
from drake_vs.studies.robustness import calibration_overrides, check_laws, run_robustness, trial_signs

SHORT = scenario_with(load_scenario("tutorial4pts"), **{"simulation.duration": 12.0, "simulation.stop_tolerance": 1e-4})


def test_error_model_believes_every_intrinsic_off_by_one_plus_s_eps():
    signs = trial_signs(50, seed=3)
    assert signs.shape == (50, 4) and set(np.unique(signs)) == {-1.0, 1.0}
    np.testing.assert_array_equal(signs, trial_signs(50, seed=3))
    assert 0.3 < (signs > 0).mean() < 0.7
    K = make_intrinsics(SHORT)
    for s in signs[:4]:
        Kb = believed_intrinsics(scenario_with(SHORT, **calibration_overrides(SHORT, 0.2, s)))
        np.testing.assert_allclose([Kb.fx, Kb.fy, Kb.cx, Kb.cy],
                                   [(1 + 0.2 * s[0]) * K.fx, (1 + 0.2 * s[1]) * K.fy, (1 + 0.2 * s[2]) * K.cx,
                                    (1 + 0.2 * s[3]) * K.cy], rtol=1e-15)


def test_the_study_metrics_are_the_runs_measured_another_way():
    study = run_robustness(SHORT, ["ibvs"], [0, 10, 40], trials=2, seed=1, executor=LocalPool(1), progress=False)
    assert [(r["law"], r["error_percent"], r["trials"]) for r in study.rows] == [
        ("ibvs", 0.0, 1), ("ibvs", 10.0, 2), ("ibvs", 40.0, 2)]
    signs = trial_signs(2, 1)
    nominal = simulate(SHORT)
    for record in study.records:
        eps, trial = record["param.error_percent"], record["param.trial"]
        overrides = calibration_overrides(SHORT, eps / 100, signs[trial]) if eps else {}
        alone = simulate(scenario_with(SHORT, **overrides))
        # steady-state error per axis: |p_CO(final) - p_CO*|, whose norm the summary gives
        steady = np.array([record[f"metric.steady_{a}_mm"] for a in "xyz"])
        assert np.linalg.norm(steady) / 1e3 == pytest.approx(alone.summary.final_translation_error, rel=1e-9)
        assert record["verdict"] == alone.summary.verdict
        # RMS against the nominal run, the shorter run held at its last row
        K = max(len(alone.log.t), len(nominal.log.t))
        pad = lambda p: np.vstack([p, np.repeat(p[-1:], K - len(p), axis=0)])  # noqa: E731
        rms = np.sqrt(((pad(alone.log.p_CO) - pad(nominal.log.p_CO)) ** 2).mean(axis=0)) * 1e3
        np.testing.assert_allclose([record[f"metric.rms_{a}_mm"] for a in "xyz"], rms, rtol=1e-9, atol=1e-12)
        assert record["metric.rms_total_mm"] == pytest.approx(np.sqrt((rms ** 2).sum()), rel=1e-12)
        # final image error: mean pixel distance to what the true camera sees at the goal
        goal = simulate(scenario_with(SHORT, **{"poses.X_CO_initial": SHORT.poses.X_CO_desired,
                                                "simulation.duration": 0.04})).log.pixels[0].reshape(-1, 2)
        final = alone.log.pixels[-1].reshape(-1, 2)
        assert record["metric.final_image_error_px"] == pytest.approx(
            np.linalg.norm(final - goal, axis=1).mean(), rel=1e-6, abs=1e-9)
    assert study.rows[0]["rms_total_mm"] == 0.0 and study.rows[2]["rms_total_mm"] > study.rows[1]["rms_total_mm"] > 0


def test_unknown_laws_are_refused_and_defaults_keep_the_available_ones():
    assert check_laws(SHORT, ["ibvs", "pbvs", "hybrid"], requested=False)[0] == ["ibvs", "pbvs", "hybrid"]
    with pytest.raises(ScenarioError, match="--laws: 'nosuch': .*unknown value 'nosuch'"):
        check_laws(SHORT, ["ibvs", "nosuch"], requested=True)


def test_cli_writes_the_table_and_refuses_a_bad_law(tmp_path, capsys):
    assert main(["study", "robustness", "tutorial4pts", "--laws", "ibvs,foo", "--out", str(tmp_path)]) == 2
    assert "--laws: 'foo'" in capsys.readouterr().err
    out = tmp_path / "r"
    assert main(["study", "robustness", "tutorial4pts", "--laws", "ibvs,pbvs", "--errors", "0,20", "--trials", "2",
                 "--duration", "6", "--processes", "1", "--quiet", "--out", str(out)]) == 0
    md = (out / "robustness.md").read_text()
    assert "## IBVS" in md and "## PBVS" in md and "| 20 |" in md and "RMS total (mm)" in md
    data = json.loads((out / "robustness.json").read_text())
    assert data["laws"] == ["ibvs", "pbvs"] and len(data["runs"]) == 6 and data["errors_percent"] == [0.0, 20.0]
    csv_lines = (out / "robustness.csv").read_text().splitlines()
    assert csv_lines[0].startswith("law,error_percent,trials,converged_rate") and len(csv_lines) == 5
    assert (out / "robustness.png").stat().st_size > 20_000


def test_bad_error_levels_are_refused(capsys):
    with pytest.raises(SystemExit):
        main(["study", "robustness", "tutorial4pts", "--errors", "0,150"])
    assert "percentages must be in [0, 100)" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["puma_eye_in_hand", "puma_eye_to_hand"])
def test_the_study_runs_on_the_arm_scenarios(name, tmp_path):
    scenario = scenario_with(load_scenario(name), **{"simulation.duration": 0.5})
    study = run_robustness(scenario, ["ibvs"], [0, 20], trials=1, seed=0, executor=LocalPool(1), progress=False)
    assert [r["error"] for r in study.records] == ["", ""]
    nominal, perturbed = study.records
    assert nominal["metric.rms_total_mm"] == 0.0 and perturbed["metric.rms_total_mm"] > 0.0


E2H_SHORT = scenario_with(load_scenario("puma_eye_to_hand"), **{"simulation.duration": 1.0})


def test_extrinsic_axes_are_unit_per_trial_and_leave_the_intrinsic_signs_alone():
    from drake_vs.studies.robustness import extrinsic_overrides, trial_axes

    axes = trial_axes(200, seed=4)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_array_equal(axes, trial_axes(200, seed=4))
    assert np.abs(axes.mean(axis=0)).max() < 0.15  # spread over the sphere
    np.testing.assert_array_equal(trial_signs(5, 4), np.where(np.random.default_rng(4).random((5, 4)) < 0.5, -1.0, 1.0))
    r = extrinsic_overrides(5.0, axes[0])["sensor.calibration_error.extrinsic_rotation_deg"]
    assert np.linalg.norm(r) == pytest.approx(5.0, rel=1e-15)


def test_the_extrinsic_block_and_its_base_offset_are_the_runs_measured_another_way():
    """Each run is its scenario simulated alone; the base offset is |(R - I) p_CO(final)| (R the
    believed-to-true rotation, here from scipy) = |X_WC_believed p_CO - p_WO| from the log."""
    from scipy.spatial.transform import Rotation

    from drake_vs.scenario import believed_camera_mount
    from drake_vs.studies.robustness import extrinsic_overrides, trial_axes

    study = run_robustness(E2H_SHORT, ["ibvs"], [], trials=2, seed=5, executor=LocalPool(1), progress=False,
                           extrinsic_deg=[4])
    assert study.errors_percent == [] and study.extrinsic_deg == [0.0, 4.0]
    assert [(r["block"], r["extrinsic_deg"], r["trials"]) for r in study.rows] == [("extrinsic", 0.0, 1),
                                                                                   ("extrinsic", 4.0, 2)]
    assert study.rows[0]["base_offset_mm"] == 0.0 and study.rows[0]["rms_total_mm"] == 0.0
    axes = trial_axes(2, 5)
    offsets = []
    for record in study.records[1:]:
        r_deg = 4.0 * axes[record["param.trial"]]
        alone = simulate(scenario_with(E2H_SHORT, **extrinsic_overrides(4.0, axes[record["param.trial"]])))
        steady = np.array([record[f"metric.steady_{a}_mm"] for a in "xyz"])
        assert np.linalg.norm(steady) / 1e3 == pytest.approx(alone.summary.final_translation_error, rel=1e-9)
        p_CO = alone.log.p_CO[-1]
        R = Rotation.from_rotvec(np.radians(r_deg)).as_matrix()
        assert record["metric.base_offset_mm"] == pytest.approx(np.linalg.norm((R - np.eye(3)) @ p_CO) * 1e3,
                                                                rel=1e-9)
        X_WCb = believed_camera_mount(alone.loop.scenario).X_parent_C
        assert record["metric.base_offset_mm"] == pytest.approx(
            np.linalg.norm(X_WCb @ p_CO - alone.log.pose_WO[-1, 4:]) * 1e3, rel=1e-6)
        offsets.append(record["metric.base_offset_mm"])
    # about theta |p_CO| sin(angle between the axis and p_CO): 4 deg at 0.3 m is at most 21 mm
    assert study.rows[1]["base_offset_mm"] == pytest.approx(np.mean(offsets), rel=1e-12)
    assert 1.0 < study.rows[1]["base_offset_mm"] < 21.0


def test_cli_refuses_extrinsic_errors_off_eye_to_hand_and_writes_the_extrinsic_block(tmp_path, capsys):
    for name, has in [("tutorial4pts", "a free camera"), ("puma_eye_in_hand", "robot.mount: eye_in_hand")]:
        assert main(["study", "robustness", name, "--extrinsic-errors", "0,2", "--out", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"drake-vs: error: --extrinsic-errors: {name} has {has}; an extrinsic error rotates") \
            and "Traceback" not in err
        assert not (tmp_path / name).exists()
    with pytest.raises(SystemExit):
        main(["study", "robustness", "puma_eye_to_hand", "--extrinsic-errors", "0,200"])
    assert "rotation angles must be in [0, 180] deg" in capsys.readouterr().err
    out = tmp_path / "e2h"
    assert main(["study", "robustness", "puma_eye_to_hand", "--extrinsic-errors", "3", "--errors", "10", "--laws",
                 "ibvs", "--trials", "1", "--duration", "0.5", "--processes", "1", "--quiet", "--out", str(out)]) == 0
    md = (out / "robustness.md").read_text()
    assert "## IBVS\n" in md and "## IBVS: extrinsic rotation error" in md and "| rotation (deg) |" in md
    data = json.loads((out / "robustness.json").read_text())
    assert data["extrinsic_deg"] == [0.0, 3.0] and data["errors_percent"] == [0.0, 10.0] and len(data["runs"]) == 3
    csv_lines = (out / "robustness.csv").read_text().splitlines()
    assert csv_lines[0].startswith("law,block,error_percent,extrinsic_deg,trials,converged_rate")
    assert csv_lines[0].endswith(",failed,base_offset_mm") and len(csv_lines) == 5
    assert (out / "robustness.png").stat().st_size > 20_000


def test_the_batched_study_gives_the_per_run_study():
    """Every law's runs batched (the default: ibvs, and pbvs with its pose estimate) and one by
    one (``batch=False``): the same records and summary rows (timings aside), to 1e-9."""
    import math

    from drake_vs.studies import comparable

    args = (SHORT, ["ibvs", "pbvs"], [0, 10, 40], 3, 2)
    batched = run_robustness(*args, executor=LocalPool(1), progress=False)
    alone = run_robustness(*args, executor=LocalPool(1), progress=False, batch=False)
    assert batched.executor == "ibvs, pbvs: batched diagram (in-process)"
    assert alone.executor == "ibvs, pbvs: in-process"
    ibvs = [r for r in batched.records if r["param.law"] == "ibvs" and r["param.error_percent"] > 0]
    assert len(ibvs) == 6 and all(r["worker"].endswith(":batched") for r in batched.records[2:])

    def close(a, b):
        if isinstance(a, float) and isinstance(b, float):
            return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-9, abs=1e-9)
        return a == b

    for a, b in zip(batched.records, alone.records):
        a, b = comparable(a), comparable(b)
        assert a.keys() == b.keys() and all(close(a[k], b[k]) for k in a), a["key"]
    for a, b in zip(batched.rows, alone.rows):
        assert a.keys() == b.keys() and all(close(a[k], b[k]) for k in a), a
    assert len({r["verdict"] for r in ibvs}) >= 2
