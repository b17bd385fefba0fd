"""What ``drake-vs simulate`` shows while a run goes: the live Meshcat view (``--meshcat``),
real-time pacing (``--realtime``) and a progress bar of simulated time (stderr, terminals).

:class:`RunViews` holds them and gives the two hooks ``simulate`` takes:
:meth:`RunViews.extend` on the loop's builder before it is built (adds ``MeshcatVisualizer`` +
``CameraOverlay`` and ``SimulationProgress`` to the loop's :class:`~drake_vs.loops.ViewPorts`,
at the controller's rate) and :meth:`RunViews.configure` on its simulator (target real-time
rate 1)::

    views = RunViews(scenario, meshcat=True, realtime=True)
    result = simulate(scenario, **views.hooks())
    views.close()

With nothing to show (no Meshcat, no real time, stderr not a terminal or ``quiet``) the hooks
are not installed at all and the run is exactly ``simulate(scenario)``.
"""

from __future__ import annotations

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

    def extend(self, builder, ports) -> None:
        """Add the views' systems to the loop's ``builder`` (before ``Build``), connected to the
        loop's ``ports`` (:class:`drake_vs.loops.ViewPorts`)."""
        from dataclasses import replace

        from drake_vs.meshcat_view import add_meshcat
        from drake_vs.systems.simulation_progress import SimulationProgress

        if self.meshcat is not None:
            self.overlay = add_meshcat(builder, replace(ports, period=max(ports.period, MIN_LIVE_PERIOD)), self.meshcat)
        if not self.bar.disabled:
            builder.AddNamedSystem("simulation_progress", SimulationProgress(self.bar, ports.period))

    def configure(self, simulator, loop) -> None:
        """Set the simulator's target real-time rate to 1 (``--realtime``)."""
        if self.realtime:
            simulator.set_target_realtime_rate(1.0)

    def hooks(self) -> dict:
        """``simulate``'s keyword arguments that attach these views (none when there is nothing
        to show: the run is then exactly ``simulate(scenario)``)."""
        return {"extend": self.extend, "configure": self.configure} if self.active else {}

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
