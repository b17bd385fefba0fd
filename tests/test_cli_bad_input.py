"""The command line on hostile input: clean messages and exit codes, never a traceback, and a
scenario name never leaves the results folder."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drake_vs.cli import main
from drake_vs.output_paths import OutputPathError, prepare_folder, safe_name
from drake_vs.scenario import shipped_scenario_path

BASE = shipped_scenario_path("tutorial4pts").read_text()


def _short(tmp_path, name="s.yaml", **replace):
    text = BASE.replace("  duration: 30.0", "  duration: 0.2")
    for old, new in replace.items():
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_scenario_names_never_leave_the_results_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name, folder in (("../../x", "x"), ("/etc/evil", "etc_evil"), ("a b/c", "a_b_c"), (".hidden", "hidden"),
                         ("x" * 5000, "x" * 100)):
        path = _short(tmp_path, **{"name: tutorial4pts": f"name: '{name}'"})
        assert main(["simulate", str(path), "--no-plot"]) == 0
        assert (tmp_path / "results" / folder / "summary.json").is_file(), name
    assert not (tmp_path.parent / "x").exists() and safe_name("") == "unnamed"
    assert main(["graph", str(path)]) == 0 and (tmp_path / ("x" * 100 + ".dot")).is_file()
    (tmp_path / "graphs").mkdir()
    assert main(["graph", str(path), "--out", str(tmp_path / "graphs")]) == 0
    assert (tmp_path / "graphs" / ("x" * 100 + ".dot")).is_file()  # inside the folder, not beside it


@pytest.mark.parametrize("kind", ["file", "under_file", "long", "nul"])
def test_bad_out_paths_are_refused_before_the_run(tmp_path, capsys, kind):
    (tmp_path / "a_file").write_text("x")
    out = {"file": tmp_path / "a_file", "under_file": tmp_path / "a_file" / "sub",
           "long": tmp_path / ("y" * 300), "nul": str(tmp_path) + "/bad\x00name"}[kind]
    assert main(["simulate", str(_short(tmp_path)), "--out", str(out), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drake-vs: error: ") and "Traceback" not in err
    assert {"file": "is a file", "under_file": "which is a file", "long": "bytes; file systems allow 255",
            "nul": "NUL character"}[kind] in err


def test_an_unwritable_folder_is_named(tmp_path, monkeypatch):
    folder = tmp_path / "locked"
    folder.mkdir()
    monkeypatch.setattr(os, "access", lambda path, mode: False)  # as root, chmod would not stop a write
    with pytest.raises(OutputPathError, match="locked: cannot be written"):
        prepare_folder(folder)


@pytest.mark.parametrize("flags,message", [
    (["--rolls", "-3"], "--rolls: must be in [1, 361], got -3"),
    (["--processes", "0"], "--processes: must be in [1, 256], got 0"),
    (["--samples", "-5"], "--samples: must be in [0, 100000], got -5"),
    (["--rolls", "0"], "--rolls: must be in [1, 361], got 0"),
    (["--depth-modes", "current,guess"], "expected depth modes among"),
    (["--tolerance", "1e300"], "--tolerance: must be in [1e-15, 0.1]"),
])
def test_analyze_flags_have_ranges(flags, message, capsys):
    with pytest.raises(SystemExit) as info:
        main(["analyze", "tutorial4pts", *flags])
    assert info.value.code == 2 and message in capsys.readouterr().err


def test_analyze_refuses_a_sweep_too_large_to_finish(capsys):
    assert main(["analyze", "tutorial4pts", "--rolls", "361", "--depths", "101"]) == 2
    assert "the region sweep would start 109383 runs" in capsys.readouterr().err


def test_sigint_to_a_rendered_run_keeps_the_log_and_says_interrupted(tmp_path):
    """Ctrl-C in the middle of the default demo: log.csv and summary.json are written, the
    verdict is interrupted, the exit code 130, and no traceback reaches the terminal.  The demo
    runs here without an end (duration 1000 s, stop tolerance 0), so the signal always lands
    mid-run however fast the machine is."""
    import json

    endless = (shipped_scenario_path("puma_rendered").read_text()
               .replace("  duration: 20.0", "  duration: 1000.0").replace("  stop_tolerance: 2.0e-4", "  stop_tolerance: 0.0"))
    assert "1000.0" in endless and "stop_tolerance: 0.0" in endless
    scenario = tmp_path / "endless.yaml"
    scenario.write_text(endless)
    out = tmp_path / "run"
    exe = Path(sys.executable).with_name("drake-vs")
    # A shell starts background jobs with SIGINT ignored, and a child inherits that (Python then
    # installs no KeyboardInterrupt handler): give the CLI the default disposition a terminal has.
    process = subprocess.Popen([str(exe), "simulate", str(scenario), "--out", str(out), "--no-plot"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.time() + 300
        while time.time() < deadline and not _run_started(process):
            time.sleep(0.5)
        time.sleep(10.0)  # some frames into the run
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=300)
    finally:  # never leave the endless run behind
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verdict"] == "interrupted" and "Ctrl-C" in summary["reason"]
    rows = (out / "log.csv").read_text().splitlines()
    assert len(rows) - 1 == summary["rows"] >= 1 and "verdict    interrupted" in stdout


def _run_started(process) -> bool:
    """The CLI has started simulating once its results folder exists (it is made just before)."""
    return process.poll() is not None or Path(process.args[4]).is_dir()


def test_wall_time_limit_stops_a_run_with_its_log(tmp_path, capsys):
    # 10^5 s of simulated time: 2.5 million samples, far more than 2 s of wall time even compiled.
    path = _short(tmp_path, **{"  duration: 0.2": "  duration: 100000.0", "  stop_tolerance: 1.0e-6": "  stop_tolerance: 1.0e-15"})
    assert main(["simulate", str(path), "--out", str(tmp_path / "o"), "--no-plot", "--wall-time-limit", "2"]) == 130
    assert "wall-clock limit of 2 s elapsed" in capsys.readouterr().out


def test_a_run_interrupted_before_its_first_sample_still_has_an_honest_summary(tmp_path, monkeypatch):
    import json

    import drake_vs.simulation as simulation

    def interrupted(simulator, loop, outcome):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulation, "_advance", interrupted)
    assert main(["simulate", str(_short(tmp_path)), "--out", str(tmp_path / "o"), "--no-plot"]) == 130
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())  # strict JSON: NaN written as null
    assert summary["verdict"] == "interrupted" and summary["rows"] == 0 and summary["final_error_norm"] is None
    assert "no sample was logged" in summary["reason"]


def _tutorial_with(tmp_path, name, old, new):
    text = BASE.replace(old, new)
    assert text != BASE, old
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("points", ["[[-0.1, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]]",
                                    "[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]"])
def test_analyze_states_what_a_singular_goal_forbids(tmp_path, capsys, points):
    """Collinear or coincident points: simulate judges the run singular; analyze reports the
    local conditions and the sweep, and says why it did not linearize (rank of L* < 6)."""
    import json

    line = next(x for x in BASE.splitlines() if x.strip().startswith("points:"))
    path = _tutorial_with(tmp_path, "singular.yaml", line, f"  points: {points}")
    out = tmp_path / "report"
    assert main(["analyze", str(path), "--out", str(out), "--rolls", "3", "--depths", "2"]) == 0
    report = json.loads((out / "stability.json").read_text())
    skipped = report["not_analysed"]
    assert set(skipped) == {"continuous_linearization", "sampled_linearization", "certified_region_of_attraction"}
    assert all("rank 5 < 6" in reason for reason in skipped.values())
    assert "continuous_linearization" not in report and report["local"]["rank"] == 5
    assert "## Not analysed" in (out / "stability.md").read_text() and not (out / "eigenvalues.png").exists()
    assert report["region_of_attraction"]["runs"] == 3 * 2 * 3


def test_analyze_linearizes_a_saturated_law(tmp_path):
    """Speed bounds (inactive at the goal, where the twist is zero) leave the linearization
    exactly that of the unbounded law: the eigenvalues are -lambda (x6) for tutorial4pts."""
    import json

    path = _tutorial_with(tmp_path, "bounded.yaml", "controller:\n", "controller:\n  max_linear_speed: 0.5\n"
                          "  max_angular_speed: 0.5\n")
    out = tmp_path / "report"
    assert main(["analyze", str(path), "--out", str(out), "--rolls", "3", "--depths", "2"]) == 0
    report = json.loads((out / "stability.json").read_text())
    assert report["not_analysed"] == {}
    eigenvalues = np.array(report["continuous_linearization"]["eigenvalues"])
    np.testing.assert_allclose(eigenvalues[:, 0], -0.5, atol=1e-9)
