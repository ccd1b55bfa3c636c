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

/// `arm<i>_joint_position` (hand i's arm), when the controller drives arms: exactly the arm's
/// joint count, finite (ValueError naming the key otherwise).
inline void read_joints(const py::dict& d, const runtime::Controller& controller,
                        runtime::Sensors& s) {
  for (int i = 0; i < 2; ++i) {
    const std::string key = "arm" + std::to_string(i + 1) + "_joint_position";
    const py::ssize_t n = controller.arm(i).num_joints();
    if (!d.contains(key.c_str())) {
      throw py::value_error("sensors: missing key '" + key + "' (" + std::to_string(n) +
                            " joint positions, rad): this controller drives arms");
    }
    const Eigen::VectorXd q = to_vector(DoubleArray::ensure(d[key.c_str()]), key.c_str(), n);
    if (!q.allFinite()) throw py::value_error("sensors: '" + key + "' contains NaN or Inf");
    s.joint_position[i] = q;
  }
}

/// The plant's sensor dict. `box_*` are required unless `box_optional` (sensing mode: the
/// controller must not see the plant's ground truth, so a driver may leave them out).
inline runtime::Sensors to_sensors(const py::dict& d, bool box_optional = false) {
  runtime::Sensors s;
  if (!d.contains("t")) throw py::value_error("sensors: missing key 't' (time, s)");
  s.t_s = d["t"].cast<double>();
  if (d.contains("sequence")) s.sequence = d["sequence"].cast<std::uint64_t>();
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
    s.hand_in_contact[i] = d.contains(contact.c_str()) ? d[contact.c_str()].cast<bool>() : true;
    const std::string quat = h + "quaternion";
    if (d.contains(quat.c_str())) {
      s.hand_quaternion[i] = to_vec4(DoubleArray::ensure(d[quat.c_str()]), quat.c_str());
    }
  }
  // The cameras' newest estimate (sensing mode): vision_valid, vision_t, vision_position,
  // vision_quaternion; absent = no sample.
  if (d.contains("vision_valid") && d["vision_valid"].cast<bool>()) {
    s.vision.valid = true;
    if (!d.contains("vision_t")) throw py::value_error("sensors: 'vision_valid' needs 'vision_t'");
    s.vision.t_s = d["vision_t"].cast<double>();
    s.vision.position = vec3(d, "vision_position");
    if (!d.contains("vision_quaternion")) {
      throw py::value_error("sensors: 'vision_valid' needs 'vision_quaternion' (x, y, z, w)");
    }
    s.vision.quaternion =
        to_vec4(DoubleArray::ensure(d["vision_quaternion"]), "vision_quaternion");
  }
  return s;
}

inline runtime::Sensors to_sensors(const py::dict& d, const runtime::Controller& controller) {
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
