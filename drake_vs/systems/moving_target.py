"""MovingTarget: the pose of a target frame O moving with a constant body twist.

.. pydrake_system::

    name: MovingTarget
    output_ports:
    - target_pose

Output ``target_pose``: the pose vector ``[q; p]`` of O in the world at time t,
``X_WO(t) = X_WO(0) exp(t twist^)`` with ``twist = [v; w]`` the body twist of O (m/s, rad/s,
expressed in O).  A function of time only (no state): a conveyor-belt or rotating-table target
for tracking studies; with IBVS's proportional law the features lag a moving target by a
steady error ``e = ds/dt / lambda`` (Chaumette & Hutchinson 2007, section 4).
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs.se3 import POSE_VECTOR_SIZE, TWIST_SIZE, compose_pose_with_increment, se3_exp_pose_increment


@TemplateSystem.define("MovingTarget_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def MovingTarget_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, initial_pose_WO, twist, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.initial_pose_WO = np.asarray(initial_pose_WO, dtype=float).copy()
            self.twist = np.asarray(twist, dtype=float).copy()
            if self.initial_pose_WO.shape != (POSE_VECTOR_SIZE,) or self.twist.shape != (TWIST_SIZE,):
                raise ValueError("MovingTarget: needs a 7-entry pose vector and a 6-entry twist [v; w]")
            self.target_pose_output = self.DeclareVectorOutputPort(
                "target_pose", POSE_VECTOR_SIZE, self._calc, prerequisites_of_calc={self.time_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.initial_pose_WO, other.twist, converter=converter)

        def _calc(self, context, output):
            q, p = se3_exp_pose_increment(self.twist, context.get_time())
            output.SetFromVector(compose_pose_with_increment(self.initial_pose_WO, q, p))

    return Impl


MovingTarget = MovingTarget_[None]
