// pivot::model: rotations, Euler angles and W, the polyhedron, inertia and support states
// against known answers.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::Vector4d;
namespace pm = pivot::model;

// Independent rotation: Eigen's AngleAxis, R = Rz(yaw) Ry(pitch) Rx(roll).
Matrix3d reference_rotation(const Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Vector3d::UnitX()))
      .toRotationMatrix();
}

Vector3d random_euler(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-3.0, 3.0), pitch(-1.4, 1.4);
  return {angle(rng), pitch(rng), angle(rng)};
}

TEST(Rotation, SkewIsCrossProduct) {
  const Vector3d v(0.3, -1.2, 2.5), a(-0.7, 0.4, 1.1);
  EXPECT_TRUE((pm::skew(v) * a).isApprox(v.cross(a), 1e-15));
  EXPECT_TRUE((pm::skew(v) + pm::skew(v).transpose()).isZero(0.0));
}

TEST(Rotation, LogRotationIsTheAxisTimesTheAngle) {
  const Vector3d axis = Vector3d(0.2, -0.5, 0.8).normalized();
  for (double angle : {0.0, 1e-7, 0.3, 2.0, 3.1}) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    EXPECT_TRUE(pm::log_rotation(R).isApprox(angle * axis, 1e-9) ||
                (angle == 0.0 && pm::log_rotation(R).isZero(1e-15)))
        << angle;
    // exp(skew(w)) for the log w gives the rotation back.
    const Vector3d w = pm::log_rotation(R);
    const Eigen::Matrix3d back =
        w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                     : Eigen::Matrix3d::Identity();
    EXPECT_TRUE(back.isApprox(R, 1e-12)) << angle;
  }
}

TEST(Rotation, EulerMatchesAngleAxisComposition) {
  std::mt19937 rng(7);
  for (int i = 0; i < 200; ++i) {
    const Vector3d e = random_euler(rng);
    EXPECT_TRUE(pm::rotation_from_euler(e).isApprox(reference_rotation(e), 1e-12));
  }
}

TEST(Rotation, KnownAnswers) {
  // yaw 90°: body x -> world y.
  const Matrix3d Rz = pm::rotation_from_euler(Vector3d(0, 0, M_PI / 2));
  EXPECT_TRUE((Rz * Vector3d::UnitX()).isApprox(Vector3d::UnitY(), 1e-15));
  // positive pitch lowers the +x end (x -> -z component).
  const Matrix3d Ry = pm::rotation_from_euler(Vector3d(0, 0.3, 0));
  EXPECT_NEAR((Ry * Vector3d::UnitX()).z(), -std::sin(0.3), 1e-15);
  // PyBullet: getQuaternionFromEuler([0.1, 0.2, 0.3]) =
  // (0.034270798550482096, 0.10602051106179562, 0.14357217502739192, 0.9833474432563558)
  const Vector4d q = pm::quaternion_from_euler(Vector3d(0.1, 0.2, 0.3));
  EXPECT_NEAR(q[0], 0.034270798550482096, 1e-12);
  EXPECT_NEAR(q[1], 0.10602051106179562, 1e-12);
  EXPECT_NEAR(q[2], 0.14357217502739192, 1e-12);
  EXPECT_NEAR(q[3], 0.9833474432563558, 1e-12);
}

TEST(Rotation, EulerAndQuaternionRoundTrips) {
  std::mt19937 rng(11);
  for (int i = 0; i < 200; ++i) {
    const Vector3d e = random_euler(rng);
    const Matrix3d R = pm::rotation_from_euler(e);
    EXPECT_TRUE(pm::euler_from_rotation(R).isApprox(e, 1e-10)) << e.transpose();
    const Vector4d q = pm::quaternion_from_euler(e);
    EXPECT_NEAR(q.norm(), 1.0, 1e-14);
    EXPECT_TRUE(pm::euler_from_quaternion(q).isApprox(e, 1e-10));
    EXPECT_TRUE(pm::rotation_from_quaternion(q).isApprox(R, 1e-12));
    const Vector4d q2 = pm::quaternion_from_rotation(R);
    EXPECT_TRUE(q2.isApprox(q, 1e-12) || q2.isApprox(-q, 1e-12));
    // Against Eigen's quaternion (w, x, y, z internally).
    const Eigen::Quaterniond qe(R);
    EXPECT_NEAR(std::abs(qe.coeffs().dot(q)), 1.0, 1e-12);
  }
}

TEST(Rotation, GimbalLockKeepsTheRotation) {
  const Vector3d e(0.4, M_PI / 2, -0.3);
  const Matrix3d R = pm::rotation_from_euler(e);
  const Vector3d back = pm::euler_from_rotation(R);
  EXPECT_DOUBLE_EQ(back.x(), 0.0);
  EXPECT_TRUE(pm::rotation_from_euler(back).isApprox(R, 1e-12));
}

TEST(Rotation, EulerRateMatrixInverse) {
  std::mt19937 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Vector3d e = random_euler(rng);
    EXPECT_TRUE((pm::euler_rate_matrix(e) * pm::euler_rate_matrix_inverse(e))
                    .isApprox(Matrix3d::Identity(), 1e-10));
  }
}

TEST(Rotation, EulerRatesMatchFiniteDifferenceOfIntegratedRotation) {
  // Integrate R' = R [ω×] exactly over a small dt (body-frame ω constant), difference the Euler
  // angles, compare with W ω. Central difference: error O(dt²).
  std::mt19937 rng(5);
  const double dt = 1e-5;
  for (int i = 0; i < 50; ++i) {
    const Vector3d e = random_euler(rng) * 0.9;
    const Vector3d omega(0.7, -1.3, 0.4);
    const Matrix3d R = pm::rotation_from_euler(e);
    const Matrix3d step = Eigen::AngleAxisd(omega.norm() * dt, omega.normalized()).toRotationMatrix();
    const Vector3d e_plus = pm::euler_from_rotation(R * step);
    const Vector3d e_minus = pm::euler_from_rotation(R * step.transpose());
    const Vector3d rate = (e_plus - e_minus) / (2 * dt);
    EXPECT_TRUE(rate.isApprox(pm::euler_rate_matrix(e) * omega, 1e-6))
        << rate.transpose() << " vs " << (pm::euler_rate_matrix(e) * omega).transpose();
  }
}

TEST(Polyhedron, BoxGeometry) {
  const auto box = pm::ConvexPolyhedron::make_box(0.6, 0.4, 0.2);
  ASSERT_EQ(box.vertices().size(), 8u);
  ASSERT_EQ(box.faces().size(), 6u);
  ASSERT_EQ(box.edges().size(), 12u);
  EXPECT_TRUE(box.vertices()[0].isApprox(Vector3d(-0.3, -0.2, -0.1)));
  EXPECT_TRUE(box.vertices()[7].isApprox(Vector3d(0.3, 0.2, 0.1)));
  for (const auto& face : box.faces()) {
    // Counter-clockwise from outside: the loop's area vector is along the outward normal.
    Vector3d area = Vector3d::Zero();
    for (std::size_t k = 0; k < face.vertices.size(); ++k) {
      area += box.vertices()[face.vertices[k]].cross(
          box.vertices()[face.vertices[(k + 1) % face.vertices.size()]]);
    }
    EXPECT_GT(area.normalized().dot(face.normal_body), 1.0 - 1e-12);
  }
  for (const auto& edge : box.edges()) {
    // Box edges are axis-aligned: two coordinates agree.
    const Vector3d d = box.vertices()[edge.b] - box.vertices()[edge.a];
    EXPECT_EQ((d.array().abs() > 1e-12).count(), 1);
  }
  EXPECT_GE(box.find_edge(0, 1), 0);
  EXPECT_EQ(box.find_edge(0, 7), -1);
}

TEST(Polyhedron, RejectsBadInput) {
  EXPECT_THROW(pm::ConvexPolyhedron::make_box(0.0, 1, 1), std::invalid_argument);
  EXPECT_THROW(pm::ConvexPolyhedron::make_box(1, -1, 1), std::invalid_argument);
  EXPECT_THROW(pm::ConvexPolyhedron::make_box(1, 1, NAN), std::invalid_argument);
  try {
    pm::ConvexPolyhedron::make_box(1, 1, -2.5);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("size_z must be a finite length > 0 (m), got -2.5"),
              std::string::npos)
        << e.what();
  }
  // Inward normal on a face: rejected.
  const auto box = pm::ConvexPolyhedron::make_box(1, 1, 1);
  auto faces = box.faces();
  faces[0].normal_body = -faces[0].normal_body;
  EXPECT_THROW(pm::ConvexPolyhedron(box.vertices(), faces), std::invalid_argument);
  faces = box.faces();
  faces[1].vertices[0] = 42;
  EXPECT_THROW(pm::ConvexPolyhedron(box.vertices(), faces), std::invalid_argument);
}

TEST(RigidBody, SolidBoxInertiaClosedForm) {
  const auto body = pm::RigidBody::make_solid_box(0.6, 0.4, 0.2, 1.4);
  const Matrix3d& I = body.inertia_com_body();
  EXPECT_NEAR(I(0, 0), 1.4 / 12 * (0.16 + 0.04), 1e-15);
  EXPECT_NEAR(I(1, 1), 1.4 / 12 * (0.36 + 0.04), 1e-15);
  EXPECT_NEAR(I(2, 2), 1.4 / 12 * (0.36 + 0.16), 1e-15);
  EXPECT_NEAR(I(0, 1), 0.0, 0.0);
  EXPECT_DOUBLE_EQ(body.mass(), 1.4);
}

TEST(RigidBody, ParallelAxisAboutCorner) {
  // Closed form for a solid box about its corner (a, b, c edges, corner at (-a,-b,-c)/2):
  // Ixx = m (b² + c²) / 3, Ixy = m a b / 4 with the sign of the product of offsets (-)(-) -> -.
  const double a = 0.6, b = 0.4, c = 0.2, m = 1.4;
  const auto body = pm::RigidBody::make_solid_box(a, b, c, m);
  const Matrix3d Ip = body.inertia_about(body.shape().vertices()[0]);
  EXPECT_NEAR(Ip(0, 0), m * (b * b + c * c) / 3, 1e-14);
  EXPECT_NEAR(Ip(1, 1), m * (a * a + c * c) / 3, 1e-14);
  EXPECT_NEAR(Ip(2, 2), m * (a * a + b * b) / 3, 1e-14);
  EXPECT_NEAR(Ip(0, 1), -m * a * b / 4, 1e-14);
  EXPECT_NEAR(Ip(0, 2), -m * a * c / 4, 1e-14);
  EXPECT_NEAR(Ip(1, 2), -m * b * c / 4, 1e-14);
  EXPECT_TRUE(body.inertia_about(body.com_body()).isApprox(body.inertia_com_body()));
}

TEST(RigidBody, RejectsBadInput) {
  EXPECT_THROW(pm::RigidBody::make_solid_box(1, 1, 1, 0.0), std::invalid_argument);
  EXPECT_THROW(pm::RigidBody::make_solid_box(1, 1, 1, -1.0), std::invalid_argument);
  EXPECT_THROW(pm::RigidBody::make_solid_box(1, 1, 1, INFINITY), std::invalid_argument);
  const auto box = pm::ConvexPolyhedron::make_box(1, 1, 1);
  // Violates the triangle inequality I1 + I2 >= I3.
  EXPECT_THROW(pm::RigidBody(box, 1.0, Vector3d(0.1, 0.1, 1.0).asDiagonal().toDenseMatrix()),
               std::invalid_argument);
  Matrix3d asym = Matrix3d::Identity();
  asym(0, 1) = 0.1;
  EXPECT_THROW(pm::RigidBody(box, 1.0, asym), std::invalid_argument);
  try {
    pm::RigidBody::make_solid_box(1, 1, 1, -3.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mass_kg must be a finite mass > 0 (kg), got -3"),
              std::string::npos)
        << e.what();
  }
}

TEST(Support, StatesOfATiltedBox) {
  const auto box = pm::ConvexPolyhedron::make_box(0.6, 0.4, 0.2);
  // Flat: the bottom face (-z, index 4).
  pm::Support s = pm::find_support(box, Matrix3d::Identity());
  EXPECT_EQ(s.state, pm::SupportState::kQS);
  EXPECT_EQ(s.face, 4);
  // Pitch up the front (negative pitch): the hind bottom edge, vertices 0 and 2 (x = -, z = -).
  s = pm::find_support(box, pm::rotation_from_euler(Vector3d(0, -0.1, 0)));
  EXPECT_EQ(s.state, pm::SupportState::kDS);
  ASSERT_GE(s.edge, 0);
  EXPECT_EQ(box.edges()[s.edge].a, 0);
  EXPECT_EQ(box.edges()[s.edge].b, 2);
  // Add a positive roll (raises +y): vertex 0 alone.
  s = pm::find_support(box, pm::rotation_from_euler(Vector3d(0.06, -0.12, 0.3)));
  EXPECT_EQ(s.state, pm::SupportState::kSS);
  EXPECT_EQ(s.vertex, 0);
  EXPECT_THROW(pm::find_support(box, Matrix3d::Identity(), -1.0), std::invalid_argument);
}

}  // namespace
