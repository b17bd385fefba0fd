// PointCamera's measurement: the target points p_OP (N x 3, metres, in O) seen from the camera
// C, given the pose vectors of C and of O in W.  Same arithmetic as
// drake_vs.systems.point_camera.PointCamera_._calc_projection.
#pragma once

#include <cmath>
#include <vector>

#include "pose.hpp"

namespace drake_vs_kernels {

struct ProjectionParameters {
  std::vector<double> p_OP;      // N x 3 row-major (m)
  double K2[4];                  // pixel Jacobian [[fx, skew], [0, fy]] row-major
  double principal_point[2];     // (cx, cy) px
  double uv_centre[2];           // centre of the visible pixel box (px)
  double uv_inverse_half_size[2];// 1 / half its size (1/px)
  double min_depth;              // m
  bool calibrated_error;         // apply x_believed = A x + b
  double A[4];                   // row-major 2x2
  double b[2];
};

// features (2N: normalized, interleaved; the believed ones with a calibration error),
// depths (N: Z in C, m) and visible (N: 1.0 in front of the camera, Z > min_depth, and inside the
// pixel box, else 0.0).  A point at or behind the camera is projected as if at Z = min_depth.
inline void project_points(const ProjectionParameters& P, const double* pose_WC, const double* pose_WO,
                           double* features, double* depths, double* visible) {
  double R[9], t[3];
  relative_rotation_and_position(pose_WC, pose_WO, R, t);  // R_CO, p_CO
  const int n = static_cast<int>(P.p_OP.size() / 3);
  for (int i = 0; i < n; ++i) {
    const double* q = P.p_OP.data() + 3 * i;
    const double X = q[0] * R[0] + q[1] * R[1] + q[2] * R[2] + t[0];
    const double Y = q[0] * R[3] + q[1] * R[4] + q[2] * R[5] + t[1];
    const double Z = q[0] * R[6] + q[1] * R[7] + q[2] * R[8] + t[2];
    const bool in_front = Z > P.min_depth;
    const double Zs = in_front ? Z : P.min_depth;
    const double x = X / Zs, y = Y / Zs;
    const double u = x * P.K2[0] + y * P.K2[1] + P.principal_point[0];
    const double v = x * P.K2[2] + y * P.K2[3] + P.principal_point[1];
    const double bu = std::fabs((u - P.uv_centre[0]) * P.uv_inverse_half_size[0]);
    const double bv = std::fabs((v - P.uv_centre[1]) * P.uv_inverse_half_size[1]);
    visible[i] = (in_front && bu <= 1.0 && bv <= 1.0) ? 1.0 : 0.0;
    depths[i] = Z;
    if (P.calibrated_error) {
      features[2 * i] = x * P.A[0] + y * P.A[1] + P.b[0];
      features[2 * i + 1] = x * P.A[2] + y * P.A[3] + P.b[1];
    } else {
      features[2 * i] = x;
      features[2 * i + 1] = y;
    }
  }
}

}  // namespace drake_vs_kernels
