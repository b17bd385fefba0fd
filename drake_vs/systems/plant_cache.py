"""Cache entries that hold a controller's own MultibodyPlant context, as Drake's
``InverseDynamics`` does: the system's context owns the plant context, the cache refreshes its
positions (and velocities) from an input port when the port changes, and everything computed
from it (poses, Jacobians, mass matrix) is computed once per input value.

This keeps ``Calc`` methods pure: no system mutates a private scratch context.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import ValueProducer

from drake_vs.arm_model import relative_twist_jacobian


def declare_plant_context(system, plant, input_port, num_positions: int, with_velocities: bool, name: str,
                          offset: np.ndarray | None = None, step: float = 0.0):
    """A cache entry of ``system`` holding a context of ``plant``.

    The plant's positions are ``x[:n]`` of the input ``x`` (and its velocities ``x[n:2n]`` when
    ``with_velocities``).  With ``step = h > 0`` the positions are ``q + h qdot`` instead (a
    configuration a step along the motion; the input must carry velocities).
    """
    n = num_positions

    def calc(context, value):
        x = input_port.Eval(context)
        plant_context = value.get_mutable_value()
        if step > 0:
            plant.SetPositions(plant_context, x[:n] + step * x[n:2 * n])
        elif with_velocities:
            plant.SetPositionsAndVelocities(plant_context, x[:2 * n])
        else:
            plant.SetPositions(plant_context, x[:n])

    return system.DeclareCacheEntry(
        name, ValueProducer(allocate=lambda: Value[object](plant.CreateDefaultContext()), calc=calc),
        {system.input_port_ticket(input_port.get_index())})


def declare_relative_jacobian(system, plant, plant_context_entry, camera_frame, target_frame, mount_kind: str,
                              name: str):
    """A cache entry with ``J_rel(q)`` (6 x n, :func:`drake_vs.arm_model.relative_twist_jacobian`)
    at the configuration of the plant context held by ``plant_context_entry``."""

    def calc(context, value):
        value.set_value(relative_twist_jacobian(plant, plant_context_entry.Eval(context), camera_frame, target_frame,
                                                mount_kind))

    return system.DeclareCacheEntry(name, ValueProducer(allocate=lambda: Value[object](()), calc=calc),
                                    {plant_context_entry.ticket()})
