// An outside project that embeds pivotcpp: prints the version and solves a tiny QP.
#include <pivot/pivot.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>

int main() {
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(2, 2);
  Eigen::VectorXd g(2);
  g << -2.0, -2.0;
  Eigen::MatrixXd C(1, 2);
  C << 1.0, 1.0;
  Eigen::VectorXd l(1), u(1);
  l << -1e30;
  u << 1.0;
  pivot::qp::DenseQp qp(2, 1);
  const bool ok = qp.solve(H, g, C, l, u) == pivot::qp::Status::kSolved &&
                  std::abs(qp.x()[0] - 0.5) < 1e-12;
  std::printf("pivotcpp %s: qp %s\n", pivot::version(), ok ? "ok" : "WRONG");
  return ok && std::strlen(pivot::version()) > 0 ? 0 : 1;
}
