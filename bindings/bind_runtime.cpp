// Python bindings of pivot::runtime: the controller tick takes the plant's sensor dict and
// returns the command dict the plant's step() takes (conversion only).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "pivot/runtime/controller.hpp"
#include "shape_checks.hpp"

namespace py = pybind11;

namespace pivot::bindings {

namespace {
using runtime::Command;
using runtime::Controller;
using runtime::ControllerSettings;
using runtime::Sensors;

Eigen::Vector3d vec3(const py::dict& d, const std::string& key) {
  if (!d.contains(key.c_str())) throw py::value_error("sensors: missing key '" + key + "'");
  return to_vec3(DoubleArray::ensure(d[key.c_str()]), key.c_str());
}

Sensors to_sensors(const py::dict& d) {
  Sensors s;
  if (!d.contains("t")) throw py::value_error("sensors: missing key 't' (time, s)");
  s.t_s = d["t"].cast<double>();
  s.box_position = vec3(d, "box_position");
  if (!d.contains("box_quaternion")) throw py::value_error("sensors: missing key 'box_quaternion'");
  s.box_quaternion = to_vec4(DoubleArray::ensure(d["box_quaternion"]), "box_quaternion");
  s.box_linear_velocity = vec3(d, "box_linear_velocity");
  s.box_angular_velocity = vec3(d, "box_angular_velocity");
  for (int i = 0; i < 2; ++i) {
    const std::string h = "hand" + std::to_string(i + 1) + "_";
    s.hand_position[i] = vec3(d, h + "position");
    s.hand_velocity[i] = vec3(d, h + "velocity");
    s.hand_force[i] = vec3(d, h + "force");
    const std::string contact = h + "in_contact";
    s.hand_in_contact[i] = d.contains(contact.c_str()) ? d[contact.c_str()].cast<bool>() : true;
  }
  return s;
}

py::dict to_dict(const Command& c) {
  py::dict d;
  for (int i = 0; i < 2; ++i) {
    const std::string h = "hand" + std::to_string(i + 1) + "_";
    d[(h + "position").c_str()] = c.hand[i].position;
    d[(h + "velocity").c_str()] = c.hand[i].velocity;
    d[(h + "quaternion").c_str()] = c.hand[i].quaternion;
    d[(h + "force").c_str()] = c.hand[i].force;
    d[(h + "normal").c_str()] = c.hand[i].normal;
  }
  d["status"] = std::string(runtime::to_string(c.status));
  d["mode"] = std::string(graph::to_string(c.mode));
  d["node"] = c.node;
  d["pivot_vertex"] = c.pivot_vertex;
  d["steps_started"] = c.steps_started;
  d["done"] = c.done;
  d["euler_reference"] = c.euler_reference;
  d["position_reference"] = c.position_reference;
  d["qp_status"] = std::string(qp::to_string(c.qp_status));
  d["qp_iterations"] = c.qp_iterations;
  return d;
}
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
