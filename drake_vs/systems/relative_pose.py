"""RelativePose: the true pose of the target in the camera, ``X_CO = X_WC^-1 X_WO``.

.. pydrake_system::

    name: RelativePose
    input_ports:
    - camera_pose
    - target_pose
    output_ports:
    - pose_CO

Inputs: ``camera_pose`` (pose vector of C in W) and ``target_pose`` (pose vector of O in W),
pose vectors ``[qw, qx, qy, qz, px, py, pz]``.  Output: ``pose_CO`` (7), the pose vector of O in
C with a unit quaternion (``qw >= 0``): the ideal pose a pose-based law uses with
``controller.pose_source: true`` (the textbook comparisons), where a ``PoseEstimator`` would
otherwise estimate it from the image.  Scalar-templated (float, AutoDiffXd), so a loop that
contains it can be linearized.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs import kernels
from drake_vs.features.rotation import quaternion_product, transform_point, unit_quaternion
from drake_vs.se3 import POSE_VECTOR_SIZE, scalar_value


def relative_pose_vector(pose_WC, pose_WO) -> np.ndarray:
    """Pose vector of O in C from those of C and O in W (float or AutoDiffXd; ``qw >= 0``)."""
    q_WC = unit_quaternion(pose_WC[:4])
    q_CW = np.array([q_WC[0], -q_WC[1], -q_WC[2], -q_WC[3]])
    q_CO = unit_quaternion(quaternion_product(q_CW, pose_WO[:4]))
    if scalar_value(q_CO[0]) < 0:
        q_CO = -q_CO
    p_CO = transform_point(np.concatenate([q_CW, [0.0, 0.0, 0.0]]), pose_WO[4:7] - pose_WC[4:7])
    return np.concatenate([q_CO, p_CO])


@TemplateSystem.define("RelativePose_", T_list=[float, AutoDiffXd])
def RelativePose_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.camera_pose_input = self.DeclareVectorInputPort("camera_pose", POSE_VECTOR_SIZE)
            self.target_pose_input = self.DeclareVectorInputPort("target_pose", POSE_VECTOR_SIZE)
            # The compiled relative pose (float): the Python function's bits, written in place.
            self._kernel = kernels.active() if T is float else None
            calc = self._calc if self._kernel is None else self._calc_kernel
            self.pose_output = self.DeclareVectorOutputPort("pose_CO", POSE_VECTOR_SIZE, calc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, converter=converter)

        def _calc(self, context, output):
            output.SetFromVector(relative_pose_vector(self.camera_pose_input.Eval(context),
                                                      self.target_pose_input.Eval(context)))

        def _calc_kernel(self, context, output):
            self._kernel.relative_pose_vector_into(self.camera_pose_input.EvalBasicVector(context).get_value(),
                                                   self.target_pose_input.EvalBasicVector(context).get_value(),
                                                   output.get_mutable_value())

    return Impl


#: The double-precision RelativePose.
RelativePose = RelativePose_[None]
