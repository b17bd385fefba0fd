// Rigid-body helpers in scalar arithmetic: relative pose of two pose vectors and the SE(3)
// exponential of a held body twist.  Pose vectors are [qw, qx, qy, qz, px, py, pz]
// (quaternion of R_AB, then p_AB in metres); a camera twist is [v; w] (m/s, rad/s) of the
// moving frame, expressed in it.  The formulas and their order follow drake_vs/se3.py, so the
// compiled and the Python paths agree to a few ulps.
#pragma once

#include <cmath>

#include "rotation.hpp"

namespace drake_vs_kernels {

// (R_AB, p_AB) of X_AB = X_WA^-1 X_WB (R row-major 3x3); quaternions need not be unit.
// Same arithmetic as drake_vs.se3.relative_rotation_and_position.
inline void relative_rotation_and_position(const double* a, const double* b, double* R, double* p) {
  const double aw = a[0], ax = a[1], ay = a[2], az = a[3];
  // q_AB = conj(q_WA) q_WB (adding a negated product rounds as subtracting it: the same bits)
  const double conjugate[4] = {aw, -ax, -ay, -az};
  double q[4];
  quaternion_product(conjugate, b, q);
  rotation_from_quaternion(q, R);
  const double n = 1.0 / (aw * aw + ax * ax + ay * ay + az * az);
  const double dx = b[4] - a[4], dy = b[5] - a[5], dz = b[6] - a[6];
  const double tx = 2.0 * n * (ay * dz - az * dy);
  const double ty = 2.0 * n * (az * dx - ax * dz);
  const double tz = 2.0 * n * (ax * dy - ay * dx);
  p[0] = dx - aw * tx + (ay * tz - az * ty);
  p[1] = dy - aw * ty + (az * tx - ax * tz);
  p[2] = dz - aw * tz + (ax * ty - ay * tx);
}

// (a - sin a) / a^3 = sum_k (-1)^k a^(2k) / (2k + 3)!, for a^2 = a2 <= 4: the terms fall
// below 1e-19 of the first by k = 11, so the sum is exact to rounding; the closed form loses
// about log10(6 / a^2) digits to cancellation there.
inline double a_minus_sin_over_a3_series(double a2) {
  // 1 / (2k + 3)! for k = 0..11
  static const double c[12] = {
      1.0 / 6.0, 1.0 / 120.0, 1.0 / 5040.0, 1.0 / 362880.0, 1.0 / 39916800.0,
      1.0 / 6227020800.0, 1.0 / 1307674368000.0, 1.0 / 355687428096000.0,
      1.0 / 121645100408832000.0, 1.0 / 51090942171709440000.0,
      1.0 / 25852016738884976640000.0, 1.0 / 15511210043330985984000000.0};
  double sum = 0.0;
  for (int k = 11; k >= 0; --k) sum = c[k] - a2 * sum;  // Horner in -a2
  return sum;
}

// Pose increment X_C0C1 = exp(dt twist^) of a frame moving with a constant body twist for dt
// seconds: q (4, [w, x, y, z] of R_C0C1) and p (3, p_C0C1 in metres).
//   R = exp([phi]x), p = u + c1 phi x u + c2 phi x (phi x u),  phi = w dt, u = v dt, a = |phi|,
//   c1 = (1 - cos a) / a^2 = 2 (sin(a/2) / a)^2 (half-angle: no cancellation),
//   c2 = (a - sin a) / a^3 (series for a <= 2, closed form above).
inline void se3_exp_increment(const double* twist, double dt, double* q, double* p) {
  const double ax = twist[3] * dt, ay = twist[4] * dt, az = twist[5] * dt;
  const double ux = twist[0] * dt, uy = twist[1] * dt, uz = twist[2] * dt;
  const double a2 = ax * ax + ay * ay + az * az;
  double sh, ch, c2;  // sin(a/2)/a, cos(a/2)
  if (a2 < 1e-12) {
    // a < 1e-6: the next terms are below 1e-25 relative.
    sh = 0.5 - a2 / 48.0;
    ch = 1.0 - a2 / 8.0;
  } else {
    const double a = std::sqrt(a2);
    sh = std::sin(0.5 * a) / a;
    ch = std::cos(0.5 * a);
  }
  const double c1 = 2.0 * sh * sh;
  if (a2 <= 4.0) {
    c2 = a_minus_sin_over_a3_series(a2);
  } else {
    const double a = std::sqrt(a2);
    c2 = (a - std::sin(a)) / (a2 * a);
  }
  const double cx1 = ay * uz - az * uy;
  const double cy1 = az * ux - ax * uz;
  const double cz1 = ax * uy - ay * ux;
  const double cx2 = ay * cz1 - az * cy1;
  const double cy2 = az * cx1 - ax * cz1;
  const double cz2 = ax * cy1 - ay * cx1;
  p[0] = ux + c1 * cx1 + c2 * cx2;
  p[1] = uy + c1 * cy1 + c2 * cy2;
  p[2] = uz + c1 * cz1 + c2 * cz2;
  q[0] = ch;
  q[1] = sh * ax;
  q[2] = sh * ay;
  q[3] = sh * az;
}

// Pose vector of B in W from the pose vector of A in W (quaternion normalized first) and the
// increment X_AB (q_AB, p_AB).  Same arithmetic as drake_vs.se3.compose_pose_with_increment.
inline void compose_pose_with_increment(const double* pose_WA, const double* q2, const double* p,
                                        double* out) {
  double w1 = pose_WA[0], x1 = pose_WA[1], y1 = pose_WA[2], z1 = pose_WA[3];
  const double n = std::sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1);
  w1 /= n; x1 /= n; y1 /= n; z1 /= n;
  const double w2 = q2[0], x2 = q2[1], y2 = q2[2], z2 = q2[3];
  const double px = p[0], py = p[1], pz = p[2];
  const double tx = 2.0 * (y1 * pz - z1 * py);
  const double ty = 2.0 * (z1 * px - x1 * pz);
  const double tz = 2.0 * (x1 * py - y1 * px);
  const double rx = px + w1 * tx + (y1 * tz - z1 * ty);
  const double ry = py + w1 * ty + (z1 * tx - x1 * tz);
  const double rz = pz + w1 * tz + (x1 * ty - y1 * tx);
  out[0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2;
  out[1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2;
  out[2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2;
  out[3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2;
  out[4] = pose_WA[4] + rx;
  out[5] = pose_WA[5] + ry;
  out[6] = pose_WA[6] + rz;
}

// FreeCamera's exact hold: the pose at time t of a camera that was at held[0:7] at time
// held[7] and moves with the constant body twist since.  At t == held[7] the held pose is
// returned unchanged (not renormalized), as FreeCamera does.
inline void held_pose_at(const double* held, const double* twist, double t, double* out) {
  const double dt = t - held[7];
  if (dt == 0.0) {
    for (int i = 0; i < 7; ++i) out[i] = held[i];
    return;
  }
  double q[4], p[3];
  se3_exp_increment(twist, dt, q, p);
  compose_pose_with_increment(held, q, p, out);
}

}  // namespace drake_vs_kernels
