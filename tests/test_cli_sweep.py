"""``drake-vs sweep SPEC.yaml``: the table, summary and plot it writes, a rerun that resumes,
and bad specs refused with the file, field and value named."""

import json
from pathlib import Path

import pytest

from drake_vs.cli import main
from drake_vs.scenario import load_scenario, scenario_with
from drake_vs.simulation import simulate
from drake_vs.studies.spec import load_sweep_spec
from drake_vs.studies.table import read_table

ROOT = Path(__file__).resolve().parents[1]

SPEC = """\
scenario: tutorial4pts
overrides:
  simulation.duration: 6.0
  simulation.stop_tolerance: 1.0e-3
grid:
  controller.gain: [0.2, 2.0]
  controller.depth: [current, desired]
"""


def _spec(tmp_path, text=SPEC, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_sweep_writes_the_table_summary_and_plot_and_a_rerun_resumes(tmp_path, capsys):
    spec = _spec(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--processes", "1", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "4 runs over controller.gain, controller.depth" in printed and "4 ran now" in printed
    rows = read_table(out / "sweep.parquet")
    summary = json.loads((out / "sweep.json").read_text())
    assert (out / "sweep.png").stat().st_size > 10_000
    assert [(r["param.controller.gain"], r["param.controller.depth"]) for r in rows] == [
        (0.2, "current"), (0.2, "desired"), (2.0, "current"), (2.0, "desired")]
    base = load_scenario("tutorial4pts")
    verdicts = []
    for row in rows:  # each row is that run simulated on its own
        alone = simulate(scenario_with(base, **{
            "simulation.duration": 6.0, "simulation.stop_tolerance": 1e-3,
            "controller.gain": row["param.controller.gain"], "controller.depth": row["param.controller.depth"]}))
        assert row["verdict"] == alone.summary.verdict and row["final_error_norm"] == alone.summary.final_error_norm
        verdicts.append(alone.summary.verdict)
    assert summary["counts"] == {v: verdicts.count(v) for v in set(verdicts)}
    # gain 0.2 cannot reach 1e-3 in 6 s (the error shrinks about e^-1.2); gain 2 can
    assert summary["converged_per_value"]["controller.gain"] == {"0.2": {"runs": 2, "converged": 0},
                                                                 "2.0": {"runs": 2, "converged": 2}}
    # The grid grows: a rerun into the same folder runs only the new points.
    _spec(tmp_path, SPEC.replace("[0.2, 2.0]", "[0.2, 2.0, 1.0]"))
    assert main(["sweep", str(spec), "--out", str(out), "--processes", "1", "--quiet", "--csv"]) == 0
    assert "2 ran now" in capsys.readouterr().out
    assert main(["sweep", str(spec), "--out", str(out), "--processes", "1", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "0 ran now" in printed and "6 already in the table" in printed  # one journal per folder
    assert len(read_table(out / "sweep.parquet")) == 6


def test_random_draws_are_reproducible_and_follow_the_distribution(tmp_path):
    text = """\
scenario: tutorial4pts
random:
  samples: 400
  seed: 7
  parameters:
    controller.gain: {uniform: [0.4, 0.6]}
    sensor.calibration_error.cx_offset: {normal: {mean: 3.0, std: 2.0}}
seeds: [1, 2]
"""
    spec = load_sweep_spec(_spec(tmp_path, text))
    runs = spec.runs()
    assert len(runs) == 800 and len({r.key for r in runs}) == 800
    assert [r.key for r in load_sweep_spec(tmp_path / "spec.yaml").runs()] == [r.key for r in runs]
    gains = [r.overrides["controller.gain"] for r in runs[::2]]
    offsets = [r.overrides["sensor.calibration_error.cx_offset"] for r in runs[::2]]
    assert min(gains) >= 0.4 and max(gains) <= 0.6
    mean = sum(offsets) / len(offsets)
    std = (sum((o - mean) ** 2 for o in offsets) / len(offsets)) ** 0.5
    assert abs(mean - 3.0) < 4 * 2.0 / 400 ** 0.5 and abs(std - 2.0) < 0.3
    assert {r.seed for r in runs} == {1, 2} and runs[0].all_overrides()["sensor.noise_seed"] == 1


@pytest.mark.parametrize("text, expected", [
    ("grid: {controller.gain: [1.0]}\n", "scenario: missing"),
    ("scenario: nosuch\ngrid: {controller.gain: [1.0]}\n", "scenario: 'nosuch'"),
    ("scenario: tutorial4pts\n", "nothing to sweep"),
    ("scenario: tutorial4pts\ngird: {controller.gain: [1.0]}\n", "gird: unknown key"),
    ("scenario: tutorial4pts\ngrid: {controller.gian: [1.0]}\n", "grid.controller.gian: no scenario field"),
    ("scenario: tutorial4pts\ngrid: {controller.gain: 1.0}\n", "grid.controller.gain: expected a non-empty list"),
    ("scenario: tutorial4pts\ngrid: {controller.gain: [0.5, -1.0]}\n", "grid.controller.gain[1]: -1.0:"),
    ("scenario: tutorial4pts\ngrid: {controller.depth: [current, deep]}\n", "grid.controller.depth[1]: 'deep'"),
    ("scenario: tutorial4pts\noverrides: {simulation.duration: -2}\ngrid: {controller.gain: [1.0]}\n",
     "overrides.simulation.duration: -2"),
    ("scenario: tutorial4pts\nrandom: {samples: 3, parameters: {controller.gain: {uniform: [2, 1]}}}\n",
     "random.parameters.controller.gain.uniform: low must not exceed high"),
    ("scenario: tutorial4pts\nrandom: {samples: 3, parameters: {controller.gain: {normal: {mean: 1, std: -1}}}}\n",
     "random.parameters.controller.gain.normal.std: must be >= 0, got -1"),
    ("scenario: tutorial4pts\nrandom: {samples: 3, parameters: {controller.gain: {beta: [1, 2]}}}\n",
     "random.parameters.controller.gain: expected {uniform"),
    ("scenario: tutorial4pts\nrandom: {samples: 0, parameters: {controller.gain: {uniform: [1, 2]}}}\n",
     "random.samples: expected a whole number in [1, 1000000], got 0"),
    ("scenario: tutorial4pts\ngrid: {controller.gain: [1.0]}\nseeds: [1, x]\n", "seeds[1]: expected a whole number"),
    ("[1, 2]\n", "a sweep spec is a mapping"),
])
def test_bad_specs_are_refused_naming_the_file_field_and_value(tmp_path, capsys, text, expected):
    spec = _spec(tmp_path, text, name="bad.yaml")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--processes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"drake-vs: error: {spec}: ") and expected in err, err
    assert "Traceback" not in err


def test_missing_spec_and_bad_executor_flags(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.yaml")]) == 2
    assert "no such sweep spec file" in capsys.readouterr().err
    spec = _spec(tmp_path)
    with pytest.raises(SystemExit):
        main(["sweep", str(spec), "--dask-local", "2", "--processes", "2"])
    assert "not allowed with argument" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["sweep", str(spec), "--scheduler", "localhost:8786"])
    assert "expected a Dask scheduler address" in capsys.readouterr().err


def test_a_scheduler_that_does_not_answer_is_a_clean_error(tmp_path, capsys, monkeypatch):
    from drake_vs.studies import executors

    monkeypatch.setattr(executors.DaskExecutor.__init__, "__defaults__", (None, None, 2.0, True))  # 2 s, not 20
    spec = _spec(tmp_path)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "no Dask scheduler answered at tcp://127.0.0.1:9" in capsys.readouterr().err


def test_the_shipped_example_spec_loads():
    spec = load_sweep_spec(ROOT / "docs" / "sweep_example.yaml")
    assert spec.swept[:2] == ["controller.gain", "controller.depth"] and len(spec.runs()) == 36
