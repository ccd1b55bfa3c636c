"""The benchmark's table (Markdown) and JSON document."""

from __future__ import annotations

import json
import platform
from pathlib import Path

import numpy as np

from .solvers import PEERS


def _stats(run) -> dict:
    t = np.asarray(run.times_us)
    return {
        "solver": run.solver,
        "median_us": float(np.median(t)),
        "p99_us": float(np.percentile(t, 99)),
        "max_us": float(t.max()),
        "mean_iterations": float(np.mean(run.iterations)),
        "max_error_vs_quadprog": float(max(run.errors)) if run.errors else None,
        "failures": int(run.failures),
        "instances": int(t.size),
    }


def summary_json(results, benchmark: str, settings: dict) -> dict:
    """{benchmark, settings, machine, sequences: [{label, source, n, m, params, solvers: [...],
    ratio_ours_warm_to_fastest_peer, fastest_peer, missing_solvers}]}"""
    sequences = []
    for r in results:
        rows = [_stats(run) for run in r.runs.values()]
        by_name = {row["solver"]: row for row in rows}
        peers = [by_name[p] for p in PEERS if p in by_name]
        fastest = min(peers, key=lambda row: row["median_us"]) if peers else None
        ratio = (by_name["ours-warm"]["median_us"] / fastest["median_us"]
                 if fastest and "ours-warm" in by_name else None)
        sequences.append({
            "label": r.sequence.label,
            "source": r.sequence.source,
            "n": r.sequence.n,
            "m": r.sequence.m,
            "params": r.sequence.params,
            "solvers": rows,
            "fastest_peer": fastest["solver"] if fastest else None,
            "ratio_ours_warm_to_fastest_peer": ratio,
            "missing_solvers": r.missing,
        })
    return {
        "benchmark": benchmark,
        "settings": settings,
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "python": platform.python_version()},
        "sequences": sequences,
    }


def markdown_table(summary: dict) -> str:
    lines = ["| problem | n x m | solver | median µs | p99 µs | mean iters | max err vs quadprog "
             "| not solved |",
             "|---|---|---|---|---|---|---|---|"]
    for seq in summary["sequences"]:
        for row in seq["solvers"]:
            err = row["max_error_vs_quadprog"]
            lines.append(
                f"| {seq['label']} | {seq['n']} x {seq['m']} | {row['solver']} "
                f"| {row['median_us']:.1f} | {row['p99_us']:.1f} | {row['mean_iterations']:.1f} "
                f"| {'-' if err is None else f'{err:.1e}'} | {row['failures']} |")
    lines.append("")
    for seq in summary["sequences"]:
        ratio = seq["ratio_ours_warm_to_fastest_peer"]
        if ratio is not None:
            lines.append(f"- {seq['label']}: ours-warm median / fastest peer "
                         f"({seq['fastest_peer']}) median = {ratio:.2f}")
        if seq["missing_solvers"]:
            lines.append(f"- {seq['label']}: not run (package missing): "
                         + ", ".join(seq["missing_solvers"]))
    sources = sorted({seq["source"] for seq in summary["sequences"]})
    lines.append(f"- instances: {', '.join(sources)}")
    return "\n".join(lines)


def write_outputs(name: str, doc: dict, table: str, json_path=None, out_dir=None) -> None:
    """Prints the table; writes the JSON document to ``json_path`` and both to ``out_dir`` as
    bench_<name>.json / bench_<name>.md (what every ``pivotcpp bench`` command does)."""
    print(table)
    text = json.dumps(doc, indent=2) + "\n"
    if json_path is not None:
        Path(json_path).write_text(text)
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f"bench_{name}.json").write_text(text)
        (out_dir / f"bench_{name}.md").write_text(table + "\n")
