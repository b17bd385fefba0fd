"""plan.csv / plan.json / plan.png, and reading a saved plan back."""

import json

import numpy as np
import pytest

from drake_vs.planning.plan_io import PlanFileError, load_plan, plan_columns, write_plan
from drake_vs.planning.planner import make_plan
from drake_vs.planning.synthetic import generate_demonstrations, simulation_1


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    generated = generate_demonstrations(simulation_1(durations=[0.8, 0.9, 1.0]))
    plan = make_plan(generated.demonstrations, workcell=generated.workcell)
    out = tmp_path_factory.mktemp("plan")
    return plan, write_plan(plan, out), out


def test_round_trip(written):
    plan, _, out = written
    back = load_plan(out)
    for name in ("t", "features", "twists", "p_CO", "theta_u_CO", "depths", "q", "reference_features",
                 "reference_p_CO", "reference_twists"):
        np.testing.assert_array_equal(getattr(back, name), getattr(plan, name), err_msg=name)
    assert back.workcell.intrinsics == plan.workcell.intrinsics
    np.testing.assert_array_equal(back.workcell.X_WC.GetAsMatrix4(), plan.workcell.X_WC.GetAsMatrix4())
    np.testing.assert_array_equal(back.workcell.points_O, plan.workcell.points_O)
    assert back.solver == "Clarabel" and back.problem_size == plan.problem_size
    assert load_plan(out / "plan.csv").num_steps == plan.num_steps


def test_report_content(written):
    plan, paths, _ = written
    report = json.loads(paths["json"].read_text())
    assert report["solver"] == "Clarabel" and report["status"] == "kSolutionFound"
    assert report["solver_status"] == ["Solved"] and report["per_step"][0]["solver_status"] == "Solved"
    assert report["num_socps"] == plan.num_steps - 1 == len(report["per_step"])
    assert report["problem_size"] == {"variables": 50, "lorentz_cones": 8, "linear_equality_rows": 21,
                                      "linear_inequality_rows": 30, "bounding_box_rows": 39}
    # 6 + 12 + 3 + 6 + 8 + 12 + 3 variables; N + 2 cones; 12 + 3 + 6 equalities; 4N + 6 inequalities
    assert report["time"]["total_solve_s"] == pytest.approx(sum(s.solve_time for s in plan.steps))
    for group, entry in report["largest_violation"].items():
        assert entry["value"] == plan.max_violations()[group] and entry["unit"]
    assert report["per_step"][3]["violations"] == plan.steps[3].violations
    assert "image_envelope_max_px" in report["slack"] and report["workcell"]["intrinsics"]["width"] == 640
    assert report["columns"] == plan_columns(6)


def test_png_is_written(written):
    _, paths, _ = written
    data = paths["png"].read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000


def test_bad_plan_files(tmp_path, written):
    with pytest.raises(PlanFileError, match="no such plan file"):
        load_plan(tmp_path)
    _, paths, _ = written
    lines = paths["csv"].read_text().splitlines()
    (tmp_path / "plan.csv").write_text("\n".join([lines[0].replace(",q5,", ",q6,")] + lines[1:]) + "\n")
    with pytest.raises(PlanFileError, match=r"plan.csv: row 1: .*missing column\(s\) q5.*unexpected column\(s\) q6"):
        load_plan(tmp_path)
    bad = lines[3].split(",")
    bad[2] = "nan"
    (tmp_path / "plan.csv").write_text("\n".join(lines[:3] + [",".join(bad)] + lines[4:]) + "\n")
    with pytest.raises(PlanFileError, match=r"plan.csv: row 4, column 'v0': not a finite number"):
        load_plan(tmp_path)


def test_a_loaded_plan_can_be_plotted(written, tmp_path):
    from drake_vs.planning.plan_plot import plot_plan

    _, _, out = written
    path = plot_plan(load_plan(out), tmp_path / "loaded.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
