// Python bindings of pivot::control (no logic).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "pivot/control/impedance.hpp"
#include "shape_checks.hpp"

namespace py = pybind11;

namespace pivot::bindings {

void bind_control(py::module_& m) {
  using control::Admittance;
  using control::Impedance;
  using control::ImpedanceGains;
  py::class_<ImpedanceGains>(m, "ImpedanceGains", "Diagonal M, D, K per axis")
      .def(py::init<>())
      .def_readwrite("mass", &ImpedanceGains::mass)
      .def_readwrite("damping", &ImpedanceGains::damping)
      .def_readwrite("stiffness", &ImpedanceGains::stiffness)
      .def_readwrite("max_offset_m", &ImpedanceGains::max_offset_m)
      .def("validate", &ImpedanceGains::validate);

  py::class_<Impedance>(m, "Impedance", "M e'' + D e' + K e = f - f_ref for one hand")
      .def(py::init<ImpedanceGains>(), py::arg("gains") = ImpedanceGains{})
      .def(
          "step",
          [](Impedance& self, const DoubleArray& force_error, double dt_s) {
            return self.step(to_vec3(force_error, "force_error"), dt_s);
          },
          py::arg("force_error"), py::arg("dt_s"))
      .def("reset", &Impedance::reset)
      .def_property_readonly("offset", [](const Impedance& s) { return Eigen::Vector3d(s.offset()); })
      .def_property_readonly("offset_rate",
                             [](const Impedance& s) { return Eigen::Vector3d(s.offset_rate()); })
      .def_property_readonly("gains", &Impedance::gains);

  py::class_<Admittance>(m, "Admittance", "D x' = f - f_ref")
      .def(py::init([](const DoubleArray& damping) { return Admittance(to_vec3(damping, "damping")); }),
           py::arg("damping"))
      .def(
          "velocity",
          [](const Admittance& self, const DoubleArray& force_error) {
            return self.velocity(to_vec3(force_error, "force_error"));
          },
          py::arg("force_error"))
      .def("stable_for", &Admittance::stable_for, py::arg("contact_stiffness_n_per_m"),
           py::arg("dt_s"))
      .def_property_readonly("damping", &Admittance::damping);
}

}  // namespace pivot::bindings
