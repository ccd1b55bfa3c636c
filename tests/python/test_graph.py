"""pivotcpp._core.graph bindings: settings and validation (ValueError with the reason), the search
against the weights and a disturbance, a walk's footprints and rest pose, the reference over the
horizon (shape, continuity, omega = W^-1 euler_rate), detection from measured forces, and the PNG
picture of the graph."""

import math

import numpy as np
import pytest

from pivotcpp import model
from pivotcpp._core import graph
from pivotcpp.graph_plot import describe, draw_graph, node_names

BOX_START = np.array([0.5, 0.1, 0.9])  # flat on a 0.8 m table


def first_step_mode(g, path):
    return next(g.edges[e].mode for e in path.edges if g.edges[e].is_step)


def test_defaults_and_settings_validation():
    s = graph.Settings()
    assert s.horizon_edges == 4
    assert s.delta_ds > s.delta_qs
    assert math.isclose(s.swing_yaw_rad(), math.asin(0.085 / 0.4))
    assert np.allclose(s.foot_body(graph.Foot.right), [-0.3, -0.2, -0.1])
    s.weights.alpha_g = 7.0  # nested struct is writable in place
    assert s.weights.alpha_g == 7.0
    bad = graph.Settings()
    bad.delta_ds = 0.5
    with pytest.raises(ValueError, match="delta_ds"):
        graph.GaitGraph(bad)
    bad = graph.Settings()
    bad.horizon_edges = 0
    with pytest.raises(ValueError, match="horizon_edges"):
        bad.validate()
    bad = graph.Settings()
    bad.qs_to_ss_s = float("nan")
    with pytest.raises(ValueError, match="qs_to_ss_s"):
        graph.GaitGraph(bad)
    with pytest.raises(ValueError, match="box_size_m"):
        graph.Settings().box_size_m = [1.0, 2.0]


@pytest.mark.parametrize(
    "edit, reason",
    [
        (lambda d: setattr(d.edges[3], "duration_s", 0.0), "duration"),
        (lambda d: setattr(d.edges[0], "to_node", "SS_MIDDLE"), "unknown node name 'SS_MIDDLE'"),
        (lambda d: setattr(d, "edges", [e for e in d.edges if e.to_node != "QS"]), "unreachable"),
        (lambda d: setattr(d, "edges", [e for e in d.edges
                                        if (e.from_node, e.to_node) != ("QS", "SS_RIGHT")]),
         "mode QS has no cycle"),
        (lambda d: setattr(d, "nodes", d.nodes + ["DS"]), "listed twice"),
    ],
)
def test_invalid_graphs_raise_with_the_reason(edit, reason):
    s = graph.Settings()
    d = graph.make_default_description(s)
    edit(d)
    with pytest.raises(ValueError, match=reason):
        graph.GaitGraph(s, d)


def test_graph_listing_and_description_from_python():
    s = graph.Settings()
    d = graph.GraphDescription(
        ["REST", "SS_RIGHT", "SS_LEFT", "DS"],
        [graph.EdgeSpec("REST", "SS_RIGHT", 0.4), graph.EdgeSpec("SS_RIGHT", "DS", 0.5),
         graph.EdgeSpec("DS", "SS_LEFT", 0.3), graph.EdgeSpec("SS_LEFT", "DS", 0.5),
         graph.EdgeSpec("DS", "SS_RIGHT", 0.3), graph.EdgeSpec("DS", "REST", 0.4, 0.5)])
    g = graph.GaitGraph(s, d)
    assert [n.name for n in g.nodes] == d.nodes
    assert g.node_index(graph.NodeKind.qs) == -1
    assert g.edges[5].extra_weight == 0.5
    p = g.best_path("REST", graph.Foot.right, 2)
    assert node_names(g, p.edges) == ["REST", "SS_RIGHT", "DS", "SS_LEFT", "DS"]
    assert math.isclose(p.cost, g.path_cost(p.edges))
    full = describe(graph.GaitGraph(s))
    assert len(full["nodes"]) == 5 and len(full["edges"]) == 14
    assert {e["mode"] for e in full["edges"]} == {"DS", "QS", "none"}


def test_chosen_path_moves_with_weights_and_disturbance():
    g = graph.GaitGraph(graph.Settings())
    assert first_step_mode(g, g.best_path("SS_RIGHT")) == graph.Mode.ds
    heavy_state = graph.CostWeights(alpha_g=1000.0, beta_g=1.0, gamma_g=1.0)
    assert first_step_mode(g, g.best_path("SS_RIGHT", weights=heavy_state)) == graph.Mode.qs
    fast = graph.CostWeights(alpha_g=1000.0, beta_g=100.0, gamma_g=1.0)
    assert first_step_mode(g, g.best_path("SS_RIGHT", weights=fast)) == graph.Mode.ds
    assert first_step_mode(g, g.best_path("SS_RIGHT", disturbed=True)) == graph.Mode.qs
    # The disturbed weights of a DS edge exceed the QS ones by gamma (delta_ds - delta_qs).
    e_ds = next(i for i, e in enumerate(g.edges) if e.mode == graph.Mode.ds)
    assert math.isclose(g.edge_weight(e_ds, True) - g.edge_weight(e_ds, False), 10.0)


def walk(policy="graph", steps=4, yaw=0.0, dt=0.005, hook=None):
    s = graph.Settings()
    s.policy = graph.policy_from_string(policy)
    w = graph.Walker(graph.GaitGraph(s))
    w.start(0.0, BOX_START, yaw, graph.WalkTarget(steps))
    t, samples = 0.0, []
    while not w.done and t < 40.0:
        if hook is not None:
            hook(w, t)
        w.update(t)
        samples.append(w.reference_at(t))
        t += dt
    return w, samples


def test_four_step_walk_footprints_and_rest():
    w, samples = walk()
    assert w.done and w.current_node_name == "REST"
    steps = w.steps
    assert [st.pivot for st in steps] == [graph.Foot.right, graph.Foot.left] * 2
    for st in steps:
        assert st.advance_m == pytest.approx(0.085, abs=1e-9)
    rest = w.reference_at(1e3)
    assert np.allclose(rest.euler, 0.0, atol=1e-12)
    assert np.allclose(rest.omega_body, 0.0)
    assert rest.box_position_world[0] - BOX_START[0] == pytest.approx(0.17, abs=0.01)
    # Each sample's box pose keeps the pivot vertex at the pivot's world position.
    shape = model.ConvexPolyhedron.make_box(0.6, 0.4, 0.2)
    for r in samples[::20]:
        R = model.rotation_from_euler(r.euler)
        p = r.box_position_world + R @ shape.vertices[r.pivot_vertex]
        assert np.allclose(p, r.pivot_world, atol=1e-12)
        assert min((r.box_position_world + R @ v)[2] for v in shape.vertices) > 0.8 - 1e-9


def test_paper_times_ds_and_qs():
    for policy, limit in (("ds", 2.2), ("qs", 5.6)):
        w, samples = walk(policy, steps=2, dt=0.001)
        t_rest = len(samples) * 0.001
        assert t_rest <= limit + 0.002, policy
        assert all(st.mode == (graph.Mode.ds if policy == "ds" else graph.Mode.qs)
                   for st in w.steps)


def test_reference_over_the_horizon_is_continuous():
    s = graph.Settings()
    w = graph.Walker(graph.GaitGraph(s))
    w.start(0.0, BOX_START, 0.4, graph.WalkTarget(3))
    w.update(0.2)
    X = w.sample_reference(0.2, 0.02, 10)
    assert X.shape == (6, 10)
    fine = w.sample_reference(0.2, 0.001, 4000)  # spans several edges of the plan
    assert np.max(np.abs(np.diff(fine, axis=1))) < 0.02
    r = w.reference_at(0.2 + 0.02)
    assert np.allclose(X[:3, 0], r.euler)
    assert np.allclose(X[3:, 0], model.euler_rate_matrix_inverse(r.euler) @ r.euler_rate)
    with pytest.raises(ValueError):
        w.sample_reference(0.2, -0.02, 10)


def test_force_jump_switches_ds_to_qs_with_cause():
    s = graph.Settings()
    s.retarget_on_disturbance = False
    s.reaim_held_step = False  # else the held step lands in QS (test_graph.cpp, HeldStepLands...)
    s.force_jump_threshold_n = 5.0  # the 9.8 N bottle below lands 0.41 s into the walk: detect it
    s.detection_start_delay_s = 0.0
    w = graph.Walker(graph.GaitGraph(s))
    w.start(0.0, BOX_START, 0.0, graph.WalkTarget(4))
    f, e = np.array([0.0, 20.0, 0.0]), np.zeros(3)
    t = 0.0
    while not w.graph.edges[w.current_edge].is_step:
        t += 0.01
        w.update(t, e, f, -f)
    assert w.mode == graph.Mode.ds
    bottle = f + np.array([0.0, 0.0, 9.8])
    t += 0.01
    w.update(t, e, bottle, -f)
    assert w.disturbed and w.disturbance_cause == graph.Cause.force
    while not w.done:
        t += 0.01
        w.update(t, e, bottle, -f)
    assert [st.mode for st in w.steps] == [graph.Mode.ds] + [graph.Mode.qs] * 3
    (switch,) = w.mode_switches
    assert (switch.from_mode, switch.to_mode, switch.cause) == (
        graph.Mode.ds, graph.Mode.qs, graph.Cause.force)
    assert len(w.disturbances) == 1


def test_weights_cause_and_status_values():
    w = graph.Walker(graph.GaitGraph(graph.Settings()))
    assert w.update(0.0) == graph.Status.not_started
    w.start(0.0, BOX_START)
    assert w.set_cost_weights(graph.CostWeights(1000.0, 1.0, 1.0))  # QS from the first step
    t = 0.0
    while not w.done:
        t += 0.01
        if w.steps_started == 2 and w.cost_weights.alpha_g > 1.0:
            w.set_cost_weights(graph.CostWeights(1.0, 1.0, 1.0))
        w.update(t)
    modes = [st.mode for st in w.steps]
    assert modes[0] == graph.Mode.qs and modes[-1] == graph.Mode.ds
    assert w.mode_switches and all(m.cause == graph.Cause.weights for m in w.mode_switches)
    assert w.update(t + 1) == graph.Status.done


def test_draw_graph_writes_png(tmp_path):
    g = graph.GaitGraph(graph.Settings())
    out = draw_graph(g, path=g.best_path("SS_RIGHT", disturbed=True).edges,
                     out_png=tmp_path / "graph.png", disturbed=True)
    data = open(out, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    w = graph.Walker(g)
    w.start(0.0, BOX_START)
    out2 = draw_graph(w, out_png=tmp_path / "sub" / "walker.png")  # the walker's plan
    assert open(out2, "rb").read()[:4] == b"\x89PNG"
    draw_graph(describe(g), path=["REST", "SS_RIGHT", "QS", "SS_LEFT"],
               out_png=tmp_path / "names.png")
    with pytest.raises(ValueError, match="no edge"):
        draw_graph(g, path=["REST", "QS"], out_png=tmp_path / "bad.png")
