#pragma once
// Argument conversion shared by the bindings: numpy arrays (or anything array-like) to Eigen, with
// a ValueError naming the argument, the expected and the actual shape. No logic beyond that.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <initializer_list>
#include <string>

namespace pivot::bindings {

namespace py = pybind11;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

inline std::string shape_string(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i > 0) s += ", ";
    s += std::to_string(a.shape(i));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

inline void require_shape(const DoubleArray& a, const char* name,
                          std::initializer_list<py::ssize_t> shape) {
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  std::string expected = "(";
  py::ssize_t i = 0;
  for (py::ssize_t n : shape) {
    if (i > 0) expected += ", ";
    expected += std::to_string(n);
    if (ok && a.shape(i) != n) ok = false;
    ++i;
  }
  expected += shape.size() == 1 ? ",)" : ")";
  if (!ok) {
    throw py::value_error(std::string(name) + ": expected shape " + expected + ", got " +
                          shape_string(a));
  }
}

inline Eigen::VectorXd to_vector(const DoubleArray& a, const char* name, py::ssize_t n) {
  require_shape(a, name, {n});
  return Eigen::Map<const Eigen::VectorXd>(a.data(), n);
}

inline Eigen::Vector3d to_vec3(const DoubleArray& a, const char* name) {
  require_shape(a, name, {3});
  return Eigen::Map<const Eigen::Vector3d>(a.data());
}

inline Eigen::Vector4d to_vec4(const DoubleArray& a, const char* name) {
  require_shape(a, name, {4});
  return Eigen::Map<const Eigen::Vector4d>(a.data());
}

inline Eigen::MatrixXd to_matrix(const DoubleArray& a, const char* name, py::ssize_t rows,
                                 py::ssize_t cols) {
  require_shape(a, name, {rows, cols});
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(a.data(), rows, cols);
}

inline Eigen::Matrix3d to_mat3(const DoubleArray& a, const char* name) {
  return to_matrix(a, name, 3, 3);
}

}  // namespace pivot::bindings
