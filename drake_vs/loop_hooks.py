"""The seam between a run's views (Meshcat, progress bar, real-time pacing) and the loop
builders and simulation.  TEMPORARY in its mechanism, permanent in its interface.

What the views need is two calls the builders and ``simulate`` do not make yet:

* ``extend(builder)`` on the loop's ``DiagramBuilder`` just before ``builder.Build()``, to add
  systems (``MeshcatVisualizer``, ``CameraOverlay``, ``SimulationProgress``) and connect them
  to the loop's ports;
* ``configure(simulator, loop)`` on the ``Simulator`` once made, e.g. to set the target
  real-time rate.

Until ``build_loop(scenario, extend=...)`` and ``simulate(..., configure=...)`` exist,
:func:`views_attached` gives both by wrapping, for the duration of a ``with`` block in this
thread only, ``DiagramBuilder.Build`` (the first builder that holds a ``point_camera``, i.e.
the loop's, is extended once) and ``drake_vs.simulation.make_simulator``.  This module is
the only place the views touch ``drake_vs.simulation``.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

from pydrake.systems.framework import DiagramBuilder

LOOP_MARKER_SYSTEM = "point_camera"  # every loop built today has one


@contextmanager
def views_attached(extend=None, configure=None):
    """Within the block, the loop's builder is passed to ``extend(builder)`` before it is
    built, and each simulator made by ``drake_vs.simulation.make_simulator`` to
    ``configure(simulator, loop)``."""
    import drake_vs.simulation as simulation

    owner = threading.get_ident()
    original_build, original_make = DiagramBuilder.Build, simulation.make_simulator
    pending = [extend] if extend is not None else []

    def build(builder):
        if pending and threading.get_ident() == owner and _is_loop_builder(builder):
            pending.pop()(builder)
        return original_build(builder)

    def make_simulator(loop):
        simulator = original_make(loop)
        if configure is not None and threading.get_ident() == owner:
            configure(simulator, loop)
        return simulator

    DiagramBuilder.Build = build
    simulation.make_simulator = make_simulator
    try:
        yield
    finally:
        DiagramBuilder.Build = original_build
        simulation.make_simulator = original_make


def _is_loop_builder(builder) -> bool:
    return any(s.get_name() == LOOP_MARKER_SYSTEM for s in builder.GetSystems())
