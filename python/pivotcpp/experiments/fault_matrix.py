"""The closed-loop fault matrix of docs/reliability.md ("Faults in closed loop"): each injected
fault of pivotcpp.experiments.faults walked once, two steps on the hands plant, judged by the
plant.

    python -m pivotcpp.experiments.fault_matrix [--out DIR]
"""

from __future__ import annotations

from .driver import run_walk

__all__ = ["MATRIX", "main", "matrix_markdown", "run_matrix"]


# The closed-loop fault matrix of docs/reliability.md: (what, overlays, --set values, policy,
# --realtime). Two-step walks on the hands plant; exp3's small cameras without its push.
MATRIX = (
    ("camera dropout 0.5 s at 0.8 s", ("exp3",),
     ["fault.camera_dropout_t=0.8", "fault.camera_dropout_s=0.5"], "graph", False),
    ("top tag (+z) occluded, whole run", ("exp3",), ['fault.occluded_face="+z"'], "graph", False),
    ("front tag (+x) occluded, whole run", ("exp3",), ['fault.occluded_face="+x"'], "graph",
     False),
    ("force spike +60 N (z), one sample at 1.0 s", ("exp3",), ["fault.force_spike_t=1.0"],
     "graph", False),
    ("force offset +3 N (z) from the start", ("exp3",), ["fault.force_offset_t=0.0"], "graph",
     False),
    ("force noise 1 N, image noise 2 levels", ("exp3",),
     ["noise.force_std_n=1.0", "noise.image_std=2"], "graph", False),
    ("NaN hand force, 1 sample at 1.0 s", ("exp1",), ["fault.nan_t=1.0"], "graph", False),
    ("NaN hand force, 5 samples at 1.0 s", ("exp1",), ["fault.nan_t=1.0", "fault.nan_s=0.05"],
     "graph", False),
    ("NaN hand force, 0.5 s at 1.0 s", ("exp1",), ["fault.nan_t=1.0", "fault.nan_s=0.5"],
     "graph", False),
    ("NaN hand position, 5 samples at 1.0 s", ("exp1",),
     ["fault.nan_t=1.0", "fault.nan_s=0.05", "fault.nan_sensor=hand1_position"], "graph", False),
    ("QP infeasible 0.2 s at 1.0 s", ("exp1",), ["fault.qp_t=1.0", "fault.qp_kind=infeasible"],
     "graph", False),
    ("QP infeasible 0.2 s at 1.5 s", ("exp1",), ["fault.qp_t=1.5", "fault.qp_kind=infeasible"],
     "graph", False),
    ("QP infeasible 0.2 s at 1.0 s, DS only", ("exp1",),
     ["fault.qp_t=1.0", "fault.qp_kind=infeasible"], "ds", False),
    ("QP capped at 1 iteration, 0.5 s at 0.6 s", ("exp1",), ["fault.qp_t=0.6", "fault.qp_s=0.5"],
     "graph", False),
    # --realtime runs against the plant's state (the cameras are lockstep only, docs/sensing.md).
    ("10 thread ticks overrun by 5 ms at 1.0 s, ground truth", ("exp1",),
     ["fault.overrun_t=1.0", "sensing.enabled=false"], "ds", True),
)


def case_config(overlays, sets):
    """A MATRIX case's configuration: two steps, exp3's cameras without its push."""
    from ..config import load_config

    base = ["walk.steps=2"] + (["disturbance.push.force=0"] if "exp3" in overlays else [])
    return load_config(None, base + list(sets), overlays=overlays)


def run_matrix(progress: bool = True) -> list[dict]:
    """Walks every MATRIX case; one dict per case (the plant's verdict and the fault counts)."""
    import time

    from tqdm import tqdm

    rows = []
    for name, overlays, sets, policy, realtime in tqdm(MATRIX, disable=not progress,
                                                       desc="faults", unit="walk"):
        config = case_config(overlays, sets)
        wall = time.monotonic()
        run = run_walk(config, "hands", "fault", policy, realtime=realtime)
        faults = run.faults or {}
        rows.append({
            "case": name, "policy": policy, "realtime": realtime, "set": list(sets),
            "success": run.success, "failure": run.failure, "duration_s": run.duration_s,
            "final_position_error_m": run.final_position_error_m,
            "max_support_slip_m": run.max_support_slip_m,
            "modes": [s.mode for s in run.steps],
            "switches": [{"t": m.t, "cause": m.cause} for m in run.mode_switches],
            "statuses": faults.get("statuses", {}),
            "dropped_frames": faults.get("dropped_frames"),
            "thread_overruns": (run.realtime or {}).get("overruns"),
            "wall_s": time.monotonic() - wall})
    return rows


def matrix_markdown(rows: list[dict]) -> str:
    lines = ["| fault | policy | result | time (s) | final error (mm) | steps | switches "
             "| fault ticks |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        st = r["statuses"]
        ticks = ", ".join(f"{k} {v}" for k, v in st.items() if k not in ("ok", "done"))
        extra = [f"{r['dropped_frames']} frame sets dropped"] if r["dropped_frames"] else []
        extra += [f"{r['thread_overruns']} thread overruns"] if r["thread_overruns"] else []
        switches = ", ".join(f"{s['cause']} at {s['t']:.2f} s" for s in r["switches"]) or "—"
        lines.append(
            f"| {r['case']} | {r['policy']}{' (realtime)' if r['realtime'] else ''} | "
            f"{'success' if r['success'] else 'FAIL: ' + str(r['failure'])} | "
            f"{r['duration_s']:.2f} | {1000 * r['final_position_error_m']:.1f} | "
            f"{' '.join(r['modes'])} | "
            f"{switches} | "
            f"{'; '.join(filter(None, [ticks, *extra])) or '—'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """``python -m pivotcpp.experiments.fault_matrix [--out DIR]``: the fault matrix, as a Markdown
    table on stdout and DIR/faults.json + DIR/faults.md."""
    import argparse
    import json
    from pathlib import Path

    parser = argparse.ArgumentParser(prog="python -m pivotcpp.experiments.fault_matrix",
                                     description="Walk the closed-loop fault matrix")
    parser.add_argument("--out", type=Path, default=Path("out/faults"))
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    rows = run_matrix(progress=not args.no_progress)
    table = matrix_markdown(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "faults.json").write_text(json.dumps(rows, indent=2) + "\n")
    (args.out / "faults.md").write_text(table)
    print(table)
    return 0 if all(r["success"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
