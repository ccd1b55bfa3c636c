#pragma once
// A walk on the gait graph: disturbance detection (eqs. euler diff / force diff), the decision at
// each node (lowest J_path, first edge taken), and the reference over the MPC horizon (key poses
// interpolated with a quintic, minimum-jerk profile per edge). Yaw and position accumulate step
// by step: the support foot is fixed on the table during an edge and the box pose follows from
// it. start() may allocate nothing either; every buffer is sized in the constructor.

#include <Eigen/Core>
#include <array>
#include <vector>

#include "pivot/graph/gait_graph.hpp"

namespace pivot::graph {

/// What triggered a detection or a mode switch ("weights": the costs alone).
/// kSolver: the controller's QP failed (iteration cap, infeasible); the fallback re-plans like a
/// detection (the switching controller slows to QS).
enum class Cause { kNone = 0, kVision, kForce, kWeights, kSolver };
const char* to_string(Cause cause) noexcept;  ///< "none", "vision", "force", "weights", "solver"

/// Outcome of Walker::update / sample_reference.
enum class Status {
  kOk = 0,      ///< walking
  kDone,        ///< at REST after the last step; the reference holds the rest pose
  kNotStarted,  ///< start() not called
  kBadInput,    ///< NaN/Inf input, time before the start, wrong output size (nothing changed)
  kNoPath,      ///< no admissible path from the current node (the reference holds still)
};
const char* to_string(Status status) noexcept;

/// Thresholds on the change between successive samples: |Ψ_cur − Ψ_pre| >= Ψ_thr (any
/// component, yaw wrapped) → kVision; ‖f_i,cur − f_i,pre‖ >= f_thr (either hand) → kForce.
class DisturbanceDetector {
 public:
  DisturbanceDetector(const Eigen::Vector3d& euler_threshold_rad, double force_threshold_n);
  /// Forget the previous sample (the next check only primes).
  void reset() noexcept { primed_ = false; }
  /// Non-finite samples are ignored (they neither detect nor replace the previous sample).
  Cause check(const Eigen::Vector3d& euler, const Eigen::Vector3d& hand1_force,
              const Eigen::Vector3d& hand2_force) noexcept;
  const Eigen::Vector3d& last_euler_jump() const noexcept { return euler_jump_; }
  double last_force_jump() const noexcept { return force_jump_; }

 private:
  Eigen::Vector3d euler_threshold_;
  double force_threshold_;
  bool primed_ = false;
  Eigen::Vector3d euler_pre_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d f1_pre_{Eigen::Vector3d::Zero()}, f2_pre_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d euler_jump_{Eigen::Vector3d::Zero()};
  double force_jump_ = 0.0;
};

/// A walk's goal: a number of steps, or (distance_m > 0) a distance along the initial heading
/// (two steps move the box about one step length: steps = max(1, round(2 d / step_length))).
struct WalkTarget {
  int steps = 4;
  double distance_m = 0.0;
};

/// The reference at one instant.
struct ReferenceSample {
  Eigen::Vector3d euler{Eigen::Vector3d::Zero()};       ///< Ψ_ref [roll, pitch, yaw]
  Eigen::Vector3d euler_rate{Eigen::Vector3d::Zero()};  ///< Ψ̇_ref
  Eigen::Vector3d omega_body{Eigen::Vector3d::Zero()};  ///< ω_ref = W⁻¹(Ψ_ref) Ψ̇_ref
  Eigen::Vector3d box_position_world{Eigen::Vector3d::Zero()};  ///< CoM = p_pivot − R v_pivot
  int pivot_vertex{kRightFootVertex};  ///< the foot fixed on the table during this edge
  Eigen::Vector3d pivot_world{Eigen::Vector3d::Zero()};
  int edge{-1};  ///< graph edge index (-1 when holding still)
};

/// One planned motion: a quintic from (Ψ0, Ψ̇0, Ψ̈0) to (Ψ1, 0, 0) over duration_s.
struct Segment {
  int edge{-1};
  double t_start{0.0};
  double duration_s{1.0};
  Eigen::Vector3d euler_start{Eigen::Vector3d::Zero()};
  Eigen::Vector3d rate_start{Eigen::Vector3d::Zero()};
  Eigen::Vector3d accel_start{Eigen::Vector3d::Zero()};
  Eigen::Vector3d euler_end{Eigen::Vector3d::Zero()};
  int pivot_vertex{kRightFootVertex};
  Eigen::Vector3d pivot_world{Eigen::Vector3d::Zero()};
  SearchState before{};  ///< the search state at the start of the segment
  SearchState after{};   ///< the search state at the end of the segment
  double heading_before{0.0};  ///< accumulated heading (yaw of the key poses), rad
  double heading_after{0.0};
  double t_end() const noexcept { return t_start + duration_s; }
  /// Ψ, Ψ̇, Ψ̈ at time t (clamped into the segment).
  void evaluate(double t, Eigen::Vector3d& euler, Eigen::Vector3d& rate,
                Eigen::Vector3d& accel) const noexcept;
};

struct StepRecord {
  Mode mode{Mode::kNone};
  Foot pivot{Foot::kRight};  ///< the standing foot
  double t_start{0.0};
  double t_end{0.0};
  Eigen::Vector3d pivot_world{Eigen::Vector3d::Zero()};    ///< standing foot's footprint
  Eigen::Vector3d landing_world{Eigen::Vector3d::Zero()};  ///< swing foot's new footprint
  double advance_m{0.0};  ///< swing foot's move along the initial heading (the step length)
};

struct ModeSwitch {
  double t{0.0};
  Mode from_mode{Mode::kNone};
  Mode to_mode{Mode::kNone};
  Cause cause{Cause::kWeights};
};

struct DisturbanceEvent {
  double t{0.0};
  Cause cause{Cause::kNone};
};

class Walker {
 public:
  /// Sizes every buffer from graph.settings() (max_steps, horizon_edges).
  explicit Walker(GaitGraph graph);

  /// Begins a walk at REST: the box flat at box_position_world with the given yaw, first edge
  /// REST → SS_RIGHT at t0_s. Clears the logs and the disturbance latch. Throws
  /// std::invalid_argument on non-finite values or a target outside 1..max_steps.
  void start(double t0_s, const Eigen::Vector3d& box_position_world, double yaw_rad,
             const WalkTarget& target);

  /// Advances the walk to time t_s: disturbance check against the previous sample, node
  /// arrivals (a decision at each: lowest-cost path, first edge taken), re-plan on a detection.
  /// euler_measured: the box's [roll, pitch, yaw] (vision or estimate); hand forces in N.
  /// Allocates nothing, never throws.
  Status update(double t_s, const Eigen::Vector3d& euler_measured,
                const Eigen::Vector3d& hand1_force, const Eigen::Vector3d& hand2_force) noexcept;
  /// Time only (no disturbance check).
  Status update(double t_s) noexcept;

  /// x_ref for pivot::mpc::PivotMpc::update: column j = [Ψ_ref; ω_ref] at t_s + (j + 1) period_s,
  /// for j < x_ref.cols(); along the chosen path beyond the current edge, holding the last
  /// planned pose after it. x_ref must have 6 rows. Allocates nothing, never throws.
  Status sample_reference(double t_s, double period_s, Eigen::Ref<Eigen::MatrixXd> x_ref) const
      noexcept;
  /// The reference at one instant (same rules).
  ReferenceSample reference_at(double t_s) const noexcept;

  /// Changes α_g, β_g, γ_g from now on (the tail of the plan is re-planned). False (and no
  /// change) on negative or non-finite values.
  bool set_cost_weights(const CostWeights& weights) noexcept;
  /// Raise a detection from outside (e.g. a vision "push" flag); same effect as a threshold hit.
  void flag_disturbance(double t_s, Cause cause) noexcept;
  /// Clears the J_dst latch (the tail is re-planned).
  void reset_disturbance() noexcept;
  /// Delays the whole plan by dt_s > 0 (the edge in progress included): the reference at t is
  /// then what it was at t − dt_s. The controller calls it when its sensors come back after a
  /// blind stretch, so the walk resumes where its hands stopped instead of jumping ahead. The
  /// disturbance check restarts from the next sample (a jump across the gap is not one).
  void postpone(double dt_s) noexcept;
  /// Stops the walk where it is: from t_s the reference holds the pose it had at t_s, at rest
  /// (at once: braking would carry a foot the push pressed onto the table further), and the
  /// plan waits (node arrivals too). When the hold ends (release_hold, or
  /// Settings::hold_max_s after it began), the edge in progress runs on from that pose, at rest,
  /// to its key pose in the time it had left (at least kMinResumeS), and the plan follows. With
  /// less than kHoldAtNodeS of the edge left, the hold begins at its node instead (the key pose,
  /// at rest), before the next edge. A hold during a hold restarts its minimum (hold_min_s), not
  /// its maximum. Every policy holds on the detection that latches J_dst
  /// (Settings::hold_on_disturbance). A step (SS → DS/QS) held once J_dst is latched is re-aimed
  /// at the disturbed plan's best edge from its SS node when that is another one
  /// (Settings::reaim_held_step): after the hold the swing runs from the held pose, at rest, to
  /// that edge's key pose over max(1 − done, 0.5) of its duration.
  /// Returns false (nothing changed) when not walking or t_s is not finite.
  /// Allocates nothing.
  bool hold(double t_s) noexcept;
  /// Ends the hold at t_s if it has lasted Settings::hold_min_s; false otherwise (or when not
  /// holding). The controller calls it once its evidence of the disturbance has died down.
  bool release_hold(double t_s) noexcept;
  /// Shortest time the rest of an edge takes after a hold, s.
  static constexpr double kMinResumeS = 0.2;
  /// With less than this left of the edge in progress, a hold begins at its node, s.
  static constexpr double kHoldAtNodeS = 0.1;

  // --- state ---
  bool started() const noexcept { return started_; }
  bool done() const noexcept { return done_; }
  bool disturbed() const noexcept { return disturbed_; }
  bool holding() const noexcept { return holding_; }
  /// Holds begun since start(), and the time spent holding (the one under way included), s.
  int holds() const noexcept { return holds_; }
  double held_s() const noexcept { return held_s_ + (holding_ ? hold_clock_ - hold_start_ : 0.0); }
  Cause disturbance_cause() const noexcept { return disturbance_cause_; }
  const CostWeights& cost_weights() const noexcept { return weights_; }
  int target_steps() const noexcept { return target_steps_; }
  int steps_started() const noexcept { return steps_started_; }
  /// The last node reached (REST before the first edge ends).
  int current_node() const noexcept { return current_node_; }
  /// The edge in progress (-1 when done or no path).
  int current_edge() const noexcept { return done_ || plan_size_ == 0 ? -1 : plan_[0].edge; }
  /// Mode of the last DS/QS edge started (kNone before the first step).
  Mode mode() const noexcept { return mode_; }
  /// The support foot of the edge in progress.
  Foot pivot_foot() const noexcept;
  int pivot_vertex() const noexcept { return plan_[0].pivot_vertex; }
  const Eigen::Vector3d& pivot_world() const noexcept { return plan_[0].pivot_world; }
  double heading_rad() const noexcept { return heading_; }
  double initial_yaw_rad() const noexcept { return yaw0_; }
  /// Left / right foot's last footprint on the table (world).
  const Eigen::Vector3d& foot_world(Foot f) const noexcept {
    return foot_world_[static_cast<int>(f)];
  }
  /// The chosen plan: the edge in progress, then the rest of the lowest-cost path.
  int plan_size() const noexcept { return plan_size_; }
  const Segment& plan_segment(int i) const noexcept { return plan_[i]; }
  /// J_path of the chosen path at the last decision.
  double plan_cost() const noexcept { return plan_cost_; }
  int replans() const noexcept { return replans_; }
  int decisions() const noexcept { return decisions_; }

  // --- logs (preallocated; num_* entries valid) ---
  int num_steps() const noexcept { return num_steps_; }
  const StepRecord& step(int i) const noexcept { return steps_[i]; }
  int num_mode_switches() const noexcept { return num_switches_; }
  const ModeSwitch& mode_switch(int i) const noexcept { return switches_[i]; }
  int num_disturbances() const noexcept { return num_disturbances_; }
  const DisturbanceEvent& disturbance(int i) const noexcept { return disturbances_[i]; }

  const GaitGraph& graph() const noexcept { return graph_; }
  const Settings& settings() const noexcept { return graph_.settings(); }

 private:
  // Starts a segment for `edge` at t from the given state; the pivot chains from the previous.
  Segment make_segment(int edge, const SearchState& from, double t_start, double heading,
                       const Eigen::Vector3d& euler_start, int prev_pivot_vertex,
                       const Eigen::Vector3d& prev_pivot_world) const noexcept;
  // Fills plan_[first..] with the best path from the end of plan_[first-1] (or, first == 0,
  // from `from` at t): returns false if no path.
  bool plan_from(int first, const SearchState& from, double t, double heading,
                 const Eigen::Vector3d& euler, int pivot_vertex,
                 const Eigen::Vector3d& pivot_world) noexcept;
  void replan_tail() noexcept;
  void arrive(double t_arrival) noexcept;
  void begin_edge(const Segment& seg) noexcept;  // logs steps and mode switches
  void on_detection(double t, Cause cause) noexcept;
  void retarget(double t) noexcept;
  // Re-aims step segment c (plan_[0] before any change) at the best edge from its SS node, from
  // reference state (euler, rate, accel) at t, over max(1 − done_fraction, 0.5) of the new
  // edge's duration; then re-plans the tail. False (nothing changed) when c is no step or the
  // best edge is c's own.
  bool reaim(const Segment& c, double t, const Eigen::Vector3d& euler, const Eigen::Vector3d& rate,
             const Eigen::Vector3d& accel, double done_fraction) noexcept;
  void follow_hold(double t) noexcept;  // shifts the plan so that it waits until t
  void end_hold(double t) noexcept;
  Eigen::Vector3d pivot_body(int vertex) const noexcept;
  void fill_sample(const Segment& seg, double t, ReferenceSample& out) const noexcept;

  GaitGraph graph_;
  DisturbanceDetector detector_;
  CostWeights weights_;
  std::vector<Segment> plan_;  // capacity kMaxPathEdges, size plan_size_
  int plan_size_ = 0;
  double plan_cost_ = 0.0;
  std::vector<StepRecord> steps_;
  std::vector<ModeSwitch> switches_;
  std::vector<DisturbanceEvent> disturbances_;
  int num_steps_ = 0, num_switches_ = 0, num_disturbances_ = 0;

  bool started_ = false, done_ = false, no_path_ = false;
  bool disturbed_ = false;
  bool detecting_prev_ = false;  // the previous sample crossed a threshold
  Cause disturbance_cause_ = Cause::kNone;
  Cause pending_cause_ = Cause::kNone;  // consumed by the next mode switch
  int target_steps_ = 0, steps_started_ = 0;
  int current_node_ = -1;
  Mode mode_ = Mode::kNone;
  double t_last_ = 0.0;
  double t_start_ = 0.0;
  double yaw0_ = 0.0, heading_ = 0.0;
  Eigen::Vector2d heading0_dir_{1.0, 0.0};
  std::array<Eigen::Vector3d, 2> foot_world_{};
  int open_step_ = -1;  // index into steps_ of the step edge in progress
  int replans_ = 0, decisions_ = 0;
  ReferenceSample rest_{};  // the final rest pose (held when done)
  bool holding_ = false;
  double hold_start_ = 0.0, hold_clock_ = 0.0;  // when the hold began; the plan waits until
  double hold_min_until_ = 0.0, hold_max_until_ = 0.0;
  bool hold_at_node_ = false;  // a hold asked for near the end of an edge begins at its node
  int holds_ = 0;
  double held_s_ = 0.0;  // holds that have ended
};

}  // namespace pivot::graph
