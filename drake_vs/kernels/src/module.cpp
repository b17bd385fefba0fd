// Python bindings (pybind11) of the compiled per-sample numerics: drake_vs.kernels._native.
// The numerics live in the headers beside this file; this file only checks shapes, allocates
// the outputs and converts.  See drake_vs/kernels/__init__.py for the documented Python API.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <limits>
#include <string>

#include "dense.hpp"
#include "ibvs.hpp"
#include "pose.hpp"
#include "epnp.hpp"
#include "p3p.hpp"
#include "pose_refine.hpp"
#include "homography.hpp"
#include "projection.hpp"
#include "py_arrays.hpp"
#include "stop_check.hpp"

namespace py = pybind11;
namespace k = drake_vs_kernels;

void bind_dots(py::module_& m);  // dots_bindings.cpp
void bind_servo_laws(py::module_& m);  // servo_laws_bindings.cpp

using k::py_arrays::Array;
using k::py_arrays::matrix_data;
using k::py_arrays::new_vector;
using k::py_arrays::raise_lin_alg_error;
using k::py_arrays::vector_data;
using k::py_arrays::writable_data;

namespace {

class PointProjector {
 public:
  PointProjector(const Array& p_OP, const Array& pixel_jacobian, const Array& principal_point,
                 const Array& uv_centre, const Array& uv_inverse_half_size, double min_depth,
                 std::optional<Array> calibration_A, std::optional<Array> calibration_b) {
    if (p_OP.ndim() != 2 || p_OP.shape(1) != 3 || p_OP.shape(0) < 1)
      throw py::value_error("PointProjector: p_OP must be an N x 3 array of points");
    P_.p_OP.assign(p_OP.data(), p_OP.data() + p_OP.size());
    const double* K2 = matrix_data(pixel_jacobian, 2, 2, "PointProjector: pixel_jacobian");
    std::copy(K2, K2 + 4, P_.K2);
    std::copy_n(vector_data(principal_point, 2, "PointProjector: principal_point"), 2, P_.principal_point);
    std::copy_n(vector_data(uv_centre, 2, "PointProjector: uv_centre"), 2, P_.uv_centre);
    std::copy_n(vector_data(uv_inverse_half_size, 2, "PointProjector: uv_inverse_half_size"), 2,
                P_.uv_inverse_half_size);
    P_.min_depth = min_depth;
    P_.calibrated_error = calibration_A.has_value();
    if (calibration_A.has_value() != calibration_b.has_value())
      throw py::value_error("PointProjector: give both calibration_A and calibration_b, or neither");
    if (P_.calibrated_error) {
      std::copy_n(matrix_data(*calibration_A, 2, 2, "PointProjector: calibration_A"), 4, P_.A);
      std::copy_n(vector_data(*calibration_b, 2, "PointProjector: calibration_b"), 2, P_.b);
    }
  }

  py::tuple project(const Array& pose_WC, const Array& pose_WO) const {
    const py::ssize_t n = num_points();
    auto features = new_vector(2 * n), depths = new_vector(n), visible = new_vector(n);
    k::project_points(P_, vector_data(pose_WC, 7, "project: pose_WC"), vector_data(pose_WO, 7, "project: pose_WO"),
                      features.mutable_data(), depths.mutable_data(), visible.mutable_data());
    return py::make_tuple(features, depths, visible);
  }

  // The same written into `out` (4N: the features (2N), then the depths (N), then the visible flags
  // (N); an output's storage), no allocation.
  void project_into(const Array& pose_WC, const Array& pose_WO, py::array_t<double> out) const {
    const py::ssize_t n = num_points();
    double* o = writable_data(out, 4 * n, "project_into: out");
    k::project_points(P_, vector_data(pose_WC, 7, "project_into: pose_WC"), vector_data(pose_WO, 7, "project_into: pose_WO"),
                      o, o + 2 * n, o + 3 * n);
  }

  py::ssize_t num_points() const { return static_cast<py::ssize_t>(P_.p_OP.size() / 3); }

 private:
  k::ProjectionParameters P_;
};

class IbvsLaw {
 public:
  IbvsLaw(int num_points, double gain, int depth_mode, int pseudo_inverse, double damping,
          double max_linear_speed, double max_angular_speed, double constant_depth)
      : n_(num_points) {
    if (num_points < k::kMinFeatures) throw py::value_error("IbvsLaw: needs at least 3 points");
    if (depth_mode < 0 || depth_mode > 3) throw py::value_error("IbvsLaw: depth_mode must be 0..3");
    if (pseudo_inverse < 0 || pseudo_inverse > 1) throw py::value_error("IbvsLaw: pseudo_inverse must be 0 or 1");
    p_ = {gain, static_cast<k::DepthMode>(depth_mode), static_cast<k::PseudoInverseKind>(pseudo_inverse),
          damping, max_linear_speed, max_angular_speed, constant_depth};
  }

  py::tuple call(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star,
                 std::optional<Array> feature_valid) const {
    auto twist = new_vector(6);
    const double condition = law_into(s, Z, s_star, Z_star, feature_valid, twist.mutable_data());
    return py::make_tuple(twist, condition);
  }

  // The same law written into `twist_out` (a writable contiguous array of 6, e.g. a discrete
  // state's storage); returns the condition number.
  double update(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star,
                std::optional<Array> feature_valid, py::array_t<double> twist_out) const {
    double* twist = writable_data(twist_out, 6, "IbvsLaw.update: twist_out");
    return law_into(s, Z, s_star, Z_star, feature_valid, twist);
  }

  // The law on B runs at once (the batched free camera): rows b with active[b] > 0.5 of s (B x 2N),
  // Z (B x N) against one goal (s_star 2N, Z_star N) or a goal per run (B x 2N, B x N), written
  // into twists_out (B x 6) and conditions_out (B), each row the single-run law's result bit for
  // bit; a row whose matrix or error is not finite gets NaN twist and condition.  Inactive rows
  // are left as they are.
  void batch_update(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star, const Array& active,
                    py::array_t<double> twists_out, py::array_t<double> conditions_out, bool jacobi) const {
    k::IbvsLawParameters p = p_;
    p.jacobi_svd = jacobi;
    const py::ssize_t B = active.size();
    const double* a = active.data();
    const double* sd = vector_data(s, B * 2 * n_, "IbvsLaw.batch_update: s");
    const double* zd = vector_data(Z, B * n_, "IbvsLaw.batch_update: Z");
    const py::ssize_t s_stride = s_star.size() == B * 2 * n_ && B > 1 ? 2 * n_ : 0;
    const py::ssize_t z_stride = Z_star.size() == B * n_ && B > 1 ? n_ : 0;
    const double* ss0 = vector_data(s_star, s_stride ? B * 2 * n_ : 2 * n_, "IbvsLaw.batch_update: s_star");
    const double* zs0 = vector_data(Z_star, z_stride ? B * n_ : n_, "IbvsLaw.batch_update: Z_star");
    double* twists = writable_data(twists_out, B * 6, "IbvsLaw.batch_update: twists_out");
    double* conditions = writable_data(conditions_out, B, "IbvsLaw.batch_update: conditions_out");
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (py::ssize_t b = 0; b < B; ++b) {
      if (!(a[b] > 0.5)) continue;
      const double* sb = sd + b * 2 * n_;
      const double* ss = ss0 + b * s_stride;
      const double* zs = zs0 + b * z_stride;
      double* twist = twists + 6 * b;
      bool finite = true;
      for (int i = 0; i < 2 * n_; ++i) finite = finite && std::isfinite(sb[i] - ss[i]);
      try {
        if (!finite) throw k::NonFiniteMatrixError("non-finite feature error");
        conditions[b] = k::ibvs_law(n_, sb, zd + b * n_, ss, zs, nullptr, p, twist);
      } catch (const k::NonFiniteMatrixError&) {
        for (int j = 0; j < 6; ++j) twist[j] = nan;
        conditions[b] = nan;
      } catch (const k::SvdNotConvergedError& error) {
        raise_lin_alg_error(std::string("IbvsLaw.batch_update: SVD did not converge (LAPACK ") + error.what() + ")");
      }
    }
  }

  // s - s* with the rows of unusable features (feature_valid <= 0.5 or depth not finite) zeroed.
  py::array_t<double> feature_error(const Array& s, const Array& s_star, const Array& Z,
                                    std::optional<Array> feature_valid) const {
    auto e = new_vector(2 * n_);
    double* out = e.mutable_data();
    const double* a = vector_data(s, 2 * n_, "feature_error: s");
    const double* b = vector_data(s_star, 2 * n_, "feature_error: s_star");
    const double* z = vector_data(Z, n_, "feature_error: Z");
    const double* v = feature_valid ? vector_data(*feature_valid, n_, "feature_error: feature_valid") : nullptr;
    for (int i = 0; i < n_; ++i) {
      const bool usable = v == nullptr || (v[i] > 0.5 && std::isfinite(z[i]));
      out[2 * i] = usable ? a[2 * i] - b[2 * i] : 0.0;
      out[2 * i + 1] = usable ? a[2 * i + 1] - b[2 * i + 1] : 0.0;
    }
    return e;
  }

  int num_points() const { return n_; }

 private:
  // The law on checked inputs into twist (6); returns the condition number.
  double law_into(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star,
                  const std::optional<Array>& feature_valid, double* twist) const {
    const double* valid = feature_valid ? vector_data(*feature_valid, n_, "IbvsLaw: feature_valid") : nullptr;
    return guarded([&] {
      return k::ibvs_law(n_, vector_data(s, 2 * n_, "IbvsLaw: s"), vector_data(Z, n_, "IbvsLaw: Z"),
                         vector_data(s_star, 2 * n_, "IbvsLaw: s_star"), vector_data(Z_star, n_, "IbvsLaw: Z_star"),
                         valid, p_, twist);
    });
  }

 public:

  template <typename F>
  static double guarded(F f) {
    try {
      return f();
    } catch (const k::NonFiniteMatrixError&) {
      raise_lin_alg_error("IbvsLaw: the interaction matrix has a NaN or infinite entry "
                          "(a depth of 0 or a non-finite feature or depth)");
    } catch (const k::SvdNotConvergedError& error) {
      raise_lin_alg_error(std::string("SVD of the interaction matrix did not converge (LAPACK ") + error.what() + ")");
    }
  }

 private:
  int n_;
  k::IbvsLawParameters p_;
};

py::array_t<double> interaction_matrix(const Array& s, const Array& Z) {
  const py::ssize_t n = Z.size();
  const double* sd = vector_data(s, 2 * n, "interaction_matrix: s");
  py::array_t<double> L({2 * n, py::ssize_t(6)});
  double* out = L.mutable_data();
  for (py::ssize_t k = 0; k < 12 * n; ++k) out[k] = 0.0;
  for (py::ssize_t i = 0; i < n; ++i) k::add_point_rows(sd[2 * i], sd[2 * i + 1], Z.data()[i], 1.0, out + 12 * i);
  return L;
}

py::tuple pseudo_inverse_apply(const Array& L, const Array& e, bool damped, double damping, bool jacobi) {
  if (L.ndim() != 2) throw py::value_error("pseudo_inverse_apply: L must be a 2-D array");
  const int m = static_cast<int>(L.shape(0)), n = static_cast<int>(L.shape(1));
  const double* ed = vector_data(e, m, "pseudo_inverse_apply: e");
  auto x = new_vector(n);
  k::PseudoInverseResult r;
  try {
    const auto kind = damped ? k::PseudoInverseKind::kDamped : k::PseudoInverseKind::kPlain;
    r = jacobi ? k::pseudo_inverse_apply_jacobi(L.data(), m, n, ed, kind, damping, x.mutable_data())
               : k::pseudo_inverse_apply(L.data(), m, n, ed, kind, damping, x.mutable_data());
  } catch (const k::NonFiniteMatrixError&) {
    raise_lin_alg_error("pseudo_inverse_apply: L has a NaN or infinite entry");
  } catch (const k::SvdNotConvergedError& error) {
    raise_lin_alg_error(std::string("pseudo_inverse_apply: SVD did not converge (LAPACK ") + error.what() + ")");
  }
  return py::make_tuple(x, r.condition);
}

// Register SciPy's dgesdd, dgemv, ddot, dgeev and dsyevd (the `_cpointer` capsules of
// scipy.linalg._flapack.dgesdd, .dgeev, .dsyevd and scipy.linalg._fblas.dgemv, .ddot) so the kernels
// run the Python path's routines.
void use_scipy_lapack(const py::capsule& dgesdd, const py::capsule& dgemv, const py::capsule& ddot,
                      const py::capsule& dgeev, const py::capsule& dsyevd) {
  auto& routines = k::scipy_lapack();
  routines.dgesdd = reinterpret_cast<k::DgesddFunction>(PyCapsule_GetPointer(dgesdd.ptr(), PyCapsule_GetName(dgesdd.ptr())));
  routines.dgemv = reinterpret_cast<k::DgemvFunction>(PyCapsule_GetPointer(dgemv.ptr(), PyCapsule_GetName(dgemv.ptr())));
  routines.ddot = reinterpret_cast<k::DdotFunction>(PyCapsule_GetPointer(ddot.ptr(), PyCapsule_GetName(ddot.ptr())));
  routines.dgeev = reinterpret_cast<k::DgeevFunction>(PyCapsule_GetPointer(dgeev.ptr(), PyCapsule_GetName(dgeev.ptr())));
  routines.dsyevd = reinterpret_cast<k::DsyevdFunction>(PyCapsule_GetPointer(dsyevd.ptr(), PyCapsule_GetName(dsyevd.ptr())));
  if (!routines.ready()) {
    PyErr_Clear();  // PyCapsule_GetPointer's error: replaced by the message below
    routines = k::ScipyLapack{};
    throw py::value_error("use_scipy_lapack: a capsule holds no function pointer");
  }
}

// refine_pose of drake_vs/pose/refine.py: (R (3, 3), p (3,), rms, iterations, converged, reason code,
// jacobian (2k, 6), residual (2k,)); reason 0 none, 1 a point behind the camera at the start,
// 2 singular normal equations.
py::tuple refine_pose(const Array& R, const Array& p, const Array& points_O, const Array& xy_measured,
                      const Array& K2, int max_iterations, double tolerance, double min_depth,
                      double relative_cost_tolerance) {
  const py::ssize_t k = points_O.ndim() == 2 ? points_O.shape(0) : -1;
  if (k < 1) throw py::value_error("refine_pose: points_O must be a k x 3 array");
  const auto result = k::refine_pose(
      matrix_data(R, 3, 3, "refine_pose: R"), vector_data(p, 3, "refine_pose: p"),
      matrix_data(points_O, k, 3, "refine_pose: points_O"), vector_data(xy_measured, 2 * k, "refine_pose: xy_measured"),
      k, matrix_data(K2, 2, 2, "refine_pose: K2"), max_iterations, tolerance, min_depth, relative_cost_tolerance);
  py::array_t<double> R_out({py::ssize_t(3), py::ssize_t(3)});
  std::copy(result.R, result.R + 9, R_out.mutable_data());
  auto p_out = new_vector(3);
  std::copy(result.p, result.p + 3, p_out.mutable_data());
  py::object J = py::none(), r = py::none();
  if (!result.jacobian.empty()) {
    py::array_t<double> J_out({py::ssize_t(2 * k), py::ssize_t(6)});
    std::copy(result.jacobian.begin(), result.jacobian.end(), J_out.mutable_data());
    auto r_out = new_vector(2 * k);
    std::copy(result.residual.begin(), result.residual.end(), r_out.mutable_data());
    J = J_out;
    r = r_out;
  }
  return py::make_tuple(R_out, p_out, result.rms, result.iterations, result.converged, result.reason, J, r);
}

// refine_pose on m views at once (the batched pose estimate): starts R0 (m, 3, 3), p0 (m, 3), the
// views' measured points xy (m, k, 2) and pixel Jacobians K2 (m, 2, 2), one target points_O (k, 3):
// (R (m, 3, 3), p (m, 3), rms (m,), converged (m,) 0/1, reason (m,)), each view refine_pose's result.
py::tuple refine_pose_batch(const Array& R0, const Array& p0, const Array& points_O, const Array& xy, const Array& K2,
                            int max_iterations, double tolerance, double min_depth, double relative_cost_tolerance) {
  const py::ssize_t k = points_O.ndim() == 2 ? points_O.shape(0) : -1;
  if (k < 1) throw py::value_error("refine_pose_batch: points_O must be a k x 3 array");
  const py::ssize_t m = p0.ndim() == 2 ? p0.shape(0) : -1;
  if (m < 0 || p0.shape(1) != 3) throw py::value_error("refine_pose_batch: p0 must be an m x 3 array");
  const double* R0d = vector_data(R0, 9 * m, "refine_pose_batch: R0");
  const double* xyd = vector_data(xy, 2 * k * m, "refine_pose_batch: xy");
  const double* K2d = vector_data(K2, 4 * m, "refine_pose_batch: K2");
  const double* P = matrix_data(points_O, k, 3, "refine_pose_batch: points_O");
  py::array_t<double> R({m, py::ssize_t(3), py::ssize_t(3)}), p({m, py::ssize_t(3)});
  auto rms = new_vector(m), converged = new_vector(m);
  py::array_t<int> reason(m);
  for (py::ssize_t i = 0; i < m; ++i) {
    const auto result = k::refine_pose(R0d + 9 * i, p0.data() + 3 * i, P, xyd + 2 * k * i, static_cast<int>(k),
                                       K2d + 4 * i, max_iterations, tolerance, min_depth, relative_cost_tolerance);
    std::copy(result.R, result.R + 9, R.mutable_data() + 9 * i);
    std::copy(result.p, result.p + 3, p.mutable_data() + 3 * i);
    rms.mutable_data()[i] = result.rms;
    converged.mutable_data()[i] = result.converged ? 1.0 : 0.0;
    reason.mutable_data()[i] = result.reason;
  }
  return py::make_tuple(R, p, rms, converged, reason);
}

// ranked_starts of drake_vs/pose/p3p.py: (R (m, 3, 3), p (m, 3), cost (m,), behind) of the P3P
// solutions of the triples (T, 3) of points_O (k, 3) keeping every point in front, best first.
py::tuple p3p_ranked_starts(const Array& points_O, const py::array_t<int, py::array::c_style | py::array::forcecast>& triples,
                            const Array& xy, const Array& K2, int count, double min_depth) {
  const py::ssize_t k = points_O.ndim() == 2 ? points_O.shape(0) : -1;
  if (k < 3) throw py::value_error("p3p_ranked_starts: points_O must be a k x 3 array, k >= 3");
  if (triples.ndim() != 2 || triples.shape(1) != 3) throw py::value_error("p3p_ranked_starts: triples must be T x 3");
  if (!k::scipy_lapack().ready()) throw py::value_error("p3p_ranked_starts: needs SciPy's LAPACK (use_scipy_lapack)");
  const int* t = triples.data();
  for (py::ssize_t i = 0; i < triples.size(); ++i)
    if (t[i] < 0 || t[i] >= k) throw py::value_error("p3p_ranked_starts: a triple's index is not a point");
  double behind;
  const auto starts = k::p3p::ranked_starts(
      matrix_data(points_O, k, 3, "p3p_ranked_starts: points_O"), static_cast<int>(k), t,
      static_cast<int>(triples.shape(0)), matrix_data(xy, k, 2, "p3p_ranked_starts: xy"),
      matrix_data(K2, 2, 2, "p3p_ranked_starts: K2"), count, min_depth, &behind);
  const py::ssize_t m = static_cast<py::ssize_t>(starts.size());
  py::array_t<double> R({m, py::ssize_t(3), py::ssize_t(3)}), p({m, py::ssize_t(3)});
  auto cost = new_vector(m);
  for (py::ssize_t i = 0; i < m; ++i) {
    std::copy(starts[i].R, starts[i].R + 9, R.mutable_data() + 9 * i);
    std::copy(starts[i].p, starts[i].p + 3, p.mutable_data() + 3 * i);
    cost.mutable_data()[i] = starts[i].cost;
  }
  return py::make_tuple(R, p, cost, behind);
}

// epnp_pose of drake_vs/pose/linear.py: (status, R_CO (3, 3), p_CO (3,)); status 0 ok, 1 LAPACK
// failed, 2 a rank-deficient sub-system, 3 no candidate with the points in front.
py::tuple epnp_pose(const Array& points_O, const Array& alphas, const Array& control_distances, const Array& xy) {
  const py::ssize_t k = points_O.ndim() == 2 ? points_O.shape(0) : -1;
  if (k < 4) throw py::value_error("epnp_pose: points_O must be a k x 3 array, k >= 4");
  if (!k::scipy_lapack().ready()) throw py::value_error("epnp_pose: needs SciPy's LAPACK (use_scipy_lapack)");
  py::array_t<double> R({py::ssize_t(3), py::ssize_t(3)});
  auto p = new_vector(3);
  const auto status = k::epnp::epnp_pose(
      matrix_data(points_O, k, 3, "epnp_pose: points_O"), matrix_data(alphas, k, 4, "epnp_pose: alphas"),
      vector_data(control_distances, 6, "epnp_pose: control_distances"), static_cast<int>(k),
      matrix_data(xy, k, 2, "epnp_pose: xy"), R.mutable_data(), p.mutable_data());
  return py::make_tuple(static_cast<int>(status), R, p);
}

// homography_pose of drake_vs/pose/linear.py: (status, R_CO (3, 3), p_CO (3,)); status 0 ok,
// 1 coincident points, 2 degenerate homography, 3 a point behind the camera, 4 no LAPACK.
py::tuple homography_pose(const Array& xy, const Array& plane_coordinates, double plane_scale,
                          const Array& plane_basis, const Array& centroid) {
  const py::ssize_t k = xy.ndim() == 2 ? xy.shape(0) : -1;
  if (k < 1) throw py::value_error("homography_pose: xy must be a k x 2 array");
  py::array_t<double> R({py::ssize_t(3), py::ssize_t(3)});
  auto p = new_vector(3);
  const auto status = k::homography_pose(
      matrix_data(xy, k, 2, "homography_pose: xy"), matrix_data(plane_coordinates, k, 2, "homography_pose: plane_coordinates"),
      static_cast<int>(k), plane_scale, matrix_data(plane_basis, 3, 3, "homography_pose: plane_basis"),
      vector_data(centroid, 3, "homography_pose: centroid"), R.mutable_data(), p.mutable_data());
  return py::make_tuple(static_cast<int>(status), R, p);
}

py::tuple se3_exp_increment(const Array& twist, double dt) {
  auto q = new_vector(4), p = new_vector(3);
  k::se3_exp_increment(vector_data(twist, 6, "se3_exp_increment: twist"), dt, q.mutable_data(), p.mutable_data());
  return py::make_tuple(q, p);
}

py::array_t<double> compose_pose_with_increment(const Array& pose_WA, const Array& q_AB, const Array& p_AB) {
  auto out = new_vector(7);
  k::compose_pose_with_increment(vector_data(pose_WA, 7, "compose_pose_with_increment: pose_WA"),
                                 vector_data(q_AB, 4, "compose_pose_with_increment: q_AB"),
                                 vector_data(p_AB, 3, "compose_pose_with_increment: p_AB"), out.mutable_data());
  return out;
}

py::array_t<double> held_pose_at(const Array& held, const Array& twist, double t) {
  auto out = new_vector(7);
  k::held_pose_at(vector_data(held, 8, "held_pose_at: held"), vector_data(twist, 6, "held_pose_at: twist"), t,
                  out.mutable_data());
  return out;
}

// The same into `out` (a writable, C-contiguous float64 array of 7: an output's storage).
void held_pose_at_into(const Array& held, const Array& twist, double t, py::array_t<double> out) {
  double* pose = writable_data(out, 7, "held_pose_at_into: out");
  k::held_pose_at(vector_data(held, 8, "held_pose_at_into: held"), vector_data(twist, 6, "held_pose_at_into: twist"),
                  t, pose);
}

py::array_t<double> saturate_twist(const Array& twist, double max_linear, double max_angular) {
  auto out = new_vector(6);
  std::copy_n(vector_data(twist, 6, "saturate_twist: twist"), 6, out.mutable_data());
  k::saturate_twist(out.mutable_data(), max_linear, max_angular);
  return out;
}

py::tuple relative_rotation_and_position(const Array& pose_WA, const Array& pose_WB) {
  py::array_t<double> R({3, 3});
  auto p = new_vector(3);
  k::relative_rotation_and_position(vector_data(pose_WA, 7, "relative_rotation_and_position: pose_WA"),
                                    vector_data(pose_WB, 7, "relative_rotation_and_position: pose_WB"),
                                    R.mutable_data(), p.mutable_data());
  return py::make_tuple(R, p);
}

class StopCheck {
 public:
  StopCheck(int num_points, double tolerance, double max_depth, double local_minimum_factor2,
            bool check_local_minimum, bool stop_on_loss, double singular_condition)
      : n_(num_points),
        p_{tolerance, max_depth, local_minimum_factor2, check_local_minimum, stop_on_loss, singular_condition} {}

  // max_depth (m), if given, replaces the constructor's bound for this call (a per-run parameter).
  // law_error (a law's own error, any size) and pose_valid (1), if given, add those checks.
  py::tuple check(const Array& s, const Array& s_star, const Array& Z, const Array& visible, const Array& twist,
                  double condition, std::optional<double> max_depth, std::optional<Array> law_error,
                  std::optional<Array> pose_valid) const {
    k::StopCheckParameters p = p_;
    if (max_depth) p.max_depth = *max_depth;
    const k::StopCheckResult r = k::stop_check(
        n_, vector_data(s, 2 * n_, "StopCheck: s"), vector_data(s_star, 2 * n_, "StopCheck: s_star"),
        vector_data(Z, n_, "StopCheck: Z"), vector_data(visible, n_, "StopCheck: visible"),
        vector_data(twist, 6, "StopCheck: twist"), condition, p, law_error ? law_error->data() : nullptr,
        law_error ? static_cast<int>(law_error->size()) : 0,
        pose_valid ? vector_data(*pose_valid, 1, "StopCheck: pose_valid") : nullptr);
    return py::make_tuple(r.code, r.error2, r.twist2, r.depth_max, r.deepest, r.visible_count);
  }

 private:
  int n_;
  k::StopCheckParameters p_;
};

}  // namespace

PYBIND11_MODULE(_native, m) {
  m.doc() = "Compiled per-sample numerics of drake_vs (see drake_vs.kernels).";
  // Bumped with every change of the bindings' API; drake_vs.kernels.API_VERSION must match it (an
  // extension built from other sources is then not used).
  m.attr("API_VERSION") = 6;
  bind_dots(m);
  bind_servo_laws(m);
  py::class_<PointProjector>(m, "PointProjector")
      .def(py::init<const Array&, const Array&, const Array&, const Array&, const Array&, double,
                    std::optional<Array>, std::optional<Array>>(),
           py::arg("p_OP"), py::arg("pixel_jacobian"), py::arg("principal_point"), py::arg("uv_centre"),
           py::arg("uv_inverse_half_size"), py::arg("min_depth"), py::arg("calibration_A") = py::none(),
           py::arg("calibration_b") = py::none())
      .def("project", &PointProjector::project, py::arg("pose_WC"), py::arg("pose_WO"))
      .def("project_into", &PointProjector::project_into, py::arg("pose_WC"), py::arg("pose_WO"), py::arg("out"))
      .def_property_readonly("num_points", &PointProjector::num_points);
  py::class_<IbvsLaw>(m, "IbvsLaw")
      .def(py::init<int, double, int, int, double, double, double, double>(), py::arg("num_points"),
           py::arg("gain"), py::arg("depth_mode"), py::arg("pseudo_inverse"), py::arg("damping"),
           py::arg("max_linear_speed"), py::arg("max_angular_speed"), py::arg("constant_depth"))
      .def("__call__", &IbvsLaw::call, py::arg("s"), py::arg("Z"), py::arg("s_star"), py::arg("Z_star"),
           py::arg("feature_valid") = py::none())
      .def("update", &IbvsLaw::update, py::arg("s"), py::arg("Z"), py::arg("s_star"), py::arg("Z_star"),
           py::arg("feature_valid"), py::arg("twist_out"))
      .def("batch_update", &IbvsLaw::batch_update, py::arg("s"), py::arg("Z"), py::arg("s_star"),
           py::arg("Z_star"), py::arg("active"), py::arg("twists_out"), py::arg("conditions_out"),
           py::arg("jacobi") = false)
      .def("feature_error", &IbvsLaw::feature_error, py::arg("s"), py::arg("s_star"), py::arg("Z"),
           py::arg("feature_valid") = py::none())
      .def_property_readonly("num_points", &IbvsLaw::num_points);
  py::class_<StopCheck>(m, "StopCheck")
      .def(py::init<int, double, double, double, bool, bool, double>(), py::arg("num_points"),
           py::arg("tolerance"), py::arg("max_depth"), py::arg("local_minimum_factor2"),
           py::arg("check_local_minimum"), py::arg("stop_on_loss"), py::arg("singular_condition"))
      .def("check", &StopCheck::check, py::arg("s"), py::arg("s_star"), py::arg("Z"), py::arg("visible"),
           py::arg("twist"), py::arg("condition"), py::arg("max_depth") = py::none(),
           py::arg("law_error") = py::none(), py::arg("pose_valid") = py::none());
  m.def("last_jacobi_sweeps", [] { return k::last_sweep_count(); },
        "Sweeps of the last one-sided Jacobi SVD in this thread (diagnostics).");
  m.def("interaction_matrix", &interaction_matrix, py::arg("s"), py::arg("Z"));
  m.def("use_scipy_lapack", &use_scipy_lapack, py::arg("dgesdd"), py::arg("dgemv"), py::arg("ddot"), py::arg("dgeev"),
        py::arg("dsyevd"),
        "Run the kernels' LAPACK and BLAS through SciPy's dgesdd, dgemv, ddot, dgeev and dsyevd (f2py `_cpointer` capsules).");
  m.def("uses_scipy_lapack", [] { return k::scipy_lapack().ready(); },
        "Whether the pseudo-inverse runs through SciPy's LAPACK (else the Jacobi SVD).");
  m.def("pseudo_inverse_apply", &pseudo_inverse_apply, py::arg("L"), py::arg("e"), py::arg("damped"),
        py::arg("damping"), py::arg("jacobi") = false);
  m.def("saturate_twist", &saturate_twist, py::arg("twist"), py::arg("max_linear_speed"),
        py::arg("max_angular_speed"));
  m.def("refine_pose", &refine_pose, py::arg("R"), py::arg("p"), py::arg("points_O"), py::arg("xy_measured"),
        py::arg("K2"), py::arg("max_iterations"), py::arg("tolerance"), py::arg("min_depth"),
        py::arg("relative_cost_tolerance"));
  m.def("refine_pose_batch", &refine_pose_batch, py::arg("R0"), py::arg("p0"), py::arg("points_O"), py::arg("xy"),
        py::arg("K2"), py::arg("max_iterations"), py::arg("tolerance"), py::arg("min_depth"),
        py::arg("relative_cost_tolerance"));
  m.def("p3p_ranked_starts", &p3p_ranked_starts, py::arg("points_O"), py::arg("triples"), py::arg("xy"), py::arg("K2"),
        py::arg("count"), py::arg("min_depth"));
  m.def("epnp_pose", &epnp_pose, py::arg("points_O"), py::arg("alphas"), py::arg("control_distances"), py::arg("xy"));
  m.def("homography_pose", &homography_pose, py::arg("xy"), py::arg("plane_coordinates"), py::arg("plane_scale"),
        py::arg("plane_basis"), py::arg("centroid"));
  m.def("se3_exp_increment", &se3_exp_increment, py::arg("twist"), py::arg("dt"));
  m.def("compose_pose_with_increment", &compose_pose_with_increment, py::arg("pose_WA"), py::arg("q_AB"),
        py::arg("p_AB"));
  m.def("held_pose_at", &held_pose_at, py::arg("held"), py::arg("twist"), py::arg("t"));
  m.def("held_pose_at_into", &held_pose_at_into, py::arg("held"), py::arg("twist"), py::arg("t"),
        py::arg("out").noconvert());
  m.def("relative_rotation_and_position", &relative_rotation_and_position, py::arg("pose_WA"),
        py::arg("pose_WB"));
}
