"""The pose estimate as a differentiable function of the pixels (AutoDiffXd).

The estimate ``x*`` minimizes ``|r(x, uv)|^2`` with ``r = uv_hat(x) - uv``.  One Gauss-Newton
step taken from ``x*`` in AutoDiffXd arithmetic,
``x = x* [+] -(J^T J)^-1 J^T r(x*, uv)``, has the value ``x*`` (to the solver's tolerance) and
the derivative ``dx/duv = (J^T J)^-1 J^T``: the implicit function's derivative, exact at zero
residual (the linearization point of a loop at its goal with exact pixels) and its
Gauss-Newton approximation otherwise.  This lets ``Linearize`` see through a PoseEstimator.
"""

from __future__ import annotations

import numpy as np

from drake_vs.features.rotation import quaternion_from_rotation_matrix, rotation_from_theta_u
from drake_vs.pose.estimate import PoseEstimate


def pose_vector_with_derivatives(estimate: PoseEstimate, pixels) -> np.ndarray:
    """The (7,) pose vector of a valid float ``estimate`` as AutoDiffXd scalars whose
    derivatives are those of the pixels (2N,) AutoDiffXd input (see the module docstring)."""
    uv = np.asarray(pixels).reshape(-1, 2)[estimate.used].reshape(-1)
    uv_values = np.array([u.value() for u in uv])
    J = estimate.jacobian
    gain = np.linalg.solve(J.T @ J, J.T)  # (6, 2k)
    residual = (estimate.residual + uv_values) - uv  # r(x*, uv): its value is the float residual
    step = -(gain @ residual)
    R_d = rotation_from_theta_u(step[3:])
    R = R_d @ estimate.R_CO
    p = R_d @ estimate.p_CO + step[:3]
    return np.concatenate([quaternion_from_rotation_matrix(R), p])
