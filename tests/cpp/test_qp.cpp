// Tests of pivot::qp::DenseQp: known answers, KKT certificates on random problems, warm starts,
// infeasibility, bad input, and that solve() allocates nothing.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "malloc_counter.hpp"
#include "pivot/qp/dense_qp.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using pivot::qp::DenseQp;
using pivot::qp::Status;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Problem {
  MatrixXd H;
  VectorXd g;
  MatrixXd C;
  VectorXd l;
  VectorXd u;
};

// A strictly convex problem that is feasible by construction: bounds placed around C x0.
Problem random_problem(int n, int m, int n_eq, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Problem p;
  MatrixXd A = MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
  p.H = A * A.transpose() + 0.1 * MatrixXd::Identity(n, n);
  p.g = VectorXd::NullaryExpr(n, [&] { return 3.0 * normal(rng); });
  p.C = MatrixXd::NullaryExpr(m, n, [&] { return normal(rng); });
  const VectorXd x0 = VectorXd::NullaryExpr(n, [&] { return normal(rng); });
  const VectorXd c0 = p.C * x0;
  p.l.resize(m);
  p.u.resize(m);
  for (int i = 0; i < m; ++i) {
    if (i < n_eq) {
      p.l[i] = p.u[i] = c0[i];
      continue;
    }
    const double kind = uni(rng);
    p.l[i] = kind < 0.3 ? -kInf : c0[i] - uni(rng);
    p.u[i] = kind > 0.7 ? kInf : c0[i] + uni(rng);
  }
  return p;
}

// The KKT conditions, checked independently of the solver's internals.
struct Kkt {
  double stationarity;    // |Hx + g + C'y|_inf
  double primal;          // max violation of l <= Cx <= u
  double dual;            // max wrong-sign multiplier
  double complementarity; // max |y_i| * distance to the bound it claims
};

Kkt kkt(const Problem& p, const VectorXd& x, const VectorXd& y) {
  Kkt k{};
  k.stationarity = (p.H * x + p.g + p.C.transpose() * y).lpNorm<Eigen::Infinity>();
  const VectorXd s = p.C * x;
  for (int i = 0; i < s.size(); ++i) {
    k.primal = std::max({k.primal, s[i] - p.u[i], p.l[i] - s[i]});
    if (p.l[i] == p.u[i]) continue;
    if (y[i] > 0) {
      k.dual = std::max(k.dual, std::isinf(p.u[i]) ? y[i] : 0.0);
      if (!std::isinf(p.u[i])) k.complementarity = std::max(k.complementarity, y[i] * std::abs(p.u[i] - s[i]));
    } else if (y[i] < 0) {
      k.dual = std::max(k.dual, std::isinf(p.l[i]) ? -y[i] : 0.0);
      if (!std::isinf(p.l[i])) k.complementarity = std::max(k.complementarity, -y[i] * std::abs(s[i] - p.l[i]));
    }
  }
  return k;
}

TEST(DenseQp, UnconstrainedKnownAnswer) {
  MatrixXd H(2, 2);
  H << 2, 0, 0, 4;
  VectorXd g(2);
  g << -2, -8;
  DenseQp qp(2, 0);
  ASSERT_EQ(qp.solve(H, g, MatrixXd(0, 2), VectorXd(0), VectorXd(0)), Status::kSolved);
  EXPECT_NEAR(qp.x()[0], 1.0, 1e-14);
  EXPECT_NEAR(qp.x()[1], 2.0, 1e-14);
  EXPECT_NEAR(qp.objective(), -1.0 - 8.0, 1e-12);
}

TEST(DenseQp, ProjectionOntoHalfspaceKnownAnswer) {
  // min 1/2|x - (2, 2)|^2  s.t. x0 + x1 <= 1  ->  x = (0.5, 0.5), multiplier 1.5.
  MatrixXd H = MatrixXd::Identity(2, 2);
  VectorXd g(2);
  g << -2, -2;
  MatrixXd C(1, 2);
  C << 1, 1;
  VectorXd l(1), u(1);
  l << -kInf;
  u << 1.0;
  DenseQp qp(2, 1);
  ASSERT_EQ(qp.solve(H, g, C, l, u), Status::kSolved);
  EXPECT_NEAR(qp.x()[0], 0.5, 1e-14);
  EXPECT_NEAR(qp.x()[1], 0.5, 1e-14);
  EXPECT_NEAR(qp.multipliers()[0], 1.5, 1e-13);
  EXPECT_EQ(qp.active_set_size(), 1);
}

TEST(DenseQp, LowerBoundActiveHasNegativeMultiplier) {
  MatrixXd H = MatrixXd::Identity(1, 1);
  VectorXd g(1);
  g << 3.0;  // unconstrained minimum at -3
  MatrixXd C = MatrixXd::Identity(1, 1);
  VectorXd l(1), u(1);
  l << -1.0;
  u << 5.0;
  DenseQp qp(1, 1);
  ASSERT_EQ(qp.solve(H, g, C, l, u), Status::kSolved);
  EXPECT_NEAR(qp.x()[0], -1.0, 1e-15);
  EXPECT_NEAR(qp.multipliers()[0], -2.0, 1e-14);
}

TEST(DenseQp, EqualityRowsKnownAnswer) {
  // min 1/2|x|^2 s.t. x0 + x1 + x2 = 3, x0 - x1 = 0  ->  x = (1, 1, 1).
  MatrixXd H = MatrixXd::Identity(3, 3);
  VectorXd g = VectorXd::Zero(3);
  MatrixXd C(2, 3);
  C << 1, 1, 1, 1, -1, 0;
  VectorXd b(2);
  b << 3, 0;
  DenseQp qp(3, 2);
  ASSERT_EQ(qp.solve(H, g, C, b, b), Status::kSolved);
  EXPECT_TRUE(qp.x().isApprox(VectorXd::Ones(3), 1e-13));
}

TEST(DenseQp, RandomProblemsSatisfyKkt) {
  std::mt19937 rng(20261212);
  for (int trial = 0; trial < 120; ++trial) {
    const int n = 5 + trial % 40;
    const int m = 2 * n;
    const int n_eq = trial % 3 == 0 ? n / 4 : 0;
    const Problem p = random_problem(n, m, n_eq, rng);
    DenseQp qp(n, m);
    ASSERT_EQ(qp.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved) << "trial " << trial;
    const Kkt k = kkt(p, qp.x(), qp.multipliers());
    const double scale = 1.0 + p.g.lpNorm<Eigen::Infinity>();
    EXPECT_LT(k.stationarity, 1e-9 * scale) << "trial " << trial;
    EXPECT_LT(k.primal, 1e-9) << "trial " << trial;
    EXPECT_LT(k.dual, 1e-12) << "trial " << trial;
    EXPECT_LT(k.complementarity, 1e-8 * scale) << "trial " << trial;
  }
}

TEST(DenseQp, WarmStartGivesTheColdAnswerWithFewerIterations) {
  std::mt19937 rng(7);
  const int n = 40, m = 80;
  Problem p = random_problem(n, m, 0, rng);
  DenseQp warm(n, m);
  ASSERT_EQ(warm.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);
  const int cold_iterations = warm.iterations();
  ASSERT_GT(cold_iterations, 5);
  // A nearby problem, as between two controller ticks.
  std::normal_distribution<double> normal;
  p.g += 1e-3 * VectorXd::NullaryExpr(n, [&] { return normal(rng); });
  ASSERT_EQ(warm.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);
  EXPECT_TRUE(warm.warm_started());
  pivot::qp::Settings cold_settings;
  cold_settings.warm_start = false;
  DenseQp cold(n, m, cold_settings);
  ASSERT_EQ(cold.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);
  EXPECT_LT((warm.x() - cold.x()).norm(), 1e-10 * (1.0 + cold.x().norm()));
  EXPECT_LT(warm.iterations(), cold_iterations);
}

TEST(DenseQp, WarmStartRecoversFromAStaleActiveSet) {
  // Solve one problem, then a very different one: the stale active set must not change the answer.
  std::mt19937 rng(11);
  const int n = 30, m = 60;
  const Problem a = random_problem(n, m, 0, rng);
  const Problem b = random_problem(n, m, 0, rng);  // other rows, bounds and cost
  DenseQp warm(n, m);
  ASSERT_EQ(warm.solve(a.H, a.g, a.C, a.l, a.u), Status::kSolved);
  ASSERT_EQ(warm.solve(b.H, b.g, b.C, b.l, b.u), Status::kSolved);
  const Kkt k = kkt(b, warm.x(), warm.multipliers());
  EXPECT_LT(k.primal, 1e-9);
  EXPECT_LT(k.dual, 1e-12);
  EXPECT_LT(k.stationarity, 1e-8 * (1.0 + b.g.lpNorm<Eigen::Infinity>()));
}

// Warm solves along a drifting sequence with equality rows must match cold solves (this runs the
// blocked warm start with its Schur complement against the equality rows).
TEST(DenseQp, WarmStartWithEqualityRowsMatchesCold) {
  std::mt19937 rng(21);
  std::normal_distribution<double> normal;
  const int n = 36, m = 80;
  Problem p = random_problem(n, m, 6, rng);
  DenseQp warm(n, m);
  pivot::qp::Settings cold_settings;
  cold_settings.warm_start = false;
  DenseQp cold(n, m, cold_settings);
  int warm_started = 0;
  for (int k = 0; k < 30; ++k) {
    p.g += 0.05 * VectorXd::NullaryExpr(n, [&] { return normal(rng); });
    ASSERT_EQ(warm.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved) << k;
    ASSERT_EQ(cold.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved) << k;
    warm_started += warm.warm_started();
    EXPECT_LT((warm.x() - cold.x()).norm(), 1e-9 * (1.0 + cold.x().norm())) << k;
    EXPECT_LT((warm.multipliers() - cold.multipliers()).norm(),
              1e-7 * (1.0 + cold.multipliers().norm())) << k;
  }
  EXPECT_GT(warm_started, 20);
}

// When a previously active row has become a copy of another, the blocked warm start must fall
// back to taking rows one by one and still reach the cold answer.
TEST(DenseQp, WarmStartSkipsRowsThatBecameDependent) {
  std::mt19937 rng(33);
  const int n = 20, m = 40;
  Problem p = random_problem(n, m, 0, rng);
  // Push the optimum hard against the rows so many are active.
  p.g *= 10.0;
  DenseQp warm(n, m);
  ASSERT_EQ(warm.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);
  ASSERT_GE(warm.active_set_size(), 2);
  std::vector<int> active;
  for (int i = 0; i < m; ++i) {
    if (warm.multipliers()[i] != 0.0) active.push_back(i);
  }
  ASSERT_GE(active.size(), 2u);
  const int a = active[0], b = active[1];
  p.C.row(b) = p.C.row(a);
  p.l[b] = p.l[a];
  p.u[b] = p.u[a];
  ASSERT_EQ(warm.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);
  pivot::qp::Settings cold_settings;
  cold_settings.warm_start = false;
  DenseQp cold(n, m, cold_settings);
  ASSERT_EQ(cold.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);
  EXPECT_LT((warm.x() - cold.x()).norm(), 1e-9 * (1.0 + cold.x().norm()));
  const Kkt k = kkt(p, warm.x(), warm.multipliers());
  EXPECT_LT(k.primal, 1e-9);
  EXPECT_LT(k.dual, 1e-12);
}

TEST(DenseQp, RowMajorInputGivesTheSameAnswerWithoutAllocating) {
  std::mt19937 rng(44);
  const int n = 30, m = 60;
  const Problem p = random_problem(n, m, 3, rng);
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMatrix Hr = p.H, Cr = p.C;
  DenseQp col(n, m), row(n, m);
  ASSERT_EQ(col.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);
  ASSERT_EQ(row.solve_row_major(Hr, p.g, Cr, p.l, p.u), Status::kSolved);
  EXPECT_LT((col.x() - row.x()).norm(), 1e-12 * (1.0 + col.x().norm()));
  Eigen::internal::set_is_malloc_allowed(false);
  pivot::test::AllocationCounter counter;
  const Status again = row.solve_row_major(Hr, p.g, Cr, p.l, p.u);
  const long allocations = counter.count();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(again, Status::kSolved);
  EXPECT_EQ(allocations, 0);
}

TEST(DenseQp, DetectsInfeasibleBounds) {
  // x0 >= 1 and x0 + 0 x1 <= 0 through two rows.
  MatrixXd H = MatrixXd::Identity(2, 2);
  VectorXd g = VectorXd::Zero(2);
  MatrixXd C(2, 2);
  C << 1, 0, 1, 0;
  VectorXd l(2), u(2);
  l << 1.0, -kInf;
  u << kInf, 0.0;
  DenseQp qp(2, 2);
  EXPECT_EQ(qp.solve(H, g, C, l, u), Status::kInfeasible);
}

TEST(DenseQp, DetectsInfeasibleCombination) {
  // x0 >= 1, x1 >= 1, x0 + x1 <= 1.5: infeasible only through all three.
  MatrixXd H = MatrixXd::Identity(2, 2);
  VectorXd g = VectorXd::Zero(2);
  MatrixXd C(3, 2);
  C << 1, 0, 0, 1, 1, 1;
  VectorXd l(3), u(3);
  l << 1, 1, -kInf;
  u << kInf, kInf, 1.5;
  DenseQp qp(2, 3);
  EXPECT_EQ(qp.solve(H, g, C, l, u), Status::kInfeasible);
  u[2] = 2.0;  // now exactly feasible at (1, 1)
  EXPECT_EQ(qp.solve(H, g, C, l, u), Status::kSolved);
  EXPECT_NEAR(qp.x()[0], 1.0, 1e-12);
}

TEST(DenseQp, InconsistentEqualitiesAreInfeasible) {
  MatrixXd H = MatrixXd::Identity(2, 2);
  VectorXd g = VectorXd::Zero(2);
  MatrixXd C(2, 2);
  C << 1, 1, 2, 2;
  VectorXd b(2);
  b << 1, 3;
  DenseQp qp(2, 2);
  EXPECT_EQ(qp.solve(H, g, C, b, b), Status::kInfeasible);
  b << 1, 2;  // consistent and dependent
  EXPECT_EQ(qp.solve(H, g, C, b, b), Status::kSolved);
  EXPECT_NEAR(qp.x()[0], 0.5, 1e-13);
}

TEST(DenseQp, BadInputIsAStatusNotACrash) {
  DenseQp qp(2, 1);
  MatrixXd H = MatrixXd::Identity(2, 2);
  VectorXd g = VectorXd::Zero(2);
  MatrixXd C = MatrixXd::Ones(1, 2);
  VectorXd l = VectorXd::Zero(1), u = VectorXd::Ones(1);
  EXPECT_EQ(qp.solve(MatrixXd::Identity(3, 3), g, C, l, u), Status::kBadInput);
  EXPECT_EQ(qp.input_error(), pivot::qp::InputError::kShape);
  MatrixXd Hnan = H;
  Hnan(0, 1) = std::nan("");
  EXPECT_EQ(qp.solve(Hnan, g, C, l, u), Status::kBadInput);
  EXPECT_EQ(qp.input_error(), pivot::qp::InputError::kNonFinite);
  EXPECT_EQ(qp.solve(H, g, C, u, l), Status::kBadInput);  // l > u
  EXPECT_EQ(qp.input_error(), pivot::qp::InputError::kBoundsOrder);
  MatrixXd Hind(2, 2);
  Hind << 1, 0, 0, -1;
  EXPECT_EQ(qp.solve(Hind, g, C, l, u), Status::kBadInput);
  EXPECT_EQ(qp.input_error(), pivot::qp::InputError::kNotPositiveDefinite);
  EXPECT_EQ(qp.solve(H, g, C, l, u), Status::kSolved);  // and it recovers
}

TEST(DenseQp, ConstructorRejectsBadSizes) {
  EXPECT_THROW(DenseQp(0, 3), std::invalid_argument);
  EXPECT_THROW(DenseQp(3, -1), std::invalid_argument);
  pivot::qp::Settings s;
  s.max_iterations = 0;
  EXPECT_THROW(DenseQp(3, 3, s), std::invalid_argument);
}

TEST(DenseQp, MaxIterationsIsReported) {
  std::mt19937 rng(3);
  const Problem p = random_problem(30, 60, 0, rng);
  pivot::qp::Settings s;
  s.max_iterations = 2;
  DenseQp qp(30, 60, s);
  EXPECT_EQ(qp.solve(p.H, p.g, p.C, p.l, p.u), Status::kMaxIterations);
}

TEST(DenseQp, SolveAllocatesNothing) {
  std::mt19937 rng(5);
  const int n = 60, m = 150;
  Problem p = random_problem(n, m, 4, rng);
  DenseQp qp(n, m);
  ASSERT_EQ(qp.solve(p.H, p.g, p.C, p.l, p.u), Status::kSolved);  // warm-up
  std::normal_distribution<double> normal;
  for (int k = 0; k < 5; ++k) {
    p.g += 0.1 * VectorXd::NullaryExpr(n, [&] { return normal(rng); });
    Eigen::internal::set_is_malloc_allowed(false);
    pivot::test::AllocationCounter counter;
    const Status st = qp.solve(p.H, p.g, p.C, p.l, p.u);
    const long allocations = counter.count();
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(st, Status::kSolved);
    EXPECT_EQ(allocations, 0);
  }
  qp.reset_warm_start();
  Eigen::internal::set_is_malloc_allowed(false);
  pivot::test::AllocationCounter counter;
  const Status cold = qp.solve(p.H, p.g, p.C, p.l, p.u);
  const long allocations = counter.count();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(cold, Status::kSolved);
  EXPECT_EQ(allocations, 0);
}

}  // namespace

namespace {
// The allocation tests above mean something only if the counter sees allocations.
TEST(MallocCounter, SeesAnAllocation) {
#if defined(PIVOT_TEST_COUNTS_MALLOC)
  pivot::test::AllocationCounter counter;
  Eigen::VectorXd v(1000);
  v.setOnes();
  EXPECT_GT(counter.count(), 0);
  EXPECT_EQ(v.sum(), 1000.0);
#else
  GTEST_FAIL() << "this test build cannot count mallocs (not glibc)";
#endif
}
}  // namespace
