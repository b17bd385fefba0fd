"""A certified region of attraction of the free camera's continuous IBVS loop near the goal.

Three steps (see docs/certificate.md):

1. **Model.**  The closed loop ``dx/dt = f(x)`` in the pose error ``x = (p_C*C / d, theta_u(R_C*C))``
   (:mod:`drake_vs.analysis.error_dynamics`) is rational; its degree-3 Taylor polynomial ``F`` at
   the goal is computed exactly by truncated power series.  Taylor rather than a least-squares fit
   over a box: it is exact at the goal (same linearization, error O(|x|^4)), needs no box and no
   sample design, and the region that matters is a neighbourhood of the goal.
2. **Certificate for the model.**  ``V = x^T P x`` with ``A^T P + P A = -Q`` (Drake's
   ``RealContinuousLyapunovEquation``, A the linearization; Q from ``weights``, by default the
   pose error plus the image-centroid shift, :func:`default_weights`) and the largest ``rho``
   with ``dV/dt < 0`` on ``{0 < V < rho}`` for ``F``, by one SOS program
   (:mod:`drake_vs.analysis.sos_level`).  This is a proof for the polynomial model only.
3. **Check on the true loop** (:mod:`drake_vs.analysis.certificate_check`).  Dense samples of
   ``{V <= rho}`` (boundary, interior, and the roll and depth axes) evaluate ``dV/dt`` with the
   exact rational dynamics and the exact law, and (given intrinsics) whether every point stays in
   the image.  If any sample has ``dV/dt >= 0``,
   an undefined law, or a point out of view, rho shrinks below that sample's V and the check is
   repeated until no sample fails; the certificate says so (``shrunk_by``).  Since ``{V <= rho}``
   is forward invariant where V decreases, every start inside converges to the goal without a
   point leaving the image -- as far as the samples can tell for the true loop.

The size in a user's terms: the largest roll about the optical axis and the depth-ratio interval
contained along those axes (the slice used by :mod:`drake_vs.analysis.region`'s sweep), the
semi-axis along each pose coordinate, and :func:`agreement_with_sweep` for the fraction of a
sampled sweep's starts inside the set (all of which must have converged).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RealContinuousLyapunovEquation, RigidTransform

from drake_vs.analysis.certificate_check import rates, sample_unit_set, shrink_to_true_loop
from drake_vs.analysis.error_dynamics import IbvsErrorDynamics
from drake_vs.analysis.sos_level import largest_decreasing_level
from drake_vs.control_law import DepthMode
from drake_vs.intrinsics import CameraIntrinsics

COORDINATE_NAMES = ("tx", "ty", "tz", "rx", "ry", "rz")
#: A certified level is backed off by this fraction from the solver's optimum (its tolerance).
SOLVER_BACKOFF = 1e-4


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class RegionCertificate:
    """``{x : x^T P x <= rho}`` in the pose-error coordinates of ``dynamics``.

    Attributes:
        dynamics: the closed loop (goal, gain, depth mode, length scale d).
        degree: of the Taylor model.  A, Q, P: the linearization (1/s), the Lyapunov equation's
            right-hand side and its solution (``A^T P + P A = -Q``); q_rule: how Q was chosen.
        rho_model: the SOS level for the polynomial model (backed off by SOLVER_BACKOFF).
        rho: the certified level after the sampled checks of the true loop (<= rho_model).
        shrunk_by: why rho < rho_model (``""`` if it was not shrunk).
        multiplier: the SOS multiplier lambda.
        worst_rate_model: max sampled ``dV/dt / V`` of the model on ``{V <= rho_model}`` (1/s).
        worst_rate_true: max sampled ``dV/dt / V`` of the true loop on ``{V <= rho}`` (1/s).
        samples: number of sampled points per check; seed: of the sampler.
        image_checked: whether visibility in the image was part of the check.
        solver, solver_status, setup_time, solve_time, check_time: the SOS solve and the sampling (s).
    """

    dynamics: IbvsErrorDynamics = field(repr=False)
    degree: int
    q_rule: str
    A: np.ndarray
    Q: np.ndarray
    P: np.ndarray
    rho_model: float
    rho: float
    shrunk_by: str
    multiplier: float
    worst_rate_model: float
    worst_rate_true: float
    samples: int
    seed: int
    image_checked: bool
    solver: str
    solver_status: str
    setup_time: float
    solve_time: float
    check_time: float

    # ------------------------------------------------------------------ membership and size

    def V(self, x) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        return np.einsum("ki,ij,kj->k", x, self.P, x)

    def contains(self, x) -> np.ndarray:
        """(K,) whether the coordinates x (K, 6) lie in the certified set."""
        return self.V(x) <= self.rho

    def contains_X_CO(self, X_COs) -> np.ndarray:
        """(K,) whether the poses ``X_CO`` (RigidTransforms of the target in the camera) lie in it."""
        return self.contains(self.dynamics.coordinates_of_transforms(X_COs))

    def extent(self, direction) -> float:
        """Largest s with ``s * direction`` in the set (direction in x coordinates)."""
        u = np.asarray(direction, dtype=float)
        return float(np.sqrt(self.rho / (u @ self.P @ u)))

    def slice_coordinates(self, roll_deg, depth_ratio) -> np.ndarray:
        """(K, 6) coordinates of the starts ``X_CO = Rz(roll) [R*, (px*, py*, ratio pz*)]`` (the
        ``Perturbation(roll_deg, depth_ratio)`` of :mod:`drake_vs.analysis.region`): the camera
        rolled by ``-roll`` and moved by ``(1 - ratio) pz*`` along its optical axis."""
        roll = np.radians(np.atleast_1d(np.asarray(roll_deg, dtype=float)))
        ratio = np.atleast_1d(np.asarray(depth_ratio, dtype=float))
        pz = self.dynamics.X_CO_desired.translation()[2]
        x = np.zeros((max(len(roll), len(ratio)), 6))
        x[:, 2] = (1.0 - ratio) * pz / self.dynamics.length_scale
        x[:, 5] = -roll
        return x

    @property
    def max_roll_deg(self) -> float:
        """Largest rotation about the optical axis (deg) in the set, depth ratio 1."""
        roll = np.zeros(6)
        roll[5] = -1.0  # one radian of roll
        return float(np.degrees(self.extent(roll)))

    @property
    def depth_ratio_interval(self) -> tuple[float, float]:
        """Depth ratios (initial / desired depth) in the set along the optical axis, no roll."""
        half = self.extent(self.slice_coordinates(0.0, 0.0)[0])  # direction of ratio 1 -> 0
        return (1.0 - half, 1.0 + half)

    @property
    def semi_axes(self) -> dict:
        """The set's extent along each coordinate axis: translations in m, rotations in deg."""
        out = {}
        for i, name in enumerate(COORDINATE_NAMES):
            s = self.extent(np.eye(6)[i])
            out[name] = s * self.dynamics.length_scale if i < 3 else float(np.degrees(s))
        return out

    # ------------------------------------------------------------------ reports

    def to_json_dict(self) -> dict:
        lo, hi = self.depth_ratio_interval
        d = self.dynamics
        return {
            "depth_mode": d.depth_mode,
            "gain": d.gain,
            "length_scale_m": d.length_scale,
            "coordinates": "x = (p_C*C / length_scale, theta_u(R_C*C)): the camera's pose in the goal camera frame",
            "taylor_degree": self.degree,
            "lyapunov": {"Q_rule": self.q_rule, "Q": self.Q.tolist(), "P": self.P.tolist(), "A": self.A.tolist(),
                         "residual_max_abs": float(np.abs(self.A.T @ self.P + self.P @ self.A + self.Q).max())},
            "rho_model": self.rho_model,
            "rho": self.rho,
            "shrunk_by": self.shrunk_by,
            "sos_multiplier": self.multiplier,
            "worst_sampled_rate_model_per_s": self.worst_rate_model,
            "worst_sampled_rate_true_per_s": self.worst_rate_true,
            "samples_per_check": self.samples,
            "seed": self.seed,
            "image_checked": self.image_checked,
            "max_roll_deg": self.max_roll_deg,
            "depth_ratio_interval": [lo, hi],
            "semi_axes": self.semi_axes,
            "solver": self.solver,
            "solver_status": self.solver_status,
            "setup_time_s": self.setup_time,
            "solve_time_s": self.solve_time,
            "check_time_s": self.check_time,
        }

    def markdown(self, agreement: "SweepAgreement | None" = None) -> str:
        lo, hi = self.depth_ratio_interval
        ax = self.semi_axes
        lines = [
            f"## Certified region of attraction (depth mode `{self.dynamics.depth_mode}`)",
            "",
            f"- V = x^T P x from the Lyapunov equation A^T P + P A = -Q ({self.q_rule}) in "
            f"x = (camera position in the goal camera frame / {self.dynamics.length_scale:.3g} m, theta-u).",
            f"- SOS certificate for the degree-{self.degree} Taylor model: dV/dt < 0 on V < {self.rho_model:.4g} "
            f"({self.solver}, {self.solve_time:.2f} s; worst sampled model dV/dt / V {self.worst_rate_model:.3g} 1/s).",
            f"- True loop, {self.samples} samples of the set"
            + (" (dV/dt and every point in the image)" if self.image_checked else " (dV/dt)") + ": "
            + (f"shrunk to V <= {self.rho:.4g} ({self.shrunk_by})" if self.shrunk_by else f"V <= {self.rho:.4g} holds")
            + f"; worst sampled dV/dt / V {self.worst_rate_true:.3g} 1/s.",
            f"- Contains: rotations about the optical axis up to **{self.max_roll_deg:.1f} deg**, depth ratios "
            f"**[{lo:.3f}, {hi:.3f}]**; lateral offsets up to {1e3 * ax['tx']:.0f} mm (x), {1e3 * ax['ty']:.0f} mm (y), "
            f"tilts up to {ax['rx']:.1f} deg (x), {ax['ry']:.1f} deg (y) (each alone).",
            "- A proof for the polynomial model; for the true loop it holds on every sample, not everywhere.",
        ]
        if agreement is not None:
            lines.append(f"- Sampled sweep: {agreement.inside} of {agreement.total} starts inside the set "
                         f"({100 * agreement.fraction_inside:.1f}%), {agreement.inside_converged} of them converged"
                         + ("." if not agreement.inside_failed else
                            f"; NOT converged: runs {agreement.inside_failed}."))
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class SweepAgreement:
    """A sampled sweep against a certificate: every start inside must have converged."""

    total: int
    inside: int
    inside_converged: int
    inside_failed: list

    @property
    def fraction_inside(self) -> float:
        return self.inside / max(self.total, 1)

    @property
    def consistent(self) -> bool:
        return not self.inside_failed

    def to_json_dict(self) -> dict:
        return {"total": self.total, "inside": self.inside, "inside_converged": self.inside_converged,
                "inside_failed": self.inside_failed, "fraction_inside": self.fraction_inside,
                "consistent": self.consistent}


def agreement_with_sweep(certificate: RegionCertificate, starts_X_CO, run_classes) -> SweepAgreement:
    """Compare a sweep's starts (``X_CO`` RigidTransforms) and their classes (``converged`` or
    not) with the certified set."""
    starts_X_CO, run_classes = list(starts_X_CO), list(run_classes)
    if len(starts_X_CO) != len(run_classes):
        raise ValueError(f"agreement_with_sweep: {len(starts_X_CO)} starts but {len(run_classes)} run classes")
    inside = certificate.contains_X_CO(starts_X_CO) if starts_X_CO else np.zeros(0, bool)
    failed = [i for i in np.flatnonzero(inside) if run_classes[i] != "converged"]
    return SweepAgreement(total=len(starts_X_CO), inside=int(inside.sum()),
                          inside_converged=int(inside.sum()) - len(failed), inside_failed=[int(i) for i in failed])


# ---------------------------------------------------------------------------- the search


def certify_region(p_OP, X_CO_desired: RigidTransform, gain: float, depth_mode: DepthMode | str = "current",
                   constant_depth: float | None = None, *, intrinsics: CameraIntrinsics | None = None,
                   image_margin: float = 0.0, weights=None, degree: int = 3,
                   length_scale: float | None = None, samples: int = 20000, seed: int = 0,
                   solver: str = "clarabel") -> RegionCertificate:
    """Certify a sublevel set of a quadratic Lyapunov function for the continuous IBVS loop.

    Args:
        p_OP: (N, 3) target points in the target frame (m).
        X_CO_desired: the goal pose of the target in the camera.
        gain: lambda (1/s); depth_mode, constant_depth: as the controller's.
        intrinsics, image_margin: if given, the check also requires every point inside the image
            (``image_margin`` px from the border), as the simulation's ``features_lost`` verdict does.
        weights: Q in the coordinates x (translation / d, theta-u): 6 diagonal entries or a 6 x 6
            matrix; None: :func:`default_weights`.
        degree: of the Taylor model (>= 2; 3 is the default, higher degrees make larger SDPs).
        length_scale: d (m); None: ``|p_C*O|``.
        samples: points per sampled check (half on the boundary, half inside); seed: their draw.
        solver: ``clarabel`` or ``scs``.
    """
    try:
        mode = DepthMode(depth_mode).value
    except ValueError:
        raise ValueError(f"depth_mode: expected one of {[m.value for m in DepthMode]}, got {depth_mode!r}") from None
    if samples < 100:
        raise ValueError(f"samples: at least 100 points per check, got {samples}")
    dynamics = IbvsErrorDynamics(p_OP, X_CO_desired, gain, mode, constant_depth, length_scale)
    Q, q_rule = _weights(dynamics, intrinsics, weights)
    model = dynamics.taylor_model(degree)
    A = model.A
    if not np.all(np.linalg.eigvals(A).real < 0):
        raise ValueError(f"the loop is not locally stable at the goal (eig(A) = {np.linalg.eigvals(A)}): "
                         "no region of attraction to certify")
    P = lyapunov_matrix(A, Q)
    level = largest_decreasing_level(model.space.exponents, model.coefficients, P, solver)
    rho_model = level.rho * (1.0 - SOLVER_BACKOFF)
    start = time.perf_counter()
    unit = sample_unit_set(P, samples, seed)
    model_rates = rates(P, np.sqrt(rho_model) * unit, model)
    check = shrink_to_true_loop(dynamics, P, rho_model, unit, intrinsics, image_margin)
    check_time = time.perf_counter() - start
    return RegionCertificate(
        dynamics=dynamics, degree=degree, q_rule=q_rule, A=A, Q=Q, P=P, rho_model=rho_model, rho=check.rho,
        shrunk_by=check.reason, multiplier=level.multiplier, worst_rate_model=float(np.max(model_rates)),
        worst_rate_true=check.worst_rate, samples=len(unit), seed=seed, image_checked=intrinsics is not None,
        solver=level.solver, solver_status=level.status, setup_time=level.setup_time, solve_time=level.solve_time,
        check_time=check_time)


def lyapunov_matrix(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P with ``A^T P + P A = -Q`` (Drake's ``RealContinuousLyapunovEquation``), symmetrized."""
    P = RealContinuousLyapunovEquation(np.asarray(A, dtype=float), np.asarray(Q, dtype=float))
    return 0.5 * (P + P.T)


def _weights(dynamics, intrinsics, weights) -> tuple[np.ndarray, str]:
    if weights is None:
        Q = default_weights(dynamics, intrinsics)
        return Q, ("Q = I + J_c^T J_c / h^2, the image-centroid shift in half-images" if intrinsics is not None
                   else "Q = I")
    Q = np.asarray(weights, dtype=float)
    if Q.shape == (6,):
        Q, rule = np.diag(Q), f"Q = diag({_fmt(Q)})"
    else:
        rule = "Q given"
    if Q.shape != (6, 6) or not np.allclose(Q, Q.T) or not np.linalg.eigvalsh(Q).min() > 0:
        raise ValueError(f"weights: expected 6 positive numbers (the diagonal of Q) or a symmetric positive definite "
                         f"6 x 6 Q, got {weights}")
    return Q, rule


def default_weights(dynamics: IbvsErrorDynamics, intrinsics: CameraIntrinsics | None) -> np.ndarray:
    """``Q = I + J_c^T J_c / h^2`` with intrinsics, else ``I``.

    ``J_c`` (2 x 6) is the Jacobian of the image centroid of the features at the goal with
    respect to x, and h the image's smaller half-size in normalized coordinates
    (``min(width / fx, height / fy) / 2``).  A common shift of the features -- lateral translation
    and tilt, which IBVS also couples -- is what takes them out of view, so Q charges those
    directions one unit per half-image of centroid shift, and leaves rotation about the optical
    axis and depth (which keep the centroid) at the pose weight.  On tutorial4pts this gave the
    largest certified volume of the Q tried (docs/certificate.md).
    """
    if intrinsics is None:
        return np.eye(6)
    D_inv = np.diag([dynamics.length_scale] * 3 + [1.0] * 3)
    L = dynamics.L_star
    J_c = np.stack([L[0::2].mean(axis=0), L[1::2].mean(axis=0)]) @ D_inv
    h = 0.5 * min(intrinsics.width / intrinsics.fx, intrinsics.height / intrinsics.fy)
    return np.eye(6) + J_c.T @ J_c / h**2


def _fmt(values) -> str:
    return ", ".join(f"{v:.3g}" for v in np.asarray(values))
