#pragma once
// The gait graph: the paper's Section IV. Nodes are support states with key poses (relative to
// the support foot and the accumulated heading), edges are motions with a duration t_i and a
// weight; the outer DS loop SS_R → DS → SS_L → DS → SS_R, the inner QS loop
// SS_R → QS → SS_L → QS → SS_R, switching edges between them, and REST for the start and the end.
// The graph is immutable after construction (validated once); the search allocates nothing.
//
// Geometry (docs/api-contract.md, "Walking"): the box walks along its body +x; the hind edge is
// the bottom edge at x = -size_x/2; right foot = vertex 0 (-x/2, -y/2, -z/2), left foot =
// vertex 2 (-x/2, +y/2, -z/2) of model::ConvexPolyhedron::make_box. Euler [roll, pitch, yaw],
// R = Rz(yaw) Ry(pitch) Rx(roll). Signs (checked in tests against the vertex heights):
//   front lifted about the hind edge  ⇔ pitch < 0  (z of a body point (x, 0, 0) is -x sin(pitch))
//   left foot lifted, standing right  ⇔ roll > 0   (z of (0, y, 0) is y cos(pitch) sin(roll))
//   left foot swings forward about the right foot ⇔ yaw decreases (−θ); and +θ about the left.

#include <Eigen/Core>
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "pivot/model/paper_box.hpp"
#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::graph {

/// The five nodes. Their names (to_string) are the ones a GraphDescription uses.
enum class NodeKind { kRest = 0, kSsRight = 1, kSsLeft = 2, kDs = 3, kQs = 4 };
inline constexpr int kNumNodeKinds = 5;

/// Gait mode of an edge: the DS (outer) or QS (inner) loop; kNone for the lift out of REST.
enum class Mode { kNone = 0, kDs, kQs };
enum class Foot { kRight = 0, kLeft = 1 };
/// walk.policy: the real search, or the search restricted to one mode's edges.
enum class Policy { kGraph = 0, kDsOnly, kQsOnly };

inline constexpr int kRightFootVertex = 0;  ///< make_box vertex (-x/2, -y/2, -z/2)
inline constexpr int kLeftFootVertex = 2;   ///< make_box vertex (-x/2, +y/2, -z/2)
inline constexpr int kMaxHorizonEdges = 8;  ///< upper bound of Settings::horizon_edges
/// A candidate path has at most n principal edges plus one switching edge before each.
inline constexpr int kMaxPathEdges = 2 * kMaxHorizonEdges;

const char* to_string(NodeKind kind) noexcept;  ///< "REST", "SS_RIGHT", "SS_LEFT", "DS", "QS"
const char* to_string(Mode mode) noexcept;      ///< "none", "DS", "QS"
const char* to_string(Foot foot) noexcept;      ///< "right", "left"
const char* to_string(Policy policy) noexcept;  ///< "graph", "ds", "qs"
/// Throws std::invalid_argument naming the valid names.
NodeKind node_kind_from_string(const std::string& name);
Policy policy_from_string(const std::string& name);  ///< "graph" | "ds" | "qs"
inline Foot other(Foot f) noexcept { return f == Foot::kRight ? Foot::kLeft : Foot::kRight; }
inline int foot_vertex(Foot f) noexcept {
  return f == Foot::kRight ? kRightFootVertex : kLeftFootVertex;
}

/// The weights of J_path = α_g J_s + β_g J_t + γ_g J_dst (eq. cost of path).
struct CostWeights {
  double alpha_g = 1.0;  ///< state term J_s (1/rad²)
  double beta_g = 1.0;   ///< time term J_t (1/s)
  double gamma_g = 1.0;  ///< disturbance term J_dst
};

/// Configuration of the graph and the walk. Plain data; validate() before use (GaitGraph does).
/// The defaults are the paper's configuration (python/pivotcpp/configs/paper.toml: [box],
/// [gait], [graph], [detection]; docs/configuration.md).
struct Settings {
  Eigen::Vector3d box_size_m{model::kPaperBox.size_m()};  ///< hind edge width w = box_size_m.y()
  double step_length_m = 0.085;  ///< swinging foot's advance per step: θ = asin(step / w)

  // Key poses (magnitudes, rad). DS: front lifted by pitch_ds about the hind edge. SS on a foot:
  // front lifted by pitch_ss and the other foot lifted by roll_ss. QS and REST: flat.
  double pitch_ds_rad = model::deg_to_rad(10.0);
  double pitch_ss_rad = model::deg_to_rad(4.0);
  double roll_ss_rad = model::deg_to_rad(6.0);

  // Edge durations t_i (s); the DS ones shorter than the QS ones (Sec. IV-B).
  double lift_s = 0.4;         ///< REST → SS (lift one foot and the front)
  double ss_to_ds_s = 0.5;     ///< SS → DS: yaw swing, land on the hind edge
  double ds_to_ss_s = 0.3;     ///< DS → SS: lift the other foot
  double ss_to_qs_s = 1.6;     ///< SS → QS: yaw swing, land flat
  double qs_to_ss_s = 1.4;     ///< QS → SS: lift a foot and the front
  double ds_to_qs_s = 0.6;     ///< DS → QS: set the front down (switching)
  double qs_to_ds_s = 0.6;     ///< QS → DS: lift the front (switching)
  double ds_to_rest_s = 0.4;   ///< DS → REST: set the front down at the end
  double qs_to_rest_s = 0.4;   ///< QS → REST: settle

  CostWeights weights{};
  double delta_ds = 10.0;  ///< J_dst per DS-mode edge once disturbed; must exceed delta_qs
  double delta_qs = 1.0;   ///< J_dst per QS-mode edge once disturbed
  int horizon_edges = 4;   ///< n: principal edges per candidate path (1..kMaxHorizonEdges)

  // Disturbance detection between successive samples (eqs. euler diff / force diff).
  /// Ψ_thr per component (2°).
  Eigen::Vector3d euler_jump_threshold_rad{Eigen::Vector3d::Constant(model::deg_to_rad(2.0))};
  /// f_thr on |f_i,cur − f_i,pre| (either hand): a QS landing gives up to 8.5 N between samples.
  double force_jump_threshold_n = 10.0;
  bool detect_disturbances = true;
  /// Detections are ignored for this long after start(): the hands' first squeeze (0 → 30 N
  /// between two samples) is no disturbance.
  double detection_start_delay_s = 0.5;
  /// On a detection during an SS → DS/QS edge, re-aim that edge at the new best node (smoothly,
  /// from the current reference state) instead of waiting for the next node. Not for
  /// Cause::kSolver (the controller's QP failed): that re-plan waits for the next node.
  /// Off by default: in the Monte Carlo sweep (docs/reliability.md) a swing re-aimed at QS
  /// dragged or slipped far more often than the same swing landed in DS (4/32 against 19/28
  /// successes of the swing-detected trials); detections during a lift are unaffected.
  bool retarget_on_disturbance = false;
  /// The paper's "the robot will stop its motion and wait" (Sec. IV-C): on the detection that
  /// latches J_dst (not Cause::kSolver) the walker holds the reference where it is, whatever the
  /// policy (stopping is the controller's answer to a disturbance, not the gait switch's),
  /// at rest, for at least hold_min_s, until Walker::release_hold and at most hold_max_s; then
  /// the edge in progress runs on from there (Walker::hold). A push is then met by hands that
  /// stand still instead of sweeping a foot it pressed onto the table across it.
  bool hold_on_disturbance = true;
  /// A step held on a detection lands where the disturbed plan would (Walker::hold): for the
  /// switching controller a DS landing becomes a QS one. Unlike retarget_on_disturbance the
  /// swing is re-aimed at rest, after the hold, not while the disturbance acts. A policy that
  /// allows one mode only never changes its landing.
  bool reaim_held_step = true;
  double hold_min_s = 0.3;
  double hold_max_s = 1.5;

  Policy policy = Policy::kGraph;
  int max_steps = 64;  ///< capacity of the step / event logs (preallocated)

  /// Throws std::invalid_argument naming the field, its value and the allowed range.
  void validate() const;
  /// θ = asin(step_length / w).
  double swing_yaw_rad() const noexcept;
  /// The foot's body-frame position (CoM origin).
  Eigen::Vector3d foot_body(Foot foot) const noexcept;
};

/// An edge by node names, as configured (from Python or the scenario config).
struct EdgeSpec {
  std::string from_node;
  std::string to_node;
  double duration_s = 0.0;
  double extra_weight = 0.0;  ///< added to the edge's weight (>= 0; a designer's bias)
};

/// Which nodes exist and how they are connected.
struct GraphDescription {
  std::vector<std::string> nodes;
  std::vector<EdgeSpec> edges;
};

/// All five nodes, both loops, the switching edges DS ↔ QS, REST → SS_RIGHT, SS_LEFT and
/// DS/QS → REST; durations from settings.
GraphDescription make_default_description(const Settings& settings);

/// A node: support state and key pose relative to its support foot and the current heading.
struct Node {
  NodeKind kind{NodeKind::kRest};
  model::SupportState support{model::SupportState::kQS};
  Mode mode{Mode::kNone};  ///< kDs for DS, kQs for QS, kNone for SS and REST
  Eigen::Vector3d key_euler{Eigen::Vector3d::Zero()};  ///< [roll, pitch, 0]
  int support_vertex{-1};  ///< SS: the foot's vertex; otherwise -1 (DS: hind edge, QS: face)
};

/// An edge between node indices.
struct Edge {
  int from_node{-1};
  int to_node{-1};
  double duration_s{0.0};
  double extra_weight{0.0};
  /// DS or QS: the mode of `to` if it is DS/QS, else of `from`; kNone for REST → SS.
  Mode mode{Mode::kNone};
  bool is_step{false};       ///< SS → DS/QS: the yaw swing about the standing foot
  bool is_switching{false};  ///< DS ↔ QS: no progress, does not count towards n
  bool enabled{true};        ///< false if the policy excludes its mode
  double yaw_change_rad{0.0};  ///< −θ from SS_RIGHT, +θ from SS_LEFT, 0 otherwise
  double state_cost{0.0};      ///< ‖x_to − x_from‖² on [roll, pitch, yaw] (eq. cost of step)
};

/// Where a search starts: a node, the foot of the next single support (feet alternate) and the
/// steps still to take (X → SS needs > 0, X → REST needs 0).
struct SearchState {
  int node{-1};
  Foot next_foot{Foot::kRight};
  int steps_remaining{0};
};

/// A candidate path: edge indices in order, and its J_path.
struct Path {
  std::array<int, kMaxPathEdges> edges{};
  int size{0};
  double cost{std::numeric_limits<double>::infinity()};
  bool empty() const noexcept { return size == 0; }
};

class GaitGraph {
 public:
  /// Validates settings and description: known unique node names, REST present, edges that are
  /// gait transitions (REST→SS, SS→DS/QS, DS/QS→SS, DS↔QS, DS/QS→REST) with finite positive
  /// durations, every node reachable from REST, each present mode with its full cycle and an
  /// edge to REST, the policy's mode present. Throws std::invalid_argument with the reason.
  GaitGraph(Settings settings, const GraphDescription& description);
  /// The default description (make_default_description).
  explicit GaitGraph(Settings settings);

  const Settings& settings() const noexcept { return settings_; }
  const std::vector<Node>& nodes() const noexcept { return nodes_; }
  const std::vector<Edge>& edges() const noexcept { return edges_; }
  /// Index of a node in nodes(), or -1 if the description has no such node.
  int node_index(NodeKind kind) const noexcept { return index_of_[static_cast<int>(kind)]; }
  /// Outgoing edge indices of a node (enabled or not), in description order.
  const std::vector<int>& out_edges(int node) const noexcept { return out_[node]; }

  /// The edge's weight: α_g ‖Δx‖² + β_g t_i + γ_g δ_mode [disturbed] + extra_weight.
  double edge_weight(int edge, bool disturbed, const CostWeights& w) const noexcept;
  /// J_path of the edges in `path` (recomputed).
  double path_cost(const Path& path, bool disturbed, const CostWeights& w) const noexcept;
  /// May the edge be taken from `s`? (enabled, leaves s.node, alternation, steps remaining).
  bool admissible(int edge, const SearchState& s) const noexcept;
  /// The state after taking an admissible edge.
  SearchState advance(const SearchState& s, int edge) const noexcept;
  /// The lowest-cost admissible path from s: n principal edges (switching edges DS ↔ QS are
  /// extra and never two in a row) or fewer if it reaches REST; ties go to the first found in
  /// description order. Empty (cost = inf) if none exists. Allocates nothing.
  Path best_path(const SearchState& s, bool disturbed, const CostWeights& w) const noexcept;
  /// The number of paths best_path compares (for tests and the docs).
  int count_candidates(const SearchState& s) const noexcept;

 private:
  // Construction, in order; each throws std::invalid_argument naming what is wrong.
  void add_nodes(const std::vector<std::string>& names);
  void add_edge(const EdgeSpec& spec);
  void check_reachable() const;  // every node from REST
  void check_walkable() const;   // a start, each mode's loop and end, the policy's mode
  bool has_edge(NodeKind from, NodeKind to) const noexcept;
  void search(const SearchState& s, int principal, bool last_switching, Path& current,
              double cost, Path& best, bool disturbed, const CostWeights& w, int* count) const
      noexcept;

  Settings settings_;
  std::vector<Node> nodes_;
  std::vector<Edge> edges_;
  std::vector<std::vector<int>> out_;
  std::array<int, kNumNodeKinds> index_of_{};
};

}  // namespace pivot::graph
