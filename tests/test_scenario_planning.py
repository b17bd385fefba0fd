"""The planning scenarios: the ``demonstrations`` and ``planning`` sections, their errors (file,
dotted field, value), the work cell built from the typed scenario, and the shipped
``plan_sim1`` / ``plan_sim2`` against the plans they describe."""

import re
from pathlib import Path

import numpy as np
import pytest

from drake_vs.planning import (
    SmootherConfig,
    SyntheticDemonstrationsConfig,
    eye_to_hand_workcell,
    simulation_1,
    simulation_2,
    write_demonstrations,
)
from drake_vs.scenario import (
    DemonstrationsConfig,
    PlanningSection,
    ScenarioError,
    load_scenario,
    planning_workcell,
    scenario_from_yaml,
    scenario_to_yaml,
    shipped_scenario_names,
    shipped_scenario_path,
)
from drake_vs.scenario.loading import schema_fields
from drake_vs.scenario_planning import plan_scenario, scenario_demonstrations
from drake_vs.se3 import theta_u_from_rotation_matrix

BASE = shipped_scenario_path("plan_sim1").read_text()
DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"


def test_shipped_planning_scenarios_are_the_seed_presets_in_the_eye_to_hand_cell():
    assert {"plan_sim1", "plan_sim2"} <= set(shipped_scenario_names())
    reference = eye_to_hand_workcell()            # the shipped puma_eye_to_hand cell
    for name, preset in (("plan_sim1", simulation_1), ("plan_sim2", simulation_2)):
        scenario = load_scenario(name)
        assert scenario.demonstrations.synthetic == preset(points=None)
        cell = planning_workcell(scenario)
        np.testing.assert_array_equal(cell.points_O, preset().points)
        np.testing.assert_array_equal(cell.X_WC.GetAsMatrix4(), reference.X_WC.GetAsMatrix4())
        np.testing.assert_array_equal(cell.X_EO.GetAsMatrix4(), reference.X_EO.GetAsMatrix4())
        assert cell.intrinsics == reference.intrinsics
        np.testing.assert_allclose(cell.q_guess, np.radians(scenario.robot.q_initial_deg), rtol=1e-15)
        assert cell.joint_limits is None


@pytest.mark.parametrize("name", ["plan_sim1", "plan_sim2"])
def test_shipped_start_and_goal_are_the_plans_first_and_last_rows(name):
    """robot.q_initial_deg is the plan's start (and, being where the planner solves from, a fixed
    point of it); poses.X_CO_desired its end pose.  Measured: 5e-7 deg, 5e-10 m, 1.2e-9 rad."""
    scenario = load_scenario(name)
    plan = plan_scenario(scenario).plan
    np.testing.assert_allclose(np.degrees(plan.q[0]), scenario.robot.q_initial_deg, atol=1e-5)
    X = scenario.poses.X_CO_desired.GetDeterministicValue()
    np.testing.assert_allclose(X.translation(), plan.p_CO[-1], atol=1e-8)
    np.testing.assert_allclose(theta_u_from_rotation_matrix(X.rotation().matrix()), plan.theta_u_CO[-1], atol=1e-8)


def _edit(old, new, text=BASE):
    assert old in text, old
    return text.replace(old, new)


_ROBOT = BASE[BASE.index("robot:"):BASE.index("demonstrations:")]
_DEMOS = BASE[BASE.index("demonstrations:"):BASE.index("planning:")]


@pytest.mark.parametrize("text,message", [
    (_edit("    profile: constant_velocity", "    profle: constant_velocity"),
     r"unknown key 'demonstrations.synthetic.profle'; did you mean 'profile'"),
    (_edit("planning:\n", "planning:\n  feature_smoother: {kind: random_walk, proces_noise: 1.0}\n"),
     r"unknown key 'planning.feature_smoother.proces_noise'; did you mean 'process_noise'"),
    (_edit("planning:\n", "planning:\n  feature_smoother: {measurement_noise: 0.0}\n"),
     r"planning.feature_smoother.measurement_noise: must be in \[1e-12, 1e\+06\] px\^2 .*got 0.0"),
    (_edit("planning:\n", "planning:\n  feature_smoother: {kind: kalman}\n"),
     r"planning.feature_smoother.kind: 'kalman' is not one of random_walk, constant_velocity"),
    (_edit("planning:\n", "planning:\n  feature_weight: [1.0, 2.0]\n"),
     r"planning.feature_weight: give 1 or 6 values \(one per feature\), got 2"),
    (_edit("  linear_velocity_limit: [0.2, 0.2, 0.2]", "  linear_velocity_limit: [0.2, 0.0, 0.2]"),
     r"planning.linear_velocity_limit: must be in \(0, 10\] m/s, got 0.0"),
    (_edit("  angular_velocity_limit: [1.0, 1.0, 1.0]", "  angular_velocity_limit: [1.0, 1.0]"),
     r"planning.angular_velocity_limit: need 3 limits"),
    (_edit("  image_margin_px: 10.0", "  image_margin_px: 300.0"),
     r"planning.image_margin_px: must be in \[0, 240\) px, got 300.0"),
    (_edit("  image_margin_px: 10.0", "  image_margin_px: .nan"), r"planning.image_margin_px: must be a finite number"),
    (_edit("  joint_limit_margin_deg: 0.0", "  joint_limit_margin_deg: 1.0e+300"),
     r"planning.joint_limit_margin_deg: must be in \[0, 90\] deg, got 1e\+300"),
    (_edit("planning:\n", "planning:\n  propagation: euler\n"), r"planning.propagation: 'euler' is not one of"),
    (_edit("planning:\n", "planning:\n  solver_tolerance: 1.0e-300\n"),
     r"planning.solver_tolerance: must be in \[1e-14, 0.001\], got 1e-300"),
    (_edit("    durations: [2.0, 2.2, 2.4]", "    durations: [2.0, 2.2]"),
     r"demonstrations.synthetic.durations: give 1 or 3 durations, got 2"),
    (_edit("    durations: [2.0, 2.2, 2.4]", "    durations: [2.0, 2.2, 0.05]"),
     r"demonstrations.synthetic.durations: must be in \(0.1, 600\] s .*got 0.05"),
    (_edit("    pixel_noise: 0.0", "    pixel_noise: -1.0"),
     r"demonstrations.synthetic.pixel_noise: must be in \[0, 100\] px, got -1.0"),
    (_edit("    seed: 0", "    seed: zero"), r"demonstrations.synthetic.seed: expected a whole number, got 'zero'"),
    (_edit("    frame_period: 0.03333333333333333", "    frame_period: 1.0e-9"),
     r"demonstrations.synthetic.frame_period: must be in \[0.0001, 1\] s, got 1e-09"),
    (_edit("    end_translation: [0.06, -0.07, 0.34]", "    end_translation: [0.06, -0.07, -0.34]"),
     r"demonstrations.synthetic.end_translation: must be in \(0, 10\] m \(in front of the camera: z > 0\)"),
    (_edit("    rotation_axis_C: [0.0, 1.0, 0.0]", "    rotation_axis_C: [0.0, 0.0, 0.0]"),
     r"demonstrations.synthetic.rotation_axis_C: must be a non-zero vector"),
    (_edit("    end_offsets: [[0.0, 0.004, 0.0], [0.01, -0.002, 0.0], [-0.01, -0.012, 0.005]]",
           "    end_offsets: [[0.0, 0.004, 0.0]]"),
     r"demonstrations.synthetic.end_offsets: need 3 rows of 3 \(one per demonstration\)"),
    (_edit("    profile: constant_velocity", "    profile: jerky"),
     r"demonstrations.synthetic.profile: 'jerky' is not one of constant_velocity, minimum_jerk"),
    (_edit("    num_demonstrations: 3", "    num_demonstrations: 3\n    points: [[0, 0, 0], [1, 0, 0], [0, 1, 0]]"),
     r"demonstrations.synthetic.points: the object's points are target.points in a scenario"),
    (_edit("demonstrations:\n", "demonstrations:\n  files: [demos.csv]\n"),
     r"demonstrations: give either files \(demonstration CSV files\) or synthetic \(generated ones\), not both"),
    (_edit(_DEMOS, "demonstrations: {}\n"), r"demonstrations: give either files .* got neither"),
    (_edit(_DEMOS, "demonstrations: {files: [no_such_demos.csv]}\n"),
     r"demonstrations.files\[0\]: no such file .*no_such_demos.csv \(relative paths are taken from the scenario"),
    (_edit(_DEMOS, ""), r"planning: needs a demonstrations section \(files or synthetic\) to plan from"),
    (_edit("  mount: eye_to_hand", "  mount: eye_in_hand"),
     r"robot.mount: planning needs an eye_to_hand robot \(a world-fixed camera, the object in the gripper\), "
     r"got 'eye_in_hand'"),
    (_edit(_ROBOT, ""), r"demonstrations: planning needs a robot section with mount: eye_to_hand"),
])
def test_bad_planning_sections_name_the_file_and_the_field(text, message):
    with pytest.raises(ScenarioError, match=message) as info:
        scenario_from_yaml(text, source="my_plan.yaml")
    assert str(info.value).startswith("my_plan.yaml: ")


def test_the_python_api_checks_as_the_loader_does():
    from drake_vs.scenario import scenario_with

    scenario = load_scenario("plan_sim1")
    with pytest.raises(ScenarioError, match=r"plan_sim1.yaml: planning.envelope_margin_m: must be in \[0, 1\] m"):
        scenario_with(scenario, **{"planning.envelope_margin_m": 5.0})
    with pytest.raises(ScenarioError, match=r"demonstrations.synthetic.via_spread: must be in \[0, 0.5\] m"):
        scenario_with(scenario, **{"demonstrations.synthetic.via_spread": -0.1})


def test_relative_demonstration_files_are_read_from_the_scenario_folder(tmp_path, monkeypatch):
    folder = tmp_path / "cell"
    folder.mkdir()
    demos = scenario_demonstrations(scenario_from_yaml(
        _edit("    durations: [2.0, 2.2, 2.4]", "    durations: [0.3]"), "short.yaml"))[0]
    write_demonstrations(folder / "recorded.csv", demos)
    path = folder / "from_files.yaml"
    path.write_text(_edit(_DEMOS, "demonstrations:\n  files: [recorded.csv]\n"))
    monkeypatch.chdir(tmp_path)                   # not the scenario's folder
    loaded = load_scenario(path)
    assert loaded.demonstrations.paths(loaded.source) == [folder / "recorded.csv"]
    read, generated = scenario_demonstrations(loaded)
    assert generated is None and len(read) == len(demos)
    for a, b in zip(read, demos):
        np.testing.assert_array_equal(a.features, b.features)
        np.testing.assert_array_equal(a.p_CO, b.p_CO)


def test_a_planning_scenario_survives_the_yaml_round_trip():
    scenario = load_scenario("plan_sim2")
    again = scenario_from_yaml(scenario_to_yaml(scenario), "again.yaml")
    assert again.demonstrations == scenario.demonstrations
    assert again.planning == scenario.planning


def test_eye_to_hand_workcell_of_another_mount_is_a_scenario_error():
    with pytest.raises(ScenarioError, match=r"puma_eye_in_hand.yaml: robot.mount: planning needs an eye_to_hand robot"):
        eye_to_hand_workcell("puma_eye_in_hand")


def _table_rows(section: str) -> dict[str, list[str]]:
    """``{first cell: cells}`` of the table under ``## `section` `` in docs/scenarios.md."""
    text = DOCS.read_text()
    body = text[text.index(f"## `{section}`"):]
    body = body[:body.index("\n## ", 4)] if "\n## " in body[4:] else body
    rows = {}
    for line in body.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if cells and cells[0].startswith("`"):
            rows[cells[0]] = cells
    return rows


def test_every_planning_field_is_documented_with_a_unit_default_and_range():
    demo_rows, planning_rows = _table_rows("demonstrations"), _table_rows("planning")
    demo_doc, planning_doc = " ".join(demo_rows), " ".join(planning_rows)
    for name in schema_fields(DemonstrationsConfig):
        assert f"`{name}`" in demo_doc, name
    for name in schema_fields(SyntheticDemonstrationsConfig):
        assert f"`synthetic.{name}`" in demo_doc or f", `{name}`" in demo_doc, name
    for name in schema_fields(PlanningSection):  # PlanningConfig's and the execution fields
        assert re.search(rf"`{name}[`.]", planning_doc), name
    for name in schema_fields(SmootherConfig):
        assert f".{name}`" in planning_doc or f"`feature_smoother.{name}`" in planning_doc, name
    numeric = (float, int, list[float], list[list[float]], list[float] | None, list[list[float]] | None)
    for schema, rows in ((SyntheticDemonstrationsConfig, demo_rows), (PlanningSection, planning_rows)):
        for name, hint in schema_fields(schema).items():
            if hint in numeric:
                row = next(cells for key, cells in rows.items() if re.search(rf"\b{name}\b", key))
                assert len(row) == 5 and row[3], f"{name}: no documented range in docs/scenarios.md"


def test_with_track_none_a_planning_scenario_regulates_to_the_plans_end(tmp_path, capsys):
    """``planning.track: none``: ``simulate`` regulates from the plan's start towards its end
    pose, and says so (the full run converges in about 19 s, ~30 s of wall time: here its first
    0.3 s)."""
    from drake_vs.cli import main
    from drake_vs.planning.kinematics import ObjectKinematics
    from drake_vs.run_log import read_log_csv

    path = tmp_path / "short.yaml"
    path.write_text(_edit("  track: plan", "  track: none", _edit("  duration: 30.0", "  duration: 0.3")))
    assert main(["simulate", str(path), "--out", str(tmp_path / "run"), "--no-plot"]) == 0
    printed = capsys.readouterr().out
    assert "verdict    time_out" in printed
    assert f"note       this scenario plans (drake-vs plan {path}) but planning.track is none" in printed
    assert "tracking   " not in printed
    log = read_log_csv(tmp_path / "run" / "log.csv")
    assert log["error_norm"][-1] < 0.97 * log["error_norm"][0]
    assert "xi_u0" not in log
    cell = planning_workcell(load_scenario("plan_sim1"))
    start = ObjectKinematics(cell.arm(), cell.intrinsics, cell.points_O).state(cell.q_guess).p_CO
    np.testing.assert_allclose([log["p_CO_x"][0], log["p_CO_y"][0], log["p_CO_z"][0]], start, atol=1e-9)
