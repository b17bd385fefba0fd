// Checked access to the NumPy arrays the bindings receive (shapes named in the ValueError).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

namespace drake_vs_kernels {
namespace py_arrays {

namespace py = pybind11;

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The data of an array of `size` doubles (any shape, flattened), or a ValueError naming it.
inline const double* vector_data(const Array& a, py::ssize_t size, const char* name) {
  if (a.size() != size) {
    throw py::value_error(std::string(name) + ": expected " + std::to_string(size) + " values, got " +
                          std::to_string(a.size()));
  }
  return a.data();
}

// The storage of `out` (a writable, C-contiguous float64 array of `size`: an output's or a state's
// storage), or a ValueError naming it.
inline double* writable_data(py::array_t<double>& out, py::ssize_t size, const char* name) {
  if (out.size() != size || !out.writeable() || !(out.flags() & py::array::c_style))
    throw py::value_error(std::string(name) + ": must be a writable, contiguous array of " + std::to_string(size) +
                          " float64 values");
  return out.mutable_data();
}

inline py::array_t<double> new_vector(py::ssize_t n) { return py::array_t<double>(n); }

}  // namespace py_arrays
}  // namespace drake_vs_kernels
