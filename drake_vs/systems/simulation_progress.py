"""SimulationProgress: reports the simulated time to a progress bar at a fixed rate."""

from __future__ import annotations

from pydrake.systems.framework import LeafSystem


class SimulationProgress(LeafSystem):
    """Calls ``bar.update_to(t)`` every ``period`` seconds of simulated time (from t = 0):
    a publish event, so it changes nothing in the simulation it watches.

    .. pydrake_system::

        name: SimulationProgress

    ``bar`` is anything with ``update_to(t)``, e.g. :class:`drake_vs.progress.SimulationBar`.
    """

    def __init__(self, bar, period: float):
        super().__init__()
        if not period > 0:
            raise ValueError(f"SimulationProgress: period must be positive, got {period}")
        self.bar = bar
        self.period = float(period)
        self.DeclarePeriodicPublishEvent(self.period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    def _publish(self, context) -> None:
        self.bar.update_to(context.get_time())
