// A walk on the gait graph: detection, decisions at nodes, the quintic reference (docs/graph.md).

#include "pivot/graph/walker.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "pivot/common/check.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::graph {
namespace {

constexpr double kPi = 3.14159265358979323846;
// A retargeted edge gets at least this fraction of the new edge's duration.
constexpr double kMinRetargetFraction = 0.5;

double wrap_angle(double a) noexcept { return std::remainder(a, 2.0 * kPi); }

bool finite3(const Eigen::Vector3d& v) noexcept { return v.allFinite(); }

}  // namespace

const char* to_string(Cause cause) noexcept {
  switch (cause) {
    case Cause::kVision: return "vision";
    case Cause::kForce: return "force";
    case Cause::kWeights: return "weights";
    case Cause::kSolver: return "solver";
    default: return "none";
  }
}

const char* to_string(Status status) noexcept {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kDone: return "done";
    case Status::kNotStarted: return "not_started";
    case Status::kBadInput: return "bad_input";
    case Status::kNoPath: return "no_path";
  }
  return "unknown";
}

// ---- DisturbanceDetector --------------------------------------------------------------------

DisturbanceDetector::DisturbanceDetector(const Eigen::Vector3d& euler_threshold_rad,
                                         double force_threshold_n)
    : euler_threshold_(euler_threshold_rad), force_threshold_(force_threshold_n) {}

Cause DisturbanceDetector::check(const Eigen::Vector3d& euler, const Eigen::Vector3d& hand1_force,
                                 const Eigen::Vector3d& hand2_force) noexcept {
  if (!finite3(euler) || !finite3(hand1_force) || !finite3(hand2_force)) return Cause::kNone;
  if (!primed_) {
    primed_ = true;
    euler_pre_ = euler;
    f1_pre_ = hand1_force;
    f2_pre_ = hand2_force;
    euler_jump_.setZero();
    force_jump_ = 0.0;
    return Cause::kNone;
  }
  for (int i = 0; i < 3; ++i) euler_jump_[i] = std::abs(wrap_angle(euler[i] - euler_pre_[i]));
  force_jump_ = std::max((hand1_force - f1_pre_).norm(), (hand2_force - f2_pre_).norm());
  euler_pre_ = euler;
  f1_pre_ = hand1_force;
  f2_pre_ = hand2_force;
  if ((euler_jump_.array() >= euler_threshold_.array()).any()) return Cause::kVision;
  if (force_jump_ >= force_threshold_) return Cause::kForce;
  return Cause::kNone;
}

// ---- Segment --------------------------------------------------------------------------------

void Segment::evaluate(double t, Eigen::Vector3d& euler, Eigen::Vector3d& rate,
                       Eigen::Vector3d& accel) const noexcept {
  // Quintic from (p0, v0, a0) at τ = 0 to (p1, 0, 0) at τ = T (Biagiotti & Melchiorri, eq. 2.5
  // with v1 = a1 = 0); v0 = a0 = 0 gives the minimum-jerk 10s³ − 15s⁴ + 6s⁵.
  const double T = duration_s;
  const double tau = std::clamp(t - t_start, 0.0, T);
  if (tau >= T) {  // exactly at rest at the key pose (no round-off in the rates)
    euler = euler_end;
    rate.setZero();
    accel.setZero();
    return;
  }
  const Eigen::Vector3d h = euler_end - euler_start;
  const Eigen::Vector3d& v0 = rate_start;
  const Eigen::Vector3d& a0 = accel_start;
  const double T2 = T * T, T3 = T2 * T;
  const Eigen::Vector3d c3 = (20.0 * h - 12.0 * v0 * T - 3.0 * a0 * T2) / (2.0 * T3);
  const Eigen::Vector3d c4 = (-30.0 * h + 16.0 * v0 * T + 3.0 * a0 * T2) / (2.0 * T3 * T);
  const Eigen::Vector3d c5 = (12.0 * h - 6.0 * v0 * T - a0 * T2) / (2.0 * T3 * T2);
  const double t1 = tau, t2 = tau * tau, t3 = t2 * tau, t4 = t3 * tau, t5 = t4 * tau;
  euler = euler_start + v0 * t1 + 0.5 * a0 * t2 + c3 * t3 + c4 * t4 + c5 * t5;
  rate = v0 + a0 * t1 + 3.0 * c3 * t2 + 4.0 * c4 * t3 + 5.0 * c5 * t4;
  accel = a0 + 6.0 * c3 * t1 + 12.0 * c4 * t2 + 20.0 * c5 * t3;
}

// ---- Walker ---------------------------------------------------------------------------------

Walker::Walker(GaitGraph graph)
    : graph_(std::move(graph)),
      detector_(graph_.settings().euler_jump_threshold_rad,
                graph_.settings().force_jump_threshold_n),
      weights_(graph_.settings().weights) {
  const int max_steps = graph_.settings().max_steps;
  plan_.resize(kMaxPathEdges + 1);
  steps_.resize(static_cast<std::size_t>(max_steps));
  switches_.resize(static_cast<std::size_t>(2 * max_steps + 8));
  disturbances_.resize(static_cast<std::size_t>(2 * max_steps + 8));
}

Eigen::Vector3d Walker::pivot_body(int vertex) const noexcept {
  return settings().foot_body(vertex == kLeftFootVertex ? Foot::kLeft : Foot::kRight);
}

Foot Walker::pivot_foot() const noexcept {
  return plan_[0].pivot_vertex == kLeftFootVertex ? Foot::kLeft : Foot::kRight;
}

void Walker::start(double t0_s, const Eigen::Vector3d& box_position_world, double yaw_rad,
                   const WalkTarget& target) {
  if (!std::isfinite(t0_s) || !finite3(box_position_world) || !std::isfinite(yaw_rad)) {
    throw_invalid_argument("pivot::graph::Walker::start()",
                           "t0, box position and yaw must be finite");
  }
  int steps = target.steps;
  if (target.distance_m != 0.0) {
    check(std::isfinite(target.distance_m) && target.distance_m > 0.0, "pivot::graph::WalkTarget",
          "distance_m", target.distance_m, "> 0 (m), or 0 to use steps");
    steps = std::max(1, static_cast<int>(std::lround(2.0 * target.distance_m /
                                                      settings().step_length_m)));
  }
  check(steps >= 1 && steps <= settings().max_steps, "pivot::graph::WalkTarget", "steps", steps,
        "in 1.." + to_text(settings().max_steps) + " (Settings.max_steps)");
  started_ = true;
  done_ = false;
  no_path_ = false;
  disturbed_ = false;
  disturbance_cause_ = pending_cause_ = Cause::kNone;
  weights_ = settings().weights;
  detector_.reset();
  detecting_prev_ = false;
  holding_ = hold_at_node_ = false;
  holds_ = 0;
  held_s_ = 0.0;
  num_steps_ = num_switches_ = num_disturbances_ = 0;
  target_steps_ = steps;
  steps_started_ = 0;
  replans_ = decisions_ = 0;
  mode_ = Mode::kNone;
  open_step_ = -1;
  t_start_ = t_last_ = t0_s;
  yaw0_ = heading_ = yaw_rad;
  heading0_dir_ = Eigen::Vector2d(std::cos(yaw_rad), std::sin(yaw_rad));
  const Eigen::Vector3d euler0(0.0, 0.0, yaw_rad);
  const Eigen::Matrix3d R0 = model::rotation_from_euler(euler0);
  for (Foot f : {Foot::kRight, Foot::kLeft}) {
    foot_world_[static_cast<int>(f)] = box_position_world + R0 * settings().foot_body(f);
  }
  rest_ = ReferenceSample{};
  rest_.euler = euler0;
  rest_.box_position_world = box_position_world;
  rest_.pivot_vertex = kRightFootVertex;
  rest_.pivot_world = foot_world_[0];

  current_node_ = graph_.node_index(NodeKind::kRest);
  const SearchState s{current_node_, Foot::kRight, steps};
  ++decisions_;
  if (!plan_from(0, s, t0_s, heading_, euler0, kRightFootVertex, foot_world_[0])) {
    no_path_ = true;
    return;
  }
  begin_edge(plan_[0]);
}

Segment Walker::make_segment(int edge, const SearchState& from, double t_start, double heading,
                             const Eigen::Vector3d& euler_start, int prev_pivot_vertex,
                             const Eigen::Vector3d& prev_pivot_world) const noexcept {
  const Edge& e = graph_.edges()[edge];
  const Node& a = graph_.nodes()[e.from_node];
  const Node& b = graph_.nodes()[e.to_node];
  Segment seg;
  seg.edge = edge;
  seg.t_start = t_start;
  seg.duration_s = e.duration_s;
  seg.euler_start = euler_start;
  seg.before = from;
  seg.after = graph_.advance(from, edge);
  seg.heading_before = heading;
  seg.heading_after = heading + e.yaw_change_rad;
  seg.euler_end = b.key_euler;
  seg.euler_end.z() += seg.heading_after;
  // The foot that stays on the table: the SS foot of either end, else (hind edge on the table)
  // the foot of the next single support.
  if (a.support_vertex >= 0) {
    seg.pivot_vertex = a.support_vertex;
  } else if (b.support_vertex >= 0) {
    seg.pivot_vertex = b.support_vertex;
  } else {
    seg.pivot_vertex = foot_vertex(from.next_foot);
  }
  // Both feet are on the table at the start pose when the pivot changes (DS/QS nodes), so the new
  // pivot's world position follows from the old one and the start orientation.
  seg.pivot_world = prev_pivot_world + model::rotation_from_euler(euler_start) *
                                           (pivot_body(seg.pivot_vertex) -
                                            pivot_body(prev_pivot_vertex));
  return seg;
}

bool Walker::plan_from(int first, const SearchState& from, double t, double heading,
                       const Eigen::Vector3d& euler, int pivot_vertex,
                       const Eigen::Vector3d& pivot_world) noexcept {
  const Path path = graph_.best_path(from, disturbed_, weights_);
  if (path.empty()) return false;
  SearchState s = from;
  Eigen::Vector3d e = euler, pw = pivot_world;
  int pv = pivot_vertex;
  const int n = std::min(path.size, static_cast<int>(plan_.size()) - first);
  for (int i = 0; i < n; ++i) {
    Segment& seg = plan_[first + i];
    seg = make_segment(path.edges[i], s, t, heading, e, pv, pw);
    s = seg.after;
    t = seg.t_end();
    heading = seg.heading_after;
    e = seg.euler_end;
    pv = seg.pivot_vertex;
    pw = seg.pivot_world;
  }
  plan_size_ = first + n;
  plan_cost_ = path.cost;
  return true;
}

void Walker::replan_tail() noexcept {
  if (!started_ || done_ || no_path_ || plan_size_ == 0) return;
  ++replans_;
  const Segment c = plan_[0];
  if (graph_.nodes()[c.after.node].kind == NodeKind::kRest) {
    plan_size_ = 1;
    return;
  }
  if (!plan_from(1, c.after, c.t_end(), c.heading_after, c.euler_end, c.pivot_vertex,
                 c.pivot_world)) {
    plan_size_ = 1;
  }
}

void Walker::begin_edge(const Segment& seg) noexcept {
  const Edge& e = graph_.edges()[seg.edge];
  if (e.mode != Mode::kNone) {
    const bool room = num_switches_ < static_cast<int>(switches_.size());
    if (mode_ != Mode::kNone && e.mode != mode_ && room) {
      switches_[num_switches_++] =
          ModeSwitch{seg.t_start, mode_, e.mode,
                     pending_cause_ != Cause::kNone ? pending_cause_ : Cause::kWeights};
      pending_cause_ = Cause::kNone;
    }
    mode_ = e.mode;
  }
  if (e.is_step) {
    ++steps_started_;
    open_step_ = -1;
    if (num_steps_ < static_cast<int>(steps_.size())) {
      StepRecord& r = steps_[num_steps_];
      r = StepRecord{};
      r.mode = e.mode;
      r.pivot = graph_.nodes()[e.from_node].kind == NodeKind::kSsRight ? Foot::kRight : Foot::kLeft;
      r.t_start = seg.t_start;
      r.pivot_world = seg.pivot_world;
      open_step_ = num_steps_++;
    }
  }
}

void Walker::arrive(double /*t_arrival*/) noexcept {
  const Segment c = plan_[0];
  const Edge& e = graph_.edges()[c.edge];
  if (e.is_step && open_step_ >= 0) {
    StepRecord& r = steps_[open_step_];
    const Foot stance = r.pivot, swing = other(stance);
    const Eigen::Vector3d landing =
        c.pivot_world + model::rotation_from_euler(c.euler_end) *
                            (settings().foot_body(swing) - settings().foot_body(stance));
    r.t_end = c.t_end();
    r.mode = e.mode;
    r.landing_world = landing;
    r.advance_m = (landing - foot_world_[static_cast<int>(swing)]).head<2>().dot(heading0_dir_);
    foot_world_[static_cast<int>(swing)] = landing;
    foot_world_[static_cast<int>(stance)] = c.pivot_world;
    open_step_ = -1;
  }
  current_node_ = e.to_node;
  heading_ = c.heading_after;
  if (graph_.nodes()[e.to_node].kind == NodeKind::kRest) {
    done_ = true;
    fill_sample(c, c.t_end(), rest_);
    rest_.edge = -1;
    plan_size_ = 0;
    return;
  }
  ++decisions_;
  if (!plan_from(0, c.after, c.t_end(), c.heading_after, c.euler_end, c.pivot_vertex,
                 c.pivot_world)) {
    no_path_ = true;
    fill_sample(c, c.t_end(), rest_);
    rest_.edge = -1;
    plan_size_ = 0;
    return;
  }
  begin_edge(plan_[0]);
  if (hold_at_node_) {
    hold_at_node_ = false;
    hold(c.t_end());
  }
}

void Walker::retarget(double t) noexcept {
  const Segment c = plan_[0];
  if (!graph_.edges()[c.edge].is_step || t <= c.t_start || t >= c.t_end()) {
    replan_tail();
    return;
  }
  Eigen::Vector3d euler, rate, accel;
  c.evaluate(t, euler, rate, accel);
  if (!reaim(c, t, euler, rate, accel, (t - c.t_start) / c.duration_s)) replan_tail();
}

bool Walker::reaim(const Segment& c, double t, const Eigen::Vector3d& euler,
                   const Eigen::Vector3d& rate, const Eigen::Vector3d& accel,
                   double done_fraction) noexcept {
  if (!graph_.edges()[c.edge].is_step) return false;
  const Path path = graph_.best_path(c.before, disturbed_, weights_);
  if (path.empty() || path.edges[0] == c.edge) return false;
  // The new edge from the step's SS node, started from the given reference state (Ψ, Ψ̇, Ψ̈
  // continuous), over what is left of it (at least kMinRetargetFraction).
  Segment seg = make_segment(path.edges[0], c.before, c.t_start, c.heading_before, c.euler_start,
                             c.pivot_vertex, c.pivot_world);
  seg.euler_start = euler;
  seg.rate_start = rate;
  seg.accel_start = accel;
  seg.t_start = t;
  seg.duration_s = std::max(1.0 - done_fraction, kMinRetargetFraction) * seg.duration_s;
  plan_[0] = seg;
  const Mode new_mode = graph_.edges()[seg.edge].mode;
  if (new_mode != mode_ && num_switches_ < static_cast<int>(switches_.size())) {
    switches_[num_switches_++] = ModeSwitch{
        t, mode_, new_mode, pending_cause_ != Cause::kNone ? pending_cause_ : Cause::kWeights};
    pending_cause_ = Cause::kNone;
  }
  mode_ = new_mode;
  if (open_step_ >= 0) steps_[open_step_].mode = new_mode;
  replan_tail();
  return true;
}

void Walker::on_detection(double t, Cause cause) noexcept {
  if (num_disturbances_ < static_cast<int>(disturbances_.size())) {
    disturbances_[num_disturbances_++] = DisturbanceEvent{t, cause};
  }
  const bool first = !disturbed_;
  if (first) {  // J_dst is latched: the costs change once
    disturbed_ = true;
    disturbance_cause_ = cause;
    pending_cause_ = cause;
    // A failing solver does not re-aim the swing in progress (a new manoeuvre on stale forces):
    // the re-plan takes effect at the next node.
    if (settings().retarget_on_disturbance && cause != Cause::kSolver) {
      retarget(t);
    } else {
      replan_tail();
    }
  }
  // Stop and wait (Sec. IV-C), after the re-plan so that the edge held is the one chosen: on
  // the detection that latches J_dst (or during its hold). Later ones find the walk in the
  // stable mode, and a heavy load keeps firing the detectors (a bottle's share moves between
  // the hands at each change of support foot): holding on each would be a stop-and-go.
  // reset_disturbance() re-arms it. A failing solver slows down through the re-plan alone.
  if (settings().hold_on_disturbance && cause != Cause::kSolver && (first || holding_)) {
    hold(t);
  }
}

bool Walker::hold(double t_s) noexcept {
  if (!started_ || done_ || no_path_ || plan_size_ == 0 || !std::isfinite(t_s)) return false;
  if (holding_) {
    follow_hold(t_s);
    hold_min_until_ = std::max(hold_min_until_, t_s + settings().hold_min_s);
    return true;
  }
  Segment& c = plan_[0];
  const double old_end = c.t_end();
  const double from = std::max(t_s, c.t_start);
  // Near the end of the edge the box is nearly at its key pose (at rest there): stopping it
  // now and starting the last bit again would only add a jolt. The hold begins at the node.
  if (old_end - from < kHoldAtNodeS) {
    hold_at_node_ = true;
    return true;
  }
  // The edge in progress is cut at t_s: the reference stops there at once (a push presses a
  // foot onto the table while the swing goes on: every millimetre of braking is drag), and the
  // rest of the edge starts from that pose, at rest.
  const Segment uncut = c;  // the edge as planned, for the re-aim below
  Eigen::Vector3d euler, rate, accel;
  c.evaluate(from, euler, rate, accel);
  c.euler_start = euler;
  c.rate_start.setZero();
  c.accel_start.setZero();
  c.duration_s = std::max(old_end - from, kMinResumeS);
  c.t_start = t_s;
  const double shift = c.t_end() - old_end;
  for (int i = 1; i < plan_size_; ++i) plan_[i].t_start += shift;
  // A step held after J_dst was latched lands where the disturbed plan would land it (QS for
  // the switching controller): the box waits at rest, so the re-aimed swing starts at rest.
  if (disturbed_ && settings().reaim_held_step) {
    reaim(uncut, t_s, euler, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
          (from - uncut.t_start) / uncut.duration_s);
  }
  holding_ = true;
  ++holds_;
  hold_start_ = hold_clock_ = t_s;
  hold_min_until_ = t_s + settings().hold_min_s;
  hold_max_until_ = t_s + settings().hold_max_s;
  return true;
}

bool Walker::release_hold(double t_s) noexcept {
  if (!holding_ || !std::isfinite(t_s) || t_s < hold_min_until_) return false;
  end_hold(t_s);
  return true;
}

void Walker::follow_hold(double t) noexcept {
  const double dt = t - hold_clock_;
  if (!(dt > 0.0)) return;
  for (int i = 0; i < plan_size_; ++i) plan_[i].t_start += dt;
  hold_clock_ = t;
}

void Walker::end_hold(double t) noexcept {
  follow_hold(t);
  held_s_ += hold_clock_ - hold_start_;
  holding_ = false;
}

Status Walker::update(double t_s) noexcept {
  if (!started_) return Status::kNotStarted;
  if (!std::isfinite(t_s)) return Status::kBadInput;
  if (holding_) {
    if (t_s >= hold_max_until_) {
      end_hold(hold_max_until_);  // the plan waited until then and runs on from there
    } else {
      follow_hold(t_s);
    }
  }
  while (!done_ && !no_path_ && plan_size_ > 0 && t_s >= plan_[0].t_end()) {
    arrive(plan_[0].t_end());
  }
  t_last_ = std::max(t_last_, t_s);
  if (done_) return Status::kDone;
  if (no_path_) return Status::kNoPath;
  return Status::kOk;
}

Status Walker::update(double t_s, const Eigen::Vector3d& euler_measured,
                      const Eigen::Vector3d& hand1_force,
                      const Eigen::Vector3d& hand2_force) noexcept {
  const Status status = update(t_s);
  if (status != Status::kOk) return status;
  if (!settings().detect_disturbances) return status;
  // Always compare successive samples (the detector must see the sample before a jump).
  const Cause cause = detector_.check(euler_measured, hand1_force, hand2_force);
  const bool detecting = cause != Cause::kNone &&
                         t_s >= t_start_ + settings().detection_start_delay_s;
  // Log onsets only: a jump spread over several successive samples is one disturbance.
  if (detecting && !detecting_prev_) on_detection(t_s, cause);
  detecting_prev_ = detecting;
  return done_ ? Status::kDone : Status::kOk;
}

void Walker::fill_sample(const Segment& seg, double t, ReferenceSample& out) const noexcept {
  Eigen::Vector3d accel;
  seg.evaluate(t, out.euler, out.euler_rate, accel);
  out.omega_body = model::euler_rate_matrix_inverse(out.euler) * out.euler_rate;
  out.pivot_vertex = seg.pivot_vertex;
  out.pivot_world = seg.pivot_world;
  out.box_position_world =
      seg.pivot_world - model::rotation_from_euler(out.euler) * pivot_body(seg.pivot_vertex);
  out.edge = t < seg.t_end() ? seg.edge : -1;
}

ReferenceSample Walker::reference_at(double t_s) const noexcept {
  if (!started_ || done_ || no_path_ || plan_size_ == 0) return rest_;
  ReferenceSample out;
  if (holding_) {  // the held pose, at rest, over the whole horizon
    fill_sample(plan_[0], plan_[0].t_start, out);
    return out;
  }
  for (int i = 0; i < plan_size_; ++i) {
    if (t_s < plan_[i].t_end() || i == plan_size_ - 1) {
      fill_sample(plan_[i], t_s, out);
      return out;
    }
  }
  return out;
}

Status Walker::sample_reference(double t_s, double period_s,
                                Eigen::Ref<Eigen::MatrixXd> x_ref) const noexcept {
  if (!started_) return Status::kNotStarted;
  if (x_ref.rows() != 6 || !std::isfinite(t_s) || !(std::isfinite(period_s) && period_s > 0.0)) {
    return Status::kBadInput;
  }
  for (Eigen::Index j = 0; j < x_ref.cols(); ++j) {
    const ReferenceSample r = reference_at(t_s + static_cast<double>(j + 1) * period_s);
    x_ref.block<3, 1>(0, j) = r.euler;
    x_ref.block<3, 1>(3, j) = r.omega_body;
  }
  if (done_) return Status::kDone;
  if (no_path_) return Status::kNoPath;
  return Status::kOk;
}

bool Walker::set_cost_weights(const CostWeights& w) noexcept {
  if (!finite_non_negative(w.alpha_g) || !finite_non_negative(w.beta_g) ||
      !finite_non_negative(w.gamma_g)) {
    return false;
  }
  weights_ = w;
  replan_tail();
  return true;
}

void Walker::flag_disturbance(double t_s, Cause cause) noexcept {
  if (!started_ || done_ || !std::isfinite(t_s)) return;
  on_detection(t_s, cause == Cause::kNone ? Cause::kVision : cause);
}

void Walker::postpone(double dt_s) noexcept {
  if (!started_ || done_ || !std::isfinite(dt_s) || dt_s <= 0.0) return;
  for (int i = 0; i < plan_size_; ++i) plan_[i].t_start += dt_s;
  if (holding_) hold_clock_ += dt_s;  // the hold already made the plan wait that long
  // The sample before the gap is no baseline for a jump: the first one after it only primes.
  detector_.reset();
  detecting_prev_ = false;
}

void Walker::reset_disturbance() noexcept {
  disturbed_ = false;
  disturbance_cause_ = pending_cause_ = Cause::kNone;
  detector_.reset();
  replan_tail();
}

}  // namespace pivot::graph
