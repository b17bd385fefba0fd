// Small dense linear algebra: the SVD-based pseudo-inverse of an m x n matrix with a few
// columns (the 2N x 6 interaction matrix), by one-sided (Hestenes) Jacobi.
//
// One-sided Jacobi rotates pairs of columns of X until all are mutually orthogonal:
// X V = W, V orthogonal, the columns w_j of W orthogonal with norms sigma_j (the singular
// values).  It is accurate to machine precision in the singular values and vectors (Demmel and
// Veselic 1992).  A tall A is first reduced by a column-pivoted Householder QR, A P = Q R, and
// the Jacobi runs on X = R^T (n x n): the preconditioning of LAPACK's dgejsv (Drmac and Veselic
// 2008), which cuts the sweeps from about 6 to 3 and the work per rotation to n entries.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace drake_vs_kernels {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Raised for a matrix with a NaN or an infinite entry (the Python path's LAPACK call fails on
// NaN and does not return on inf).
struct NonFiniteMatrixError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class PseudoInverseKind { kPlain = 0, kDamped = 1 };

struct PseudoInverseResult {
  double condition;  // sigma_max / sigma_min over the min(m, n) singular values, inf if rank-deficient
  double sigma_max;
  double sigma_min;
};

// Dot product of two length-r arrays with two partial sums (shorter dependency chains).
inline double dot(const double* a, const double* b, int r) {
  double s0 = 0.0, s1 = 0.0;
  int k = 0;
  for (; k + 1 < r; k += 2) {
    s0 += a[k] * b[k];
    s1 += a[k + 1] * b[k + 1];
  }
  if (k < r) s0 += a[k] * b[k];
  return s0 + s1;
}

// Solves the symmetric positive definite n x n system A x = b by Cholesky, x into b: A row-major,
// only its lower triangle read, destroyed (replaced by the factor).  False if A is not positive
// definite (LAPACK dposv's info > 0).  The pose refinement's normal equations and EPnP's use it.
inline bool cholesky_solve(double* A, double* b, int n) {
  for (int j = 0; j < n; ++j) {
    double d = A[j * n + j];
    for (int k = 0; k < j; ++k) d -= A[j * n + k] * A[j * n + k];
    if (!(d > 0)) return false;
    d = std::sqrt(d);
    A[j * n + j] = d;
    for (int i = j + 1; i < n; ++i) {
      double s = A[i * n + j];
      for (int k = 0; k < j; ++k) s -= A[i * n + k] * A[j * n + k];
      A[i * n + j] = s / d;
    }
  }
  for (int i = 0; i < n; ++i) {
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= A[i * n + k] * b[k];
    b[i] = s / A[i * n + i];
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = b[i];
    for (int k = i + 1; k < n; ++k) s -= A[k * n + i] * b[k];
    b[i] = s / A[i * n + i];
  }
  return true;
}

// Sweeps the last one_sided_jacobi took (diagnostics for the tests and benchmarks).
inline int& last_sweep_count() {
  static thread_local int count = 0;
  return count;
}

// Orthogonalize the c columns (length r, column j at W + j * r) of W in place, accumulating the
// rotations in the c x c matrix V (column j at V + j * c, initialized here to identity).
// Stores the column norms in sigma.
// R > 0: the column length is the compile-time constant R (the 6 of a twist: unrolled loops).
template <int R = 0>
inline void one_sided_jacobi_impl(double* W, int r_runtime, int c, double* V, double* sigma) {
  const int r = R > 0 ? R : r_runtime;
  for (int i = 0; i < c * c; ++i) V[i] = 0.0;
  for (int j = 0; j < c; ++j) V[j * c + j] = 1.0;
  // Converged when every pair's cosine is below sqrt(r) eps (LAPACK dgesvj's tolerance): the
  // rounding of the dot products themselves is about that, so a smaller one may never be met.
  const double tolerance2 = static_cast<double>(r) * kEps * kEps;
  const int max_sweeps = 60;
  int sweep = 0;
  for (; sweep < max_sweeps; ++sweep) {
    // Squared column norms, recomputed each sweep and updated by each rotation in between
    // (Rutishauser: |w_i'|^2 = |w_i|^2 - t gamma, |w_j'|^2 = |w_j|^2 + t gamma).
    for (int j = 0; j < c; ++j) sigma[j] = dot(W + j * r, W + j * r, r);
    bool rotated = false;
    double largest_cos2 = 0.0;  // of the pairs rotated in this sweep
    for (int i = 0; i < c - 1; ++i) {
      for (int j = i + 1; j < c; ++j) {
        double* wi = W + i * r;
        double* wj = W + j * r;
        const double alpha = sigma[i], beta = sigma[j];
        const double gamma = dot(wi, wj, r);
        if (!(gamma * gamma > tolerance2 * (alpha * beta))) continue;
        rotated = true;
        largest_cos2 = std::max(largest_cos2, gamma * gamma / (alpha * beta));
        const double zeta = (beta - alpha) / (2.0 * gamma);
        const double t = std::copysign(1.0, zeta) / (std::fabs(zeta) + std::sqrt(1.0 + zeta * zeta));
        const double cs = 1.0 / std::sqrt(1.0 + t * t);
        const double sn = cs * t;
        for (int k = 0; k < r; ++k) {
          const double a = wi[k], b = wj[k];
          wi[k] = cs * a - sn * b;
          wj[k] = sn * a + cs * b;
        }
        double* vi = V + i * c;
        double* vj = V + j * c;
        for (int k = 0; k < c; ++k) {
          const double a = vi[k], b = vj[k];
          vi[k] = cs * a - sn * b;
          vj[k] = sn * a + cs * b;
        }
        sigma[i] = alpha - t * gamma;
        sigma[j] = beta + t * gamma;
      }
    }
    // Quadratic convergence: once every rotated pair had |cos| < 1e-8, the cosines left are
    // about their squares (< 1e-16), at the tolerance: the confirming sweep is skipped.
    if (!rotated || largest_cos2 < 1e-16) break;
  }
  last_sweep_count() = sweep + 1;
  for (int j = 0; j < c; ++j) sigma[j] = std::sqrt(dot(W + j * r, W + j * r, r));
}

inline void one_sided_jacobi(double* W, int r, int c, double* V, double* sigma) {
  if (r == 6 && c == 6) one_sided_jacobi_impl<6>(W, r, c, V, sigma);
  else one_sided_jacobi_impl<0>(W, r, c, V, sigma);
}

// In place: Householder QR with column pivoting of the column-major m x n matrix A (m >= n):
// A P = Q R, R in the upper triangle, perm[j] the original column of column j.  Applies Q^T to
// the m-vector e, so its first n entries become Q_1^T e.
inline void householder_qr_pivoted(double* A, int m, int n, int* perm, double* e) {
  for (int j = 0; j < n; ++j) perm[j] = j;
  for (int k = 0; k < n; ++k) {
    int pivot = k;
    double best = -1.0;
    for (int j = k; j < n; ++j) {
      const double norm2 = dot(A + j * m + k, A + j * m + k, m - k);
      if (norm2 > best) { best = norm2; pivot = j; }
    }
    if (pivot != k) {
      for (int i = 0; i < m; ++i) std::swap(A[k * m + i], A[pivot * m + i]);
      std::swap(perm[k], perm[pivot]);
    }
    double* x = A + k * m + k;  // the column below (and at) the diagonal, length m - k
    const int len = m - k;
    const double tail2 = len > 1 ? dot(x + 1, x + 1, len - 1) : 0.0;
    if (tail2 == 0.0) continue;  // already triangular in this column: H = I
    const double alpha = x[0];
    const double beta = -std::copysign(std::sqrt(alpha * alpha + tail2), alpha);
    const double tau = (beta - alpha) / beta;
    const double scale = 1.0 / (alpha - beta);
    for (int i = 1; i < len; ++i) x[i] *= scale;  // v = (1, x[1:]), H = I - tau v v^T
    x[0] = beta;
    auto reflect = [&](double* y) {
      double s = y[0];
      for (int i = 1; i < len; ++i) s += x[i] * y[i];
      s *= tau;
      y[0] -= s;
      for (int i = 1; i < len; ++i) y[i] -= s * x[i];
    };
    for (int j = k + 1; j < n; ++j) reflect(A + j * m + k);
    reflect(e + k);
  }
}

// x = A^+ e for the m x n row-major matrix A and the m-vector e (x has n entries), with the
// rule of drake_vs.control_law.pseudo_inverse_apply (the fallback of lapack.hpp's
// pseudo_inverse_apply when SciPy's LAPACK is not registered): plain drops singular values at or below
// max(m, n) eps sigma_max (numpy.linalg.pinv's cutoff); damped weights each singular
// direction by sigma / (sigma^2 + damping^2) and drops none.
//
// Tall (m >= n): A P = Q_1 R, R^T V = W, so A = (Q_1 V) Sigma (P W Sigma^-1)^T and
//   A^+ e = P sum_j w_j (v_j . Q_1^T e) / sigma_j^2.
// Wide (m < n): A^T V = W directly (c = m columns), A = V Sigma (W Sigma^-1)^T and
//   A^+ e = sum_j w_j (v_j . e) / sigma_j^2.
inline PseudoInverseResult pseudo_inverse_apply_jacobi(const double* A, int m, int n, const double* e,
                                                       PseudoInverseKind kind, double damping, double* x) {
  for (int i = 0; i < m * n; ++i) {
    if (!std::isfinite(A[i])) throw NonFiniteMatrixError("the matrix has a NaN or infinite entry");
  }
  const bool tall = m >= n;
  const int c = tall ? n : m;   // singular values
  const int r = n;              // length of the Jacobi columns
  std::vector<double> buffer(static_cast<size_t>(m) * n + static_cast<size_t>(r) * c +
                             static_cast<size_t>(c) * c + c + m);
  double* QR = buffer.data();
  double* W = QR + m * n;
  double* V = W + r * c;
  double* sigma = V + c * c;
  double* y = sigma + c;  // Q^T e (tall) or e (wide)
  std::vector<int> perm(n);
  for (int i = 0; i < m; ++i) y[i] = e[i];
  if (tall) {
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < n; ++j) QR[j * m + i] = A[i * n + j];
    householder_qr_pivoted(QR, m, n, perm.data(), y);
    for (int j = 0; j < n; ++j)       // W column j = row j of R
      for (int i = 0; i < n; ++i) W[j * n + i] = i >= j ? QR[i * m + j] : 0.0;
  } else {
    for (int i = 0; i < m; ++i)       // W column i = row i of A
      for (int j = 0; j < n; ++j) W[i * n + j] = A[i * n + j];
    for (int j = 0; j < n; ++j) perm[j] = j;
  }
  one_sided_jacobi(W, r, c, V, sigma);
  const double largest = c ? *std::max_element(sigma, sigma + c) : 0.0;
  const double smallest = c ? *std::min_element(sigma, sigma + c) : 0.0;
  const double cutoff = std::max(m, n) * kEps * largest;
  double z[64];
  std::vector<double> z_heap(n > 64 ? n : 0);
  double* zp = n > 64 ? z_heap.data() : z;
  for (int k = 0; k < n; ++k) zp[k] = 0.0;
  for (int j = 0; j < c; ++j) {
    const double s = sigma[j];
    double weight;
    if (kind == PseudoInverseKind::kDamped) {
      if (!(s > 0.0)) continue;  // a zero direction contributes nothing (and 0/0 when damping = 0)
      weight = 1.0 / (s * s + damping * damping);
    } else {
      if (!(s > cutoff)) continue;
      weight = 1.0 / (s * s);
    }
    const double proj = dot(V + j * c, y, c) * weight;
    for (int k = 0; k < r; ++k) zp[k] += proj * W[j * r + k];
  }
  for (int k = 0; k < n; ++k) x[perm[k]] = zp[k];
  const double condition = smallest > 0.0 ? largest / smallest : kInf;
  return {condition, largest, smallest};
}

}  // namespace drake_vs_kernels
