#pragma once
// One arm's kinematics: a KDL chain from a base link to a tip link of a URDF (the SDA5F's
// torso_link_b1 -> arm_<side>_ball), forward kinematics, velocity IK (weighted damped least
// squares with joint-limit avoidance and a posture task in the null space) and position IK (the
// velocity IK iterated). Every buffer is sized at construction: fk(), velocity_ik() and ik()
// allocate nothing and never throw.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <memory>
#include <string>
#include <vector>

#include "pivot/kinematics/urdf_tree.hpp"

namespace pivot::kinematics {

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// IK settings. Plain data; validate() before use (ArmKinematics does).
struct IkSettings {
  double damping = 0.01;  ///< λ of the damped least squares (m or rad of task error)
  /// Task weights: position rows (1/m) and orientation rows (1/rad) of the 6-d task.
  double position_weight = 1.0;
  double orientation_weight = 0.3;
  /// Joint-limit avoidance: a joint within this share of its range from a limit is weighted
  /// down (towards min_joint_weight at the limit) and pushed back in the null space.
  double limit_margin = 0.1;
  double min_joint_weight = 0.01;
  double limit_gain = 0.5;    ///< null-space push away from a limit inside the margin, 1/step
  double posture_gain = 0.05; ///< null-space pull towards the posture, 1/step
  double max_step_rad = 0.2;  ///< largest joint change of one IK iteration
  int max_iterations = 300;   ///< position IK iterations
  double position_tolerance_m = 1e-5;
  double orientation_tolerance_rad = 1e-4;

  /// Throws std::invalid_argument naming the field, its value and the allowed range.
  void validate() const;
};

/// Outcome of ArmKinematics::ik.
struct IkResult {
  bool ok = false;              ///< both errors within tolerance
  int iterations = 0;
  double position_error_m = 0;  ///< |p_target - p(q)| at the returned q
  double orientation_error_rad = 0;
};

class ArmKinematics {
 public:
  /// Loads `urdf_path` and builds the chain base_link -> tip_link. Throws std::invalid_argument
  /// for a missing/unparsable file, an unknown link (naming it and listing some valid ones), a
  /// chain with fewer than `min_joints` joints, a joint of the chain whose limits are empty
  /// (lower >= upper: a <limit> without lower and upper reads as [0, 0]) or whose velocity limit
  /// is negative, or invalid settings. Each message names the joint or link.
  ArmKinematics(const std::string& urdf_path, const std::string& base_link,
                const std::string& tip_link, int min_joints = 1, IkSettings settings = {});
  /// Same from an already parsed model.
  ArmKinematics(const UrdfModel& model, const std::string& base_link,
                const std::string& tip_link, int min_joints = 1, IkSettings settings = {});

  ArmKinematics(const ArmKinematics&) = delete;
  ArmKinematics& operator=(const ArmKinematics&) = delete;

  int num_joints() const noexcept { return static_cast<int>(n_); }
  const std::vector<std::string>& joint_names() const noexcept { return joint_names_; }
  const std::string& base_link() const noexcept { return base_link_; }
  const std::string& tip_link() const noexcept { return tip_link_; }
  /// Joint limits from the URDF (rad or m; ±inf for continuous joints), velocity limits (rad/s).
  const Eigen::VectorXd& lower_limits() const noexcept { return lower_; }
  const Eigen::VectorXd& upper_limits() const noexcept { return upper_; }
  const Eigen::VectorXd& velocity_limits() const noexcept { return velocity_; }
  const IkSettings& settings() const noexcept { return settings_; }
  const KDL::Chain& chain() const noexcept { return chain_; }

  /// The posture the null-space task pulls towards (default: mid-range, 0 for unlimited joints).
  /// Returns false (and keeps the old posture) on a wrong size.
  bool set_posture(const Eigen::Ref<const Eigen::VectorXd>& q_posture) noexcept;
  const Eigen::VectorXd& posture() const noexcept { return posture_; }

  /// Pose of the tip link in the base link's frame. Returns false on a wrong size or NaN.
  bool fk(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Isometry3d& T_base_tip) noexcept;
  /// Geometric Jacobian (6 × n, rows [v; ω], base frame, reference point at the tip).
  bool jacobian(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::MatrixXd& J) noexcept;

  /// Velocity IK: the joint velocity for a desired tip twist [v; ω] (base frame),
  ///   q̇ = W⁻¹ Jᵀ (J W⁻¹ Jᵀ + λ² I)⁻¹ S t  +  (I - W⁻¹ Jᵀ (J W⁻¹ Jᵀ + ε I)⁻¹ J) q̇₀,
  /// (ε = 1e-8: the projector is nearly exact, so the posture does not bias the task),
  /// with S the task weights (J here is S J), W⁻¹ = diag(w_i) the joint weights (1 inside the
  /// range, down to min_joint_weight at a limit) and q̇₀ = k_p (q_posture - q) + the limit push.
  /// `qdot` must have n entries. Returns false on a wrong size or NaN.
  bool velocity_ik(const Eigen::Ref<const Eigen::VectorXd>& q, const Vector6d& twist,
                   Eigen::Ref<Eigen::VectorXd> qdot) noexcept;

  /// Position IK: iterates q += clamp(velocity_ik(q, [p* - p; log(R* Rᵀ)])) inside the joint
  /// limits from q_seed. q_out gets the last iterate (also when not ok).
  IkResult ik(const Eigen::Vector3d& target_position, const Eigen::Quaterniond& target_orientation,
              const Eigen::Ref<const Eigen::VectorXd>& q_seed,
              Eigen::Ref<Eigen::VectorXd> q_out) noexcept;

 private:
  void build(const UrdfModel& model, int min_joints);
  bool load(const Eigen::Ref<const Eigen::VectorXd>& q) noexcept;  // q -> q_kdl_
  void pose_error(const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target,
                  Vector6d& error) noexcept;  // at q_kdl_

  IkSettings settings_;
  std::string base_link_, tip_link_;
  KDL::Chain chain_;
  unsigned n_ = 0;
  std::vector<std::string> joint_names_;
  Eigen::VectorXd lower_, upper_, velocity_, posture_;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk_solver_;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac_solver_;
  // Workspace (sized n at construction). KDL's own Eigen members (JntArray::data,
  // Jacobian::data) are allocated inside liborocos-kdl, built without -march=native: Eigen in our
  // translation units assumes wider alignment and would crash on them. Go through KDL's
  // out-of-line operator() only, never .data.
  KDL::JntArray q_kdl_;
  KDL::Jacobian jac_kdl_;
  KDL::Frame frame_;
  Eigen::MatrixXd J_;        ///< S J, 6 × n
  Eigen::MatrixXd WJt_;      ///< W⁻¹ (S J)ᵀ, n × 6
  Eigen::MatrixXd N_;        ///< null-space projector, n × n
  Eigen::VectorXd w_;        ///< joint weights diag(W⁻¹)
  Eigen::VectorXd qdot0_;    ///< secondary task
  Eigen::VectorXd q_, dq_;   ///< IK iterate and step
};

}  // namespace pivot::kinematics
