// The pose-based servo laws of drake_vs.features (PBVS with either translation, the 2-1/2-D
// law) and the true relative pose of drake_vs.systems.relative_pose, in scalar arithmetic.
//
// Frames and units: pose vectors are [qw, qx, qy, qz, px, py, pz] (quaternion of R_AB, then p_AB
// in metres); C is the current camera, D = C* the desired one, O the target; the camera twist is
// [v; w] (m/s, rad/s) of C expressed in C; image coordinates are normalized (x = X/Z, y = Y/Z).
//
// Every formula is written in the order of its Python twin (drake_vs/features/pose.py, hybrid.py,
// rotation.py, exact_hold.py), and the products NumPy hands to BLAS (a 3 x 3 matrix times a
// vector, and its transpose) go to SciPy's dgemv when it is registered (lapack.hpp), which gives
// NumPy's bits on these shapes.  So the compiled law's twist is the Python law's bit for bit
// (tests/test_servo_law_kernels.py); without SciPy's BLAS it is within a few ulps.
#pragma once

#include <cmath>
#include <string>

#include "ibvs.hpp"  // DepthMode, saturate_twist, scipy_dgesdd
#include "rotation.hpp"

namespace drake_vs_kernels {

enum class PoseLawKind { kPbvsCameraInDesired = 0, kPbvsTargetInCamera = 1, kHybrid = 2 };

// Why a law commands a zero twist (0: it acts).
enum PoseLawReason {
  kActs = 0,
  kPoseInvalid = 1,           // "the pose is not valid"
  kReferenceBehind = 2,       // hybrid: the reference point is not in front of C or C*
  kReferenceNotVisible = 3,   // hybrid: the indexed reference point is not valid in the image
};

struct PoseLawParameters {
  PoseLawKind kind;
  double gain;             // lambda (1/s)
  DepthMode depth_mode;    // pbvs: current | desired; hybrid: any
  double constant_depth;   // hybrid, depth mode constant (m)
  double max_linear_speed;   // <= 0: no bound
  double max_angular_speed;  // <= 0: no bound
  bool exact_hold;         // the held twist that scales the error by 1 - gain * period
  double period;           // s (exact hold)
  double p_OP[3];          // hybrid: the reference point in O (m)
  int reference_index;     // hybrid: the target point P is, or -1 (its image from the pose)
};

// ---- scalar helpers (drake_vs.features.rotation) -------------------------------------------

// y = R x (numpy `R @ x`) and y = x^T R (numpy `x @ R`) for a row-major 3 x 3 R.
inline void mat3_times(const double* R, const double* x, double* y) { row_major_times(R, 3, 3, x, y); }
inline void times_mat3(const double* x, const double* R, double* y) { times_row_major(x, R, 3, 3, y); }

// R p + t of a pose vector [q; t] (q used as q / |q|) and a point p (3).
inline void transform_point(const double* pose, const double* point, double* out) {
  const double w = pose[0], x = pose[1], y = pose[2], z = pose[3];
  const double a = point[0], b = point[1], c = point[2];
  const double k = 2.0 / (w * w + x * x + y * y + z * z);
  const double cx = y * c - z * b, cy = z * a - x * c, cz = x * b - y * a;
  const double dx = y * cz - z * cy, dy = z * cx - x * cz, dz = x * cy - y * cx;
  out[0] = a + k * (w * cx + dx) + pose[4];
  out[1] = b + k * (w * cy + dy) + pose[5];
  out[2] = c + k * (w * cz + dz) + pose[6];
}

// The pose vector of O in C from those of C and O in W, unit quaternion with qw >= 0
// (drake_vs.systems.relative_pose.relative_pose_vector).
inline void relative_pose_vector(const double* pose_WC, const double* pose_WO, double* out) {
  const double n = std::sqrt(pose_WC[0] * pose_WC[0] + pose_WC[1] * pose_WC[1] + pose_WC[2] * pose_WC[2] +
                             pose_WC[3] * pose_WC[3]);
  const double q_CW[7] = {pose_WC[0] / n, -(pose_WC[1] / n), -(pose_WC[2] / n), -(pose_WC[3] / n), 0.0, 0.0, 0.0};
  double q[4];
  quaternion_product(q_CW, pose_WO, q);
  const double m = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  double sign = 1.0;
  const double w = q[0] / m;
  if (w < 0) sign = -1.0;
  out[0] = sign * w;
  out[1] = sign * (q[1] / m);
  out[2] = sign * (q[2] / m);
  out[3] = sign * (q[3] / m);
  const double d[3] = {pose_WO[4] - pose_WC[4], pose_WO[5] - pose_WC[5], pose_WO[6] - pose_WC[6]};
  transform_point(q_CW, d, out + 4);
}

// condition number sigma_max / sigma_min of a row-major 6 x 6 matrix (drake_vs.features.base.
// condition_number: SciPy's dgesdd without vectors); inf when singular or not computable.
inline double condition_number6(const double* L) {
  if (!scipy_lapack().ready()) return std::numeric_limits<double>::quiet_NaN();
  double a[36], sigma[6];
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) a[j * 6 + i] = L[i * 6 + j];
  const int info = scipy_dgesdd('N', 6, 6, a, sigma, nullptr, nullptr);
  if (info != 0) return kInf;
  return sigma[5] > 0 ? sigma[0] / sigma[5] : kInf;
}

// ---- the laws -------------------------------------------------------------------------------

// What one sample gives the pose-based laws.  features (2N) and valid (N, or null: all) are
// read by the hybrid law with an indexed reference point only.
struct PoseLawInputs {
  const double* features;
  const double* desired_features;
  const double* valid;     // > 0.5: usable; null: all
  const double* pose_CO;   // 7
  const double* pose_DO;   // 7: X_C*O
  bool pose_valid;
};

// The quantities of one sample the error, the twist and the hold share.
struct PoseLawSample {
  double R_DC[9], p_DC[3], tu[3];             // C in C* and the theta-u of R_C*C
  double x, y, Z, x_star, y_star, Z_star;     // hybrid: the reference point in C and C*
};

// Fills the sample; returns a PoseLawReason (kActs when the law can act).
inline int pose_law_sample(const PoseLawParameters& p, const PoseLawInputs& in, PoseLawSample& out) {
  if (!in.pose_valid) return kPoseInvalid;
  const double* q_CO = in.pose_CO;
  const double conjugate[4] = {q_CO[0], -q_CO[1], -q_CO[2], -q_CO[3]};
  double q_DC[4];
  quaternion_product(in.pose_DO, conjugate, q_DC);
  theta_u_from_quaternion(q_DC, out.tu);
  if (p.kind != PoseLawKind::kHybrid) {
    rotation_from_quaternion(q_DC, out.R_DC);
    double Rp[3];
    mat3_times(out.R_DC, in.pose_CO + 4, Rp);
    for (int i = 0; i < 3; ++i) out.p_DC[i] = in.pose_DO[4 + i] - Rp[i];
    return kActs;
  }
  double p_CP[3], p_DP[3];
  transform_point(in.pose_CO, p.p_OP, p_CP);
  transform_point(in.pose_DO, p.p_OP, p_DP);
  out.Z = p_CP[2];
  out.Z_star = p_DP[2];
  if (!(out.Z > 0 && out.Z_star > 0)) return kReferenceBehind;
  const int i = p.reference_index;
  if (i < 0) {
    out.x = p_CP[0] / out.Z;
    out.y = p_CP[1] / out.Z;
    out.x_star = p_DP[0] / p_DP[2];
    out.y_star = p_DP[1] / p_DP[2];
  } else {
    if (in.valid != nullptr && !(in.valid[i] > 0.5)) return kReferenceNotVisible;
    out.x = in.features[2 * i];
    out.y = in.features[2 * i + 1];
    out.x_star = in.desired_features[2 * i];
    out.y_star = in.desired_features[2 * i + 1];
  }
  return kActs;
}

// The law's error e (6): (t - t*, theta-u) for PBVS, (x - x*, y - y*, log(Z/Z*), theta-u) for
// the 2-1/2-D law.
inline void pose_law_error(const PoseLawParameters& p, const PoseLawInputs& in, const PoseLawSample& s, double* e) {
  switch (p.kind) {
    case PoseLawKind::kPbvsCameraInDesired:
      for (int i = 0; i < 3; ++i) e[i] = s.p_DC[i] - 0.0;
      break;
    case PoseLawKind::kPbvsTargetInCamera:
      for (int i = 0; i < 3; ++i) e[i] = in.pose_CO[4 + i] - in.pose_DO[4 + i];
      break;
    case PoseLawKind::kHybrid:
      e[0] = s.x - s.x_star;
      e[1] = s.y - s.y_star;
      e[2] = std::log(s.Z / s.Z_star) - 0.0;
      break;
  }
  for (int i = 0; i < 3; ++i) e[3 + i] = s.tu[i];
}

// The ServoController's feature_error: the law's error e (6), zeros when the law cannot act.
inline void pose_law_feature_error(const PoseLawParameters& p, const PoseLawInputs& in, double* e) {
  PoseLawSample s;
  if (pose_law_sample(p, in, s) != kActs) {
    for (int i = 0; i < 6; ++i) e[i] = 0.0;
    return;
  }
  pose_law_error(p, in, s, e);
}

// (theta/2) / sin(theta/2), the condition number of blockdiag(R, L_thetau).
inline double theta_u_condition(const double* tu) {
  const double half = 0.5 * std::sqrt(tu[0] * tu[0] + tu[1] * tu[1] + tu[2] * tu[2]);
  return half > 1e-8 ? half / std::sin(half) : 1.0;
}

// The continuous law's closed form (before saturation) into twist; returns cond(L_hat).
inline double pose_law_closed_form(const PoseLawParameters& p, const PoseLawInputs& in, const PoseLawSample& s,
                                   double* twist) {
  const double gain = p.gain;
  const bool current = p.depth_mode == DepthMode::kCurrent;
  double* v = twist;
  double* w = twist + 3;
  for (int i = 0; i < 3; ++i) w[i] = -gain * s.tu[i];
  if (p.kind == PoseLawKind::kPbvsCameraInDesired) {
    double pR[3];
    if (current) {
      times_mat3(s.p_DC, s.R_DC, pR);
    } else {
      for (int i = 0; i < 3; ++i) pR[i] = s.p_DC[i];
    }
    for (int i = 0; i < 3; ++i) v[i] = -gain * pR[i];
    return current ? theta_u_condition(s.tu) : 1.0;
  }
  if (p.kind == PoseLawKind::kPbvsTargetInCamera) {
    const double* pc = current ? in.pose_CO + 4 : in.pose_DO + 4;
    double pw[3];
    cross3(pc, w, pw);
    for (int i = 0; i < 3; ++i) v[i] = gain * (in.pose_CO[4 + i] - in.pose_DO[4 + i]) + pw[i];
    double L[36] = {0};
    for (int i = 0; i < 3; ++i) L[i * 6 + i] = -1.0;
    // [p]x in the upper right block
    L[0 * 6 + 4] = -pc[2]; L[0 * 6 + 5] = pc[1];
    L[1 * 6 + 3] = pc[2];  L[1 * 6 + 5] = -pc[0];
    L[2 * 6 + 3] = -pc[1]; L[2 * 6 + 4] = pc[0];
    L[0 * 6 + 3] = L[1 * 6 + 4] = L[2 * 6 + 5] = 0.0 * pc[0];
    double M[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (current) identity_plus(s.tu, 0.5, M);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) L[(3 + i) * 6 + 3 + j] = M[3 * i + j];
    return condition_number6(L);
  }
  // the 2-1/2-D law: w = -gain theta u, v = -L_v^-1 (gain e_t + L_w w)
  double x = s.x, y = s.y, Z = s.Z;
  const double xs = s.x_star, ys = s.y_star, Zs = s.Z_star;
  const double e0 = s.x - xs, e1 = s.y - ys, e2 = std::log(s.Z / Zs);
  if (p.depth_mode == DepthMode::kDesired) {
    x = xs; y = ys; Z = Zs;
  } else if (p.depth_mode == DepthMode::kConstant) {
    Z = p.constant_depth;
  }
  double a = 1.0 / Z, b = x / Z, c = y / Z;
  double Lw[8] = {x * y, -(1.0 + x * x), y, 1.0 + y * y, -x * y, -x, -y, x};
  if (p.depth_mode == DepthMode::kMean) {
    a = 0.5 * (a + 1.0 / Zs);
    b = 0.5 * (b + xs / Zs);
    c = 0.5 * (c + ys / Zs);
    const double Ls[8] = {xs * ys, -(1.0 + xs * xs), ys, 1.0 + ys * ys, -xs * ys, -xs, -ys, xs};
    for (int k = 0; k < 8; ++k) Lw[k] = 0.5 * (Lw[k] + Ls[k]);
  }
  const double wx = w[0], wy = w[1], wz = w[2];
  const double r0 = gain * e0 + Lw[0] * wx + Lw[1] * wy + Lw[2] * wz;
  const double r1 = gain * e1 + Lw[3] * wx + Lw[4] * wy + Lw[5] * wz;
  const double r2 = gain * e2 + Lw[6] * wx + Lw[7] * wy;
  const double ia = 1.0 / a;
  v[0] = ia * (r0 + b * ia * r2);
  v[1] = ia * (r1 + c * ia * r2);
  v[2] = ia * r2;
  double L[36] = {0};
  L[0] = L[7] = L[14] = -a;
  L[2] = b;
  L[8] = c;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) L[i * 6 + 3 + j] = i * 3 + j < 8 ? Lw[i * 3 + j] : 0.0;
  double M[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (p.depth_mode == DepthMode::kMean) {
    identity_plus(s.tu, 0.5, M);
    for (int k = 0; k < 9; ++k) M[k] = 0.5 * (M[k] + (k % 4 == 0 ? 1.0 : 0.0));
  } else if (p.depth_mode != DepthMode::kDesired) {
    identity_plus(s.tu, 0.5, M);
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) L[(3 + i) * 6 + 3 + j] = M[3 * i + j];
  return condition_number6(L);
}

// The exact-hold twist (drake_vs.features.exact_hold.exact_hold_twist, before saturation).
inline void pose_law_exact_hold(const PoseLawParameters& p, const PoseLawInputs& in, const PoseLawSample& s,
                                double* twist) {
  const double gain = p.gain, period = p.period;
  double w[3], phi[3], R_inc[9];
  for (int i = 0; i < 3; ++i) w[i] = -gain * s.tu[i];
  for (int i = 0; i < 3; ++i) phi[i] = period * w[i];
  rotation_from_theta_u(phi, R_inc);
  const double k = 1.0 - gain * period;
  double p_CP[3], p_NP[3];
  switch (p.kind) {
    case PoseLawKind::kPbvsCameraInDesired: {
      double pR[3], kp[3];
      times_mat3(s.p_DC, s.R_DC, pR);
      for (int i = 0; i < 3; ++i) p_CP[i] = -pR[i];
      for (int i = 0; i < 3; ++i) kp[i] = k * p_CP[i];
      times_mat3(kp, R_inc, p_NP);
      break;
    }
    case PoseLawKind::kPbvsTargetInCamera:
      for (int i = 0; i < 3; ++i) {
        p_CP[i] = in.pose_CO[4 + i];
        p_NP[i] = in.pose_DO[4 + i] + k * (in.pose_CO[4 + i] - in.pose_DO[4 + i]);
      }
      break;
    case PoseLawKind::kHybrid: {
      const double xn = s.x_star + k * (s.x - s.x_star), yn = s.y_star + k * (s.y - s.y_star);
      const double Zn = s.Z_star * std::exp(k * std::log(s.Z / s.Z_star));
      p_CP[0] = s.x * s.Z; p_CP[1] = s.y * s.Z; p_CP[2] = s.Z;
      p_NP[0] = xn * Zn; p_NP[1] = yn * Zn; p_NP[2] = Zn;
      break;
    }
  }
  double Rp[3], p_CN[3], V_inv[9], Vp[3];
  mat3_times(R_inc, p_NP, Rp);
  for (int i = 0; i < 3; ++i) p_CN[i] = p_CP[i] - Rp[i];
  identity_plus(phi, -0.5, V_inv);
  mat3_times(V_inv, p_CN, Vp);
  for (int i = 0; i < 3; ++i) twist[i] = Vp[i] / period;
  for (int i = 0; i < 3; ++i) twist[3 + i] = w[i];
}

// The saturated twist of the law into twist (zero when it cannot act); returns the reason
// (kActs or why the camera stops) and the condition number in *condition (inf when stopped).
inline int pose_law(const PoseLawParameters& p, const PoseLawInputs& in, double* twist, double* condition) {
  PoseLawSample s;
  for (int i = 0; i < 6; ++i) twist[i] = 0.0;
  const int reason = pose_law_sample(p, in, s);
  if (reason != kActs) {
    *condition = kInf;
    return reason;
  }
  if (p.exact_hold) {
    double unused[6];
    *condition = pose_law_closed_form(p, in, s, unused);
    pose_law_exact_hold(p, in, s, twist);
  } else {
    *condition = pose_law_closed_form(p, in, s, twist);
  }
  saturate_twist(twist, p.max_linear_speed, p.max_angular_speed);
  return kActs;
}

}  // namespace drake_vs_kernels
