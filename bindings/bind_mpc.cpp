// Python bindings of pivot::mpc (no logic: argument conversion, shape checks, GIL release).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <string>
#include <utility>
#include <vector>

#include "pivot/mpc/closed_loop.hpp"
#include "pivot/mpc/pivot_mpc.hpp"
#include "shape_checks.hpp"

namespace pivot::bindings {

namespace {

using mpc::PivotMpc;

mpc::Vector6d to_vec6(const DoubleArray& a, const char* name) {
  require_shape(a, name, {6});
  return Eigen::Map<const mpc::Vector6d>(a.data());
}

mpc::Status update_with(PivotMpc& self, const DoubleArray& x0, const DoubleArray& x_ref,
                        const py::object& pivot, const DoubleArray& hand1_point,
                        const DoubleArray& hand1_normal, const DoubleArray& hand2_point,
                        const DoubleArray& hand2_normal, double ball_radius) {
  const mpc::Vector6d x = to_vec6(x0, "x0");
  const Eigen::MatrixXd ref = to_matrix(x_ref, "x_ref", 6, self.settings().horizon);
  const mpc::HandContact h1{to_vec3(hand1_point, "hand1_point"),
                            to_vec3(hand1_normal, "hand1_normal")};
  const mpc::HandContact h2{to_vec3(hand2_point, "hand2_point"),
                            to_vec3(hand2_normal, "hand2_normal")};
  if (py::isinstance<py::int_>(pivot)) {
    return self.update(x, ref, pivot.cast<int>(), h1, h2, ball_radius);
  }
  const DoubleArray point = DoubleArray::ensure(pivot);
  if (!point) {
    throw py::value_error("pivot: expected a vertex index (int) or a body-frame point of shape (3,)");
  }
  const Eigen::Vector3d p = to_vec3(point, "pivot");
  return self.update(x, ref, p, h1, h2, ball_radius);
}

py::dict qp_dict(const mpc::QpInstance& qp) {
  py::dict d;
  d["H"] = qp.H;
  d["g"] = qp.g;
  d["C"] = qp.C;
  d["l"] = qp.l;
  d["u"] = qp.u;
  return d;
}

Eigen::MatrixXd stack_rows(const std::vector<mpc::Vector6d>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), 6);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    out.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  }
  return out;
}

}  // namespace

void bind_mpc(py::module_& m) {
  py::enum_<mpc::Status>(m, "Status", "Outcome of PivotMpc.update")
      .value("ok", mpc::Status::kOk)
      .value("bad_input", mpc::Status::kBadInput)
      .value("singular", mpc::Status::kSingular);

  py::class_<mpc::Settings>(m, "Settings", "MPC settings (validated by PivotMpc / validate())")
      .def(py::init<>())
      .def_readwrite("horizon", &mpc::Settings::horizon)
      .def_readwrite("period_s", &mpc::Settings::period_s)
      .def_readwrite("alpha", &mpc::Settings::alpha)
      .def_readwrite("beta", &mpc::Settings::beta)
      .def_property(
          "state_weights", [](const mpc::Settings& s) { return s.state_weights; },
          [](mpc::Settings& s, const DoubleArray& w) { s.state_weights = to_vec6(w, "state_weights"); })
      .def_readwrite("mu_hand", &mpc::Settings::mu_hand)
      .def_readwrite("mu_table", &mpc::Settings::mu_table)
      .def_readwrite("f_max", &mpc::Settings::f_max)
      .def_property(
          "gravity", [](const mpc::Settings& s) { return s.gravity; },
          [](mpc::Settings& s, const DoubleArray& g) { s.gravity = to_vec3(g, "gravity"); })
      .def_readwrite("no_slip", &mpc::Settings::no_slip)
      .def_readwrite("no_slip_friction_fraction", &mpc::Settings::no_slip_friction_fraction)
      .def_readwrite("max_qp_iterations", &mpc::Settings::max_qp_iterations)
      .def("validate", &mpc::Settings::validate, "Raises ValueError naming an invalid field")
      .def_property_readonly("num_variables", &mpc::Settings::num_variables)
      .def_property_readonly("num_constraints", &mpc::Settings::num_constraints);

  py::class_<PivotMpc>(m, "PivotMpc", "The condensed pivot MPC (the paper's Section III)")
      .def(py::init<model::RigidBody, mpc::Settings>(), py::arg("body"), py::arg("settings"))
      .def("update", &update_with, py::arg("x0"), py::arg("x_ref"), py::arg("pivot"),
           py::arg("hand1_point"), py::arg("hand1_normal"), py::arg("hand2_point"),
           py::arg("hand2_normal"), py::arg("ball_radius"),
           "Build the QP. x0: (6,); x_ref: (6, horizon), column j = reference at step j+1; "
           "pivot: vertex index or body-frame point (3,); hand points / inward normals: (3,) "
           "body frame; ball_radius in m. Returns mpc.Status.")
      .def(
          "solve",
          [](PivotMpc& self) {
            py::gil_scoped_release release;
            return self.solve();
          },
          "Solve the last QP (warm-started); returns qp.Status")
      .def(
          "predict",
          [](const PivotMpc& self, const DoubleArray& U) {
            const Eigen::VectorXd u = to_vector(U, "U", self.settings().num_variables());
            Eigen::VectorXd X(self.settings().num_variables());
            self.predict(u, X);
            return X;
          },
          py::arg("U"), "X = Phi x0 + Gamma U + Delta for the last update")
      .def_property_readonly("hand1_force", &PivotMpc::hand1_force)
      .def_property_readonly("hand2_force", &PivotMpc::hand2_force)
      .def_property_readonly("forces", &PivotMpc::forces, py::return_value_policy::copy)
      .def_property_readonly("predicted_states", &PivotMpc::predicted_states,
                             py::return_value_policy::copy)
      .def_property_readonly("hand_velocities", &PivotMpc::hand_velocities,
                             py::return_value_policy::copy)
      .def_property_readonly("hand1_velocity", &PivotMpc::hand1_velocity)
      .def_property_readonly("hand2_velocity", &PivotMpc::hand2_velocity)
      .def_property_readonly("H", &PivotMpc::H, py::return_value_policy::copy)
      .def_property_readonly("g", &PivotMpc::g, py::return_value_policy::copy)
      .def_property_readonly("C", &PivotMpc::C, py::return_value_policy::copy)
      .def_property_readonly("l", &PivotMpc::l, py::return_value_policy::copy)
      .def_property_readonly("u", &PivotMpc::u, py::return_value_policy::copy)
      .def_property_readonly("state_matrix", &PivotMpc::state_matrix,
                             py::return_value_policy::copy)
      .def_property_readonly("input_matrix", &PivotMpc::input_matrix,
                             py::return_value_policy::copy)
      .def_property_readonly("offset", &PivotMpc::offset, py::return_value_policy::copy)
      .def_property_readonly("output_matrix", &PivotMpc::output_matrix,
                             py::return_value_policy::copy)
      .def_property_readonly("inertia_pivot_body", &PivotMpc::inertia_pivot_body,
                             py::return_value_policy::copy)
      .def_property_readonly("qp_iterations",
                             [](const PivotMpc& self) { return self.qp_solver().iterations(); })
      .def_property_readonly("settings", &PivotMpc::settings, py::return_value_policy::copy)
      .def_property_readonly("body", &PivotMpc::body, py::return_value_policy::copy);

  py::class_<mpc::ClosedLoopScenario>(m, "ClosedLoopScenario",
                                      "The benchmark scenario: tilt, yaw +-A, set down")
      .def(py::init<>())
      .def_readwrite("size_x_m", &mpc::ClosedLoopScenario::size_x_m)
      .def_readwrite("size_y_m", &mpc::ClosedLoopScenario::size_y_m)
      .def_readwrite("size_z_m", &mpc::ClosedLoopScenario::size_z_m)
      .def_readwrite("mass_kg", &mpc::ClosedLoopScenario::mass_kg)
      .def_readwrite("tilt_roll_rad", &mpc::ClosedLoopScenario::tilt_roll_rad)
      .def_readwrite("tilt_pitch_rad", &mpc::ClosedLoopScenario::tilt_pitch_rad)
      .def_readwrite("yaw_amplitude_rad", &mpc::ClosedLoopScenario::yaw_amplitude_rad)
      .def_readwrite("move_duration_s", &mpc::ClosedLoopScenario::move_duration_s)
      .def_readwrite("contact_ahead_m", &mpc::ClosedLoopScenario::contact_ahead_m)
      .def_readwrite("contact_height_m", &mpc::ClosedLoopScenario::contact_height_m)
      .def_readwrite("ball_radius_m", &mpc::ClosedLoopScenario::ball_radius_m)
      .def_readwrite("pivot_vertex", &mpc::ClosedLoopScenario::pivot_vertex)
      .def_readwrite("rk4_substeps", &mpc::ClosedLoopScenario::rk4_substeps)
      .def("validate", &mpc::ClosedLoopScenario::validate)
      .def_property_readonly("duration_s", &mpc::ClosedLoopScenario::duration_s)
      .def("reference", &mpc::ClosedLoopScenario::reference, py::arg("t"),
           "Reference state [roll, pitch, yaw, wx, wy, wz] (body-frame omega) at time t");

  m.def(
      "record_closed_loop",
      [](const mpc::Settings& settings, int ticks, const mpc::ClosedLoopScenario& scenario) {
        std::vector<mpc::QpInstance> qps;
        {
          py::gil_scoped_release release;
          qps = mpc::record_closed_loop(settings, ticks, scenario);
        }
        py::list out;
        for (const auto& qp : qps) out.append(qp_dict(qp));
        return out;
      },
      py::arg("settings"), py::arg("ticks"), py::arg("scenario") = mpc::ClosedLoopScenario{},
      "Run the closed loop for `ticks` ticks; a list of dicts with numpy arrays H, g, C, l, u "
      "(min 1/2 U'HU + g'U s.t. l <= CU <= u), one per tick");
  m.def(
      "run_closed_loop",
      [](const mpc::Settings& settings, int ticks, const mpc::ClosedLoopScenario& scenario) {
        mpc::ClosedLoopLog log;
        {
          py::gil_scoped_release release;
          log = mpc::run_closed_loop(settings, ticks, scenario);
        }
        py::list qps;
        for (const auto& qp : log.qps) qps.append(qp_dict(qp));
        py::dict out;
        out["qps"] = qps;
        out["states"] = stack_rows(log.states);
        out["references"] = stack_rows(log.references);
        out["forces"] = stack_rows(log.forces);
        out["statuses"] = log.statuses;
        return out;
      },
      py::arg("settings"), py::arg("ticks"), py::arg("scenario") = mpc::ClosedLoopScenario{},
      "Run the closed loop; a dict: qps (list of dicts), states, references, forces "
      "((ticks, 6) arrays) and statuses (list of qp.Status)");
}

}  // namespace pivot::bindings
