"""A sweep's summary (summary.json, summary.md) and its plots (success against each drawn
variable), from the trials' records alone (docs/reliability.md).
"""

from __future__ import annotations

import contextlib
import datetime
import math
import re
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from .sweep_draw import (
    DEFAULT_DRAW,
    DEFAULT_POLICIES,
    DRAW_VARIABLES,
    NOISE_KEYS,
    PLOTTED,
    draw_variables,
    noise_available,
    policy_label,
)
from .sweep_wide import WIDE_PLOTTED, ds_plan_edges

__all__ = ["failure_kind", "failure_reason", "mcnemar_exact", "paired", "plot_success_vs",
           "plotted", "succeeded", "summarize", "summary_markdown", "variable_ranges",
           "wilson_interval"]

_Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile

# ---- summary --------------------------------------------------------------------------------

def succeeded(line: Mapping[str, Any], policy: str) -> bool:
    return bool(line.get(policy, {}).get("success", False))


def wilson_interval(successes: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % by default); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # At k = 0 or k = n the bound is exactly 0 or 1: do not let rounding move it past p.
    low = 0.0 if successes == 0 else min(p, max(0.0, centre - half))
    high = 1.0 if successes == n else max(p, min(1.0, centre + half))
    return low, high


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """The exact (binomial) McNemar test's two-sided p-value for paired outcomes: only_a trials
    where the first policy succeeds and the second fails, only_b the other way round. Under the
    null hypothesis (both equally good) each discordant trial is a fair coin; 1.0 without any."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def paired(lines: list[Mapping[str, Any]], policies: tuple[str, ...]) -> list[dict[str, Any]]:
    """The first policy against each other one, on the same trials: how many only one of the two
    carried through, and the exact McNemar p-value of that difference."""
    first = policies[0]
    out = []
    for other in policies[1:]:
        only_a = sum(succeeded(x, first) and not succeeded(x, other) for x in lines)
        only_b = sum(succeeded(x, other) and not succeeded(x, first) for x in lines)
        out.append({"a": first, "b": other, "trials": len(lines), "only_a": only_a,
                    "only_b": only_b, "difference": (only_a - only_b) / len(lines)
                    if lines else None, "p_value": mcnemar_exact(only_a, only_b)})
    return out


def failure_reason(outcome: Mapping[str, Any]) -> str | None:
    """A failure's reason without its numbers ("the support foot slipped # mm (> # mm)"), or
    "raised <Type>" for a walk that raised; None for a success."""
    if "error" in outcome:
        return "raised " + outcome["error"].split(":", 1)[0]
    if outcome.get("success"):
        return None
    # A "-" right after a digit joins a range ("1.20-2.07 s"): it is no sign.
    return re.sub(r"(?<![\d.])-?\d+(\.\d+)?", "#", outcome.get("failure") or "no reason given")


_PHASE = re.compile(r",? in ([A-Z_]+ -> [A-Z_]+)( \([^)]*\))?( at [^,;]*)?")


def failure_kind(outcome: Mapping[str, Any]) -> tuple[str, str] | None:
    """(phase, cause) of a failure: the edge the verdict named ("SS_LEFT -> DS"; "whole walk"
    when it names none, e.g. the final pose) and the reason without numbers or phase; None for
    a success."""
    reason = failure_reason(outcome)
    if reason is None:
        return None
    if "error" in outcome:
        return "whole walk", reason
    found = _PHASE.search(outcome.get("failure") or "")
    cause = _PHASE.sub("", reason).strip()
    return (found.group(1) if found else "whole walk"), cause


def _rates(lines: list[Mapping[str, Any]], policies: tuple[str, ...]) -> dict[str, Any]:
    n = len(lines)
    out: dict[str, Any] = {"trials": n, "success_rate": {}, "successes": {}, "wilson95": {}}
    for policy in policies:
        k = sum(succeeded(line, policy) for line in lines)
        out["successes"][policy] = k
        out["success_rate"][policy] = k / n if n else None
        out["wilson95"][policy] = list(wilson_interval(k, n))
    return out


def ds_phase(t: float, config: Mapping[str, Any], steps: int | None = None) -> str:
    """The edge of the DS walk's plan under way at time t (s from the start): "start" (REST ->
    SS), "step k swing" (SS -> DS), "step k lift" (DS -> SS), "set down" (the last DS -> REST),
    "after". Both policies walk DS until a detection, so this is where a disturbance met them."""
    end = 0.0
    for name, duration in ds_plan_edges(config, steps):
        end += duration
        if t < end:
            return name
    return "after"


def _magnitude(draw: Mapping[str, Any]) -> tuple[float, float]:
    """(size, time) of a trial's disturbance: kg and s for a bottle, N and s for a push."""
    if draw["kind"] == "bottle":
        return draw["bottle_mass_kg"], draw["bottle_t_s"]
    return draw["push_force_n"], draw["push_t_s"]


def _failed(lines: list[Mapping[str, Any]], policy: str, config: Mapping[str, Any]
            ) -> list[dict[str, Any]]:
    out = []
    for x in lines:
        o = x[policy]
        if o.get("success"):
            continue
        size, t = _magnitude(x["draw"])
        detected = o.get("detected_t")
        steps = x["draw"].get("steps")
        out.append({"trial": x["trial"], "kind": x["draw"]["kind"], "size": size, "t": t,
                    "phase": ds_phase(t, config, steps), "detected_t": detected,
                    "detected_phase": None if detected is None else ds_phase(detected, config,
                                                                             steps),
                    "modes": o.get("modes"), "failure": o.get("failure") or o.get("error")})
    return out


def summarize(lines: list[Mapping[str, Any]], *, trials: int, seed: int, plant: str,
              config: Config, digest: str, wall_s: float, ran: int, backend: str,
              policies: tuple[str, ...] = DEFAULT_POLICIES, draw: str = DEFAULT_DRAW
              ) -> dict[str, Any]:
    """summary.json's document from the trial lines (trials 0..trials-1 that are done)."""
    doc = _rates(lines, policies)
    doc.update(requested=trials, seed=seed, plant=plant, backend=backend,
               policies=list(policies), draw=draw)
    doc["paired"] = paired(lines, policies)
    doc["errors"] = sum(1 for line in lines if line.get("error"))
    doc["by_kind"] = {kind: _rates([x for x in lines if x["draw"]["kind"] == kind], policies)
                      for kind in ("bottle", "push")}
    doc["failures_by_reason"] = {
        policy: dict(Counter(r for r in (failure_reason(x[policy]) for x in lines)
                             if r is not None).most_common()) for policy in policies}
    doc["failures_by_phase"] = {
        policy: [{"phase": phase, "cause": cause, "trials": n} for (phase, cause), n in Counter(
            k for k in (failure_kind(x[policy]) for x in lines) if k is not None).most_common()]
        for policy in policies}
    doc["switched"] = {policy: sum(bool(x[policy].get("mode_switches")) for x in lines)
                       for policy in policies}
    doc["detected"] = {policy: sum(x[policy].get("detected_t") is not None for x in lines)
                       for policy in policies}
    phases: dict[str, list] = {}
    for x in lines:
        phases.setdefault(ds_phase(_magnitude(x["draw"])[1], config, x["draw"].get("steps")),
                          []).append(x)
    longest = max([int(x["draw"].get("steps") or config["walk.steps"]) for x in lines],
                  default=int(config["walk.steps"]))
    order = [name for name, _ in ds_plan_edges(config, longest)] + ["set down", "after"]
    order = list(dict.fromkeys(order))
    doc["by_phase"] = {phase: _rates(phases[phase], policies) for phase in order
                       if phase in phases}
    # Where the first policy's first detection fell: for the switching controller a detection
    # during a swing holds it and lands it in QS, one during a lift re-plans from the next node
    # (docs/graph.md).
    seen: dict[str, list] = {}
    for x in lines:
        t = x[policies[0]].get("detected_t")
        edge = "not detected" if t is None else ds_phase(t, config, x["draw"].get("steps"))
        edge = edge.split(" ")[-1] if edge.startswith("step") else edge  # swing, lift
        seen.setdefault(edge, []).append(x)
    doc["by_detection_edge"] = {edge: _rates(group, policies)
                                for edge, group in sorted(seen.items())}
    doc["failed"] = {policy: _failed(lines, policy, config) for policy in policies}
    doc["ranges"] = {name: {"low": lo, "high": hi, "meaning": meaning}
                     for name, lo, hi, meaning in draw_variables(draw)}
    doc["drawn"] = {}
    for name, _label, _kind, _bounds in plotted(draw, config):
        values = [x["draw"][name] for x in lines if x["draw"].get(name) is not None]
        if values:
            doc["drawn"][name] = {"min": min(values), "max": max(values), "trials": len(values)}
    doc["noise"] = ("applied: " + ", ".join(NOISE_KEYS.values()) if noise_available() else
                    "not applied: this build has no noise.* configuration keys")
    walls = np.asarray([x.get("wall_s", 0.0) for x in lines], float)
    doc["wall_s"] = wall_s
    doc["trials_run_now"] = ran
    doc["span_s"] = _span_s(lines)
    doc["trial_wall_s"] = ({"p50": float(np.percentile(walls, 50)),
                            "p90": float(np.percentile(walls, 90)),
                            "max": float(walls.max()), "sum": float(walls.sum())}
                           if walls.size else None)
    doc["config_digest"] = digest
    doc["config"] = config.as_dict()
    return doc


def _span_s(lines: list[Mapping[str, Any]]) -> float | None:
    """Wall-clock seconds from the first trial's start to the last one's end, over every session
    that wrote the lines (pauses between sessions included)."""
    starts, ends = [], []
    for x in lines:
        with contextlib.suppress(KeyError, TypeError, ValueError):
            end = datetime.datetime.fromisoformat(x["finished_at"]).timestamp()
            starts.append(end - float(x["wall_s"]))
            ends.append(end)
    return max(ends) - min(starts) if ends else None


def _percent(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.1f} %"


def summary_markdown(doc: Mapping[str, Any]) -> str:
    """summary.md: the rates with their intervals, by kind, the paired differences, the failure
    reasons, the ranges."""
    policies = tuple(doc.get("policies", DEFAULT_POLICIES))
    first = policies[0]
    names = {p: policy_label(p) for p in policies}
    lines = [f"Monte Carlo sweep: {doc['trials']} of {doc['requested']} trials, seed "
             f"{doc['seed']}, plant {doc['plant']} ({doc['backend']})", "",
             "| Policy | Success | 95 % interval (Wilson) | bottle trials | push trials |",
             "|---|---|---|---|---|"]
    for policy in policies:
        lo, hi = doc["wilson95"][policy]
        kinds = []
        for kind in ("bottle", "push"):
            k = doc["by_kind"][kind]
            kinds.append(f"{k['successes'][policy]}/{k['trials']}")
        lines.append(f"| {names[policy]} | {doc['successes'][policy]}/{doc['trials']} = "
                     f"{_percent(doc['success_rate'][policy])} | {_percent(lo)} – "
                     f"{_percent(hi)} | {kinds[0]} | {kinds[1]} |")
    if doc.get("paired"):
        lines += ["", f"Paired on the same trials ({names[first]} against each other policy; "
                      f"exact McNemar test on the trials only one of the two carried):", "",
                  "| against | only " + names[first] + " | only the other | difference | "
                  "p-value |", "|---|---|---|---|---|"]
        for pair in doc["paired"]:
            diff = "—" if pair["difference"] is None else f"{100 * pair['difference']:+.1f} points"
            lines.append(f"| {names[pair['b']]} | {pair['only_a']} | {pair['only_b']} | {diff} "
                         f"| {pair['p_value']:.3g} |")
    detected = ", ".join(f"{p} {doc['detected'][p]}" for p in policies)
    switched = ", ".join(f"{p} {doc['switched'][p]}" for p in policies if doc["switched"][p])
    lines += ["", f"Walks that raised: {doc['errors']} trial(s). Detections: {detected}; mode "
                  f"switches: {switched or 'none'}.", "", "Failures by reason:", ""]
    for policy in policies:
        reasons = doc["failures_by_reason"][policy]
        lines.append(f"- {names[policy]}: " + ("none" if not reasons else "; ".join(
            f"{count} × {reason}" for reason, count in reasons.items())))
    lines += ["", "Failures by the phase the verdict named and their cause (the most common "
                  "first):", "", "| policy | phase | cause | trials |", "|---|---|---|---|"]
    for policy in policies:
        for row in doc["failures_by_phase"][policy][:8]:
            lines.append(f"| {names[policy]} | {row['phase']} | {row['cause']} | "
                         f"{row['trials']} |")
    columns = " | ".join(names[p] for p in policies)
    for title, head, key in (
            ("Success by the DS edge under way when the disturbance came (the DS walk's plan; "
             "every policy but QS only walks DS until a detection):", "edge", "by_phase"),
            (f"Success by the DS edge under way at {names[first]}'s first detection:",
             "detected during", "by_detection_edge")):
        lines += ["", title, "", f"| {head} | trials | {columns} |",
                  "|---|---|" + "---|" * len(policies)]
        lines += [f"| {name} | {r['trials']} | " + " | ".join(
            str(r["successes"][p]) for p in policies) + " |" for name, r in doc[key].items()]
    lines += ["", f"Failures of {names[first]}:", "",
              "| trial | disturbance | at (s) | edge | detected (s) | modes | failure |",
              "|---|---|---|---|---|---|---|"]
    for f in doc["failed"][first]:
        unit = "kg bottle" if f["kind"] == "bottle" else "N push"
        det = "—" if f["detected_t"] is None else f"{f['detected_t']:.2f} ({f['detected_phase']})"
        lines.append(f"| {f['trial']} | {f['size']:.2f} {unit} | {f['t']:.2f} | {f['phase']} "
                     f"| {det} | {f['modes'] or '—'} | {f['failure']} |")
    lines += ["", "Drawn (uniform): " + "; ".join(
        f"{name} {r['low']:g}–{r['high']:g}" for name, r in doc["ranges"].items()),
        f"Sensor noise: {doc['noise']}."]
    tw = doc["trial_wall_s"]
    span = "" if doc["span_s"] is None else (f"; {doc['span_s']:.0f} s from the first trial's "
                                             f"start to the last one's end")
    lines += ["", f"Wall time: {doc['wall_s']:.0f} s for the {doc['trials_run_now']} trial(s) "
                  f"run now{span}" + ("" if tw is None else
                                      f"; per trial p50 {tw['p50']:.1f} s, max {tw['max']:.1f} s")]
    if doc.get("plots"):
        lines += ["", "Plots: " + ", ".join(doc["plots"])]
    return "\n".join(lines)


# ---- plots ---------------------------------------------------------------------------------

def _bins(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    count = int(np.clip(len(values) // 12, 2, 8))
    if hi <= lo:
        lo, hi = float(values.min()), float(values.max())
    if hi <= lo:
        hi = lo + 1.0
    return np.linspace(lo, hi, count + 1)


def plotted(draw: str, nominal: Mapping[str, Any]
            ) -> list[tuple[str, str, str | None, tuple[float, float]]]:
    """The variables a draw's plots show: (name in the draw record, label, the trials it
    applies to, the plot's range)."""
    if draw_variables(draw) is not DRAW_VARIABLES:
        return list(WIDE_PLOTTED)
    bounds = variable_ranges(nominal)
    return [(name, label, kind, bounds[name]) for name, label, kind in PLOTTED]


def variable_ranges(nominal: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    """The range of every plotted variable: the drawn ranges, and for box.mass and the frictions
    the nominal value times the scale's range."""
    spec = {v[0]: (v[1], v[2]) for v in DRAW_VARIABLES}
    out = {name: spec[name] for name, _label, _kind in PLOTTED if name in spec}
    for name, scale, key in (("box_mass_kg", "box_mass_scale", "box.mass"),
                             ("friction_table", "friction_table_scale", "friction.table"),
                             ("friction_hand", "friction_hand_scale", "friction.hand")):
        lo, hi = spec[scale]
        out[name] = (float(nominal[key]) * lo, float(nominal[key]) * hi)
    return out


def plot_success_vs(lines: list[Mapping[str, Any]], name: str, label: str, kind: str | None,
                    bounds: tuple[float, float], path: Path,
                    policies: tuple[str, ...] = DEFAULT_POLICIES) -> Path | None:
    """success_vs_<name>.png: the binned success rate of each policy against one drawn
    variable, with Wilson 95 % bars and each bin's trial count; None if no trial drew it."""
    chosen = [x for x in lines if x["draw"].get(name) is not None
              and (kind is None or x["draw"]["kind"] == kind)]
    if not chosen:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = np.asarray([x["draw"][name] for x in chosen], float)
    edges = _bins(values, *bounds)
    which = np.clip(np.digitize(values, edges) - 1, 0, len(edges) - 2)
    centres = (edges[:-1] + edges[1:]) / 2
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    markers = ("o", "s", "^", "v", "D", "P")
    shift = 0.06 * (edges[1] - edges[0])
    counts = np.bincount(which, minlength=len(centres))
    for j, policy in enumerate(policies):
        colour, marker = colours[j % len(colours)], markers[j % len(markers)]
        legend = policy_label(policy)
        ok = np.asarray([succeeded(x, policy) for x in chosen], bool)
        xs, rates, lows, highs = [], [], [], []
        for b in range(len(centres)):
            n = int(counts[b])
            if n == 0:
                continue
            k = int(ok[which == b].sum())
            lo, hi = wilson_interval(k, n)
            xs.append(centres[b] + (j - 0.5 * (len(policies) - 1)) * shift)
            rates.append(k / n)
            lows.append(k / n - lo)
            highs.append(hi - k / n)
        ax.errorbar(xs, rates, yerr=[lows, highs], color=colour, marker=marker, capsize=3,
                    lw=1.2, label=legend)
    for b, n in enumerate(counts):
        if n:
            ax.annotate(f"n={n}", (centres[b], 1.04), ha="center", fontsize=7, color="0.35")
    ax.set_ylim(-0.05, 1.12)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_xlabel(label)
    ax.set_ylabel("success rate (bars: Wilson 95 %)")
    what = f"{kind} trials" if kind else "all trials"
    ax.set_title(f"Success against {label} ({what}, {len(chosen)})", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
