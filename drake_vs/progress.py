"""Progress bars (tqdm) for work that takes more than a few seconds: simulations, sweeps,
analyses.  They go to stderr, and only when it is a terminal (and not ``--quiet``): a pipe, a
file or a test sees nothing; the results summary stays on stdout.

* :func:`progress_bar` -- a tqdm bar, disabled off a terminal.
* :class:`SimulationBar` -- simulated time against the run's end time; a
  :class:`~drake_vs.systems.simulation_progress.SimulationProgress` system (or a Simulator
  monitor) calls :meth:`SimulationBar.update_to` at the controller's rate.
* :class:`StepProgress` -- a counted task (planning steps): called with ``(done, total)``.
* :class:`CountingStream` -- adapts code that reports progress as text lines ending in
  ``"k/n runs ..."`` on a stream (``drake_vs.analysis.region``'s sweep) to a tqdm bar.
"""

from __future__ import annotations

import re
import sys

#: tqdm's bar class, imported at the first bar shown (see :class:`DisabledBar`).
tqdm = None


def _tqdm():
    global tqdm
    if tqdm is None:
        from tqdm import tqdm as bar_class

        tqdm = bar_class
    return tqdm


class DisabledBar:
    """What :func:`progress_bar` returns when nothing is shown: it accepts a tqdm bar's calls
    (``update``, ``close``, ``n``, ``disable``) and prints nothing.  tqdm itself (and the
    ``importlib.metadata`` it imports, about 40 ms of a command's start-up) is then never
    imported: a run whose stderr is a pipe or a file, or ``--quiet``, does not pay for it."""

    disable = True

    def __init__(self, total: float = 0.0):
        self.total, self.n = total, 0

    def update(self, n: float = 1) -> None:
        self.n += n

    def close(self) -> None:
        pass


def on_terminal(stream=None) -> bool:
    """True when ``stream`` (default stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


def progress_bar(total: float, desc: str, unit: str = "it", quiet: bool = False, stream=None, **kwargs):
    """A tqdm bar on ``stream`` (default stderr) when it is a terminal and not ``quiet``; else a
    :class:`DisabledBar`, which accepts the same calls and prints nothing."""
    stream = sys.stderr if stream is None else stream
    if quiet or not on_terminal(stream):
        return DisabledBar(total)
    return _tqdm()(total=total, desc=desc, unit=unit, file=stream, dynamic_ncols=True, leave=False, **kwargs)


class SimulationBar:
    """Simulated time of a run, from 0 to ``end_time`` seconds, as a progress bar."""

    FORMAT = "{desc}: {bar} {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]"

    def __init__(self, name: str, end_time: float, quiet: bool = False, stream=None):
        self.bar = progress_bar(end_time, f"simulate {name}", quiet=quiet, stream=stream, bar_format=self.FORMAT)
        self.end_time = float(end_time)
        self.t = 0.0  # simulated time reached (s)

    @property
    def disabled(self) -> bool:
        return self.bar.disable

    def update_to(self, t: float) -> None:
        """Move the bar to simulated time ``t`` (s); never backwards."""
        t = min(float(t), self.end_time)
        if t > self.t:
            self.bar.update(t - self.t)
            self.t = t

    def close(self) -> None:
        self.bar.close()


class CountingStream:
    """A stream for code that writes progress as text containing ``"<done>/<total> runs"``:
    each write moves a tqdm bar (on stderr, terminals only) instead of printing the text."""

    _COUNT = re.compile(r"(\d+)/(\d+) runs")

    def __init__(self, desc: str, quiet: bool = False, stream=None):
        self.desc, self.quiet, self.stream = desc, quiet, stream
        self.bar = None

    def isatty(self) -> bool:  # the writer then sends one update per step, not per quarter
        return True

    def write(self, text: str) -> int:
        match = self._COUNT.search(text)
        if match:
            done, total = int(match.group(1)), int(match.group(2))
            if self.bar is None:
                self.bar = progress_bar(total, self.desc, unit="run", quiet=self.quiet, stream=self.stream)
            self.bar.update(done - self.bar.n)
            if done >= total:
                self.close()
        return len(text)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class StepProgress:
    """Call with ``(done, total)`` after each step; :meth:`close` when finished.

    Args:
        label: what is counted (``"planning"``).
        stream: where to write (default ``sys.stderr`` at construction).
        use_tqdm: None: a tqdm bar; False: a line per 10 % instead.
    """

    def __init__(self, label: str, stream=None, use_tqdm: bool | None = None):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar = None
        self._done = 0
        self._tenths = 0
        self._tqdm = _tqdm() if (self.enabled and use_tqdm is not False) else None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        if self._tqdm is not None:
            if self._bar is None:
                self._bar = self._tqdm(total=total, desc=self.label, unit="step", file=self.stream, leave=False)
            self._bar.update(done - self._done)
            self._done = done
            return
        tenths = min(10, 10 * done // total)
        if tenths > self._tenths:
            self._tenths = tenths
            self.stream.write(f"{self.label}: {10 * tenths:3d} % ({done}/{total})\n")
            self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
