// Python bindings of the pose-based laws and the relative pose (pose_laws.hpp):
// drake_vs.kernels._native.PoseLaw, relative_pose_vector, relative_pose_vector_into.
// Shapes are checked here; the numerics are in pose_laws.hpp.  See drake_vs/kernels/__init__.py.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "pose_laws.hpp"
#include "py_arrays.hpp"

namespace py = pybind11;
namespace k = drake_vs_kernels;
using k::py_arrays::Array;
using k::py_arrays::new_vector;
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
    const k::PoseLawInputs in = inputs(features, desired_features, valid, pose_CO, pose_valid, desired_pose_CO);
    k::PoseLawSample s;
    if (k::pose_law_sample(p_, in, s) != k::kActs) {
      for (int i = 0; i < 6; ++i) e[i] = 0.0;
      return;
    }
    k::pose_law_error(p_, in, s, e);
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

}  // namespace

void bind_pose_laws(py::module_& m) {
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
      .def_property_readonly("num_points", &PoseLaw::num_points);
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
