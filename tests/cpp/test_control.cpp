// pivot::control: the impedance's steady state (e = Δf / K per axis), its transients against the
// closed-form solutions of the first-order (M = 0) and second-order laws with first-order
// convergence in dt, the offset clamp, rejected input leaving the state untouched, gains
// validation messages, the admittance velocity and its stability bound, and an allocation-free
// step.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

#include "pivot/control/impedance.hpp"

#include "malloc_counter.hpp"
#include "test_helpers.hpp"

namespace {

using Eigen::Vector3d;
using pivot::control::Admittance;
using pivot::control::Impedance;
using pivot::control::ImpedanceGains;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

using pivot::test::throw_message;

ImpedanceGains gains(const Vector3d& M, const Vector3d& D, const Vector3d& K,
                     double max_offset_m = 1.0) {
  ImpedanceGains g;
  g.mass = M;
  g.damping = D;
  g.stiffness = K;
  g.max_offset_m = max_offset_m;
  return g;
}

// ---- steady state --------------------------------------------------------------------------
TEST(ImpedanceSteadyState, OffsetIsForceErrorOverStiffnessPerAxis) {
  const Vector3d K(2000.0, 1000.0, 4000.0);
  const Vector3d df(10.0, -5.0, 20.0);
  Impedance imp(gains(Vector3d(1.0, 2.0, 0.5), Vector3d(200.0, 150.0, 300.0), K, 0.02));
  for (int k = 0; k < 2000; ++k) ASSERT_TRUE(imp.step(df, 0.005));  // 10 s, slowest τ ≈ 0.15 s
  const Vector3d expected = df.cwiseQuotient(K);  // (0.005, -0.005, 0.005), inside the clamp
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(imp.offset()[a], expected[a], 1e-6) << "axis " << a;
    EXPECT_NEAR(imp.offset_rate()[a], 0.0, 1e-6) << "axis " << a;
  }
}

TEST(ImpedanceSteadyState, FirstOrderOffsetIsForceErrorOverStiffness) {
  const Vector3d K(2000.0, 500.0, 8000.0);
  const Vector3d df(-12.0, 3.0, 40.0);
  Impedance imp(gains(Vector3d::Zero(), Vector3d(200.0, 100.0, 400.0), K, 0.02));
  for (int k = 0; k < 1000; ++k) ASSERT_TRUE(imp.step(df, 0.01));  // 10 s, slowest τ = 0.2 s
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(imp.offset()[a], df[a] / K[a], 1e-6) << "axis " << a;
  }
}

TEST(ImpedanceSteadyState, ResetZeroesTheState) {
  Impedance imp(gains(Vector3d::Ones(), Vector3d::Constant(100.0), Vector3d::Constant(1000.0)));
  for (int k = 0; k < 10; ++k) imp.step(Vector3d(5.0, -5.0, 1.0), 0.01);
  ASSERT_GT(imp.offset().norm(), 0.0);
  imp.reset();
  EXPECT_EQ(imp.offset(), Vector3d::Zero());
  EXPECT_EQ(imp.offset_rate(), Vector3d::Zero());
}

// ---- transients against closed form -----------------------------------------------------------
// M = 0: D ė + K e = Δf, e(0) = 0  →  e(t) = Δf / K (1 − exp(−K t / D)).
double first_order_max_error(double dt) {
  const double D = 200.0, K = 2000.0, df = 10.0;  // τ = D / K = 0.1 s, e∞ = 5 mm
  Impedance imp(gains(Vector3d::Zero(), Vector3d::Constant(D), Vector3d::Constant(K)));
  const Vector3d force(df, -df, 2.0 * df);
  double worst = 0.0;
  const int n = static_cast<int>(std::lround(0.5 / dt));
  for (int k = 1; k <= n; ++k) {
    EXPECT_TRUE(imp.step(force, dt));
    const double t = k * dt;
    const double shape = 1.0 - std::exp(-K * t / D);
    for (int a = 0; a < 3; ++a) {
      worst = std::max(worst, std::abs(imp.offset()[a] - force[a] / K * shape));
    }
  }
  return worst;
}

TEST(ImpedanceTransient, FirstOrderMatchesExponentialToFirstOrderInDt) {
  const double e1 = first_order_max_error(0.01);
  const double e2 = first_order_max_error(0.005);
  const double e4 = first_order_max_error(0.0025);
  // Backward Euler: global error ≈ (dt / 2τ) e∞ max(s e^{-s}) ≈ 0.05 · 10 mm · 0.37 ≈ 0.2 mm.
  EXPECT_LT(e1, 3e-4);
  EXPECT_GT(e1, 1e-6);  // the discretisation is not exact: the check below is meaningful
  EXPECT_NEAR(e1 / e2, 2.0, 0.3);
  EXPECT_NEAR(e2 / e4, 2.0, 0.3);
}

// M > 0, underdamped: M ë + D ė + K e = Δf, e(0) = ė(0) = 0, ωn = √(K/M), ζ = D / (2 √(K M)):
// e(t) = Δf/K (1 − e^{−ζωn t} (cos ωd t + ζ/√(1−ζ²) sin ωd t)), ωd = ωn √(1−ζ²).
double second_order_max_error(double dt) {
  const double M = 1.0, D = 20.0, K = 400.0, df = 4.0;  // ωn = 20 rad/s, ζ = 0.5
  const double wn = std::sqrt(K / M), zeta = D / (2.0 * std::sqrt(K * M));
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  Impedance imp(gains(Vector3d::Constant(M), Vector3d::Constant(D), Vector3d::Constant(K)));
  double worst = 0.0;
  const int n = static_cast<int>(std::lround(1.0 / dt));
  for (int k = 1; k <= n; ++k) {
    EXPECT_TRUE(imp.step(Vector3d::Constant(df), dt));
    const double t = k * dt;
    const double e = df / K *
                     (1.0 - std::exp(-zeta * wn * t) *
                                (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) *
                                                        std::sin(wd * t)));
    worst = std::max(worst, std::abs(imp.offset().x() - e));
  }
  return worst;
}

TEST(ImpedanceTransient, SecondOrderMatchesClosedFormToFirstOrderInDt) {
  const double e1 = second_order_max_error(0.002);
  const double e2 = second_order_max_error(0.001);
  const double e4 = second_order_max_error(0.0005);
  EXPECT_LT(e1, 0.1 * 4.0 / 400.0);  // within 10 % of e∞ = 1 cm
  EXPECT_GT(e1, 1e-7);
  EXPECT_NEAR(e1 / e2, 2.0, 0.3);
  EXPECT_NEAR(e2 / e4, 2.0, 0.3);
}

// ---- clamp ---------------------------------------------------------------------------------
TEST(ImpedanceClamp, OffsetStopsAtMaxOffsetPerAxis) {
  // e∞ = Δf / K = (0.05, -0.05, 0.005): x and y would exceed the 2 cm bound, z not.
  const Vector3d K = Vector3d::Constant(2000.0);
  const Vector3d df(100.0, -100.0, 10.0);
  for (const double M : {0.0, 1.0}) {
    Impedance imp(gains(Vector3d::Constant(M), Vector3d::Constant(200.0), K, 0.02));
    double peak = 0.0;
    for (int k = 0; k < 2000; ++k) {
      ASSERT_TRUE(imp.step(df, 0.005));
      peak = std::max(peak, imp.offset().cwiseAbs().maxCoeff());
    }
    EXPECT_LE(peak, 0.02) << "M = " << M;
    EXPECT_DOUBLE_EQ(imp.offset().x(), 0.02) << "M = " << M;
    EXPECT_DOUBLE_EQ(imp.offset().y(), -0.02) << "M = " << M;
    EXPECT_NEAR(imp.offset().z(), 0.005, 1e-6) << "M = " << M;
    EXPECT_EQ(imp.offset_rate().x(), 0.0) << "M = " << M;
    EXPECT_EQ(imp.offset_rate().y(), 0.0) << "M = " << M;
  }
}

TEST(ImpedanceClamp, OffsetLeavesTheBoundWhenTheForceReverses) {
  Impedance imp(gains(Vector3d::Zero(), Vector3d::Constant(200.0), Vector3d::Constant(2000.0),
                      0.02));
  for (int k = 0; k < 500; ++k) imp.step(Vector3d::Constant(100.0), 0.01);
  ASSERT_DOUBLE_EQ(imp.offset().x(), 0.02);
  for (int k = 0; k < 1000; ++k) imp.step(Vector3d::Constant(-10.0), 0.01);
  EXPECT_NEAR(imp.offset().x(), -0.005, 1e-6);
}

// ---- rejected input ------------------------------------------------------------------------
TEST(ImpedanceStep, RejectsNonFiniteInputAndNonPositiveDtLeavingStateUnchanged) {
  for (const double M : {0.0, 1.0}) {
    Impedance imp(gains(Vector3d::Constant(M), Vector3d::Constant(200.0),
                        Vector3d::Constant(2000.0), 0.02));
    for (int k = 0; k < 7; ++k) ASSERT_TRUE(imp.step(Vector3d(10.0, -3.0, 1.0), 0.01));
    const Vector3d e0 = imp.offset(), v0 = imp.offset_rate();
    ASSERT_GT(e0.norm(), 0.0);
    ASSERT_GT(v0.norm(), 0.0);
    const Vector3d ok(1.0, 2.0, 3.0);
    EXPECT_FALSE(imp.step(Vector3d(kNaN, 0.0, 0.0), 0.01));
    EXPECT_FALSE(imp.step(Vector3d(0.0, 0.0, kInf), 0.01));
    EXPECT_FALSE(imp.step(Vector3d(0.0, -kInf, 0.0), 0.01));
    EXPECT_FALSE(imp.step(ok, 0.0));
    EXPECT_FALSE(imp.step(ok, -0.01));
    EXPECT_FALSE(imp.step(ok, kNaN));
    EXPECT_FALSE(imp.step(ok, kInf));
    // Bit-identical: nothing was touched.
    EXPECT_EQ(imp.offset(), e0) << "M = " << M;
    EXPECT_EQ(imp.offset_rate(), v0) << "M = " << M;
    EXPECT_TRUE(imp.step(ok, 0.01));
    EXPECT_NE(imp.offset(), e0);
  }
}

// ---- gains validation ----------------------------------------------------------------------
TEST(ImpedanceGainsValidation, DefaultsAreValid) {
  EXPECT_NO_THROW(ImpedanceGains{}.validate());
  EXPECT_NO_THROW(Impedance{});
}

TEST(ImpedanceGainsValidation, ErrorsNameTheField) {
  struct Case {
    const char* field;
    std::function<void(ImpedanceGains&)> spoil;
  };
  const Case cases[] = {
      {"ImpedanceGains.mass", [](ImpedanceGains& g) { g.mass.y() = -1.0; }},
      {"ImpedanceGains.mass", [](ImpedanceGains& g) { g.mass.x() = kNaN; }},
      {"ImpedanceGains.damping", [](ImpedanceGains& g) { g.damping.z() = 0.0; }},
      {"ImpedanceGains.damping", [](ImpedanceGains& g) { g.damping.x() = -5.0; }},
      {"ImpedanceGains.damping", [](ImpedanceGains& g) { g.damping.y() = kNaN; }},
      {"ImpedanceGains.stiffness", [](ImpedanceGains& g) { g.stiffness.x() = kNaN; }},
      {"ImpedanceGains.stiffness", [](ImpedanceGains& g) { g.stiffness.z() = -1.0; }},
      {"ImpedanceGains.stiffness", [](ImpedanceGains& g) { g.stiffness.y() = kInf; }},
      {"ImpedanceGains.max_offset_m", [](ImpedanceGains& g) { g.max_offset_m = 0.0; }},
      {"ImpedanceGains.max_offset_m", [](ImpedanceGains& g) { g.max_offset_m = kNaN; }},
  };
  for (const Case& c : cases) {
    ImpedanceGains g;
    c.spoil(g);
    const std::string msg = throw_message([&] { g.validate(); });
    EXPECT_NE(msg.find(c.field), std::string::npos) << c.field << ": " << msg;
    // The constructor validates too.
    const std::string ctor = throw_message([&] { Impedance imp(g); });
    EXPECT_NE(ctor.find(c.field), std::string::npos) << c.field << ": " << ctor;
  }
  // The offending value is in the message.
  ImpedanceGains g;
  g.mass.y() = -1.5;
  EXPECT_NE(throw_message([&] { g.validate(); }).find("-1.5"), std::string::npos);
  // Boundary values are allowed: M = 0 (first order), K = 0 (pure damping).
  g = ImpedanceGains{};
  g.mass.setZero();
  g.stiffness.setZero();
  EXPECT_NO_THROW(g.validate());
}

// ---- admittance ----------------------------------------------------------------------------
TEST(Admittance, VelocityIsForceErrorOverDamping) {
  const Admittance adm(Vector3d(100.0, 200.0, 400.0));
  const Vector3d v = adm.velocity(Vector3d(10.0, -4.0, 2.0));
  EXPECT_DOUBLE_EQ(v.x(), 0.1);
  EXPECT_DOUBLE_EQ(v.y(), -0.02);
  EXPECT_DOUBLE_EQ(v.z(), 0.005);
  EXPECT_EQ(adm.velocity(Vector3d(kNaN, 1.0, 1.0)), Vector3d::Zero());
  EXPECT_EQ(adm.velocity(Vector3d(1.0, kInf, 1.0)), Vector3d::Zero());
}

TEST(Admittance, StableForIffStiffnessTimesDtBelowEveryDamping) {
  const Admittance adm(Vector3d(100.0, 200.0, 400.0));
  const double dt = 0.01;
  EXPECT_TRUE(adm.stable_for(0.0, dt));
  EXPECT_TRUE(adm.stable_for(9999.0, dt));     // 99.99 < 100
  EXPECT_FALSE(adm.stable_for(10000.0, dt));   // 100 = min D: not strictly below
  EXPECT_FALSE(adm.stable_for(15000.0, dt));   // below 200 and 400, not below 100
  EXPECT_TRUE(adm.stable_for(19999.0, 0.005)); // 99.995 < 100
  EXPECT_FALSE(adm.stable_for(20001.0, 0.005));
}

TEST(Admittance, RejectsNonPositiveOrNonFiniteDamping) {
  EXPECT_NE(throw_message([] { Admittance a(Vector3d(100.0, 0.0, 100.0)); }).find("damping"),
            std::string::npos);
  EXPECT_NE(throw_message([] { Admittance a(Vector3d(-1.0, 1.0, 1.0)); }).find("damping"),
            std::string::npos);
  EXPECT_NE(throw_message([] { Admittance a(Vector3d(1.0, 1.0, kNaN)); }).find("damping"),
            std::string::npos);
}

// ---- allocation-free hot path ----------------------------------------------------------------
TEST(ImpedanceRealtime, StepAllocatesNothing) {
  Impedance first(gains(Vector3d::Zero(), Vector3d::Constant(200.0), Vector3d::Constant(2000.0),
                        0.02));
  Impedance second;
  const Admittance adm(Vector3d::Constant(300.0));
  Vector3d sink = Vector3d::Zero();
  int accepted = 0;
#ifdef PIVOT_TEST_COUNTS_MALLOC
  const long before = pivot::test::malloc_calls();
#endif
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 200; ++k) {
    const Vector3d f(std::sin(0.1 * k), 50.0 * std::cos(0.05 * k), k % 17 == 0 ? kNaN : 1.0);
    accepted += first.step(f, 0.01) ? 1 : 0;
    accepted += second.step(f, 0.001) ? 1 : 0;
    sink += adm.velocity(f);
  }
  Eigen::internal::set_is_malloc_allowed(true);
#ifdef PIVOT_TEST_COUNTS_MALLOC
  EXPECT_EQ(pivot::test::malloc_calls() - before, 0);
#endif
  EXPECT_EQ(accepted, 2 * (200 - 12));  // k = 0, 17, …, 187 rejected
  EXPECT_TRUE(sink.allFinite());
}

}  // namespace
