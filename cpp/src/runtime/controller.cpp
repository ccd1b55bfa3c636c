#include "pivot/runtime/controller.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pivot/model/rotation.hpp"

namespace pivot::runtime {

namespace {
constexpr double kTwoPi = 6.283185307179586;

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("pivot::runtime::ControllerSettings: " + what);
}

/// The yaw equal to `yaw` modulo 2π that is nearest to `near` (the reference does not wrap).
double unwrap_near(double yaw, double near) noexcept {
  return near + std::remainder(yaw - near, kTwoPi);
}
}  // namespace

const char* to_string(TickStatus status) noexcept {
  switch (status) {
    case TickStatus::kOk:
      return "ok";
    case TickStatus::kDone:
      return "done";
    case TickStatus::kQpNotSolved:
      return "qp_not_solved";
    case TickStatus::kBadSensors:
      return "bad_sensors";
    case TickStatus::kNotStarted:
      return "not_started";
  }
  return "unknown";
}

void ControllerSettings::validate() const {
  require(box_size_m.allFinite() && (box_size_m.array() > 0.0).all(),
          "box_size_m must be positive, got [" + std::to_string(box_size_m.x()) + ", " +
              std::to_string(box_size_m.y()) + ", " + std::to_string(box_size_m.z()) + "]");
  require(std::isfinite(box_mass_kg) && box_mass_kg > 0.0,
          "box_mass_kg must be > 0, got " + std::to_string(box_mass_kg));
  require(std::isfinite(contact_ahead_m) && std::abs(contact_ahead_m) < box_size_m.x() / 2.0,
          "contact_ahead_m must lie inside the face (|x| < size_x / 2), got " +
              std::to_string(contact_ahead_m));
  require(std::isfinite(contact_height_m) && std::abs(contact_height_m) < box_size_m.z() / 2.0,
          "contact_height_m must lie inside the face (|z| < size_z / 2), got " +
              std::to_string(contact_height_m));
  require(std::isfinite(ball_radius_m) && ball_radius_m > 0.0,
          "ball_radius_m must be > 0, got " + std::to_string(ball_radius_m));
  require(std::isfinite(min_squeeze_n) && min_squeeze_n >= 0.0 && min_squeeze_n <= mpc.f_max,
          "min_squeeze_n must be in [0, mpc.f_max = " + std::to_string(mpc.f_max) + "], got " +
              std::to_string(min_squeeze_n));
  require(std::isfinite(period_s) && period_s > 0.0,
          "period_s must be > 0, got " + std::to_string(period_s));
  require((graph.box_size_m - box_size_m).norm() < 1e-12,
          "graph.box_size_m must equal box_size_m (one box)");
  mpc.validate();
  graph.validate();
  impedance.validate();
}

static const ControllerSettings& validated(const ControllerSettings& s) {
  s.validate();
  return s;
}

Controller::Controller(const ControllerSettings& settings)
    : settings_(validated(settings)),
      body_(model::RigidBody::make_solid_box(settings.box_size_m.x(), settings.box_size_m.y(),
                                             settings.box_size_m.z(), settings.box_mass_kg)),
      mpc_(body_, settings.mpc),
      walker_(graph::GaitGraph(settings.graph)),
      impedance_{control::Impedance(settings.impedance), control::Impedance(settings.impedance)},
      x_ref_(6, settings.mpc.horizon) {
  const double half_y = settings.box_size_m.y() / 2.0;
  contact_[0].point_body = {settings.contact_ahead_m, -half_y, settings.contact_height_m};
  contact_[0].inward_normal_body = Eigen::Vector3d::UnitY();
  contact_[1].point_body = {settings.contact_ahead_m, half_y, settings.contact_height_m};
  contact_[1].inward_normal_body = -Eigen::Vector3d::UnitY();
  x_ref_.setZero();
}

void Controller::start(const Sensors& sensors, const graph::WalkTarget& target) {
  if (!sensors_finite(sensors)) {
    throw std::invalid_argument("pivot::runtime::Controller::start: NaN or Inf in the sensors");
  }
  const Eigen::Vector3d euler = model::euler_from_quaternion(sensors.box_quaternion);
  if (std::abs(euler.x()) > 0.05 || std::abs(euler.y()) > 0.05) {
    throw std::invalid_argument(
        "pivot::runtime::Controller::start: the box must rest flat (|roll|, |pitch| < 0.05 rad), "
        "got roll " + std::to_string(euler.x()) + ", pitch " + std::to_string(euler.y()));
  }
  walker_.start(sensors.t_s, sensors.box_position, euler.z(), target);
  for (auto& imp : impedance_) imp.reset();
  for (auto& f : last_force_) f.setZero();
  last_command_ = Command{};
  last_command_.euler_reference = {0.0, 0.0, euler.z()};
  last_command_.position_reference = sensors.box_position;
  anchor_vertex_ = -1;
  anchor_edge_ = -2;
  started_ = true;
}

bool Controller::sensors_finite(const Sensors& s) const noexcept {
  bool ok = std::isfinite(s.t_s) && s.box_position.allFinite() && s.box_quaternion.allFinite() &&
            s.box_quaternion.norm() > 1e-9 && s.box_linear_velocity.allFinite() &&
            s.box_angular_velocity.allFinite();
  for (int i = 0; i < 2; ++i) {
    ok = ok && s.hand_position[i].allFinite() && s.hand_velocity[i].allFinite() &&
         s.hand_force[i].allFinite();
  }
  return ok;
}

TickStatus Controller::tick(const Sensors& s, Command& command) noexcept {
  if (!started_) {
    command = last_command_;
    command.status = TickStatus::kNotStarted;
    return command.status;
  }
  if (!sensors_finite(s)) {
    command = last_command_;
    command.status = TickStatus::kBadSensors;
    return command.status;
  }

  // State estimate (ground truth in the lockstep plant): Ψ with yaw unwrapped near the
  // reference, ω in the body frame.
  const Eigen::Matrix3d R = model::rotation_from_quaternion(s.box_quaternion);
  Eigen::Vector3d euler = model::euler_from_rotation(R);
  euler.z() = unwrap_near(euler.z(), last_command_.euler_reference.z());

  // Gait graph: disturbance check, node arrivals, the reference over the horizon.
  walker_.update(s.t_s, euler, s.hand_force[0], s.hand_force[1]);
  const graph::ReferenceSample ref = walker_.reference_at(s.t_s);
  walker_.sample_reference(s.t_s, settings_.mpc.period_s, x_ref_);

  // MPC.
  x0_.head<3>() = euler;
  x0_.tail<3>() = R.transpose() * s.box_angular_velocity;
  const mpc::Status built = mpc_.update(x0_, x_ref_, walker_.pivot_vertex(), contact_[0],
                                        contact_[1], settings_.ball_radius_m);
  qp::Status qp_status = qp::Status::kBadInput;
  if (built == mpc::Status::kOk) qp_status = mpc_.solve();
  const bool solved = qp_status == qp::Status::kSolved;
  if (solved) {
    last_force_[0] = mpc_.hand1_force();
    last_force_[1] = mpc_.hand2_force();
  }

  // Hand commands: the ball centres at the reference pose, compliant (impedance) along the face
  // under the force error; the MPC's forces with at least the grip squeeze along the normal;
  // the balls turn with the box.
  const Eigen::Matrix3d R_ref = model::rotation_from_euler(ref.euler);
  const Eigen::Vector3d omega_ref_world = R_ref * ref.omega_body;
  // The hands move the box about where its pivot really is: the pivot's measured position,
  // latched when an edge (or the pivot) begins. Aiming at the planned footprint instead makes
  // the two gripping hands drag the pivot across the table by the planning error.
  const int pivot = walker_.pivot_vertex();
  const Eigen::Vector3d& pivot_body = body_.shape().vertices()[pivot];
  if (pivot != anchor_vertex_ || walker_.current_edge() != anchor_edge_) {
    anchor_vertex_ = pivot;
    anchor_edge_ = walker_.current_edge();
    anchor_world_ = s.box_position + R * pivot_body;
  }
  const Eigen::Vector3d box_target = anchor_world_ - R_ref * pivot_body;
  // Grip: raise both normal forces by the same amount until the smaller one reaches
  // min_squeeze. The hands sit on opposite, parallel faces at mirrored points, so a common
  // squeeze adds no net force or moment: the MPC's wrench (and its no-slip guarantee) stays.
  // (Raising each hand to the minimum on its own would erase the difference of normal forces
  // the MPC uses to push the box sideways, and the pivot would have to supply it.)
  double squeeze = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double fn = last_force_[i].dot(R * contact_[i].inward_normal_body);
    squeeze = std::max(squeeze, settings_.min_squeeze_n - fn);
  }
  for (int i = 0; i < 2; ++i) {
    HandCommand& hand = command.hand[i];
    const Eigen::Vector3d n_ref = R_ref * contact_[i].inward_normal_body;
    const Eigen::Vector3d target =
        box_target + R_ref * contact_[i].point_body - settings_.ball_radius_m * n_ref;
    const Eigen::Vector3d n = R * contact_[i].inward_normal_body;

    Eigen::Vector3d force = last_force_[i] + squeeze * n;

    const Eigen::Matrix3d tangent = Eigen::Matrix3d::Identity() - n * n.transpose();
    // The impedance law's f is the force ON the hand, -(force on the box): f - f_ref is
    // (commanded - measured) force on the box. A hand pushed harder than planned yields.
    impedance_[i].step(tangent * (force - s.hand_force[i]), settings_.period_s);
    const Eigen::Vector3d offset = tangent * impedance_[i].offset();

    hand.position = target + offset;
    hand.velocity = omega_ref_world.cross(target - anchor_world_) +
                    tangent * impedance_[i].offset_rate();
    hand.quaternion = s.box_quaternion.normalized();
    hand.force = force;
    hand.normal = n;
  }

  command.mode = walker_.mode();
  command.node = walker_.current_node();
  command.pivot_vertex = walker_.pivot_vertex();
  command.steps_started = walker_.steps_started();
  command.done = walker_.done();
  command.euler_reference = ref.euler;
  command.position_reference = ref.box_position_world;
  command.qp_status = qp_status;
  command.qp_iterations = mpc_.qp_solver().iterations();
  command.status = command.done ? TickStatus::kDone
                                : (solved ? TickStatus::kOk : TickStatus::kQpNotSolved);
  last_command_ = command;
  return command.status;
}

}  // namespace pivot::runtime
