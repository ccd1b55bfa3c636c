// Python bindings of pivot::kinematics (no logic: argument conversion, shape checks, GIL release).
// Quaternions cross the boundary as (x, y, z, w), PyBullet's order.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <string>

#include "pivot/kinematics/arm_kinematics.hpp"
#include "shape_checks.hpp"

namespace pivot::bindings {

namespace {

using kinematics::ArmKinematics;
using kinematics::IkResult;
using kinematics::IkSettings;

Eigen::VectorXd joint_vector(const ArmKinematics& self, const DoubleArray& a, const char* name) {
  Eigen::VectorXd v = to_vector(a, name, self.num_joints());
  if (!v.allFinite()) throw py::value_error(std::string(name) + ": contains NaN or Inf");
  return v;
}

Eigen::Quaterniond quaternion_xyzw(const DoubleArray& a, const char* name) {
  const Eigen::Vector4d v = to_vec4(a, name);
  if (!v.allFinite() || v.norm() < 1e-9) {
    throw py::value_error(std::string(name) +
                          ": expected a non-zero finite quaternion (x, y, z, w)");
  }
  return Eigen::Quaterniond(v(3), v(0), v(1), v(2)).normalized();
}

py::tuple fk_tuple(ArmKinematics& self, const DoubleArray& q) {
  const Eigen::VectorXd qv = joint_vector(self, q, "q");
  Eigen::Isometry3d T;
  self.fk(qv, T);
  const Eigen::Quaterniond quat(T.linear());
  return py::make_tuple(Eigen::Vector3d(T.translation()),
                        Eigen::Vector4d(quat.x(), quat.y(), quat.z(), quat.w()));
}

std::pair<Eigen::VectorXd, IkResult> ik_full(ArmKinematics& self, const DoubleArray& p,
                                             const DoubleArray& quat, const DoubleArray& q_seed) {
  const Eigen::Vector3d position = to_vec3(p, "target_position");
  const Eigen::Quaterniond orientation = quaternion_xyzw(quat, "target_quaternion");
  const Eigen::VectorXd seed = joint_vector(self, q_seed, "q_seed");
  Eigen::VectorXd q(self.num_joints());
  IkResult r;
  {
    py::gil_scoped_release release;
    r = self.ik(position, orientation, seed, q);
  }
  return {q, r};
}

}  // namespace

void bind_kinematics(py::module_& m) {
  py::class_<IkSettings>(m, "IkSettings", "IK settings (validated by ArmKinematics / validate())")
      .def(py::init<>())
      .def_readwrite("damping", &IkSettings::damping)
      .def_readwrite("position_weight", &IkSettings::position_weight)
      .def_readwrite("orientation_weight", &IkSettings::orientation_weight)
      .def_readwrite("limit_margin", &IkSettings::limit_margin)
      .def_readwrite("min_joint_weight", &IkSettings::min_joint_weight)
      .def_readwrite("limit_gain", &IkSettings::limit_gain)
      .def_readwrite("posture_gain", &IkSettings::posture_gain)
      .def_readwrite("max_step_rad", &IkSettings::max_step_rad)
      .def_readwrite("max_iterations", &IkSettings::max_iterations)
      .def_readwrite("position_tolerance_m", &IkSettings::position_tolerance_m)
      .def_readwrite("orientation_tolerance_rad", &IkSettings::orientation_tolerance_rad)
      .def("validate", &IkSettings::validate, "Raises ValueError naming an invalid field");

  py::class_<IkResult>(m, "IkResult", "Outcome of ArmKinematics.ik_result")
      .def_readonly("ok", &IkResult::ok)
      .def_readonly("iterations", &IkResult::iterations)
      .def_readonly("position_error_m", &IkResult::position_error_m)
      .def_readonly("orientation_error_rad", &IkResult::orientation_error_rad);

  py::class_<ArmKinematics>(m, "ArmKinematics",
                            "One arm's KDL chain from a URDF: FK, velocity IK, position IK")
      .def(py::init<const std::string&, const std::string&, const std::string&, int, IkSettings>(),
           py::arg("urdf_path"), py::arg("base_link"), py::arg("tip_link"),
           py::arg("min_joints") = 1, py::arg("settings") = IkSettings{},
           "Raises ValueError for a missing or unparsable URDF, an unknown link, a chain with "
           "fewer than min_joints joints or invalid settings")
      .def_property_readonly("num_joints", &ArmKinematics::num_joints)
      .def_property_readonly("joint_names", &ArmKinematics::joint_names)
      .def_property_readonly("base_link", &ArmKinematics::base_link)
      .def_property_readonly("tip_link", &ArmKinematics::tip_link)
      .def_property_readonly(
          "joint_limits",
          [](const ArmKinematics& s) { return py::make_tuple(s.lower_limits(), s.upper_limits()); },
          "(lower, upper), each (n,), rad (or m); +-inf for continuous joints")
      .def_property_readonly("velocity_limits", &ArmKinematics::velocity_limits,
                             py::return_value_policy::copy)
      .def_property_readonly("settings", &ArmKinematics::settings, py::return_value_policy::copy)
      .def_property(
          "posture", [](const ArmKinematics& s) { return Eigen::VectorXd(s.posture()); },
          [](ArmKinematics& s, const DoubleArray& q) {
            s.set_posture(joint_vector(s, q, "posture"));
          },
          "The posture the null-space task pulls towards, (n,)")
      .def("fk", &fk_tuple, py::arg("q"),
           "Tip pose in the base link's frame: (position (3,), quaternion xyzw (4,))")
      .def(
          "jacobian",
          [](ArmKinematics& self, const DoubleArray& q) {
            Eigen::MatrixXd J(6, self.num_joints());
            self.jacobian(joint_vector(self, q, "q"), J);
            return J;
          },
          py::arg("q"), "Geometric Jacobian (6, n), rows [v; w], base frame, at the tip")
      .def(
          "velocity_ik",
          [](ArmKinematics& self, const DoubleArray& q, const DoubleArray& twist) {
            const Eigen::VectorXd qv = joint_vector(self, q, "q");
            const kinematics::Vector6d t = to_vector(twist, "twist", 6);
            Eigen::VectorXd qdot(self.num_joints());
            if (!self.velocity_ik(qv, t, qdot)) throw py::value_error("twist: contains NaN or Inf");
            return qdot;
          },
          py::arg("q"), py::arg("twist"),
          "Joint velocity (n,) for a tip twist [v; w] (6,) in the base frame (weighted damped "
          "least squares, joint-limit avoidance and posture in the null space)")
      .def(
          "ik",
          [](ArmKinematics& self, const DoubleArray& p, const DoubleArray& quat,
             const DoubleArray& q_seed) {
            const auto [q, r] = ik_full(self, p, quat, q_seed);
            return py::make_tuple(q, r.ok, r.position_error_m);
          },
          py::arg("target_position"), py::arg("target_quaternion"), py::arg("q_seed"),
          "Position IK from q_seed: (q (n,), ok, position error in m). q stays inside the limits")
      .def(
          "ik_result",
          [](ArmKinematics& self, const DoubleArray& p, const DoubleArray& quat,
             const DoubleArray& q_seed) {
            const auto [q, r] = ik_full(self, p, quat, q_seed);
            return py::make_tuple(q, r);
          },
          py::arg("target_position"), py::arg("target_quaternion"), py::arg("q_seed"),
          "Same as ik, returning (q, IkResult) with both errors and the iteration count");
}

}  // namespace pivot::bindings
