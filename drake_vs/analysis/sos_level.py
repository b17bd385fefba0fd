"""The largest sublevel set of a quadratic Lyapunov function on which a polynomial vector field
decreases it, by one sum-of-squares program (Drake ``MathematicalProgram``, Clarabel or SCS).

Given ``dx/dt = F(x)`` (polynomial of degree d, ``F(0) = 0``) and ``V = x^T P x`` (P > 0), solve

    maximize rho  over rho, lambda >= 0
    subject to    (V - rho) V^k - lambda dV/dt   is SOS,      dV/dt = 2 x^T P F(x),

with ``k = floor(d / 2)`` so both terms have the same degree.  Why it certifies: where
``dV/dt >= 0`` and ``x != 0``, the SOS polynomial is >= 0 gives ``(V - rho) V^k >= lambda dV/dt
>= 0``, so ``V >= rho``; hence ``dV/dt < 0`` on ``{0 < V < rho}`` (the S-procedure).  For fixed V
the program is linear in ``(rho, lambda)`` (no bisection, no bilinear alternation): one SDP.

The multiplier ``V^k`` rather than Drake's ``RegionOfAttraction`` choice ``(x^T x)^k`` matters for
an anisotropic V: with ``x^T x`` the quadratic part of the SOS constraint caps the certified set
inside a ball whatever the shape of V.  A scalar ``lambda`` (rather than an SOS polynomial of
degree 2) keeps the program at one Gram matrix over the 28 monomials of degree <= 2 in 6
variables: about a second with Clarabel; the degree-2 multiplier (84 x 84 Gram) gave the same
rho on tutorial4pts after several minutes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, ScsSolver
from pydrake.symbolic import Monomial, Polynomial

SOLVERS = {"clarabel": ClarabelSolver, "scs": ScsSolver}


@dataclass(frozen=True)
class SosLevel:
    """The answer of :func:`largest_decreasing_level`.

    Attributes:
        rho: the level (``dV/dt < 0`` on ``{0 < V < rho}`` for the polynomial model).
        multiplier: lambda.
        solver: the solver's name; status: its SolutionResult name.
        setup_time, solve_time: seconds to build the program and to solve it.
        gram_size: side of the SOS Gram matrix.
    """

    rho: float
    multiplier: float
    solver: str
    status: str
    setup_time: float
    solve_time: float
    gram_size: int


def polynomials_from_coefficients(x, exponents: np.ndarray, coefficients: np.ndarray) -> list[Polynomial]:
    """Drake ``Polynomial`` s in the indeterminates ``x`` from a coefficient table:
    ``coefficients[i, m]`` multiplies ``x ** exponents[m]`` in component i."""
    monomials = [Monomial({x[j]: int(e) for j, e in enumerate(alpha) if e}) for alpha in exponents]
    return [Polynomial({mono: float(c) for mono, c in zip(monomials, row) if c != 0.0}) for row in coefficients]


def largest_decreasing_level(exponents: np.ndarray, coefficients: np.ndarray, P: np.ndarray,
                             solver: str = "clarabel") -> SosLevel:
    """Solve the SOS program above for ``F`` given by ``(exponents, coefficients)`` ((M, n) and
    (n, M)) and ``V = x^T P x``.

    Raises:
        ValueError: unknown solver, P not symmetric positive definite, degree below 2.
        RuntimeError: the solver found no certificate (its status is in the message).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: expected one of {sorted(SOLVERS)}, got {solver!r}")
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    if P.shape != (n, n) or not np.allclose(P, P.T, atol=1e-12 * np.abs(P).max()) or np.linalg.eigvalsh(P).min() <= 0:
        raise ValueError(f"P: the Lyapunov matrix must be symmetric positive definite, eigenvalues {np.linalg.eigvalsh(P)}")
    degree = int(np.asarray(exponents).sum(axis=1).max())
    if degree < 2:
        raise ValueError(f"the polynomial model has degree {degree}: a linear model is globally stable, no level to find")
    k = degree // 2
    start = time.perf_counter()
    prog = MathematicalProgram()
    x = prog.NewIndeterminates(n, "x")
    F = polynomials_from_coefficients(x, exponents, coefficients)
    with np.errstate(invalid="ignore"):  # object arrays: NumPy reports FP flags left by earlier C++ calls
        Px = P @ x
        V = Polynomial(x.dot(Px))
        Vdot = Polynomial()
        for i in range(n):
            Vdot += Polynomial(2.0 * Px[i]) * F[i]
    rho = prog.NewContinuousVariables(1, "rho")[0]
    lam = prog.NewContinuousVariables(1, "lambda")[0]
    prog.AddBoundingBoxConstraint(0.0, np.inf, lam)
    gram, _ = prog.AddSosConstraint((V - Polynomial(rho)) * V ** k - Polynomial(lam) * Vdot)
    prog.AddLinearCost(-rho)
    setup = time.perf_counter() - start
    backend = SOLVERS[solver]()
    if not backend.available() or not backend.enabled():
        raise RuntimeError(f"solver {solver!r} is not available in this Drake build")
    start = time.perf_counter()
    result = backend.Solve(prog)
    solve = time.perf_counter() - start
    status = result.get_solution_result().name
    value = float(result.GetSolution(rho)) if result.is_success() else float("nan")
    if not result.is_success() or not value > 0:
        raise RuntimeError(f"SOS level search: {solver} returned {status} (rho = {value}); no sublevel set of V "
                           "could be certified for the polynomial model")
    return SosLevel(rho=value, multiplier=float(result.GetSolution(lam)), solver=backend.solver_id().name(),
                    status=status, setup_time=setup, solve_time=solve, gram_size=int(gram.shape[0]))
