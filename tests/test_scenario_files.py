"""Reading scenario files: bad bytes, empty files, repeated keys, alias bombs and bad names are
errors naming the file and the place, never a traceback or a hang."""

import re
import time
from pathlib import Path

import numpy as np
import pytest

from drake_vs.scenario import ScenarioError, load_scenario, scenario_from_yaml, shipped_scenario_path

BASE = shipped_scenario_path("tutorial4pts").read_text()


def _write(tmp_path, data: bytes, name="s.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def test_a_latin1_byte_names_its_line_and_column(tmp_path):
    text = BASE.replace("name: tutorial4pts", "# caf\xe9\nname: tutorial4pts")
    path = _write(tmp_path, text.encode("latin-1"))
    line = text.split("\n").index("# caf\xe9") + 1
    with pytest.raises(ScenarioError, match=rf"s.yaml: line {line}, column 6: byte 0xe9 is not UTF-8"):
        load_scenario(path)


def test_utf16_binary_and_empty_files(tmp_path):
    with pytest.raises(ScenarioError, match="is UTF-16 text; save it as UTF-8"):
        load_scenario(_write(tmp_path, BASE.encode("utf-16")))
    with pytest.raises(ScenarioError, match="NUL character: a binary file"):
        load_scenario(_write(tmp_path, b"\x00\x01\x02name: x\n"))
    for empty in (b"", b"   \n\n", b"# only a comment\n"):
        with pytest.raises(ScenarioError, match=r"s.yaml: (is empty|a scenario is a mapping)"):
            load_scenario(_write(tmp_path, empty))


def test_repeated_keys_name_both_lines(tmp_path):
    text = BASE.replace("  gain: 0.5", "  gain: 99.0\n  gain: 0.5")
    lines = text.split("\n")
    first = lines.index("  gain: 99.0") + 1
    with pytest.raises(ScenarioError, match=rf"line {first + 1}: key 'controller.gain' is given twice \(first at line {first}\)"):
        scenario_from_yaml(text, "dup.yaml")
    twice = BASE + "controller: {gain: 1.0}\n"
    with pytest.raises(ScenarioError, match=r"dup.yaml: line \d+: key 'controller' is given twice"):
        scenario_from_yaml(twice, "dup.yaml")


def test_an_alias_bomb_is_refused_at_once():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    for i in range(1, 9):
        bomb += f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join([f"*{chr(96 + i)}"] * 10) + "]\n"
    start = time.perf_counter()
    with pytest.raises(ScenarioError, match="aliases expand to more than"):
        scenario_from_yaml("name: bomb\n" + bomb.replace("a: &a", "description: &a"), "bomb.yaml")
    assert time.perf_counter() - start < 5.0  # no expansion happened (10^9 values otherwise)


def test_bad_names_and_unreadable_files(tmp_path, monkeypatch):
    with pytest.raises(ScenarioError, match="not a usable file name"):
        load_scenario("x" * 5000)
    with pytest.raises(ScenarioError, match="cannot hold a NUL character"):
        load_scenario("bad\x00name.yaml")
    with pytest.raises(ScenarioError, match="is a folder, not a scenario file"):
        load_scenario(tmp_path)
    path = _write(tmp_path, BASE.encode())

    def denied(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", denied)  # as root, chmod 000 would not stop a read
    with pytest.raises(ScenarioError, match=r"s.yaml: cannot be read \(permission denied\)"):
        load_scenario(path)


def test_a_huge_value_is_shown_short_in_the_message():
    text = BASE.replace("  gain: 0.5", "  gain: " + "9" * 5000 + "x")
    with pytest.raises(ScenarioError) as info:
        scenario_from_yaml(text, "long.yaml")
    assert "controller.gain: expected a number" in str(info.value) and len(str(info.value)) < 400


@pytest.mark.parametrize("dotted, value, message", [
    ("simulation.duration", float("inf"), "simulation.duration: must be a finite number, got inf"),
    ("controller.gain", "0.5", "controller.gain: expected a number, got '0.5'"),
    ("controller.gain", [0.5], "controller.gain: expected a number, got [0.5]"),
    ("target.points", 5, "target.points: expected a list, got 5"),
    ("target.points", [[0, 0, 0], [0.1, 0, "x"]], "target.points[1][2]: expected a number"),
    ("controller", 3, "controller: expected a ControllerConfig section, got 3"),
    ("controller.gian", 1.0, "unknown field 'controller.gian'; did you mean 'controller.gain'?"),
    ("robot.kp", 1.0, "robot.kp: this scenario has no 'robot' section"),
    ("camera.fx", 1e300, "camera.fx: 1e300 px is outside its range"),
    ("poses.X_CO_desired", 5, "poses.X_CO_desired: expected a pose"),
])
def test_the_python_api_validates_as_the_loader_does(dotted, value, message):
    """scenario_with refuses what a YAML file could not hold, with the same kind of message
    naming the dotted field; the loader's own message for the same mistake in a file agrees."""
    from drake_vs.scenario import ScenarioError, load_scenario, scenario_with

    with pytest.raises(ScenarioError, match=re.escape(message)):
        scenario_with(load_scenario("tutorial4pts"), **{dotted: value})


def test_the_python_api_widens_ints_and_takes_arrays():
    from pydrake.math import RigidTransform

    from drake_vs.scenario import load_scenario, scenario_with

    points = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]])
    s = scenario_with(load_scenario("tutorial4pts"), **{"controller.gain": 1, "target.points": points,
                                                       "poses.X_CO_desired": RigidTransform([0, 0, 0.6])})
    assert isinstance(s.controller.gain, float) and s.target.points == points.tolist()
    np.testing.assert_allclose(s.poses.X_CO_desired.GetDeterministicValue().translation(), [0, 0, 0.6])
