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
using runtime::ArmSettings;

py::dict timings_dict(const runtime::TickTimings& t) {
  py::dict d;
  d["graph_s"] = t.graph_s;
  d["mpc_s"] = t.mpc_s;
  d["impedance_s"] = t.impedance_s;
  d["ik_s"] = t.ik_s;
  d["total_s"] = t.total_s;
  return d;
}

}  // namespace

void bind_runtime(py::module_& m) {
  py::enum_<runtime::StateSource>(m, "StateSource", "Where the controller's box state comes from")
      .value("plant", runtime::StateSource::kPlant)
      .value("sensing", runtime::StateSource::kSensing);

  py::class_<runtime::SensingSettings>(
      m, "SensingSettings", "Sensing mode: the estimator's filters and the detection thresholds")
      .def(py::init<>())
      .def_readwrite("source", &runtime::SensingSettings::source)
      .def_readwrite("vision_max_age_s", &runtime::SensingSettings::vision_max_age_s)
      .def_readwrite("omega_filter_s", &runtime::SensingSettings::omega_filter_s)
      .def_readwrite("force_filter_s", &runtime::SensingSettings::force_filter_s)
      .def_readwrite("level_at_start", &runtime::SensingSettings::level_at_start)
      .def_readwrite("vision_blend_s", &runtime::SensingSettings::vision_blend_s)
      .def_readwrite("vision_snap_rad", &runtime::SensingSettings::vision_snap_rad)
      .def_readwrite("vision_confirm_rad", &runtime::SensingSettings::vision_confirm_rad)
      .def_readwrite("innovation_threshold_rad",
                     &runtime::SensingSettings::innovation_threshold_rad)
      .def_readwrite("force_residual_threshold_n",
                     &runtime::SensingSettings::force_residual_threshold_n)
      .def_readwrite("force_difference_threshold_n",
                     &runtime::SensingSettings::force_difference_threshold_n)
      .def_readwrite("load_adapt_s", &runtime::SensingSettings::load_adapt_s)
      .def_readwrite("contact_track_s", &runtime::SensingSettings::contact_track_s)
      .def_readwrite("load_track_s", &runtime::SensingSettings::load_track_s)
      .def("validate", &runtime::SensingSettings::validate);

  py::class_<ArmSettings>(m, "ArmSettings",
                          "The arm layer: hand commands -> joint velocities by velocity IK")
      .def(py::init<>())
      .def_readwrite("enabled", &ArmSettings::enabled)
      .def_readwrite("urdf_path", &ArmSettings::urdf_path)
      .def_readwrite("base_link", &ArmSettings::base_link)
      .def_property(
          "tip_link",
          [](const ArmSettings& s) { return py::make_tuple(s.tip_link[0], s.tip_link[1]); },
          [](ArmSettings& s, const std::pair<std::string, std::string>& tips) {
            s.tip_link[0] = tips.first;
            s.tip_link[1] = tips.second;
          },
          "(hand 1's tip link, hand 2's tip link)")
      .def_readwrite("min_joints", &ArmSettings::min_joints)
      .def_property(
          "base_position_world", [](const ArmSettings& s) { return s.base_position_world; },
          [](ArmSettings& s, const DoubleArray& v) {
            s.base_position_world = to_vec3(v, "base_position_world");
          })
      .def_property(
          "base_quaternion_world", [](const ArmSettings& s) { return s.base_quaternion_world; },
          [](ArmSettings& s, const DoubleArray& v) {
            s.base_quaternion_world = to_vec4(v, "base_quaternion_world");
          },
          "(x, y, z, w)")
      .def_readwrite("position_gain", &ArmSettings::position_gain)
      .def_readwrite("normal_damping", &ArmSettings::normal_damping)
      .def_readwrite("orientation_gain", &ArmSettings::orientation_gain)
      .def_readwrite("velocity_limit_fraction", &ArmSettings::velocity_limit_fraction)
      .def_readwrite("ik", &ArmSettings::ik)
      .def("validate", &ArmSettings::validate);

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
      .def_readwrite("normal_hold_band_m", &ControllerSettings::normal_hold_band_m)
      .def_readwrite("velocity_from_mpc_output", &ControllerSettings::velocity_from_mpc_output,
                     "the hands' feed-forward velocity from the MPC's output equation (True) or "
                     "the reference's angular velocity (False)")
      .def_readwrite("mpc", &ControllerSettings::mpc)
      .def_readwrite("graph", &ControllerSettings::graph)
      .def_readwrite("impedance", &ControllerSettings::impedance)
      .def_readwrite("period_s", &ControllerSettings::period_s)
      .def_readwrite("blind_coast_s", &ControllerSettings::blind_coast_s)
      .def_readwrite("blind_settle_s", &ControllerSettings::blind_settle_s)
      .def_readwrite("arms", &ControllerSettings::arms)
      .def_readwrite("sensing", &ControllerSettings::sensing)
      .def("validate", &ControllerSettings::validate);

  py::class_<Controller>(m, "Controller",
                         "The controller tick: sensors -> graph -> MPC -> impedance -> commands")
      .def(py::init<const ControllerSettings&>(), py::arg("settings"))
      .def(
          "start",
          [](Controller& self, const py::object& sensors, const graph::WalkTarget& target) {
            self.start(to_sensors(sensors, self), target);
          },
          py::arg("sensors"), py::arg("target"))
      .def(
          "tick",
          [](Controller& self, const py::object& sensors) {
            const Sensors s = to_sensors(sensors, self);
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
      .def_property_readonly("has_arms", &Controller::has_arms)
      .def_property_readonly("sensing", &Controller::sensing)
      .def_property_readonly(
          "estimate",
          [](const Controller& self) {
            py::dict d;
            d["box_position"] = self.box_position();
            d["box_quaternion"] = self.box_quaternion();
            d["box_angular_velocity"] = self.box_angular_velocity();
            const runtime::StateEstimator& e = self.estimator();
            d["vision_fresh"] = e.vision_fresh();
            d["vision_age_s"] = e.vision_age_s();
            d["innovation_rad"] = e.innovation_rad();
            d["vision_error_rad"] = self.vision_error_rad();
            d["force_residual_n"] = e.force_residual_n();
            d["force_difference_n"] = e.force_difference_n();
            d["learnt_load_n"] = Eigen::Vector2d(self.learnt_load_n(0), self.learnt_load_n(1));
            Eigen::Matrix<double, 2, 3, Eigen::RowMajor> contacts;
            contacts.row(0) = self.contact(0).point_body.transpose();
            contacts.row(1) = self.contact(1).point_body.transpose();
            d["contact_points_body"] = contacts;
            return d;
          },
          "The box state the last tick used (plant or estimate) and the estimator's evidence")
      .def_property_readonly(
          "last_timings", [](const Controller& self) { return timings_dict(self.last_timings()); },
          "Wall time of the last tick's parts, seconds: graph, mpc, impedance, ik, total")
      .def_property_readonly("state", [](const Controller& self) { return mpc::Vector6d(self.state()); })
      .def_property_readonly(
          "faults",
          [](const Controller& self) {
            const runtime::FaultCounters& f = self.faults();
            py::dict d;
            d["bad_sensor_ticks"] = f.bad_sensor_ticks;
            d["postponed_s"] = f.postponed_s;
            d["qp_failures"] = f.qp_failures;
            d["qp_failure_onsets"] = f.qp_failure_onsets;
            d["last_qp_failure"] = std::string(qp::to_string(f.last_qp_failure));
            return d;
          },
          "Faults met since start(): bad sensor ticks, failed QPs (and their onsets)")
      .def(
          "set_qp_max_iterations",
          [](Controller& self, int max_iterations) {
            if (!self.set_qp_max_iterations(max_iterations)) {
              throw py::value_error("Controller.set_qp_max_iterations: max_iterations must be "
                                    "> 0, got " + std::to_string(max_iterations));
            }
          },
          py::arg("max_iterations"), "The QP's iteration cap from the next tick on")
      .def_property_readonly(
          "qp_max_iterations",
          [](const Controller& self) { return self.mpc().qp_solver().settings().max_iterations; })
      .def("inject_qp_fault", &Controller::inject_qp_fault, py::arg("status"),
           py::arg("until_t_s"),
           "Fault injection: ticks with sensors t < until_t_s treat the QP as having returned "
           "`status` (qp.Status; solved clears it)")
      .def(
          "contact_point_body",
          [](const Controller& self, int i) {
            if (i < 0 || i > 1) throw py::value_error("hand index must be 0 or 1");
            return Eigen::Vector3d(self.contact(i).point_body);
          },
          py::arg("hand"));
}

}  // namespace pivot::bindings
