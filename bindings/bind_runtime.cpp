// Python bindings of pivot::runtime: the controller tick takes the plant's sensor dict and
// returns the command dict the plant's step() takes (conversion only).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "pivot/runtime/controller.hpp"
#include "runtime_dicts.hpp"
#include "shape_checks.hpp"

namespace py = pybind11;

namespace pivot::bindings {

namespace {
using runtime::Command;
using runtime::Controller;
using runtime::ControllerSettings;
using runtime::Sensors;

}  // namespace

void bind_runtime(py::module_& m) {
  py::class_<ControllerSettings>(m, "ControllerSettings", "Everything the controller needs")
      .def(py::init<>())
      .def_property(
          "box_size_m", [](const ControllerSettings& s) { return s.box_size_m; },
          [](ControllerSettings& s, const DoubleArray& v) { s.box_size_m = to_vec3(v, "box_size_m"); })
      .def_readwrite("box_mass_kg", &ControllerSettings::box_mass_kg)
      .def_readwrite("contact_ahead_m", &ControllerSettings::contact_ahead_m)
      .def_readwrite("contact_height_m", &ControllerSettings::contact_height_m)
      .def_readwrite("ball_radius_m", &ControllerSettings::ball_radius_m)
      .def_readwrite("min_squeeze_n", &ControllerSettings::min_squeeze_n)
      .def_readwrite("mpc", &ControllerSettings::mpc)
      .def_readwrite("graph", &ControllerSettings::graph)
      .def_readwrite("impedance", &ControllerSettings::impedance)
      .def_readwrite("period_s", &ControllerSettings::period_s)
      .def("validate", &ControllerSettings::validate);

  py::class_<Controller>(m, "Controller",
                         "The controller tick: sensors -> graph -> MPC -> impedance -> commands")
      .def(py::init<const ControllerSettings&>(), py::arg("settings"))
      .def(
          "start",
          [](Controller& self, const py::dict& sensors, const graph::WalkTarget& target) {
            self.start(to_sensors(sensors), target);
          },
          py::arg("sensors"), py::arg("target"))
      .def(
          "tick",
          [](Controller& self, const py::dict& sensors) {
            const Sensors s = to_sensors(sensors);
            Command c;
            {
              py::gil_scoped_release release;
              self.tick(s, c);
            }
            return to_dict(c);
          },
          py::arg("sensors"),
          "One tick: the plant's sensor dict in, the plant's command dict out (plus status keys)")
      .def_property_readonly(
          "walker", [](Controller& self) -> graph::Walker& { return self.walker(); },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "mpc", [](const Controller& self) -> const mpc::PivotMpc& { return self.mpc(); },
          py::return_value_policy::reference_internal)
      .def_property_readonly("state", [](const Controller& self) { return mpc::Vector6d(self.state()); })
      .def(
          "contact_point_body",
          [](const Controller& self, int i) {
            if (i < 0 || i > 1) throw py::value_error("hand index must be 0 or 1");
            return Eigen::Vector3d(self.contact(i).point_body);
          },
          py::arg("hand"));
}

}  // namespace pivot::bindings
