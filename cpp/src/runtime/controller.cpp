#include "pivot/runtime/controller.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pivot/common/check.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::runtime {

namespace {
constexpr double kTwoPi = 6.283185307179586;
constexpr const char* kArmSettings = "pivot::runtime::ArmSettings";
constexpr const char* kStart = "pivot::runtime::Controller::start()";

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) noexcept {
  return std::chrono::duration<double>(b - a).count();
}

/// The yaw equal to `yaw` modulo 2π that is nearest to `near` (the reference does not wrap).
double unwrap_near(double yaw, double near) noexcept {
  return near + std::remainder(yaw - near, kTwoPi);
}
}  // namespace

// Where hand i grips the box as configured (before any tracking): on the −y face (hand 0) or the
// +y face (hand 1), contact_ahead_m ahead of the centre and contact_height_m above it.
static mpc::HandContact nominal_contact(const ControllerSettings& s, int i) {
  const double side = i == 0 ? -1.0 : 1.0;
  mpc::HandContact c;
  c.point_body = {s.contact_ahead_m, side * s.box_size_m.y() / 2.0, s.contact_height_m};
  c.inward_normal_body = -side * Eigen::Vector3d::UnitY();
  return c;
}

static EstimatorSettings estimator_settings(const ControllerSettings& s) {
  EstimatorSettings e;
  e.ball_radius_m = s.ball_radius_m;
  for (int i = 0; i < 2; ++i) {
    e.contact_body[i] = nominal_contact(s, i).point_body;
    e.normal_body[i] = nominal_contact(s, i).inward_normal_body;
  }
  e.vision_max_age_s = s.sensing.vision_max_age_s;
  e.omega_filter_s = s.sensing.omega_filter_s;
  e.force_filter_s = s.sensing.force_filter_s;
  e.level_at_start = s.sensing.level_at_start;
  e.vision_blend_s = s.sensing.vision_blend_s;
  e.vision_snap_rad = s.sensing.vision_snap_rad;
  e.vision_confirm_rad = s.sensing.vision_confirm_rad;
  return e;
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
      x_ref_(6, settings.mpc.horizon),
      estimator_(estimator_settings(settings)) {
  for (int i = 0; i < 2; ++i) contact_[i] = nominal_contact(settings, i);
  x_ref_.setZero();
  const ArmSettings& a = settings.arms;
  if (a.enabled) {
    const kinematics::UrdfModel model = kinematics::load_urdf_file(a.urdf_path);
    for (int i = 0; i < 2; ++i) {
      arm_[i] = std::make_unique<kinematics::ArmKinematics>(model, a.base_link, a.tip_link[i],
                                                            a.min_joints, a.ik);
      const int n = arm_[i]->num_joints();
      if (n > kMaxArmJoints) {
        throw_invalid_argument(kArmSettings, "the chain " + a.base_link + " -> " + a.tip_link[i] +
                                                 " has " + to_text(n) + " joints, at most " +
                                                 to_text(kMaxArmJoints) + " are supported");
      }
      q_[i] = Eigen::VectorXd::Zero(n);
      qdot_[i] = Eigen::VectorXd::Zero(n);
    }
    base_position_ = a.base_position_world;
    base_rotation_ = model::rotation_from_quaternion(a.base_quaternion_world.normalized());
  }
}

void Controller::start(const Sensors& sensors, const graph::WalkTarget& target) {
  for (int i = 0; has_arms() && i < 2; ++i) {
    const int n = arm_[i]->num_joints();
    const JointVector& q = sensors.joint_position[i];
    check(q.size() == n && q.allFinite(), kStart,
          i == 0 ? "sensors.joint_position[0]" : "sensors.joint_position[1]", q,
          to_text(n) + " finite joint positions of " + arm_[i]->tip_link() + "'s arm");
  }
  if (!sensors_finite(sensors)) throw_invalid_argument(kStart, "NaN or Inf in the sensors");
  for (int i = 0; i < 2; ++i) {  // a new walk starts from the nominal grip
    contact_[i] = nominal_contact(settings_, i);
    estimator_.set_contact_body(i, contact_[i].point_body);
  }
  if (sensing()) {
    if (!estimator_.start(sensors.t_s, sensors.vision, sensors.hand_position)) {
      throw_invalid_argument(kStart,
                             "sensing mode needs a valid vision sample (the cameras' box pose) "
                             "and finite hand poses at the start");
    }
    box_position_ = estimator_.position();
    box_quaternion_ = estimator_.quaternion();
  } else {
    box_position_ = sensors.box_position;
    box_quaternion_ = sensors.box_quaternion.normalized();
  }
  box_omega_.setZero();
  t_start_ = t_prev_ = sensors.t_s;
  vision_detecting_ = force_detecting_ = false;
  load_changed_ = false;
  disturbed_node_ = -1;
  load_n_[0] = load_n_[1] = 0.0;
  const Eigen::Vector3d euler = model::euler_from_quaternion(box_quaternion_);
  check(!(std::abs(euler.x()) > 0.05 || std::abs(euler.y()) > 0.05), kStart,
        "the box's [roll, pitch, yaw]", euler, "flat (|roll|, |pitch| <= 0.05 rad)",
        "start the walk from the box resting on its bottom face");
  if (has_arms()) {
    const Eigen::Matrix3d R_box = model::rotation_from_quaternion(box_quaternion_);
    for (int i = 0; i < 2; ++i) {
      Eigen::Isometry3d T;
      q_[i] = sensors.joint_position[i];
      arm_[i]->fk(q_[i], T);
      grasp_[i] = R_box.transpose() * base_rotation_ * T.linear();
    }
  }
  walker_.start(sensors.t_s, box_position_, euler.z(), target);
  reference_head_ = -1;
  reference_count_ = 0;
  vision_error_rad_ = 0.0;
  push_reference(sensors.t_s, walker_.reference_at(sensors.t_s).euler);
  for (auto& imp : impedance_) imp.reset();
  for (auto& f : last_force_) f.setZero();
  last_command_ = Command{};
  last_command_.euler_reference = {0.0, 0.0, euler.z()};
  last_command_.position_reference = box_position_;
  anchor_vertex_ = -1;
  anchor_edge_ = -2;
  t_contact_track_ = sensors.t_s;
  faults_ = FaultCounters{};
  qp_failing_ = false;
  blind_ = false;
  settle_until_s_ = -1.0;
  started_ = true;
}

bool Controller::sensors_finite(const Sensors& s) const noexcept {
  bool ok = std::isfinite(s.t_s);
  if (sensing()) {
    for (int i = 0; i < 2 && !has_arms(); ++i) {
      ok = ok && s.hand_quaternion[i].allFinite() && s.hand_quaternion[i].norm() > 1e-9;
    }
  } else {
    ok = ok && s.box_position.allFinite() && s.box_quaternion.allFinite() &&
         s.box_quaternion.norm() > 1e-9 && s.box_linear_velocity.allFinite() &&
         s.box_angular_velocity.allFinite();
  }
  for (int i = 0; i < 2; ++i) {
    ok = ok && s.hand_position[i].allFinite() && s.hand_velocity[i].allFinite() &&
         s.hand_force[i].allFinite();
    if (has_arms()) {
      ok = ok && s.joint_position[i].size() == arm_[i]->num_joints() &&
           s.joint_position[i].allFinite();
    }
  }
  return ok;
}

// One tick, in the order the areas depend on each other (the header's chain). Each step is a
// private member below; they share the tick's state through the members they name.
TickStatus Controller::tick(const Sensors& s, Command& command) noexcept {
  const Clock::time_point t0 = Clock::now();
  if (!started_) {
    command = last_command_;
    command.sensor_sequence = s.sequence;
    command.status = TickStatus::kNotStarted;
    return command.status;
  }
  // State: the plant's box_* or the sensing estimator.
  if (!sensors_finite(s) || !estimate_state(s)) return hold_blind(s, command);
  // Ψ with yaw unwrapped near the reference (x0 − x_ref must not jump by 2π).
  const Eigen::Matrix3d R = model::rotation_from_quaternion(box_quaternion_);
  Eigen::Vector3d euler = model::euler_from_rotation(R);
  euler.z() = unwrap_near(euler.z(), last_command_.euler_reference.z());
  resume_after_blind(s.t_s);

  const graph::ReferenceSample ref = update_graph(s, euler);
  const Clock::time_point t_graph = Clock::now();
  const qp::Status qp_status = solve_mpc(s.t_s, euler, R);
  const Clock::time_point t_mpc = Clock::now();
  hand_commands(s, R, ref, command);
  const Clock::time_point t_impedance = Clock::now();
  if (has_arms()) arm_commands(s, command);
  const Clock::time_point t_end = Clock::now();
  timings_.graph_s = seconds(t0, t_graph);
  timings_.mpc_s = seconds(t_graph, t_mpc);
  timings_.impedance_s = seconds(t_mpc, t_impedance);
  timings_.ik_s = seconds(t_impedance, t_end);
  timings_.total_s = seconds(t0, t_end);
  return finish_command(s, ref, qp_status, command);
}

TickStatus Controller::hold_blind(const Sensors& s, Command& command) noexcept {
  ++faults_.bad_sensor_ticks;
  blind_ = true;
  // A glitch coasts on the last command; longer, hold: the last targets and forces, no motion
  // (a repeated velocity would keep the hands, and velocity-controlled arms, moving blind).
  command = last_command_;
  if (!(s.t_s - t_prev_ <= settings_.blind_coast_s + 1e-9)) {
    for (int i = 0; i < 2; ++i) {
      command.hand[i].velocity.setZero();
      command.joint_velocity[i].setZero();
    }
  }
  command.sensor_sequence = s.sequence;
  command.status = TickStatus::kBadSensors;
  return command.status;
}

void Controller::resume_after_blind(double t_s) noexcept {
  // Back from a blind stretch (bad sensors: the hands held the last command): the plan waits
  // for the time it was held, so the reference resumes where the hands are.
  if (!blind_) return;
  blind_ = false;
  const double blind_s = t_s - t_prev_ - settings_.period_s;
  const double held_s = blind_s - settings_.blind_coast_s;
  if (held_s > 0.5 * settings_.period_s) {
    walker_.postpone(held_s);
    faults_.postponed_s += held_s;
    settle_until_s_ = t_s + settings_.blind_settle_s;
  }
}

graph::ReferenceSample Controller::update_graph(const Sensors& s,
                                                const Eigen::Vector3d& euler) noexcept {
  // Disturbance check, node arrivals; no detection while settling after a blind stretch.
  const bool settling = s.t_s < settle_until_s_;
  if (sensing()) {
    walker_.update(s.t_s);
    if (!settling) detect(s);
    // A detected load is learnt into the hands' feedforward whatever the policy: integral action
    // is the controller's, not the gait switch's.
    const double tau =
        load_changed_ ? settings_.sensing.load_adapt_s : settings_.sensing.load_track_s;
    if (tau > 0.0 && s.t_s > t_prev_) {
      const double gain = std::min(1.0, (s.t_s - t_prev_) / tau);
      for (int i = 0; i < 2; ++i) {
        load_n_[i] += gain * (s.hand_force[i].z() - last_command_.hand[i].force.z());
      }
    }
  } else if (settling) {
    walker_.update(s.t_s);  // time only; the detector was reset by postpone and primes after
  } else {
    walker_.update(s.t_s, euler, s.hand_force[0], s.hand_force[1]);
  }
  // A hold (every policy's stop on a detection) ends once the evidence has died
  // down: in sensing mode both force residuals back under half their thresholds (a learnt load
  // brings them there); with the plant's state the walker's detector has no lasting evidence.
  if (walker_.holding()) {
    const SensingSettings& d = settings_.sensing;
    const bool quiet =
        !sensing() ||
        (std::abs(estimator_.force_residual_n()) < 0.5 * d.force_residual_threshold_n &&
         std::abs(estimator_.force_difference_n()) < 0.5 * d.force_difference_threshold_n);
    if (quiet) walker_.release_hold(s.t_s);
  }
  t_prev_ = s.t_s;
  // The reference now and over the MPC's horizon.
  const graph::ReferenceSample ref = walker_.reference_at(s.t_s);
  push_reference(s.t_s, ref.euler);
  walker_.sample_reference(s.t_s, settings_.mpc.period_s, x_ref_);
  return ref;
}

qp::Status Controller::solve_mpc(double t_s, const Eigen::Vector3d& euler,
                                 const Eigen::Matrix3d& R) noexcept {
  x0_.head<3>() = euler;
  x0_.tail<3>() = R.transpose() * box_omega_;
  const mpc::Status built = mpc_.update(x0_, x_ref_, walker_.pivot_vertex(), contact_[0],
                                        contact_[1], settings_.ball_radius_m);
  qp::Status qp_status = qp::Status::kBadInput;
  if (built == mpc::Status::kOk) qp_status = mpc_.solve();
  if (t_s < injected_qp_until_s_) qp_status = injected_qp_status_;
  const bool solved = qp_status == qp::Status::kSolved;
  if (solved) {
    last_force_[0] = mpc_.hand1_force();
    last_force_[1] = mpc_.hand2_force();
  } else {
    // Fallback: the last solved forces, and (at the onset of a run of failures) a detection, so
    // the graph re-plans as for a disturbance: the switching controller slows down to QS.
    ++faults_.qp_failures;
    faults_.last_qp_failure = qp_status;
    if (!qp_failing_) {
      ++faults_.qp_failure_onsets;
      if (!walker_.done()) walker_.flag_disturbance(t_s, graph::Cause::kSolver);
    }
  }
  qp_failing_ = !solved;
  return qp_status;
}

void Controller::hand_commands(const Sensors& s, const Eigen::Matrix3d& R,
                               const graph::ReferenceSample& ref, Command& command) noexcept {
  // The ball centres at the reference pose, compliant (impedance) along the face under the
  // force error; the MPC's forces with at least the grip squeeze along the normal; the balls
  // turn with the box.
  const Eigen::Matrix3d R_ref = model::rotation_from_euler(ref.euler);
  const Eigen::Vector4d reference_quaternion = model::quaternion_from_rotation(R_ref);
  const Eigen::Vector3d omega_ref_world = R_ref * ref.omega_body;
  omega_reference_world_ = omega_ref_world;
  // The hands move the box about where its pivot really is: the pivot's measured position,
  // latched when an edge (or the pivot) begins. Aiming at the planned footprint instead makes
  // the two gripping hands drag the pivot across the table by the planning error.
  const int pivot = walker_.pivot_vertex();
  const Eigen::Vector3d& pivot_body = body_.shape().vertices()[pivot];
  if (pivot != anchor_vertex_ || walker_.current_edge() != anchor_edge_) {
    anchor_vertex_ = pivot;
    anchor_edge_ = walker_.current_edge();
    anchor_world_ = box_position_ + R * pivot_body;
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
  // Along the normals the position target holds the box across the grip: each ball's gap to
  // its target (at the reference pose) is split into the part both balls share (the box carried
  // sideways off the reference: a push, a sliding pivot) and the part they do not (a box wider
  // or narrower than believed, a squeeze). The normal target is the ball's own place plus the
  // shared part beyond normal_hold_band_m, so a plant's normal spring (hands.kp_normal) leaves
  // the force control of an undisturbed walk alone, resists the box being carried sideways, and
  // never squeezes (docs/plant.md, "The ball drive").
  Eigen::Vector3d targets[2], normals[2];
  double across[2];
  for (int i = 0; i < 2; ++i) {
    normals[i] = R * contact_[i].inward_normal_body;
    targets[i] = box_target + R_ref * contact_[i].point_body -
                 settings_.ball_radius_m * (R_ref * contact_[i].inward_normal_body);
    across[i] = normals[i].dot(targets[i] - s.hand_position[i]);
  }
  for (int i = 0; i < 2; ++i) {
    HandCommand& hand = command.hand[i];
    const Eigen::Vector3d& target = targets[i];
    const Eigen::Vector3d& n = normals[i];

    Eigen::Vector3d force = last_force_[i] + squeeze * n;
    force.z() += load_n_[i];

    const Eigen::Matrix3d tangent = Eigen::Matrix3d::Identity() - n * n.transpose();
    // The impedance law's f is the force ON the hand, -(force on the box): f - f_ref is
    // (commanded - measured) force on the box. A hand pushed harder than planned yields.
    impedance_[i].step(tangent * (force - s.hand_force[i]), settings_.period_s);
    const Eigen::Vector3d offset = tangent * impedance_[i].offset();

    const double shared = 0.5 * (across[i] - across[1 - i]);
    const double band = settings_.normal_hold_band_m;
    const double beyond = shared > band ? shared - band : (shared < -band ? shared + band : 0.0);
    hand.position = tangent * (target + offset) + (n.dot(s.hand_position[i]) + beyond) * n;
    const Eigen::Vector3d feed_forward =
        settings_.velocity_from_mpc_output && !qp_failing_
            ? Eigen::Vector3d(i == 0 ? mpc_.hand1_velocity() : mpc_.hand2_velocity())
            : Eigen::Vector3d(omega_ref_world.cross(target - anchor_world_));
    hand.velocity = feed_forward + tangent * impedance_[i].offset_rate();
    // The balls turn with the box. With the plant's truth: its measured orientation. In sensing
    // mode the estimate is carried by the hands themselves, so aiming them at it would feed the
    // hands' own rotation back (a camera error turns into a steady spin): they turn with the
    // reference instead, which the gripped box follows (a mismatch about the hands' line is a
    // spin of the balls on the faces, not a roll).
    hand.quaternion = sensing() ? reference_quaternion : box_quaternion_;
    hand.force = force;
    hand.normal = n;
  }
}

TickStatus Controller::finish_command(const Sensors& s, const graph::ReferenceSample& ref,
                                      qp::Status qp_status, Command& command) noexcept {
  const bool solved = qp_status == qp::Status::kSolved;
  command.mode = walker_.mode();
  command.node = walker_.current_node();
  command.pivot_vertex = walker_.pivot_vertex();
  command.steps_started = walker_.steps_started();
  command.done = walker_.done();
  command.euler_reference = ref.euler;
  command.position_reference = ref.box_position_world;
  command.qp_status = qp_status;
  command.qp_iterations = mpc_.qp_solver().iterations();
  command.sensor_sequence = s.sequence;
  command.status = command.done ? TickStatus::kDone
                                : (solved ? TickStatus::kOk : TickStatus::kQpNotSolved);
  last_command_ = command;
  return command.status;
}

bool Controller::estimate_state(const Sensors& s) noexcept {
  if (!sensing()) {
    box_position_ = s.box_position;
    box_quaternion_ = s.box_quaternion.normalized();
    box_omega_ = s.box_angular_velocity;
    return true;
  }
  // The grip turns about the pivot of the edge in progress, where the last estimate put it.
  const Eigen::Vector3d pivot_world =
      box_position_ + model::rotation_from_quaternion(box_quaternion_) *
                          body_.shape().vertices()[walker_.pivot_vertex()];
  const Eigen::Vector3d commanded[2] = {last_command_.hand[0].force, last_command_.hand[1].force};
  if (!estimator_.update(s.t_s, s.vision, s.hand_position, pivot_world, s.hand_force,
                         commanded)) {
    return false;
  }
  if (estimator_.new_vision()) track_contacts(s);
  box_position_ = estimator_.position();
  box_quaternion_ = estimator_.quaternion();
  box_omega_ = estimator_.angular_velocity();
  return true;
}

void Controller::track_contacts(const Sensors& s) noexcept {
  const double tau = settings_.sensing.contact_track_s;
  // Only while an edge is under way with its pivot latched (hand_commands): that vertex stands
  // on the table, so it fixes the box's position independently of where the balls touch.
  if (!(tau > 0.0) || walker_.done() || anchor_edge_ != walker_.current_edge() ||
      anchor_vertex_ != walker_.pivot_vertex() || anchor_edge_ < 0) {
    t_contact_track_ = s.vision.t_s;
    return;
  }
  const double dt = std::max(0.0, s.vision.t_s - t_contact_track_);
  t_contact_track_ = s.vision.t_s;
  const double k = 1.0 - std::exp(-dt / tau);
  const Eigen::Matrix3d& R = estimator_.rotation();
  const Eigen::Vector3d p = anchor_world_ - R * body_.shape().vertices()[anchor_vertex_];
  for (int i = 0; i < 2; ++i) {
    Eigen::Vector3d& point = contact_[i].point_body;
    const Eigen::Vector3d& n = contact_[i].inward_normal_body;
    const Eigen::Vector3d seen =
        R.transpose() * (s.hand_position[i] + settings_.ball_radius_m * (R * n) - p);
    // Low-pass toward where the ball is seen, along the face only (the face does not move).
    const Eigen::Vector3d step = seen - point;
    point += k * (step - n * n.dot(step));
    estimator_.set_contact_body(i, point);
  }
}

void Controller::push_reference(double t_s, const Eigen::Vector3d& euler) noexcept {
  reference_head_ = (reference_head_ + 1) % kReferenceHistory;
  reference_history_[reference_head_].t = t_s;
  reference_history_[reference_head_].R = model::rotation_from_euler(euler);
  if (reference_count_ < kReferenceHistory) ++reference_count_;
}

const Eigen::Matrix3d& Controller::reference_at_or_before(double t_s) const noexcept {
  int index = reference_head_;
  for (int k = 0; k < reference_count_ - 1; ++k) {
    if (reference_history_[index].t <= t_s) break;
    index = (index - 1 + kReferenceHistory) % kReferenceHistory;
  }
  return reference_history_[index].R;
}

double Controller::vision_error(const VisionSample& v) const noexcept {
  // The paper's Euler jump |Ψ_cur − Ψ_pre| compares two camera samples; walking alone turns the
  // box more than the threshold between samples, so ours compares the sample with where the
  // plan had the box at the sample's instant: the turn nobody planned.
  const Eigen::Matrix3d R_v = estimator_.levelled(v.quaternion);
  return Eigen::AngleAxisd(R_v * reference_at_or_before(v.t_s).transpose()).angle();
}

void Controller::detect(const Sensors& s) noexcept {
  if (!settings_.graph.detect_disturbances) return;
  const double t_s = s.t_s;
  const bool armed = t_s >= t_start_ + settings_.graph.detection_start_delay_s;
  const SensingSettings& d = settings_.sensing;
  if (estimator_.new_vision()) {
    vision_error_rad_ = vision_error(s.vision);
    const bool hit = armed && vision_error_rad_ >= d.innovation_threshold_rad;
    if (hit && !vision_detecting_) walker_.flag_disturbance(t_s, graph::Cause::kVision);
    vision_detecting_ = hit;
  }
  // Before a detection the learnt load is the slow learning's (load_track_s): it must not hide
  // a load from the detector, which sees what the hands carry beyond the MPC's forces.
  const double slow_sum = load_changed_ ? 0.0 : load_n_[0] + load_n_[1];
  const double slow_difference = load_changed_ ? 0.0 : load_n_[0] - load_n_[1];
  const bool force_hit =
      armed &&
      (std::abs(estimator_.force_residual_n() + slow_sum) >= d.force_residual_threshold_n ||
       std::abs(estimator_.force_difference_n() + slow_difference) >=
           d.force_difference_threshold_n);
  if (force_hit && !force_detecting_) {
    walker_.flag_disturbance(t_s, graph::Cause::kForce);
    load_changed_ = true;
  }
  force_detecting_ = force_hit;
  // From a detection to the end of the edge it came in, the cameras are believed whole: the
  // balls may have slid, and the grip under-reports what the box did until it is set down.
  if (force_hit || vision_detecting_ || walker_.holding()) {
    disturbed_node_ = walker_.current_node();
  }
  if (disturbed_node_ >= 0 && walker_.current_node() != disturbed_node_) disturbed_node_ = -1;
  if (disturbed_node_ >= 0) estimator_.request_snap();
}

void Controller::arm_commands(const Sensors& s, Command& command) noexcept {
  const ArmSettings& a = settings_.arms;
  for (int i = 0; i < 2; ++i) {
    const HandCommand& hand = command.hand[i];
    kinematics::ArmKinematics& arm = *arm_[i];
    q_[i] = s.joint_position[i];
    Eigen::Isometry3d T;
    arm.fk(q_[i], T);
    const Eigen::Vector3d p = base_position_ + base_rotation_ * T.translation();
    const Eigen::Matrix3d R_hand = base_rotation_ * T.linear();

    const Eigen::Vector3d& n = hand.normal;
    const Eigen::Matrix3d tangent = Eigen::Matrix3d::Identity() - n * n.transpose();
    const double force_error = (hand.force - s.hand_force[i]).dot(n);
    const Eigen::Vector3d v = hand.velocity + a.position_gain * (tangent * (hand.position - p)) +
                              (force_error / a.normal_damping) * n;
    const Eigen::Matrix3d R_target =
        model::rotation_from_quaternion(hand.quaternion) * grasp_[i];
    const Eigen::AngleAxisd error(R_target * R_hand.transpose());
    const Eigen::Vector3d w = (sensing() ? omega_reference_world_ : box_omega_) +
                              a.orientation_gain * error.angle() *
                                                            error.axis();
    kinematics::Vector6d twist;
    twist.head<3>() = base_rotation_.transpose() * v;
    twist.tail<3>() = base_rotation_.transpose() * w;
    if (!arm.velocity_ik(q_[i], twist, qdot_[i])) qdot_[i].setZero();
    // One scale for the whole arm keeps the hand's direction of motion.
    double scale = 1.0;
    for (int j = 0; j < qdot_[i].size(); ++j) {
      const double limit = a.velocity_limit_fraction * arm.velocity_limits()(j);
      if (limit > 0.0 && std::isfinite(limit)) {
        scale = std::max(scale, std::abs(qdot_[i](j)) / limit);
      }
    }
    command.joint_velocity[i] = qdot_[i] / scale;
  }
}

}  // namespace pivot::runtime
