// The gait graph's construction (validation) and its search (the paper's Sec. IV-B, IV-C).

#include "pivot/graph/gait_graph.hpp"

#include <cmath>
#include <string>
#include <utility>

#include "pivot/common/check.hpp"

namespace pivot::graph {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr const char* kNodeNames[kNumNodeKinds] = {"REST", "SS_RIGHT", "SS_LEFT", "DS", "QS"};

constexpr const char* kGraph = "pivot::graph";
constexpr const char* kSettings = "pivot::graph::Settings";

bool is_ss(NodeKind k) { return k == NodeKind::kSsRight || k == NodeKind::kSsLeft; }
bool is_mode_node(NodeKind k) { return k == NodeKind::kDs || k == NodeKind::kQs; }
Mode mode_of(NodeKind k) {
  return k == NodeKind::kDs ? Mode::kDs : (k == NodeKind::kQs ? Mode::kQs : Mode::kNone);
}
Foot foot_of(NodeKind k) { return k == NodeKind::kSsRight ? Foot::kRight : Foot::kLeft; }

bool is_gait_transition(NodeKind from, NodeKind to) {
  if (from == NodeKind::kRest) return is_ss(to);
  if (is_ss(from)) return is_mode_node(to);
  if (is_mode_node(from)) {
    return is_ss(to) || to == NodeKind::kRest || (is_mode_node(to) && to != from);
  }
  return false;
}

Node make_node(NodeKind kind, const Settings& s) {
  Node n;
  n.kind = kind;
  n.mode = mode_of(kind);
  switch (kind) {
    case NodeKind::kRest:
    case NodeKind::kQs:
      n.support = model::SupportState::kQS;
      break;
    case NodeKind::kDs:
      n.support = model::SupportState::kDS;
      n.key_euler = Eigen::Vector3d(0.0, -s.pitch_ds_rad, 0.0);
      break;
    case NodeKind::kSsRight:
      n.support = model::SupportState::kSS;
      n.key_euler = Eigen::Vector3d(s.roll_ss_rad, -s.pitch_ss_rad, 0.0);
      n.support_vertex = kRightFootVertex;
      break;
    case NodeKind::kSsLeft:
      n.support = model::SupportState::kSS;
      n.key_euler = Eigen::Vector3d(-s.roll_ss_rad, -s.pitch_ss_rad, 0.0);
      n.support_vertex = kLeftFootVertex;
      break;
  }
  return n;
}

}  // namespace

const char* to_string(NodeKind kind) noexcept {
  const int i = static_cast<int>(kind);
  return i >= 0 && i < kNumNodeKinds ? kNodeNames[i] : "unknown";
}
const char* to_string(Mode mode) noexcept {
  switch (mode) {
    case Mode::kDs: return "DS";
    case Mode::kQs: return "QS";
    default: return "none";
  }
}
const char* to_string(Foot foot) noexcept { return foot == Foot::kRight ? "right" : "left"; }
const char* to_string(Policy policy) noexcept {
  switch (policy) {
    case Policy::kDsOnly: return "ds";
    case Policy::kQsOnly: return "qs";
    default: return "graph";
  }
}

NodeKind node_kind_from_string(const std::string& name) {
  for (int i = 0; i < kNumNodeKinds; ++i) {
    if (name == kNodeNames[i]) return static_cast<NodeKind>(i);
  }
  throw_invalid_argument(kGraph, "unknown node name '" + name + "'",
                         "use REST, SS_RIGHT, SS_LEFT, DS or QS");
}

Policy policy_from_string(const std::string& name) {
  if (name == "graph") return Policy::kGraph;
  if (name == "ds") return Policy::kDsOnly;
  if (name == "qs") return Policy::kQsOnly;
  throw_invalid_argument(kGraph, "unknown policy '" + name + "'", "use graph, ds or qs");
}

void Settings::validate() const {
  check(box_size_m.allFinite() && (box_size_m.array() > 0.0).all(), kSettings, "box_size_m",
        box_size_m, "three finite sizes > 0 (m)");
  check(finite_positive(step_length_m), kSettings, "step_length_m", step_length_m,
        "a finite value > 0 (m)");
  check(step_length_m < box_size_m.y(), kSettings, "step_length_m", step_length_m,
        "less than the hind edge width box_size_m.y = " + to_text(box_size_m.y()) +
            " (θ = asin(step / w))");
  constexpr double kMaxTilt = 1.2;  // rad; far from the Euler singularity at pi/2
  const std::pair<const char*, double> angles[] = {
      {"pitch_ds_rad", pitch_ds_rad}, {"pitch_ss_rad", pitch_ss_rad}, {"roll_ss_rad", roll_ss_rad}};
  for (const auto& [name, v] : angles) {
    check(std::isfinite(v) && v > 0.0 && v < kMaxTilt, kSettings, name, v, "in (0, 1.2) rad");
  }
  const std::pair<const char*, double> durations[] = {
      {"lift_s", lift_s},           {"ss_to_ds_s", ss_to_ds_s},     {"ds_to_ss_s", ds_to_ss_s},
      {"ss_to_qs_s", ss_to_qs_s},   {"qs_to_ss_s", qs_to_ss_s},     {"ds_to_qs_s", ds_to_qs_s},
      {"qs_to_ds_s", qs_to_ds_s},   {"ds_to_rest_s", ds_to_rest_s}, {"qs_to_rest_s", qs_to_rest_s}};
  for (const auto& [name, v] : durations) {
    check(finite_positive(v), kSettings, name, v, "a finite duration > 0 (s)");
  }
  const std::pair<const char*, double> non_negative[] = {{"weights.alpha_g", weights.alpha_g},
                                                         {"weights.beta_g", weights.beta_g},
                                                         {"weights.gamma_g", weights.gamma_g},
                                                         {"delta_qs", delta_qs},
                                                         {"delta_ds", delta_ds}};
  for (const auto& [name, v] : non_negative) {
    check(finite_non_negative(v), kSettings, name, v, "a finite value >= 0");
  }
  check(delta_ds > delta_qs, kSettings, "delta_ds", delta_ds,
        "> delta_qs = " + to_text(delta_qs) + " (a disturbance weighs more on the DS mode)");
  check(horizon_edges >= 1 && horizon_edges <= kMaxHorizonEdges, kSettings, "horizon_edges",
        horizon_edges, "an integer in 1..8 (the paper uses 4)");
  check(euler_jump_threshold_rad.allFinite() && (euler_jump_threshold_rad.array() > 0.0).all(),
        kSettings, "euler_jump_threshold_rad", euler_jump_threshold_rad,
        "three finite values > 0 (rad)");
  check(finite_positive(force_jump_threshold_n), kSettings, "force_jump_threshold_n",
        force_jump_threshold_n, "a finite value > 0 (N)");
  check(finite_non_negative(detection_start_delay_s), kSettings, "detection_start_delay_s",
        detection_start_delay_s, "a finite value >= 0 (s)");
  check(finite_non_negative(hold_min_s), kSettings, "hold_min_s", hold_min_s,
        "a finite value >= 0 (s)");
  check(std::isfinite(hold_max_s) && hold_max_s >= hold_min_s, kSettings, "hold_max_s",
        hold_max_s, ">= hold_min_s = " + to_text(hold_min_s) + " (s)");
  check(max_steps >= 1 && max_steps <= 100000, kSettings, "max_steps", max_steps, "in 1..100000");
}

double Settings::swing_yaw_rad() const noexcept {
  return std::asin(step_length_m / box_size_m.y());
}

Eigen::Vector3d Settings::foot_body(Foot foot) const noexcept {
  const double y = foot == Foot::kRight ? -0.5 * box_size_m.y() : 0.5 * box_size_m.y();
  return {-0.5 * box_size_m.x(), y, -0.5 * box_size_m.z()};
}

GraphDescription make_default_description(const Settings& s) {
  GraphDescription d;
  d.nodes = {"REST", "SS_RIGHT", "SS_LEFT", "DS", "QS"};
  d.edges = {
      {"REST", "SS_RIGHT", s.lift_s},     {"REST", "SS_LEFT", s.lift_s},
      {"SS_RIGHT", "DS", s.ss_to_ds_s},   {"DS", "SS_LEFT", s.ds_to_ss_s},
      {"SS_LEFT", "DS", s.ss_to_ds_s},    {"DS", "SS_RIGHT", s.ds_to_ss_s},
      {"SS_RIGHT", "QS", s.ss_to_qs_s},   {"QS", "SS_LEFT", s.qs_to_ss_s},
      {"SS_LEFT", "QS", s.ss_to_qs_s},    {"QS", "SS_RIGHT", s.qs_to_ss_s},
      {"DS", "QS", s.ds_to_qs_s},         {"QS", "DS", s.qs_to_ds_s},
      {"DS", "REST", s.ds_to_rest_s},     {"QS", "REST", s.qs_to_rest_s},
  };
  return d;
}

GaitGraph::GaitGraph(Settings settings) : GaitGraph(settings, make_default_description(settings)) {}

GaitGraph::GaitGraph(Settings settings, const GraphDescription& description)
    : settings_(std::move(settings)) {
  settings_.validate();
  add_nodes(description.nodes);
  out_.resize(nodes_.size());
  for (const EdgeSpec& spec : description.edges) add_edge(spec);
  check_reachable();
  check_walkable();
}

void GaitGraph::add_nodes(const std::vector<std::string>& names) {
  index_of_.fill(-1);
  for (const std::string& name : names) {
    const NodeKind kind = node_kind_from_string(name);
    if (index_of_[static_cast<int>(kind)] >= 0) {
      throw_invalid_argument(kGraph, "node '" + name + "' is listed twice", "list each node once");
    }
    index_of_[static_cast<int>(kind)] = static_cast<int>(nodes_.size());
    nodes_.push_back(make_node(kind, settings_));
  }
  if (node_index(NodeKind::kRest) < 0) {
    throw_invalid_argument(kGraph, "no REST node",
                           "a walk starts and ends in REST: add \"REST\" to the nodes");
  }
}

void GaitGraph::add_edge(const EdgeSpec& spec) {
  const std::string label = "edge " + spec.from_node + " -> " + spec.to_node;
  const NodeKind from = node_kind_from_string(spec.from_node);
  const NodeKind to = node_kind_from_string(spec.to_node);
  Edge e;
  e.from_node = node_index(from);
  e.to_node = node_index(to);
  if (e.from_node < 0 || e.to_node < 0) {
    throw_invalid_argument(kGraph, label + " uses a node that is not in the node list",
                           "add the node to GraphDescription.nodes or drop the edge");
  }
  if (!is_gait_transition(from, to)) {
    throw_invalid_argument(kGraph, label + " is not a gait transition",
                           "edges are REST->SS_*, SS_*->DS|QS, DS|QS->SS_*, DS<->QS, DS|QS->REST");
  }
  if (!(std::isfinite(spec.duration_s) && spec.duration_s > 0.0)) {
    throw_invalid_argument(kGraph, label + " has duration " + to_text(spec.duration_s) + " s",
                           "durations must be finite and > 0");
  }
  if (!(std::isfinite(spec.extra_weight) && spec.extra_weight >= 0.0)) {
    throw_invalid_argument(kGraph, label + " has extra_weight " + to_text(spec.extra_weight),
                           "extra weights must be finite and >= 0");
  }
  for (int other : out_[e.from_node]) {
    if (edges_[other].to_node == e.to_node) {
      throw_invalid_argument(kGraph, label + " is listed twice", "list each edge once");
    }
  }
  const double theta = settings_.swing_yaw_rad();
  e.duration_s = spec.duration_s;
  e.extra_weight = spec.extra_weight;
  e.mode = is_mode_node(to) ? mode_of(to) : mode_of(from);
  e.is_step = is_ss(from);
  e.is_switching = is_mode_node(from) && is_mode_node(to);
  if (e.is_step) e.yaw_change_rad = from == NodeKind::kSsRight ? -theta : theta;
  Eigen::Vector3d dx = nodes_[e.to_node].key_euler - nodes_[e.from_node].key_euler;
  dx.z() += e.yaw_change_rad;
  e.state_cost = dx.squaredNorm();
  e.enabled = !((settings_.policy == Policy::kDsOnly && e.mode == Mode::kQs) ||
                (settings_.policy == Policy::kQsOnly && e.mode == Mode::kDs));
  out_[e.from_node].push_back(static_cast<int>(edges_.size()));
  edges_.push_back(e);
}

void GaitGraph::check_reachable() const {
  // Every node reachable from REST (ignoring alternation).
  std::vector<bool> seen(nodes_.size(), false);
  std::vector<int> stack{node_index(NodeKind::kRest)};
  seen[stack.back()] = true;
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    for (int e : out_[n]) {
      if (!seen[edges_[e].to_node]) {
        seen[edges_[e].to_node] = true;
        stack.push_back(edges_[e].to_node);
      }
    }
  }
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (!seen[i]) {
      const std::string node = to_string(nodes_[i].kind);
      throw_invalid_argument(kGraph, "node " + node + " is unreachable from REST",
                             "add an edge into it (e.g. SS_RIGHT -> " + node +
                                 ") or drop the node");
    }
  }
}

bool GaitGraph::has_edge(NodeKind a, NodeKind b) const noexcept {
  const int ia = node_index(a), ib = node_index(b);
  if (ia < 0 || ib < 0) return false;
  for (int e : out_[ia]) {
    if (edges_[e].to_node == ib) return true;
  }
  return false;
}

void GaitGraph::check_walkable() const {
  // A walk starts on the right foot, each mode present has its loop and an end, and the policy
  // has its mode.
  if (node_index(NodeKind::kSsRight) < 0) {
    throw_invalid_argument(kGraph, "no SS_RIGHT node",
                           "walks start on the right foot: add SS_RIGHT");
  }
  if (!has_edge(NodeKind::kRest, NodeKind::kSsRight)) {
    throw_invalid_argument(kGraph, "no edge REST -> SS_RIGHT",
                           "walks start by lifting onto the right foot");
  }
  int modes_present = 0;
  for (NodeKind m : {NodeKind::kDs, NodeKind::kQs}) {
    if (node_index(m) < 0) continue;
    ++modes_present;
    const std::string name = to_string(m);
    const std::pair<NodeKind, NodeKind> cycle[] = {{NodeKind::kSsRight, m},
                                                   {m, NodeKind::kSsLeft},
                                                   {NodeKind::kSsLeft, m},
                                                   {m, NodeKind::kSsRight}};
    for (const auto& [a, b] : cycle) {
      if (!has_edge(a, b)) {
        throw_invalid_argument(kGraph,
                               "mode " + name + " has no cycle: edge " + to_string(a) + " -> " +
                                   to_string(b) + " is missing",
                               "a mode's loop is SS_RIGHT -> " + name + " -> SS_LEFT -> " + name +
                                   " -> SS_RIGHT");
      }
    }
    if (!has_edge(m, NodeKind::kRest)) {
      throw_invalid_argument(kGraph,
                             "mode " + name + " cannot end the walk: no edge " + name + " -> REST",
                             "add " + name + " -> REST");
    }
  }
  if (modes_present == 0) {
    throw_invalid_argument(kGraph, "no DS or QS node", "add DS and/or QS with their loops");
  }
  if (settings_.policy == Policy::kDsOnly && node_index(NodeKind::kDs) < 0) {
    throw_invalid_argument(kGraph, "policy 'ds' without a DS node",
                           "add the DS loop or use policy graph/qs");
  }
  if (settings_.policy == Policy::kQsOnly && node_index(NodeKind::kQs) < 0) {
    throw_invalid_argument(kGraph, "policy 'qs' without a QS node",
                           "add the QS loop or use policy graph/ds");
  }
}

double GaitGraph::edge_weight(int edge, bool disturbed, const CostWeights& w) const noexcept {
  const Edge& e = edges_[edge];
  double dst = 0.0;
  if (disturbed) {
    dst = e.mode == Mode::kDs   ? settings_.delta_ds
          : e.mode == Mode::kQs ? settings_.delta_qs
                                : 0.0;
  }
  return w.alpha_g * e.state_cost + w.beta_g * e.duration_s + w.gamma_g * dst + e.extra_weight;
}

double GaitGraph::path_cost(const Path& path, bool disturbed, const CostWeights& w) const noexcept {
  double c = 0.0;
  for (int i = 0; i < path.size; ++i) c += edge_weight(path.edges[i], disturbed, w);
  return c;
}

bool GaitGraph::admissible(int edge, const SearchState& s) const noexcept {
  const Edge& e = edges_[edge];
  if (!e.enabled || e.from_node != s.node) return false;
  const NodeKind to = nodes_[e.to_node].kind;
  if (is_ss(to)) return s.steps_remaining > 0 && foot_of(to) == s.next_foot;
  if (to == NodeKind::kRest) return s.steps_remaining == 0;
  return true;  // SS -> DS/QS (a step: an SS node is only reached with steps left) and DS <-> QS
}

SearchState GaitGraph::advance(const SearchState& s, int edge) const noexcept {
  const Edge& e = edges_[edge];
  SearchState next = s;
  next.node = e.to_node;
  if (e.is_step) {
    next.next_foot = other(foot_of(nodes_[e.from_node].kind));
    next.steps_remaining = s.steps_remaining > 0 ? s.steps_remaining - 1 : 0;
  }
  return next;
}

void GaitGraph::search(const SearchState& s, int principal, bool last_switching, Path& current,
                       double cost, Path& best, bool disturbed, const CostWeights& w,
                       int* count) const noexcept {
  const bool at_rest_end = current.size > 0 && nodes_[s.node].kind == NodeKind::kRest;
  if (principal == settings_.horizon_edges || at_rest_end) {
    if (count != nullptr) ++*count;
    if (cost < best.cost - 1e-12) {
      best = current;
      best.cost = cost;
    }
    return;
  }
  for (int e : out_[s.node]) {
    if (!admissible(e, s)) continue;
    const bool switching = edges_[e].is_switching;
    if (switching && last_switching) continue;
    if (current.size >= kMaxPathEdges) continue;
    current.edges[current.size++] = e;
    search(advance(s, e), principal + (switching ? 0 : 1), switching, current,
           cost + edge_weight(e, disturbed, w), best, disturbed, w, count);
    --current.size;
  }
}

Path GaitGraph::best_path(const SearchState& s, bool disturbed, const CostWeights& w) const
    noexcept {
  Path best;
  if (s.node < 0 || s.node >= static_cast<int>(nodes_.size())) return best;
  Path current;
  search(s, 0, false, current, 0.0, best, disturbed, w, nullptr);
  return best;
}

int GaitGraph::count_candidates(const SearchState& s) const noexcept {
  if (s.node < 0 || s.node >= static_cast<int>(nodes_.size())) return 0;
  Path best, current;
  int count = 0;
  search(s, 0, false, current, 0.0, best, false, settings_.weights, &count);
  return count;
}

}  // namespace pivot::graph
