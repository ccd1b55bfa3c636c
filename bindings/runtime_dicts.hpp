#pragma once
// Conversion between the plant's dictionaries and the controller's Sensors / Command (shared by
// bind_runtime.cpp and bind_realtime.cpp; conversion only, no logic).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "pivot/runtime/controller.hpp"
#include "shape_checks.hpp"

namespace pivot::bindings {

namespace py = pybind11;

inline Eigen::Vector3d vec3(const py::dict& d, const std::string& key) {
  if (!d.contains(key.c_str())) throw py::value_error("sensors: missing key '" + key + "'");
  return to_vec3(DoubleArray::ensure(d[key.c_str()]), key.c_str());
}

inline runtime::Sensors to_sensors(const py::dict& d) {
  runtime::Sensors s;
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

inline py::dict to_dict(const runtime::Command& c) {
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

}  // namespace pivot::bindings
