"""ArmFramePoses: the camera and target poses of an arm scenario from the robot's state.

.. pydrake_system::

    name: ArmFramePoses
    input_ports:
    - robot_state
    output_ports:
    - camera_pose
    - target_pose
    - camera_jacobian_condition

Input ``robot_state`` ``[q; v]`` (rad, rad/s; the plant's state output).  Outputs
``camera_pose`` (pose vector of C in W) and ``target_pose`` (pose vector of O in W), pose
vectors ``[qw, qx, qy, qz, px, py, pz]``, from forward kinematics of the system's own copy of
the robot model (:class:`drake_vs.arm_model.ArmModel`), like Drake's controllers keep theirs;
``camera_jacobian_condition`` (1): the condition number of the relative-twist Jacobian
``J_rel(q)`` (large near a singular arm configuration; inf when it lost rank).  Depends on the
positions only; the plant context and ``J_rel`` are cache entries of this system's context.
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs.arm_model import ArmModel
from drake_vs.se3 import POSE_VECTOR_SIZE, pose_vector_from_rigid_transform, scalar_value
from drake_vs.systems.plant_cache import declare_plant_context, declare_relative_jacobian


def condition_number(J) -> float:
    """sigma_max / sigma_min of a float or AutoDiffXd matrix (inf when rank-deficient)."""
    J = np.vectorize(scalar_value)(J) if J.dtype == object else J
    sigma = np.linalg.svd(J, compute_uv=False)
    return float(sigma[0] / sigma[-1]) if sigma[-1] > 0 else float("inf")


@TemplateSystem.define("ArmFramePoses_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def ArmFramePoses_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, arm: ArmModel, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.arm = arm
            n = arm.num_joints
            plant = arm.plant if T is float else arm.plant.ToAutoDiffXd()
            camera = plant.GetFrameByName(arm.camera_frame.name())
            target = plant.GetFrameByName(arm.target_frame.name())
            self.robot_state_input = self.DeclareVectorInputPort("robot_state", 2 * n)
            self._plant_context = declare_plant_context(self, plant, self.robot_state_input, n, False, "plant_context")
            self._jacobian = declare_relative_jacobian(self, plant, self._plant_context, camera, target,
                                                       arm.mount.kind, "relative_twist_jacobian")
            deps = {self._plant_context.ticket()}
            self.camera_pose_output = self.DeclareVectorOutputPort(
                "camera_pose", POSE_VECTOR_SIZE,
                lambda c, out: out.SetFromVector(self._pose_in_world(c, camera)), deps)
            self.target_pose_output = self.DeclareVectorOutputPort(
                "target_pose", POSE_VECTOR_SIZE,
                lambda c, out: out.SetFromVector(self._pose_in_world(c, target)), deps)
            self.camera_jacobian_condition_output = self.DeclareVectorOutputPort(
                "camera_jacobian_condition", 1,
                lambda c, out: out.SetAtIndex(0, condition_number(self._jacobian.Eval(c))), {self._jacobian.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.arm, converter=converter)

        def _pose_in_world(self, context, frame):
            return pose_vector_from_rigid_transform(frame.CalcPoseInWorld(self._plant_context.Eval(context)))

    return Impl


ArmFramePoses = ArmFramePoses_[None]
