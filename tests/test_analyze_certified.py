"""`drake-vs analyze` reports the certified region of attraction beside the sampled one, and every
sampled start inside the certified set converged."""

import json

from drake_vs.analysis.certificate import certify_region
from drake_vs.analysis.region import SweepSpec, perturbed_X_CO
from drake_vs.analysis.report import analyze, write_report
from drake_vs.cli import main
from drake_vs.scenario import derive_geometry, load_scenario, make_intrinsics, target_points

TUTORIAL = load_scenario("tutorial4pts")
#: A sweep around the goal (rolls to 25 deg, depth ratios 0.7-1.3, small tilts and offsets): many
#: of its starts fall inside the certified set.
NEAR = SweepSpec(rolls_deg=(0.0, 10.0, 18.0, 30.0), depth_ratios=(0.7, 1.0, 1.3), random_samples=12, seed=2,
                 depth_modes=("current",), roll_range_deg=(0.0, 25.0), depth_ratio_range=(0.7, 1.3),
                 tilt_range_deg=(-4.0, 4.0), offset_range=(-0.04, 0.04), stop_tolerance=1e-4, duration=25.0)


def test_every_sampled_start_inside_the_certified_set_converged(tmp_path):
    report = analyze(TUTORIAL, NEAR)
    certified = report.certified["current"]
    cert, agreement = certified.certificate, certified.agreement
    # The set is the one certify_region gives for this scenario's numbers.
    geometry = derive_geometry(TUTORIAL)
    direct = certify_region(target_points(TUTORIAL), geometry.X_CO_desired, TUTORIAL.controller.gain, "current",
                            intrinsics=make_intrinsics(TUTORIAL))
    assert cert.rho == direct.rho and cert.max_roll_deg == direct.max_roll_deg
    # Which starts are inside, counted again from the sweep's records.
    starts = [perturbed_X_CO(geometry.X_CO_desired, r.perturbation) for r in report.region.records]
    inside = cert.contains_X_CO(starts)
    assert agreement.total == len(starts) == 24 and agreement.inside == int(inside.sum()) >= 5
    assert agreement.inside < agreement.total  # the sweep reaches beyond the certified set
    assert all(r.run_class == "converged" for r, ok in zip(report.region.records, inside) if ok)
    assert agreement.consistent and agreement.inside_converged == agreement.inside
    md = report.markdown()
    assert "## Certified region of attraction beside the sampled one" in md
    assert f"<= {cert.max_roll_deg:.1f} deg" in md and f"{agreement.inside} of 24 | {agreement.inside}" in md
    written = write_report(report, tmp_path)
    assert tmp_path / "certified.png" in written
    data = json.loads((tmp_path / "stability.json").read_text())["certified_region_of_attraction"]["current"]
    assert data["certified"] is True and data["sampled_sweep"]["consistent"] is True
    lo, hi = data["depth_ratio_interval"]
    assert lo < 1.0 < hi and data["max_roll_deg"] == cert.max_roll_deg


def test_analyze_cli_prints_the_certified_size_and_can_skip_it(tmp_path, capsys):
    assert main(["analyze", "tutorial4pts", "--out", str(tmp_path / "a"), "--rolls", "2", "--depths", "1",
                 "--depth-modes", "desired", "--tolerance", "1e-3", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "Certified region of attraction beside the sampled one" in printed and "| desired |" in printed
    assert (tmp_path / "a" / "certified.png").is_file()
    assert main(["analyze", "tutorial4pts", "--out", str(tmp_path / "b"), "--no-sweep", "--no-certificate"]) == 0
    assert "Certified region" not in capsys.readouterr().out
    assert "certified_region_of_attraction" not in json.loads((tmp_path / "b" / "stability.json").read_text())
