"""Truncated multivariate Taylor polynomials ("jets") as coefficient arrays.

A jet of ``n`` variables and degree ``d`` stores the Taylor coefficients of a function at 0 up to
total degree ``d``: the last axis of an array of shape ``(..., M)``, ``M = C(n + d, d)``, indexes
the monomials ``x^alpha`` (``|alpha| <= d``) in graded order (constant first, then the ``n``
linear monomials in variable order, then degree 2, ...).  Arithmetic drops every term above
degree ``d``, so the result of any chain of sums, products and quotients is the exact degree-``d``
Taylor polynomial of the composite function (truncated power-series arithmetic; no symbolic
expansion, no finite differences).

Used by :mod:`drake_vs.analysis.error_dynamics` to expand the IBVS closed loop, pseudo-inverse
included, in the 6-D pose error.  Everything is vectorized: leading axes are elementwise.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import sparse


class JetSpace:
    """The monomials of ``num_variables`` variables up to total degree ``degree`` and their
    product table.

    Attributes:
        exponents: (M, n) integer exponents, graded order (``exponents[0]`` is the constant).
        degrees: (M,) total degree of each monomial.
    """

    def __init__(self, num_variables: int, degree: int):
        if num_variables < 1 or degree < 1:
            raise ValueError(f"JetSpace needs num_variables >= 1 and degree >= 1, got {num_variables}, {degree}")
        self.num_variables = num_variables
        self.degree = degree
        rows = []
        for total in range(degree + 1):
            # Compositions of `total` into n parts, lexicographically largest first.
            for combo in itertools.combinations_with_replacement(range(num_variables), total):
                alpha = np.zeros(num_variables, dtype=int)
                np.add.at(alpha, list(combo), 1)
                rows.append(alpha)
        self.exponents = np.array(rows, dtype=int)
        self.degrees = self.exponents.sum(axis=1)
        self.size = len(rows)
        index = {tuple(a): k for k, a in enumerate(self.exponents)}
        left, right, target = [], [], []
        for i, a in enumerate(self.exponents):
            for j, b in enumerate(self.exponents):
                if self.degrees[i] + self.degrees[j] <= degree:
                    left.append(i)
                    right.append(j)
                    target.append(index[tuple(a + b)])
        self._left = np.array(left)
        self._right = np.array(right)
        self._sum = sparse.csr_matrix((np.ones(len(target)), (np.arange(len(target)), target)),
                                      shape=(len(target), self.size))
        self._index = index

    # ------------------------------------------------------------------ construction

    def constant(self, value) -> np.ndarray:
        """A jet (or array of jets) equal to the constant ``value`` (any shape)."""
        value = np.asarray(value, dtype=float)
        out = np.zeros(value.shape + (self.size,))
        out[..., 0] = value
        return out

    def variables(self) -> np.ndarray:
        """(n, M): the jets of ``x_0, ..., x_{n-1}``."""
        out = np.zeros((self.num_variables, self.size))
        out[np.arange(self.num_variables), 1 + np.arange(self.num_variables)] = 1.0
        return out

    def index_of(self, exponent) -> int:
        return self._index[tuple(int(e) for e in exponent)]

    # ------------------------------------------------------------------ arithmetic

    def mul(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Elementwise product of jet arrays (leading axes broadcast)."""
        products = a[..., self._left] * b[..., self._right]
        shape = products.shape[:-1]
        flat = products.reshape(-1, products.shape[-1])
        return np.asarray(self._sum.T.dot(flat.T).T).reshape(shape + (self.size,))

    def matmul(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Matrix product of jet matrices ``(m, k, M) @ (k, p, M) -> (m, p, M)``."""
        products = A[:, :, None, self._left] * B[None, :, :, self._right]  # (m, k, p, P)
        summed = products.sum(axis=1)
        m, p, P = summed.shape
        return np.asarray(self._sum.T.dot(summed.reshape(-1, P).T).T).reshape(m, p, self.size)

    def reciprocal(self, a: np.ndarray) -> np.ndarray:
        """``1 / a`` for jets with a nonzero constant term: ``(1/a0) sum_k (-(a - a0)/a0)^k``."""
        a0 = a[..., 0]
        if np.any(a0 == 0):
            raise ZeroDivisionError("reciprocal of a jet whose value at 0 is zero")
        u = -a / a0[..., None]
        u[..., 0] = 0.0
        term = self.constant(np.ones(a0.shape))
        total = term.copy()
        for _ in range(self.degree):
            term = self.mul(term, u)
            total = total + term
        return total / a0[..., None]

    def inverse(self, A: np.ndarray) -> np.ndarray:
        """Inverse of a square jet matrix ``(k, k, M)`` with an invertible value ``A0``:
        ``sum_j (-A0^-1 N)^j A0^-1``, ``N = A - A0``."""
        A0_inv = np.linalg.inv(A[..., 0])
        N = A.copy()
        N[..., 0] = 0.0
        step = -self.matmul(self.constant(A0_inv), N)
        term = self.constant(np.eye(A.shape[0]))
        total = term.copy()
        for _ in range(self.degree):
            term = self.matmul(step, term)
            total = total + term
        return self.matmul(total, self.constant(A0_inv))

    def power_series(self, coefficients, a: np.ndarray) -> np.ndarray:
        """``sum_k coefficients[k] a^k`` (scalar coefficients, k up to the jet degree)."""
        term = self.constant(np.ones(a.shape[:-1]))
        total = coefficients[0] * term
        for c in coefficients[1:self.degree + 1]:
            term = self.mul(term, a)
            total = total + c * term
        return total

    # ------------------------------------------------------------------ evaluation

    def monomials(self, x) -> np.ndarray:
        """(K, M) values of every monomial at the K points ``x`` (K, n)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        powers = x[:, :, None] ** np.arange(self.degree + 1)[None, None, :]  # (K, n, d+1)
        out = np.ones((x.shape[0], self.size))
        for i in range(self.num_variables):
            out *= powers[:, i, self.exponents[:, i]]
        return out

    def evaluate(self, a: np.ndarray, x) -> np.ndarray:
        """Values ``(K, ...)`` of the jets ``a`` (..., M) at the K points ``x`` (K, n)."""
        return np.einsum("km,...m->k...", self.monomials(x), a)

    def linear_part(self, a: np.ndarray) -> np.ndarray:
        """(..., n): the gradient at 0."""
        return a[..., 1:1 + self.num_variables]


def skew_jet(space: JetSpace, w: np.ndarray) -> np.ndarray:
    """(3, 3, M): ``[w]x`` of a 3-vector of jets ``w`` (3, M)."""
    zero = np.zeros(space.size)
    return np.array([[zero, -w[2], w[1]], [w[2], zero, -w[0]], [-w[1], w[0], zero]])


def matrix_power_series(space: JetSpace, coefficients, S: np.ndarray) -> np.ndarray:
    """``sum_k coefficients[k] S^k`` for a square jet matrix S (k, k, M) without constant term."""
    eye = space.constant(np.eye(S.shape[0]))
    term = eye
    total = coefficients[0] * eye
    for c in coefficients[1:space.degree + 1]:
        term = space.matmul(term, S)
        total = total + c * term
    return total


def exp_coefficients(degree: int) -> list[float]:
    """``1 / k!``: the exponential's series."""
    return [1.0 / math.factorial(k) for k in range(degree + 1)]


def right_jacobian_inverse_coefficients(degree: int) -> list[float]:
    """Series of the SO(3) right-Jacobian inverse in ``S = [r]x``:
    ``J_r^-1(r) = sum_k (-1)^k B_k / k! S^k = I + S/2 + S^2/12 - S^4/720 + ...`` (Bernoulli
    numbers ``B_k``, ``B_1 = -1/2``); it maps the body angular velocity to ``d(theta u)/dt``."""
    bernoulli = _bernoulli_numbers(degree)
    return [(-1) ** k * bernoulli[k] / math.factorial(k) for k in range(degree + 1)]


def _bernoulli_numbers(n: int) -> list[float]:
    """B_0..B_n with B_1 = -1/2 (the recurrence sum_{j<=m} C(m+1, j) B_j = 0)."""
    B = [1.0]
    for m in range(1, n + 1):
        B.append(-sum(math.comb(m + 1, j) * B[j] for j in range(m)) / (m + 1))
    return B
