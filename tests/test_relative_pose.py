"""RelativePose on its own: X_CO against Drake's RigidTransform algebra X_WC^-1 X_WO."""

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from servo_geometry import pose_vector

from drake_vs.systems.relative_pose import RelativePose

from conftest import random_rotation


def test_pose_of_the_target_in_the_camera(rng):
    system = RelativePose()
    ad = system.ToAutoDiffXd()
    context, ad_context = system.CreateDefaultContext(), ad.CreateDefaultContext()
    for _ in range(20):
        X_WC = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
        X_WO = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
        pose_WC, pose_WO = pose_vector(X_WC.GetAsMatrix4()), pose_vector(X_WO.GetAsMatrix4())
        pose_WC[:4] *= 1.7  # a quaternion need not be unit on the input
        if rng.uniform() < 0.5:
            pose_WO[:4] *= -1.0  # nor have w >= 0
        expected = pose_vector((X_WC.inverse() @ X_WO).GetAsMatrix4())
        for s, c in ((system, context), (ad, ad_context)):
            s.GetInputPort("camera_pose").FixValue(c, pose_WC)
            s.GetInputPort("target_pose").FixValue(c, pose_WO)
        np.testing.assert_allclose(system.GetOutputPort("pose_CO").Eval(context), expected, atol=1e-12)
        np.testing.assert_allclose([v.value() for v in ad.GetOutputPort("pose_CO").Eval(ad_context)], expected,
                                   atol=1e-12)
