#pragma once
// pivot::control — the hand's impedance and admittance laws (the paper's Sec. III-G):
//   impedance   M ẍ + D ẋ + K (x − x_ref) = f − f_ref      (eq. impedance0)
//   admittance  D ẋ = f − f_ref                           (eq. impedance)
// per Cartesian axis (diagonal M, D, K), integrated at the control period. The state is the
// compliance offset e = x − x_ref and its rate; the commanded hand position is x_ref + e.

#include <Eigen/Core>

namespace pivot::control {

/// Diagonal gains per axis. Validated by validate(): M >= 0, D > 0, K >= 0, all finite. The
/// defaults are the paper's configuration (configs/paper.toml, [impedance]).
struct ImpedanceGains {
  Eigen::Vector3d mass{Eigen::Vector3d::Constant(1.0)};         ///< M, kg
  Eigen::Vector3d damping{Eigen::Vector3d::Constant(200.0)};    ///< D, N·s/m
  /// K, N/m, per world axis (x, y horizontal; z vertical): a hand yields 1 mm per N of
  /// unplanned force along the face (a load it does not know of sags it, as on the paper's
  /// robot).
  Eigen::Vector3d stiffness{1000.0, 1000.0, 1000.0};
  /// |e| is clamped to this per axis (a safety bound on how far the hand may yield), m.
  double max_offset_m = 0.02;

  /// Throws std::invalid_argument naming the field, its value and the allowed range.
  void validate() const;
};

/// M ẍ + D ẋ + K e = f − f_ref for one hand, semi-implicit Euler (stable for any K·dt²/M,
/// D·dt/M when M > 0; with M = 0 the axis reduces to the first-order D ė + K e = Δf, integrated
/// implicitly).
class Impedance {
 public:
  explicit Impedance(ImpedanceGains gains = {});

  /// Advances the offset by dt_s under the force error f_measured − f_reference (world, N).
  /// Returns false (state unchanged) on non-finite input or dt <= 0. Allocates nothing.
  bool step(const Eigen::Vector3d& force_error, double dt_s) noexcept;
  void reset() noexcept;

  /// e = x − x_ref and ė.
  const Eigen::Vector3d& offset() const noexcept { return offset_; }
  const Eigen::Vector3d& offset_rate() const noexcept { return rate_; }
  const ImpedanceGains& gains() const noexcept { return gains_; }

 private:
  ImpedanceGains gains_;
  Eigen::Vector3d offset_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d rate_{Eigen::Vector3d::Zero()};
};

/// Pure damping D ẋ = f − f_ref: the hand velocity that regulates the force. Against a contact
/// of stiffness k, one period dt multiplies the force error by 1 − k·dt/D: it decays without
/// ringing when k·dt/D < 1 (docs/plant.md, the sda5f plant's "Contact"); `stable_for(k, dt)`
/// says whether it does.
class Admittance {
 public:
  /// D per axis, N·s/m, > 0.
  explicit Admittance(const Eigen::Vector3d& damping);

  /// ẋ = D⁻¹ (f − f_ref) (world). Non-finite input gives zero velocity.
  Eigen::Vector3d velocity(const Eigen::Vector3d& force_error) const noexcept;
  /// k·dt/D < 1 on every axis.
  bool stable_for(double contact_stiffness_n_per_m, double dt_s) const noexcept;
  const Eigen::Vector3d& damping() const noexcept { return damping_; }

 private:
  Eigen::Vector3d damping_;
};

}  // namespace pivot::control
