"""``drake-vs plan``: a planning scenario or a demonstrations CSV to plan.csv, plan.json and
plan.png; bad demonstrations files and missing pieces are clean errors (exit 2, no
traceback); progress on a terminal only."""

import io
import json

import numpy as np
import pytest

from drake_vs import progress as progress_module
from drake_vs.cli import main
from drake_vs.planning import load_plan, write_demonstrations
from drake_vs.planning.plan_io import plan_columns
from drake_vs.progress import StepProgress
from drake_vs.scenario import scenario_from_yaml, shipped_scenario_path
from drake_vs.scenario_planning import scenario_demonstrations

from conftest import assert_png_drawn

BASE = shipped_scenario_path("plan_sim1").read_text()
#: Two short demonstrations (16 and 19 frames) of a small motion: a plan of 19 steps.
SMALL = (BASE.replace("name: plan_sim1", "name: small_plan")
         .replace("    num_demonstrations: 3", "    num_demonstrations: 2")
         .replace("    durations: [2.0, 2.2, 2.4]", "    durations: [0.5, 0.6]")
         .replace("    end_translation: [0.06, -0.07, 0.34]", "    end_translation: [-0.04, 0.03, 0.39]")
         .replace("    rotation_deg: 60.0", "    rotation_deg: 10.0")
         .replace("    start_offsets: [[0.0, 0.0, 0.0], [0.01, 0.0, 0.005], [-0.005, 0.01, 0.0]]",
                  "    start_offsets: [[0.0, 0.0, 0.0], [0.004, 0.0, 0.002]]")
         .replace("    end_offsets: [[0.0, 0.004, 0.0], [0.01, -0.002, 0.0], [-0.01, -0.012, 0.005]]",
                  "    end_offsets: [[0.0, 0.002, 0.0], [0.003, -0.002, 0.0]]"))


@pytest.fixture
def small(tmp_path):
    path = tmp_path / "small_plan.yaml"
    path.write_text(SMALL)
    return path


def test_plan_a_scenario_writes_the_plan_and_a_summary(small, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)                    # the default folder: results/<name>/plan
    assert main(["plan", str(small)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""                      # stderr is not a terminal: no progress
    out = tmp_path / "results" / "small_plan" / "plan"
    header = (out / "plan.csv").read_text().splitlines()[0].split(",")
    assert header == plan_columns(6)
    plan = load_plan(out)
    assert plan.num_steps == 19 and plan.period == pytest.approx(1 / 30)
    report = json.loads((out / "plan.json").read_text())
    assert report["num_socps"] == 18 and report["status"] == "kSolutionFound"
    assert max(v["value"] for v in report["largest_violation"].values()) < 1e-6
    assert_png_drawn(out / "plan.png")
    lines = captured.out.splitlines()
    assert lines[0] == "plan       small_plan: 2 demonstrations of 16-19 frames, 6 features"
    assert lines[1].startswith("steps      19 rows of 33.3 ms (0.600 s), 18 SOCPs (50 variables, 8 Lorentz cones)")
    rel = "results/small_plan/plan"
    assert lines[-1] == f"wrote      {rel}/plan.csv, {rel}/plan.json, {rel}/plan.png"


def test_plan_a_demonstrations_file_needs_a_scenario_and_matches_the_scenario_plan(small, tmp_path, capsys):
    demos = scenario_demonstrations(scenario_from_yaml(SMALL, str(small)))[0]
    csv = write_demonstrations(tmp_path / "recorded.csv", demos)
    assert main(["plan", str(csv)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"drake-vs: error: {csv}: a demonstrations file holds the image paths, but planning also "
                          f"needs the camera")
    assert "--scenario" in err and "Traceback" not in err

    assert main(["plan", str(csv), "--scenario", str(small), "--out", str(tmp_path / "from_csv"), "--no-plot"]) == 0
    assert capsys.readouterr().out.startswith("plan       recorded: 2 demonstrations")
    assert main(["plan", str(small), "--out", str(tmp_path / "from_scenario"), "--no-plot"]) == 0
    a, b = load_plan(tmp_path / "from_csv"), load_plan(tmp_path / "from_scenario")
    np.testing.assert_allclose(a.features, b.features, atol=1e-9)
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)
    assert not (tmp_path / "from_csv" / "plan.png").exists()


def test_a_bad_demonstrations_file_names_file_row_and_column(small, tmp_path, capsys):
    demos = scenario_demonstrations(scenario_from_yaml(SMALL, str(small)))[0]
    csv = write_demonstrations(tmp_path / "bad.csv", demos)
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[4].split(",")
    cells[header.index("u2")] = "12x"                 # row 5 of the file, column u2
    lines[4] = ",".join(cells)
    csv.write_text("\n".join(lines) + "\n")
    assert main(["plan", str(csv), "--scenario", str(small), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"drake-vs: error: {csv}: row 5, column 'u2'") and "'12x'" in err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_a_file_with_other_features_than_the_target_is_an_error(small, tmp_path, capsys):
    demos = scenario_demonstrations(scenario_from_yaml(SMALL, str(small)))[0]
    csv = write_demonstrations(tmp_path / "five.csv", demos)
    assert main(["plan", str(csv), "--scenario", "puma_eye_to_hand"]) == 2
    err = capsys.readouterr().err
    assert "five.csv demo 0: 6 features, but " in err and "puma_eye_to_hand.yaml: target.points has 5 points" in err


@pytest.mark.parametrize("argv,message", [
    (["plan", "tutorial4pts"], r"tutorial4pts.yaml: demonstrations: this scenario has no demonstrations section"),
    (["plan", "plan_sim1", "--scenario", "plan_sim2"], r"--scenario plan_sim2: only with a demonstrations CSV"),
    (["plan", "no_such_scenario"], r"no scenario file or shipped scenario named 'no_such_scenario'"),
])
def test_plan_without_what_it_needs_says_so(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("drake-vs: error: ") and __import__("re").search(message, err), err


def test_an_output_folder_that_is_a_file_is_an_error(small, tmp_path, capsys):
    taken = tmp_path / "taken"
    taken.write_text("not a folder")
    assert main(["plan", str(small), "--out", str(taken), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"drake-vs: error: cannot write the plan into {taken}: ") and "Traceback" not in err


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_is_a_line_per_ten_percent_on_a_terminal_without_tqdm():
    stream = _Terminal()
    progress = StepProgress("planning", stream, use_tqdm=False)
    for k in range(1, 73):
        progress(k, 72)
    progress.close()
    lines = stream.getvalue().splitlines()
    assert lines == [f"planning: {10 * i:3d} % ({-(-72 * i // 10)}/72)" for i in range(1, 11)]


def test_progress_uses_tqdm_when_it_is_importable(monkeypatch):
    bars = []

    class FakeBar:
        def __init__(self, total, desc, unit, file, leave):
            self.total, self.desc, self.file, self.n, self.closed = total, desc, file, 0, False
            bars.append(self)

        def update(self, n):
            self.n += n

        def close(self):
            self.closed = True

    monkeypatch.setattr(progress_module, "tqdm", FakeBar)
    stream = _Terminal()
    progress = StepProgress("planning", stream)
    for k in range(1, 19):
        progress(k, 18)
    progress.close()
    (bar,) = bars
    assert (bar.total, bar.desc, bar.n, bar.closed, bar.file) == (18, "planning", 18, True, stream)
    assert stream.getvalue() == ""


def test_progress_is_silent_off_a_terminal():
    stream = io.StringIO()
    progress = StepProgress("planning", stream, use_tqdm=False)
    for k in range(1, 11):
        progress(k, 10)
    assert stream.getvalue() == ""
