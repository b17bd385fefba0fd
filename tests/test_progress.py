"""Progress bars: the SimulationProgress system's publish times, the tqdm bars' terminal-only
output, and the sweep text adapter."""

import io

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_vs.progress import CountingStream, SimulationBar, progress_bar
from drake_vs.systems.simulation_progress import SimulationProgress


class Terminal(io.StringIO):
    def isatty(self):
        return True


class Times:
    def __init__(self):
        self.times = []

    def update_to(self, t):
        self.times.append(t)


def test_simulation_progress_publishes_every_period_from_zero():
    bar = Times()
    builder = DiagramBuilder()
    builder.AddSystem(SimulationProgress(bar, period=0.25))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(1.1)
    np.testing.assert_allclose(bar.times, np.arange(5) * 0.25, atol=1e-12)


def test_simulation_progress_rejects_a_non_positive_period():
    with pytest.raises(ValueError, match="period must be positive, got 0"):
        SimulationProgress(Times(), 0.0)


def test_bars_print_on_a_terminal_only():
    pipe, terminal = io.StringIO(), Terminal()
    for stream in (pipe, terminal):
        bar = SimulationBar("demo", 2.0, stream=stream)
        for t in (0.5, 1.0, 0.8, 2.0, 5.0):  # never backwards, never beyond the end
            bar.update_to(t)
        assert bar.t == 2.0
        bar.close()
    assert pipe.getvalue() == ""
    assert "simulate demo" in terminal.getvalue() and "/2.00 s simulated" in terminal.getvalue()
    quiet = Terminal()
    progress_bar(3, "quiet", quiet=True, stream=quiet).update(3)
    assert quiet.getvalue() == ""


def test_counting_stream_turns_sweep_lines_into_a_bar():
    terminal = Terminal()
    stream = CountingStream("region sweep", stream=terminal)
    assert stream.isatty()
    for done in (0, 4):
        stream.write(f"\r  sweep [###...] {done}/9 runs, 1.0 runs/s, eta 3 s")
    assert (stream.bar.n, stream.bar.total) == (4, 9)
    stream.write("\r  sweep [######] 9/9 runs, 1.0 runs/s, eta 0 s\n")
    assert stream.bar is None  # closed at 9/9
    assert "region sweep" in terminal.getvalue() and "/9" in terminal.getvalue()
    silent = CountingStream("x", stream=io.StringIO())
    silent.write("0/2 runs")
    assert silent.bar.disable


def test_a_run_that_shows_no_bar_never_imports_tqdm():
    """Off a terminal the bar is a DisabledBar (counting, printing nothing) and tqdm, with the
    importlib.metadata it pulls in, stays unimported: start-up time of scripted runs."""
    import subprocess
    import sys

    code = ("import io, sys\n"
            "from drake_vs.progress import DisabledBar, SimulationBar, progress_bar\n"
            "bar = progress_bar(4, 'runs', stream=io.StringIO())\n"
            "bar.update(3)\n"
            "sim = SimulationBar('demo', 1.0, stream=io.StringIO())\n"
            "sim.update_to(0.5)\n"
            "print(type(bar).__name__, bar.n, sim.disabled, 'tqdm' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["DisabledBar", "3", "True", "False"]
