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

Every law of the form ``v = -lambda L_hat^+ e`` on its own feature set (ibvs; pbvs and hybrid,
whose closed forms are that law with an invertible L) has the same conditions with its L
(:func:`law_goal_matrices`): for pbvs and hybrid ``L_hat^+ L* = I`` at the goal, so the six
rates are -lambda.  The partitioned law is not of that form (w_z and v_z have laws of their
own), so it has no such conditions; :data:`NOT_ANALYSED` says why.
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


#: Why a law has no local conditions of the ``-lambda L_hat^+ e`` form.
NOT_ANALYSED = {
    "partitioned": "the partitioned law is not v = -lambda L_hat^+ e on one feature set (w_z follows the segment "
                   "angle, v_z the polygon area, the other four the points minus the z contribution), so "
                   "eig(L_hat^+ L*) does not describe it; its local behaviour is the linearization's eigenvalues",
}


def law_goal_matrices(parameters, s_star, Z_star, pose_CO_star, p_OP) -> tuple[np.ndarray, np.ndarray] | None:
    """``(L*, L_hat)`` of a law's feature set at the goal (``parameters`` a ServoParameters;
    s* 2N, Z* N, X_C*O a pose vector, p_OP N x 3), or None for a law not of the
    ``-lambda L_hat^+ e`` form (:data:`NOT_ANALYSED`)."""
    from drake_vs.features import Goal, Law, Measurement, estimated_interaction, feature_set_for

    if parameters.law is Law.IBVS:
        return goal_interaction_matrices(s_star, Z_star, parameters.depth_mode, parameters.constant_depth)
    if parameters.law.value in NOT_ANALYSED:
        return None
    s_star, Z_star = np.asarray(s_star, dtype=float), np.asarray(Z_star, dtype=float)
    pose = np.asarray(pose_CO_star, dtype=float)
    m, g = Measurement(s_star, Z_star, None, pose, True), Goal(s_star, Z_star, pose)
    fs = feature_set_for(parameters, m, g, p_OP)
    s, desired = fs.value(m, g), fs.desired(g)
    depth, desired_depth = fs.depth(m, g), fs.desired_depth(m, g)
    L_star = fs.interaction(s, depth)
    L_hat = estimated_interaction(fs, s, depth, desired, desired_depth, parameters.depth_mode, parameters.constant_depth)
    return np.asarray(L_star, dtype=float), np.asarray(L_hat, dtype=float)


def local_conditions(s_star, Z_star, gain: float, depth_mode: DepthMode | str,
                     constant_depth: float | None = None, matrices=None) -> LocalConditions:
    """The local conditions at s* (2N, normalized) and Z* (N, m); ``matrices`` ``(L*, L_hat)``
    of another law's feature set (:func:`law_goal_matrices`) replace the points' ones."""
    L_star, L_hat = matrices if matrices is not None else goal_interaction_matrices(s_star, Z_star, depth_mode,
                                                                                    constant_depth)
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
