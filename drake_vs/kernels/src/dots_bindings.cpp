// Python bindings of the compiled dot tracker (dots.hpp): drake_vs.kernels._native.DotTracker.
// Shapes are checked here; the numerics are in dots.hpp.  See drake_vs/kernels/__init__.py.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "dots.hpp"

namespace py = pybind11;
namespace kd = drake_vs_kernels::dots;

namespace {

using Bytes = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;
using Floats = py::array_t<float, py::array::c_style | py::array::forcecast>;
using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Longs = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;

kd::ImageView image_view(const Bytes& image) {
  if (image.ndim() != 3 || image.shape(2) < 3)
    throw py::value_error("DotTracker: image must be an H x W x 3 or H x W x 4 uint8 array");
  return kd::ImageView{image.data(), static_cast<long>(image.shape(0)), static_cast<long>(image.shape(1)),
                       static_cast<long>(image.shape(2))};
}

class PyDotTracker {
 public:
  PyDotTracker(const Floats& projection, double min_saturation, double min_value, double cos_tolerance,
               int prefilter, double min_area, double max_area, int edge_band, int border_margin,
               int merge_distance, double max_area_change)
      : tracker_(make(projection, min_saturation, min_value, cos_tolerance, prefilter, min_area, max_area, edge_band,
                      border_margin, merge_distance, max_area_change)) {}

  int num_dots() const { return tracker_.num_dots(); }

  // (centroids (N, 2), areas (N,), tracked (N,) bool); untracked dots hold NaN.
  py::tuple track(const Bytes& image, const Longs& windows, const Doubles& previous_areas) {
    const kd::ImageView im = image_view(image);
    const py::ssize_t n = tracker_.num_dots();
    if (windows.ndim() != 2 || windows.shape(0) != n || windows.shape(1) != 4)
      throw py::value_error("DotTracker.track: windows must be an N x 4 array (r0, r1, c0, c1)");
    if (previous_areas.size() != n) throw py::value_error("DotTracker.track: previous_areas must hold N values");
    py::array_t<double> centroids({n, py::ssize_t(2)});
    py::array_t<double> areas(n);
    py::array_t<bool> tracked(n);
    auto C = centroids.mutable_unchecked<2>();
    auto A = areas.mutable_unchecked<1>();
    auto T = tracked.mutable_unchecked<1>();
    auto Wd = windows.unchecked<2>();
    const double* prev = previous_areas.data();
    for (py::ssize_t k = 0; k < n; ++k) {
      const long r0 = std::max<long>(Wd(k, 0), 0), r1 = std::min<long>(Wd(k, 1), im.H);
      const long c0 = std::max<long>(Wd(k, 2), 0), c1 = std::min<long>(Wd(k, 3), im.W);
      const kd::DotResult res = tracker_.track(im, static_cast<int>(k), r0, r1, c0, c1, prev[k]);
      const double nan = std::numeric_limits<double>::quiet_NaN();
      C(k, 0) = res.tracked ? res.u : nan;
      C(k, 1) = res.tracked ? res.v : nan;
      A(k) = res.tracked ? res.area : nan;
      T(k) = res.tracked;
    }
    return py::make_tuple(centroids, areas, tracked);
  }

  // Colour labels (h, w) int8 of a whole (h, w, 3|4) uint8 image (for tests).
  py::array_t<std::int8_t> classify(const Bytes& image) const {
    const kd::ImageView im = image_view(image);
    py::array_t<std::int8_t> out({static_cast<py::ssize_t>(im.H), static_cast<py::ssize_t>(im.W)});
    tracker_.classify(im, 0, im.H, 0, im.W, out.mutable_data());
    return out;
  }

 private:
  static kd::DotTracker make(const Floats& projection, double min_saturation, double min_value,
                             double cos_tolerance, int prefilter, double min_area, double max_area, int edge_band,
                             int border_margin, int merge_distance, double max_area_change) {
    if (projection.ndim() != 2 || projection.shape(0) != 3 || projection.shape(1) < 3 ||
        projection.shape(1) > 2 + 127)
      throw py::value_error("DotTracker: projection must be a 3 x (2 + N) float32 array, 1 <= N <= 127");
    kd::TrackerParams p;
    p.min_saturation = static_cast<float>(min_saturation);
    p.min_value = static_cast<float>(min_value);
    p.cos_tolerance = static_cast<float>(cos_tolerance);
    p.prefilter = prefilter;
    p.min_area = min_area;
    p.max_area = max_area;
    p.edge_band = edge_band;
    p.border_margin = border_margin;
    p.merge_distance = merge_distance;
    p.max_area_change = max_area_change;
    const int n = static_cast<int>(projection.shape(1)) - 2;
    return kd::DotTracker(std::vector<float>(projection.data(), projection.data() + projection.size()), n, p);
  }

  kd::DotTracker tracker_;
};

}  // namespace

void bind_dots(py::module_& m) {
  m.def("dot_tracker_supported", &kd::tracker_supported,
        "Whether this CPU runs the compiled DotTracker (FMA on x86-64).");
  py::class_<PyDotTracker>(m, "DotTracker")
      .def(py::init<const Floats&, double, double, double, int, double, double, int, int, int, double>(),
           py::arg("projection"), py::arg("min_saturation"), py::arg("min_value"), py::arg("cos_tolerance"),
           py::arg("prefilter"), py::arg("min_area"), py::arg("max_area"), py::arg("edge_band"),
           py::arg("border_margin"), py::arg("merge_distance"), py::arg("max_area_change"))
      .def("track", &PyDotTracker::track, py::arg("image"), py::arg("windows"), py::arg("previous_areas"))
      .def("classify", &PyDotTracker::classify, py::arg("image"))
      .def_property_readonly("num_dots", &PyDotTracker::num_dots);
}
