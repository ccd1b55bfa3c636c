// Python bindings of pivot::qp (no logic: shapes are checked by DenseQp::check_shapes).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "pivot/qp/dense_qp.hpp"

namespace py = pybind11;

namespace pivot::bindings {

namespace {
using RefMat = Eigen::Ref<const Eigen::MatrixXd>;
using RefVec = Eigen::Ref<const Eigen::VectorXd>;

qp::Result solve_with(qp::DenseQp& solver, const RefMat& H, const RefVec& g, const RefMat& C,
                      const RefVec& l, const RefVec& u) {
  solver.check_shapes(H, g, C, l, u);
  {
    py::gil_scoped_release release;
    solver.solve(H, g, C, l, u);
  }
  return solver.result();
}
}  // namespace

void bind_qp(py::module_& m) {
  py::enum_<qp::Status>(m, "Status", "Outcome of a solve")
      .value("solved", qp::Status::kSolved)
      .value("max_iterations", qp::Status::kMaxIterations)
      .value("infeasible", qp::Status::kInfeasible)
      .value("bad_input", qp::Status::kBadInput)
      .value("not_solved", qp::Status::kNotSolved);

  py::class_<qp::Settings>(m, "Settings", "Solver settings")
      .def(py::init<>())
      .def_readwrite("max_iterations", &qp::Settings::max_iterations)
      .def_readwrite("primal_tol", &qp::Settings::primal_tol)
      .def_readwrite("dependency_tol", &qp::Settings::dependency_tol)
      .def_readwrite("warm_start", &qp::Settings::warm_start)
      .def_readwrite("infinity", &qp::Settings::infinity);

  py::class_<qp::Result>(m, "Result", "A solve's outcome")
      .def_readonly("status", &qp::Result::status)
      .def_readonly("x", &qp::Result::x)
      .def_readonly("multipliers", &qp::Result::multipliers)
      .def_readonly("iterations", &qp::Result::iterations)
      .def_readonly("objective", &qp::Result::objective)
      .def_readonly("active_set_size", &qp::Result::active_set_size)
      .def_readonly("warm_started", &qp::Result::warm_started)
      .def_property_readonly("message",
                             [](const qp::Result& r) {
                               if (r.status == qp::Status::kBadInput) {
                                 return std::string("bad input: ") + qp::to_string(r.input_error);
                               }
                               return std::string(qp::to_string(r.status));
                             })
      .def("__repr__", [](const qp::Result& r) {
        return std::string("<pivotcpp.qp.Result status=") + qp::to_string(r.status) +
               " iterations=" + std::to_string(r.iterations) + ">";
      });

  py::class_<qp::DenseQp>(m, "DenseQp",
                          "Dense QP solver min 1/2 x'Hx + g'x s.t. l <= Cx <= u that warm-starts "
                          "each solve from the previous active set")
      .def(py::init<Eigen::Index, Eigen::Index, qp::Settings>(), py::arg("n"), py::arg("m"),
           py::arg("settings") = qp::Settings{})
      .def("solve", &solve_with, py::arg("H"), py::arg("g"), py::arg("C"), py::arg("l"),
           py::arg("u"))
      .def("reset_warm_start", &qp::DenseQp::reset_warm_start)
      .def_property_readonly("n", &qp::DenseQp::n)
      .def_property_readonly("m", &qp::DenseQp::m);
}

}  // namespace pivot::bindings
