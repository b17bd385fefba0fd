// Python bindings of the pose-based and partitioned laws and the relative pose (pose_laws.hpp,
// partitioned_law.hpp): drake_vs.kernels._native.PoseLaw, PartitionedLaw, relative_pose_vector,
// relative_pose_vector_into.  Shapes are checked here; the numerics are in the headers.  See
// drake_vs/kernels/__init__.py.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <vector>

#include "partitioned_law.hpp"
#include "pose_laws.hpp"
#include "py_arrays.hpp"

namespace py = pybind11;
namespace k = drake_vs_kernels;
using k::py_arrays::Array;
using k::py_arrays::new_vector;
using k::py_arrays::raise_lin_alg_error;
using k::py_arrays::vector_data;
using k::py_arrays::writable_data;

namespace {

class PoseLaw {
 public:
  PoseLaw(int num_points, int kind, double gain, int depth_mode, double constant_depth, double max_linear_speed,
          double max_angular_speed, bool exact_hold, double period, const Array& p_OP, int reference_index)
      : n_(num_points) {
    if (kind < 0 || kind > 2) throw py::value_error("PoseLaw: kind must be 0 (pbvs camera_in_desired), "
                                                    "1 (pbvs target_in_camera) or 2 (hybrid)");
    if (depth_mode < 0 || depth_mode > 3) throw py::value_error("PoseLaw: depth_mode must be 0..3");
    const auto law = static_cast<k::PoseLawKind>(kind);
    const auto mode = static_cast<k::DepthMode>(depth_mode);
    if (law != k::PoseLawKind::kHybrid && mode != k::DepthMode::kCurrent && mode != k::DepthMode::kDesired)
      throw py::value_error("PoseLaw: the pbvs closed form has depth modes current and desired only");
    if (exact_hold && !(period > 0.0 && mode == k::DepthMode::kCurrent))
      throw py::value_error("PoseLaw: the exact hold needs a period > 0 and depth mode current");
    if (reference_index >= num_points) throw py::value_error("PoseLaw: reference_index is not a target point");
    p_.kind = law;
    p_.gain = gain;
    p_.depth_mode = mode;
    p_.constant_depth = constant_depth;
    p_.max_linear_speed = max_linear_speed;
    p_.max_angular_speed = max_angular_speed;
    p_.exact_hold = exact_hold;
    p_.period = period;
    std::copy_n(vector_data(p_OP, 3, "PoseLaw: p_OP"), 3, p_.p_OP);
    p_.reference_index = reference_index;
  }

  // (twist (6,), condition, reason code): the saturated twist, zero when the law cannot act.
  py::tuple call(const Array& features, const Array& desired_features, std::optional<Array> valid,
                 const Array& pose_CO, std::optional<Array> pose_valid, const Array& desired_pose_CO) const {
    auto twist = new_vector(6);
    double condition;
    const int reason = k::pose_law(p_, inputs(features, desired_features, valid, pose_CO, pose_valid, desired_pose_CO),
                                   twist.mutable_data(), &condition);
    return py::make_tuple(twist, condition, reason);
  }

  // The same twist into twist_out (the sampled controller's state); returns the condition.
  double update(const Array& features, const Array& desired_features, std::optional<Array> valid,
                const Array& pose_CO, std::optional<Array> pose_valid, const Array& desired_pose_CO,
                py::array_t<double> twist_out) const {
    double* twist = writable_data(twist_out, 6, "PoseLaw.update: twist_out");
    double condition;
    k::pose_law(p_, inputs(features, desired_features, valid, pose_CO, pose_valid, desired_pose_CO), twist,
                &condition);
    return condition;
  }

  // The law's error e (6) into out; zeros when the law cannot act.
  void error_into(const Array& features, const Array& desired_features, std::optional<Array> valid,
                  const Array& pose_CO, std::optional<Array> pose_valid, const Array& desired_pose_CO,
                  py::array_t<double> out) const {
    double* e = writable_data(out, 6, "PoseLaw.error_into: out");
    k::pose_law_feature_error(p_, inputs(features, desired_features, valid, pose_CO, pose_valid, desired_pose_CO), e);
  }

  // The law on B runs at once (the batched free camera): rows b with active[b] > 0.5 of poses_CO
  // (B x 7), pose_valid (B) and desired_poses_CO (B x 7), written into twists_out (B x 6),
  // conditions_out (B) and errors_out (B x 6), each row the single run's law bit for bit.  Inactive
  // rows are left as they are.  Not for a hybrid law whose reference point is a target point (it
  // reads that point's image features).
  void batch_update(const Array& poses_CO, const Array& pose_valid, const Array& desired_poses_CO, const Array& active,
                    py::array_t<double> twists_out, py::array_t<double> conditions_out,
                    py::array_t<double> errors_out) const {
    if (p_.reference_index >= 0)
      throw py::value_error("PoseLaw.batch_update: a hybrid reference point that is a target point reads its image "
                            "features: not batched");
    const py::ssize_t B = active.size();
    const double* a = active.data();
    const double* poses = vector_data(poses_CO, 7 * B, "PoseLaw.batch_update: poses_CO");
    const double* flags = vector_data(pose_valid, B, "PoseLaw.batch_update: pose_valid");
    const double* desired = vector_data(desired_poses_CO, 7 * B, "PoseLaw.batch_update: desired_poses_CO");
    double* twists = writable_data(twists_out, 6 * B, "PoseLaw.batch_update: twists_out");
    double* conditions = writable_data(conditions_out, B, "PoseLaw.batch_update: conditions_out");
    double* errors = writable_data(errors_out, 6 * B, "PoseLaw.batch_update: errors_out");
    const std::vector<double> no_features(2 * n_, 0.0);
    for (py::ssize_t b = 0; b < B; ++b) {
      if (!(a[b] > 0.5)) continue;
      k::PoseLawInputs in{no_features.data(), no_features.data(), nullptr, poses + 7 * b, desired + 7 * b,
                          flags[b] > 0.5};
      k::pose_law(p_, in, twists + 6 * b, conditions + b);
      k::pose_law_feature_error(p_, in, errors + 6 * b);
    }
  }

  int num_points() const { return n_; }

 private:
  k::PoseLawInputs inputs(const Array& features, const Array& desired_features, const std::optional<Array>& valid,
                          const Array& pose_CO, const std::optional<Array>& pose_valid,
                          const Array& desired_pose_CO) const {
    k::PoseLawInputs in;
    in.features = vector_data(features, 2 * n_, "PoseLaw: features");
    in.desired_features = vector_data(desired_features, 2 * n_, "PoseLaw: desired_features");
    in.valid = valid ? vector_data(*valid, n_, "PoseLaw: feature_valid") : nullptr;
    in.pose_CO = vector_data(pose_CO, 7, "PoseLaw: pose_CO");
    in.pose_DO = vector_data(desired_pose_CO, 7, "PoseLaw: desired_pose_CO");
    in.pose_valid = !pose_valid || vector_data(*pose_valid, 1, "PoseLaw: pose_valid")[0] > 0.5;
    return in;
  }

  int n_;
  k::PoseLawParameters p_;
};

class PartitionedLaw {
 public:
  PartitionedLaw(int num_points, double gain, double gain_wz, double gain_vz, int depth_mode, double constant_depth,
                 int pseudo_inverse, double damping, double max_linear_speed, double max_angular_speed)
      : n_(num_points) {
    if (num_points < k::kMinFeatures) throw py::value_error("PartitionedLaw: needs at least 3 points");
    if (depth_mode < 0 || depth_mode > 3) throw py::value_error("PartitionedLaw: depth_mode must be 0..3");
    if (pseudo_inverse < 0 || pseudo_inverse > 1)
      throw py::value_error("PartitionedLaw: pseudo_inverse must be 0 or 1");
    if (!k::scipy_lapack().ready())
      throw py::value_error("PartitionedLaw: needs SciPy's LAPACK and BLAS (use_scipy_lapack)");
    p_ = {gain, gain_wz, gain_vz, static_cast<k::DepthMode>(depth_mode), constant_depth,
          static_cast<k::PseudoInverseKind>(pseudo_inverse), damping, max_linear_speed, max_angular_speed};
  }

  // (twist (6,), condition, reason code)
  py::tuple call(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star,
                 std::optional<Array> feature_valid) const {
    auto twist = new_vector(6);
    double condition;
    const int reason = law_into(s, Z, s_star, Z_star, feature_valid, twist.mutable_data(), &condition);
    return py::make_tuple(twist, condition, reason);
  }

  double update(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star,
                std::optional<Array> feature_valid, py::array_t<double> twist_out) const {
    double condition;
    law_into(s, Z, s_star, Z_star, feature_valid, writable_data(twist_out, 6, "PartitionedLaw.update: twist_out"),
             &condition);
    return condition;
  }

  void error_into(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star,
                  std::optional<Array> feature_valid, py::array_t<double> out) const {
    k::partitioned_error(n_, vector_data(s, 2 * n_, "PartitionedLaw: s"), vector_data(Z, n_, "PartitionedLaw: Z"),
                         vector_data(s_star, 2 * n_, "PartitionedLaw: s_star"),
                         vector_data(Z_star, n_, "PartitionedLaw: Z_star"), valid_data(feature_valid),
                         writable_data(out, 2 * n_ + 2, "PartitionedLaw.error_into: out"));
  }

  int num_points() const { return n_; }

 private:
  const double* valid_data(const std::optional<Array>& feature_valid) const {
    return feature_valid ? vector_data(*feature_valid, n_, "PartitionedLaw: feature_valid") : nullptr;
  }

  int law_into(const Array& s, const Array& Z, const Array& s_star, const Array& Z_star,
               const std::optional<Array>& feature_valid, double* twist, double* condition) const {
    try {
      return k::partitioned_law(n_, vector_data(s, 2 * n_, "PartitionedLaw: s"),
                                vector_data(Z, n_, "PartitionedLaw: Z"),
                                vector_data(s_star, 2 * n_, "PartitionedLaw: s_star"),
                                vector_data(Z_star, n_, "PartitionedLaw: Z_star"), valid_data(feature_valid), p_,
                                twist, condition);
    } catch (const k::NonFiniteMatrixError&) {
      raise_lin_alg_error("PartitionedLaw: the interaction matrix has a NaN or infinite entry");
    } catch (const k::SvdNotConvergedError& error) {
      raise_lin_alg_error(std::string("SVD of the interaction matrix did not converge (LAPACK ") + error.what() + ")");
    }
  }

  int n_;
  k::PartitionedLawParameters p_;
};

}  // namespace

void bind_servo_laws(py::module_& m) {
  py::class_<PoseLaw>(m, "PoseLaw")
      .def(py::init<int, int, double, int, double, double, double, bool, double, const Array&, int>(),
           py::arg("num_points"), py::arg("kind"), py::arg("gain"), py::arg("depth_mode"), py::arg("constant_depth"),
           py::arg("max_linear_speed"), py::arg("max_angular_speed"), py::arg("exact_hold"), py::arg("period"),
           py::arg("p_OP"), py::arg("reference_index"))
      .def("__call__", &PoseLaw::call, py::arg("features"), py::arg("desired_features"), py::arg("feature_valid"),
           py::arg("pose_CO"), py::arg("pose_valid"), py::arg("desired_pose_CO"))
      .def("update", &PoseLaw::update, py::arg("features"), py::arg("desired_features"), py::arg("feature_valid"),
           py::arg("pose_CO"), py::arg("pose_valid"), py::arg("desired_pose_CO"), py::arg("twist_out"))
      .def("error_into", &PoseLaw::error_into, py::arg("features"), py::arg("desired_features"),
           py::arg("feature_valid"), py::arg("pose_CO"), py::arg("pose_valid"), py::arg("desired_pose_CO"),
           py::arg("out"))
      .def("batch_update", &PoseLaw::batch_update, py::arg("poses_CO"), py::arg("pose_valid"),
           py::arg("desired_poses_CO"), py::arg("active"), py::arg("twists_out"), py::arg("conditions_out"),
           py::arg("errors_out"))
      .def_property_readonly("num_points", &PoseLaw::num_points);
  py::class_<PartitionedLaw>(m, "PartitionedLaw")
      .def(py::init<int, double, double, double, int, double, int, double, double, double>(), py::arg("num_points"),
           py::arg("gain"), py::arg("gain_wz"), py::arg("gain_vz"), py::arg("depth_mode"), py::arg("constant_depth"),
           py::arg("pseudo_inverse"), py::arg("damping"), py::arg("max_linear_speed"), py::arg("max_angular_speed"))
      .def("__call__", &PartitionedLaw::call, py::arg("s"), py::arg("Z"), py::arg("s_star"), py::arg("Z_star"),
           py::arg("feature_valid"))
      .def("update", &PartitionedLaw::update, py::arg("s"), py::arg("Z"), py::arg("s_star"), py::arg("Z_star"),
           py::arg("feature_valid"), py::arg("twist_out"))
      .def("error_into", &PartitionedLaw::error_into, py::arg("s"), py::arg("Z"), py::arg("s_star"),
           py::arg("Z_star"), py::arg("feature_valid"), py::arg("out"))
      .def_property_readonly("num_points", &PartitionedLaw::num_points);
  m.def(
      "relative_pose_vector",
      [](const Array& pose_WC, const Array& pose_WO) {
        auto out = new_vector(7);
        k::relative_pose_vector(vector_data(pose_WC, 7, "relative_pose_vector: pose_WC"),
                                vector_data(pose_WO, 7, "relative_pose_vector: pose_WO"), out.mutable_data());
        return out;
      },
      py::arg("pose_WC"), py::arg("pose_WO"));
  m.def(
      "relative_pose_vector_into",
      [](const Array& pose_WC, const Array& pose_WO, py::array_t<double> out) {
        k::relative_pose_vector(vector_data(pose_WC, 7, "relative_pose_vector_into: pose_WC"),
                                vector_data(pose_WO, 7, "relative_pose_vector_into: pose_WO"),
                                writable_data(out, 7, "relative_pose_vector_into: out"));
      },
      py::arg("pose_WC"), py::arg("pose_WO"), py::arg("out"));
}
