// pivot::runtime::StateEstimator and the controller's sensing mode: the orientation carried by
// the grip (the two ball centres and the pivot) between camera samples (known answers), the vision innovation that flags a push,
// the force residual that flags an unknown load, stale samples, the position from the hands,
// and the sensing-mode tick (no ground truth read, allocation free, detection after the delay).
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <string>

#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"
#include "pivot/runtime/controller.hpp"
#include "pivot/runtime/estimator.hpp"

#include "malloc_counter.hpp"
#include "test_helpers.hpp"

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::Vector4d;
using pivot::runtime::Controller;
using pivot::runtime::ControllerSettings;
using pivot::runtime::EstimatorSettings;
using pivot::runtime::Sensors;
using pivot::runtime::StateEstimator;
using pivot::runtime::StateSource;
using pivot::runtime::VisionSample;
using pivot::test::throw_message;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Matrix3d rot(const Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

Vector4d xyzw(const Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return {q.x(), q.y(), q.z(), q.w()};
}

double angle_between(const Matrix3d& a, const Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}

EstimatorSettings settings() {
  EstimatorSettings s;
  s.ball_radius_m = 0.03;
  s.contact_body[0] = {0.2, -0.2, 0.0};
  s.contact_body[1] = {0.2, 0.2, 0.0};
  s.omega_filter_s = 0.0;  // unfiltered: the known answers below are exact
  s.force_filter_s = 0.05;
  s.vision_confirm_rad = 0.0;  // every sample used as it comes (confirmation: its own test)
  s.vision_blend_s = 0.0;      // every sample resets the orientation (blending: its own test)
  return s;
}

// The box at (R, p); the balls on their contacts, moving with it; a hind vertex its pivot.
struct World {
  Matrix3d R = Matrix3d::Identity();
  Vector3d p{0.0, 0.0, 0.9};
  Vector3d pivot_body{-0.3, -0.2, -0.1};
  Vector3d hand_p[2];
  Vector3d zero[2] = {Vector3d::Zero(), Vector3d::Zero()};
  void place(const EstimatorSettings& s) {
    for (int i = 0; i < 2; ++i) {
      hand_p[i] = p + R * s.contact_body[i] - s.ball_radius_m * (R * s.normal_body[i]);
    }
  }
  Vector3d pivot() const { return p + R * pivot_body; }
  /// Turns the box to R_new about its pivot (which stays where it is), the balls with it.
  void turn_to(const Matrix3d& R_new, const EstimatorSettings& s) {
    const Vector3d c = pivot();
    R = R_new;
    p = c - R * pivot_body;
    place(s);
  }
  VisionSample vision(double t) const {
    VisionSample v;
    v.valid = true;
    v.t_s = t;
    v.position = p;
    v.quaternion = xyzw(R);
    return v;
  }
};

TEST(StateEstimator, TheGripCarriesTheOrientationBetweenCameraSamples) {
  const EstimatorSettings s = settings();
  StateEstimator est(s);
  World w;
  w.place(s);
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  const VisionSample first = w.vision(0.0);
  // The box turns 0.5 rad/s about a tilted axis through its pivot; no new camera sample for
  // 0.2 s: the two ball centres and the pivot give the turn exactly.
  const Vector3d axis = Vector3d(0.2, -0.4, 1.0).normalized();
  for (int k = 1; k <= 20; ++k) {
    const double t = 0.01 * k;
    const Vector3d pivot = w.pivot();
    w.turn_to(rot(axis, 0.5 * t), s);
    ASSERT_TRUE((w.pivot() - pivot).norm() < 1e-12);
    ASSERT_TRUE(est.update(t, first, w.hand_p, pivot, w.zero, w.zero));
    EXPECT_LT(angle_between(est.rotation(), w.R), 1e-9) << "t = " << t;
    EXPECT_LT((est.position() - w.p).norm(), 1e-9);
  }
  EXPECT_LT((est.angular_velocity() - 0.5 * axis).norm(), 1e-6);
  EXPECT_FALSE(est.new_vision());
}

TEST(StateEstimator, InnovationIsWhatTheGripDidNotExplain) {
  const EstimatorSettings s = settings();
  StateEstimator est(s);
  World w;
  w.place(s);
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  // The hands turn the box 6° in yaw about its pivot by t = 0.1; a camera sample then agrees:
  // no innovation.
  for (int k = 1; k <= 10; ++k) {
    const Vector3d pivot = w.pivot();
    w.turn_to(rot(Vector3d::UnitZ(), 6.0 * kDeg * k / 10.0), s);
    ASSERT_TRUE(est.update(0.01 * k, k == 10 ? w.vision(0.1) : VisionSample{}, w.hand_p, pivot,
                           w.zero, w.zero));
  }
  EXPECT_TRUE(est.new_vision());
  EXPECT_LT(est.innovation_rad(), 1e-9);
  // A push pitches the box 3° about the hands' line (y) while the hands stay put (the pivot
  // lifts, the controller does not know): the next camera sample (taken at 0.11, received at
  // 0.13) shows it, the grip does not.
  const Vector3d pivot = w.pivot();
  const Matrix3d pushed = rot(Vector3d::UnitY(), 3.0 * kDeg) * w.R;
  VisionSample late;
  late.valid = true;
  late.t_s = 0.11;
  late.quaternion = xyzw(pushed);
  ASSERT_TRUE(est.update(0.12, VisionSample{}, w.hand_p, pivot, w.zero, w.zero));
  ASSERT_TRUE(est.update(0.13, late, w.hand_p, pivot, w.zero, w.zero));
  EXPECT_TRUE(est.new_vision());
  EXPECT_NEAR(est.innovation_rad(), 3.0 * kDeg, 1e-9);
  EXPECT_LT(angle_between(est.rotation(), pushed), 1e-9) << "the estimate follows the camera";
  // The same sample again is not new.
  ASSERT_TRUE(est.update(0.14, late, w.hand_p, pivot, w.zero, w.zero));
  EXPECT_FALSE(est.new_vision());
}

TEST(StateEstimator, LevellingRemovesTheCamerasTiltBiasSeenAtRest) {
  // The box rests flat, yawed 10°; the cameras (miscalibrated) see it pitched 0.5° and rolled
  // -0.3° more, in every sample. Levelled, the estimate is flat with the yaw the camera gave;
  // without levelling it keeps the bias.
  EstimatorSettings s = settings();
  World w;
  w.R = rot(Vector3d::UnitZ(), 10.0 * kDeg);
  w.place(s);
  const Matrix3d bias = rot(Vector3d::UnitY(), 0.5 * kDeg) * rot(Vector3d::UnitX(), -0.3 * kDeg);
  VisionSample seen = w.vision(0.0);
  seen.quaternion = xyzw(bias * w.R);
  StateEstimator levelled(s);
  ASSERT_TRUE(levelled.start(0.0, seen, w.hand_p));
  EXPECT_LT(levelled.rotation().col(2).cross(Vector3d::UnitZ()).norm(), 1e-12) << "flat";
  const Vector3d x = levelled.rotation().col(0);
  EXPECT_NEAR(std::atan2(x.y(), x.x()), 10.0 * kDeg, 0.01 * kDeg) << "the camera's yaw, kept";
  seen.t_s = 0.05;  // a later sample with the same bias: still flat
  ASSERT_TRUE(levelled.update(0.06, seen, w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_TRUE(levelled.new_vision());
  EXPECT_LT(levelled.rotation().col(2).cross(Vector3d::UnitZ()).norm(), 1e-6);
  EXPECT_LT(angle_between(levelled.levelled(seen.quaternion), levelled.rotation()), 1e-12);

  s.level_at_start = false;
  StateEstimator raw(s);
  seen.t_s = 0.0;
  ASSERT_TRUE(raw.start(0.0, seen, w.hand_p));
  EXPECT_NEAR(angle_between(raw.rotation(), w.R), angle_between(bias, Matrix3d::Identity()),
              1e-12);
  EXPECT_LT(angle_between(raw.level(), Matrix3d::Identity()), 1e-15);
}

TEST(StateEstimator, CameraSamplesAreBlendedInUnlessTheBoxTurnedInTheGrip) {
  // vision_blend_s = 1 s: a sample 1° off the hands-carried orientation, 0.1 s after the
  // previous one, moves the estimate by 1 - exp(-0.1) of it; one 3° off (over the 2° snap) is
  // taken whole, and so is one 1° off after a snap request (the controller's, on a detection).
  EstimatorSettings s = settings();
  s.vision_blend_s = 1.0;
  s.vision_snap_rad = 2.0 * kDeg;
  StateEstimator est(s);
  World w;
  w.place(s);
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  VisionSample off = w.vision(0.1);
  off.quaternion = xyzw(rot(Vector3d::UnitX(), 1.0 * kDeg));
  ASSERT_TRUE(est.update(0.1, off, w.hand_p, w.pivot(), w.zero, w.zero));
  const double share = 1.0 - std::exp(-0.1);
  EXPECT_NEAR(angle_between(est.rotation(), Matrix3d::Identity()), share * 1.0 * kDeg, 1e-9);
  EXPECT_NEAR(angle_between(est.rotation(), rot(Vector3d::UnitX(), share * kDeg)), 0.0, 1e-9);
  // The hands stay put: the blended orientation is carried on unchanged.
  ASSERT_TRUE(est.update(0.15, VisionSample{}, w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_NEAR(angle_between(est.rotation(), rot(Vector3d::UnitX(), share * kDeg)), 0.0, 1e-9);
  VisionSample turned = w.vision(0.2);
  turned.quaternion = xyzw(rot(Vector3d::UnitY(), 3.0 * kDeg));
  ASSERT_TRUE(est.update(0.2, turned, w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_LT(angle_between(est.rotation(), rot(Vector3d::UnitY(), 3.0 * kDeg)), 1e-9);
  const Matrix3d R3 = rot(Vector3d::UnitY(), 3.0 * kDeg), nudge = rot(Vector3d::UnitX(), kDeg);
  est.request_snap();
  ASSERT_TRUE(est.update(0.25, VisionSample{}, w.hand_p, w.pivot(), w.zero, w.zero));  // waits
  VisionSample nudged = w.vision(0.3);
  nudged.quaternion = xyzw(nudge * R3);
  ASSERT_TRUE(est.update(0.3, nudged, w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_LT(angle_between(est.rotation(), nudge * R3), 1e-9);
  VisionSample back = w.vision(0.4);  // the request was used up: blended again
  back.quaternion = xyzw(R3);
  ASSERT_TRUE(est.update(0.4, back, w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_NEAR(angle_between(est.rotation(), rot(Vector3d::UnitX(), (1.0 - share) * kDeg) * R3),
              0.0, 1e-9);
  // vision_blend_s = 0: every sample resets the orientation.
  s.vision_blend_s = 0.0;
  StateEstimator reset(s);
  ASSERT_TRUE(reset.start(0.0, w.vision(0.0), w.hand_p));
  ASSERT_TRUE(reset.update(0.1, off, w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_LT(angle_between(reset.rotation(), rot(Vector3d::UnitX(), 1.0 * kDeg)), 1e-9);
  s.vision_blend_s = -1.0;
  EXPECT_NE(throw_message([&] { StateEstimator bad(s); }).find("vision_blend_s"),
            std::string::npos);
}

TEST(StateEstimator, AFarSampleWaitsForTheNextOneToConfirmIt) {
  // vision_confirm_rad = 3°: a lone sample 6° off (a camera outlier) is dropped; two samples in
  // a row 4° off (the box really turned in the grip) are used, from the second; samples closer
  // than 3° are used as they come.
  EstimatorSettings s = settings();
  s.vision_confirm_rad = 3.0 * kDeg;
  StateEstimator est(s);
  World w;
  w.place(s);
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  const auto sample = [&](double t, const Matrix3d& R) {
    VisionSample v = w.vision(t);
    v.quaternion = xyzw(R);
    return v;
  };
  const Matrix3d outlier = rot(Vector3d::UnitZ(), 6.0 * kDeg);
  ASSERT_TRUE(est.update(0.10, sample(0.10, outlier), w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_FALSE(est.new_vision()) << "held back";
  EXPECT_LT(angle_between(est.rotation(), Matrix3d::Identity()), 1e-12);
  // The same sample again (the feed repeats the newest one) is not looked at twice.
  ASSERT_TRUE(est.update(0.11, sample(0.10, outlier), w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_FALSE(est.new_vision());
  // The next frame agrees with the estimate, not with the outlier: the outlier is dropped.
  const Matrix3d near = rot(Vector3d::UnitX(), 0.5 * kDeg);
  ASSERT_TRUE(est.update(0.17, sample(0.17, near), w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_TRUE(est.new_vision());
  EXPECT_LT(angle_between(est.rotation(), near), 1e-9);
  // Two frames in a row 4° away (pitched in the grip): the first waits, the second is used.
  const Matrix3d pitched = rot(Vector3d::UnitY(), 4.0 * kDeg);
  ASSERT_TRUE(est.update(0.24, sample(0.24, pitched), w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_FALSE(est.new_vision());
  EXPECT_LT(angle_between(est.rotation(), near), 1e-9);
  ASSERT_TRUE(est.update(0.31, sample(0.31, pitched), w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_TRUE(est.new_vision());
  EXPECT_LT(angle_between(est.rotation(), pitched), 1e-9) << "confirmed: taken whole";
  s.vision_confirm_rad = -1.0;
  EXPECT_NE(throw_message([&] { StateEstimator bad(s); }).find("vision_confirm_rad"),
            std::string::npos);
}

TEST(StateEstimator, StaleCameraSamplesAreNotUsed) {
  EstimatorSettings s = settings();
  s.vision_max_age_s = 0.1;
  StateEstimator est(s);
  World w;
  w.place(s);
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  for (int k = 1; k <= 30; ++k) {
    ASSERT_TRUE(est.update(0.01 * k, VisionSample{}, w.hand_p, w.pivot(), w.zero, w.zero));
  }
  EXPECT_FALSE(est.vision_fresh());
  EXPECT_NEAR(est.vision_age_s(), 0.3, 1e-12);
  VisionSample old;  // taken 0.15 s ago, pitched: too old to use
  old.valid = true;
  old.t_s = 0.16;
  old.quaternion = xyzw(rot(Vector3d::UnitY(), 0.2));
  ASSERT_TRUE(est.update(0.31, old, w.hand_p, w.pivot(), w.zero, w.zero));
  EXPECT_FALSE(est.new_vision());
  EXPECT_LT(angle_between(est.rotation(), w.R), 1e-12);
}

TEST(StateEstimator, ForceResidualSeesAnUnknownLoad) {
  const EstimatorSettings s = settings();
  StateEstimator est(s);
  World w;
  w.place(s);
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  const Vector3d commanded[2] = {Vector3d(0, 30, 5), Vector3d(0, -30, 5)};
  Vector3d measured[2] = {commanded[0], commanded[1]};
  for (int k = 1; k <= 10; ++k) {
    ASSERT_TRUE(est.update(0.01 * k, VisionSample{}, w.hand_p, w.pivot(), measured, commanded));
  }
  EXPECT_NEAR(est.force_residual_n(), 0.0, 1e-12);
  measured[0].z() += 5.0;  // a 1 kg bottle: the hands carry ~10 N more than planned
  measured[1].z() += 5.0;
  for (int k = 11; k <= 60; ++k) {
    ASSERT_TRUE(est.update(0.01 * k, VisionSample{}, w.hand_p, w.pivot(), measured, commanded));
  }
  // First-order filter, tau 0.05 s, dt 0.01: after 0.5 s the residual is 10 N within 0.2 %.
  EXPECT_NEAR(est.force_residual_n(), 10.0, 0.02);
  EXPECT_NEAR(est.force_difference_n(), 0.0, 1e-12) << "the load is shared evenly";
}

TEST(StateEstimator, ForceDifferenceSeesAPushTheSumMisses) {
  const EstimatorSettings s = settings();
  StateEstimator est(s);
  World w;
  w.place(s);
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  const Vector3d commanded[2] = {Vector3d(0, 30, 5), Vector3d(0, -30, 5)};
  // Down on the hind edge beside one foot: one hand is pressed down, the other lifted, and the
  // table takes the rest (the sum barely moves).
  Vector3d measured[2] = {commanded[0] + Vector3d(0, 0, 4.5), commanded[1] - Vector3d(0, 0, 5.5)};
  for (int k = 1; k <= 50; ++k) {
    ASSERT_TRUE(est.update(0.01 * k, VisionSample{}, w.hand_p, w.pivot(), measured, commanded));
  }
  EXPECT_NEAR(est.force_residual_n(), -1.0, 0.01);
  EXPECT_NEAR(est.force_difference_n(), 10.0, 0.05);
  // Restarting forgets it.
  ASSERT_TRUE(est.start(0.6, w.vision(0.6), w.hand_p));
  EXPECT_EQ(est.force_difference_n(), 0.0);
}

TEST(StateEstimator, BadInputChangesNothing) {
  const EstimatorSettings s = settings();
  StateEstimator est(s);
  World w;
  w.place(s);
  VisionSample none;
  EXPECT_FALSE(est.start(0.0, none, w.hand_p)) << "no camera sample to start from";
  ASSERT_TRUE(est.start(0.0, w.vision(0.0), w.hand_p));
  Vector3d nan_p[2] = {w.hand_p[0], w.hand_p[1]};
  nan_p[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(est.update(0.01, none, nan_p, w.pivot(), w.zero, w.zero));
  EXPECT_FALSE(est.update(-1.0, none, w.hand_p, w.pivot(), w.zero, w.zero)) << "time went back";
  const Vector3d nan_pivot = Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(est.update(0.01, none, w.hand_p, nan_pivot, w.zero, w.zero));
  EXPECT_TRUE(est.update(0.01, none, w.hand_p, w.pivot(), w.zero, w.zero));
  EstimatorSettings bad = settings();
  bad.vision_max_age_s = 0.0;
  EXPECT_NE(throw_message([&] { StateEstimator e(bad); }).find("vision_max_age_s"),
            std::string::npos);
}

// ---- the controller in sensing mode ------------------------------------------------------------
ControllerSettings sensing_settings() {
  ControllerSettings s;
  s.sensing.source = StateSource::kSensing;
  s.sensing.force_residual_threshold_n = 5.0;
  return s;
}

Sensors sensing_sensors(const ControllerSettings& s, double t) {
  Sensors sensors;
  sensors.t_s = t;
  // The plant's ground truth is garbage on purpose: sensing mode must not read it.
  sensors.box_position = Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  sensors.box_quaternion = Vector4d::Constant(std::numeric_limits<double>::quiet_NaN());
  const double half_y = s.box_size_m.y() / 2.0 + s.ball_radius_m;
  for (int i = 0; i < 2; ++i) {
    const double side = i == 0 ? -1.0 : 1.0;
    sensors.hand_position[i] = Vector3d(s.contact_ahead_m, side * half_y, 0.9);
    sensors.hand_force[i] = Vector3d(0.0, -side * 30.0, 0.0);
    sensors.hand_quaternion[i] = Vector4d(0.0, 0.0, 0.0, 1.0);
  }
  sensors.vision.valid = true;
  sensors.vision.t_s = t;
  sensors.vision.position = Vector3d(0.0, 0.0, 0.9);
  return sensors;
}

// The cameras see the box where the plan has it (the last command's reference): a box that
// follows the plan, so the vision detector (camera against reference) stays quiet.
void seen_on_plan(Sensors& in, const pivot::runtime::Command& command) {
  in.vision.quaternion = xyzw(pivot::model::rotation_from_euler(command.euler_reference));
}

TEST(ControllerSensing, NeedsACameraSampleToStart) {
  const ControllerSettings s = sensing_settings();
  Controller c(s);
  Sensors no_vision = sensing_sensors(s, 0.0);
  no_vision.vision.valid = false;
  EXPECT_NE(throw_message([&] { c.start(no_vision, pivot::graph::WalkTarget{}); })
                .find("vision"),
            std::string::npos);
}

TEST(ControllerSensing, TicksFromTheEstimateAndAllocatesNothing) {
  const ControllerSettings s = sensing_settings();
  Controller c(s);
  c.start(sensing_sensors(s, 0.0), pivot::graph::WalkTarget{});
  EXPECT_LT((c.box_position() - Vector3d(0.0, 0.0, 0.9)).norm(), 1e-12);
  pivot::runtime::Command command;
  ASSERT_EQ(c.tick(sensing_sensors(s, 0.01), command), pivot::runtime::TickStatus::kOk);
  Sensors inputs[20];
  for (int k = 0; k < 20; ++k) inputs[k] = sensing_sensors(s, 0.02 + 0.01 * k);
#ifdef PIVOT_TEST_COUNTS_MALLOC
  const long before = pivot::test::malloc_calls();
#endif
  Eigen::internal::set_is_malloc_allowed(false);
  pivot::runtime::TickStatus status[20];
  for (int k = 0; k < 20; ++k) status[k] = c.tick(inputs[k], command);
  Eigen::internal::set_is_malloc_allowed(true);
#ifdef PIVOT_TEST_COUNTS_MALLOC
  EXPECT_EQ(pivot::test::malloc_calls() - before, 0);
#endif
  for (int k = 0; k < 20; ++k) EXPECT_EQ(status[k], pivot::runtime::TickStatus::kOk);
  EXPECT_TRUE(command.hand[0].position.allFinite());
  EXPECT_TRUE(c.estimator().vision_fresh());
}

TEST(ControllerSensing, AForceResidualAfterTheDelayFlagsADisturbance) {
  ControllerSettings s = sensing_settings();
  s.graph.detection_start_delay_s = 0.3;
  Controller c(s);
  c.start(sensing_sensors(s, 0.0), pivot::graph::WalkTarget{});
  pivot::runtime::Command command;
  // Before the delay a large residual does nothing.
  for (int k = 1; k <= 10; ++k) {
    Sensors in = sensing_sensors(s, 0.01 * k);
    seen_on_plan(in, command);
    in.hand_force[0].z() = in.hand_force[1].z() = 20.0;
    c.tick(in, command);
  }
  EXPECT_FALSE(c.walker().disturbed());
  // The residual decays while the hands carry what was commanded, then a load appears.
  for (int k = 11; k <= 60; ++k) {
    Sensors in = sensing_sensors(s, 0.01 * k);
    seen_on_plan(in, command);
    for (int i = 0; i < 2; ++i) in.hand_force[i].z() = command.hand[i].force.z();
    c.tick(in, command);
  }
  EXPECT_FALSE(c.walker().disturbed()) << "residual " << c.estimator().force_residual_n();
  for (int k = 61; k <= 80; ++k) {
    Sensors in = sensing_sensors(s, 0.01 * k);
    seen_on_plan(in, command);
    for (int i = 0; i < 2; ++i) in.hand_force[i].z() = command.hand[i].force.z() + 6.0;
    c.tick(in, command);
  }
  EXPECT_TRUE(c.walker().disturbed());
  EXPECT_EQ(c.walker().disturbance_cause(), pivot::graph::Cause::kForce);
}

// Blended camera samples (vision_blend_s = 10 s): before any detection a sample 1° off the
// estimate barely moves it; after a force detection, within the edge it came in, the same
// sample is taken whole (the balls may have slid: the grip is not believed over the cameras).
TEST(ControllerSensing, AfterADetectionTheCamerasAreBelievedWhole) {
  ControllerSettings s = sensing_settings();
  s.graph.detection_start_delay_s = 0.3;
  s.sensing.vision_blend_s = 10.0;
  Controller c(s);
  c.start(sensing_sensors(s, 0.0), pivot::graph::WalkTarget{});
  pivot::runtime::Command command;
  const Matrix3d off = rot(Vector3d::UnitX(), 1.0 * kDeg);
  Matrix3d seen_last = Matrix3d::Identity();
  // The cameras see the box where the plan has it, turned by `turn`.
  auto tick = [&](double t, const Matrix3d& turn, double extra_n) {
    Sensors in = sensing_sensors(s, t);
    seen_last = turn * pivot::model::rotation_from_euler(command.euler_reference);
    in.vision.quaternion = xyzw(seen_last);
    for (int i = 0; i < 2; ++i) in.hand_force[i].z() = command.hand[i].force.z() + extra_n;
    c.tick(in, command);
  };
  for (int k = 1; k <= 40; ++k) tick(0.01 * k, Matrix3d::Identity(), 0.0);
  const Matrix3d before = c.estimator().rotation();
  tick(0.41, off, 0.0);
  ASSERT_FALSE(c.walker().disturbed()) << static_cast<int>(c.walker().disturbance_cause());
  EXPECT_LT(angle_between(c.estimator().rotation(), before), 0.01 * kDeg);
  for (int k = 42; k <= 60; ++k) tick(0.01 * k, Matrix3d::Identity(), 6.0);
  ASSERT_TRUE(c.walker().disturbed());
  EXPECT_EQ(c.walker().disturbance_cause(), pivot::graph::Cause::kForce);
  tick(0.61, off, 6.0);
  EXPECT_LT(angle_between(c.estimator().rotation(), seen_last), 1e-6);
}

// The paper's Euler jump, against the plan: a camera sample 3° away from where the plan has the
// box flags a vision disturbance; samples on the plan (while the plan itself turns the box by
// more than the threshold) do not.
TEST(ControllerSensing, ACameraSampleOffThePlanFlagsVision) {
  ControllerSettings s = sensing_settings();
  s.graph.detection_start_delay_s = 0.0;
  Controller c(s);
  c.start(sensing_sensors(s, 0.0), pivot::graph::WalkTarget{});
  pivot::runtime::Command command;
  const auto tick = [&](int k, double off_rad) {
    Sensors in = sensing_sensors(s, 0.01 * k);
    seen_on_plan(in, command);
    const Matrix3d seen = rot(Vector3d::UnitY(), off_rad) *
                          pivot::model::rotation_from_euler(command.euler_reference);
    in.vision.quaternion = xyzw(seen);
    for (int i = 0; i < 2; ++i) in.hand_force[i].z() = command.hand[i].force.z();
    c.tick(in, command);
  };
  Vector3d first = Vector3d::Zero();
  for (int k = 1; k <= 60; ++k) {
    tick(k, 0.0);
    if (k == 1) first = command.euler_reference;
  }
  ASSERT_GT((command.euler_reference - first).norm(), 2.5 * kDeg) << "the plan turns the box";
  EXPECT_FALSE(c.walker().disturbed()) << "vision error " << c.vision_error_rad();
  EXPECT_LT(c.vision_error_rad(), 0.5 * kDeg);
  tick(61, 3.0 * kDeg);
  EXPECT_NEAR(c.vision_error_rad(), 3.0 * kDeg, 0.3 * kDeg);
  EXPECT_TRUE(c.walker().disturbed());
  EXPECT_EQ(c.walker().disturbance_cause(), pivot::graph::Cause::kVision);
}

// A push down on the hind edge loads one hand and unloads the other: the sum stays under its
// threshold, the difference does not. Every policy stops (a hold: the controller's response, not
// the gait switch's) and goes on once the hands carry what was commanded again; with the hold
// off the walk goes on.
TEST(ControllerSensing, AForceDifferenceFlagsAndHoldsUntilQuiet) {
  for (const auto policy : {pivot::graph::Policy::kGraph, pivot::graph::Policy::kDsOnly,
                            pivot::graph::Policy::kQsOnly}) {
    for (const bool hold : {true, false}) {
      ControllerSettings s = sensing_settings();
      s.graph.policy = policy;
      s.graph.hold_on_disturbance = hold;
      s.graph.detection_start_delay_s = 0.0;
      s.sensing.load_adapt_s = 0.0;  // the residual ends with the push alone
      Controller c(s);
      c.start(sensing_sensors(s, 0.0), pivot::graph::WalkTarget{});
      pivot::runtime::Command command;
      const auto tick = [&](int k, double push) {
        Sensors in = sensing_sensors(s, 0.01 * k);
        seen_on_plan(in, command);
        in.hand_force[0].z() = command.hand[0].force.z() + 0.45 * push;
        in.hand_force[1].z() = command.hand[1].force.z() - 0.55 * push;
        c.tick(in, command);
      };
      for (int k = 1; k <= 30; ++k) tick(k, 0.0);
      ASSERT_FALSE(c.walker().disturbed());
      for (int k = 31; k <= 50; ++k) tick(k, 8.0);  // difference 8 N, sum -0.8 N
      EXPECT_TRUE(c.walker().disturbed());
      EXPECT_EQ(c.walker().disturbance_cause(), pivot::graph::Cause::kForce);
      EXPECT_LT(std::abs(c.estimator().force_residual_n()),
                s.sensing.force_residual_threshold_n);
      EXPECT_EQ(c.walker().holding(), hold);
      const Vector3d held = command.euler_reference;
      const Vector3d held_position = command.position_reference;
      for (int k = 51; k <= 60; ++k) tick(k, 8.0);  // still pushed: still held
      EXPECT_EQ(c.walker().holding(), hold);
      if (hold) {
        EXPECT_LT((command.euler_reference - held).norm(), 1e-12);
        EXPECT_LT((command.position_reference - held_position).norm(), 1e-12);
      } else {
        EXPECT_GT((command.euler_reference - held).norm(), 1e-6) << "without the hold it walks on";
      }
      for (int k = 61; k <= 120; ++k) tick(k, 0.0);  // the push ends; the residuals decay
      EXPECT_FALSE(c.walker().holding());
      EXPECT_EQ(c.walker().holds(), hold ? 1 : 0);
      if (hold) {
        EXPECT_GT(c.walker().held_s(), s.graph.hold_min_s - 1e-9);
      }
    }
  }
}

}  // namespace

// A push that turns the box in the grip slides a ball along its face (exp3: 9.8 mm). The box's
// position then follows from the edge's pivot, which stands on the table, and its orientation
// from the cameras: the controller re-estimates where each ball touches, and the estimate of the
// box's position comes out right. Off (contact_track_s = 0) the nominal points stay, and the
// position estimate is off by half the slide.
TEST(ControllerSensing, AContactPointFollowsABallThatSlidAlongItsFace) {
  // The camera samples reset the orientation (vision_blend_s = 0). Blended (the default), the
  // tracking follows the blended estimate, which a slide no detector sees turns with the grip
  // (docs/sensing.md, "Where the balls touch").
  for (const double tau : {0.05, 0.0}) {  // 0.05 s: converged within the first edge (the lift)
    ControllerSettings s = sensing_settings();
    s.sensing.contact_track_s = tau;
    s.sensing.vision_blend_s = 0.0;
    Controller c(s);
    c.start(sensing_sensors(s, 0.0), pivot::graph::WalkTarget{});
    const pivot::model::RigidBody body = pivot::model::RigidBody::make_solid_box(
        s.box_size_m.x(), s.box_size_m.y(), s.box_size_m.z(), s.box_mass_kg);
    const Vector3d pivot_body = body.shape().vertices()[c.walker().pivot_vertex()];
    const Vector3d pivot_world = c.box_position() + pivot_body;  // flat, yaw 0 at the start
    const Vector3d nominal[2] = {c.contact(0).point_body, c.contact(1).point_body};
    const Vector3d slide(0.0, 0.0, 0.008);  // hand 1's ball, 8 mm up its face
    pivot::runtime::Command command;
    Vector3d box = c.box_position();
    for (int k = 1; k <= 35; ++k) {
      ASSERT_EQ(c.walker().current_edge(), 0) << "still lifting the box onto its pivot";
      Sensors in = sensing_sensors(s, 0.01 * k);
      // The box where the plan has it, about the pivot; the balls where they touch it.
      const Matrix3d R = pivot::model::rotation_from_euler(command.euler_reference);
      if (k > 1) box = pivot_world - R * pivot_body;
      in.vision.quaternion = xyzw(R);
      for (int i = 0; i < 2; ++i) {
        const Vector3d& n = c.contact(i).inward_normal_body;
        // The ball slides once the edge is under way (its pivot latched from a true estimate).
        const Vector3d touch = nominal[i] + (i == 1 && k > 5 ? slide : Vector3d::Zero());
        in.hand_position[i] = box + R * touch - s.ball_radius_m * (R * n);
        in.hand_force[i].z() = command.hand[i].force.z();
      }
      ASSERT_EQ(c.tick(in, command), pivot::runtime::TickStatus::kOk);
    }
    const double moved0 = (c.contact(0).point_body - nominal[0]).norm();
    const double off1 = (c.contact(1).point_body - (nominal[1] + slide)).norm();
    const double position_error = (c.box_position() - box).norm();
    if (tau > 0.0) {
      EXPECT_LT(moved0, 2e-4) << "hand 0's ball did not move on its face";
      EXPECT_LT(off1, 2e-4) << "hand 1's contact point follows the slide (e^-6 of 8 mm left)";
      EXPECT_LT(position_error, 2e-4);
      EXPECT_LT(std::abs((c.contact(1).point_body - nominal[1]).dot(c.contact(1).inward_normal_body)),
                1e-12)
          << "the face stays where it is";
    } else {
      EXPECT_EQ(moved0, 0.0);
      EXPECT_EQ((c.contact(1).point_body - nominal[1]).norm(), 0.0);
      EXPECT_GT(position_error, 0.003) << "the nominal points put the box half the slide off";
    }
  }
}

// A load under the force threshold (a light bottle: the hands carry 3 N of it) is never felt,
// so the fast learning never starts; the slow one (load_track_s) learns it all the same:
// each hand's share approaches its 1.5 N as 1 − e^(−t/τ). Off (0), nothing is learnt.
TEST(ControllerSensing, ALoadUnderTheThresholdIsLearntSlowly) {
  for (const double tau : {3.0, 0.0}) {
    ControllerSettings s = sensing_settings();
    s.sensing.load_track_s = tau;
    s.graph.detection_start_delay_s = 0.0;
    Controller c(s);
    c.start(sensing_sensors(s, 0.0), pivot::graph::WalkTarget{});
    pivot::runtime::Command command;
    const double share = 1.5;  // N per hand, 3 N in sum: under the 5 N threshold
    for (int k = 1; k <= 300; ++k) {
      Sensors in = sensing_sensors(s, 0.01 * k);
      seen_on_plan(in, command);
      // What the MPC asked of each hand (the command less what was learnt) plus the load.
      for (int i = 0; i < 2; ++i) {
        in.hand_force[i].z() = command.hand[i].force.z() - c.learnt_load_n(i) + share;
      }
      c.tick(in, command);
    }
    EXPECT_FALSE(c.walker().disturbed()) << "a 3 N load is under the threshold";
    for (int i = 0; i < 2; ++i) {
      if (tau > 0.0) {
        EXPECT_NEAR(c.learnt_load_n(i), share * (1.0 - std::exp(-3.0 / tau)), 0.05 * share);
      } else {
        EXPECT_EQ(c.learnt_load_n(i), 0.0);
      }
    }
    // The load grows to 6 N: over the threshold, though the residual left after the slow
    // learning (about 4 N) is not. What was learnt slowly does not hide it from the detector.
    for (int k = 301; k <= 330; ++k) {
      Sensors in = sensing_sensors(s, 0.01 * k);
      seen_on_plan(in, command);
      for (int i = 0; i < 2; ++i) {
        in.hand_force[i].z() = command.hand[i].force.z() - c.learnt_load_n(i) + 2.0 * share;
      }
      c.tick(in, command);
    }
    EXPECT_TRUE(c.walker().disturbed());
    EXPECT_EQ(c.walker().disturbance_cause(), pivot::graph::Cause::kForce);
  }
}
