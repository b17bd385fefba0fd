"""Pose estimation from point features: ``X_CO`` from the pixels of a known target.

See :func:`drake_vs.pose.estimate.estimate_pose`; :class:`~drake_vs.pose.target.PoseTarget` is
the model; the linear starts are in :mod:`~drake_vs.pose.linear` and the Gauss-Newton
refinement in :mod:`~drake_vs.pose.refine`.
"""

from drake_vs.pose.estimate import MIN_POSE_POINTS, EstimatorOptions, PoseEstimate, estimate_pose, invalid_estimate
from drake_vs.pose.target import PoseTarget, TargetGeometry

__all__ = ["EstimatorOptions", "MIN_POSE_POINTS", "PoseEstimate", "PoseTarget", "TargetGeometry", "estimate_pose",
           "invalid_estimate"]
