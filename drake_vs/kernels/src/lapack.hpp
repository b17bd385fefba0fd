// The pseudo-inverse through the very LAPACK and BLAS routines the Python path calls.
//
// drake_vs.control_law.pseudo_inverse_apply factorizes L with SciPy's f2py wrapper of LAPACK's
// dgesdd and applies it with NumPy's dot products.  Here the same dgesdd (its function pointer,
// taken from the f2py object's `_cpointer` capsule at import: see drake_vs/kernels/__init__.py)
// runs on the same column-major copy with the same workspace size, and the two products are
// SciPy's BLAS dgemv, which computes NumPy's `np.dot(e, U)` and `np.dot(y, Vt)` bit for bit on
// these shapes (tests/test_kernels.py checks both paths on random matrices).  So the compiled
// law's twist is the Python law's, and the shipped trajectories do not move.  Without the
// capsules (another SciPy layout), the one-sided Jacobi SVD of dense.hpp is used: equal to
// about 1e-15 relative, not bit for bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "dense.hpp"

namespace drake_vs_kernels {

// Fortran LAPACK/BLAS signatures (32-bit integers, as SciPy's wrappers are built), with the
// hidden length of each character argument that gfortran appends.
using DgesddFunction = void (*)(const char* jobz, const int* m, const int* n, double* a, const int* lda, double* s,
                                double* u, const int* ldu, double* vt, const int* ldvt, double* work,
                                const int* lwork, int* iwork, int* info, std::size_t jobz_length);
using DgemvFunction = void (*)(const char* trans, const int* m, const int* n, const double* alpha, const double* a,
                               const int* lda, const double* x, const int* incx, const double* beta, double* y,
                               const int* incy, std::size_t trans_length);

using DdotFunction = double (*)(const int* n, const double* x, const int* incx, const double* y, const int* incy);
using DgeevFunction = void (*)(const char* jobvl, const char* jobvr, const int* n, double* a, const int* lda,
                               double* wr, double* wi, double* vl, const int* ldvl, double* vr, const int* ldvr,
                               double* work, const int* lwork, int* info, std::size_t jobvl_length,
                               std::size_t jobvr_length);

using DsyevdFunction = void (*)(const char* jobz, const char* uplo, const int* n, double* a, const int* lda,
                                double* w, double* work, const int* lwork, int* iwork, const int* liwork, int* info,
                                std::size_t jobz_length, std::size_t uplo_length);

struct ScipyLapack {
  DgesddFunction dgesdd = nullptr;
  DgemvFunction dgemv = nullptr;
  DdotFunction ddot = nullptr;
  DgeevFunction dgeev = nullptr;
  DsyevdFunction dsyevd = nullptr;
  bool ready() const {
    return dgesdd != nullptr && dgemv != nullptr && ddot != nullptr && dgeev != nullptr && dsyevd != nullptr;
  }
};


inline ScipyLapack& scipy_lapack() {
  static ScipyLapack routines;
  return routines;
}

// The eigenvalues (wr + i wi) of a column-major n x n matrix a (destroyed), through SciPy's dgeev
// without vectors; returns LAPACK's info.
inline int scipy_eigenvalues(int n, double* a, double* wr, double* wi) {
  const char no = 'N';
  const int one = 1, lwork = std::max(4 * n, 1);
  std::vector<double> work(lwork);
  double unused = 0.0;
  int info = 0;
  scipy_lapack().dgeev(&no, &no, &n, a, &n, wr, wi, &unused, &one, &unused, &one, work.data(), &lwork, &info, 1, 1);
  return info;
}

// SVD failure reported by LAPACK (info != 0), as the Python path's LinAlgError.
struct SvdNotConvergedError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// y = A^T x for a column-major rows x cols A (leading dimension rows), through SciPy's dgemv.
inline void transposed_product(const double* A, int rows, int cols, const double* x, double* y) {
  const char trans = 'T';
  const double one = 1.0, zero = 0.0;
  const int inc = 1;
  scipy_lapack().dgemv(&trans, &rows, &cols, &one, A, &rows, x, &inc, &zero, y, &inc, 1);
}

// y = A x (NumPy's `A @ x`) and y = x^T A (`x @ A`) for a row-major rows x cols A: NumPy hands
// both to cblas_dgemv in row-major order, which is Fortran's dgemv on A's memory as the
// column-major A^T ('T' for A x, 'N' for x^T A); SciPy's dgemv gives NumPy's bits on these.
// Without SciPy's BLAS, plain loops (within a few ulps).
inline void row_major_times(const double* A, int rows, int cols, const double* x, double* y) {
  if (scipy_lapack().ready()) {
    const char trans = 'T';
    const double one = 1.0, zero = 0.0;
    const int inc = 1;
    scipy_lapack().dgemv(&trans, &cols, &rows, &one, A, &cols, x, &inc, &zero, y, &inc, 1);
    return;
  }
  for (int i = 0; i < rows; ++i) {
    double sum = 0.0;
    for (int j = 0; j < cols; ++j) sum += A[i * cols + j] * x[j];
    y[i] = sum;
  }
}

inline void times_row_major(const double* x, const double* A, int rows, int cols, double* y) {
  if (scipy_lapack().ready()) {
    const char trans = 'N';
    const double one = 1.0, zero = 0.0;
    const int inc = 1;
    scipy_lapack().dgemv(&trans, &cols, &rows, &one, A, &cols, x, &inc, &zero, y, &inc, 1);
    return;
  }
  for (int j = 0; j < cols; ++j) {
    double sum = 0.0;
    for (int i = 0; i < rows; ++i) sum += x[i] * A[i * cols + j];
    y[j] = sum;
  }
}

// x . y of two contiguous arrays of n through SciPy's ddot (NumPy's `x @ y` on 1-D arrays, bit for
// bit: a strided operand would not be, so the Python path makes its columns contiguous first).
inline double blas_dot(const double* x, const double* y, int n) {
  const int inc = 1;
  return scipy_lapack().ddot(&n, x, &inc, y, &inc);
}

// SciPy's dgesdd as its f2py wrapper calls it (the workspace size can select LAPACK's code path,
// so it is f2py's default): a column-major m x n matrix a (destroyed), jobz 'S' (thin: U m x k,
// Vt k x n) or 'A' (full: U m x m, Vt n x n), sigma the k = min(m, n) singular values.  Returns
// LAPACK's info (0: success).
inline int scipy_dgesdd(char jobz, int m, int n, double* a, double* sigma, double* U, double* Vt) {
  const int k = std::min(m, n);
  const int lwork = std::max(4 * k * k + std::max(m, n) + 9 * k, 1);
  const int ldvt = jobz == 'A' ? n : k;
  std::vector<double> work(lwork);
  std::vector<int> iwork(8 * static_cast<std::size_t>(k));
  int info = 0;
  scipy_lapack().dgesdd(&jobz, &m, &n, a, &m, sigma, U, &m, Vt, &ldvt, work.data(), &lwork, iwork.data(), &info, 1);
  return info;
}

// x = A^+ e (plain: numpy.linalg.pinv's cutoff; damped: sigma / (sigma^2 + damping^2)) for a
// row-major m x n A, with the arithmetic of drake_vs.control_law.pseudo_inverse_apply step by step.
inline PseudoInverseResult pseudo_inverse_apply_lapack(const double* A, int m, int n, const double* e,
                                                       PseudoInverseKind kind, double damping, double* x) {
  const int k = std::min(m, n);
  std::vector<double> buffer(static_cast<std::size_t>(m) * n + k + static_cast<std::size_t>(m) * k +
                             static_cast<std::size_t>(k) * n + 2 * k);
  double* a = buffer.data();  // column-major copy, destroyed by dgesdd
  double* sigma = a + m * n;
  double* U = sigma + k;
  double* Vt = U + m * k;
  double* t = Vt + k * n;     // e . U
  double* y = t + k;          // t weighted per singular value
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) a[j * m + i] = A[i * n + j];
  const int info = scipy_dgesdd('S', m, n, a, sigma, U, Vt);
  if (info != 0) throw SvdNotConvergedError("dgesdd info " + std::to_string(info));
  const double largest = sigma[0], smallest = sigma[k - 1];
  const double condition = smallest > 0.0 ? largest / smallest : kInf;
  transposed_product(U, m, k, e, t);
  if (kind == PseudoInverseKind::kDamped) {
    for (int j = 0; j < k; ++j) y[j] = t[j] * (sigma[j] / (sigma[j] * sigma[j] + damping * damping));
  } else {
    const double cutoff = std::max(m, n) * kEps * largest;
    if (smallest > cutoff) {
      for (int j = 0; j < k; ++j) y[j] = t[j] / sigma[j];
    } else {
      for (int j = 0; j < k; ++j) y[j] = t[j] * (sigma[j] > cutoff ? 1.0 / sigma[j] : 0.0);
    }
  }
  transposed_product(Vt, k, n, y, x);
  return {condition, largest, smallest};
}

// A^+ e through SciPy's LAPACK when registered, else the Jacobi SVD of dense.hpp.
inline PseudoInverseResult pseudo_inverse_apply(const double* A, int m, int n, const double* e,
                                                PseudoInverseKind kind, double damping, double* x) {
  for (int i = 0; i < m * n; ++i) {
    if (!std::isfinite(A[i])) throw NonFiniteMatrixError("the matrix has a NaN or infinite entry");
  }
  if (scipy_lapack().ready() && m > 0 && n > 0) return pseudo_inverse_apply_lapack(A, m, n, e, kind, damping, x);
  return pseudo_inverse_apply_jacobi(A, m, n, e, kind, damping, x);
}

}  // namespace drake_vs_kernels
