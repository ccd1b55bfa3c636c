// The closed-loop recorder: the box rotating about its pivot (RK4) under the MPC's forces;
// see pivot/mpc/closed_loop.hpp.
#include "pivot/mpc/closed_loop.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>
#include <memory>
#include <utility>

#include "pivot/common/check.hpp"
#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::mpc {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// Quintic smoothstep on [0, 1]: zero velocity and acceleration at both ends. Returns s, ds/dτ.
void smoothstep(double tau, double& s, double& ds) noexcept {
  tau = std::clamp(tau, 0.0, 1.0);
  s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
  ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau);
}

/// Plant: rigid rotation about the fixed pivot, world forces held constant.
struct Plant {
  Matrix3d I_pivot, I_pivot_inv;
  Vector3d lever1, lever2, com_lever;  // body frame, relative to the pivot
  Vector3d weight_world;

  Vector6d derivative(const Vector6d& x, const Vector3d& f1, const Vector3d& f2) const {
    const Vector3d euler = x.head<3>();
    const Vector3d omega = x.tail<3>();
    const Matrix3d Rt = model::rotation_from_euler(euler).transpose();
    const Vector3d torque_body = lever1.cross(Rt * f1) + lever2.cross(Rt * f2) +
                                 com_lever.cross(Rt * weight_world);
    Vector6d dx;
    dx.head<3>() = model::euler_rate_matrix(euler) * omega;
    dx.tail<3>() = I_pivot_inv * (torque_body - omega.cross(I_pivot * omega));
    return dx;
  }

  Vector6d step(const Vector6d& x, const Vector3d& f1, const Vector3d& f2, double dt) const {
    const Vector6d k1 = derivative(x, f1, f2);
    const Vector6d k2 = derivative(x + 0.5 * dt * k1, f1, f2);
    const Vector6d k3 = derivative(x + 0.5 * dt * k2, f1, f2);
    const Vector6d k4 = derivative(x + dt * k3, f1, f2);
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
};

}  // namespace

// ---- PivotPlant ---------------------------------------------------------------------------------

// The rigid rotation is run_closed_loop's Plant (above), so the plant of the recorder and of
// PivotPlant are one.
struct PivotPlant::Dynamics {
  Plant rigid;
};

PivotPlant::PivotPlant(model::RigidBody body, const HandContact& hand1, const HandContact& hand2,
                       const Vector3d& gravity, int rk4_substeps)
    : body_(std::move(body)),
      contact_body_{hand1.point_body, hand2.point_body},
      rk4_substeps_(rk4_substeps),
      dynamics_(std::make_unique<Dynamics>()) {
  const char* where = "pivot::mpc::PivotPlant()";
  check(rk4_substeps >= 1, where, "rk4_substeps", rk4_substeps, ">= 1");
  check(hand1.point_body.allFinite(), where, "hand1.point_body", hand1.point_body, "finite (m)");
  check(hand2.point_body.allFinite(), where, "hand2.point_body", hand2.point_body, "finite (m)");
  check(gravity.allFinite(), where, "gravity", gravity, "finite (m/s²)");
  dynamics_->rigid.weight_world = body_.mass() * gravity;
  reset(Vector6d::Zero(), 0, Vector3d::Zero());
}

PivotPlant::~PivotPlant() = default;
PivotPlant::PivotPlant(PivotPlant&&) noexcept = default;
PivotPlant& PivotPlant::operator=(PivotPlant&&) noexcept = default;

void PivotPlant::reset(const Vector6d& x, int pivot_vertex, const Vector3d& pivot_world) {
  const char* where = "pivot::mpc::PivotPlant::reset()";
  const int vertices = static_cast<int>(body_.shape().vertices().size());
  check(pivot_vertex >= 0 && pivot_vertex < vertices, where, "pivot_vertex", pivot_vertex,
        "a vertex index in [0, " + to_text(vertices - 1) + "]");
  check(x.allFinite(), where, "x", x, "finite ([Ψ; ω_body])");
  check(pivot_world.allFinite(), where, "pivot_world", pivot_world, "finite (m)");
  x_ = x;
  pivot_vertex_ = -1;
  set_pivot(pivot_vertex);
  pivot_world_ = pivot_world;
}

void PivotPlant::set_pivot(int vertex) noexcept {
  const auto& vertices = body_.shape().vertices();
  if (vertex == pivot_vertex_ || vertex < 0 || vertex >= static_cast<int>(vertices.size())) return;
  const Vector3d& pivot = vertices[vertex];
  if (pivot_vertex_ >= 0) pivot_world_ = point_world(pivot);
  pivot_vertex_ = vertex;
  Plant& rigid = dynamics_->rigid;
  rigid.I_pivot = body_.inertia_about(pivot);
  rigid.I_pivot_inv = rigid.I_pivot.inverse();
  rigid.lever1 = contact_body_[0] - pivot;
  rigid.lever2 = contact_body_[1] - pivot;
  rigid.com_lever = body_.com_body() - pivot;
}

void PivotPlant::step(const Vector3d& f1, const Vector3d& f2, double dt_s) noexcept {
  const double dt = dt_s / rk4_substeps_;
  for (int s = 0; s < rk4_substeps_; ++s) x_ = dynamics_->rigid.step(x_, f1, f2, dt);
}

Matrix3d PivotPlant::rotation() const noexcept {
  return model::rotation_from_euler(x_.head<3>());
}

Vector3d PivotPlant::point_world(const Vector3d& point_body) const noexcept {
  return pivot_world_ + rotation() * (point_body - body_.shape().vertices()[pivot_vertex_]);
}

Vector3d PivotPlant::angular_velocity_world() const noexcept {
  return rotation() * x_.tail<3>();
}

Vector3d PivotPlant::velocity_world(const Vector3d& point_body) const noexcept {
  return angular_velocity_world().cross(point_world(point_body) - pivot_world_);
}

// ---- the recorder -------------------------------------------------------------------------------

void ClosedLoopScenario::validate() const {
  const char* where = "pivot::mpc::ClosedLoopScenario";
  check(finite_positive(size_x_m), where, "size_x_m", size_x_m, "> 0 (m)");
  check(finite_positive(size_y_m), where, "size_y_m", size_y_m, "> 0 (m)");
  check(finite_positive(size_z_m), where, "size_z_m", size_z_m, "> 0 (m)");
  check(finite_positive(mass_kg), where, "mass_kg", mass_kg, "> 0 (kg)");
  check(std::isfinite(tilt_roll_rad) && std::abs(tilt_roll_rad) < 1.0, where, "tilt_roll_rad",
        tilt_roll_rad, "|value| < 1 rad");
  check(std::isfinite(tilt_pitch_rad) && std::abs(tilt_pitch_rad) < 1.0, where, "tilt_pitch_rad",
        tilt_pitch_rad, "|value| < 1 rad");
  check(std::isfinite(yaw_amplitude_rad) && std::abs(yaw_amplitude_rad) < 1.5, where,
        "yaw_amplitude_rad", yaw_amplitude_rad, "|value| < 1.5 rad");
  check(finite_positive(move_duration_s), where, "move_duration_s", move_duration_s, "> 0 s");
  check(std::isfinite(contact_ahead_m) && std::abs(contact_ahead_m) <= 0.5 * size_x_m, where,
        "contact_ahead_m", contact_ahead_m, "|value| <= size_x_m / 2 (on the side face)");
  check(std::isfinite(contact_height_m) && std::abs(contact_height_m) <= 0.5 * size_z_m, where,
        "contact_height_m", contact_height_m, "|value| <= size_z_m / 2 (on the side face)");
  check(std::isfinite(ball_radius_m) && ball_radius_m >= 0, where, "ball_radius_m", ball_radius_m,
        ">= 0 (m)");
  check(pivot_vertex >= 0 && pivot_vertex < 8, where, "pivot_vertex", pivot_vertex,
        "a box vertex index in [0, 7]");
  check(rk4_substeps >= 1, where, "rk4_substeps", rk4_substeps, ">= 1");
}

Vector6d ClosedLoopScenario::reference(double t) const noexcept {
  // Moves: [0,1] tilt in, [1,2] yaw 0 -> +A, [2,4] +A -> -A, [4,5] -A -> 0, [5,6] tilt out,
  // in units of move_duration_s.
  const double d = move_duration_s;
  const double tau = t / d;
  double tilt = 0.0, tilt_rate = 0.0, yaw = 0.0, yaw_rate = 0.0, s = 0.0, ds = 0.0;
  if (tau < 1.0) {
    smoothstep(tau, s, ds);
    tilt = s;
    tilt_rate = ds / d;
  } else if (tau < 5.0) {
    tilt = 1.0;
    if (tau < 2.0) {
      smoothstep(tau - 1.0, s, ds);
      yaw = yaw_amplitude_rad * s;
      yaw_rate = yaw_amplitude_rad * ds / d;
    } else if (tau < 4.0) {
      smoothstep(0.5 * (tau - 2.0), s, ds);
      yaw = yaw_amplitude_rad * (1.0 - 2.0 * s);
      yaw_rate = -2.0 * yaw_amplitude_rad * 0.5 * ds / d;
    } else {
      smoothstep(tau - 4.0, s, ds);
      yaw = -yaw_amplitude_rad * (1.0 - s);
      yaw_rate = yaw_amplitude_rad * ds / d;
    }
  } else {
    smoothstep(tau - 5.0, s, ds);
    tilt = 1.0 - s;
    tilt_rate = -ds / d;
  }
  const Vector3d euler(tilt * tilt_roll_rad, tilt * tilt_pitch_rad, yaw);
  const Vector3d euler_rate(tilt_rate * tilt_roll_rad, tilt_rate * tilt_pitch_rad, yaw_rate);
  Vector6d x;
  x.head<3>() = euler;
  x.tail<3>() = model::euler_rate_matrix_inverse(euler) * euler_rate;
  return x;
}

ClosedLoopLog run_closed_loop(const Settings& settings, int ticks,
                              const ClosedLoopScenario& scenario) {
  check(ticks >= 1, "pivot::mpc::run_closed_loop()", "ticks", ticks, ">= 1");
  settings.validate();
  scenario.validate();
  const model::RigidBody box = model::RigidBody::make_solid_box(
      scenario.size_x_m, scenario.size_y_m, scenario.size_z_m, scenario.mass_kg);
  const Vector3d pivot = box.shape().vertices()[scenario.pivot_vertex];
  const double half_y = 0.5 * scenario.size_y_m;
  HandContact hand1, hand2;  // hand 1 on the +y face, hand 2 on the -y face
  hand1.point_body = Vector3d(scenario.contact_ahead_m, half_y, scenario.contact_height_m);
  hand1.inward_normal_body = -Vector3d::UnitY();
  hand2.point_body = Vector3d(scenario.contact_ahead_m, -half_y, scenario.contact_height_m);
  hand2.inward_normal_body = Vector3d::UnitY();

  Plant plant;
  plant.I_pivot = box.inertia_about(pivot);
  plant.I_pivot_inv = plant.I_pivot.inverse();
  plant.lever1 = hand1.point_body - pivot;
  plant.lever2 = hand2.point_body - pivot;
  plant.com_lever = box.com_body() - pivot;
  plant.weight_world = box.mass() * settings.gravity;

  PivotMpc mpc(box, settings);
  const int np = settings.horizon;
  const double T = settings.period_s;
  Eigen::MatrixXd x_ref(6, np);
  Vector6d x = scenario.reference(0.0);
  x.tail<3>().setZero();

  ClosedLoopLog log;
  log.qps.reserve(ticks);
  log.states.reserve(ticks);
  log.references.reserve(ticks);
  log.forces.reserve(ticks);
  log.statuses.reserve(ticks);
  for (int tick = 0; tick < ticks; ++tick) {
    const double t = tick * T;
    for (int j = 0; j < np; ++j) x_ref.col(j) = scenario.reference(t + (j + 1) * T);
    const Status built = mpc.update(x, x_ref, pivot, hand1, hand2, scenario.ball_radius_m);
    if (built != Status::kOk) {
      throw_invalid_argument("pivot::mpc::run_closed_loop()",
                             std::string("update failed (") + to_string(built) + ") at tick " +
                                 to_text(tick),
                             "the plant diverged, check the settings");
    }
    const qp::Status solved = mpc.solve();
    log.qps.push_back(QpInstance{mpc.H(), mpc.g(), mpc.C(), mpc.l(), mpc.u()});
    log.states.push_back(x);
    log.references.push_back(scenario.reference(t));
    const Vector3d f1 = mpc.hand1_force();
    const Vector3d f2 = mpc.hand2_force();
    Vector6d u0;
    u0 << f1, f2;
    log.forces.push_back(u0);
    log.statuses.push_back(solved);
    const double dt = T / scenario.rk4_substeps;
    for (int s = 0; s < scenario.rk4_substeps; ++s) x = plant.step(x, f1, f2, dt);
  }
  return log;
}

std::vector<QpInstance> record_closed_loop(const Settings& settings, int ticks,
                                           const ClosedLoopScenario& scenario) {
  return run_closed_loop(settings, ticks, scenario).qps;
}

}  // namespace pivot::mpc
