// Python bindings of the compiled dot tracker (dots.hpp): drake_vs.kernels._native.DotTracker.
// Shapes are checked here; the numerics are in dots.hpp.  See drake_vs/kernels/__init__.py.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <limits>
#include <string>
#include <vector>

#include "dots.hpp"

namespace py = pybind11;
namespace kd = drake_vs_kernels::dots;

namespace {

using Floats = py::array_t<float, py::array::c_style | py::array::forcecast>;
using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Longs = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;

// A uint8 (H, W, C >= 3) array at any strides, read in place (a non-contiguous view, e.g. the
// RGB channels of an RGBA frame, is not copied).
kd::ImageView image_view(const py::array& image) {
  if (image.ndim() != 3 || image.shape(2) < 3 || !py::isinstance<py::array_t<std::uint8_t>>(image))
    throw py::value_error("DotTracker: image must be an H x W x 3 or H x W x 4 uint8 array");
  return kd::ImageView{static_cast<const std::uint8_t*>(image.data()), static_cast<long>(image.shape(0)),
                       static_cast<long>(image.shape(1)), static_cast<long>(image.shape(2)),
                       static_cast<long>(image.strides(0)), static_cast<long>(image.strides(1)),
                       static_cast<long>(image.strides(2))};
}

class PyDotTracker {
 public:
  PyDotTracker(const Floats& projection, double min_saturation, double min_value, double cos_tolerance,
               int prefilter, double min_area, double max_area, int edge_band, int border_margin,
               int merge_distance, double max_area_change, double window_radius_factor, double window_margin)
      : tracker_(make(projection, min_saturation, min_value, cos_tolerance, prefilter, min_area, max_area, edge_band,
                      border_margin, merge_distance, max_area_change, window_radius_factor, window_margin)) {}

  int num_dots() const { return tracker_.num_dots(); }

  // (centroids (N, 2), areas (N,), tracked (N,) bool); untracked dots hold NaN.
  py::tuple track(const py::array& image, const Longs& windows, const Doubles& previous_areas) {
    const kd::ImageView im = image_view(image);
    const py::ssize_t n = tracker_.num_dots();
    if (windows.ndim() != 2 || windows.shape(0) != n || windows.shape(1) != 4)
      throw py::value_error("DotTracker.track: windows must be an N x 4 array (r0, r1, c0, c1)");
    if (previous_areas.size() != n) throw py::value_error("DotTracker.track: previous_areas must hold N values");
    auto Wd = windows.unchecked<2>();
    const double* prev = previous_areas.data();
    return run(n, [&](py::ssize_t k) {
      const long r0 = std::max<long>(Wd(k, 0), 0), r1 = std::min<long>(Wd(k, 1), im.H);
      const long c0 = std::max<long>(Wd(k, 2), 0), c1 = std::min<long>(Wd(k, 3), im.W);
      long next[4];
      if (k + 1 < n)
        for (int j = 0; j < 4; ++j) next[j] = static_cast<long>(Wd(k + 1, j));
      return tracker_.track(im, static_cast<int>(k), r0, r1, c0, c1, prev[k], k + 1 < n ? next : nullptr);
    });
  }

  // track() in the windows dots.py's tracking_windows gives dots valid at the previous frame
  // with these centroids (N, 2) and areas (N,) (a dot whose window is not finite: not tracked);
  // None, tracking nothing, when the image's middle row is uniform (its pixels' RGB all equal
  // to the first pixel's: dots.py's check_image decides whether the image is).
  py::object track_previous(const py::array& image, const Doubles& previous_centroids,
                            const Doubles& previous_areas) {
    const kd::ImageView im = image_view(image);
    if (im.H == 0 || im.W == 0 || kd::row_is_uniform(im, im.H / 2)) return py::none();
    const py::ssize_t n = tracker_.num_dots();
    if (previous_centroids.ndim() != 2 || previous_centroids.shape(0) != n || previous_centroids.shape(1) != 2)
      throw py::value_error("DotTracker.track_previous: previous_centroids must be an N x 2 array (u, v)");
    if (previous_areas.size() != n)
      throw py::value_error("DotTracker.track_previous: previous_areas must hold N values");
    const double* uv = previous_centroids.data();
    const double* prev = previous_areas.data();
    std::vector<long> w(static_cast<size_t>(4 * n));
    std::vector<char> ok(static_cast<size_t>(n));
    for (py::ssize_t k = 0; k < n; ++k) ok[k] = tracker_.window(uv[2 * k], uv[2 * k + 1], prev[k], im.H, im.W, &w[4 * k]);
    return run(n, [&](py::ssize_t k) {
      if (!ok[k]) return kd::DotResult{};
      const long* next = k + 1 < n && ok[k + 1] ? &w[4 * (k + 1)] : nullptr;
      return tracker_.track(im, static_cast<int>(k), w[4 * k], w[4 * k + 1], w[4 * k + 2], w[4 * k + 3], prev[k], next);
    });
  }

  // tracking_windows (N, 4) int64 of dots valid at the previous frame (for tests); rows of -1
  // where the window is not finite.
  py::array_t<std::int64_t> windows(const Doubles& previous_centroids, const Doubles& previous_areas, long H,
                                    long W) const {
    const py::ssize_t n = previous_areas.size();
    if (previous_centroids.size() != 2 * n) throw py::value_error("DotTracker.windows: need N x 2 centroids");
    py::array_t<std::int64_t> out({n, py::ssize_t(4)});
    auto O = out.mutable_unchecked<2>();
    for (py::ssize_t k = 0; k < n; ++k) {
      long w[4] = {-1, -1, -1, -1};
      tracker_.window(previous_centroids.data()[2 * k], previous_centroids.data()[2 * k + 1], previous_areas.data()[k],
                      H, W, w) ;
      for (int j = 0; j < 4; ++j) O(k, j) = w[j];
    }
    return out;
  }

  // Colour labels (h, w) int8 of a whole (h, w, 3|4) uint8 image (for tests).
  py::array_t<std::int8_t> classify(const py::array& image) {
    const kd::ImageView im = image_view(image);
    py::array_t<std::int8_t> out({static_cast<py::ssize_t>(im.H), static_cast<py::ssize_t>(im.W)});
    tracker_.classify(im, 0, im.H, 0, im.W, out.mutable_data());
    return out;
  }

 private:
  template <class TrackOne>
  static py::tuple run(py::ssize_t n, TrackOne track_one) {
    py::array_t<double> centroids({n, py::ssize_t(2)});
    py::array_t<double> areas(n);
    py::array_t<bool> tracked(n);
    double* C = centroids.mutable_data();
    double* A = areas.mutable_data();
    bool* T = tracked.mutable_data();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (py::ssize_t k = 0; k < n; ++k) {
      const kd::DotResult res = track_one(k);
      C[2 * k] = res.tracked ? res.u : nan;
      C[2 * k + 1] = res.tracked ? res.v : nan;
      A[k] = res.tracked ? res.area : nan;
      T[k] = res.tracked;
    }
    return py::make_tuple(centroids, areas, tracked);
  }

  static kd::DotTracker make(const Floats& projection, double min_saturation, double min_value,
                             double cos_tolerance, int prefilter, double min_area, double max_area, int edge_band,
                             int border_margin, int merge_distance, double max_area_change,
                             double window_radius_factor, double window_margin) {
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
    p.window_radius_factor = window_radius_factor;
    p.window_margin = window_margin;
    if (p.reach() > kd::DotTracker::max_reach)
      throw py::value_error("DotTracker: merge_distance and edge_band + 2 must be at most 254");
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
      .def(py::init<const Floats&, double, double, double, int, double, double, int, int, int, double, double,
                    double>(),
           py::arg("projection"), py::arg("min_saturation"), py::arg("min_value"), py::arg("cos_tolerance"),
           py::arg("prefilter"), py::arg("min_area"), py::arg("max_area"), py::arg("edge_band"),
           py::arg("border_margin"), py::arg("merge_distance"), py::arg("max_area_change"),
           py::arg("window_radius_factor"), py::arg("window_margin"))
      .def("track", &PyDotTracker::track, py::arg("image"), py::arg("windows"), py::arg("previous_areas"))
      .def("track_previous", &PyDotTracker::track_previous, py::arg("image"), py::arg("previous_centroids"),
           py::arg("previous_areas"))
      .def("windows", &PyDotTracker::windows, py::arg("previous_centroids"), py::arg("previous_areas"),
           py::arg("H"), py::arg("W"))
      .def("classify", &PyDotTracker::classify, py::arg("image"))
      .def_property_readonly("num_dots", &PyDotTracker::num_dots);
}
