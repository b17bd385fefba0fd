// The linear start of a coplanar target's pose from its normalized image points: the compiled
// twin of drake_vs/pose/linear.py (homography, homography_pose, nearest_rotation).  The DLT of
// the plane-to-image homography H ~ [r1 r2 t] (Hartley-normalized both sides), its null vector
// by SciPy's LAPACK dgesdd (full SVD, lapack.hpp's scipy_dgesdd), then Zhang's
// decomposition: the scale from the norms of the first two columns, the sign that puts the
// points in front of the camera, the nearest rotation to [r1 r2 r1 x r2] (a 3 x 3 SVD).
//
// It seeds the Gauss-Newton refinement, so it agrees with the Python path to rounding (~1e-15),
// not bit for bit.  Row-major 3 x 3 matrices; lengths in metres.
#pragma once

#include <cmath>
#include <vector>

#include "lapack.hpp"

namespace drake_vs_kernels {

// Results of homography_pose (the messages are linear.py's LinearStartError texts).
enum class HomographyStatus { kOk = 0, kCoincident = 1, kDegenerate = 2, kBehind = 3, kNoLapack = 4 };


// (R_CO, p_CO) of a coplanar target from its normalized image points xy (k x 2): ab (k x 2) the
// points' in-plane coordinates, plane_scale Hartley's factor for them, plane_basis (3 x 3, the
// columns e1 e2 e3 of the plane frame P in O) and centroid (3, in O).
inline HomographyStatus homography_pose(const double* xy, const double* ab, int k, double plane_scale,
                                        const double* plane_basis, const double* centroid, double* R_CO,
                                        double* p_CO) {
  if (!scipy_lapack().ready()) return HomographyStatus::kNoLapack;
  double mean[2] = {0.0, 0.0};
  for (int i = 0; i < k; ++i) {
    mean[0] += xy[2 * i];
    mean[1] += xy[2 * i + 1];
  }
  mean[0] /= k;
  mean[1] /= k;
  double spread = 0.0;
  for (int i = 0; i < k; ++i) {
    const double dx = xy[2 * i] - mean[0], dy = xy[2 * i + 1] - mean[1];
    spread += std::sqrt(dx * dx + dy * dy);
  }
  spread /= k;
  if (!(spread > 0.0)) return HomographyStatus::kCoincident;
  const double sx = std::sqrt(2.0) / spread, sa = plane_scale;
  const int m = 2 * k, n = 9;
  std::vector<double> A(static_cast<std::size_t>(m) * n, 0.0);  // column-major
  auto at = [&](int r, int c) -> double& { return A[static_cast<std::size_t>(c) * m + r]; };
  for (int i = 0; i < k; ++i) {
    const double a0 = ab[2 * i] * sa, a1 = ab[2 * i + 1] * sa;
    const double x = (xy[2 * i] - mean[0]) * sx, y = (xy[2 * i + 1] - mean[1]) * sx;
    const int r0 = 2 * i, r1 = 2 * i + 1;
    at(r0, 0) = a0; at(r0, 1) = a1; at(r0, 2) = 1.0;
    at(r1, 3) = a0; at(r1, 4) = a1; at(r1, 5) = 1.0;
    at(r0, 6) = -x * a0; at(r0, 7) = -x * a1; at(r0, 8) = -x * 1.0;
    at(r1, 6) = -y * a0; at(r1, 7) = -y * a1; at(r1, 8) = -y * 1.0;
  }
  const int s_count = std::min(m, n);
  std::vector<double> sigma(s_count), U(static_cast<std::size_t>(m) * m), Vt(81);
  if (scipy_dgesdd('A', m, n, A.data(), sigma.data(), U.data(), Vt.data()) != 0) return HomographyStatus::kDegenerate;
  if (!(sigma[7] > 1e-12 * sigma[0])) return HomographyStatus::kDegenerate;
  // The last right singular vector: row 8 of Vt (column-major 9 x 9: entry (8, j) at j * 9 + 8).
  double Hn[9];
  for (int j = 0; j < 9; ++j) Hn[j] = Vt[j * 9 + 8];
  for (int r = 0; r < 3; ++r) {
    Hn[3 * r] *= sa;
    Hn[3 * r + 1] *= sa;
  }
  double H[9];
  for (int c = 0; c < 3; ++c) {
    H[c] = Hn[c] / sx + mean[0] * Hn[6 + c];
    H[3 + c] = Hn[3 + c] / sx + mean[1] * Hn[6 + c];
    H[6 + c] = Hn[6 + c];
  }
  // Projective depths: positive in front of the camera.
  double depth_sum = 0.0;
  std::vector<double> depth(k);
  for (int i = 0; i < k; ++i) {
    depth[i] = ab[2 * i] * H[6] + ab[2 * i + 1] * H[7] + H[8];
    depth_sum += depth[i];
  }
  if (depth_sum < 0.0) {
    for (double& h : H) h = -h;
    for (double& d : depth) d = -d;
  }
  for (double d : depth)
    if (!(d > 0.0)) return HomographyStatus::kBehind;
  const double n1 = std::sqrt(H[0] * H[0] + H[3] * H[3] + H[6] * H[6]);
  const double n2 = std::sqrt(H[1] * H[1] + H[4] * H[4] + H[7] * H[7]);
  const double scale = 2.0 / (n1 + n2);
  double M[9];  // row-major; columns scale h1, scale h2, their cross product
  for (int r = 0; r < 3; ++r) {
    M[3 * r] = scale * H[3 * r];
    M[3 * r + 1] = scale * H[3 * r + 1];
  }
  M[2] = M[3 * 1 + 0] * M[3 * 2 + 1] - M[3 * 2 + 0] * M[3 * 1 + 1];
  M[5] = M[3 * 2 + 0] * M[3 * 0 + 1] - M[3 * 0 + 0] * M[3 * 2 + 1];
  M[8] = M[3 * 0 + 0] * M[3 * 1 + 1] - M[3 * 1 + 0] * M[3 * 0 + 1];
  // Nearest rotation: M = U S Vt, R = U Vt (U diag(1, 1, -1) Vt if det < 0).
  double a[9], s3[3], U3[9], V3t[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a[c * 3 + r] = M[3 * r + c];
  if (scipy_dgesdd('A', 3, 3, a, s3, U3, V3t) != 0) return HomographyStatus::kDegenerate;
  auto u = [&](int r, int c) { return U3[c * 3 + r]; };
  auto vt = [&](int r, int c) { return V3t[c * 3 + r]; };
  double N[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) N[3 * r + c] = u(r, 0) * vt(0, c) + u(r, 1) * vt(1, c) + u(r, 2) * vt(2, c);
  const double det = N[0] * (N[4] * N[8] - N[5] * N[7]) - N[1] * (N[3] * N[8] - N[5] * N[6]) +
                     N[2] * (N[3] * N[7] - N[4] * N[6]);
  if (det < 0.0)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) N[3 * r + c] = u(r, 0) * vt(0, c) + u(r, 1) * vt(1, c) - u(r, 2) * vt(2, c);
  // R_CO = N plane_basis^T; p_CO = scale h3 - R_CO centroid.
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      R_CO[3 * r + c] = N[3 * r] * plane_basis[3 * c] + N[3 * r + 1] * plane_basis[3 * c + 1] +
                        N[3 * r + 2] * plane_basis[3 * c + 2];
  for (int r = 0; r < 3; ++r)
    p_CO[r] = scale * H[3 * r + 2] -
              (R_CO[3 * r] * centroid[0] + R_CO[3 * r + 1] * centroid[1] + R_CO[3 * r + 2] * centroid[2]);
  return HomographyStatus::kOk;
}

}  // namespace drake_vs_kernels
