"""Scenario loading: the shipped files, both pose forms, and clear errors for bad input."""

import numpy as np
import pytest

from drake_vs.loops import desired_measurement
from drake_vs.scenario import (
    ScenarioError,
    derive_geometry,
    load_scenario,
    scenario_from_yaml,
    scenario_with,
    shipped_scenario_names,
    shipped_scenario_path,
    target_points,
)

BASE = shipped_scenario_path("tutorial4pts").read_text()


def test_shipped_scenarios_load():
    assert {"tutorial4pts", "rot90z", "rot180z"} <= set(shipped_scenario_names())
    s = load_scenario("tutorial4pts")
    g = derive_geometry(s)
    np.testing.assert_allclose(g.X_CO_initial.translation(), [0.15, -0.1, 1.0])
    aa = g.X_CO_initial.rotation().ToAngleAxis()
    np.testing.assert_allclose(aa.angle() * aa.axis(), np.radians([10.0, -10.0, 50.0]), atol=1e-12)
    np.testing.assert_allclose(g.X_CO_desired.translation(), [0.0, 0.0, 0.75])
    np.testing.assert_allclose(g.X_CO_desired.rotation().matrix(), np.eye(3))


def test_world_form_gives_the_same_initial_condition():
    """Seed section 7.2.2: target in the world and initial/final camera poses."""
    camera_form = load_scenario("tutorial4pts")
    g = derive_geometry(camera_form)
    world_yaml = BASE.split("poses:")[0] + """poses:
  X_WO: {translation: [0.3, -0.2, 0.1], rotation: !Rpy {deg: [10, 20, 30]}}
  X_WC_initial: {translation: [0, 0, 0], rotation: !Rpy {deg: [0, 0, 0]}}
  X_WC_desired: {translation: [0, 0, 0]}
""" + "controller:" + BASE.split("controller:")[1]
    # Choose the world-form camera poses so that cMo matches the camera form.
    from pydrake.common.schema import Transform
    from pydrake.math import RigidTransform, RollPitchYaw

    X_WO = RigidTransform(RollPitchYaw(np.radians([10, 20, 30])), [0.3, -0.2, 0.1])
    world = scenario_from_yaml(world_yaml, "world.yaml")
    for name, X_CO in (("X_WC_initial", g.X_CO_initial), ("X_WC_desired", g.X_CO_desired)):
        X_WC = X_WO @ X_CO.inverse()
        t = Transform(X_WC)
        setattr(world.poses, name, t)
    gw = derive_geometry(world)
    np.testing.assert_allclose(gw.X_CO_initial.GetAsMatrix4(), g.X_CO_initial.GetAsMatrix4(), atol=1e-12)
    s1, z1 = desired_measurement(g, target_points(camera_form))
    s2, z2 = desired_measurement(gw, target_points(world))
    np.testing.assert_allclose(s1, s2, atol=1e-12)
    np.testing.assert_allclose(z1, z2, atol=1e-12)


@pytest.mark.parametrize("edit,message", [
    (("controller:\n  gain: 0.5", "controller:\n  gian: 0.5"), r"unknown key 'controller.gian'; did you mean 'gain'"),
    (("simulation:\n", "simulation:\n  bogus_field: 3\n"), r"unknown key 'simulation.bogus_field'"),
    (("name: tutorial4pts", "name: tutorial4pts\ncolour: red"), r"unknown key 'colour'"),
    (("  gain: 0.5", "  gain: fast"), r"controller.gain: expected a number, got 'fast'"),
    (("  period: 0.04", "  period: .inf"), r"controller.period: must be a finite number, got inf"),
    (("  duration: 30.0", "  duration: .nan"), r"simulation.duration: must be a finite number, got nan"),
    (("  width: 640", "  width: 640.5"), r"camera.width: expected a whole number, got 640.5"),
    (("rotation: !AngleAxis {angle_deg: 51.96152422706632, axis: [10.0, -10.0, 50.0]}",
      "rotation: !AngleAxis {angle_deg: 51.96152422706632, axis: [0.0, 0.0, 0.0]}"),
     r"poses.X_CO_initial.rotation.axis: has zero length"),
    (("    translation: [0.15, -0.1, 1.0]", "    translation: [0.15, -0.1, .inf]"),
     r"poses.X_CO_initial.translation: expected 3 finite numbers"),
    (("    translation: [0.0, 0.0, 0.75]", "    translation: [0.0, 0.0, 0.75]\n    rotation: !Rpy {deg: [1, 2]}"),
     r"poses.X_CO_desired.rotation: !Rpy needs deg: \[roll, pitch, yaw\]"),
    (("  points: [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]]",
      "  points: [[-0.1, -0.1, 0.0], [0.1, -0.1], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]]"),
     r"target.points: each point needs 3 coordinates"),
    (("  stop_tolerance: 1.0e-6", "  stop_tolerance: 1.0e-6\n  image_margin: 400"),
     r"simulation.image_margin: must be in \[0, 240\) px, got 400"),
    (("  gain: 0.5", "  gain: -0.5"), r"controller.gain: -0.5 1/s is outside its range \(0, 1000\]"),
    (("  gain: 0.5", "  gain: 0.0"), r"controller.gain: 0 1/s is outside its range \(0, 1000\]"),
    (("  depth: current", "  depth: guessed"), r"controller.depth: unknown depth mode 'guessed'"),
    (("  depth: current", "  depth: constant"), r"controller.constant_depth: depth 'constant' needs a positive"),
    (("    integration_scheme: runge_kutta3", "    integration_scheme: rk45"), r"simulation.integrator.integration_scheme: unknown integrator 'rk45'"),
    (("  width: 640", "  width: [640]"), r"width"),
    (("  points: [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]]",
      "  points: [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0]]"), r"target.points: IBVS on points needs at least 3 points, got 2"),
    (("  points: [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]]",
      "  points: [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1]]"), r"target.points: each point needs 3 coordinates"),
    (("    translation: [0.0, 0.0, 0.75]", "    translation: [0.0, 0.0, -0.75]"),
     r"poses.X_CO_desired: cannot project: target point 0 at Z = -0.75 m"),
    (("  fx: 800.0", "  fx: -800.0"), r"fx must be a positive number of pixels, got -800"),
    (("  X_CO_desired:\n    translation: [0.0, 0.0, 0.75]", ""), r"poses: give either X_CO_initial and X_CO_desired"),
])
def test_bad_input_names_the_field(edit, message):
    old, new = edit
    assert old in BASE, old
    with pytest.raises(ScenarioError, match=message) as info:
        scenario_from_yaml(BASE.replace(old, new), source="my_scenario.yaml")
    assert "my_scenario.yaml" in str(info.value)


def test_point_behind_camera_at_start_names_the_point():
    text = BASE.replace("    translation: [0.15, -0.1, 1.0]", "    translation: [0.15, -0.1, 0.005]")
    with pytest.raises(ScenarioError, match=r"poses.X_CO_initial: cannot project: target point \d at Z = -0.0\d+ m"):
        scenario_from_yaml(text, "s.yaml")


def test_unknown_scenario_name_lists_the_shipped_ones():
    with pytest.raises(ScenarioError, match="shipped: .*tutorial4pts"):
        load_scenario("no_such_scenario")


def test_scenario_with_validates():
    s = load_scenario("tutorial4pts")
    assert scenario_with(s, **{"controller.depth": "mean"}).controller.depth == "mean"
    with pytest.raises(ScenarioError, match="controller.gain"):
        scenario_with(s, **{"controller.gain": -1.0})
    with pytest.raises(ScenarioError, match="unknown field 'controller.gian'"):
        scenario_with(s, **{"controller.gian": 1.0})


def test_every_schema_field_is_documented():
    from pathlib import Path

    from pydrake.systems.analysis import SimulatorConfig

    from drake_vs import scenario as sc
    from drake_vs.scenario.loading import schema_fields

    doc = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    for schema in (sc.Scenario, sc.CameraConfig, sc.TargetConfig, sc.PosesConfig, sc.ControllerConfig,
                   sc.SimulationConfig, SimulatorConfig, sc.RobotConfig, sc.SensorConfig, sc.CalibrationErrorConfig):
        for name in schema_fields(schema):
            assert f"`{name}" in doc or f".{name}`" in doc, f"{schema.__name__}.{name} missing from docs/scenarios.md"


def test_every_range_is_documented_beside_its_field():
    """docs/scenarios.md shows each numeric field's range, as the code checks it."""
    import re
    from pathlib import Path

    from drake_vs.scenario import camera, controller, planning, robot, sensor, simulation, target

    doc = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    sections = {"camera": camera.RANGES, "controller": controller.RANGES, "target": target.RANGES, "simulation": simulation.RANGES,
                "sensor": sensor.RANGES, "robot": robot.RANGES,
                "integrator": simulation.INTEGRATOR_RANGES, "calibration_error": sensor.CALIBRATION_RANGES,
                "planning": planning.RANGES}
    for section, ranges in sections.items():
        for name, rng in ranges.items():
            rows = [line for line in doc.splitlines()
                    if line.startswith("|") and re.search(rf"`({section}\.)?{name}`|, `{name}`", line)]
            assert rows and any(rng.text() in row for row in rows), f"{section}.{name}: range {rng.text()} not documented"


@pytest.mark.parametrize("edit,message", [
    (("  gain: 0.5", "  gain: 1.0e+300"), r"controller.gain: 1e300 1/s is outside its range \(0, 1000\] 1/s"),
    (("  gain: 0.5", "  gain: 150.0"), r"controller.gain: gain \* period = 150 \* 0.04 = 6 exceeds 4"),
    (("  period: 0.04", "  period: 1.0e+300"), r"controller.period: 1e300 s is outside its range"),
    (("  period: 0.04", "  period: 1.0e-300"), r"controller.period: 1e-300 s is outside its range 0 or \[1e-6, 86400\]"),
    (("  duration: 30.0", "  duration: 0.01"), r"controller.period: 0.04 s is longer than simulation.duration \(0.01 s\)"),
    (("  fx: 800.0", "  fx: 1.0e+300"), r"camera.fx: 1e300 px is outside its range \[1, 1e6\] px"),
    (("  width: 640", "  width: 100000"), r"camera.width: 100000 px is outside its range \[1, 20000\] px"),
    (("  duration: 30.0", "  duration: 1.0e+9"), r"simulation.duration: 1e9 s is outside its range"),
    (("  stop_tolerance: 1.0e-6", "  stop_tolerance: 1.0e+300"), r"simulation.stop_tolerance: 1e300 is outside its range 0 or \[1e-15, 0.1\]"),
    (("    accuracy: 1.0e-6", "    accuracy: 1.0e-300"), r"simulation.integrator.accuracy: 1e-300 is outside"),
    (("    translation: [0.15, -0.1, 1.0]", "    translation: [0.15, -0.1, 1.0e+300]"),
     r"poses.X_CO_initial.translation\[2\]: 1e300 m is outside its range"),
    (("  points: [[-0.1, -0.1, 0.0],", "  points: [[-0.1, -0.1, 1.0e+5],"), r"target.points\[0\]\[2\]: 100000 m is outside"),
])
def test_values_outside_their_physical_range_name_the_field(edit, message):
    old, new = edit
    assert old in BASE, old
    with pytest.raises(ScenarioError, match=message):
        scenario_from_yaml(BASE.replace(old, new), source="range.yaml")


def test_a_run_too_long_to_finish_is_refused_with_its_cost():
    from drake_vs import simulate

    s = scenario_with(load_scenario("tutorial4pts"), **{"simulation.duration": 1e6, "controller.period": 1e-5})
    with pytest.raises(ScenarioError, match=r"simulation.max_steps: the run would take at least 1e\+11 simulator "
                                            r"steps .* raise simulation.max_steps to run it"):
        simulate(s)


# ----------------------------------------------------------------- controller: the laws' keys

@pytest.mark.parametrize("lines,check", [
    ("  law: pbvs\n  pose_source: true\n", lambda c: c.law == "pbvs" and c.true_pose),
    ("  law: pbvs\n  pose_source: estimated\n  pbvs_translation: target_in_camera\n",
     lambda c: not c.true_pose and c.pbvs_translation == "target_in_camera"),
    ("  law: hybrid\n  reference_point: 2\n", lambda c: c.reference_point == 2),
    ("  law: hybrid\n  reference_point: [0.0, 0.05, 0.0]\n", lambda c: c.reference_point == [0.0, 0.05, 0.0]),
    ("  law: partitioned\n  gain_wz: 0.8\n  gain_vz: 0.3\n", lambda c: (c.gain_wz, c.gain_vz) == (0.8, 0.3)),
    ("  law: pbvs\n  discretization: exact_hold\n", lambda c: c.discretization == "exact_hold"),
])
def test_law_keys_load_and_reach_the_servo_parameters(lines, check):
    from drake_vs.scenario import servo_parameters

    s = scenario_from_yaml(BASE.replace("controller:\n", "controller:\n" + lines), "laws.yaml")
    assert check(s.controller)
    p = servo_parameters(s)
    assert p.law.value == s.controller.law and p.gain == s.controller.gain
    if s.controller.law == "partitioned":
        assert (p.gain_wz, p.gain_vz) == (s.controller.gain_wz, s.controller.gain_vz)
    if s.controller.law == "hybrid":
        expected = s.controller.reference_point
        assert p.reference_point == (tuple(expected) if isinstance(expected, list) else expected)
    if s.controller.discretization == "exact_hold":
        assert p.discretization.value == "exact_hold"


def test_a_law_ignores_the_fields_of_the_others():
    """A sweep sets controller.law on one scenario: another law's fields must not refuse it."""
    from drake_vs.scenario import servo_parameters

    s = scenario_from_yaml(BASE.replace("controller:\n", "controller:\n  reference_point: 1\n  gain_wz: 2.0\n"
                                        "  pbvs_translation: target_in_camera\n  discretization: exact_hold\n"), "x.yaml")
    for law in ("ibvs", "pbvs", "hybrid", "partitioned"):
        p = servo_parameters(scenario_with(s, **{"controller.law": law}))
        assert p.law.value == law
        assert (p.reference_point == 1) == (law == "hybrid")
        assert (p.gain_wz == 2.0) == (law == "partitioned")


@pytest.mark.parametrize("lines,message", [
    ("  law: pbvz\n", r"laws.yaml: controller.law: unknown value 'pbvz'; expected one of ibvs, pbvs, hybrid, partitioned"),
    ("  pbvs_translation: camera\n", r"controller.pbvs_translation: unknown value 'camera'"),
    ("  pose_source: false\n", r"controller.pose_source: unknown value 'False'"),
    ("  pose_source: guessed\n", r"controller.pose_source: unknown value 'guessed'"),
    ("  reference_point: 4\n", r"controller.reference_point: point index 4 is not one of the target's points 0 .. 3"),
    ("  reference_point: [0.0, 1.0]\n", r"controller.reference_point: a point in O is \[x, y, z\] \(m\), got 2 numbers"),
    ("  reference_point: [0.0, 1.0e+9, 0.0]\n", r"controller.reference_point\[1\]: 1e9 m is outside its range"),
    ("  reference_point: centre\n", r"controller.reference_point: expected a list or a whole number, got 'centre'"),
    ("  gain_wz: -1.0\n", r"controller.gain_wz: -1 1/s is outside its range \(0, 1000\]"),
    ("  gain_vz: 150.0\n", r"controller.gain_vz: gain_vz \* period = 150 \* 0.04 = 6 exceeds 4"),
    ("  damping: -0.1\n", r"controller.damping: -0.1 is outside its range \[0, 1e6\]"),
    ("  max_linear_speed: 1.0e+6\n", r"controller.max_linear_speed: 1e6 m/s is outside its range"),
    ("  law: pbvs\n  discretization: exact_hold\n  pseudo_inverse: damped\n", r"controller.discretization: 'exact_hold' is a closed form"),
    ("  discretization: held\n", r"controller.discretization: unknown value 'held'"),
])
def test_bad_law_keys_name_the_field(lines, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_from_yaml(BASE.replace("controller:\n", "controller:\n" + lines), "laws.yaml")


@pytest.mark.parametrize("changes,message", [
    ({"controller.gain": 101.0}, r"controller.gain: gain \* period = 101 \* 0.04 = 4.04 exceeds 4"),
    ({"controller.period": 31.0, "controller.gain": 0.1}, r"controller.period: 31 s is longer than simulation.duration \(30 s\)"),
    ({"controller.period": 1e-7}, r"controller.period: 1e-7 s is outside its range 0 or \[1e-6, 86400\] s"),
    ({"controller.depth": "constant", "controller.constant_depth": 2e4}, r"controller.constant_depth: 20000 m is outside"),
    ({"controller.law": "pbvs", "controller.depth": "constant", "controller.constant_depth": 1.0},
     r"controller.depth: 'constant' does not apply to law pbvs"),
    ({"controller.law": "hybrid", "controller.discretization": "exact_hold", "controller.period": 0.0},
     r"controller.discretization: 'exact_hold' needs a sampled law"),
])
def test_controller_ranges(changes, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_with(load_scenario("tutorial4pts"), **changes)
    # lambda T at the limit and a continuous law with a large gain are accepted
    scenario_with(load_scenario("tutorial4pts"), **{"controller.gain": 100.0})
    scenario_with(load_scenario("tutorial4pts"), **{"controller.gain": 1000.0, "controller.period": 0.0})
    with pytest.raises(ScenarioError, match=r"controller.gain: 1001 1/s is outside its range"):
        scenario_with(load_scenario("tutorial4pts"), **{"controller.gain": 1001.0, "controller.period": 0.0})


def test_law_keys_survive_the_yaml_round_trip():
    from drake_vs.scenario import scenario_to_yaml

    s = scenario_from_yaml(BASE.replace("controller:\n", "controller:\n  law: hybrid\n  pose_source: true\n"
                                        "  reference_point: [0.0, 0.1, 0.0]\n"), "rt.yaml")
    back = scenario_from_yaml(scenario_to_yaml(s), "back.yaml")
    assert back.controller == s.controller or (back.controller.true_pose and back.controller.reference_point == [0.0, 0.1, 0.0])
