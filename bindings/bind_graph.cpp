// Python bindings of pivot::graph's graph (no logic: argument conversion, shape checks, list
// building): the enums, the settings and the description, the nodes, edges and paths, GaitGraph.
// The walk (Walker and its records) is in bind_graph_walker.cpp.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <string>
#include <utility>
#include <vector>

#include "pivot/graph/gait_graph.hpp"
#include "pivot/graph/walker.hpp"
#include "shape_checks.hpp"

namespace pivot::bindings {

void bind_graph_walker(py::module_& m);  // bind_graph_walker.cpp

namespace {

using namespace pivot::graph;

// A node given as an index, a NodeKind or a name.
int node_arg(const GaitGraph& g, const py::object& node) {
  int index = -1;
  if (py::isinstance<py::str>(node)) {
    index = g.node_index(node_kind_from_string(node.cast<std::string>()));
  } else if (py::isinstance<NodeKind>(node)) {
    index = g.node_index(node.cast<NodeKind>());
  } else {
    index = node.cast<int>();
  }
  if (index < 0 || index >= static_cast<int>(g.nodes().size())) {
    throw py::value_error("node: " + py::repr(node).cast<std::string>() +
                          " is not a node of this graph");
  }
  return index;
}

std::vector<int> path_edges(const Path& p) { return {p.edges.begin(), p.edges.begin() + p.size}; }

Path path_from(const GaitGraph& g, const std::vector<int>& edges) {
  Path p;
  if (edges.size() > p.edges.size()) throw py::value_error("path: too many edges");
  for (int e : edges) {
    if (e < 0 || e >= static_cast<int>(g.edges().size())) {
      throw py::value_error("path: edge index " + std::to_string(e) + " out of range");
    }
    p.edges[p.size++] = e;
  }
  return p;
}

/// The enums, their names, the feet's vertices.
void bind_graph_enums(py::module_& m) {
  py::enum_<NodeKind>(m, "NodeKind", "The gait graph's nodes")
      .value("rest", NodeKind::kRest)
      .value("ss_right", NodeKind::kSsRight)
      .value("ss_left", NodeKind::kSsLeft)
      .value("ds", NodeKind::kDs)
      .value("qs", NodeKind::kQs);
  py::enum_<Mode>(m, "Mode", "Gait mode of an edge")
      .value("none", Mode::kNone)
      .value("ds", Mode::kDs)
      .value("qs", Mode::kQs);
  py::enum_<Foot>(m, "Foot").value("right", Foot::kRight).value("left", Foot::kLeft);
  py::enum_<Policy>(m, "Policy", "walk.policy: graph | ds | qs")
      .value("graph", Policy::kGraph)
      .value("ds_only", Policy::kDsOnly)
      .value("qs_only", Policy::kQsOnly);
  py::enum_<Cause>(m, "Cause", "What triggered a detection or a mode switch")
      .value("none", Cause::kNone)
      .value("vision", Cause::kVision)
      .value("force", Cause::kForce)
      .value("weights", Cause::kWeights)
      .value("solver", Cause::kSolver);
  py::enum_<Status>(m, "Status", "Outcome of Walker.update / sample_reference")
      .value("ok", Status::kOk)
      .value("done", Status::kDone)
      .value("not_started", Status::kNotStarted)
      .value("bad_input", Status::kBadInput)
      .value("no_path", Status::kNoPath);

  m.def("to_string", py::overload_cast<NodeKind>(&to_string), py::arg("value"));
  m.def("to_string", py::overload_cast<Mode>(&to_string), py::arg("value"));
  m.def("to_string", py::overload_cast<Foot>(&to_string), py::arg("value"));
  m.def("to_string", py::overload_cast<Policy>(&to_string), py::arg("value"));
  m.def("to_string", py::overload_cast<Cause>(&to_string), py::arg("value"));
  m.def("to_string", py::overload_cast<Status>(&to_string), py::arg("value"));
  m.def("node_kind_from_string", &node_kind_from_string, py::arg("name"));
  m.def("policy_from_string", &policy_from_string, py::arg("name"), "'graph' | 'ds' | 'qs'");
  m.attr("RIGHT_FOOT_VERTEX") = kRightFootVertex;
  m.attr("LEFT_FOOT_VERTEX") = kLeftFootVertex;
  m.attr("MAX_HORIZON_EDGES") = kMaxHorizonEdges;
}

/// CostWeights, Settings, EdgeSpec, GraphDescription.
void bind_graph_settings(py::module_& m) {
  py::class_<CostWeights>(m, "CostWeights", "J_path = alpha_g J_s + beta_g J_t + gamma_g J_dst")
      .def(py::init([](double a, double b, double g) { return CostWeights{a, b, g}; }),
           py::arg("alpha_g") = 1.0, py::arg("beta_g") = 1.0, py::arg("gamma_g") = 1.0)
      .def_readwrite("alpha_g", &CostWeights::alpha_g)
      .def_readwrite("beta_g", &CostWeights::beta_g)
      .def_readwrite("gamma_g", &CostWeights::gamma_g)
      .def("__repr__", [](const CostWeights& w) {
        return "CostWeights(alpha_g=" + std::to_string(w.alpha_g) +
               ", beta_g=" + std::to_string(w.beta_g) + ", gamma_g=" + std::to_string(w.gamma_g) +
               ")";
      });

  py::class_<Settings>(m, "Settings", "Graph and walk settings (validated by GaitGraph)")
      .def(py::init<>())
      .def_property(
          "box_size_m", [](const Settings& s) { return s.box_size_m; },
          [](Settings& s, const DoubleArray& v) { s.box_size_m = to_vec3(v, "box_size_m"); })
      .def_readwrite("step_length_m", &Settings::step_length_m)
      .def_readwrite("pitch_ds_rad", &Settings::pitch_ds_rad)
      .def_readwrite("pitch_ss_rad", &Settings::pitch_ss_rad)
      .def_readwrite("roll_ss_rad", &Settings::roll_ss_rad)
      .def_readwrite("lift_s", &Settings::lift_s)
      .def_readwrite("ss_to_ds_s", &Settings::ss_to_ds_s)
      .def_readwrite("ds_to_ss_s", &Settings::ds_to_ss_s)
      .def_readwrite("ss_to_qs_s", &Settings::ss_to_qs_s)
      .def_readwrite("qs_to_ss_s", &Settings::qs_to_ss_s)
      .def_readwrite("ds_to_qs_s", &Settings::ds_to_qs_s)
      .def_readwrite("qs_to_ds_s", &Settings::qs_to_ds_s)
      .def_readwrite("ds_to_rest_s", &Settings::ds_to_rest_s)
      .def_readwrite("qs_to_rest_s", &Settings::qs_to_rest_s)
      .def_readwrite("weights", &Settings::weights)
      .def_readwrite("delta_ds", &Settings::delta_ds)
      .def_readwrite("delta_qs", &Settings::delta_qs)
      .def_readwrite("horizon_edges", &Settings::horizon_edges)
      .def_property(
          "euler_jump_threshold_rad", [](const Settings& s) { return s.euler_jump_threshold_rad; },
          [](Settings& s, const DoubleArray& v) {
            s.euler_jump_threshold_rad = to_vec3(v, "euler_jump_threshold_rad");
          })
      .def_readwrite("force_jump_threshold_n", &Settings::force_jump_threshold_n)
      .def_readwrite("detect_disturbances", &Settings::detect_disturbances)
      .def_readwrite("detection_start_delay_s", &Settings::detection_start_delay_s)
      .def_readwrite("retarget_on_disturbance", &Settings::retarget_on_disturbance)
      .def_readwrite("hold_on_disturbance", &Settings::hold_on_disturbance)
      .def_readwrite("reaim_held_step", &Settings::reaim_held_step)
      .def_readwrite("hold_min_s", &Settings::hold_min_s)
      .def_readwrite("hold_max_s", &Settings::hold_max_s)
      .def_readwrite("policy", &Settings::policy)
      .def_readwrite("max_steps", &Settings::max_steps)
      .def("validate", &Settings::validate, "Raises ValueError naming an invalid field")
      .def("swing_yaw_rad", &Settings::swing_yaw_rad, "theta = asin(step_length / w)")
      .def("foot_body", &Settings::foot_body, py::arg("foot"));

  py::class_<EdgeSpec>(m, "EdgeSpec", "An edge by node names")
      .def(py::init([](std::string from_node, std::string to_node, double duration_s,
                       double extra_weight) {
             return EdgeSpec{std::move(from_node), std::move(to_node), duration_s, extra_weight};
           }),
           py::arg("from_node"), py::arg("to_node"), py::arg("duration_s"),
           py::arg("extra_weight") = 0.0)
      .def_readwrite("from_node", &EdgeSpec::from_node)
      .def_readwrite("to_node", &EdgeSpec::to_node)
      .def_readwrite("duration_s", &EdgeSpec::duration_s)
      .def_readwrite("extra_weight", &EdgeSpec::extra_weight)
      .def("__repr__", [](const EdgeSpec& e) {
        return "EdgeSpec('" + e.from_node + "' -> '" + e.to_node +
               "', duration_s=" + std::to_string(e.duration_s) + ")";
      });

  py::class_<GraphDescription>(m, "GraphDescription", "Node names and edges")
      .def(py::init([](std::vector<std::string> nodes, std::vector<EdgeSpec> edges) {
             return GraphDescription{std::move(nodes), std::move(edges)};
           }),
           py::arg("nodes"), py::arg("edges"))
      .def_readwrite("nodes", &GraphDescription::nodes)
      .def_readwrite("edges", &GraphDescription::edges);
  m.def("make_default_description", &make_default_description, py::arg("settings"),
        "Both loops, DS <-> QS, REST -> SS_*, DS/QS -> REST; durations from settings");
}

/// Node, Edge, SearchState, Path and the graph itself.
void bind_gait_graph(py::module_& m) {
  py::class_<Node>(m, "Node", "Support state and key pose (relative to the support foot)")
      .def_readonly("kind", &Node::kind)
      .def_property_readonly("name", [](const Node& n) { return std::string(to_string(n.kind)); })
      .def_readonly("support", &Node::support)
      .def_readonly("mode", &Node::mode)
      .def_readonly("key_euler", &Node::key_euler)
      .def_readonly("support_vertex", &Node::support_vertex);

  py::class_<Edge>(m, "Edge", "An edge between node indices")
      .def_readonly("from_node", &Edge::from_node)
      .def_readonly("to_node", &Edge::to_node)
      .def_readonly("duration_s", &Edge::duration_s)
      .def_readonly("extra_weight", &Edge::extra_weight)
      .def_readonly("mode", &Edge::mode)
      .def_readonly("is_step", &Edge::is_step)
      .def_readonly("is_switching", &Edge::is_switching)
      .def_readonly("enabled", &Edge::enabled)
      .def_readonly("yaw_change_rad", &Edge::yaw_change_rad)
      .def_readonly("state_cost", &Edge::state_cost);

  py::class_<SearchState>(m, "SearchState", "Search start: node index, next SS foot, steps left")
      .def(py::init([](int node, Foot next_foot, int steps_remaining) {
             return SearchState{node, next_foot, steps_remaining};
           }),
           py::arg("node"), py::arg("next_foot") = Foot::kRight, py::arg("steps_remaining") = 4)
      .def_readwrite("node", &SearchState::node)
      .def_readwrite("next_foot", &SearchState::next_foot)
      .def_readwrite("steps_remaining", &SearchState::steps_remaining);

  py::class_<Path>(m, "Path", "A candidate path: edge indices and J_path")
      .def_property_readonly("edges", &path_edges)
      .def_readonly("cost", &Path::cost)
      .def("__len__", [](const Path& p) { return p.size; });

  py::class_<GaitGraph>(m, "GaitGraph", "The gait graph (the paper's Section IV), validated")
      .def(py::init<Settings>(), py::arg("settings"))
      .def(py::init<Settings, const GraphDescription&>(), py::arg("settings"),
           py::arg("description"))
      .def_property_readonly("settings", &GaitGraph::settings, py::return_value_policy::copy)
      .def_property_readonly("nodes", &GaitGraph::nodes)
      .def_property_readonly("edges", &GaitGraph::edges)
      .def(
          "node_index", [](const GaitGraph& g, NodeKind k) { return g.node_index(k); },
          py::arg("kind"), "Index in nodes, or -1")
      .def(
          "out_edges", [](const GaitGraph& g, const py::object& n) {
            return g.out_edges(node_arg(g, n));
          },
          py::arg("node"))
      .def(
          "edge_weight",
          [](const GaitGraph& g, int e, bool disturbed, const py::object& w) {
            if (e < 0 || e >= static_cast<int>(g.edges().size())) {
              throw py::value_error("edge: index " + std::to_string(e) + " out of range");
            }
            return g.edge_weight(e, disturbed,
                                 w.is_none() ? g.settings().weights : w.cast<CostWeights>());
          },
          py::arg("edge"), py::arg("disturbed") = false, py::arg("weights") = py::none(),
          "alpha_g |dx|^2 + beta_g t + gamma_g delta [disturbed] + extra_weight")
      .def(
          "best_path",
          [](const GaitGraph& g, const py::object& node, Foot next_foot, int steps_remaining,
             bool disturbed, const py::object& w) {
            const SearchState s{node_arg(g, node), next_foot, steps_remaining};
            return g.best_path(s, disturbed,
                               w.is_none() ? g.settings().weights : w.cast<CostWeights>());
          },
          py::arg("node"), py::arg("next_foot") = Foot::kRight, py::arg("steps_remaining") = 4,
          py::arg("disturbed") = false, py::arg("weights") = py::none(),
          "Lowest-cost path from node (index, NodeKind or name); empty if none")
      .def(
          "path_cost",
          [](const GaitGraph& g, const std::vector<int>& edges, bool disturbed,
             const py::object& w) {
            return g.path_cost(path_from(g, edges), disturbed,
                               w.is_none() ? g.settings().weights : w.cast<CostWeights>());
          },
          py::arg("edges"), py::arg("disturbed") = false, py::arg("weights") = py::none())
      .def(
          "count_candidates",
          [](const GaitGraph& g, const py::object& node, Foot next_foot, int steps_remaining) {
            return g.count_candidates(SearchState{node_arg(g, node), next_foot, steps_remaining});
          },
          py::arg("node"), py::arg("next_foot") = Foot::kRight, py::arg("steps_remaining") = 4);
}

}  // namespace

void bind_graph(py::module_& m) {
  bind_graph_enums(m);
  bind_graph_settings(m);
  bind_gait_graph(m);
  bind_graph_walker(m);
}

}  // namespace pivot::bindings
