"""A picture of the gait graph (the paper's Fig. "Example of a graph"): the inner QS loop, the
outer DS loop, the switching edges, REST, each edge with its duration and weight, and a chosen
path highlighted with its order.

    from pivotcpp._core import graph
    from pivotcpp.graph_plot import draw_graph
    g = graph.GaitGraph(graph.Settings())
    draw_graph(g, path=g.best_path("SS_RIGHT").edges, out_png="graph.png")
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from typing import Any

from ._core import graph as _graph

# Node positions: SS feet left/right, QS in the middle (inner loop), DS above (outer loop),
# REST below.
_LAYOUT = {
    "SS_RIGHT": (-1.0, 0.0),
    "SS_LEFT": (1.0, 0.0),
    "QS": (0.0, 0.0),
    "DS": (0.0, 1.35),
    "REST": (0.0, -1.35),
}
_MODE_COLOUR = {"DS": "#1f77b4", "QS": "#2ca02c", "none": "#7f7f7f"}


def describe(graph_or_description: Any, disturbed: bool = False) -> dict:
    """The graph as plain data: {"nodes": [{name, support, mode, key_euler}], "edges": [{index,
    from_node, to_node, duration_s, weight, mode, is_step, is_switching, enabled}]}.

    Accepts a GaitGraph, a Walker (its graph), a GraphDescription (default settings) or a dict
    already in this form (returned as is)."""
    if isinstance(graph_or_description, dict):
        return graph_or_description
    g = _as_graph(graph_or_description)
    nodes = [
        {
            "name": n.name,
            "support": str(n.support).split(".")[-1],
            "mode": _graph.to_string(n.mode),
            "key_euler": [float(x) for x in n.key_euler],
        }
        for n in g.nodes
    ]
    edges = [
        {
            "index": i,
            "from_node": g.nodes[e.from_node].name,
            "to_node": g.nodes[e.to_node].name,
            "duration_s": e.duration_s,
            "weight": g.edge_weight(i, disturbed),
            "mode": _graph.to_string(e.mode),
            "is_step": e.is_step,
            "is_switching": e.is_switching,
            "enabled": e.enabled,
        }
        for i, e in enumerate(g.edges)
    ]
    return {"nodes": nodes, "edges": edges}


def _as_graph(obj: Any):
    if isinstance(obj, _graph.GaitGraph):
        return obj
    if isinstance(obj, _graph.Walker):
        return obj.graph
    if isinstance(obj, _graph.GraphDescription):
        return _graph.GaitGraph(_graph.Settings(), obj)
    raise TypeError(
        "draw_graph: expected a GaitGraph, Walker, GraphDescription or describe() dict, "
        f"got {type(obj).__name__}"
    )


def _path_edges(desc: dict, path: Any) -> list[int]:
    """Edge indices of `path`: a Path, a list of edge indices, or a list of node names."""
    if path is None:
        return []
    if hasattr(path, "edges") and not isinstance(path, dict):
        path = path.edges
    path = list(path)
    if not path or isinstance(path[0], int):
        return [int(i) for i in path]
    names = [str(p) for p in path]
    out = []
    for a, b in zip(names, names[1:]):
        match = [e["index"] for e in desc["edges"] if e["from_node"] == a and e["to_node"] == b]
        if not match:
            raise ValueError(f"path: no edge {a} -> {b} in the graph")
        out.append(match[0])
    return out


def draw_graph(
    graph_or_description: Any,
    path: Sequence[int] | Sequence[str] | Any | None = None,
    out_png: str | os.PathLike = "graph.png",
    title: str | None = None,
    disturbed: bool = False,
) -> str:
    """Draw the graph to out_png (matplotlib, Agg) and return the path written.

    path: edge indices (e.g. Walker.plan_edges, GaitGraph.best_path(...).edges), a Path, or
    node names in order; highlighted in red with the order of its edges. For a Walker and no
    path, its current plan is drawn. Edge labels: duration t and weight w (with J_dst if
    `disturbed`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch

    if path is None and isinstance(graph_or_description, _graph.Walker):
        path = graph_or_description.plan_edges
    desc = describe(graph_or_description, disturbed)
    chosen = _path_edges(desc, path)
    order: dict[int, list[int]] = {}
    for k, e in enumerate(chosen):
        order.setdefault(e, []).append(k + 1)

    fig, ax = plt.subplots(figsize=(8.0, 7.0))
    ax.set_xlim(-2.0, 2.0)
    ax.set_ylim(-1.9, 1.9)
    ax.set_aspect("equal")
    ax.axis("off")
    # The two principal loops as faint rings.
    for radius, colour, label in ((0.55, _MODE_COLOUR["QS"], "inner loop: QS mode"),
                                  (1.25, _MODE_COLOUR["DS"], "outer loop: DS mode")):
        ax.add_patch(plt.Circle((0.0, 0.35 if radius > 1 else 0.0), radius, fill=False,
                                ls=":", lw=0.8, color=colour, alpha=0.5, label=label))

    present = {n["name"] for n in desc["nodes"]}
    for n in desc["nodes"]:
        x, y = _LAYOUT.get(n["name"], (0.0, 0.0))
        colour = _MODE_COLOUR.get(n["mode"], "#7f7f7f")
        ax.add_patch(plt.Circle((x, y), 0.2, color="white", ec=colour, lw=2.0, zorder=3))
        ax.text(x, y, n["name"].replace("_", "\n"), ha="center", va="center", fontsize=9,
                zorder=4)

    pairs = {(e["from_node"], e["to_node"]) for e in desc["edges"]}
    for e in desc["edges"]:
        a, b = e["from_node"], e["to_node"]
        if a not in present or b not in present:
            continue
        pa, pb = _LAYOUT.get(a, (0.0, 0.0)), _LAYOUT.get(b, (0.0, 0.0))
        # Opposite edges bend to opposite sides; the outer DS edges bend outwards more.
        rad = 0.25 if (b, a) in pairs else 0.0
        if e["mode"] == "DS" and not e["is_switching"] and "REST" not in (a, b):
            rad = 0.35
        if {a, b} == {"DS", "REST"}:
            rad = 1.1  # around the outside, clear of QS
        on_path = e["index"] in order
        colour = "#d62728" if on_path else _MODE_COLOUR.get(e["mode"], "#7f7f7f")
        arrow = FancyArrowPatch(
            pa, pb, connectionstyle=f"arc3,rad={rad}", arrowstyle="-|>", mutation_scale=14,
            lw=3.0 if on_path else 1.2, color=colour, alpha=1.0 if e["enabled"] else 0.3,
            ls="-" if on_path else "--", shrinkA=17, shrinkB=17, zorder=2)
        ax.add_patch(arrow)
        # Label at the arc's midpoint (matplotlib's arc3: control point = mid + rad·(dy, −dx)).
        mx, my = (pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2
        dx, dy = pb[0] - pa[0], pb[1] - pa[1]
        ox, oy = 0.5 * rad * dy, -0.5 * rad * dx
        text = f"t={e['duration_s']:.2f}s\nw={e['weight']:.2f}"
        if on_path:
            text = "#" + ",".join(map(str, order[e["index"]])) + " " + text
        ax.text(mx + ox, my + oy, text, fontsize=6.5, ha="center", va="center",
                color=colour, zorder=5,
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))

    ax.legend(loc="lower left", fontsize=7, frameon=False)
    ax.set_title(title or "Gait graph: weights w = a·|dx|² + b·t + c·J_dst (+extra)", fontsize=10)
    out = os.fspath(out_png)
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def node_names(graph_or_description: Any, edges: Iterable[int]) -> list[str]:
    """The nodes visited by a list of edge indices (its first edge's source first)."""
    desc = describe(graph_or_description)
    edges = list(edges)
    if not edges:
        return []
    names = [desc["edges"][edges[0]]["from_node"]]
    names += [desc["edges"][e]["to_node"] for e in edges]
    return names
