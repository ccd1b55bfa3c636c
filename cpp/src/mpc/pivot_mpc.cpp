// The condensed pivot MPC; the equations are derived in docs/math.md (labels there follow the
// paper's Section III).

#include "pivot/mpc/pivot_mpc.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "pivot/common/check.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::mpc {
namespace {

using Eigen::Index;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using Matrix36d = Eigen::Matrix<double, 3, 6>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kGimbalCosine = 1e-6;

constexpr const char* kSettings = "pivot::mpc::Settings";

const Settings& validated(const Settings& settings) {
  settings.validate();
  return settings;
}

qp::Settings qp_settings(const Settings& settings) {
  qp::Settings s;
  s.max_iterations = settings.max_qp_iterations;
  s.warm_start = true;
  return s;
}

/// A unit tangent t ⟂ n (the basis axis least aligned with n, projected) and o = n × t.
void contact_tangents(const Vector3d& n, Vector3d& t, Vector3d& o) noexcept {
  Index axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  const Vector3d a = Vector3d::Unit(axis);
  t = (a - a.dot(n) * n).normalized();
  o = n.cross(t);
}

}  // namespace

bool PivotMpc::make_hand_frame(const HandContact& hand, const Vector3d& pivot, double radius,
                               HandFrame& frame) noexcept {
  if (!hand.point_body.allFinite() || !hand.inward_normal_body.allFinite()) return false;
  const double norm = hand.inward_normal_body.norm();
  if (!(norm > 1e-9)) return false;
  frame.n = hand.inward_normal_body / norm;
  contact_tangents(frame.n, frame.t, frame.o);
  frame.lever_body = hand.point_body - pivot;
  frame.ball_rel_body = hand.point_body - radius * frame.n - pivot;
  return true;
}

const char* to_string(Status status) noexcept {
  switch (status) {
    case Status::kOk:
      return "ok";
    case Status::kBadInput:
      return "bad_input";
    case Status::kSingular:
      return "singular";
  }
  return "unknown";
}

void Settings::validate() const {
  check(horizon >= 1 && horizon <= 1000, kSettings, "horizon", horizon, "an integer in [1, 1000]",
        "10 steps of 0.02 s cover 0.2 s");
  check(finite_positive(period_s) && period_s <= 1.0, kSettings, "period_s", period_s,
        "a period in (0, 1] seconds", "the MPC runs at ~50 Hz: 0.02");
  check(finite_positive(alpha), kSettings, "alpha", alpha, "a finite value > 0");
  check(finite_positive(beta), kSettings, "beta", beta, "a finite value > 0",
        "beta > 0 keeps the QP's H positive definite");
  for (Index i = 0; i < 6; ++i) {
    check(std::isfinite(state_weights[i]) && state_weights[i] >= 0.0, kSettings,
          "state_weights[" + to_text(i) + "]", state_weights[i], "a finite weight >= 0");
  }
  check(finite_positive(mu_hand), kSettings, "mu_hand", mu_hand, "a finite coefficient > 0");
  check(finite_positive(mu_table), kSettings, "mu_table", mu_table, "a finite coefficient > 0");
  check(no_slip_friction_fraction > 0.0 && no_slip_friction_fraction <= 1.0, kSettings,
        "no_slip_friction_fraction", no_slip_friction_fraction, "a fraction in (0, 1]");
  check(finite_positive(f_max), kSettings, "f_max", f_max, "a finite force > 0 in N");
  check(gravity.allFinite(), kSettings, "gravity", gravity, "a finite vector in m/s²",
        "[0, 0, -9.81]");
  check(max_qp_iterations >= 1, kSettings, "max_qp_iterations", max_qp_iterations,
        "an integer >= 1");
}

PivotMpc::PivotMpc(model::RigidBody body, Settings settings)
    : body_(std::move(body)),
      settings_(validated(settings)),
      np_(settings.horizon),
      n_(settings.num_variables()),
      m_(settings.num_constraints()),
      qp_(settings.num_variables(), settings.num_constraints(), qp_settings(settings)) {
  weights_.resize(n_);
  for (Index k = 0; k < np_; ++k) weights_.segment<6>(6 * k) = settings_.state_weights;
  Phi_.setZero(n_, 6);
  Gamma_.setZero(n_, n_);
  Delta_.setZero(n_);
  X_ref_.setZero(n_);
  error_.setZero(n_);
  H_.setZero(n_, n_);
  g_.setZero(n_);
  C_.setZero(m_, n_);
  l_.setZero(m_);
  u_.setZero(m_);
  C_out_.setZero(n_, n_);
  U_.setZero(n_);
  X_.setZero(n_);
  Y_.setZero(n_);
}

Status PivotMpc::update(const Vector6d& x0, const Eigen::Ref<const Eigen::MatrixXd>& x_ref,
                        int pivot_vertex, const HandContact& hand1, const HandContact& hand2,
                        double ball_radius_m) noexcept {
  const auto& vertices = body_.shape().vertices();
  if (pivot_vertex < 0 || pivot_vertex >= static_cast<int>(vertices.size())) {
    ready_ = false;
    return Status::kBadInput;
  }
  return update(x0, x_ref, vertices[pivot_vertex], hand1, hand2, ball_radius_m);
}

// The steps below are always inlined into update(): the compiler contracts a·b + c into FMAs
// (-march=native) by what it sees in one body, so steps compiled apart round differently.
// Inlined, the QP is bit for bit the one update() built as one function (docs/math.md,
// "Bit for bit").
Status PivotMpc::update(const Vector6d& x0, const Eigen::Ref<const Eigen::MatrixXd>& x_ref,
                        const Vector3d& pivot_body, const HandContact& hand1,
                        const HandContact& hand2, double ball_radius_m) noexcept {
  ready_ = false;
  if (x_ref.rows() != 6 || x_ref.cols() != np_ || !x_ref.allFinite() || !x0.allFinite() ||
      !pivot_body.allFinite() || !std::isfinite(ball_radius_m) || ball_radius_m < 0.0) {
    return Status::kBadInput;
  }
  HandFrame hands[2];
  if (!make_hand_frame(hand1, pivot_body, ball_radius_m, hands[0]) ||
      !make_hand_frame(hand2, pivot_body, ball_radius_m, hands[1])) {
    return Status::kBadInput;
  }
  if (std::abs(std::cos(x0[1])) < kGimbalCosine) return Status::kSingular;
  for (Index j = 0; j < np_; ++j) {
    if (std::abs(std::cos(x_ref(1, j))) < kGimbalCosine) return Status::kSingular;
  }

  x0_ = x0;
  pivot_body_ = pivot_body;
  I_pivot_ = body_.inertia_about(pivot_body);
  I_pivot_inv_ = I_pivot_.inverse();
  for (Index k = 0; k < np_; ++k) {
    StepModel step;
    linearise(k, x0, x_ref, hands, step);
    condense(k, step, x_ref);
    hand_rows(k, step, hands);
    if (settings_.no_slip) no_slip_rows(k, step);
    output_rows(k, x_ref, hands);
  }
  build_cost();
  ready_ = true;
  return Status::kOk;
}

[[gnu::always_inline]] inline void PivotMpc::linearise(
    Index k, const Vector6d& x0, const Eigen::Ref<const Eigen::MatrixXd>& x_ref,
    const HandFrame (&hands)[2], StepModel& step) const noexcept {
  // Linearisation point of step k: the measured state for k = 0, else the reference.
  const Vector3d euler = k == 0 ? Vector3d(x0.head<3>()) : Vector3d(x_ref.col(k - 1).head<3>());
  step.omega = k == 0 ? Vector3d(x0.tail<3>()) : Vector3d(x_ref.col(k - 1).tail<3>());
  step.R = model::rotation_from_euler(euler);
  step.W = model::euler_rate_matrix(euler);
  step.TW = settings_.period_s * step.W;
  const Matrix3d& R = step.R;
  const Vector3d& omega = step.omega;
  step.weight_world = body_.mass() * settings_.gravity;  // m g
  step.com_lever_body = body_.com_body() - pivot_body_;
  const Vector3d& weight_world = step.weight_world;
  const Vector3d& com_lever_body = step.com_lever_body;

  // ω̇ = M u_k + e  with  M = I_p⁻¹ Rᵀ [[r1×] [r2×]] = I_p⁻¹ [[(c_i - v0)×] Rᵀ ...],
  //                      e = I_p⁻¹ (Rᵀ (r_com × m g) - ω × I_p ω)          (math.md (M1))
  step.M.leftCols<3>() = I_pivot_inv_ * model::skew(hands[0].lever_body) * R.transpose();
  step.M.rightCols<3>() = I_pivot_inv_ * model::skew(hands[1].lever_body) * R.transpose();
  step.e = I_pivot_inv_ * (com_lever_body.cross(R.transpose() * weight_world) -
                           omega.cross(I_pivot_ * omega));
}

[[gnu::always_inline]] inline void PivotMpc::condense(
    Index k, const StepModel& step, const Eigen::Ref<const Eigen::MatrixXd>& x_ref) noexcept {
  const double T = settings_.period_s;
  const Matrix3d& W = step.W;
  const Matrix3d& TW = step.TW;
  // B_k, D_k (math.md (M3)); A_k = [[I, T W], [0, I]].
  Matrix6d B;
  B.bottomRows<3>() = T * step.M;
  B.topRows<3>() = (0.5 * T) * W * B.bottomRows<3>();
  Vector6d D;
  D.tail<3>() = T * step.e;
  D.head<3>() = (0.5 * T) * W * D.tail<3>();

  // Condensation by recursion (math.md (M4)): block row k = A_k · block row k-1, plus B_k, D_k.
  const Index r = 6 * k;
  if (k == 0) {
    Phi_.block<6, 6>(0, 0).setIdentity();
    Phi_.block<3, 3>(0, 3) = TW;
    Delta_.segment<6>(0) = D;
  } else {
    const Index p = r - 6;
    Phi_.block<3, 6>(r, 0) = Phi_.block<3, 6>(p, 0) + TW * Phi_.block<3, 6>(p + 3, 0);
    Phi_.block<3, 6>(r + 3, 0) = Phi_.block<3, 6>(p + 3, 0);
    for (Index j = 0; j < k; ++j) {
      const Index c = 6 * j;
      Gamma_.block<3, 6>(r, c) = Gamma_.block<3, 6>(p, c) + TW * Gamma_.block<3, 6>(p + 3, c);
      Gamma_.block<3, 6>(r + 3, c) = Gamma_.block<3, 6>(p + 3, c);
    }
    Delta_.segment<3>(r) =
        Delta_.segment<3>(p) + TW * Delta_.segment<3>(p + 3) + D.head<3>();
    Delta_.segment<3>(r + 3) = Delta_.segment<3>(p + 3) + D.tail<3>();
  }
  Gamma_.block<6, 6>(r, r) = B;
  X_ref_.segment<6>(r) = x_ref.col(k);
}

[[gnu::always_inline]] inline Index PivotMpc::rows_per_step() const noexcept {
  return settings_.no_slip ? 2 * kHandRows + kNoSlipRows : 2 * kHandRows;
}

[[gnu::always_inline]] inline void PivotMpc::hand_rows(Index k, const StepModel& step,
                                                      const HandFrame (&hands)[2]) noexcept {
  // Friction pyramids of the hands, in each hand's contact frame turning with R (math.md (M7)).
  const double mu_h = settings_.mu_hand;
  const Index r = 6 * k;
  const Index row0 = k * rows_per_step();
  for (int i = 0; i < 2; ++i) {
    const Vector3d n = step.R * hands[i].n;
    const Vector3d t = step.R * hands[i].t;
    const Vector3d o = step.R * hands[i].o;
    const Index row = row0 + kHandRows * i;
    const Index col = r + 3 * i;
    C_.block<1, 3>(row + 0, col) = (t - mu_h * n).transpose();
    C_.block<1, 3>(row + 1, col) = (t + mu_h * n).transpose();
    C_.block<1, 3>(row + 2, col) = (o - mu_h * n).transpose();
    C_.block<1, 3>(row + 3, col) = (o + mu_h * n).transpose();
    C_.block<1, 3>(row + 4, col) = n.transpose();
    l_.segment<5>(row) << -kInf, 0.0, -kInf, 0.0, 0.0;
    u_.segment<5>(row) << 0.0, kInf, 0.0, kInf, settings_.f_max;
  }
}

[[gnu::always_inline]] inline void PivotMpc::no_slip_rows(Index k, const StepModel& step) noexcept {
  // No-slip at the pivot (math.md (M8)): f0 = m a_com - f1 - f2 - m g = G u_k + h.
  const double mass = body_.mass();
  const Vector3d& weight_world = step.weight_world;
  const Vector3d& com_lever_body = step.com_lever_body;
  const double mu_t = settings_.mu_table * settings_.no_slip_friction_fraction;
  const Matrix3d& R = step.R;
  const Index r = 6 * k;
  const Vector3d r_com = R * com_lever_body;
  const Vector3d omega_world = R * step.omega;
  const Matrix3d mass_lever = -mass * model::skew(r_com) * R;  // m (· × r_com) in ω̇_body
  Matrix36d G = mass_lever * step.M;
  G.leftCols<3>() -= Matrix3d::Identity();
  G.rightCols<3>() -= Matrix3d::Identity();
  const Vector3d h = mass_lever * step.e + mass * omega_world.cross(omega_world.cross(r_com)) -
                     weight_world;
  const Index row = k * rows_per_step() + 2 * kHandRows;
  C_.block<1, 6>(row + 0, r) = G.row(2);
  l_[row + 0] = -h.z();
  u_[row + 0] = kInf;
  for (int a = 0; a < 2; ++a) {  // a = 0: x, a = 1: y
    const Index rr = row + 1 + 2 * a;
    C_.block<1, 6>(rr, r) = G.row(a) - mu_t * G.row(2);
    l_[rr] = -kInf;
    u_[rr] = -(h[a] - mu_t * h.z());
    C_.block<1, 6>(rr + 1, r) = G.row(a) + mu_t * G.row(2);
    l_[rr + 1] = -(h[a] + mu_t * h.z());
    u_[rr + 1] = kInf;
  }
}

[[gnu::always_inline]] inline void PivotMpc::output_rows(
    Index k, const Eigen::Ref<const Eigen::MatrixXd>& x_ref, const HandFrame (&hands)[2]) noexcept {
  // Output equation (math.md (M9)) on the reference pose of x_{k+1}:
  // ṗ_Hi = (R ω) × (p_Hi - p0) = -[(R b_i)×] R ω,  b_i = c_i - ρ n_i - v0.
  const Index r = 6 * k;
  const Matrix3d R_next = model::rotation_from_euler(x_ref.col(k).head<3>());
  for (int i = 0; i < 2; ++i) {
    C_out_.block<3, 3>(r + 3 * i, r + 3) = -model::skew(R_next * hands[i].ball_rel_body) * R_next;
  }
}

[[gnu::always_inline]] inline void PivotMpc::build_cost() noexcept {
  // e = w ⊙ (Φ x0 + Δ - X_ref);  H = α Γᵀ diag(w) Γ + β I;  g = α Γᵀ e   (math.md (M6)).
  for (Index k = 0; k < np_; ++k) {
    const Index r = 6 * k;
    error_.segment<6>(r) = weights_.segment<6>(r).cwiseProduct(
        Phi_.block<6, 6>(r, 0) * x0_ + Delta_.segment<6>(r) - X_ref_.segment<6>(r));
  }
  const double alpha = settings_.alpha;
  for (Index j = 0; j < np_; ++j) {
    for (Index i = 0; i <= j; ++i) {
      Matrix6d acc = Matrix6d::Zero();
      for (Index k = j; k < np_; ++k) {  // Γ_{k,i} = 0 for k < i
        const Matrix6d weighted = weights_.segment<6>(6 * k).asDiagonal() *
                                  Gamma_.block<6, 6>(6 * k, 6 * j);
        acc.noalias() += Gamma_.block<6, 6>(6 * k, 6 * i).transpose() * weighted;
      }
      H_.block<6, 6>(6 * i, 6 * j) = alpha * acc;
      if (i != j) H_.block<6, 6>(6 * j, 6 * i) = alpha * acc.transpose();
    }
    Vector6d acc_g = Vector6d::Zero();
    for (Index k = j; k < np_; ++k) {
      acc_g.noalias() += Gamma_.block<6, 6>(6 * k, 6 * j).transpose() * error_.segment<6>(6 * k);
    }
    g_.segment<6>(6 * j) = alpha * acc_g;
  }
  H_.diagonal().array() += settings_.beta;
}

bool PivotMpc::predict(const Eigen::Ref<const Eigen::VectorXd>& U,
                       Eigen::Ref<Eigen::VectorXd> X) const noexcept {
  if (U.size() != n_ || X.size() != n_) return false;
  for (Index k = 0; k < np_; ++k) {
    const Index r = 6 * k;
    Vector6d x = Phi_.block<6, 6>(r, 0) * x0_ + Delta_.segment<6>(r);
    for (Index j = 0; j <= k; ++j) x.noalias() += Gamma_.block<6, 6>(r, 6 * j) * U.segment<6>(6 * j);
    X.segment<6>(r) = x;
  }
  return true;
}

qp::Status PivotMpc::solve() noexcept {
  if (!ready_) return qp::Status::kBadInput;
  const qp::Status status = qp_.solve(H_, g_, C_, l_, u_);
  U_ = qp_.x();
  predict(U_, X_);
  for (Index k = 0; k < np_; ++k) {
    const Index r = 6 * k;
    Y_.segment<6>(r).noalias() = C_out_.block<6, 6>(r, r) * X_.segment<6>(r);
  }
  return status;
}

}  // namespace pivot::mpc
