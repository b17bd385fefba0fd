"""Mutation fuzzing of the shipped scenarios (issue 14): every numeric field of a scenario file,
one at a time, replaced by a hostile value (NaN, inf, 1e300, 1e-300, zero, negative, text, an
empty list or mapping, null, a boolean, garbage).  Each mutated file must either be refused
with a clean ScenarioError that names a field, or load, run within a bounded wall time and
leave a strict-JSON summary whose verdict is true of the run.

The cases are drawn by a seeded generator of our own (no hypothesis dependency): every
(scenario, field, value class) triple is enumerated, shuffled with ``DRAKE_VS_FUZZ_SEED``
(default 14) and the first ``DRAKE_VS_FUZZ_CASES`` (default 320) are run, so CI runs a few
hundred different cases and a failure reproduces with the seed it prints.  One case in eight
goes through the command line (``main``) to show no traceback reaches its user.
"""

from __future__ import annotations

import json
import math
import os
import re

import numpy as np
import pytest

from drake_vs.cli import main
from drake_vs.scenario import ScenarioError, scenario_from_yaml, shipped_scenario_path
from drake_vs.simulation import simulate
from drake_vs.verdicts import Verdict

SEED = int(os.environ.get("DRAKE_VS_FUZZ_SEED", "14"))
CASES = int(os.environ.get("DRAKE_VS_FUZZ_CASES", "320"))

#: Base scenarios, shortened so a run that is accepted costs a fraction of a second.
BASES = {"tutorial4pts": 2.0, "rot90z": 2.0, "moving_target": 2.0, "puma_eye_to_hand": 0.3, "puma_eye_in_hand": 0.3}

#: The value classes of the issue, as YAML text.
VALUES = [".nan", ".inf", "-.inf", "1e300", "1.0e+300", "-1.0e+300", "1.0e-300", "0", "0.0", "-1.0", "1.0e9",
          "'text'", "[]", "{}", "null", "true", "@@"]

#: A number in a YAML line (not part of a word: ``x_true0``, ``1e-6`` as a whole).
_NUMBER = re.compile(r"(?<![\w.])-?[0-9][0-9.]*(?:[eE][+-]?[0-9]+)?(?![\w.])")
_KEY = re.compile(r"(\w+):")
#: A field named in a message: a dotted path (``controller.gain``) or an indexed one.
_FIELD = re.compile(r"\b[a-z_0-9]+(\.[A-Za-z_0-9]+|\[\d+\])+")


def _base_text(name: str) -> str:
    text = shipped_scenario_path(name).read_text()
    duration = BASES[name]
    shortened = re.sub(r"(?m)^(\s*duration:\s*)[0-9.eE+-]+", rf"\g<1>{duration}", text, count=1)
    assert shortened != text or f"duration: {duration}" in text, name
    return shortened


def _mutations(name: str):
    """(line number, key, entry index, mutate) for every number of ``name``'s file that follows
    a key on its line (scalars, list entries, inline mappings such as ``!AngleAxis {angle_deg:
    ..., axis: [...]}``); ``mutate(value_text)`` returns the file with that number replaced."""
    lines = _base_text(name).splitlines()
    for number, line in enumerate(lines):
        code = line.split("#", 1)[0]
        entries = [m for m in _NUMBER.finditer(code) if list(_KEY.finditer(code[:m.start()]))]
        for index, entry in enumerate(entries[:6]):  # a few entries of a long list
            key = list(_KEY.finditer(code[:entry.start()]))[-1].group(1)

            def mutate(v, n=number, e=entry):
                return _replace(lines, n, lines[n][:e.start()] + v + lines[n][e.end():])
            yield number, key, index, mutate


def _replace(lines: list[str], number: int, line: str) -> str:
    return "\n".join(lines[:number] + [line] + lines[number + 1:]) + "\n"


def _cases():
    cases = [(name, number, key, index, value)
             for name in BASES for number, key, index, _ in _mutations(name) for value in VALUES]
    order = np.random.default_rng(SEED).permutation(len(cases))
    return [cases[i] for i in order[:CASES]]


def _mutated(name: str, number: int, index, value: str) -> str:
    for n, _, i, mutate in _mutations(name):
        if n == number and i == index:
            return mutate(value)
    raise AssertionError("mutation not found")


def _strict_json(text: str) -> dict:
    def refuse(constant):
        raise AssertionError(f"summary.json holds the non-JSON constant {constant}")

    return json.loads(text, parse_constant=refuse)


def _check_verdict_is_true(summary: dict, scenario) -> None:
    """The verdict must be true of the run it summarizes."""
    verdict = summary["verdict"]
    assert verdict in {v.value for v in Verdict}, verdict
    error = summary["final_error_norm"]
    if verdict == Verdict.CONVERGED.value:
        assert error is not None and error <= scenario.simulation.stop_tolerance * (1 + 1e-9), summary
    if verdict == Verdict.TIME_OUT.value:
        step = max(scenario.controller.period, scenario.simulation.log_period, 1e-3)
        assert summary["final_time"] >= scenario.simulation.duration - step - 1e-9, summary
    if verdict not in (Verdict.INTERRUPTED.value, Verdict.ERROR.value):
        assert summary["rows"] >= 1, summary
    assert "wall-clock limit" not in summary["reason"], f"the run hung: {summary['reason']}"


@pytest.mark.parametrize("case", range(len(_cases())), ids=lambda k: f"seed{SEED}-case{k}")
def test_a_mutated_scenario_is_refused_by_name_or_runs_honestly(case, tmp_path, capsys):
    name, number, key, index, value = _cases()[case]
    text = _mutated(name, number, index, value)
    where = f"{name} line {number + 1} ({key}, number {index} of the line) = {value}"
    via_cli = case % 8 == 0
    if via_cli:
        path = tmp_path / "mutated.yaml"
        path.write_text(text)
        code = main(["simulate", str(path), "--out", str(tmp_path / "run"), "--no-plot", "--wall-time-limit", "60"])
        captured = capsys.readouterr()
        assert "Traceback" not in captured.err and "internal error" not in captured.err, (where, captured.err)
        if code == 2:
            message = captured.err
            assert message.startswith("drake-vs: error: "), (where, message)
            assert key in message or _FIELD.search(message), (where, message)
            return
        assert code == 0, (where, code, captured.err)
        summary = _strict_json((tmp_path / "run" / "summary.json").read_text())
        _check_verdict_is_true(summary, scenario_from_yaml(text, source=str(path)))
        return
    try:  # refused when loading, or when the loop is built (a start the robot cannot reach...)
        scenario = scenario_from_yaml(text, source=f"fuzz:{name}")
        result = simulate(scenario, wall_time_limit=60)
    except ScenarioError as error:
        message = str(error)
        assert message.startswith(f"fuzz:{name}"), (where, message)
        assert key in message or _FIELD.search(message), (where, message)
        return
    result.summary.write_json(tmp_path / "summary.json")
    summary = _strict_json((tmp_path / "summary.json").read_text())
    _check_verdict_is_true(summary, scenario)
    assert math.isfinite(summary["final_time"]), where


def test_the_fuzzer_reaches_every_numeric_field_of_its_scenarios():
    """The generator enumerates each base scenario's numeric fields (a guard on the regexes:
    a file layout change must not silently shrink the fuzzing)."""
    keys = {name: {key for _, key, _, _ in _mutations(name)} for name in BASES}
    assert {"fx", "fy", "width", "height", "points", "translation", "angle_deg", "axis", "gain", "period",
            "duration", "stop_tolerance"} <= keys["tutorial4pts"]
    assert {"q_initial_deg", "kp", "kd", "plant_time_step", "torque_period", "deg"} <= keys["puma_eye_to_hand"]
    assert len(_cases()) == min(CASES, sum(len(list(_mutations(n))) for n in BASES) * len(VALUES))
