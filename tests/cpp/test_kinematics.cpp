// pivot::kinematics: FK of a 2-link planar arm against the closed form, the URDF->KDL walk's
// errors (missing file, broken XML with urdfdom's reason, revolute joint without limits, unknown
// link, too-short chain), IK solve rate on reachable SDA5F targets with limits respected, the
// velocity IK's task and null space, and allocation-free fk / velocity_ik / ik.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include "pivot/kinematics/arm_kinematics.hpp"
#include "pivot/kinematics/urdf_tree.hpp"

#include "malloc_counter.hpp"

namespace {

using Eigen::Isometry3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::VectorXd;
using pivot::kinematics::ArmKinematics;
using pivot::kinematics::IkSettings;
using pivot::kinematics::Vector6d;

// The project's own URDF, found from this file's path (CMake passes absolute source paths).
std::string source_dir() {
  const std::string file = __FILE__;
  return file.substr(0, file.rfind("/tests/cpp/"));
}
const std::string kSda5f = source_dir() + "/urdf/sda5f.urdf";

constexpr double kL1 = 0.4, kL2 = 0.3;

std::string link_xml(const std::string& name) {
  return "<link name=\"" + name +
         "\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" "
         "iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>";
}

std::string planar_urdf(bool with_limits = true) {
  const std::string limit =
      with_limits ? "<limit lower=\"-3\" upper=\"3\" effort=\"10\" velocity=\"2\"/>" : "";
  return "<?xml version=\"1.0\"?><robot name=\"planar\">" + link_xml("base") + link_xml("l1") +
         link_xml("l2") + link_xml("tip") +
         "<joint name=\"j1\" type=\"revolute\"><parent link=\"base\"/><child link=\"l1\"/>"
         "<origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/><axis xyz=\"0 0 1\"/>" + limit + "</joint>"
         "<joint name=\"j2\" type=\"revolute\"><parent link=\"l1\"/><child link=\"l2\"/>"
         "<origin xyz=\"0.4 0 0\" rpy=\"0 0 0\"/><axis xyz=\"0 0 1\"/>" + limit + "</joint>"
         "<joint name=\"tip_joint\" type=\"fixed\"><parent link=\"l2\"/><child link=\"tip\"/>"
         "<origin xyz=\"0.3 0 0\" rpy=\"0 0 0\"/></joint></robot>";
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no std::invalid_argument thrown)";
}

TEST(Kinematics, PlanarTwoLinkFkMatchesClosedForm) {
  ArmKinematics arm(write_temp("planar.urdf", planar_urdf()), "base", "tip", 2);
  ASSERT_EQ(arm.num_joints(), 2);
  EXPECT_EQ(arm.joint_names(), (std::vector<std::string>{"j1", "j2"}));
  EXPECT_DOUBLE_EQ(arm.lower_limits()(0), -3.0);
  EXPECT_DOUBLE_EQ(arm.upper_limits()(1), 3.0);
  EXPECT_DOUBLE_EQ(arm.velocity_limits()(1), 2.0);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int k = 0; k < 50; ++k) {
    VectorXd q(2);
    q << u(rng), u(rng);
    Isometry3d T;
    ASSERT_TRUE(arm.fk(q, T));
    const Vector3d expected(kL1 * std::cos(q(0)) + kL2 * std::cos(q(0) + q(1)),
                            kL1 * std::sin(q(0)) + kL2 * std::sin(q(0) + q(1)), 0.1);
    EXPECT_LT((T.translation() - expected).norm(), 1e-12);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(q(0) + q(1), Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LT((T.linear() - R).norm(), 1e-12);
  }
  VectorXd wrong(3);
  Isometry3d T;
  EXPECT_FALSE(arm.fk(wrong, T));
}

TEST(Kinematics, MissingFileIsNamed) {
  const std::string msg = message_of([] { ArmKinematics("/nonexistent/robot.urdf", "a", "b"); });
  EXPECT_NE(msg.find("not found"), std::string::npos) << msg;
  EXPECT_NE(msg.find("/nonexistent/robot.urdf"), std::string::npos) << msg;
}

TEST(Kinematics, BrokenXmlQuotesUrdfdom) {
  const std::string path = write_temp("broken.urdf", "<robot name=\"x\"><link name=\"a\">");
  const std::string msg = message_of([&] { ArmKinematics(path, "a", "a"); });
  EXPECT_NE(msg.find("could not parse"), std::string::npos) << msg;
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  // urdfdom's own reason (TinyXML's error) is inside ours, not only our hint.
  EXPECT_EQ(msg.find("(no reason given)"), std::string::npos) << msg;
}

TEST(Kinematics, RevoluteJointWithoutLimitsIsRejected) {
  const std::string path = write_temp("nolimits.urdf", planar_urdf(false));
  const std::string msg = message_of([&] { ArmKinematics(path, "base", "tip"); });
  EXPECT_NE(msg.find("could not parse"), std::string::npos) << msg;
  EXPECT_NE(msg.find("limit"), std::string::npos) << msg;
}

// urdfdom accepts joints that loop back (here a link that is its own child); the walk refuses
// them, and the looping links must not outlive the refusal (LeakSanitizer, make sanitize).
TEST(Kinematics, JointsThatDoNotFormATreeAreRejected) {
  const std::string xml =
      "<robot name=\"loop\">" + link_xml("a") + link_xml("b") +
      "<joint name=\"j1\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>"
      "<joint name=\"j2\" type=\"fixed\"><parent link=\"b\"/><child link=\"b\"/></joint>"
      "</robot>";
  const std::string msg = message_of([&] { pivot::kinematics::load_urdf_string(xml, "loop"); });
  EXPECT_NE(msg.find("link 'b' is reached twice"), std::string::npos) << msg;
}

TEST(Kinematics, UnknownLinkListsValidOnes) {
  const std::string path = write_temp("planar2.urdf", planar_urdf());
  const std::string msg = message_of([&] { ArmKinematics(path, "base", "hand"); });
  EXPECT_NE(msg.find("unknown link 'hand'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("root 'base'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'tip'"), std::string::npos) << msg;
}

TEST(Kinematics, TooShortChainIsRejected) {
  const std::string path = write_temp("planar3.urdf", planar_urdf());
  const std::string msg = message_of([&] { ArmKinematics(path, "l1", "tip", 7); });
  EXPECT_NE(msg.find("has 1 joints, expected at least 7"), std::string::npos) << msg;
}

// min_joints = 0 admits a chain of fixed joints: FK is its constant pose and IK has nothing to
// move (it reported the error, then stepped with maxCoeff of an empty vector: undefined).
TEST(Kinematics, ChainWithoutJointsHasAConstantPose) {
  const std::string path = write_temp("planar4.urdf", planar_urdf());
  ArmKinematics arm(path, "l2", "tip", 0);
  ASSERT_EQ(arm.num_joints(), 0);
  const VectorXd none(0);
  Isometry3d T;
  ASSERT_TRUE(arm.fk(none, T));
  EXPECT_LT((T.translation() - Vector3d(kL2, 0, 0)).norm(), 1e-12);
  VectorXd q_out(0);
  const auto at = arm.ik(T.translation(), Quaterniond(T.linear()), none, q_out);
  EXPECT_TRUE(at.ok);
  const auto off = arm.ik(T.translation() + Vector3d(0, 0, 0.1), Quaterniond(T.linear()), none,
                          q_out);
  EXPECT_FALSE(off.ok);
  EXPECT_EQ(off.iterations, 0);
  EXPECT_NEAR(off.position_error_m, 0.1, 1e-12);
}

TEST(Kinematics, InvalidSettingsAreNamed) {
  IkSettings s;
  s.damping = -1;
  const std::string msg =
      message_of([&] { ArmKinematics(kSda5f, "torso_link_b1", "arm_left_ball", 7, s); });
  EXPECT_NE(msg.find("damping"), std::string::npos) << msg;
}

TEST(Kinematics, Sda5fChainsAndLimitsFromUrdf) {
  ArmKinematics left(kSda5f, "torso_link_b1", "arm_left_ball", 7);
  ArmKinematics right(kSda5f, "torso_link_b1", "arm_right_ball", 7);
  ArmKinematics with_torso(kSda5f, "base_link", "arm_left_ball", 8);
  EXPECT_EQ(left.num_joints(), 7);
  EXPECT_EQ(right.num_joints(), 7);
  EXPECT_EQ(with_torso.num_joints(), 8);
  EXPECT_EQ(left.joint_names().front(), "arm_left_joint_1_s");
  EXPECT_EQ(right.joint_names().back(), "arm_right_joint_7_t");
  EXPECT_EQ(with_torso.joint_names().front(), "torso_joint_b1");
  EXPECT_DOUBLE_EQ(left.lower_limits()(0), -1.57);
  EXPECT_DOUBLE_EQ(left.upper_limits()(0), 4.71);
  EXPECT_DOUBLE_EQ(left.velocity_limits()(6), 6.10);
}

// Reachable targets: FK of random configurations near a nominal posture (seeded), solved from
// the nominal posture. Counts successes and checks every returned q is inside the limits.
double solve_rate(ArmKinematics& arm, const VectorXd& nominal, int trials, double spread,
                  double* worst_position_error) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-spread, spread);
  const auto n = arm.num_joints();
  int solved = 0;
  *worst_position_error = 0;
  for (int k = 0; k < trials; ++k) {
    VectorXd q_true(n);
    for (int i = 0; i < n; ++i) q_true(i) = nominal(i) + u(rng);
    q_true = q_true.cwiseMax(arm.lower_limits()).cwiseMin(arm.upper_limits());
    Isometry3d T;
    EXPECT_TRUE(arm.fk(q_true, T));
    VectorXd q(n);
    const auto r = arm.ik(T.translation(), Quaterniond(T.linear()), nominal, q);
    EXPECT_TRUE((q.array() >= arm.lower_limits().array()).all());
    EXPECT_TRUE((q.array() <= arm.upper_limits().array()).all());
    if (r.ok) {
      ++solved;
      Isometry3d T2;
      arm.fk(q, T2);
      *worst_position_error =
          std::max(*worst_position_error, (T2.translation() - T.translation()).norm());
    }
  }
  return static_cast<double>(solved) / trials;
}

// Hands about 0.45 m ahead of the torso joint, 0.25 m to the side, 0.15 m up, tool z pointing
// inwards (found by IK, well away from singularities: σ_min(J) ≈ 0.14). The arms are mirror
// images (flipped axes), so the same q serves both.
VectorXd nominal_posture() {
  VectorXd q(7);
  q << 1.33, -0.22, 0.25, -0.33, -0.06, -1.45, -1.57;
  return q;
}

TEST(Kinematics, IkSolveRateOnReachableTargets) {
  for (const char* tip : {"arm_left_ball", "arm_right_ball"}) {
    ArmKinematics arm(kSda5f, "torso_link_b1", tip, 7);
    arm.set_posture(nominal_posture());
    double worst = 0;
    const double rate = solve_rate(arm, nominal_posture(), 500, 0.5, &worst);
    std::printf("%s: IK solve rate %.1f %%, worst position error of solved %.2e m\n", tip,
                100 * rate, worst);
    EXPECT_GE(rate, 0.99) << tip;
    EXPECT_LE(worst, arm.settings().position_tolerance_m);
  }
}

TEST(Kinematics, IkRespectsLimitsForUnreachableTargets) {
  ArmKinematics arm(kSda5f, "torso_link_b1", "arm_left_ball", 7);
  VectorXd q(7);
  const auto r = arm.ik(Vector3d(3.0, 0.0, 0.0), Quaterniond::Identity(), nominal_posture(), q);
  EXPECT_FALSE(r.ok);
  EXPECT_GT(r.position_error_m, 1.0);
  EXPECT_TRUE((q.array() >= arm.lower_limits().array()).all());
  EXPECT_TRUE((q.array() <= arm.upper_limits().array()).all());
}

TEST(Kinematics, VelocityIkTracksTwistAndUsesNullSpaceForPosture) {
  ArmKinematics arm(kSda5f, "torso_link_b1", "arm_left_ball", 7);
  const VectorXd q = nominal_posture();
  VectorXd posture = q;
  posture(2) += 0.5;  // elbow swivel away from q: only the null space may move towards it
  arm.set_posture(posture);
  Vector6d twist;
  twist << 0.05, -0.02, 0.03, 0.1, 0.0, -0.1;
  VectorXd qdot(7);
  ASSERT_TRUE(arm.velocity_ik(q, twist, qdot));
  Eigen::MatrixXd J(6, 7);
  ASSERT_TRUE(arm.jacobian(q, J));
  // Damped least squares: the achieved twist is close to the desired one, and the posture term
  // does not disturb the task (it lives in the null space).
  EXPECT_LT((J * qdot - twist).norm(), 0.05 * twist.norm());
  VectorXd qdot_task(7);
  arm.set_posture(q);
  ASSERT_TRUE(arm.velocity_ik(q, twist, qdot_task));
  EXPECT_LT((J * (qdot - qdot_task)).norm(), 1e-4);
  EXPECT_GT((qdot - qdot_task).norm(), 1e-3);  // the posture did act
}

#if PIVOT_TEST_COUNTS_MALLOC
TEST(Kinematics, HotPathAllocatesNothing) {
  ArmKinematics arm(kSda5f, "torso_link_b1", "arm_right_ball", 7);
  const VectorXd q = nominal_posture();
  VectorXd qdot(7), q_out(7);
  Isometry3d T;
  Vector6d twist = Vector6d::Constant(0.01);
  arm.fk(q + VectorXd::Constant(7, 0.05), T);  // a reachable target near q
  const Vector3d p = T.translation();
  const Quaterniond R(T.linear());
  const long before = pivot::test::malloc_calls();
  bool ok = arm.fk(q, T);
  ok = arm.velocity_ik(q, twist, qdot) && ok;
  const auto r = arm.ik(p, R, q, q_out);
  const long allocations = pivot::test::malloc_calls() - before;
  EXPECT_TRUE(ok);
  EXPECT_TRUE(r.ok) << r.iterations << " iterations, position error " << r.position_error_m
                    << " m, orientation error " << r.orientation_error_rad << " rad";
  EXPECT_EQ(allocations, 0);
}
#endif

}  // namespace
