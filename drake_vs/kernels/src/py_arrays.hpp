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

inline const double* matrix_data(const Array& a, py::ssize_t rows, py::ssize_t cols, const char* name) {
  if (a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != cols) {
    std::string shape;
    for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
    throw py::value_error(std::string(name) + ": expected shape (" + std::to_string(rows) + ", " +
                          std::to_string(cols) + "), got (" + shape + ")");
  }
  return a.data();
}

inline py::array_t<double> new_vector(py::ssize_t n) { return py::array_t<double>(n); }

// numpy.linalg.LinAlgError (a ValueError), what the Python path's LAPACK call raises on NaN.
[[noreturn]] inline void raise_lin_alg_error(const std::string& message) {
  py::object error = py::module_::import("numpy.linalg").attr("LinAlgError");
  PyErr_SetString(error.ptr(), message.c_str());
  throw py::error_already_set();
}

}  // namespace py_arrays
}  // namespace drake_vs_kernels
