// The controller's settings: names for its enums and validation of what it is configured with
// (Controller's constructor calls ControllerSettings::validate).
#include <cmath>
#include <string>

#include "pivot/common/check.hpp"
#include "pivot/runtime/controller.hpp"

namespace pivot::runtime {

namespace {
constexpr const char* kControllerSettings = "pivot::runtime::ControllerSettings";
constexpr const char* kArmSettings = "pivot::runtime::ArmSettings";
constexpr const char* kSensingSettings = "pivot::runtime::SensingSettings";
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

const char* to_string(StateSource source) noexcept {
  return source == StateSource::kSensing ? "sensing" : "plant";
}

void SensingSettings::validate() const {
  const char* where = kSensingSettings;
  check(finite_positive(vision_max_age_s), where, "vision_max_age_s", vision_max_age_s, "> 0 (s)");
  check(finite_non_negative(omega_filter_s), where, "omega_filter_s", omega_filter_s, ">= 0 (s)");
  check(finite_non_negative(force_filter_s), where, "force_filter_s", force_filter_s, ">= 0 (s)");
  check(finite_positive(innovation_threshold_rad), where, "innovation_threshold_rad",
        innovation_threshold_rad, "> 0 (rad)");
  check(finite_non_negative(load_adapt_s), where, "load_adapt_s", load_adapt_s,
        ">= 0 (s; 0: off)");
  check(finite_positive(force_residual_threshold_n), where, "force_residual_threshold_n",
        force_residual_threshold_n, "> 0 (N)");
  check(finite_positive(force_difference_threshold_n), where, "force_difference_threshold_n",
        force_difference_threshold_n, "> 0 (N)");
  check(finite_non_negative(load_track_s), where, "load_track_s", load_track_s,
        ">= 0 (s; 0: off)");
  check(finite_non_negative(contact_track_s), where, "contact_track_s", contact_track_s,
        ">= 0 (s; 0: off)");
}

void ArmSettings::validate() const {
  if (!enabled) return;
  const char* where = kArmSettings;
  check(!urdf_path.empty(), where, "urdf_path", urdf_path, "a URDF file",
        "set it to the robot's URDF file");
  check(!base_link.empty(), where, "base_link", base_link, "a link name");
  for (int i = 0; i < 2; ++i) {
    check(!tip_link[i].empty(), where, i == 0 ? "tip_link[0]" : "tip_link[1]", tip_link[i],
          "a link name");
  }
  check(tip_link[0] != tip_link[1], where, "tip_link[1]", tip_link[1],
        "another link than tip_link[0]", "the two hands need two different tip links");
  check(min_joints >= 1 && min_joints <= kMaxArmJoints, where, "min_joints", min_joints,
        "in [1, " + to_text(kMaxArmJoints) + "]");
  check(base_position_world.allFinite(), where, "base_position_world", base_position_world,
        "finite (m)");
  check(base_quaternion_world.allFinite() && base_quaternion_world.norm() > 1e-9, where,
        "base_quaternion_world", base_quaternion_world,
        "a finite, non-zero (x, y, z, w) quaternion");
  check(finite_positive(position_gain), where, "position_gain", position_gain, "> 0 (1/s)");
  check(finite_positive(normal_damping), where, "normal_damping", normal_damping,
        "> 0 (N s/m)");
  check(finite_positive(orientation_gain), where, "orientation_gain", orientation_gain,
        "> 0 (1/s)");
  check(finite_positive(velocity_limit_fraction) && velocity_limit_fraction <= 1.0, where,
        "velocity_limit_fraction", velocity_limit_fraction, "in (0, 1]");
  ik.validate();
}

void ControllerSettings::validate() const {
  const char* where = kControllerSettings;
  check(box_size_m.allFinite() && (box_size_m.array() > 0.0).all(), where, "box_size_m",
        box_size_m, "three finite sizes > 0 (m)");
  check(finite_positive(box_mass_kg), where, "box_mass_kg", box_mass_kg, "> 0 (kg)");
  check(std::isfinite(contact_ahead_m) && std::abs(contact_ahead_m) < box_size_m.x() / 2.0, where,
        "contact_ahead_m", contact_ahead_m, "inside the face (|x| < box_size_m.x / 2)");
  check(std::isfinite(contact_height_m) && std::abs(contact_height_m) < box_size_m.z() / 2.0,
        where, "contact_height_m", contact_height_m, "inside the face (|z| < box_size_m.z / 2)");
  check(finite_positive(ball_radius_m), where, "ball_radius_m", ball_radius_m, "> 0 (m)");
  check(finite_non_negative(min_squeeze_n) && min_squeeze_n <= mpc.f_max, where, "min_squeeze_n",
        min_squeeze_n, "in [0, mpc.f_max = " + to_text(mpc.f_max) + "] (N)");
  check(finite_non_negative(normal_hold_band_m), where, "normal_hold_band_m", normal_hold_band_m,
        ">= 0 (m)");
  check(finite_positive(period_s), where, "period_s", period_s, "> 0 (s)");
  check(finite_non_negative(blind_coast_s), where, "blind_coast_s", blind_coast_s, ">= 0 (s)");
  check(finite_non_negative(blind_settle_s), where, "blind_settle_s", blind_settle_s,
        ">= 0 (s)");
  check((graph.box_size_m - box_size_m).norm() < 1e-12, where, "graph.box_size_m",
        graph.box_size_m, "box_size_m = " + to_text(box_size_m) + " (one box)");
  mpc.validate();
  graph.validate();
  impedance.validate();
  arms.validate();
  sensing.validate();
}

}  // namespace pivot::runtime
