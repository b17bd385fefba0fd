// The partitioned law of drake_vs.features.partitioned (Corke & Hutchinson 2001) on normalized
// image coordinates interleaved (x0, y0, x1, y1, ...), depths in metres, and the camera twist
// [v; w] (m/s, rad/s) of C expressed in C.
//
// Per sample, on the usable points (valid and with a finite depth): the structure fixed by the
// desired image (the pair of points farthest apart, whose segment's angle gives theta_z, and the
// convex hull, whose shoelace area gives sigma = sqrt(|A|)), then
//   w_z = gain_wz wrap(theta_z - theta_z*),  v_z = -gain_vz (log sigma - log sigma*) / L_sigma,vz,
//   (v_x, v_y, w_x, w_y) = -L_xy^+ (gain (s - s*) + L_z (v_z, w_z)).
// The arithmetic follows the Python path step by step, its NumPy products through SciPy's dgemv
// and ddot (lapack.hpp), so the twist is the Python law's bit for bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "ibvs.hpp"

namespace drake_vs_kernels {

enum PartitionedReason {
  kPartitionedActs = 0,
  kTooFewPoints = 1,        // fewer than 3 usable points
  kDesiredCollinear = 2,    // the desired image points are collinear (no polygon)
  kPolygonCollapsed = 3,    // the image polygon has collapsed or flipped
  kAreaDoesNotGrow = 4,     // d log sigma / d v_z <= 0
};

struct PartitionedLawParameters {
  double gain, gain_wz, gain_vz;  // 1/s
  DepthMode depth_mode;
  double constant_depth;          // m
  PseudoInverseKind pseudo_inverse;
  double damping;
  double max_linear_speed;   // <= 0: no bound
  double max_angular_speed;  // <= 0: no bound
};

// The structure of a desired image of k points (xy interleaved): drake_vs.features.partitioned.
// desired_structure.  M = [G; D] ((2k + 2) x 2k, row-major) gives dA/dp = G p and the segment D p.
struct PartitionedStructure {
  int k = 0;
  int pair[2] = {0, 0};
  std::vector<int> cycle;
  std::vector<double> M;
  double area_sign = 1.0;
  double theta_star = 0.0, log_sigma_star = 0.0;
};

// (theta_z, log sigma, signed area) of points p (2k), and dA/dp into grad (2k); false when the
// polygon's area (times area_sign) is not positive (check) .
inline bool angle_and_log_sigma(const PartitionedStructure& st, const double* p, double area_sign, bool check,
                                double* theta, double* log_sigma, double* signed_area, double* out) {
  const int n2 = 2 * st.k;
  row_major_times(st.M.data(), n2 + 2, n2, p, out);
  *signed_area = 0.5 * blas_dot(out, p, n2);
  const double area = area_sign * *signed_area;
  if (check && !(area > 0)) return false;
  *log_sigma = check ? 0.5 * std::log(area) : 0.0;
  *theta = std::atan2(out[n2 + 1], out[n2]);
  return true;
}

// Returns kPartitionedActs or kDesiredCollinear.
inline int partitioned_structure(const double* xy, int k, PartitionedStructure& st) {
  st.k = k;
  // the pair farthest apart (the first maximum in row-major order, as numpy.argmax)
  double best = -1.0;
  int bi = 0, bj = 0;
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) {
      const double dx = xy[2 * i] - xy[2 * j], dy = xy[2 * i + 1] - xy[2 * j + 1];
      const double d2 = dx * dx + dy * dy;
      if (d2 > best) { best = d2; bi = i; bj = j; }
    }
  // the convex hull, counter-clockwise (monotone chain over the points sorted by (x, y), stable)
  std::vector<int> order(k);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return xy[2 * a] < xy[2 * b] || (xy[2 * a] == xy[2 * b] && xy[2 * a + 1] < xy[2 * b + 1]);
  });
  auto cross = [&](int o, int a, int b) {
    return (xy[2 * a] - xy[2 * o]) * (xy[2 * b + 1] - xy[2 * o + 1]) -
           (xy[2 * a + 1] - xy[2 * o + 1]) * (xy[2 * b] - xy[2 * o]);
  };
  auto chain = [&](const std::vector<int>& indices) {
    std::vector<int> out;
    for (int c : indices) {
      while (out.size() >= 2 && cross(out[out.size() - 2], out.back(), c) <= 1e-15) out.pop_back();
      out.push_back(c);
    }
    return out;
  };
  const std::vector<int> lower = chain(order);
  const std::vector<int> upper = chain(std::vector<int>(order.rbegin(), order.rend()));
  st.cycle.assign(lower.begin(), lower.end() - 1);
  st.cycle.insert(st.cycle.end(), upper.begin(), upper.end() - 1);
  if (st.cycle.size() < 3) return kDesiredCollinear;
  st.pair[0] = std::min(bi, bj);
  st.pair[1] = std::max(bi, bj);
  const int n2 = 2 * k;
  std::vector<double> Q(static_cast<std::size_t>(n2) * n2, 0.0);
  const int c = static_cast<int>(st.cycle.size());
  for (int m = 0; m < c; ++m) {
    const int a = st.cycle[m], b = st.cycle[(m + 1) % c];
    Q[(2 * a) * n2 + 2 * b + 1] += 0.5;
    Q[(2 * b) * n2 + 2 * a + 1] -= 0.5;
  }
  st.M.assign(static_cast<std::size_t>(n2 + 2) * n2, 0.0);
  for (int r = 0; r < n2; ++r)
    for (int col = 0; col < n2; ++col) st.M[r * n2 + col] = Q[r * n2 + col] + Q[col * n2 + r];
  double* D = st.M.data() + static_cast<std::size_t>(n2) * n2;
  D[2 * st.pair[1]] = 1.0;
  D[2 * st.pair[0]] = -1.0;
  D[n2 + 2 * st.pair[1] + 1] = 1.0;
  D[n2 + 2 * st.pair[0] + 1] = -1.0;
  std::vector<double> out(n2 + 2);
  double theta, log_sigma, signed_area;
  angle_and_log_sigma(st, xy, 1.0, false, &theta, &log_sigma, &signed_area, out.data());
  st.area_sign = signed_area > 0 ? 1.0 : -1.0;
  if (!angle_and_log_sigma(st, xy, st.area_sign, true, &st.theta_star, &st.log_sigma_star, &signed_area,
                           out.data()))
    return kDesiredCollinear;  // a zero area (cannot happen with a hull of 3 or more)
  return kPartitionedActs;
}

// angle wrapped to (-pi, pi] (drake_vs.features.rotation.wrap_angle).
inline double wrap_angle(double angle) {
  const double pi = 3.141592653589793;
  return angle + 2.0 * pi * std::floor((pi - angle) / (2.0 * pi));
}

// The usable points' features (s, s*, Z, Z*) gathered: the partitioned set's rows.
struct PartitionedPoints {
  int k = 0;
  std::vector<double> s, s_star, Z, Z_star;
};

inline PartitionedPoints gather_points(int n, const double* s, const double* Z, const double* s_star,
                                       const double* Z_star, const double* feature_valid) {
  PartitionedPoints g;
  const std::vector<int> points = usable_points(n, Z, feature_valid);
  g.k = static_cast<int>(points.size());
  for (int i : points) {
    g.s.push_back(s[2 * i]); g.s.push_back(s[2 * i + 1]);
    g.s_star.push_back(s_star[2 * i]); g.s_star.push_back(s_star[2 * i + 1]);
    g.Z.push_back(Z[i]);
    g.Z_star.push_back(Z_star[i]);
  }
  return g;
}

// d log sigma along the column `column` (length 2k, contiguous) at points p: (G p . column) / (G p . p).
inline double log_sigma_rate(const PartitionedStructure& st, const double* p, const double* column) {
  std::vector<double> out(2 * st.k + 2);
  row_major_times(st.M.data(), 2 * st.k + 2, 2 * st.k, p, out.data());
  return blas_dot(out.data(), column, 2 * st.k) / blas_dot(out.data(), p, 2 * st.k);
}

// Column c of a row-major rows x 6 matrix, contiguous.
inline std::vector<double> column_of(const std::vector<double>& L, int rows, int c) {
  std::vector<double> column(rows);
  for (int r = 0; r < rows; ++r) column[r] = L[6 * r + c];
  return column;
}

// The law's twist (before saturation) into twist; returns the reason (kPartitionedActs) and
// cond(L_xy) in *condition.  Throws NonFiniteMatrixError / SvdNotConvergedError as ibvs_law.
inline int partitioned_unsaturated(const PartitionedLawParameters& p, const PartitionedPoints& g, double* twist,
                                   double* condition) {
  const int k = g.k, n2 = 2 * k;
  PartitionedStructure st;
  if (partitioned_structure(g.s_star.data(), k, st) != kPartitionedActs) return kDesiredCollinear;
  std::vector<double> out(n2 + 2);
  double theta, log_sigma, signed_area;
  if (!angle_and_log_sigma(st, g.s.data(), st.area_sign, true, &theta, &log_sigma, &signed_area, out.data()))
    return kPolygonCollapsed;
  std::vector<int> all(k);
  std::iota(all.begin(), all.end(), 0);
  IbvsLawParameters ip{p.gain, p.depth_mode, p.pseudo_inverse, p.damping, 0.0, 0.0, p.constant_depth};
  std::vector<double> L(static_cast<std::size_t>(12) * k);
  estimated_interaction_matrix(g.s.data(), g.Z.data(), g.s_star.data(), g.Z_star.data(), all, ip, L.data());
  double L_sigma_vz;
  if (p.depth_mode == DepthMode::kDesired) {
    L_sigma_vz = log_sigma_rate(st, g.s_star.data(), column_of(L, n2, 2).data());
  } else if (p.depth_mode == DepthMode::kMean) {
    IbvsLawParameters current = ip, desired = ip;
    current.depth_mode = DepthMode::kCurrent;
    desired.depth_mode = DepthMode::kDesired;
    std::vector<double> Lc(L.size()), Ld(L.size());
    estimated_interaction_matrix(g.s.data(), g.Z.data(), g.s_star.data(), g.Z_star.data(), all, current, Lc.data());
    estimated_interaction_matrix(g.s.data(), g.Z.data(), g.s_star.data(), g.Z_star.data(), all, desired, Ld.data());
    L_sigma_vz = 0.5 * (log_sigma_rate(st, g.s.data(), column_of(Lc, n2, 2).data()) +
                        log_sigma_rate(st, g.s_star.data(), column_of(Ld, n2, 2).data()));
  } else {
    L_sigma_vz = blas_dot(out.data(), column_of(L, n2, 2).data(), n2) / (2.0 * signed_area);
  }
  if (!(L_sigma_vz > 0)) return kAreaDoesNotGrow;
  const double w_z = p.gain_wz * wrap_angle(theta - st.theta_star);
  const double v_z = -p.gain_vz * (log_sigma - st.log_sigma_star) / L_sigma_vz;
  const double zero = 0.0 * v_z;
  const double u[6] = {zero, zero, v_z, zero, zero, w_z};
  std::vector<double> Lu(n2), r(n2), L_xy(static_cast<std::size_t>(4) * n2);
  row_major_times(L.data(), n2, 6, u, Lu.data());
  for (int i = 0; i < n2; ++i) r[i] = p.gain * (g.s[i] - g.s_star[i]) + Lu[i];
  for (int i = 0; i < n2; ++i) {
    L_xy[4 * i] = L[6 * i];
    L_xy[4 * i + 1] = L[6 * i + 1];
    L_xy[4 * i + 2] = L[6 * i + 3];
    L_xy[4 * i + 3] = L[6 * i + 4];
  }
  double direction[4];
  *condition = pseudo_inverse_apply(L_xy.data(), n2, 4, r.data(), p.pseudo_inverse, p.damping, direction).condition;
  twist[0] = -direction[0];
  twist[1] = -direction[1];
  twist[2] = v_z;
  twist[3] = -direction[2];
  twist[4] = -direction[3];
  twist[5] = w_z;
  return kPartitionedActs;
}

// The saturated twist into twist (zero when the law cannot act); returns the reason, the
// condition number in *condition (inf when stopped).
inline int partitioned_law(int n, const double* s, const double* Z, const double* s_star, const double* Z_star,
                           const double* feature_valid, const PartitionedLawParameters& p, double* twist,
                           double* condition) {
  for (int i = 0; i < 6; ++i) twist[i] = 0.0;
  *condition = kInf;
  const PartitionedPoints g = gather_points(n, s, Z, s_star, Z_star, feature_valid);
  if (g.k < kMinFeatures) return kTooFewPoints;
  double unsaturated[6];
  double c;
  const int reason = partitioned_unsaturated(p, g, unsaturated, &c);
  if (reason != kPartitionedActs) return reason;
  std::copy(unsaturated, unsaturated + 6, twist);
  *condition = c;
  saturate_twist(twist, p.max_linear_speed, p.max_angular_speed);
  return kPartitionedActs;
}

// The law's error (2n + 2): s - s* on the usable points' rows (0 on the others), then
// wrap(theta_z - theta_z*) and log sigma - log sigma*; all zero when the law cannot act.
inline void partitioned_error(int n, const double* s, const double* Z, const double* s_star, const double* Z_star,
                              const double* feature_valid, double* e) {
  for (int i = 0; i < 2 * n + 2; ++i) e[i] = 0.0;
  const PartitionedPoints g = gather_points(n, s, Z, s_star, Z_star, feature_valid);
  if (g.k < kMinFeatures) return;
  PartitionedStructure st;
  if (partitioned_structure(g.s_star.data(), g.k, st) != kPartitionedActs) return;
  std::vector<double> out(2 * g.k + 2);
  double theta, log_sigma, theta_star, log_sigma_star, signed_area;
  if (!angle_and_log_sigma(st, g.s.data(), st.area_sign, true, &theta, &log_sigma, &signed_area, out.data())) return;
  angle_and_log_sigma(st, g.s_star.data(), st.area_sign, true, &theta_star, &log_sigma_star, &signed_area, out.data());
  int r = 0;
  for (int i = 0; i < n; ++i) {
    const bool usable = feature_valid == nullptr || (feature_valid[i] > 0.5 && std::isfinite(Z[i]));
    if (!usable) continue;
    e[2 * i] = g.s[2 * r] - g.s_star[2 * r];
    e[2 * i + 1] = g.s[2 * r + 1] - g.s_star[2 * r + 1];
    ++r;
  }
  e[2 * n] = wrap_angle(theta - theta_star);
  e[2 * n + 1] = log_sigma - log_sigma_star;
}

}  // namespace drake_vs_kernels
