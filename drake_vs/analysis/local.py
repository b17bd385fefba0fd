"""Local stability conditions of IBVS at the desired features.

With ``e = s - s*`` and the law ``v = -lambda L_hat^+ e``, the closed loop is
``de/dt = -lambda L L_hat^+ e`` (L the true interaction matrix).  Near the goal
(Chaumette & Hutchinson 2006, section IV):

* in the 6-D pose error ``xi`` (camera body coordinates) the loop is
  ``dxi/dt = -lambda L_hat^+ L* xi``: locally asymptotically stable iff every eigenvalue of
  ``L_hat^+ L*`` has a positive real part;
* in feature space ``L* L_hat^+`` (2N x 2N) has rank at most 6, so with 2N > 6 it has
  ``2N - 6`` zero eigenvalues: errors in the null space of ``L_hat^+`` produce no motion,
  the room for local minima away from the goal.

All matrices are evaluated at the desired features s* and depths Z*, where the current,
desired and mean modes coincide; the constant-depth mode uses its assumed depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.control_law import DepthMode, estimated_interaction_matrix
from drake_vs.interaction import analyze_interaction_matrix, interaction_matrix_from_features


@dataclass(frozen=True)
class LocalConditions:
    """The local analysis at the goal.

    Attributes:
        depth_mode: the controller's depth mode.
        rank, singular_values, condition_number: of the true ``L*`` (2N x 6).
        estimated_singular_values, estimated_condition_number: of ``L_hat`` at the goal.
        eig_Lhat_pinv_L: eigenvalues of ``L_hat^+ L*`` (6).
        eig_L_Lhat_pinv: eigenvalues of ``L* L_hat^+`` (2N).
        locally_stable: all eigenvalues of ``L_hat^+ L*`` have positive real parts (and L* has
            rank 6).
        null_space_dimension: ``2N - rank(L_hat)``: dimensions of feature error the law
            cannot act on.
        pose_rates: ``-gain * eig(L_hat^+ L*)``, the continuous closed loop's eigenvalues (1/s).
    """

    depth_mode: str
    rank: int
    singular_values: np.ndarray
    condition_number: float
    estimated_singular_values: np.ndarray
    estimated_condition_number: float
    eig_Lhat_pinv_L: np.ndarray
    eig_L_Lhat_pinv: np.ndarray
    locally_stable: bool
    null_space_dimension: int
    pose_rates: np.ndarray

    @property
    def verdict(self) -> str:
        if self.rank < 6:
            return f"L* has rank {self.rank} < 6 at the goal: the pose is not observable from these features"
        if self.locally_stable:
            return "locally asymptotically stable: every eigenvalue of L_hat^+ L* has a positive real part"
        bad = [complex(v) for v in self.eig_Lhat_pinv_L if not v.real > 0]
        return f"not locally stable: eigenvalues of L_hat^+ L* with non-positive real part {bad}"


def goal_interaction_matrices(s_star, Z_star, depth_mode: DepthMode | str,
                              constant_depth: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(L*, L_hat)`` at the goal: the true interaction matrix and the one the law inverts."""
    s_star = np.asarray(s_star, dtype=float)
    Z_star = np.asarray(Z_star, dtype=float)
    L_star = interaction_matrix_from_features(s_star, Z_star)
    L_hat = estimated_interaction_matrix(s_star, Z_star, s_star, Z_star, DepthMode(depth_mode), constant_depth)
    return L_star, L_hat


def local_conditions(s_star, Z_star, gain: float, depth_mode: DepthMode | str,
                     constant_depth: float | None = None) -> LocalConditions:
    """The local conditions at s* (2N, normalized) and Z* (N, m)."""
    L_star, L_hat = goal_interaction_matrices(s_star, Z_star, depth_mode, constant_depth)
    true = analyze_interaction_matrix(L_star)
    est = analyze_interaction_matrix(L_hat)
    L_hat_pinv = np.linalg.pinv(L_hat)
    eig_pose = sorted_eigenvalues(np.linalg.eigvals(L_hat_pinv @ L_star))
    eig_features = sorted_eigenvalues(np.linalg.eigvals(L_star @ L_hat_pinv))
    return LocalConditions(
        depth_mode=DepthMode(depth_mode).value,
        rank=true.rank,
        singular_values=true.singular_values,
        condition_number=true.condition_number,
        estimated_singular_values=est.singular_values,
        estimated_condition_number=est.condition_number,
        eig_Lhat_pinv_L=eig_pose,
        eig_L_Lhat_pinv=eig_features,
        locally_stable=bool(true.rank == 6 and np.all(eig_pose.real > 0)),
        null_space_dimension=int(L_hat.shape[0] - est.rank),
        pose_rates=sorted_eigenvalues(-gain * eig_pose),
    )


def sorted_eigenvalues(values: np.ndarray) -> np.ndarray:
    """Eigenvalues sorted by real part, then imaginary part (for stable comparisons)."""
    values = np.asarray(values, dtype=complex)
    return values[np.lexsort((values.imag, values.real))]
