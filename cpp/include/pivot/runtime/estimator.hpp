#pragma once
// pivot::runtime::StateEstimator — the box's state from sensing only (issue 5, section 3): the
// cameras' pose estimate (absolute, ~30 Hz, late by its processing) and the hands' positions
// (robot kinematics, every tick). No ground truth.
//
//   orientation   R(t) = ΔR_grip(t_v → t) · R_vision(t_v)
//                 the newest fresh vision sample, carried forward by how the grip turned since
//                 the instant it was taken. The grip is three points of the box that the robot
//                 knows every tick: the two ball centres (the balls hold the box without
//                 slipping) and the pivot the box turns about (it stands on the table), so each
//                 tick's turn is the rotation between the frames those points span then and
//                 now. Without a fresh sample, the last estimate is carried on by the grip
//                 alone. (The hands' own orientations are not used: the balls touch the box at
//                 points, so what turns them is their drive, which follows the plan.)
//   position      from the hands: mean of the contact points (ball centre + r n) minus R times
//                 the mean of the body contact points.
//   angular rate  finite difference of R, low-passed (first order, time constant tau).
// Disturbance evidence, computed on the same data:
//   vision innovation  at each new vision sample, the rotation between it and the previous one
//                      carried forward by the grip (what the grip did not explain), rad.
//   force residual     Σ_i f_i,z (measured) − Σ_i f_i,z (commanded), low-passed: the load the
//                      MPC's model does not know about (a bottle), N.
// Fixed-size buffers: update() allocates nothing and never throws.

#include <Eigen/Core>
#include <array>

#include "pivot/model/paper_box.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::runtime {

struct EstimatorSettings {
  double ball_radius_m = model::kPaperBox.ball_radius_m;
  /// Body-frame contact points and inward normals of hands 0 and 1.
  Eigen::Vector3d contact_body[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d normal_body[2]{Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitY()};
  /// A vision sample older than this (relative to the tick) is not used, s.
  double vision_max_age_s = 0.25;
  double omega_filter_s = 0.03;  ///< tau of the angular-rate filter, s (0: unfiltered)
  double force_filter_s = 0.05;  ///< tau of the force-residual filter, s
  /// The box starts at rest, flat on the table: the roll and pitch the first vision sample shows
  /// are the cameras' calibration error, and the rotation that removes them is applied to every
  /// vision sample (levelling; false: the samples are used as they come).
  bool level_at_start = true;
  /// How a vision sample corrects the grip-carried orientation: by the share
  /// 1 − exp(−Δt/vision_blend_s) of the discrepancy (Δt: since the previous sample), or all of
  /// it when the discrepancy is vision_snap_rad or more (the box turned in the grip), when a
  /// snap was requested (request_snap: the controller asks from a detection to the end of the
  /// edge it came in, the balls may have slid) or when vision_blend_s is 0. The hands'
  /// kinematics are precise from tick to tick; the cameras' calibration error is not, and moves
  /// with the box's pose (docs/sensing.md, "Blending").
  double vision_blend_s = 10.0;
  double vision_snap_rad = model::deg_to_rad(2.0);
  /// A sample this far (or more) from the grip-carried orientation is held back until the
  /// next one: used (whole) if that one agrees with it within the same angle, dropped as an
  /// outlier otherwise (0: off, every sample is used as it comes).
  double vision_confirm_rad = model::deg_to_rad(3.0);
  void validate() const;         ///< throws std::invalid_argument naming the field
};

/// One camera-pipeline output as the controller receives it.
struct VisionSample {
  bool valid = false;
  double t_s = 0.0;  ///< when the frames were taken (not when processing ended)
  Eigen::Vector3d position{Eigen::Vector3d::Zero()};
  Eigen::Vector4d quaternion{0.0, 0.0, 0.0, 1.0};  ///< (x, y, z, w)
};

class StateEstimator {
 public:
  explicit StateEstimator(const EstimatorSettings& settings);

  /// Starts from a resting box: its orientation from `vision` (must be valid), the ball centres
  /// at that instant. Returns false (nothing changed) on invalid input.
  bool start(double t_s, const VisionSample& vision,
             const Eigen::Vector3d hand_position[2]) noexcept;

  /// One tick. `pivot_world`: the point of the box that stands still on the table (the pivot of
  /// the current edge, world). Returns false (estimate unchanged) on non-finite input or time
  /// going back.
  bool update(double t_s, const VisionSample& vision, const Eigen::Vector3d hand_position[2],
              const Eigen::Vector3d& pivot_world, const Eigen::Vector3d hand_force[2],
              const Eigen::Vector3d commanded_force[2]) noexcept;

  /// Moves hand i's body-frame contact point (EstimatorSettings::contact_body) from the next
  /// update on: the controller's contact tracking (SensingSettings::contact_track_s). i is 0 or
  /// 1; anything else, or a point that is not finite, is ignored.
  void set_contact_body(int i, const Eigen::Vector3d& point) noexcept;
  /// The next camera sample used is taken whole (no blend): a disturbance is under way.
  void request_snap() noexcept { snap_requested_ = true; }
  const Eigen::Vector3d& contact_body(int i) const noexcept { return settings_.contact_body[i]; }

  const Eigen::Matrix3d& rotation() const noexcept { return R_; }
  Eigen::Vector4d quaternion() const noexcept;  ///< (x, y, z, w)
  const Eigen::Vector3d& position() const noexcept { return position_; }
  const Eigen::Vector3d& angular_velocity() const noexcept { return omega_; }  ///< world
  /// True when the last update used a vision sample no older than vision_max_age_s.
  bool vision_fresh() const noexcept { return vision_fresh_; }
  /// True on the update that consumed a new vision sample (innovation() is new then).
  bool new_vision() const noexcept { return new_vision_; }
  double vision_age_s() const noexcept { return vision_age_s_; }
  /// |rotation vector| the hands did not explain between the last two vision samples, rad.
  double innovation_rad() const noexcept { return innovation_rad_; }
  /// The levelling rotation found at start() (identity without level_at_start), world frame.
  const Eigen::Matrix3d& level() const noexcept { return level_; }
  /// A vision sample's rotation as the estimator uses it: level() · R(quaternion).
  Eigen::Matrix3d levelled(const Eigen::Vector4d& quaternion) const noexcept;
  /// Low-passed Σ f_z measured − commanded, N.
  double force_residual_n() const noexcept { return force_residual_; }
  /// Low-passed difference of the two hands' vertical residuals, (f_1,z measured − commanded) −
  /// (f_2,z measured − commanded), N: a load or push away from the hands' midline (e.g. down on
  /// the hind edge, which the table carries and the sum does not see) loads one hand and
  /// unloads the other.
  double force_difference_n() const noexcept { return force_difference_; }

 private:
  static constexpr int kHistory = 512;  // grip rotations of the last ticks (≥ 0.5 s @ 1 kHz)
  struct GripSample {
    double t = 0.0;
    Eigen::Matrix3d R;  // the grip's accumulated rotation since start()
  };
  /// The grip's rotation from time a (looked up in the history) to the newest sample.
  Eigen::Matrix3d grip_rotation_since(double t_a) const noexcept;
  const GripSample& sample_at(double t) const noexcept;
  void push(double t) noexcept;

  EstimatorSettings settings_;
  bool snap_requested_ = false;
  std::array<GripSample, kHistory> history_{};
  Eigen::Matrix3d grip_{Eigen::Matrix3d::Identity()};  // accumulated since start()
  Eigen::Vector3d last_hand_position_[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  int head_ = -1;  // index of the newest sample
  int count_ = 0;
  Eigen::Matrix3d R_{Eigen::Matrix3d::Identity()};
  Eigen::Vector3d position_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d omega_{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d R_vision_{Eigen::Matrix3d::Identity()};  // newest used vision sample
  Eigen::Matrix3d level_{Eigen::Matrix3d::Identity()};     // start(): removes the tilt bias
  Eigen::Matrix3d R_pending_{Eigen::Matrix3d::Identity()};  // a sample held back (confirm)
  double t_pending_ = -1e300;
  bool pending_ = false;
  double t_seen_ = -1e300;  // the newest sample looked at (used, held back or dropped)
  Eigen::Matrix3d R_anchor_{Eigen::Matrix3d::Identity()};  // the orientation at t_anchor_:
  double t_anchor_ = -1e300;                               // R(t) = ΔR_grip(t_anchor → t) R_anchor
  double t_vision_ = -1e300;
  double t_last_ = 0.0;
  double vision_age_s_ = 0.0;
  double innovation_rad_ = 0.0;
  double force_residual_ = 0.0;
  double force_difference_ = 0.0;
  bool vision_fresh_ = false;
  bool new_vision_ = false;
  bool started_ = false;
};

}  // namespace pivot::runtime
