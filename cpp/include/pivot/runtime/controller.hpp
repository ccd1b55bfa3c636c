#pragma once
// pivot::runtime::Controller — one controller tick, chaining the areas (DESIGN.md "The loop"):
//   sensors → state estimate → gait graph (disturbance check, mode, reference over the horizon)
//   → MPC (hand forces, hand velocities) → impedance (hand compliance) → hand commands.
// Deterministic; everything sized at construction; tick() allocates nothing and never throws.

#include <Eigen/Core>

#include "pivot/control/impedance.hpp"
#include "pivot/graph/walker.hpp"
#include "pivot/model/polyhedron.hpp"
#include "pivot/mpc/pivot_mpc.hpp"

namespace pivot::runtime {

/// What the plant measures each tick (world frame unless said otherwise).
struct Sensors {
  double t_s = 0.0;
  Eigen::Vector3d box_position{Eigen::Vector3d::Zero()};
  Eigen::Vector4d box_quaternion{0.0, 0.0, 0.0, 1.0};  ///< (x, y, z, w)
  Eigen::Vector3d box_linear_velocity{Eigen::Vector3d::Zero()};
  Eigen::Vector3d box_angular_velocity{Eigen::Vector3d::Zero()};  ///< world frame
  Eigen::Vector3d hand_position[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d hand_velocity[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  /// The force each hand applies on the box (N).
  Eigen::Vector3d hand_force[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  bool hand_in_contact[2]{true, true};
};

/// What the controller asks of each hand.
struct HandCommand {
  Eigen::Vector3d position{Eigen::Vector3d::Zero()};  ///< ball centre target
  Eigen::Vector3d velocity{Eigen::Vector3d::Zero()};
  Eigen::Vector4d quaternion{0.0, 0.0, 0.0, 1.0};     ///< the box's orientation (x, y, z, w)
  Eigen::Vector3d force{Eigen::Vector3d::Zero()};     ///< force to apply on the box (N)
  Eigen::Vector3d normal{Eigen::Vector3d::UnitY()};   ///< inward contact normal
};

/// Outcome of a tick.
enum class TickStatus {
  kOk = 0,        ///< commands computed from a solved MPC
  kDone,          ///< the walk ended; holding the rest pose
  kQpNotSolved,   ///< the QP did not solve: last good forces reused
  kBadSensors,    ///< NaN/Inf in the sensors: last command repeated
  kNotStarted,    ///< start() has not been called
};
const char* to_string(TickStatus status) noexcept;

struct Command {
  HandCommand hand[2];
  TickStatus status = TickStatus::kNotStarted;
  graph::Mode mode = graph::Mode::kNone;
  int node = 0;                ///< graph node index of the last node reached
  int pivot_vertex = graph::kRightFootVertex;
  int steps_started = 0;
  bool done = false;
  /// The reference at this tick: Euler angles [roll, pitch, yaw] and the box's planned position.
  Eigen::Vector3d euler_reference{Eigen::Vector3d::Zero()};
  Eigen::Vector3d position_reference{Eigen::Vector3d::Zero()};
  qp::Status qp_status = qp::Status::kNotSolved;
  int qp_iterations = 0;
};

/// Everything the controller needs, validated once (validate() throws std::invalid_argument).
struct ControllerSettings {
  Eigen::Vector3d box_size_m{0.6, 0.4, 0.2};
  double box_mass_kg = 1.4;
  /// Hands on the ∓y faces at body x = contact_ahead_m (ahead of the CoM, away from the hind
  /// edge at −x; TRAPS.md), height contact_height_m.
  double contact_ahead_m = 0.2;
  double contact_height_m = 0.0;
  double ball_radius_m = 0.03;
  /// The normal force each hand applies at least (grip), N.
  double min_squeeze_n = 30.0;
  mpc::Settings mpc{};
  graph::Settings graph{};
  control::ImpedanceGains impedance{};
  /// Control period (s): the impedance integrates over it.
  double period_s = 0.01;

  void validate() const;
};

class Controller {
 public:
  explicit Controller(const ControllerSettings& settings);

  /// Begins the walk from the box's pose in `sensors` (it must be resting flat): the graph
  /// starts at REST at sensors.t_s. Throws std::invalid_argument on a bad pose or target.
  void start(const Sensors& sensors, const graph::WalkTarget& target);

  /// One control tick. Allocates nothing, never throws.
  TickStatus tick(const Sensors& sensors, Command& command) noexcept;

  const graph::Walker& walker() const noexcept { return walker_; }
  graph::Walker& walker() noexcept { return walker_; }
  const mpc::PivotMpc& mpc() const noexcept { return mpc_; }
  const ControllerSettings& settings() const noexcept { return settings_; }
  /// Body-frame contact point and inward normal of hand i (0: right, −y face; 1: left, +y).
  const mpc::HandContact& contact(int i) const noexcept { return contact_[i]; }
  /// The last x0 = [Ψ; ω_body] the MPC was given.
  const mpc::Vector6d& state() const noexcept { return x0_; }

 private:
  bool sensors_finite(const Sensors& s) const noexcept;

  ControllerSettings settings_;
  model::RigidBody body_;
  mpc::PivotMpc mpc_;
  graph::Walker walker_;
  control::Impedance impedance_[2];
  mpc::HandContact contact_[2];
  Eigen::MatrixXd x_ref_;  // 6 × n_p
  mpc::Vector6d x0_{mpc::Vector6d::Zero()};
  Eigen::Vector3d last_force_[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Command last_command_{};
  int anchor_vertex_ = -1;  // the pivot whose measured position anchors the hand targets
  int anchor_edge_ = -2;
  Eigen::Vector3d anchor_world_{Eigen::Vector3d::Zero()};
  bool started_ = false;
};

}  // namespace pivot::runtime
