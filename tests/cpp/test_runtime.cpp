// pivot::runtime::Controller: settings validation messages, start() on a box that is not flat,
// ticks before start and with NaN sensors, the commands at the start pose (hand targets at the
// contact points, the grip squeeze added in common mode to the MPC's forces, the balls turning
// with the box), the walk leaving REST, the impedance's direction of yield, an allocation-free
// tick and bit-identical commands from identical sensor sequences. The arm layer is in
// test_arms.cpp, the controller walking the plant model in test_closed_loop.cpp.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "pivot/graph/gait_graph.hpp"
#include "pivot/graph/walker.hpp"
#include "pivot/model/rotation.hpp"
#include "pivot/runtime/controller.hpp"

#include "controller_helpers.hpp"
#include "malloc_counter.hpp"
#include "test_helpers.hpp"

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::Vector4d;
using pivot::graph::NodeKind;
using pivot::graph::WalkTarget;
using pivot::runtime::Command;
using pivot::runtime::Controller;
using pivot::runtime::ControllerSettings;
using pivot::runtime::Sensors;
using pivot::runtime::TickStatus;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using pivot::test::kBoxStart;
using pivot::test::resting_sensors;
using pivot::test::same_bits;
using pivot::test::same_command;
using pivot::test::same_hand_commands;
using pivot::test::throw_message;

// ---- settings validation ---------------------------------------------------------------------
TEST(ControllerSettings, DefaultsAreValid) {
  EXPECT_NO_THROW(ControllerSettings{}.validate());
  EXPECT_NO_THROW(Controller{ControllerSettings{}});
}

TEST(ControllerSettings, ErrorsNameTheField) {
  struct Case {
    const char* field;
    std::function<void(ControllerSettings&)> spoil;
  };
  const Case cases[] = {
      {"box_size_m", [](ControllerSettings& s) { s.box_size_m.y() = -0.4; }},
      {"box_size_m", [](ControllerSettings& s) { s.box_size_m.x() = kNaN; }},
      {"box_size_m", [](ControllerSettings& s) { s.box_size_m.z() = 0.0; }},
      {"contact_ahead_m", [](ControllerSettings& s) { s.contact_ahead_m = 0.35; }},  // > 0.3
      {"contact_ahead_m", [](ControllerSettings& s) { s.contact_ahead_m = -0.3; }},  // on edge
      {"contact_ahead_m", [](ControllerSettings& s) { s.contact_ahead_m = kNaN; }},
      {"contact_height_m", [](ControllerSettings& s) { s.contact_height_m = 0.11; }},
      {"min_squeeze_n", [](ControllerSettings& s) { s.min_squeeze_n = s.mpc.f_max + 1.0; }},
      {"min_squeeze_n", [](ControllerSettings& s) { s.min_squeeze_n = -1.0; }},
      {"ball_radius_m", [](ControllerSettings& s) { s.ball_radius_m = 0.0; }},
      {"box_mass_kg", [](ControllerSettings& s) { s.box_mass_kg = -1.0; }},
      {"period_s", [](ControllerSettings& s) { s.period_s = 0.0; }},
      {"graph.box_size_m", [](ControllerSettings& s) { s.graph.box_size_m.x() = 0.5; }},
      {"graph.box_size_m", [](ControllerSettings& s) { s.box_size_m = {0.5, 0.4, 0.2}; }},
      {"ImpedanceGains.damping", [](ControllerSettings& s) { s.impedance.damping.x() = 0.0; }},
  };
  for (const Case& c : cases) {
    ControllerSettings s;
    c.spoil(s);
    const std::string msg = throw_message([&] { s.validate(); });
    EXPECT_NE(msg.find(c.field), std::string::npos) << c.field << ": " << msg;
    const std::string ctor = throw_message([&] { Controller controller(s); });
    EXPECT_NE(ctor.find(c.field), std::string::npos) << c.field << ": " << ctor;
  }
  // The offending value and the bound are in the message.
  ControllerSettings s;
  s.min_squeeze_n = 45.0;
  const std::string msg = throw_message([&] { s.validate(); });
  EXPECT_NE(msg.find("45"), std::string::npos) << msg;
  EXPECT_NE(msg.find("40"), std::string::npos) << msg;
  // min_squeeze == f_max is allowed (the bound is inclusive).
  s.min_squeeze_n = s.mpc.f_max;
  EXPECT_NO_THROW(s.validate());
}

// ---- start / not started / bad sensors ---------------------------------------------------------
TEST(ControllerStart, ThrowsWhenTheBoxIsNotFlat) {
  const ControllerSettings s;
  Controller controller(s);
  Sensors tilted = resting_sensors(s, 0.0);
  tilted.box_quaternion = pivot::model::quaternion_from_euler(Vector3d(0.0, 0.1, 0.0));
  EXPECT_NE(throw_message([&] { controller.start(tilted, WalkTarget{}); }).find("flat"),
            std::string::npos);
  tilted.box_quaternion = pivot::model::quaternion_from_euler(Vector3d(-0.08, 0.0, 1.0));
  EXPECT_NE(throw_message([&] { controller.start(tilted, WalkTarget{}); }).find("flat"),
            std::string::npos);
  Sensors nan = resting_sensors(s, 0.0);
  nan.hand_force[1].z() = kNaN;
  EXPECT_THROW(controller.start(nan, WalkTarget{}), std::invalid_argument);
  EXPECT_FALSE(controller.walker().started());
  // Flat with any yaw is fine.
  EXPECT_NO_THROW(controller.start(resting_sensors(s, 0.0, 2.5), WalkTarget{}));
  EXPECT_TRUE(controller.walker().started());
}

TEST(ControllerTick, BeforeStartIsNotStarted) {
  const ControllerSettings s;
  Controller controller(s);
  Command command;
  EXPECT_EQ(controller.tick(resting_sensors(s, 0.0), command), TickStatus::kNotStarted);
  EXPECT_EQ(command.status, TickStatus::kNotStarted);
  EXPECT_STREQ(pivot::runtime::to_string(TickStatus::kNotStarted), "not_started");
}

TEST(ControllerTick, NanSensorsHoldThePreviousCommand) {
  const ControllerSettings s;
  Controller controller(s);
  controller.start(resting_sensors(s, 0.0), WalkTarget{});
  Command good;
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(controller.tick(resting_sensors(s, 0.01 * k), good), TickStatus::kOk);
  }
  ASSERT_TRUE(good.hand[0].position.allFinite());
  const std::vector<std::function<void(Sensors&)>> faults = {
      [](Sensors& x) { x.box_position.x() = kNaN; },
      [](Sensors& x) { x.box_quaternion.w() = kNaN; },
      [](Sensors& x) { x.box_quaternion.setZero(); },
      [](Sensors& x) { x.box_angular_velocity.z() = std::numeric_limits<double>::infinity(); },
      [](Sensors& x) { x.hand_force[0].y() = kNaN; },
      [](Sensors& x) { x.hand_position[1].x() = kNaN; },
      [](Sensors& x) { x.t_s = kNaN; },
  };
  for (std::size_t f = 0; f < faults.size(); ++f) {
    Sensors bad = resting_sensors(s, 0.05 + 0.01 * static_cast<double>(f));
    faults[f](bad);
    Command out;
    EXPECT_EQ(controller.tick(bad, out), TickStatus::kBadSensors) << "fault " << f;
    EXPECT_EQ(out.status, TickStatus::kBadSensors);
    // Within blind_coast_s of the last good tick (0.04 s) the last good command goes on; after
    // it (and with a NaN time), a hold: the same command with its velocities zeroed.
    Command held = good;
    for (auto& h : held.hand) h.velocity.setZero();
    const bool coasting = std::isfinite(bad.t_s) && bad.t_s - 0.04 <= s.blind_coast_s + 1e-9;
    EXPECT_TRUE(same_hand_commands(out, coasting ? good : held)) << "fault " << f;
    EXPECT_TRUE(same_bits(out.euler_reference, good.euler_reference));
    EXPECT_EQ(out.node, good.node);
  }
  // And the controller carries on afterwards.
  Command next;
  EXPECT_EQ(controller.tick(resting_sensors(s, 0.12), next), TickStatus::kOk);
}

// ---- the start pose --------------------------------------------------------------------------
// Checks on one command against the MPC that produced it.
void expect_command_consistent_with_mpc(const Controller& controller, const Sensors& sensors,
                                        const Command& c, int k) {
  const ControllerSettings& s = controller.settings();
  const Vector3d u[2] = {controller.mpc().hand1_force(), controller.mpc().hand2_force()};
  const Matrix3d R = pivot::model::rotation_from_quaternion(sensors.box_quaternion);
  double fn[2], un[2];
  for (int i = 0; i < 2; ++i) {
    const auto& h = c.hand[i];
    EXPECT_TRUE(h.position.allFinite() && h.velocity.allFinite() && h.force.allFinite() &&
                h.normal.allFinite() && h.quaternion.allFinite())
        << "tick " << k;
    // The inward normal of hand i's face, in the world.
    const Vector3d n_expected = R * Vector3d(0.0, i == 0 ? 1.0 : -1.0, 0.0);
    EXPECT_LT((h.normal - n_expected).norm(), 1e-12) << "tick " << k << " hand " << i;
    EXPECT_LT((h.quaternion - sensors.box_quaternion.normalized()).norm(), 1e-12);
    fn[i] = h.normal.dot(h.force);
    un[i] = h.normal.dot(u[i]);
    EXPECT_GE(fn[i], s.min_squeeze_n - 1e-9) << "tick " << k << " hand " << i;
  }
  // Common-mode squeeze: the difference of the normal forces is the MPC's …
  EXPECT_NEAR(fn[0] - fn[1], un[0] - un[1], 1e-9) << "tick " << k;
  // … the smaller normal force is raised exactly to the grip (if it was below) …
  EXPECT_NEAR(std::min(fn[0], fn[1]), std::max(s.min_squeeze_n, std::min(un[0], un[1])), 1e-9)
      << "tick " << k;
  // … and only the normal components change.
  for (int i = 0; i < 2; ++i) {
    const Vector3d added = c.hand[i].force - u[i];
    EXPECT_LT((added - added.dot(c.hand[i].normal) * c.hand[i].normal).norm(), 1e-9)
        << "tick " << k << " hand " << i;
  }
}

TEST(ControllerTick, RestingBoxGivesGripAndLiftCommands) {
  const ControllerSettings s;
  Controller controller(s);
  controller.start(resting_sensors(s, 0.0), WalkTarget{});
  const int rest = controller.walker().graph().node_index(NodeKind::kRest);
  ASSERT_EQ(controller.walker().current_node(), rest);
  const double lift_s = s.graph.lift_s;  // REST → SS_RIGHT
  const int ticks = static_cast<int>(std::lround((lift_s + 0.15) / s.period_s));

  double max_reference_tilt = 0.0;
  int left_rest_at = -1;
  for (int k = 0; k <= ticks; ++k) {
    const double t = k * s.period_s;
    const Sensors sensors = resting_sensors(s, t);
    Command c;
    const TickStatus st = controller.tick(sensors, c);
    ASSERT_EQ(st, TickStatus::kOk) << "tick " << k << ": " << pivot::runtime::to_string(st);
    EXPECT_EQ(c.status, st);
    EXPECT_EQ(c.qp_status, pivot::qp::Status::kSolved);
    expect_command_consistent_with_mpc(controller, sensors, c, k);

    if (k == 0) {
      // Ball centres at the contact points, a ball radius off the faces.
      const double y = s.box_size_m.y() / 2.0 + s.ball_radius_m;
      const Vector3d expected[2] = {kBoxStart + Vector3d(s.contact_ahead_m, -y, 0.0),
                                    kBoxStart + Vector3d(s.contact_ahead_m, y, 0.0)};
      for (int i = 0; i < 2; ++i) {
        EXPECT_LT((c.hand[i].position - expected[i]).norm(), 3e-3)
            << "hand " << i << " at " << c.hand[i].position.transpose();
      }
      EXPECT_LT(c.euler_reference.norm(), 1e-9);
      EXPECT_LT((c.position_reference - kBoxStart).norm(), 1e-9);
    }
    max_reference_tilt = std::max(max_reference_tilt, c.euler_reference.head<2>().norm());
    if (left_rest_at < 0 && c.node != rest) left_rest_at = k;
    if (t < lift_s - 1e-9) {
      EXPECT_EQ(c.node, rest) << "tick " << k;
      EXPECT_EQ(c.steps_started, 0) << "tick " << k;
    }
  }
  // The lift moved the reference away from flat (SS: pitch 4°, roll 6° at the end of the edge).
  EXPECT_GT(max_reference_tilt, 0.05);
  // The graph left REST once the lift ended, and the first step began.
  ASSERT_GE(left_rest_at, 0);
  EXPECT_NEAR(left_rest_at * s.period_s, lift_s, s.period_s + 1e-9);
  EXPECT_EQ(controller.walker().current_node(),
            controller.walker().graph().node_index(NodeKind::kSsRight));
  EXPECT_EQ(controller.walker().steps_started(), 1);
}

TEST(ControllerTick, HandTargetsTurnWithTheBoxYaw) {
  const ControllerSettings s;
  const double yaw = 0.7;
  Controller controller(s);
  const Sensors sensors = resting_sensors(s, 3.0, yaw);
  controller.start(sensors, WalkTarget{});
  Command c;
  ASSERT_EQ(controller.tick(sensors, c), TickStatus::kOk);
  expect_command_consistent_with_mpc(controller, sensors, c, 0);
  EXPECT_NEAR(c.euler_reference.z(), yaw, 1e-9);
  for (int i = 0; i < 2; ++i) {
    EXPECT_LT((c.hand[i].position - sensors.hand_position[i]).norm(), 3e-3)
        << "hand " << i << " at " << c.hand[i].position.transpose() << ", contact at "
        << sensors.hand_position[i].transpose();
  }
}

// ---- along the normals ---------------------------------------------------------------------
// The normal part of each position target is the ball's own place plus the error both balls
// share beyond normal_hold_band_m: a box carried sideways by more than the band is pulled back
// to the band, one carried less is left to the force control, and a box wider than believed is
// not squeezed (the plant's normal spring acts on target − ball; docs/plant.md).
TEST(ControllerTick, NormalTargetsResistTheBoxCarriedSidewaysButNeverSqueeze) {
  const ControllerSettings s;
  const double band = s.normal_hold_band_m;
  ASSERT_GT(band, 0.0);
  struct Case {
    const char* name;
    double shift;  // m, both balls and the box along +y (carried) or each ball outwards
    bool carried;
    double expected_pull;  // m along +y, of the target from the ball's place
  };
  const Case cases[] = {{"carried 4 mm", 0.004, true, -(0.004 - band)},
                        {"carried within the band", 0.5 * band, true, 0.0},
                        {"spread 4 mm each", 0.004, false, 0.0}};
  for (const Case& k : cases) {
    Controller controller(s);
    controller.start(resting_sensors(s, 0.0), WalkTarget{});
    Command c;
    ASSERT_EQ(controller.tick(resting_sensors(s, 0.0), c), TickStatus::kOk);  // latches
    Sensors moved = resting_sensors(s, 0.01);
    for (int i = 0; i < 2; ++i) {
      const double out = i == 0 ? -1.0 : 1.0;  // hand 0 on the -y face
      moved.hand_position[i].y() += k.carried ? k.shift : out * k.shift;
    }
    if (k.carried) moved.box_position.y() += k.shift;
    ASSERT_EQ(controller.tick(moved, c), TickStatus::kOk);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(std::abs(c.hand[i].normal.y()), 1.0, 1e-9);
      EXPECT_NEAR(c.hand[i].position.y() - moved.hand_position[i].y(), k.expected_pull, 1e-5)
          << k.name << ", hand " << i;
    }
  }
}

// ---- impedance direction ----------------------------------------------------------------------
// Sensors::hand_force and HandCommand::force are both "the force the hand applies on the box".
// If a hand measures more force along the face than commanded, a compliant hand yields: it moves
// against the excess (the box pushes back on the hand with the opposite of hand_force). Moving
// along the excess would push harder still, a positive feedback against any contact stiffer
// than K.
TEST(ControllerImpedance, HandYieldsAgainstExcessTangentialForce) {
  const ControllerSettings s;
  Controller nominal(s), pushed(s);
  nominal.start(resting_sensors(s, 0.0), WalkTarget{});
  pushed.start(resting_sensors(s, 0.0), WalkTarget{});
  const Vector3d excess(0.0, 0.0, 3.0);  // along the −y face (tangent), below the jump test
  Command a, b;
  for (int k = 0; k < 20; ++k) {
    Sensors sa = resting_sensors(s, 0.01 * k);
    Sensors sb = sa;
    sb.hand_force[0] += excess;
    ASSERT_EQ(nominal.tick(sa, a), TickStatus::kOk);
    ASSERT_EQ(pushed.tick(sb, b), TickStatus::kOk);
  }
  const Vector3d shift = b.hand[0].position - a.hand[0].position;
  EXPECT_GT(shift.norm(), 1e-4) << "the excess force moved nothing";
  EXPECT_LT(shift.dot(excess), 0.0) << "hand 0 moved along the excess force: "
                                    << shift.transpose();
}

// ---- allocation-free tick ----------------------------------------------------------------------
TEST(ControllerRealtime, TickAllocatesNothing) {
  const ControllerSettings s;
  Controller controller(s);
  controller.start(resting_sensors(s, 0.0), WalkTarget{});
  Command c;
  ASSERT_EQ(controller.tick(resting_sensors(s, 0.0), c), TickStatus::kOk);  // warm up
  std::vector<Sensors> inputs;
  for (int k = 1; k <= 50; ++k) inputs.push_back(resting_sensors(s, 0.01 * k));
  inputs[20].box_position.x() = kNaN;  // the bad-sensor path too
  TickStatus statuses[50];
#ifdef PIVOT_TEST_COUNTS_MALLOC
  const long before = pivot::test::malloc_calls();
#endif
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 50; ++k) statuses[k] = controller.tick(inputs[k], c);
  Eigen::internal::set_is_malloc_allowed(true);
#ifdef PIVOT_TEST_COUNTS_MALLOC
  EXPECT_EQ(pivot::test::malloc_calls() - before, 0);
#endif
  for (int k = 0; k < 50; ++k) {
    EXPECT_EQ(statuses[k], k == 20 ? TickStatus::kBadSensors : TickStatus::kOk) << "tick " << k;
  }
}

// ---- the QP fallback ---------------------------------------------------------------------------
// A QP that does not solve: the last solved forces are kept, the failure is counted, and its
// onset raises one walker detection with cause "solver" (the switching controller re-plans).
TEST(ControllerFaults, FailedQpKeepsTheLastForcesAndFlagsTheWalker) {
  const ControllerSettings s;
  Controller controller(s);
  controller.start(resting_sensors(s, 0.0), WalkTarget{});
  Command good;
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(controller.tick(resting_sensors(s, 0.01 * k), good), TickStatus::kOk);
  }
  const Vector3d u0 = controller.mpc().hand1_force(), u1 = controller.mpc().hand2_force();
  ASSERT_EQ(controller.walker().num_disturbances(), 0);
  controller.inject_qp_fault(pivot::qp::Status::kInfeasible, 0.145);
  std::vector<Sensors> inputs;
  for (int k = 10; k < 15; ++k) inputs.push_back(resting_sensors(s, 0.01 * k));
  Command c[5];
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 5; ++k) controller.tick(inputs[k], c[k]);
  Eigen::internal::set_is_malloc_allowed(true);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(c[k].status, TickStatus::kQpNotSolved) << "tick " << k;
    EXPECT_EQ(c[k].qp_status, pivot::qp::Status::kInfeasible);
    // The MPC's forces of the last solved tick, plus the grip squeeze along each normal.
    for (int i = 0; i < 2; ++i) {
      const Vector3d u = i == 0 ? u0 : u1;
      const Vector3d added = c[k].hand[i].force - u;
      EXPECT_LT((added - added.dot(c[k].hand[i].normal) * c[k].hand[i].normal).norm(), 1e-9);
    }
  }
  EXPECT_EQ(controller.faults().qp_failures, 5);
  EXPECT_EQ(controller.faults().qp_failure_onsets, 1);
  EXPECT_EQ(controller.faults().last_qp_failure, pivot::qp::Status::kInfeasible);
  ASSERT_EQ(controller.walker().num_disturbances(), 1);
  EXPECT_EQ(controller.walker().disturbance(0).cause, pivot::graph::Cause::kSolver);
  EXPECT_NEAR(controller.walker().disturbance(0).t, 0.10, 1e-12);
  EXPECT_STREQ(pivot::graph::to_string(pivot::graph::Cause::kSolver), "solver");
  // The injection ends at its time: the QP solves again and nothing more is flagged.
  Command after;
  EXPECT_EQ(controller.tick(resting_sensors(s, 0.15), after), TickStatus::kOk);
  EXPECT_EQ(controller.walker().num_disturbances(), 1);
  // A second run of failures is a second onset.
  controller.inject_qp_fault(pivot::qp::Status::kMaxIterations, 1.0);
  controller.tick(resting_sensors(s, 0.16), after);
  EXPECT_EQ(after.status, TickStatus::kQpNotSolved);
  EXPECT_EQ(controller.faults().qp_failure_onsets, 2);
  controller.inject_qp_fault(pivot::qp::Status::kSolved, 0.0);
  EXPECT_EQ(controller.tick(resting_sensors(s, 0.17), after), TickStatus::kOk);
}

// The iteration cap is the solver's own: at one iteration it stops with kMaxIterations on a
// tick that needs more active-set changes; restored, the controller solves again.
TEST(ControllerFaults, QpIterationCapIsRealAndRestorable) {
  const ControllerSettings s;
  Controller controller(s);
  EXPECT_FALSE(controller.set_qp_max_iterations(0));
  const int cap = controller.mpc().qp_solver().settings().max_iterations;
  controller.start(resting_sensors(s, 0.0), WalkTarget{});
  Command c;
  int most = 0;
  for (int k = 0; k < 30; ++k) {
    controller.tick(resting_sensors(s, 0.01 * k), c);
    most = std::max(most, c.qp_iterations);
  }
  ASSERT_GT(most, 1) << "the test needs ticks that take more than one iteration";
  // The same ticks on a fresh (cold) controller capped at one iteration.
  Controller capped_controller(s);
  ASSERT_TRUE(capped_controller.set_qp_max_iterations(1));
  capped_controller.start(resting_sensors(s, 0.0), WalkTarget{});
  int capped = 0;
  for (int k = 0; k < 30; ++k) {
    capped_controller.tick(resting_sensors(s, 0.01 * k), c);
    capped += c.qp_status == pivot::qp::Status::kMaxIterations;
  }
  EXPECT_GT(capped, 0);
  EXPECT_EQ(capped_controller.faults().qp_failures, capped);
  ASSERT_TRUE(capped_controller.set_qp_max_iterations(cap));
  capped_controller.start(resting_sensors(s, 0.0), WalkTarget{});
  for (int k = 0; k < 30; ++k) {
    EXPECT_EQ(capped_controller.tick(resting_sensors(s, 0.01 * k), c), TickStatus::kOk) << k;
  }
  EXPECT_EQ(capped_controller.faults().qp_failures, 0);
}

// After a blind stretch the plan waits for the time the hands held: the reference on return is
// the one the next tick would have had without the stretch.
TEST(ControllerFaults, ThePlanWaitsForABlindStretch) {
  const ControllerSettings s;
  Controller blind(s), clean(s);
  blind.start(resting_sensors(s, 0.0), WalkTarget{});
  clean.start(resting_sensors(s, 0.0), WalkTarget{});
  Command a, b;
  for (int k = 0; k <= 60; ++k) {
    blind.tick(resting_sensors(s, 0.01 * k), a);
    clean.tick(resting_sensors(s, 0.01 * k), b);
  }
  for (int k = 61; k <= 90; ++k) {
    Sensors bad = resting_sensors(s, 0.01 * k);
    bad.hand_position[0].x() = kNaN;
    ASSERT_EQ(blind.tick(bad, a), TickStatus::kBadSensors);
  }
  // Blind from 0.61 to 0.90: the first blind_coast_s coast on, the rest (0.27 s) is held.
  ASSERT_EQ(blind.tick(resting_sensors(s, 0.91), a), TickStatus::kOk);
  const double held = 0.30 - s.blind_coast_s;
  clean.tick(resting_sensors(s, 0.91 - held), b);
  EXPECT_NEAR(blind.faults().postponed_s, held, 1e-9);
  EXPECT_LT((a.euler_reference - b.euler_reference).norm(), 1e-9);
  EXPECT_LT((a.position_reference - b.position_reference).norm(), 1e-9);
  // And the clean controller's reference did move over those 0.3 s (the check can fail).
  clean.tick(resting_sensors(s, 0.91), b);
  EXPECT_GT((a.euler_reference - b.euler_reference).norm() +
                (a.position_reference - b.position_reference).norm(),
            1e-4);
}

// A force jump across a blind stretch is not a disturbance (the sample before the gap is no
// baseline); the same jump between two good samples is one.
TEST(ControllerFaults, AJumpAcrossABlindStretchIsNoDisturbance) {
  for (const bool blind : {false, true}) {
    ControllerSettings s;
    s.graph.detection_start_delay_s = 0.0;  // the jumps below come 0.31–0.4 s into the walk
    Controller controller(s);
    controller.start(resting_sensors(s, 0.0), WalkTarget{});
    Command c;
    for (int k = 0; k <= 30; ++k) controller.tick(resting_sensors(s, 0.01 * k), c);
    ASSERT_EQ(controller.walker().num_disturbances(), 0);
    int k = 31;
    if (blind) {
      for (; k <= 40; ++k) {
        Sensors bad = resting_sensors(s, 0.01 * k);
        bad.hand_force[0].z() = kNaN;
        controller.tick(bad, c);
      }
    }
    Sensors jumped = resting_sensors(s, 0.01 * k);
    jumped.hand_force[0].z() += 3.0 * s.graph.force_jump_threshold_n;
    controller.tick(jumped, c);
    EXPECT_EQ(controller.walker().num_disturbances(), blind ? 0 : 1) << "blind " << blind;
    if (blind) {
      // Within blind_settle_s no jump counts; after it, one does again.
      Sensors back = resting_sensors(s, 0.01 * k + 0.05);
      controller.tick(back, c);
      EXPECT_EQ(controller.walker().num_disturbances(), 0);
      const double t_after = 0.01 * k + s.blind_settle_s + 0.01;
      controller.tick(resting_sensors(s, t_after), c);
      Sensors late_jump = resting_sensors(s, t_after + 0.01);
      late_jump.hand_force[0].z() += 3.0 * s.graph.force_jump_threshold_n;
      controller.tick(late_jump, c);
      EXPECT_EQ(controller.walker().num_disturbances(), 1);
    }
  }
}

TEST(ControllerFaults, BadSensorTicksAreCounted) {
  const ControllerSettings s;
  Controller controller(s);
  controller.start(resting_sensors(s, 0.0), WalkTarget{});
  Command c;
  Sensors bad = resting_sensors(s, 0.01);
  bad.hand_force[1].z() = kNaN;
  controller.tick(bad, c);
  controller.tick(bad, c);
  controller.tick(resting_sensors(s, 0.02), c);
  EXPECT_EQ(controller.faults().bad_sensor_ticks, 2);
}

// ---- determinism -------------------------------------------------------------------------------
TEST(ControllerDeterminism, SameSensorsGiveBitIdenticalCommands) {
  const ControllerSettings s;
  // A sensor sequence that moves: the box creeping along the reference with some wobble, the
  // hand forces varying (below the disturbance thresholds between samples).
  std::vector<Sensors> inputs;
  for (int k = 0; k <= 80; ++k) {
    const double t = 0.01 * k;
    Sensors x = resting_sensors(s, t);
    const Vector3d euler(0.01 * std::sin(3.0 * t), 0.02 * t, 0.005 * std::cos(2.0 * t));
    x.box_quaternion = pivot::model::quaternion_from_euler(euler);
    x.box_angular_velocity = Vector3d(0.03 * std::cos(3.0 * t), 0.02, -0.01 * std::sin(2.0 * t));
    x.box_position += Vector3d(0.001 * t, 0.0, 0.002 * std::sin(t));
    x.hand_force[0] += Vector3d(0.5 * std::sin(5.0 * t), 0.0, 2.0 * std::cos(t));
    x.hand_force[1] += Vector3d(-0.3 * std::cos(4.0 * t), 0.0, 1.5);
    inputs.push_back(x);
  }
  Controller first(s), second(s);
  first.start(inputs[0], WalkTarget{});
  second.start(inputs[0], WalkTarget{});
  int ok = 0;
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    Command a, b;
    const TickStatus sa = first.tick(inputs[k], a);
    const TickStatus sb = second.tick(inputs[k], b);
    ok += sa == TickStatus::kOk ? 1 : 0;
    ASSERT_EQ(sa, sb) << "tick " << k;
    ASSERT_TRUE(same_command(a, b)) << "tick " << k;
  }
  EXPECT_GT(ok, 70);
  EXPECT_GT(first.walker().steps_started(), 0);
}

}  // namespace
