// EPnP's linear start of a non-coplanar target (drake_vs/pose/linear.py epnp_pose): the camera
// coordinates of four control points as a weighted sum of the null vectors of the 2k x 12
// system M, the weights from the control points' distances (three approximations, each refined by
// two Gauss-Newton steps), the best of the three by reprojection, and the pose by Procrustes.
// Model points in metres in O, image points normalized (x = X/Z, y = Y/Z in C), row-major 3 x 3.
//
// The eigenvectors come from SciPy's dsyevd (the Python path's routine) and the 3 x 3 SVD from its
// dgesdd; the small normal equations are solved here (dense.hpp's Cholesky, and Gaussian elimination where the
// Python path calls NumPy's solve), so the start agrees with the Python one to rounding where the
// null space is one-dimensional (6 or more points, or noise) and may differ by the arbitrary basis of
// a higher-dimensional one (5 exact points): it is a start, refined by Gauss-Newton after.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "lapack.hpp"

namespace drake_vs_kernels {
namespace epnp {

// The eigenvalues (ascending) and eigenvectors (column-major, columns) of a symmetric n x n matrix a
// (column-major, destroyed: replaced by the vectors), by SciPy's dsyevd; returns LAPACK's info.
inline int symmetric_eigen(int n, double* a, double* w) {
  const char jobz = 'V', uplo = 'L';
  // f2py's default workspace for dsyevd with vectors: lwork = 1 + 6n + 2n^2, liwork = 3 + 5n.
  const int lwork = 1 + 6 * n + 2 * n * n, liwork = 3 + 5 * n;
  std::vector<double> work(lwork);
  std::vector<int> iwork(liwork);
  int info = 0;
  scipy_lapack().dsyevd(&jobz, &uplo, &n, a, &n, w, work.data(), &lwork, iwork.data(), &liwork, &info, 1, 1);
  return info;
}

// Least squares min |A x - b| (A rows x n, row-major) by the normal equations.
inline bool least_squares(const double* A, const double* b, int rows, int n, double* x) {
  double N[25] = {0}, r[5] = {0};
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      double s = 0.0;
      for (int k = 0; k < rows; ++k) s += A[k * n + i] * A[k * n + j];
      N[i * n + j] = s;
    }
    double s = 0.0;
    for (int k = 0; k < rows; ++k) s += A[k * n + i] * b[k];
    r[i] = s;
  }
  if (!cholesky_solve(N, r, n)) return false;
  std::copy(r, r + n, x);
  return true;
}

// Solves the 4 x 4 system A x = b (row-major A, destroyed) by Gaussian elimination with partial pivoting.
inline void solve4(double* A, double* b) {
  for (int c = 0; c < 4; ++c) {
    int p = c;
    for (int r = c + 1; r < 4; ++r)
      if (std::abs(A[r * 4 + c]) > std::abs(A[p * 4 + c])) p = r;
    if (p != c) {
      for (int k = 0; k < 4; ++k) std::swap(A[c * 4 + k], A[p * 4 + k]);
      std::swap(b[c], b[p]);
    }
    for (int r = c + 1; r < 4; ++r) {
      const double f = A[r * 4 + c] / A[c * 4 + c];
      for (int k = c; k < 4; ++k) A[r * 4 + k] -= f * A[c * 4 + k];
      b[r] -= f * b[c];
    }
  }
  for (int r = 3; r >= 0; --r) {
    double s = b[r];
    for (int k = r + 1; k < 4; ++k) s -= A[r * 4 + k] * b[k];
    b[r] = s / A[r * 4 + r];
  }
}

// The 6 pairs of control points, and the 10 products beta_i beta_j (EPnP's order).
constexpr int kPairA[6] = {0, 0, 0, 1, 1, 2}, kPairB[6] = {1, 2, 3, 2, 3, 3};
constexpr int kProductI[10] = {0, 0, 1, 0, 1, 2, 0, 1, 2, 3}, kProductJ[10] = {0, 1, 1, 2, 2, 2, 3, 3, 3, 3};

enum Status { kOk = 0, kEigenFailed = 1, kRankDeficient = 2, kNoneInFront = 3 };

// (R_CO, p_CO) of k >= 4 points (P (k, 3) in O, alphas (k, 4), rho (6) the squared control-point
// distances) from normalized image points xy (k, 2).
inline Status epnp_pose(const double* P, const double* alphas, const double* rho, int k, const double* xy,
                        double* R, double* p) {
  // M (2k x 12) and M^T M (12 x 12, column-major for LAPACK; symmetric).
  std::vector<double> M(static_cast<std::size_t>(24) * k, 0.0);
  for (int i = 0; i < k; ++i)
    for (int c = 0; c < 4; ++c) {
      const double a = alphas[4 * i + c];
      M[(2 * i) * 12 + 3 * c] = a;
      M[(2 * i) * 12 + 3 * c + 2] = -a * xy[2 * i];
      M[(2 * i + 1) * 12 + 3 * c + 1] = a;
      M[(2 * i + 1) * 12 + 3 * c + 2] = -a * xy[2 * i + 1];
    }
  double MtM[144], eigenvalues[12];
  for (int r = 0; r < 12; ++r)
    for (int c = 0; c < 12; ++c) {
      double s = 0.0;
      for (int q = 0; q < 2 * k; ++q) s += M[q * 12 + r] * M[q * 12 + c];
      MtM[c * 12 + r] = s;
    }
  if (symmetric_eigen(12, MtM, eigenvalues) != 0) return kEigenFailed;
  // V[n][c][d]: the n-th null vector (column n of MtM), as 4 control points.
  const double* V = MtM;
  double L[60];  // 6 x 10
  for (int pair = 0; pair < 6; ++pair) {
    double dv[4][3];
    for (int n = 0; n < 4; ++n)
      for (int d = 0; d < 3; ++d) dv[n][d] = V[n * 12 + 3 * kPairA[pair] + d] - V[n * 12 + 3 * kPairB[pair] + d];
    for (int m = 0; m < 10; ++m) {
      const int i = kProductI[m], j = kProductJ[m];
      const double dot = dv[i][0] * dv[j][0] + dv[i][1] * dv[j][1] + dv[i][2] * dv[j][2];
      L[pair * 10 + m] = dot * (i == j ? 1.0 : 2.0);
    }
  }
  // The three approximations (N = 4, 2 and 3 of EPnP) from sub-systems of L.
  double betas[3][4];
  auto columns = [&](const int* which, int n, double* A) {
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < n; ++c) A[r * n + c] = L[r * 10 + which[c]];
  };
  {
    const int which[4] = {0, 1, 3, 6};
    double A[24], b4[4];
    columns(which, 4, A);
    if (!least_squares(A, rho, 6, 4, b4)) return kRankDeficient;
    const double b0 = std::sqrt(std::abs(b4[0]));
    const double sign = b4[0] >= 0 ? 1.0 : -1.0;
    if (b0 > 0) {
      betas[0][0] = b0;
      for (int c = 1; c < 4; ++c) betas[0][c] = sign * b4[c] / b0;
    } else {
      for (int c = 0; c < 4; ++c) betas[0][c] = 0.0;
    }
  }
  for (int variant = 0; variant < 2; ++variant) {
    const int which[5] = {0, 1, 2, 3, 4};
    const int n = variant == 0 ? 3 : 5;
    double A[30], b[5];
    columns(which, n, A);
    if (!least_squares(A, rho, 6, n, b)) return kRankDeficient;
    const double sign = b[0] >= 0 ? 1.0 : -1.0;
    double beta0 = std::sqrt(std::abs(b[0]));
    const double beta1 = sign * b[2] > 0 ? std::sqrt(std::abs(b[2])) : 0.0;
    if (b[1] < 0) beta0 = -beta0;
    const double beta2 = n == 5 && beta0 != 0 ? b[3] / beta0 : 0.0;
    double* out = betas[1 + variant];
    out[0] = beta0; out[1] = beta1; out[2] = beta2; out[3] = 0.0;
  }
  // Two Gauss-Newton steps on L products(beta) = rho for each, regularized by 1e-12 I.
  for (auto& beta : betas)
    for (int iteration = 0; iteration < 2; ++iteration) {
      double residual[6], J[24];
      for (int r = 0; r < 6; ++r) {
        double s = 0.0;
        for (int m = 0; m < 10; ++m) s += beta[kProductI[m]] * beta[kProductJ[m]] * L[r * 10 + m];
        residual[r] = s - rho[r];
        for (int c = 0; c < 4; ++c) {
          double d = 0.0;
          for (int m = 0; m < 10; ++m) {
            const double dm = (kProductI[m] == c ? beta[kProductJ[m]] : 0.0) + (kProductJ[m] == c ? beta[kProductI[m]] : 0.0);
            d += L[r * 10 + m] * dm;
          }
          J[r * 4 + c] = d;
        }
      }
      double N[16], g[4];
      for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
          double s = 0.0;
          for (int r = 0; r < 6; ++r) s += J[r * 4 + i] * J[r * 4 + j];
          N[i * 4 + j] = s + (i == j ? 1e-12 : 0.0);
        }
        double s = 0.0;
        for (int r = 0; r < 6; ++r) s += J[r * 4 + i] * residual[r];
        g[i] = s;
      }
      solve4(N, g);
      for (int c = 0; c < 4; ++c) beta[c] -= g[c];
    }
  // Each candidate's control points and the points in C; the best in front by reprojection.
  const double inf = std::numeric_limits<double>::infinity();
  int best = -1;
  double best_error = inf;
  std::vector<double> points_C(3 * k), chosen(3 * k);
  for (int candidate = 0; candidate < 3; ++candidate) {
    double control[12];
    for (int e = 0; e < 12; ++e) {
      double s = 0.0;
      for (int n = 0; n < 4; ++n) s += betas[candidate][n] * V[n * 12 + e];
      control[e] = s;
    }
    double z_sum = 0.0;
    for (int i = 0; i < k; ++i)
      for (int d = 0; d < 3; ++d) {
        double s = 0.0;
        for (int c = 0; c < 4; ++c) s += alphas[4 * i + c] * control[3 * c + d];
        points_C[3 * i + d] = s;
      }
    for (int i = 0; i < k; ++i) z_sum += points_C[3 * i + 2];
    if (z_sum < 0)
      for (double& v : points_C) v = -v;
    bool front = true;
    double error = 0.0;
    for (int i = 0; i < k; ++i) {
      front = front && points_C[3 * i + 2] > 0;
      const double ex = points_C[3 * i] / points_C[3 * i + 2] - xy[2 * i];
      const double ey = points_C[3 * i + 1] / points_C[3 * i + 2] - xy[2 * i + 1];
      error += ex * ex + ey * ey;
    }
    if (front && error < best_error) {
      best_error = error;
      best = candidate;
      chosen = points_C;
    }
  }
  if (best < 0) return kNoneInFront;
  // Procrustes: R minimizing sum |R P_i + p - chosen_i|^2.
  double cO[3] = {0, 0, 0}, cC[3] = {0, 0, 0};
  for (int i = 0; i < k; ++i)
    for (int d = 0; d < 3; ++d) {
      cO[d] += P[3 * i + d];
      cC[d] += chosen[3 * i + d];
    }
  for (int d = 0; d < 3; ++d) { cO[d] /= k; cC[d] /= k; }
  double H[9] = {0};  // column-major (points_C - cC)^T (points_O - cO)
  for (int i = 0; i < k; ++i)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) H[c * 3 + r] += (chosen[3 * i + r] - cC[r]) * (P[3 * i + c] - cO[c]);
  double sigma[3], U[9], Vt[9];
  if (scipy_dgesdd('A', 3, 3, H, sigma, U, Vt) != 0) return kEigenFailed;
  // column-major U, Vt: R = U Vt (det -1: U diag(1, 1, -1) Vt)
  double Rc[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double s = 0.0;
      for (int m = 0; m < 3; ++m) s += U[m * 3 + r] * Vt[c * 3 + m];
      Rc[r * 3 + c] = s;
    }
  const double det = Rc[0] * (Rc[4] * Rc[8] - Rc[5] * Rc[7]) - Rc[1] * (Rc[3] * Rc[8] - Rc[5] * Rc[6]) +
                     Rc[2] * (Rc[3] * Rc[7] - Rc[4] * Rc[6]);
  if (det < 0)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        double s = 0.0;
        for (int m = 0; m < 3; ++m) s += U[m * 3 + r] * (m == 2 ? -1.0 : 1.0) * Vt[c * 3 + m];
        Rc[r * 3 + c] = s;
      }
  std::copy(Rc, Rc + 9, R);
  for (int r = 0; r < 3; ++r) p[r] = cC[r] - (R[3 * r] * cO[0] + R[3 * r + 1] * cO[1] + R[3 * r + 2] * cO[2]);
  return kOk;
}

}  // namespace epnp
}  // namespace drake_vs_kernels
