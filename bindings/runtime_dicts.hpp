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

inline std::string python_type(const py::handle& value) {
  return py::str(py::type::of(value).attr("__name__"));
}

/// `d[key]` as a number: a Python or numpy int or float (not a bool, not a string); NaN passes
/// (the tick reports it as bad sensors). TypeError naming the key otherwise.
inline double number(const py::dict& d, const char* key, const char* what) {
  const py::handle value = d[key];
  py::detail::make_caster<double> caster;
  if (py::isinstance<py::bool_>(value) || py::isinstance<py::str>(value) ||
      !caster.load(value, true)) {
    throw py::type_error(std::string("sensors: '") + key + "' expected a number (" + what +
                         "), got " + a_python_type(value));
  }
  return py::detail::cast_op<double>(caster);
}

/// `d[key]` as a flag: True/False (Python or numpy), or the integers 0 and 1.
inline bool flag(const py::dict& d, const char* key) {
  const py::handle value = d[key];
  const std::string type = python_type(value);
  if (type == "bool" || type == "bool_") {  // Python's bool, numpy's bool (bool_ before 2.0)
    return value.cast<bool>();
  }
  if (py::isinstance<py::int_>(value)) {
    const auto i = value.cast<long long>();
    if (i == 0 || i == 1) return i == 1;
  }
  throw py::type_error(std::string("sensors: '") + key + "' expected True or False, got " +
                       std::string(py::repr(value)) + " (" + a_python_type(value) + ")");
}

/// The sensors argument: a dict (TypeError naming it otherwise).
inline py::dict sensors_dict(const py::handle& sensors) {
  if (!py::isinstance<py::dict>(sensors)) {
    throw py::type_error("sensors: expected a dict of the plant's sensor samples (t, box_*, "
                         "hand1_*, hand2_*), got " + a_python_type(sensors));
  }
  return py::reinterpret_borrow<py::dict>(sensors);
}

/// `arm<i>_joint_position` (hand i's arm), when the controller drives arms: exactly the arm's
/// joint count (ValueError naming the key otherwise). NaN passes, as in every sample: the tick
/// answers it with the status bad_sensors (start() refuses it).
inline void read_joints(const py::dict& d, const runtime::Controller& controller,
                        runtime::Sensors& s) {
  for (int i = 0; i < 2; ++i) {
    const std::string key = "arm" + std::to_string(i + 1) + "_joint_position";
    const py::ssize_t n = controller.arm(i).num_joints();
    if (!d.contains(key.c_str())) {
      throw py::value_error("sensors: missing key '" + key + "' (" + std::to_string(n) +
                            " joint positions, rad): this controller drives arms");
    }
    s.joint_position[i] = to_vector(DoubleArray::ensure(d[key.c_str()]), key.c_str(), n);
  }
}

/// The plant's sensor dict. `box_*` are required unless `box_optional` (sensing mode: the
/// controller must not see the plant's ground truth, so a driver may leave them out).
inline runtime::Sensors to_sensors(const py::dict& d, bool box_optional = false) {
  runtime::Sensors s;
  if (!d.contains("t")) throw py::value_error("sensors: missing key 't' (time, s)");
  s.t_s = number(d, "t", "time, s");
  if (d.contains("sequence")) {
    const py::handle seq = d["sequence"];
    py::detail::make_caster<std::uint64_t> caster;
    if (py::isinstance<py::bool_>(seq) || !caster.load(seq, false)) {
      throw py::type_error("sensors: 'sequence' expected an integer >= 0, got " +
                           std::string(py::repr(seq)) + " (" + a_python_type(seq) + ")");
    }
    s.sequence = py::detail::cast_op<std::uint64_t>(caster);
  }
  if (!box_optional || d.contains("box_position")) {
    s.box_position = vec3(d, "box_position");
    if (!d.contains("box_quaternion")) {
      throw py::value_error("sensors: missing key 'box_quaternion'");
    }
    s.box_quaternion = to_vec4(DoubleArray::ensure(d["box_quaternion"]), "box_quaternion");
    s.box_linear_velocity = vec3(d, "box_linear_velocity");
    s.box_angular_velocity = vec3(d, "box_angular_velocity");
  }
  for (int i = 0; i < 2; ++i) {
    const std::string h = "hand" + std::to_string(i + 1) + "_";
    s.hand_position[i] = vec3(d, h + "position");
    s.hand_velocity[i] = vec3(d, h + "velocity");
    s.hand_force[i] = vec3(d, h + "force");
    const std::string contact = h + "in_contact";
    s.hand_in_contact[i] = d.contains(contact.c_str()) ? flag(d, contact.c_str()) : true;
    const std::string quat = h + "quaternion";
    if (d.contains(quat.c_str())) {
      s.hand_quaternion[i] = to_vec4(DoubleArray::ensure(d[quat.c_str()]), quat.c_str());
    }
  }
  // The cameras' newest estimate (sensing mode): vision_valid, vision_t, vision_position,
  // vision_quaternion; absent = no sample.
  if (d.contains("vision_valid") && flag(d, "vision_valid")) {
    s.vision.valid = true;
    if (!d.contains("vision_t")) throw py::value_error("sensors: 'vision_valid' needs 'vision_t'");
    s.vision.t_s = number(d, "vision_t", "the frame's time, s");
    s.vision.position = vec3(d, "vision_position");
    if (!d.contains("vision_quaternion")) {
      throw py::value_error("sensors: 'vision_valid' needs 'vision_quaternion' (x, y, z, w)");
    }
    s.vision.quaternion =
        to_vec4(DoubleArray::ensure(d["vision_quaternion"]), "vision_quaternion");
  }
  return s;
}

inline runtime::Sensors to_sensors(const py::handle& sensors,
                                   const runtime::Controller& controller) {
  const py::dict d = sensors_dict(sensors);
  runtime::Sensors s = to_sensors(d, controller.sensing());
  if (controller.sensing() && !controller.has_arms()) {
    for (int i = 1; i <= 2; ++i) {
      const std::string key = "hand" + std::to_string(i) + "_quaternion";
      if (!d.contains(key.c_str())) {
        throw py::value_error("sensors: missing key '" + key +
                              "' (the hand's orientation, x y z w): sensing mode without arms "
                              "estimates the box's turning from the hands'");
      }
    }
  }
  if (controller.has_arms()) read_joints(d, controller, s);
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
  d["sensor_sequence"] = c.sensor_sequence;
  for (int i = 0; i < 2; ++i) {
    if (c.joint_velocity[i].size() == 0) continue;
    d[("arm" + std::to_string(i + 1) + "_joint_velocity").c_str()] =
        Eigen::VectorXd(c.joint_velocity[i]);
  }
  return d;
}

}  // namespace pivot::bindings
