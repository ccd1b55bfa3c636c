#include "pivot/runtime/estimator.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "pivot/common/check.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::runtime {

namespace {

using model::log_rotation;

/// Re-orthonormalises a rotation that accumulated rounding (keeps it in SO(3)).
Eigen::Matrix3d orthonormal(const Eigen::Matrix3d& R) noexcept {
  return Eigen::Quaterniond(R).normalized().toRotationMatrix();
}

bool finite(const Eigen::Vector3d v[2]) noexcept { return v[0].allFinite() && v[1].allFinite(); }

/// The frame three points of a rigid body span: x along a → b, y towards the midpoint of a, b
/// from the pivot c (orthogonal to x), z = x × y. False when they are (nearly) collinear.
bool grip_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                Eigen::Matrix3d& F) noexcept {
  const Eigen::Vector3d ab = b - a;
  const double length = ab.norm();
  if (!(length > 1e-9)) return false;
  const Eigen::Vector3d x = ab / length;
  Eigen::Vector3d y = 0.5 * (a + b) - c;
  y -= y.dot(x) * x;
  const double height = y.norm();
  if (!(height > 1e-6)) return false;
  y /= height;
  F.col(0) = x;
  F.col(1) = y;
  F.col(2) = x.cross(y);
  return true;
}

}  // namespace

void EstimatorSettings::validate() const {
  const char* where = "pivot::runtime::EstimatorSettings";
  check(std::isfinite(ball_radius_m) && ball_radius_m >= 0.0, where, "ball_radius_m",
        ball_radius_m, ">= 0 (m)");
  check(std::isfinite(vision_max_age_s) && vision_max_age_s > 0.0, where, "vision_max_age_s",
        vision_max_age_s, "> 0 (s)");
  check(std::isfinite(omega_filter_s) && omega_filter_s >= 0.0, where, "omega_filter_s",
        omega_filter_s, ">= 0 (s)");
  check(std::isfinite(force_filter_s) && force_filter_s >= 0.0, where, "force_filter_s",
        force_filter_s, ">= 0 (s)");
  check(std::isfinite(vision_blend_s) && vision_blend_s >= 0.0, where, "vision_blend_s",
        vision_blend_s, ">= 0 (s; 0: every sample resets the orientation)");
  check(std::isfinite(vision_snap_rad) && vision_snap_rad > 0.0, where, "vision_snap_rad",
        vision_snap_rad, "> 0 (rad)");
  check(std::isfinite(vision_confirm_rad) && vision_confirm_rad >= 0.0, where,
        "vision_confirm_rad", vision_confirm_rad, ">= 0 (rad; 0: off)");
  for (int i = 0; i < 2; ++i) {
    check(contact_body[i].allFinite(), where, i == 0 ? "contact_body[0]" : "contact_body[1]",
          contact_body[i], "finite (m)");
    check(normal_body[i].allFinite() && std::abs(normal_body[i].norm() - 1.0) < 1e-9, where,
          i == 0 ? "normal_body[0]" : "normal_body[1]", normal_body[i], "a unit vector");
  }
}

StateEstimator::StateEstimator(const EstimatorSettings& settings) : settings_(settings) {
  settings_.validate();
}

Eigen::Matrix3d StateEstimator::levelled(const Eigen::Vector4d& quaternion) const noexcept {
  return level_ * model::rotation_from_quaternion(quaternion.normalized());
}

Eigen::Vector4d StateEstimator::quaternion() const noexcept {
  const Eigen::Quaterniond q(R_);
  return {q.x(), q.y(), q.z(), q.w()};
}

void StateEstimator::push(double t) noexcept {
  head_ = (head_ + 1) % kHistory;
  history_[head_].t = t;
  history_[head_].R = grip_;
  if (count_ < kHistory) ++count_;
}

const StateEstimator::GripSample& StateEstimator::sample_at(double t) const noexcept {
  // The newest sample taken at or before t (the oldest kept when t is older than all).
  int index = head_;
  for (int k = 0; k < count_ - 1; ++k) {
    if (history_[index].t <= t) return history_[index];
    index = (index - 1 + kHistory) % kHistory;
  }
  return history_[index];
}

Eigen::Matrix3d StateEstimator::grip_rotation_since(double t_a) const noexcept {
  return history_[head_].R * sample_at(t_a).R.transpose();
}

bool StateEstimator::start(double t_s, const VisionSample& vision,
                           const Eigen::Vector3d hand_position[2]) noexcept {
  if (!vision.valid || !std::isfinite(t_s) || !std::isfinite(vision.t_s) ||
      !vision.quaternion.allFinite() || vision.quaternion.norm() < 1e-9 ||
      !finite(hand_position)) {
    return false;
  }
  head_ = -1;
  count_ = 0;
  grip_.setIdentity();
  push(t_s);
  last_hand_position_[0] = hand_position[0];
  last_hand_position_[1] = hand_position[1];
  level_.setIdentity();
  if (settings_.level_at_start) {
    // The smallest rotation taking the sample's body z onto the world's: what is left is yaw.
    const Eigen::Vector3d z =
        model::rotation_from_quaternion(vision.quaternion.normalized()).col(2);
    level_ = Eigen::Quaterniond::FromTwoVectors(z, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }
  R_vision_ = levelled(vision.quaternion);
  t_vision_ = t_s;  // the resting box: the sample stands for the start instant
  R_anchor_ = R_vision_;
  t_anchor_ = t_s;
  pending_ = false;
  t_seen_ = t_s;
  R_ = R_vision_;
  omega_.setZero();
  innovation_rad_ = 0.0;
  force_residual_ = 0.0;
  force_difference_ = 0.0;
  vision_fresh_ = true;
  new_vision_ = false;
  vision_age_s_ = 0.0;
  t_last_ = t_s;
  started_ = true;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), mean_body = Eigen::Vector3d::Zero();
  for (int i = 0; i < 2; ++i) {
    mean += 0.5 * (hand_position[i] + settings_.ball_radius_m * (R_ * settings_.normal_body[i]));
    mean_body += 0.5 * settings_.contact_body[i];
  }
  position_ = mean - R_ * mean_body;
  return true;
}

bool StateEstimator::update(double t_s, const VisionSample& vision,
                            const Eigen::Vector3d hand_position[2],
                            const Eigen::Vector3d& pivot_world,
                            const Eigen::Vector3d hand_force[2],
                            const Eigen::Vector3d commanded_force[2]) noexcept {
  if (!started_ || !std::isfinite(t_s) || t_s < t_last_ || !finite(hand_position) ||
      !pivot_world.allFinite() || !finite(hand_force) || !finite(commanded_force)) {
    return false;
  }
  const double dt = t_s - t_last_;
  // This tick's turn of the grip: the frame of (ball 1, ball 2, pivot) now against the frame
  // the same pivot spanned with the balls' last positions. Degenerate (collinear): no turn.
  Eigen::Matrix3d F_last, F_now;
  if (grip_frame(last_hand_position_[0], last_hand_position_[1], pivot_world, F_last) &&
      grip_frame(hand_position[0], hand_position[1], pivot_world, F_now)) {
    grip_ = orthonormal(F_now * F_last.transpose() * grip_);
  }
  last_hand_position_[0] = hand_position[0];
  last_hand_position_[1] = hand_position[1];
  push(t_s);

  // A new vision sample: innovation against the previous one carried forward by the grip.
  new_vision_ = false;
  const bool usable = vision.valid && std::isfinite(vision.t_s) && vision.t_s > t_seen_ &&
                      vision.t_s <= t_s && t_s - vision.t_s <= settings_.vision_max_age_s &&
                      vision.quaternion.allFinite() && vision.quaternion.norm() > 1e-9;
  if (usable) {
    t_seen_ = vision.t_s;
    const Eigen::Matrix3d R_new = levelled(vision.quaternion);
    // The estimate at the sample's instant, and its discrepancy with the sample.
    const Eigen::Matrix3d R_at_sample =
        sample_at(vision.t_s).R * sample_at(t_anchor_).R.transpose() * R_anchor_;
    const Eigen::Vector3d e = log_rotation(R_new * R_at_sample.transpose());
    const double angle = e.norm();
    // Confirmation: a sample far from the estimate waits for the next one.
    bool use = true, confirmed = false;
    const double confirm = settings_.vision_confirm_rad;
    if (confirm > 0.0) {
      if (pending_) {
        const Eigen::Matrix3d carried =
            sample_at(vision.t_s).R * sample_at(t_pending_).R.transpose() * R_pending_;
        confirmed = log_rotation(R_new * carried.transpose()).norm() < confirm;
        pending_ = false;
      }
      if (!confirmed && angle >= confirm) {
        pending_ = true;
        R_pending_ = R_new;
        t_pending_ = vision.t_s;
        use = false;
      }
    }
    if (use) {
      const Eigen::Matrix3d turned =
          sample_at(vision.t_s).R * sample_at(t_vision_).R.transpose();
      innovation_rad_ = log_rotation(R_new * (turned * R_vision_).transpose()).norm();
      double k = 1.0;  // the share of the discrepancy taken
      if (!confirmed && !snap_requested_ && settings_.vision_blend_s > 0.0 &&
          angle < settings_.vision_snap_rad) {
        k = 1.0 - std::exp(-std::max(0.0, vision.t_s - t_vision_) / settings_.vision_blend_s);
      }
      R_anchor_ = angle > 0.0
                      ? orthonormal(Eigen::AngleAxisd(k * angle, e / angle) * R_at_sample)
                      : R_at_sample;
      t_anchor_ = vision.t_s;
      R_vision_ = R_new;
      t_vision_ = vision.t_s;
      new_vision_ = true;
      snap_requested_ = false;
    }
  }
  vision_age_s_ = t_s - t_vision_;
  vision_fresh_ = vision_age_s_ <= settings_.vision_max_age_s;

  // Carried by the grip from the last vision-corrected instant (stale vision: the grip alone).
  const Eigen::Matrix3d R_next = orthonormal(grip_rotation_since(t_anchor_) * R_anchor_);

  if (dt > 0.0) {
    const Eigen::Vector3d raw = log_rotation(R_next * R_.transpose()) / dt;
    const double a = settings_.omega_filter_s > 0.0 ? dt / (settings_.omega_filter_s + dt) : 1.0;
    omega_ += a * (raw - omega_);
    const double r1 = hand_force[0].z() - commanded_force[0].z();
    const double r2 = hand_force[1].z() - commanded_force[1].z();
    const double b = settings_.force_filter_s > 0.0 ? dt / (settings_.force_filter_s + dt) : 1.0;
    force_residual_ += b * (r1 + r2 - force_residual_);
    force_difference_ += b * (r1 - r2 - force_difference_);
  }
  R_ = R_next;

  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), mean_body = Eigen::Vector3d::Zero();
  for (int i = 0; i < 2; ++i) {
    mean += 0.5 * (hand_position[i] + settings_.ball_radius_m * (R_ * settings_.normal_body[i]));
    mean_body += 0.5 * settings_.contact_body[i];
  }
  position_ = mean - R_ * mean_body;
  t_last_ = t_s;
  return true;
}

void StateEstimator::set_contact_body(int i, const Eigen::Vector3d& point) noexcept {
  if ((i == 0 || i == 1) && point.allFinite()) settings_.contact_body[i] = point;
}

}  // namespace pivot::runtime
