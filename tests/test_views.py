"""The views of a simulate run: the progress bar follows simulated time on a terminal and
changes nothing in the run; `drake-vs simulate --meshcat` prints Meshcat's URL."""

import io
from pathlib import Path

import numpy as np
import pytest

from drake_vs.cli import main
from drake_vs.scenario import load_scenario, scenario_with
from drake_vs.simulation import simulate
from drake_vs.views import RunViews


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_follows_the_run_on_a_terminal_only():
    scenario = scenario_with(load_scenario("tutorial4pts"), **{"simulation.duration": 2.0})
    plain = simulate(scenario)
    assert not RunViews(scenario, stream=io.StringIO()).active  # a pipe: nothing attached
    terminal = Terminal()
    views = RunViews(scenario, stream=terminal)
    assert views.active
    result = simulate(scenario, **views.hooks())
    views.close()
    assert result.loop.diagram.HasSubsystemNamed("simulation_progress")
    assert views.bar.t == pytest.approx(result.summary.final_time, abs=1e-12)
    assert "simulate tutorial4pts" in terminal.getvalue()
    np.testing.assert_array_equal(result.log.features, plain.log.features)
    np.testing.assert_array_equal(result.log.twist, plain.log.twist)


def test_cli_meshcat_prints_the_url_and_keeps_stdout_for_the_summary(tmp_path, capsys):
    short = tmp_path / "short.yaml"
    short.write_text(Path(load_scenario("tutorial4pts").source).read_text().replace("duration: 30.0", "duration: 2.0"))
    assert main(["simulate", str(short), "--meshcat", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0].startswith("meshcat    http://localhost:")
    assert any(line.startswith("verdict    ") for line in lines)
    assert "simulate tutorial4pts" not in captured.err  # stderr is not a terminal here: no bar
    assert (tmp_path / "replay.html").stat().st_size > 1e6 and (tmp_path / "index.html").is_file()


def test_hold_waits_for_enter_only_on_a_terminal(capsys):
    scenario = load_scenario("tutorial4pts")
    views = RunViews(scenario, meshcat=True)

    class Keyboard(io.StringIO):
        def isatty(self):
            return True

    keyboard = Keyboard("\n")
    views.hold(stdin=keyboard)
    assert keyboard.tell() == 1 and "press Enter to exit" in capsys.readouterr().out
    piped = io.StringIO("\n")
    views.hold(stdin=piped)
    assert piped.tell() == 0
