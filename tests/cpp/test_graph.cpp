// pivot::graph: key-pose signs against the box's vertex heights, the search (the chosen path moves
// with the weights, policies, a disturbance), detection thresholds, a walk's footprints and its
// rest pose, the reference's continuity (in time and along the horizon, across node boundaries
// and a mid-edge retarget), validation messages, and an allocation-free update + sampling.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pivot/graph/gait_graph.hpp"
#include "pivot/graph/walker.hpp"
#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"

#include "malloc_counter.hpp"
#include "test_helpers.hpp"

namespace {

using Eigen::Vector3d;
using pivot::graph::Cause;
using pivot::graph::CostWeights;
using pivot::graph::Foot;
using pivot::graph::GaitGraph;
using pivot::graph::GraphDescription;
using pivot::graph::Mode;
using pivot::graph::NodeKind;
using pivot::graph::Path;
using pivot::graph::SearchState;
using pivot::graph::Settings;
using pivot::graph::Status;
using pivot::graph::Walker;
using pivot::graph::WalkTarget;

constexpr double kTable = 0.8;
const Vector3d kBoxStart(0.5, 0.1, kTable + 0.1);  // flat box on the table, z = half height

Mode first_mode(const GaitGraph& g, const Path& p) {
  for (int i = 0; i < p.size; ++i) {
    if (g.edges()[p.edges[i]].is_step) return g.edges()[p.edges[i]].mode;
  }
  return Mode::kNone;
}

SearchState at(const GaitGraph& g, NodeKind k, Foot next, int steps) {
  return SearchState{g.node_index(k), next, steps};
}

using pivot::test::throw_message;

// World heights of the 8 box vertices, box pose from the reference.
std::vector<double> vertex_heights(const Settings& s, const pivot::graph::ReferenceSample& r) {
  const auto box = pivot::model::ConvexPolyhedron::make_box(s.box_size_m.x(), s.box_size_m.y(),
                                                            s.box_size_m.z());
  const Eigen::Matrix3d R = pivot::model::rotation_from_euler(r.euler);
  std::vector<double> z;
  for (const Vector3d& v : box.vertices()) z.push_back((r.box_position_world + R * v).z());
  return z;
}

void run_to_end(Walker& w, double t0, double dt, double t_max = 60.0) {
  for (double t = t0; t < t_max && !w.done(); t += dt) w.update(t);
}

// Walks on from t to the end; the largest change of any Euler angle between samples dt apart.
double largest_euler_step_to_end(Walker& w, double t, double dt) {
  auto prev = w.reference_at(t);
  double largest = 0.0;
  for (t += dt; !w.done() && t < 60.0; t += dt) {
    w.update(t);
    const auto r = w.reference_at(t);
    largest = std::max(largest, (r.euler - prev.euler).cwiseAbs().maxCoeff());
    prev = r;
  }
  return largest;
}

// ---- key poses: the contract's signs --------------------------------------------------------
TEST(GraphPoses, SupportStatesMatchTheBoxGeometry) {
  const Settings s;
  const GaitGraph g(s);
  const auto box = pivot::model::ConvexPolyhedron::make_box(0.6, 0.4, 0.2);
  EXPECT_EQ(box.vertices()[pivot::graph::kRightFootVertex], s.foot_body(Foot::kRight));
  EXPECT_EQ(box.vertices()[pivot::graph::kLeftFootVertex], s.foot_body(Foot::kLeft));
  for (const auto& node : g.nodes()) {
    const Eigen::Matrix3d R = pivot::model::rotation_from_euler(node.key_euler);
    const auto support = pivot::model::find_support(box, R, 1e-9);
    EXPECT_EQ(support.state, node.support) << pivot::graph::to_string(node.kind);
    const int expected_vertex = node.kind == NodeKind::kSsRight  ? 0
                                : node.kind == NodeKind::kSsLeft ? 2
                                                                 : -1;
    EXPECT_EQ(support.vertex, expected_vertex);
    EXPECT_EQ(node.support_vertex, expected_vertex);
    EXPECT_EQ(support.edge, node.kind == NodeKind::kDs ? box.find_edge(0, 2) : -1);
    const bool flat = node.kind == NodeKind::kQs || node.kind == NodeKind::kRest;
    EXPECT_EQ(support.face, flat ? 4 : -1);
  }
  EXPECT_NEAR(s.swing_yaw_rad(), std::asin(0.085 / 0.4), 1e-15);
}

// ---- the search -----------------------------------------------------------------------------
TEST(GraphSearch, ChosenPathMovesWithTheWeights) {
  const Settings s;
  const GaitGraph g(s);
  const SearchState from = at(g, NodeKind::kSsRight, Foot::kRight, 4);
  EXPECT_GT(g.count_candidates(from), 4);

  CostWeights w = s.weights;  // α = β = 1: time dominates → DS
  Path p = g.best_path(from, false, w);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(first_mode(g, p), Mode::kDs);
  EXPECT_EQ(p.size, 4);
  EXPECT_NEAR(p.cost, g.path_cost(p, false, w), 1e-12);

  w.alpha_g = 1000.0;  // the state term dominates: QS is the nearer pose
  p = g.best_path(from, false, w);
  EXPECT_EQ(first_mode(g, p), Mode::kQs);
  for (int i = 0; i < p.size; ++i) EXPECT_NE(g.edges()[p.edges[i]].mode, Mode::kDs);

  w.beta_g = 100.0;  // raising β brings DS back
  p = g.best_path(from, false, w);
  EXPECT_EQ(first_mode(g, p), Mode::kDs);

  // A disturbance: γ δ per edge, δ_ds > δ_qs → QS.
  w = s.weights;
  p = g.best_path(from, true, w);
  EXPECT_EQ(first_mode(g, p), Mode::kQs);
  w.gamma_g = 0.0;  // without γ the disturbance changes nothing
  EXPECT_EQ(first_mode(g, g.best_path(from, true, w)), Mode::kDs);
}

TEST(GraphSearch, AlternatesFeetAndEndsInRest) {
  const GaitGraph g{Settings{}};
  const Path p = g.best_path(at(g, NodeKind::kRest, Foot::kRight, 2), false, Settings{}.weights);
  // REST → SS_R → DS → SS_L → DS: n = 4 principal edges.
  ASSERT_EQ(p.size, 4);
  const auto kind = [&](int i) { return g.nodes()[g.edges()[p.edges[i]].to_node].kind; };
  EXPECT_EQ(kind(0), NodeKind::kSsRight);
  EXPECT_EQ(kind(2), NodeKind::kSsLeft);
  // One step left from SS_LEFT: the path must end in REST.
  const Path q = g.best_path(at(g, NodeKind::kSsLeft, Foot::kLeft, 1), false, Settings{}.weights);
  ASSERT_EQ(q.size, 2);
  EXPECT_EQ(g.nodes()[g.edges()[q.edges[1]].to_node].kind, NodeKind::kRest);
  // No SS of the wrong foot: from DS with the left foot next, never SS_RIGHT first.
  const Path r = g.best_path(at(g, NodeKind::kDs, Foot::kLeft, 3), false, Settings{}.weights);
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(g.nodes()[g.edges()[r.edges[0]].to_node].kind, NodeKind::kSsLeft);
}

TEST(GraphSearch, PolicyRestrictsTheModes) {
  Settings s;
  s.policy = pivot::graph::Policy::kQsOnly;
  const GaitGraph qs(s);
  EXPECT_EQ(first_mode(qs, qs.best_path(at(qs, NodeKind::kSsRight, Foot::kRight, 4), false,
                                        s.weights)),
            Mode::kQs);
  s.policy = pivot::graph::Policy::kDsOnly;
  s.weights.alpha_g = 1e6;  // would pick QS in the graph
  const GaitGraph ds(s);
  const Path p = ds.best_path(at(ds, NodeKind::kSsRight, Foot::kRight, 4), true, s.weights);
  for (int i = 0; i < p.size; ++i) EXPECT_NE(ds.edges()[p.edges[i]].mode, Mode::kQs);
}

TEST(GraphSearch, DisturbedAtDsSetsTheFrontDown) {
  const Settings s;
  const GaitGraph g(s);
  const Path p = g.best_path(at(g, NodeKind::kDs, Foot::kLeft, 3), true, s.weights);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(g.nodes()[g.edges()[p.edges[0]].to_node].kind, NodeKind::kQs);
  EXPECT_TRUE(g.edges()[p.edges[0]].is_switching);
}

// ---- detection ----------------------------------------------------------------------------
TEST(GraphDetector, ThresholdsOnSuccessiveSamples) {
  pivot::graph::DisturbanceDetector d(Vector3d(0.03, 0.03, 0.03), 5.0);
  const Vector3d f(0, 10, 0), z = Vector3d::Zero();
  EXPECT_EQ(d.check(Vector3d(0, -0.1, 3.13), f, -f), Cause::kNone);  // primes
  EXPECT_EQ(d.check(Vector3d(0, -0.1, -3.13), f, -f), Cause::kNone);  // yaw wraps: 0.013 rad
  EXPECT_EQ(d.check(Vector3d(0, -0.1 + 0.029, -3.13), f, -f), Cause::kNone);
  EXPECT_EQ(d.check(Vector3d(0, -0.1 + 0.029 + 0.031, -3.13), f, -f), Cause::kVision);
  EXPECT_EQ(d.check(Vector3d(0, -0.04, -3.13), f + Vector3d(0, 0, 4.9), -f), Cause::kNone);
  EXPECT_EQ(d.check(Vector3d(0, -0.04, -3.13), f + Vector3d(0, 0, 4.9), -f + Vector3d(3, 4.1, 0)),
            Cause::kForce);
  EXPECT_NEAR(d.last_force_jump(), std::hypot(3.0, 4.1), 1e-12);
  EXPECT_EQ(d.check(Vector3d(NAN, 0, 0), z, z), Cause::kNone);  // ignored, previous kept
  EXPECT_EQ(d.check(Vector3d(0, -0.04, -3.13), f + Vector3d(0, 0, 4.9), -f + Vector3d(3, 4.1, 0)),
            Cause::kNone);
}

// ---- a walk -------------------------------------------------------------------------------
TEST(GraphWalk, FourStepsAdvanceAlternateAndRest) {
  // Edge times whose sums end the last edge exactly (t_start + t is t_end to the bit), so that the
  // rest pose is exactly at rest: with the paper's 0.4 s the last quintic is evaluated a rounding
  // error before its end, and ω_ref is 5e-15 rad/s instead of 0.
  Settings s;
  s.lift_s = 0.45;
  s.ds_to_rest_s = 0.45;
  Walker w{GaitGraph(s)};
  w.start(0.0, kBoxStart, 0.0, WalkTarget{4, 0.0});
  double min_clearance = 1e9;
  const double dt = 0.002;
  for (double t = 0.0; t < 30.0 && !w.done(); t += dt) {
    w.update(t);
    const auto r = w.reference_at(t);
    // The pivot stays on the table and nothing goes below it.
    EXPECT_NEAR(r.pivot_world.z(), kTable, 1e-9) << "t = " << t;
    for (double z : vertex_heights(s, r)) min_clearance = std::min(min_clearance, z - kTable);
  }
  ASSERT_TRUE(w.done());
  EXPECT_GT(min_clearance, -1e-9);
  EXPECT_EQ(pivot::graph::NodeKind::kRest, w.graph().nodes()[w.current_node()].kind);
  ASSERT_EQ(w.num_steps(), 4);
  for (int i = 0; i < 4; ++i) {
    const auto& st = w.step(i);
    EXPECT_EQ(st.pivot, i % 2 == 0 ? Foot::kRight : Foot::kLeft) << i;
    EXPECT_NEAR(st.advance_m, s.step_length_m, 1e-9) << i;
    EXPECT_NEAR(st.landing_world.z(), kTable, 1e-9);
    EXPECT_EQ(st.mode, Mode::kDs);
    EXPECT_GT(st.t_end, st.t_start);
  }
  // Footprints: the standing foot of step i+1 is where step i's swing foot landed.
  for (int i = 0; i + 1 < 4; ++i) {
    EXPECT_LT((w.step(i + 1).pivot_world - w.step(i).landing_world).norm(), 1e-9);
  }
  const auto rest = w.reference_at(100.0);
  EXPECT_NEAR(rest.euler.x(), 0.0, 1e-12);
  EXPECT_NEAR(rest.euler.y(), 0.0, 1e-12);
  EXPECT_NEAR(rest.euler.z(), 0.0, 1e-12);  // even steps: heading back to the start
  EXPECT_NEAR(rest.box_position_world.z(), kBoxStart.z(), 1e-9);
  // Two steps move the box about one step length.
  EXPECT_NEAR(rest.box_position_world.x() - kBoxStart.x(), 2 * s.step_length_m, 0.01);
  EXPECT_EQ(rest.omega_body.norm(), 0.0);
  EXPECT_EQ(w.update(101.0), Status::kDone);
}

TEST(GraphWalk, PaperTimesAndDistanceTarget) {
  for (auto policy : {pivot::graph::Policy::kDsOnly, pivot::graph::Policy::kQsOnly}) {
    Settings s;
    s.policy = policy;
    Walker w{GaitGraph(s)};
    w.start(1.0, kBoxStart, 0.3, WalkTarget{2, 0.0});
    run_to_end(w, 1.0, 0.001);
    ASSERT_TRUE(w.done());
    const double total = w.step(1).t_end - 1.0 + (policy == pivot::graph::Policy::kDsOnly
                                                        ? s.ds_to_rest_s
                                                        : s.qs_to_rest_s);
    EXPECT_LE(total, policy == pivot::graph::Policy::kDsOnly ? 2.2 : 5.6);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(w.step(i).mode, policy == pivot::graph::Policy::kDsOnly ? Mode::kDs : Mode::kQs);
      EXPECT_NEAR(w.step(i).advance_m, s.step_length_m, 1e-9);  // along the initial heading
    }
    EXPECT_EQ(w.num_mode_switches(), 0);
  }
  Walker w{GaitGraph(Settings{})};
  w.start(0.0, kBoxStart, 0.0, WalkTarget{0, 0.17});
  EXPECT_EQ(w.target_steps(), 4);
}

TEST(GraphWalk, DisturbanceSwitchesDsToQsAtTheNextDecision) {
  Settings s;
  s.retarget_on_disturbance = false;
  s.reaim_held_step = false;  // else the held step lands in QS (HeldStepLandsWhere...)
  // The jump below (9 N) comes during the first swing, 0.41 s into the walk: detect it.
  s.force_jump_threshold_n = 5.0;
  s.detection_start_delay_s = 0.0;
  Walker w{GaitGraph(s)};
  w.start(0.0, kBoxStart, 0.0, WalkTarget{4, 0.0});
  const Vector3d e = Vector3d::Zero(), f(0, 20, 0);
  double t = 0.0;
  const double dt = 0.01;
  // Walk until the first DS step is in progress.
  while (!w.graph().edges()[w.current_edge()].is_step) w.update(t += dt, e, f, -f);
  ASSERT_EQ(w.mode(), Mode::kDs);
  const int edge_before = w.current_edge();
  w.update(t += dt, e, f + Vector3d(0, 0, 9.0), -f);  // a bottle: force jump
  EXPECT_TRUE(w.disturbed());
  EXPECT_EQ(w.disturbance_cause(), Cause::kForce);
  EXPECT_EQ(w.current_edge(), edge_before);  // the edge in progress goes on
  ASSERT_GE(w.plan_size(), 2);
  EXPECT_EQ(w.graph().edges()[w.plan_segment(1).edge].mode, Mode::kQs);  // tail re-planned
  while (w.current_edge() == edge_before) w.update(t += dt, e, f + Vector3d(0, 0, 9.0), -f);
  EXPECT_EQ(w.mode(), Mode::kQs);  // the next decision
  ASSERT_EQ(w.num_mode_switches(), 1);
  EXPECT_EQ(w.mode_switch(0).from_mode, Mode::kDs);
  EXPECT_EQ(w.mode_switch(0).to_mode, Mode::kQs);
  EXPECT_EQ(w.mode_switch(0).cause, Cause::kForce);
  EXPECT_EQ(w.num_disturbances(), 1);
  run_to_end(w, t, dt);
  ASSERT_TRUE(w.done());
  EXPECT_EQ(w.num_steps(), 4);
  EXPECT_EQ(w.step(0).mode, Mode::kDs);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(w.step(i).mode, Mode::kQs) << i;
}

TEST(GraphWalk, RetargetLandsInQsAndWeightsCause) {
  Settings s;
  s.retarget_on_disturbance = true;
  Walker w{GaitGraph(s)};
  w.start(0.0, kBoxStart, 0.0, WalkTarget{4, 0.0});
  double t = 0.0;
  while (!w.graph().edges()[w.current_edge()].is_step) w.update(t += 0.01);
  w.update(t += 0.1);
  w.flag_disturbance(t, Cause::kVision);
  EXPECT_EQ(w.mode(), Mode::kQs);
  EXPECT_EQ(w.graph().edges()[w.current_edge()].mode, Mode::kQs);
  ASSERT_EQ(w.num_mode_switches(), 1);
  EXPECT_EQ(w.mode_switch(0).cause, Cause::kVision);
  EXPECT_NEAR(w.mode_switch(0).t, t, 1e-12);

  // Weights alone: back to DS after lowering γ to zero and raising β.
  ASSERT_TRUE(w.set_cost_weights(CostWeights{1.0, 10.0, 0.0}));
  EXPECT_FALSE(w.set_cost_weights(CostWeights{-1.0, 1.0, 1.0}));
  run_to_end(w, t, 0.01);
  ASSERT_TRUE(w.done());
  ASSERT_EQ(w.num_mode_switches(), 2);
  EXPECT_EQ(w.mode_switch(1).to_mode, Mode::kDs);
  EXPECT_EQ(w.mode_switch(1).cause, Cause::kWeights);
  EXPECT_EQ(w.step(0).mode, Mode::kQs);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(w.step(i).advance_m, 0.085, 1e-9);
}

TEST(GraphWalk, HoldStopsTheReferenceAndTheEdgeRunsOnFromThere) {
  Settings s;  // the switching controller, hold_on_disturbance by default
  ASSERT_TRUE(s.hold_on_disturbance);
  s.reaim_held_step = false;  // the held step lands where it was going (HeldStepLands... below)
  Walker w{GaitGraph(s)};
  w.start(0.0, kBoxStart, 0.0, WalkTarget{4, 0.0});
  const double dt = 0.001;
  double t = 0.0;
  while (!w.graph().edges()[w.current_edge()].is_step) w.update(t += dt);
  while (t - w.plan_segment(0).t_start < 0.15) w.update(t += dt);  // mid-swing, DS
  ASSERT_EQ(w.mode(), Mode::kDs);
  const int edge = w.current_edge();
  const double old_end = w.plan_segment(0).t_end();
  const Vector3d key_pose = w.plan_segment(0).euler_end;
  const auto before = w.reference_at(t);
  ASSERT_GT(before.euler_rate.norm(), 0.1) << "the swing is under way";

  w.flag_disturbance(t, Cause::kForce);
  ASSERT_TRUE(w.holding());
  EXPECT_EQ(w.holds(), 1);
  EXPECT_EQ(w.current_edge(), edge) << "the edge in progress is held, not replaced";
  Eigen::MatrixXd X(6, 8);
  const double t_hold = t;
  for (; t < t_hold + 0.5; t += dt) {
    w.update(t);
    const auto r = w.reference_at(t);
    ASSERT_LT((r.euler - before.euler).norm(), 1e-12);
    ASSERT_EQ(r.omega_body.norm(), 0.0);
    ASSERT_LT((r.box_position_world - before.box_position_world).norm(), 1e-12);
    ASSERT_EQ(r.edge, edge);
    w.sample_reference(t, 0.05, X);  // the whole horizon holds too
    for (int j = 0; j < X.cols(); ++j) {
      ASSERT_LT((X.col(j).head<3>() - before.euler).norm(), 1e-12);
      ASSERT_EQ(X.col(j).tail<3>().norm(), 0.0);
    }
    if (t < t_hold + s.hold_min_s - 1e-9) {
      ASSERT_FALSE(w.release_hold(t)) << t - t_hold;
    }
  }
  ASSERT_TRUE(w.release_hold(t));
  EXPECT_FALSE(w.holding());
  EXPECT_NEAR(w.held_s(), t - t_hold, 1e-9);
  // The rest of the edge: from the held pose at rest, in the time it had left, to its key pose.
  EXPECT_EQ(w.current_edge(), edge);
  EXPECT_NEAR(w.plan_segment(0).t_end(), old_end + (t - t_hold), 1e-9);
  EXPECT_LT((w.plan_segment(0).euler_end - key_pose).norm(), 1e-12);
  EXPECT_LT((w.reference_at(t).euler - before.euler).norm(), 1e-12) << "no jump at the release";
  const double max_de = largest_euler_step_to_end(w, t, dt);
  ASSERT_TRUE(w.done());
  EXPECT_LT(max_de, 2e-3);  // per ms: continuous
  ASSERT_EQ(w.num_steps(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(w.step(i).advance_m, 0.085, 1e-9) << i;
  EXPECT_EQ(w.step(0).mode, Mode::kDs);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(w.step(i).mode, Mode::kQs) << "then QS: " << i;
}

// A step held on a detection lands where the disturbed plan would: for the switching
// controller the DS landing becomes a QS one, from the held pose at rest after the hold; a
// policy with one mode keeps its landing.
TEST(GraphWalk, HeldStepLandsWhereTheDisturbedPlanWould) {
  const auto held_mid_swing = [](Walker& w, double& t) {
    w.start(0.0, kBoxStart, 0.0, WalkTarget{4, 0.0});
    const double dt = 0.001;
    t = 0.0;
    while (!w.graph().edges()[w.current_edge()].is_step) w.update(t += dt);
    while (t - w.plan_segment(0).t_start < 0.3) w.update(t += dt);  // 60 % into a DS landing
    EXPECT_EQ(w.graph().edges()[w.current_edge()].mode, Mode::kDs);
  };
  Settings s;
  ASSERT_TRUE(s.reaim_held_step);
  {
    Walker w{GaitGraph(s)};
    double t = 0.0;
    held_mid_swing(w, t);
    const auto before = w.reference_at(t);
    ASSERT_GT(before.euler_rate.norm(), 0.1) << "the swing is under way";
    const double t_hold = t;
    w.flag_disturbance(t, Cause::kForce);
    ASSERT_TRUE(w.holding());
    const auto& seg = w.plan_segment(0);
    EXPECT_EQ(w.graph().edges()[seg.edge].mode, Mode::kQs) << "re-aimed at the QS landing";
    EXPECT_TRUE(w.graph().edges()[seg.edge].is_step);
    EXPECT_EQ(seg.rate_start.norm(), 0.0) << "from rest";
    // 60 % done: the rest of the QS landing gets half its duration (at least).
    const double qs_landing = w.graph().edges()[seg.edge].duration_s;
    EXPECT_NEAR(seg.duration_s, 0.5 * qs_landing, 1e-9);
    ASSERT_EQ(w.num_mode_switches(), 1);
    EXPECT_EQ(w.mode_switch(0).cause, Cause::kForce);
    EXPECT_EQ(w.mode_switch(0).to_mode, Mode::kQs);
    // The reference holds still as with any hold, then runs on without a jump.
    for (; t < t_hold + 0.4; t += 0.001) {
      w.update(t);
      ASSERT_LT((w.reference_at(t).euler - before.euler).norm(), 1e-12);
    }
    ASSERT_TRUE(w.release_hold(t));
    const double max_de = largest_euler_step_to_end(w, t, 0.001);
    ASSERT_TRUE(w.done());
    EXPECT_LT(max_de, 2e-3);  // per ms: continuous
    ASSERT_EQ(w.num_steps(), 4);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(w.step(i).mode, Mode::kQs) << "the held step landed in QS, and so on: " << i;
      EXPECT_NEAR(w.step(i).advance_m, 0.085, 1e-9) << i;
    }
  }
  for (const bool one_mode : {true, false}) {  // DS only, and the switching one with it off
    Settings other = s;
    if (one_mode) other.policy = pivot::graph::Policy::kDsOnly;
    else other.reaim_held_step = false;
    Walker w{GaitGraph(other)};
    double t = 0.0;
    held_mid_swing(w, t);
    const int edge = w.current_edge();
    w.flag_disturbance(t, Cause::kForce);
    ASSERT_TRUE(w.holding());
    EXPECT_EQ(w.current_edge(), edge) << "lands where it was going; DS only: " << one_mode;
    run_to_end(w, t, 0.001);
    ASSERT_TRUE(w.done());
    EXPECT_EQ(w.step(0).mode, Mode::kDs) << one_mode;
  }
}

TEST(GraphWalk, HoldEndsByItselfAndOnlyTheSwitchingControllerHolds) {
  Settings s;
  s.hold_min_s = 0.2;
  s.hold_max_s = 0.7;
  {  // nobody releases: the hold ends at hold_max_s
    Walker w{GaitGraph(s)};
    w.start(0.0, kBoxStart, 0.0, WalkTarget{2, 0.0});
    double t = 0.0;
    while (!w.graph().edges()[w.current_edge()].is_step) w.update(t += 0.01);
    w.flag_disturbance(t, Cause::kVision);
    const double t_hold = t;
    ASSERT_TRUE(w.holding());
    while (w.holding() && t < t_hold + 5.0) w.update(t += 0.01);
    EXPECT_NEAR(t - t_hold, 0.7, 0.01 + 1e-9);
    EXPECT_NEAR(w.held_s(), 0.7, 1e-9);
    // J_dst is latched: later detections re-plan nothing and do not hold (a heavy load keeps
    // firing the detectors; the walk is already in the stable mode).
    w.update(t + 0.1);
    w.flag_disturbance(t + 0.1, Cause::kForce);
    EXPECT_FALSE(w.holding());
    // reset_disturbance() re-arms it; a detection during that hold restarts its minimum only.
    t += 0.2;
    w.update(t);
    w.reset_disturbance();
    w.flag_disturbance(t, Cause::kForce);
    ASSERT_TRUE(w.holding());
    w.update(t + 0.15);
    w.flag_disturbance(t + 0.15, Cause::kForce);
    EXPECT_FALSE(w.release_hold(t + 0.25)) << "the minimum restarted at the second detection";
    EXPECT_TRUE(w.release_hold(t + 0.36));
    EXPECT_EQ(w.holds(), 2);
    EXPECT_NEAR(w.held_s(), 0.7 + 0.36, 1e-9);
  }
  {  // near the end of an edge: the hold begins at the node, where the box is at rest
    Walker w{GaitGraph(s)};
    w.start(0.0, kBoxStart, 0.0, WalkTarget{2, 0.0});
    double t = 0.0;
    while (!w.graph().edges()[w.current_edge()].is_step) w.update(t += 0.01);
    const int edge = w.current_edge();
    const double end = w.plan_segment(0).t_end();
    const Vector3d key_pose = w.plan_segment(0).euler_end;
    while (t < end - 0.05) w.update(t += 0.01);
    w.flag_disturbance(t, Cause::kForce);
    EXPECT_FALSE(w.holding()) << "the edge finishes first";
    while (w.current_edge() == edge) w.update(t += 0.01);
    ASSERT_TRUE(w.holding());
    const auto r = w.reference_at(t + 0.1);
    EXPECT_LT((r.euler - key_pose).norm(), 1e-12);
    EXPECT_EQ(r.omega_body.norm(), 0.0);
  }
  const auto holds_after_flag = [](Settings cfg, Cause cause) {
    Walker w{GaitGraph(cfg)};
    w.start(0.0, kBoxStart, 0.0, WalkTarget{2, 0.0});
    double t = 0.0;
    while (!w.graph().edges()[w.current_edge()].is_step) w.update(t += 0.01);
    w.flag_disturbance(t, cause);
    EXPECT_TRUE(w.disturbed());
    return w.holding();
  };
  EXPECT_TRUE(holds_after_flag(s, Cause::kForce));
  EXPECT_FALSE(holds_after_flag(s, Cause::kSolver)) << "a failing QP slows down, no hold";
  for (const auto policy : {pivot::graph::Policy::kDsOnly, pivot::graph::Policy::kQsOnly}) {
    Settings one_mode = s;
    one_mode.policy = policy;
    EXPECT_TRUE(holds_after_flag(one_mode, Cause::kForce)) << "every policy holds";
  }
  Settings off = s;
  off.hold_on_disturbance = false;
  EXPECT_FALSE(holds_after_flag(off, Cause::kForce));
  // Not walking: nothing to hold.
  Walker idle{GaitGraph(s)};
  EXPECT_FALSE(idle.hold(0.0));
  Settings bad = s;
  bad.hold_max_s = 0.1;
  EXPECT_NE(throw_message([&] { bad.validate(); }).find("hold_max_s"), std::string::npos);
}

// ---- the reference ------------------------------------------------------------------------
TEST(GraphReference, ContinuousAcrossEdgesNodesAndRetarget) {
  Settings s;
  s.policy = pivot::graph::Policy::kGraph;
  s.retarget_on_disturbance = true;
  s.hold_on_disturbance = false;  // a hold stops the reference on purpose (HoldStops...)
  Walker w{GaitGraph(s)};
  w.start(0.0, kBoxStart, 0.2, WalkTarget{5, 0.0});
  const double dt = 1e-4;
  auto prev = w.reference_at(0.0);
  double max_de = 0, max_dw = 0, max_dp = 0, max_rate = 0;
  bool flagged = false;
  int edges_seen = 0, last_edge = -2;
  for (double t = dt; t < 40.0 && !w.done(); t += dt) {
    w.update(t);
    if (!flagged && w.steps_started() == 2 && w.graph().edges()[w.current_edge()].is_step &&
        t - w.plan_segment(0).t_start > 0.2) {
      w.flag_disturbance(t, Cause::kForce);  // mid-swing retarget DS → QS
      flagged = true;
      EXPECT_EQ(w.mode(), Mode::kQs);
    }
    const auto r = w.reference_at(t);
    if (r.edge != last_edge) ++edges_seen, last_edge = r.edge;
    max_de = std::max(max_de, (r.euler - prev.euler).cwiseAbs().maxCoeff());
    max_dw = std::max(max_dw, (r.omega_body - prev.omega_body).cwiseAbs().maxCoeff());
    max_dp = std::max(max_dp, (r.box_position_world - prev.box_position_world).norm());
    max_rate = std::max(max_rate, r.euler_rate.cwiseAbs().maxCoeff());
    prev = r;
  }
  ASSERT_TRUE(flagged);
  ASSERT_TRUE(w.done());
  EXPECT_GT(edges_seen, 10);
  // Peak rates ~1 rad/s and accelerations ~10 rad/s²: per 0.1 ms a jump-free reference moves
  // < 1e-3 rad and ω changes < 5e-3 rad/s; an edge switch with a jump would exceed both.
  EXPECT_LT(max_rate, 2.0);
  EXPECT_LT(max_de, 2e-4);
  EXPECT_LT(max_dw, 5e-3);
  EXPECT_LT(max_dp, 1e-4);
}

TEST(GraphReference, HorizonFollowsThePathAcrossNodes) {
  const Settings s;
  Walker w{GaitGraph(s)};
  w.start(0.0, kBoxStart, 0.0, WalkTarget{4, 0.0});
  w.update(0.3);
  // A long fine horizon (3 s at 1 ms) spans several edges of the chosen path.
  Eigen::MatrixXd X(6, 3000);
  ASSERT_EQ(w.sample_reference(0.3, 0.001, X), Status::kOk);
  for (Eigen::Index j = 1; j < X.cols(); ++j) {
    EXPECT_LT((X.col(j) - X.col(j - 1)).cwiseAbs().maxCoeff(), 2e-2) << j;
  }
  for (int j : {0, 500, 1999}) {
    const auto r = w.reference_at(0.3 + (j + 1) * 0.001);
    EXPECT_LT((X.col(j).head<3>() - r.euler).norm(), 1e-12);
    const Vector3d omega = pivot::model::euler_rate_matrix_inverse(r.euler) * r.euler_rate;
    EXPECT_LT((X.col(j).tail<3>() - omega).norm(), 1e-12);
  }
  // The horizon crosses SS_R → DS → SS_L: roll goes + then 0 then −.
  EXPECT_GT(X(0, 0), 0.0);
  EXPECT_LT(X.row(0).minCoeff(), -0.05);
  // Wrong size → bad input, nothing thrown.
  Eigen::MatrixXd bad(5, 3);
  EXPECT_EQ(w.sample_reference(0.3, 0.02, bad), Status::kBadInput);
  EXPECT_EQ(w.sample_reference(0.3, 0.0, X), Status::kBadInput);
}

// ---- validation ---------------------------------------------------------------------------
TEST(GraphValidation, InvalidGraphsRaiseWithTheReason) {
  const Settings s;
  auto with = [&](const std::function<void(GraphDescription&)>& edit) {
    GraphDescription d = pivot::graph::make_default_description(s);
    edit(d);
    return throw_message([&] { GaitGraph g(s, d); });
  };
  EXPECT_NE(with([](GraphDescription& d) { d.edges[2].duration_s = 0.0; }).find("duration"),
            std::string::npos);
  EXPECT_NE(with([](GraphDescription& d) { d.edges[2].duration_s = NAN; }).find("duration"),
            std::string::npos);
  EXPECT_NE(with([](GraphDescription& d) { d.edges[0].to_node = "SS_MIDDLE"; })
                .find("unknown node name 'SS_MIDDLE'"),
            std::string::npos);
  EXPECT_NE(with([](GraphDescription& d) {
              // QS only left, nothing leads into it.
              std::vector<pivot::graph::EdgeSpec> kept;
              for (const auto& e : d.edges) {
                if (e.to_node != "QS") kept.push_back(e);
              }
              d.edges = kept;
            }).find("unreachable"),
            std::string::npos);
  EXPECT_NE(with([](GraphDescription& d) {
              std::vector<pivot::graph::EdgeSpec> kept;
              for (const auto& e : d.edges) {
                if (!(e.from_node == "DS" && e.to_node == "SS_LEFT")) kept.push_back(e);
              }
              d.edges = kept;
            }).find("mode DS has no cycle"),
            std::string::npos);
  EXPECT_NE(with([](GraphDescription& d) { d.edges.push_back({"SS_LEFT", "REST", 1.0}); })
                .find("not a gait transition"),
            std::string::npos);

  auto settings_error = [](const std::function<void(Settings&)>& edit) {
    Settings bad;
    edit(bad);
    return throw_message([&] { GaitGraph g(bad); });
  };
  EXPECT_NE(settings_error([](Settings& b) { b.delta_ds = b.delta_qs; }).find("delta_ds"),
            std::string::npos);
  EXPECT_NE(settings_error([](Settings& b) { b.horizon_edges = 0; }).find("horizon_edges"),
            std::string::npos);
  EXPECT_NE(settings_error([](Settings& b) { b.ss_to_qs_s = -1.0; }).find("ss_to_qs_s"),
            std::string::npos);
  EXPECT_NE(settings_error([](Settings& b) { b.weights.alpha_g = NAN; }).find("alpha_g"),
            std::string::npos);
  EXPECT_NE(settings_error([](Settings& b) { b.step_length_m = 0.5; }).find("step_length_m"),
            std::string::npos);

  Walker w{GaitGraph(s)};
  EXPECT_EQ(w.update(0.0), Status::kNotStarted);
  EXPECT_NE(throw_message([&] { w.start(0.0, kBoxStart, 0.0, WalkTarget{0, 0.0}); })
                .find("steps"),
            std::string::npos);
}

// ---- allocation-free hot path -------------------------------------------------------------
TEST(GraphRealtime, UpdateAndSamplingAllocateNothing) {
  Settings s;
  s.retarget_on_disturbance = true;  // the retarget's path too
  Walker w{GaitGraph(s)};
  w.start(0.0, kBoxStart, 0.0, WalkTarget{6, 0.0});
  Eigen::MatrixXd X(6, 10);
  const Vector3d f(0, 20, 0);
  w.update(0.0, Vector3d::Zero(), f, -f);
#ifdef PIVOT_TEST_COUNTS_MALLOC
  const long before = pivot::test::malloc_calls();
#endif
  Eigen::internal::set_is_malloc_allowed(false);
  int ok = 0;
  double t = 0.0;
  for (int k = 0; k < 2000 && !w.done(); ++k) {
    t += 0.02;
    // A force jump at k = 100 (re-plan + retarget), NaN samples at k = 200.
    const Vector3d fk = k >= 100 ? Vector3d(f + Vector3d(0, 0, 10)) : f;
    const Vector3d e = k == 200 ? Vector3d(NAN, 0, 0) : Vector3d(0, 0, 0);
    const Status st = w.update(t, e, fk, -f);
    ok += st == Status::kOk ? 1 : 0;
    w.sample_reference(t, 0.02, X);
    if (k == 300) w.set_cost_weights(CostWeights{1.0, 5.0, 0.0});
  }
  Eigen::internal::set_is_malloc_allowed(true);
#ifdef PIVOT_TEST_COUNTS_MALLOC
  EXPECT_EQ(pivot::test::malloc_calls() - before, 0);
#endif
  EXPECT_TRUE(w.done());
  EXPECT_GT(ok, 100);
  EXPECT_TRUE(w.disturbed());
  EXPECT_GE(w.holds(), 1) << "the hold (and its end) ran in the guarded loop";
}

}  // namespace
