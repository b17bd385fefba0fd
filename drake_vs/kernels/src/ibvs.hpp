// The point-feature IBVS law v = -lambda L_hat^+ (s - s*) of drake_vs.control_law, on
// normalized image coordinates interleaved (x0, y0, x1, y1, ...), depths in metres, and the
// camera twist [v; w] (m/s, rad/s) in the camera frame C.
#pragma once

#include <cmath>
#include <vector>

#include "lapack.hpp"

namespace drake_vs_kernels {

enum class DepthMode { kCurrent = 0, kDesired = 1, kMean = 2, kConstant = 3 };

constexpr int kMinFeatures = 3;

// Rows 2i, 2i+1 (6 entries each, row-major) of the interaction matrix of the point
// (x, y) = (s[2i], s[2i+1]) at depth Z[i], written to L with the given weight (1 or 1/2):
//   [-1/Z, 0, x/Z, xy, -(1 + x^2), y;  0, -1/Z, y/Z, 1 + y^2, -xy, -x]
// x/Z is computed as x * (1/Z), as drake_vs.interaction does.
inline void add_point_rows(double x, double y, double Z, double weight, double* row) {
  const double iz = 1.0 / Z;
  const double xy = x * y;
  const double r[12] = {-iz, 0.0, x * iz, xy, -1.0 - x * x, y, 0.0, -iz, y * iz, 1.0 + y * y, -xy, -x};
  for (int k = 0; k < 12; ++k) row[k] += weight * r[k];
}

struct IbvsLawParameters {
  double gain;
  DepthMode depth_mode;
  PseudoInverseKind pseudo_inverse;
  double damping;
  double max_linear_speed;   // <= 0: no bound
  double max_angular_speed;  // <= 0: no bound
  double constant_depth;
  // The one-sided Jacobi SVD even when SciPy's LAPACK is registered: about twice as fast on
  // these 2N x 6 matrices, equal to about 1e-15 relative instead of bit for bit.
  bool jacobi_svd = false;
};

// Scale the whole twist by one factor so that |v| <= max_linear and |w| <= max_angular
// (a bound <= 0 means none), as drake_vs.control_law.saturate_twist.
inline void saturate_twist(double* twist, double max_linear, double max_angular) {
  double factor = 1.0;
  if (max_linear > 0.0) {
    const double n = std::sqrt(twist[0] * twist[0] + twist[1] * twist[1] + twist[2] * twist[2]);
    if (n > max_linear) factor = std::min(factor, max_linear / n);
  }
  if (max_angular > 0.0) {
    const double n = std::sqrt(twist[3] * twist[3] + twist[4] * twist[4] + twist[5] * twist[5]);
    if (n > max_angular) factor = std::min(factor, max_angular / n);
  }
  if (factor < 1.0)
    for (int k = 0; k < 6; ++k) twist[k] *= factor;
}

// The interaction matrix L_hat (2 count x 6, row-major) the law inverts, over the points
// listed in `points` (indices into s, Z, s_star, Z_star).
inline void estimated_interaction_matrix(const double* s, const double* Z, const double* s_star,
                                         const double* Z_star, const std::vector<int>& points,
                                         const IbvsLawParameters& p, double* L) {
  const int count = static_cast<int>(points.size());
  for (int k = 0; k < 12 * count; ++k) L[k] = 0.0;
  for (int r = 0; r < count; ++r) {
    const int i = points[r];
    double* row = L + 12 * r;
    switch (p.depth_mode) {
      case DepthMode::kCurrent: add_point_rows(s[2 * i], s[2 * i + 1], Z[i], 1.0, row); break;
      case DepthMode::kConstant: add_point_rows(s[2 * i], s[2 * i + 1], p.constant_depth, 1.0, row); break;
      case DepthMode::kDesired: add_point_rows(s_star[2 * i], s_star[2 * i + 1], Z_star[i], 1.0, row); break;
      case DepthMode::kMean: {
        // 0.5 * (L(s, Z) + L(s*, Z*)), summed first then halved as the Python path does.
        add_point_rows(s[2 * i], s[2 * i + 1], Z[i], 1.0, row);
        add_point_rows(s_star[2 * i], s_star[2 * i + 1], Z_star[i], 1.0, row);
        for (int k = 0; k < 12; ++k) row[k] *= 0.5;
        break;
      }
    }
  }
}

// The features the law uses: all, or (with feature_valid) those with feature_valid > 0.5 and a
// finite depth, as IbvsController._valid_mask.
inline std::vector<int> usable_points(int n, const double* Z, const double* feature_valid) {
  std::vector<int> points;
  points.reserve(n);
  for (int i = 0; i < n; ++i) {
    if (feature_valid == nullptr || (feature_valid[i] > 0.5 && std::isfinite(Z[i]))) points.push_back(i);
  }
  return points;
}

// (twist, condition) of the law on N points; fewer than 3 usable points give a zero twist and an
// infinite condition number (IbvsController.law_on).
inline double ibvs_law(int n, const double* s, const double* Z, const double* s_star,
                       const double* Z_star, const double* feature_valid,
                       const IbvsLawParameters& p, double* twist) {
  const std::vector<int> points = usable_points(n, Z, feature_valid);
  const int count = static_cast<int>(points.size());
  for (int k = 0; k < 6; ++k) twist[k] = 0.0;
  if (count < kMinFeatures) return kInf;
  std::vector<double> work(12 * count + 2 * count);
  double* L = work.data();
  double* e = L + 12 * count;
  for (int r = 0; r < count; ++r) {
    const int i = points[r];
    e[2 * r] = s[2 * i] - s_star[2 * i];
    e[2 * r + 1] = s[2 * i + 1] - s_star[2 * i + 1];
  }
  estimated_interaction_matrix(s, Z, s_star, Z_star, points, p, L);
  double direction[6];
  const PseudoInverseResult result =
      p.jacobi_svd ? pseudo_inverse_apply_jacobi(L, 2 * count, 6, e, p.pseudo_inverse, p.damping, direction)
                   : pseudo_inverse_apply(L, 2 * count, 6, e, p.pseudo_inverse, p.damping, direction);
  for (int k = 0; k < 6; ++k) twist[k] = -p.gain * direction[k];
  saturate_twist(twist, p.max_linear_speed, p.max_angular_speed);
  return result.condition;
}

}  // namespace drake_vs_kernels
