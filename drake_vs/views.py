"""What ``drake-vs simulate`` shows while a run goes: the live Meshcat view (``--meshcat``),
real-time pacing (``--realtime``) and a progress bar of simulated time (stderr, terminals).

:class:`RunViews` holds them and gives the two hooks the loop needs (see
:mod:`drake_vs.loop_hooks`): :meth:`RunViews.extend` on the loop's builder before it is built
(adds ``MeshcatVisualizer`` + ``CameraOverlay`` and ``SimulationProgress``, at the
controller's rate) and :meth:`RunViews.configure` on its simulator (target real-time rate 1)::

    views = RunViews(scenario, meshcat=True, realtime=True)
    with views.attached():
        result = simulate(scenario)
    views.close()

With nothing to show (no Meshcat, no real time, stderr not a terminal or ``quiet``) the hooks
are not installed at all and the run is exactly ``simulate(scenario)``.
"""

from __future__ import annotations

from contextlib import nullcontext

from drake_vs.loop_hooks import views_attached
from drake_vs.progress import SimulationBar

#: Meshcat's live view gets at least this publish period (s): 30 frames a second is plenty.
MIN_LIVE_PERIOD = 1.0 / 60.0


class RunViews:
    """The live views of one run of ``scenario`` (a Scenario)."""

    def __init__(self, scenario, meshcat: bool = False, realtime: bool = False, quiet: bool = False,
                 stream=None):
        self.scenario = scenario
        self.meshcat = None
        if meshcat:
            from drake_vs.meshcat_view import start_meshcat

            self.meshcat = start_meshcat()
        self.realtime = realtime
        self.bar = SimulationBar(scenario.name, scenario.simulation.duration, quiet=quiet, stream=stream)
        self.overlay = None

    @property
    def url(self) -> str | None:
        """The live Meshcat's address, or None."""
        return self.meshcat.web_url() if self.meshcat is not None else None

    @property
    def active(self) -> bool:
        return self.meshcat is not None or self.realtime or not self.bar.disabled

    def extend(self, builder) -> None:
        """Add the views' systems to the loop's ``builder`` (before ``Build``)."""
        from drake_vs.meshcat_view import add_meshcat, parts_from_builder
        from drake_vs.systems.simulation_progress import SimulationProgress

        parts = parts_from_builder(builder, self.scenario)
        if self.meshcat is not None:
            parts.period = max(parts.period, MIN_LIVE_PERIOD)
            self.overlay = add_meshcat(builder, parts, self.meshcat)
        if not self.bar.disabled:
            builder.AddNamedSystem("simulation_progress", SimulationProgress(self.bar, parts.period))

    def configure(self, simulator, loop) -> None:
        """Set the simulator's target real-time rate to 1 (``--realtime``)."""
        if self.realtime:
            simulator.set_target_realtime_rate(1.0)

    def attached(self):
        """A context in which the loop built and simulated gets these views."""
        if not self.active:
            return nullcontext()
        return views_attached(self.extend, self.configure)

    def close(self) -> None:
        self.bar.close()

    def hold(self, stdin=None) -> None:
        """Keep the live Meshcat up until Enter is pressed, when the run is interactive (a
        terminal on stdin); otherwise return at once (the server ends with the process)."""
        import sys

        stdin = sys.stdin if stdin is None else stdin
        if self.meshcat is not None and getattr(stdin, "isatty", lambda: False)():
            print(f"meshcat    still serving {self.url}; press Enter to exit", flush=True)
            stdin.readline()
