// Rotation helpers in scalar arithmetic, in the order of drake_vs/features/rotation.py (so the
// compiled paths round like the Python ones): quaternions [w, x, y, z], theta-u vectors (rad,
// angle times unit axis), 3 x 3 matrices row-major.
#pragma once

#include <cmath>

namespace drake_vs_kernels {

// Below this squared angle (rad^2) the series forms are exact to double precision
// (drake_vs.features.rotation._SMALL_ANGLE_SQUARED).
constexpr double kSmallAngleSquared = 1e-12;

// c = a x b (3-vectors).
inline void cross3(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

// Hamilton product q = a b.
inline void quaternion_product(const double* a, const double* b, double* q) {
  const double w1 = a[0], x1 = a[1], y1 = a[2], z1 = a[3];
  const double w2 = b[0], x2 = b[1], y2 = b[2], z2 = b[3];
  q[0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2;
  q[1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2;
  q[2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2;
  q[3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2;
}

// 3 x 3 rotation (row-major) of a quaternion used as q / |q|.
inline void rotation_from_quaternion(const double* q, double* R) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double s = 2.0 / (w * w + x * x + y * y + z * z);
  const double xs = x * s, ys = y * s, zs = z * s;
  const double wx = w * xs, wy = w * ys, wz = w * zs;
  const double xx = x * xs, xy = x * ys, xz = x * zs;
  const double yy = y * ys, yz = y * zs, zz = z * zs;
  R[0] = 1.0 - (yy + zz); R[1] = xy - wz;         R[2] = xz + wy;
  R[3] = xy + wz;         R[4] = 1.0 - (xx + zz); R[5] = yz - wx;
  R[6] = xz - wy;         R[7] = yz + wx;         R[8] = 1.0 - (xx + yy);
}

// Theta-u (rad) of a quaternion (sign chosen with w >= 0; series below 1e-6 rad).
inline void theta_u_from_quaternion(const double* q, double* tu) {
  double w = q[0], x = q[1], y = q[2], z = q[3];
  if (w < 0) { w = -w; x = -x; y = -y; z = -z; }
  const double s2 = x * x + y * y + z * z;
  double k;
  if (s2 < kSmallAngleSquared) {
    k = (2.0 / w) * (1.0 - s2 / (3.0 * w * w));
  } else {
    const double s = std::sqrt(s2);
    k = 2.0 * std::atan2(s, w) / s;
  }
  tu[0] = k * x; tu[1] = k * y; tu[2] = k * z;
}

// exp([phi]x), row-major (Rodrigues, half-angle form).
inline void rotation_from_theta_u(const double* phi, double* R) {
  const double a = phi[0], b = phi[1], c = phi[2];
  const double t2 = a * a + b * b + c * c;
  double s1, s2;
  if (t2 < kSmallAngleSquared) {
    s1 = 1.0 - t2 / 6.0;
    s2 = 0.5 - t2 / 24.0;
  } else {
    const double t = std::sqrt(t2);
    s1 = std::sin(t) / t;
    const double h = std::sin(0.5 * t);
    s2 = 2.0 * h * h / t2;
  }
  R[0] = 1.0 - s2 * (b * b + c * c); R[1] = s2 * a * b - s1 * c;       R[2] = s2 * a * c + s1 * b;
  R[3] = s2 * a * b + s1 * c;       R[4] = 1.0 - s2 * (a * a + c * c); R[5] = s2 * b * c - s1 * a;
  R[6] = s2 * a * c - s1 * b;       R[7] = s2 * b * c + s1 * a;       R[8] = 1.0 - s2 * (a * a + b * b);
}

// I + half [phi]x + c [phi]x^2, c = (1 - (t/2) cot(t/2)) / t^2: L_thetau (half = 1/2) and the
// SE(3) exponential's V^-1 (half = -1/2).
inline void identity_plus(const double* phi, double half, double* M) {
  const double a = phi[0], b = phi[1], c = phi[2];
  const double t2 = a * a + b * b + c * c;
  double k;
  if (t2 < 1e-4) {
    k = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 / 30240.0);
  } else {
    const double h = 0.5 * std::sqrt(t2);
    k = (1.0 - h * std::cos(h) / std::sin(h)) / t2;
  }
  const double ha = half * a, hb = half * b, hc = half * c;
  const double kab = k * a * b, kac = k * a * c, kbc = k * b * c;
  M[0] = 1.0 + k * (a * a - t2); M[1] = kab - hc;               M[2] = kac + hb;
  M[3] = kab + hc;               M[4] = 1.0 + k * (b * b - t2); M[5] = kbc - ha;
  M[6] = kac - hb;               M[7] = kbc + ha;               M[8] = 1.0 + k * (c * c - t2);
}

}  // namespace drake_vs_kernels
