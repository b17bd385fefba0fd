// Gauss-Newton refinement of X_CO on the reprojection error in pixels: the compiled twin of
// drake_vs/pose/refine.py (refine_pose), step for step.  Frames and units as there: R_CO (3 x 3,
// row-major), p_CO (m), the target points p_OP (k x 3, m, in O), the measured points in
// normalized coordinates (k x 2), K2 = [[fx, skew], [0, fy]] (px), residuals in pixels.
//
// The products are plain loops (NumPy's BLAS may sum them in another order), so the result
// agrees with the Python path to rounding, not bit for bit; at a converged estimate the two
// are equal to about 1e-15 (tests/test_kernels.py).
#pragma once

#include <cmath>
#include <vector>

#include "dense.hpp"  // cholesky_solve
#include "rotation.hpp"

namespace drake_vs_kernels {

struct RefineResult {
  double R[9];
  double p[3];
  double rms;
  int iterations;
  bool converged;
  int reason;  // 0 none, 1 the start puts a point behind the camera, 2 singular normal equations
  std::vector<double> jacobian;  // 2k x 6, row-major (at the result)
  std::vector<double> residual;  // 2k
};

namespace pose_refine {

// Image points of the pose and the pixel Jacobian (2k x 6); false if a point has Z <= min_depth.
inline bool reprojection(const double* R, const double* p, const double* P, int k, const double* K2,
                         double min_depth, double* xy, double* J) {
  for (int i = 0; i < k; ++i) {
    const double* q = P + 3 * i;
    const double Z = q[0] * R[6] + q[1] * R[7] + q[2] * R[8] + p[2];
    if (!(Z > min_depth)) return false;
    const double X = q[0] * R[0] + q[1] * R[1] + q[2] * R[2] + p[0];
    const double Y = q[0] * R[3] + q[1] * R[4] + q[2] * R[5] + p[1];
    const double x = X / Z, y = Y / Z;
    xy[2 * i] = x;
    xy[2 * i + 1] = y;
    const double iz = 1.0 / Z, xy_ = x * y;
    const double L0[6] = {-iz, 0.0, x * iz, xy_, -1.0 - x * x, y};
    const double L1[6] = {0.0, -iz, y * iz, 1.0 + y * y, -xy_, -x};
    double* J0 = J + 12 * i;
    double* J1 = J0 + 6;
    for (int j = 0; j < 6; ++j) {  // J = -(K2 L) per point
      J0[j] = -(K2[0] * L0[j] + K2[1] * L1[j]);
      J1[j] = -(K2[3] * L1[j]);
    }
  }
  return true;
}

// r = K2 (xy_hat - xy_measured) per point; returns r . r.
inline double residual(const double* xy_hat, const double* xy_m, int k, const double* K2, double* r) {
  double cost = 0.0;
  for (int i = 0; i < k; ++i) {
    const double dx = xy_hat[2 * i] - xy_m[2 * i], dy = xy_hat[2 * i + 1] - xy_m[2 * i + 1];
    r[2 * i] = K2[0] * dx + K2[1] * dy;
    r[2 * i + 1] = K2[3] * dy;
    cost += r[2 * i] * r[2 * i] + r[2 * i + 1] * r[2 * i + 1];
  }
  return cost;
}

// Solve (J^T J) x = J^T r by Cholesky; false when J^T J is not positive definite.
inline bool normal_equations(const double* J, const double* r, int rows, double* x) {
  double A[36] = {}, b[6] = {};
  for (int i = 0; i < rows; ++i) {
    const double* Ji = J + 6 * i;
    for (int a = 0; a < 6; ++a) {
      b[a] += Ji[a] * r[i];
      for (int c = 0; c <= a; ++c) A[6 * a + c] += Ji[a] * Ji[c];
    }
  }
  if (!cholesky_solve(A, b, 6)) return false;
  for (int a = 0; a < 6; ++a) x[a] = b[a];
  return true;
}

}  // namespace pose_refine

// refine_pose of drake_vs/pose/refine.py from (R, p) for the k points P measured at xy_m.
inline RefineResult refine_pose(const double* R0, const double* p0, const double* P, const double* xy_m, int k,
                                const double* K2, int max_iterations, double tolerance, double min_depth,
                                double relative_cost_tolerance) {
  namespace pr = pose_refine;
  RefineResult out;
  for (int i = 0; i < 9; ++i) out.R[i] = R0[i];
  for (int i = 0; i < 3; ++i) out.p[i] = p0[i];
  out.iterations = 0;
  out.converged = false;
  out.reason = 0;
  const int rows = 2 * k;
  std::vector<double> xy(rows), J(6 * rows), r(rows), xy_t(rows), J_t(6 * rows), r_t(rows);
  if (!pr::reprojection(out.R, out.p, P, k, K2, min_depth, xy.data(), J.data())) {
    out.rms = INFINITY;
    out.reason = 1;
    return out;
  }
  double cost = pr::residual(xy.data(), xy_m, k, K2, r.data());
  const double tolerance_squared = tolerance * tolerance;
  double R_new[9], p_new[3], cost_new = cost;
  while (out.iterations < max_iterations && !out.converged) {
    ++out.iterations;
    double step[6];
    if (!pr::normal_equations(J.data(), r.data(), rows, step)) {
      out.reason = 2;
      break;
    }
    for (double& s : step) s = -s;
    bool lowered = false;
    for (int halving = 0; halving < 9; ++halving) {
      double Rd[9];
      rotation_from_theta_u(step + 3, Rd);
      for (int a = 0; a < 3; ++a) {
        for (int c = 0; c < 3; ++c)
          R_new[3 * a + c] = Rd[3 * a] * out.R[c] + Rd[3 * a + 1] * out.R[3 + c] + Rd[3 * a + 2] * out.R[6 + c];
        p_new[a] = Rd[3 * a] * out.p[0] + Rd[3 * a + 1] * out.p[1] + Rd[3 * a + 2] * out.p[2] + step[a];
      }
      if (pr::reprojection(R_new, p_new, P, k, K2, min_depth, xy_t.data(), J_t.data())) {
        cost_new = pr::residual(xy_t.data(), xy_m, k, K2, r_t.data());
        if (cost_new <= cost * (1.0 + 1e-12) + 1e-300) {
          lowered = true;
          break;
        }
      }
      for (double& s : step) s *= 0.5;
    }
    if (!lowered) {
      out.converged = true;  // no step lowers the cost: a minimum to machine precision
      break;
    }
    double step2 = 0.0;
    for (double s : step) step2 += s * s;
    out.converged = step2 < tolerance_squared || cost - cost_new <= relative_cost_tolerance * cost;
    for (int i = 0; i < 9; ++i) out.R[i] = R_new[i];
    for (int i = 0; i < 3; ++i) out.p[i] = p_new[i];
    xy.swap(xy_t);
    J.swap(J_t);
    r.swap(r_t);
    cost = cost_new;
  }
  out.rms = std::sqrt(cost / k);
  out.jacobian = J;
  out.residual = r;
  return out;
}

}  // namespace drake_vs_kernels
