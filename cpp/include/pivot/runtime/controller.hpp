#pragma once
// pivot::runtime::Controller — one controller tick, chaining the areas (docs/realtime.md,
// "One tick"):
//   sensors → state estimate → gait graph (disturbance check, mode, reference over the horizon)
//   → MPC (hand forces, hand velocities) → impedance (hand compliance) → hand commands.
// Deterministic; everything sized at construction; tick() allocates nothing and never throws.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "pivot/control/impedance.hpp"
#include "pivot/graph/walker.hpp"
#include "pivot/kinematics/arm_kinematics.hpp"
#include "pivot/model/paper_box.hpp"
#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"
#include "pivot/mpc/pivot_mpc.hpp"
#include "pivot/runtime/estimator.hpp"

namespace pivot::runtime {

/// Joint-space vectors of one arm: up to kMaxArmJoints entries, stored inline (no heap).
constexpr int kMaxArmJoints = 8;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxArmJoints, 1>;

/// What the plant measures each tick (world frame unless said otherwise).
struct Sensors {
  double t_s = 0.0;
  /// A number the caller may give each snapshot; the command computed from it carries it back
  /// (Command::sensor_sequence), so a caller of the real-time thread knows which sensors a
  /// command answers.
  std::uint64_t sequence = 0;
  Eigen::Vector3d box_position{Eigen::Vector3d::Zero()};
  Eigen::Vector4d box_quaternion{0.0, 0.0, 0.0, 1.0};  ///< (x, y, z, w)
  Eigen::Vector3d box_linear_velocity{Eigen::Vector3d::Zero()};
  Eigen::Vector3d box_angular_velocity{Eigen::Vector3d::Zero()};  ///< world frame
  Eigen::Vector3d hand_position[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d hand_velocity[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  /// The force each hand applies on the box (N).
  Eigen::Vector3d hand_force[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  bool hand_in_contact[2]{true, true};
  /// Joint positions (rad) of the arm serving each hand, shoulder first; used only when the
  /// controller drives arms (ControllerSettings::arms.enabled), empty otherwise.
  JointVector joint_position[2]{};
  /// Sensing mode only (ControllerSettings::sensing): the newest camera estimate, and the hands'
  /// orientations (robot kinematics; with arms they come from FK of joint_position instead).
  VisionSample vision{};
  Eigen::Vector4d hand_quaternion[2]{{0.0, 0.0, 0.0, 1.0}, {0.0, 0.0, 0.0, 1.0}};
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
  kBadSensors,    ///< NaN/Inf in the sensors: the last command held (its velocities zeroed)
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
  /// Joint velocities (rad/s) for each arm, from IK of the hand commands; empty without arms.
  JointVector joint_velocity[2]{};
  /// Sensors::sequence of the snapshot this command was computed from.
  std::uint64_t sensor_sequence = 0;
};

/// The arm layer: turns the hand commands into joint velocities of two velocity-controlled arms
/// (the SDA5F on its FS100). Per hand, with n the inward normal and P = I − n nᵀ,
///   v = v_ref + k_p P (p_ref − p) + n (f_ref − f)·n / D_n     (position along the face,
///                                                              admittance along the normal)
///   ω = ω_box + k_r log(R_ref R_grasp R_handᵀ)               (the ball turns with the box)
/// and q̇ = velocity IK of [v; ω] in the arm's base frame, scaled uniformly into the joint
/// velocity limits. p and R_hand come from FK of the measured joints; R_grasp is the hand's
/// orientation in the box frame, latched by Controller::start.
struct ArmSettings {
  bool enabled = false;
  std::string urdf_path;
  std::string base_link = "torso_link_b1";  ///< the chains' base (fixed while walking)
  /// Tip (ball centre) link of the arm serving hand 1 (the box's −y face) and hand 2 (+y).
  std::string tip_link[2] = {"arm_left_ball", "arm_right_ball"};
  int min_joints = 6;
  /// Pose of base_link in the world (the robot's placement, torso angle included).
  Eigen::Vector3d base_position_world{Eigen::Vector3d::Zero()};
  Eigen::Vector4d base_quaternion_world{0.0, 0.0, 0.0, 1.0};  ///< (x, y, z, w)
  double position_gain = 20.0;     ///< k_p, 1/s
  double normal_damping = 1000.0;  ///< D_n, N·s/m (stable when k_contact·period/D_n < 1)
  double orientation_gain = 5.0;   ///< k_r, 1/s
  double velocity_limit_fraction = 1.0;  ///< of the URDF's joint velocity limits, (0, 1]
  kinematics::IkSettings ik{};

  /// Throws std::invalid_argument naming the field (only checked when enabled).
  void validate() const;
};

/// Where the controller's box state comes from.
enum class StateSource {
  kPlant = 0,  ///< Sensors::box_* (ground truth of a simulator, or an external estimator)
  kSensing,    ///< StateEstimator: vision + hand kinematics + wrist forces; box_* ignored
};
const char* to_string(StateSource source) noexcept;  ///< "plant", "sensing"

/// Sensing mode (issue 5): the estimator's filters and the disturbance detection on its
/// evidence. A detection raises the walker's J_dst (re-plan; DS → QS):
///   vision  at a new camera sample, the rotation the hands do not explain ≥ innovation
///           threshold (a push turning the box in the grip or about the hands' line);
///   force   |Σ f_z measured − Σ f_z commanded| (low-passed) ≥ force threshold (a load the
///           model does not know, e.g. a bottle), or the two hands' residuals differ by the
///           difference threshold (a push or load off the hands' midline, e.g. down on the
///           hind edge: the table carries it, so the sum hardly changes).
/// Both only after graph.detection_start_delay_s; onsets only. Every policy then holds
/// (graph::Settings::hold_on_disturbance) until both force residuals are back under half their
/// thresholds.
struct SensingSettings {
  StateSource source = StateSource::kPlant;
  double vision_max_age_s = 0.25;
  double omega_filter_s = 0.03;
  double force_filter_s = 0.05;
  double innovation_threshold_rad = model::deg_to_rad(2.0);
  double force_residual_threshold_n = 5.0;
  double force_difference_threshold_n = 4.5;
  /// The estimator's levelling at start (EstimatorSettings::level_at_start).
  bool level_at_start = true;
  /// The estimator's vision correction (EstimatorSettings::vision_blend_s, vision_snap_rad).
  double vision_blend_s = 10.0;
  double vision_snap_rad = model::deg_to_rad(2.0);
  double vision_confirm_rad = model::deg_to_rad(3.0);  ///< EstimatorSettings::vision_confirm_rad
  /// After a force detection, the unexpected load is learnt into each hand's vertical
  /// feedforward: load_i += (f_i,z measured − f_i,z commanded) · dt / load_adapt_s (0: off). The
  /// hands then carry it without sagging into their compliance, each its own share (a load off
  /// the support foot's line needs more on one hand than on the other). Every policy learns it:
  /// integral action is the controller's, not the gait switch's (docs/sensing.md).
  double load_adapt_s = 0.3;
  /// Before any force detection the same law runs slowly, with this time constant (0: off):
  /// a load under the force threshold (a light bottle nobody feels) is learnt too, over a few
  /// seconds, while the short transients of lifts and landings average out (docs/sensing.md).
  double load_track_s = 3.0;
  /// Where each ball touches its face, re-estimated at every camera sample while the box walks:
  /// with the box's orientation from the estimate and its position from the pivot of the edge in
  /// progress (which stands on the table), the ball's contact point in the box's frame, its
  /// components along the face low-passed with this time constant (0: off, the nominal points).
  /// A push that turns the box in the grip slides the balls along the faces; the hands' targets
  /// and the MPC's lever arms then use the points the balls really touch (docs/sensing.md).
  double contact_track_s = 0.2;
  void validate() const;  ///< throws std::invalid_argument naming the field
};

/// Wall time of the parts of the last tick, seconds (steady clock).
struct TickTimings {
  double graph_s = 0.0;      ///< disturbance check, node arrivals, reference sampling
  double mpc_s = 0.0;        ///< QP build and solve
  double impedance_s = 0.0;  ///< hand commands (impedance, grip)
  double ik_s = 0.0;         ///< arm layer (FK, velocity IK); 0 without arms
  double total_s = 0.0;
};

/// Everything the controller needs, validated once (validate() throws std::invalid_argument).
/// Every default is the paper's configuration (python/pivotcpp/configs/paper.toml, mapped onto
/// these fields by pivotcpp.settings; docs/configuration.md): ControllerSettings{} is the
/// controller the paper describes, on the paper's box (model::kPaperBox).
struct ControllerSettings {
  Eigen::Vector3d box_size_m{model::kPaperBox.size_m()};
  double box_mass_kg = model::kPaperBox.mass_kg;
  /// Hands on the ∓y faces at body x = contact_ahead_m (ahead of the CoM, away from the hind
  /// edge at −x: two point contacts cannot resist a moment about their line; docs/math.md,
  /// "Where the hands hold the box"), height contact_height_m.
  double contact_ahead_m = model::kPaperBox.contact_ahead_m;
  double contact_height_m = model::kPaperBox.contact_height_m;
  double ball_radius_m = model::kPaperBox.ball_radius_m;
  /// The normal force each hand applies at least (grip), N.
  double min_squeeze_n = 30.0;
  /// Along the normals the hands' position targets hold the box across the grip only where the
  /// error both hands share exceeds this band (m): within it the normal is force-controlled as
  /// the MPC assumes (the largest shared error of an undisturbed walk is 1.44 mm, DS;
  /// docs/plant.md, "The ball drive").
  double normal_hold_band_m = 0.0015;
  /// The hands' feed-forward velocity along the faces: false, the reference's (ω_ref × the
  /// hand's lever about the measured pivot); true, the MPC's output equation (its predicted
  /// motion over the first period, Y = C_out X, docs/math.md M9), the reference's when the QP
  /// did not solve.
  bool velocity_from_mpc_output = false;
  mpc::Settings mpc{};
  graph::Settings graph{};
  control::ImpedanceGains impedance{};
  /// Control period (s): the impedance integrates over it.
  double period_s = 0.01;
  /// Bad sensors (a blind stretch): for up to blind_coast_s the last command goes on unchanged
  /// (a glitch of a sample or two); after that it is held with its velocities zeroed (hands and
  /// arms stop) and, when the sensors return, the plan waits for the time held.
  double blind_coast_s = 0.03;
  /// After a hold, no disturbance is detected for this long: stopping and restarting the hands
  /// is a force transient of the controller's own.
  double blind_settle_s = 0.3;
  /// Optional arm layer (IK to joint velocities); off: hand commands only.
  ArmSettings arms{};
  /// Where the box state comes from (default: the plant's box_* sensors).
  SensingSettings sensing{};

  void validate() const;
};

/// What went wrong since Controller::start, and how the controller answered (tick statuses).
struct FaultCounters {
  /// Ticks with NaN/Inf (or missing joints) in the sensors: the previous command was held.
  int bad_sensor_ticks = 0;
  /// Time the walk's plan was delayed by after blind stretches (graph::Walker::postpone), s.
  double postponed_s = 0.0;
  /// Ticks whose QP did not solve: the last solved forces were reused.
  int qp_failures = 0;
  /// Runs of failing QPs; each raised a walker detection with graph::Cause::kSolver (re-plan:
  /// the switching controller slows to QS).
  int qp_failure_onsets = 0;
  /// The last failing QP's status (kNotSolved if none failed).
  qp::Status last_qp_failure = qp::Status::kNotSolved;
};

class Controller {
 public:
  explicit Controller(const ControllerSettings& settings);

  /// Begins the walk from the box's pose in `sensors` (it must be resting flat): the graph
  /// starts at REST at sensors.t_s. With arms, also latches each hand's grasp orientation from
  /// FK of sensors.joint_position. Throws std::invalid_argument on a bad pose, target or joint
  /// vector.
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
  /// Where the last tick spent its time.
  const TickTimings& last_timings() const noexcept { return timings_; }
  bool has_arms() const noexcept { return arm_[0] != nullptr; }
  bool sensing() const noexcept { return settings_.sensing.source == StateSource::kSensing; }
  /// The sensing-mode estimator (its state is meaningful only in sensing mode).
  const StateEstimator& estimator() const noexcept { return estimator_; }
  /// Sensing mode: the vision detector's last evidence, the rotation between the newest camera
  /// sample and the reference at its instant (sensing.innovation_thr_deg flags it), rad.
  double vision_error_rad() const noexcept { return vision_error_rad_; }
  /// The box state the last tick used: position, orientation (x, y, z, w), world angular rate.
  const Eigen::Vector3d& box_position() const noexcept { return box_position_; }
  const Eigen::Vector4d& box_quaternion() const noexcept { return box_quaternion_; }
  const Eigen::Vector3d& box_angular_velocity() const noexcept { return box_omega_; }
  /// Sensing mode: the extra vertical force each hand carries for a load learnt after a force
  /// detection (SensingSettings::load_adapt_s), N.
  double learnt_load_n(int i) const noexcept { return load_n_[i]; }
  /// The kinematics of the arm serving hand i (0 or 1); requires has_arms().
  const kinematics::ArmKinematics& arm(int i) const { return *arm_[i]; }

  /// Faults met since start() (docs/reliability.md).
  const FaultCounters& faults() const noexcept { return faults_; }
  /// The QP's iteration cap from the next tick on (a real-time budget); false and no change
  /// unless max_iterations > 0. Allocates nothing.
  bool set_qp_max_iterations(int max_iterations) noexcept {
    return mpc_.qp_solver().set_max_iterations(max_iterations);
  }
  /// Fault injection for tests and robustness studies: every tick with sensors.t_s < until_t_s
  /// discards the QP's answer as if the solver had returned `status` (kInfeasible,
  /// kMaxIterations or kBadInput; kSolved clears the injection), so the fallback runs.
  void inject_qp_fault(qp::Status status, double until_t_s) noexcept {
    injected_qp_status_ = status;
    injected_qp_until_s_ = status == qp::Status::kSolved ? -1.0 : until_t_s;
  }

 private:
  // The steps of tick(), in order.
  bool sensors_finite(const Sensors& s) const noexcept;
  bool estimate_state(const Sensors& s) noexcept;  // fills box_*_ (plant or sensing)
  // Sensing: the balls' contact points from the camera sample just used and the edge's pivot.
  void track_contacts(const Sensors& s) noexcept;
  // Bad sensors: the last command again, its velocities zeroed after blind_coast_s.
  TickStatus hold_blind(const Sensors& s, Command& command) noexcept;
  // Good sensors after bad ones: the plan waits for the time the hands held.
  void resume_after_blind(double t_s) noexcept;
  // Detection, node arrivals, holds; fills x_ref_ and returns the reference now.
  graph::ReferenceSample update_graph(const Sensors& s, const Eigen::Vector3d& euler) noexcept;
  void detect(const Sensors& s) noexcept;  // sensing-mode detection
  // The vision detector's evidence at a new camera sample: the rotation between the sample and
  // the reference at the sample's instant, rad.
  double vision_error(const VisionSample& v) const noexcept;
  void push_reference(double t_s, const Eigen::Vector3d& euler) noexcept;
  const Eigen::Matrix3d& reference_at_or_before(double t_s) const noexcept;
  // x0 → QP → last_force_ (or the fallback and its fault bookkeeping).
  qp::Status solve_mpc(double t_s, const Eigen::Vector3d& euler,
                       const Eigen::Matrix3d& R) noexcept;
  // Hand targets, velocities, forces (grip squeeze, learnt load) and the impedance.
  void hand_commands(const Sensors& s, const Eigen::Matrix3d& R,
                     const graph::ReferenceSample& ref, Command& command) noexcept;
  void arm_commands(const Sensors& s, Command& command) noexcept;
  // The walk's state into the command; the command becomes last_command_.
  TickStatus finish_command(const Sensors& s, const graph::ReferenceSample& ref,
                            qp::Status qp_status, Command& command) noexcept;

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
  double t_contact_track_ = 0.0;  // the camera sample the contact points last moved on
  bool started_ = false;
  // Arm layer (null without arms).
  std::unique_ptr<kinematics::ArmKinematics> arm_[2];
  Eigen::Matrix3d base_rotation_{Eigen::Matrix3d::Identity()};
  Eigen::Vector3d base_position_{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d grasp_[2]{Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()};
  Eigen::VectorXd q_[2], qdot_[2];
  TickTimings timings_{};
  // Box state of the tick (from the plant or the estimator).
  StateEstimator estimator_;
  // The reference orientation of the last ticks (ring buffer; 256 ticks cover
  // sensing.vision_max_age_s at up to 1 kHz) and the vision detector's last evidence.
  static constexpr int kReferenceHistory = 256;
  struct ReferenceRotation {
    double t = 0.0;
    Eigen::Matrix3d R{Eigen::Matrix3d::Identity()};
  };
  std::array<ReferenceRotation, kReferenceHistory> reference_history_{};
  int reference_head_ = -1;
  int reference_count_ = 0;
  double vision_error_rad_ = 0.0;
  Eigen::Vector3d box_position_{Eigen::Vector3d::Zero()};
  Eigen::Vector4d box_quaternion_{0.0, 0.0, 0.0, 1.0};
  Eigen::Vector3d box_omega_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d omega_reference_world_{Eigen::Vector3d::Zero()};
  double t_start_ = 0.0;
  bool vision_detecting_ = false, force_detecting_ = false;
  bool load_changed_ = false;  // a force detection happened: learn the load
  // The walker's node when a detector last fired or a hold lasted: until the edge from it ends
  // the cameras are believed whole (-1: none).
  int disturbed_node_ = -1;
  double load_n_[2] = {0.0, 0.0};  // learnt extra vertical force of each hand, N
  double t_prev_ = 0.0;
  FaultCounters faults_{};
  bool qp_failing_ = false;  // the previous tick's QP failed too (onsets flag the walker)
  bool blind_ = false;       // the previous tick had bad sensors (the plan waits on return)
  double settle_until_s_ = -1.0;  // no detection before this (after a blind stretch)
  qp::Status injected_qp_status_ = qp::Status::kSolved;
  double injected_qp_until_s_ = -1.0;
};

}  // namespace pivot::runtime
