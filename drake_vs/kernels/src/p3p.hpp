// The P3P starts of the pose estimate (drake_vs/pose/p3p.py): for every triple of a target's points
// and every root of its Grunert quartic, the pose that puts the triangle exactly on its image rays,
// scored by the pixel reprojection cost over all the points.  Model points in metres in O, image
// points normalized (x = X/Z, y = Y/Z in C), 3 x 3 matrices row-major.
//
// The formulas follow the Python path (the quartic's roots are its companion matrix's eigenvalues,
// by SciPy's dgeev where the Python path calls NumPy's eigvals); the starts agree with the Python
// ones to about 1e-12, not bit for bit: they are starts, refined by Gauss-Newton.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "lapack.hpp"
#include "rotation.hpp"  // cross3

namespace drake_vs_kernels {
namespace p3p {

// The orthonormal frame (columns e1, e2, e3; row-major F) of a triangle with edges d1 = P2 - P1,
// d2 = P3 - P1: e1 along d1, e3 along d1 x d2, e2 = e3 x e1.
inline void triangle_frame(const double* d1, const double* d2, double* F) {
  double e1[3] = {d1[0], d1[1], d1[2]}, e3[3], e2[3];
  cross3(d1, d2, e3);
  const double n1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  const double n3 = std::sqrt(e3[0] * e3[0] + e3[1] * e3[1] + e3[2] * e3[2]);
  for (int i = 0; i < 3; ++i) { e1[i] /= n1; e3[i] /= n3; }
  cross3(e3, e1, e2);
  for (int i = 0; i < 3; ++i) { F[3 * i] = e1[i]; F[3 * i + 1] = e2[i]; F[3 * i + 2] = e3[i]; }
}

// The real parts of the 4 roots of A4 v^4 + A3 v^3 + A2 v^2 + A1 v + A0: the eigenvalues of its
// companion matrix (SciPy's dgeev, as NumPy's eigvals in the Python path); all 0 when the monic
// form is not finite or LAPACK fails (as the Python path's zeroed companion matrix).
inline void quartic_roots(const double* A, double* v) {
  double companion[16] = {0.0};  // column-major: first row -A[1..4] / A[0], ones below the diagonal
  bool finite = true;
  for (int j = 0; j < 4; ++j) {
    companion[4 * j] = A[j + 1] / -A[0];
    finite = finite && std::isfinite(companion[4 * j]);
  }
  for (int j = 0; j < 3; ++j) companion[4 * j + j + 1] = 1.0;
  double wi[4];
  if (!finite || scipy_eigenvalues(4, companion, v, wi) != 0)
    for (int i = 0; i < 4; ++i) v[i] = 0.0;
}

struct Start {
  double R[9];
  double p[3];
  double cost;  // px^2
};

// The solutions of the triples (T x 3 indices into the k points) that keep every point in front
// (Z > min_depth), ranked by cost (at most `count`), and in *behind the lowest cost of those that
// put a point behind the camera (inf if none): drake_vs.pose.p3p.ranked_starts.
inline std::vector<Start> ranked_starts(const double* P, int k, const int* triples, int T, const double* xy,
                                        const double* K2, int count, double min_depth, double* behind) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> bearings(3 * k);
  for (int i = 0; i < k; ++i) {
    const double x = xy[2 * i], y = xy[2 * i + 1];
    const double n = std::sqrt(x * x + y * y + 1.0);
    bearings[3 * i] = x / n;
    bearings[3 * i + 1] = y / n;
    bearings[3 * i + 2] = 1.0 / n;
  }
  std::vector<Start> front;
  *behind = inf;
  std::vector<double> local(3 * k);
  for (int t = 0; t < T; ++t) {
    const int i1 = triples[3 * t], i2 = triples[3 * t + 1], i3 = triples[3 * t + 2];
    const double* P1 = P + 3 * i1;
    const double* P2 = P + 3 * i2;
    const double* P3 = P + 3 * i3;
    double a2 = 0.0, b2 = 0.0, c2 = 0.0;
    for (int d = 0; d < 3; ++d) {
      a2 += (P2[d] - P3[d]) * (P2[d] - P3[d]);
      b2 += (P1[d] - P3[d]) * (P1[d] - P3[d]);
      c2 += (P1[d] - P2[d]) * (P1[d] - P2[d]);
    }
    const double amc = (a2 - c2) / b2, apc = (a2 + c2) / b2, a_b = a2 / b2, c_b = c2 / b2;
    // The triangle in O: its frame F_O, centroid c_O, and every point in that frame from c_O.
    double F_O[9], d1[3], d2[3], c_O[3];
    for (int d = 0; d < 3; ++d) {
      d1[d] = P2[d] - P1[d];
      d2[d] = P3[d] - P1[d];
      c_O[d] = (P1[d] + P2[d] + P3[d]) / 3.0;
    }
    triangle_frame(d1, d2, F_O);
    for (int i = 0; i < k; ++i)
      for (int r = 0; r < 3; ++r) {
        double sum = 0.0;
        for (int d = 0; d < 3; ++d) sum += F_O[3 * d + r] * (P[3 * i + d] - c_O[d]);
        local[3 * i + r] = sum;
      }
    const double* j1 = bearings.data() + 3 * i1;
    const double* j2 = bearings.data() + 3 * i2;
    const double* j3 = bearings.data() + 3 * i3;
    const double ca = j2[0] * j3[0] + j2[1] * j3[1] + j2[2] * j3[2];
    const double cb = j1[0] * j3[0] + j1[1] * j3[1] + j1[2] * j3[2];
    const double cg = j1[0] * j2[0] + j1[1] * j2[1] + j1[2] * j2[2];
    // Grunert's quartic A4 v^4 + ... + A0 in v = s3 / s1.
    const double A[5] = {
        (amc - 1.0) * (amc - 1.0) - 4.0 * c_b * ca * ca,
        4.0 * amc * (1.0 - amc) * cb - 4.0 * (1.0 - apc) * ca * cg + 8.0 * c_b * ca * ca * cb,
        2.0 * (amc * amc - 1.0) + 4.0 * amc * amc * cb * cb + 4.0 * (1.0 - c_b) * ca * ca - 8.0 * apc * ca * cb * cg +
            4.0 * (1.0 - a_b) * cg * cg,
        -4.0 * amc * (1.0 + amc) * cb + 8.0 * a_b * cg * cg * cb - 4.0 * (1.0 - apc) * ca * cg,
        (1.0 + amc) * (1.0 + amc) - 4.0 * a_b * cg * cg};
    double roots[4];
    quartic_roots(A, roots);
    for (int r = 0; r < 4; ++r) {
      const double v = roots[r];
      const double u = (((amc - 1.0) * v - 2.0 * amc * cb) * v + (amc + 1.0)) / (2.0 * (cg - v * ca));
      const double s1 = std::sqrt(b2 / ((v - 2.0 * cb) * v + 1.0));
      if (!(s1 < inf && std::abs(u) < inf)) continue;
      double q1[3], q2[3], q3[3], e1[3], e2[3], F_C[9], c_C[3];
      for (int d = 0; d < 3; ++d) {
        q1[d] = s1 * j1[d];
        q2[d] = s1 * u * j2[d];
        q3[d] = s1 * v * j3[d];
        e1[d] = q2[d] - q1[d];
        e2[d] = q3[d] - q1[d];
        c_C[d] = (q1[d] + q2[d] + q3[d]) * (1.0 / 3.0);
      }
      triangle_frame(e1, e2, F_C);
      bool in_front = true, defined = true;
      double cost = 0.0;
      for (int i = 0; i < k; ++i) {
        double pc[3];
        for (int row = 0; row < 3; ++row)
          pc[row] = F_C[3 * row] * local[3 * i] + F_C[3 * row + 1] * local[3 * i + 1] +
                    F_C[3 * row + 2] * local[3 * i + 2] + c_C[row];
        in_front = in_front && pc[2] > min_depth;
        defined = defined && std::abs(pc[2]) > min_depth;
        const double ex = pc[0] / pc[2] - xy[2 * i], ey = pc[1] / pc[2] - xy[2 * i + 1];
        const double du = K2[0] * ex + K2[1] * ey, dv = K2[2] * ex + K2[3] * ey;
        cost += du * du + dv * dv;
      }
      if (!defined || !std::isfinite(cost)) continue;
      if (!in_front) {
        *behind = std::min(*behind, cost);
        continue;
      }
      Start start;
      start.cost = cost;
      for (int row = 0; row < 3; ++row)
        for (int col = 0; col < 3; ++col)
          start.R[3 * row + col] = F_C[3 * row] * F_O[3 * col] + F_C[3 * row + 1] * F_O[3 * col + 1] +
                                   F_C[3 * row + 2] * F_O[3 * col + 2];
      for (int row = 0; row < 3; ++row)
        start.p[row] = c_C[row] - (start.R[3 * row] * c_O[0] + start.R[3 * row + 1] * c_O[1] +
                                   start.R[3 * row + 2] * c_O[2]);
      front.push_back(start);
    }
  }
  std::stable_sort(front.begin(), front.end(), [](const Start& a, const Start& b) { return a.cost < b.cost; });
  if (static_cast<int>(front.size()) > count) front.resize(count);
  return front;
}

}  // namespace p3p
}  // namespace drake_vs_kernels
