"""``drake-vs analyze`` for every law: local conditions on the law's own feature set, the
linearization (PBVS and hybrid: -lambda six times), and a report that says what it could not
analyse instead of raising."""

import json

import numpy as np
import pytest

from drake_vs.analysis.report import analyze, write_report
from drake_vs.scenario import load_scenario, scenario_with


def _scenario(law, **changes):
    return scenario_with(load_scenario("tutorial4pts"), **{"controller.law": law, **changes})


@pytest.mark.parametrize("law,changes", [
    ("pbvs", {"controller.pose_source": "true"}),
    ("pbvs", {"controller.pose_source": "true", "controller.pbvs_translation": "target_in_camera"}),
    ("pbvs", {}),  # estimated from exact pixels: the same linearization
    ("hybrid", {"controller.pose_source": "true"}),
])
def test_pose_laws_linearize_to_minus_lambda_six_times(law, changes):
    s = _scenario(law, **changes)
    report = analyze(s, None)
    gain, period = s.controller.gain, s.controller.period
    np.testing.assert_allclose(report.continuous.eigenvalues, np.full(6, -gain), atol=1e-8)
    assert report.continuous.drake_vs_finite_difference < 1e-7 and report.continuous.drake_vs_closed_form < 1e-9
    np.testing.assert_allclose(report.local.pose_rates, np.full(6, -gain), atol=1e-12)
    assert report.local.locally_stable and report.local.null_space_dimension == 0
    np.testing.assert_allclose(report.sampled.eigenvalues, np.full(6, 1 - gain * period), atol=1e-12)
    assert report.sampled.simulated_vs_closed_form < 1e-8 and report.sampled.gain_bound == pytest.approx(2 / period)
    assert report.lyapunov.decreasing_everywhere  # V = ||e||^2/2 of the law's own error
    assert f"Law `{law}`" in report.markdown()


def test_partitioned_is_linearized_and_the_report_says_what_it_cannot_analyse(tmp_path):
    """No -lambda L_hat^+ e form: local conditions and closed forms are 'not analysed' with the
    reason; the linearization is Drake's (checked by finite differences) and the simulated map."""
    s = _scenario("partitioned")
    report = analyze(s, None)
    assert report.local is None and report.continuous.A_closed_form is None and report.sampled.gain_bound is None
    assert report.continuous.stable and report.continuous.drake_vs_finite_difference < 1e-7
    assert report.sampled.stable
    # the simulated one-period map and Drake's continuous A agree to first order in T
    T = s.controller.period
    np.testing.assert_allclose(report.sampled.map_simulated, np.eye(6) + T * report.continuous.A_tangent_drake,
                               atol=5 * T * T)
    written = write_report(report, tmp_path)
    data = json.loads((tmp_path / "stability.json").read_text())
    assert data["law"] == "partitioned" and data["local"]["analysed"] is False
    assert "not v = -lambda L_hat^+ e" in data["local"]["reason"]
    assert "Not analysed" in (tmp_path / "stability.md").read_text() and "local conditions at the goal" in (tmp_path / "stability.md").read_text()
    assert all(p.exists() for p in written)


def test_analyze_cli_for_a_pose_law(tmp_path, capsys):
    from drake_vs.cli import main

    path = tmp_path / "hybrid.yaml"
    text = (load_scenario("rot90z").source and open(load_scenario("rot90z").source).read())
    path.write_text(text.replace("controller:\n", "controller:\n  law: hybrid\n"))
    assert main(["analyze", str(path), "--no-sweep", "--out", str(tmp_path / "out")]) == 0
    data = json.loads((tmp_path / "out" / "stability.json").read_text())
    eig = np.array(data["continuous_linearization"]["eigenvalues"])
    np.testing.assert_allclose(eig[:, 0], -0.5, atol=1e-8)
    assert data["law"] == "hybrid" and data["notes"]


def test_region_sweep_of_a_pose_law_uses_its_depth_mode():
    from drake_vs.analysis.region import SweepSpec

    s = _scenario("pbvs", **{"controller.pose_source": "true"})
    report = analyze(s, SweepSpec(rolls_deg=(0.0, 170.0), depth_ratios=(1.0,)), processes=1)
    assert report.region.spec.depth_modes == ("current",)
    assert report.region.fraction_converged("current") == 1.0
    assert any("depth modes are IBVS's choice" in note for note in report.notes)


def test_analyze_cli_for_the_partitioned_law_says_what_it_did_not_analyse(tmp_path, capsys):
    from drake_vs.cli import main
    from drake_vs.scenario import shipped_scenario_path

    path = tmp_path / "partitioned.yaml"
    path.write_text(shipped_scenario_path("tutorial4pts").read_text().replace("controller:\n",
                                                                              "controller:\n  law: partitioned\n"))
    assert main(["analyze", str(path), "--no-sweep", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "## Not analysed" in out and "not v = -lambda L_hat^+ e" in out
    page = (tmp_path / "out" / "index.html").read_text()
    assert "not analysed" in page and "law partitioned" in page


def test_every_verdict_is_a_region_class_with_a_colour():
    """A pose law's sweep can end pose_invalid: no run may drop out of the counts or the plot."""
    from drake_vs.analysis.region import CLASS_COLORS, CLASSES, classify
    from drake_vs.verdicts import Verdict

    for verdict in Verdict:
        assert classify(verdict.value, "") in CLASSES
    assert set(CLASSES) <= set(CLASS_COLORS)
