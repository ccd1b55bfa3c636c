"""The scenarios of ``pivotcpp run``: each walks the box one or more times through a driver and
writes DIR/result.json (docs/results-format.md), its tables and its figures.

- ``sim``: the paper's simulation: the J_path weights change after the first step
  (configs/sim.toml), so the graph walks QS once, then DS three times; footprints figure.
- ``exp1``: the paper's Experiment 1: two steps DS only, two steps QS only; Table 1 beside the
  paper's (table1.md, table1.json) and Euler-angle figures.
- ``walk``: one walk as the configuration says.

A driver is ``run_walk(config, plant_name, name, policy, progress, video) -> RunRecord``
(pivotcpp.experiments.driver): ``policy`` is "ds", "qs" or "graph" (config["walk.policy"] says
the same), ``progress`` a ``Progress`` callable (experiments/progress.py), ``video`` a
``VideoWriter`` or None (experiments/video.py). Scenarios take any callable of that shape,
which is how the tests run them without a plant. ``run_scenario(..., realtime=True)`` calls the
driver with ``realtime=True`` (``pivotcpp run --realtime``, docs/realtime.md).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from ..config import Config
from .progress import Progress, SimTimeBar
from .results import RunRecord, write_result
from .tables import summary_markdown, summary_rows, table1_markdown, table1_rows
from .video import VideoWriter

RunWalk = Callable[[Config, str, str, str, Optional[Progress], Optional[VideoWriter]],
                   RunRecord]

# Packaged overlays (configs/<name>.toml) applied over paper.toml before the user's config.
OVERLAYS: dict[str, tuple[str, ...]] = {"sim": ("sim",), "exp1": ("exp1",), "exp2": ("exp2",),
                                        "exp3": ("exp3",), "walk": ()}
PAPER_SIM_MODES = ("QS", "DS", "DS", "DS")  # the paper's simulation: QS once, then DS three times


class DriverMissing(RuntimeError):
    """pivotcpp.experiments.driver is not in this build."""


@dataclass
class ScenarioResult:
    """What a scenario wrote: result.json's document and path, every file, a Markdown
    summary to print, and notes (e.g. "wrote a GIF, no ffmpeg")."""

    scenario: str
    document: dict[str, Any]
    result_path: Path
    files: list[Path] = field(default_factory=list)
    summary: str = ""
    notes: list[str] = field(default_factory=list)
    # A scenario whose runs may fail by design (exp2's DS-only runs with heavy bottles) says
    # here what counts: None means every run must succeed.
    outcome: bool | None = None

    @property
    def success(self) -> bool:
        if self.outcome is not None:
            return self.outcome
        return all(run["success"] for run in self.document["runs"])


def _default_driver() -> RunWalk:
    try:
        from .driver import run_walk
    except ModuleNotFoundError as exc:
        if exc.name != f"{__package__}.driver":
            raise
        raise DriverMissing("the walking driver (pivotcpp.experiments.driver) is not in this "
                            "build yet") from None
    return run_walk


def seed_list(config: Config, seeds: int) -> list[int]:
    """The seeds a scenario walks each of its runs with: sim.seed, sim.seed + 1, ..."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds: expected an integer >= 1, got {seeds!r}")
    return [int(config["sim.seed"]) + k for k in range(seeds)]


def seeded_name(name: str, seed: int, seeds: list[int]) -> str:
    """A run's name in result.json: the scenario's name, with _s<seed> when several seeds run."""
    return name if len(seeds) == 1 else f"{name}_s{seed}"


def _walk_in_worker(configured: dict, plant: str, name: str, policy: str) -> RunRecord:
    """One walk in a worker process (the default driver, no progress bar, no video)."""
    from .driver import run_walk

    return run_walk(Config(configured), plant, name, policy)


class _Session:
    """One scenario's shared settings: walks runs, collects files and notes."""

    def __init__(self, scenario: str, config: Config, plant: str, out_dir: Path,
                 progress: bool, video: Path | None, run_walk: RunWalk | None, runs: int,
                 seeds: int = 1, workers: int = 1):
        self.scenario, self.config, self.plant = scenario, config, plant
        self.out_dir = Path(out_dir)
        self.seeds = seed_list(config, seeds)
        self.workers = max(1, int(workers))
        self.progress, self.video = progress, video
        self.runs = runs * len(self.seeds)
        self.default_driver = run_walk is None
        self.run_walk = run_walk if run_walk is not None else _default_driver()
        self.files: list[Path] = []
        self.notes: list[str] = []
        self.out_dir.mkdir(parents=True, exist_ok=True)

    def walk_seeds(self, jobs: list[tuple[Config, str, str]],
                   max_seeds: dict[str, int] | None = None) -> dict[str, list[RunRecord]]:
        """Each (config, name, policy) walked once per seed: {name: [record per seed]};
        max_seeds[name] limits a job to the first so many seeds. With workers > 1 (and the
        default driver, no video) the walks run in worker processes."""
        max_seeds = max_seeds or {}
        expanded = [(cfg if len(self.seeds) == 1 else cfg.replace({"sim.seed": seed}),
                     seeded_name(name, seed, self.seeds), policy, name)
                    for cfg, name, policy in jobs
                    for seed in self.seeds[:max_seeds.get(name, len(self.seeds))]]
        if self.workers > 1 and self.default_driver and self.video is None and len(expanded) > 1:
            records = self._parallel(expanded)
        else:
            records = [self.walk(cfg, name, policy) for cfg, name, policy, _ in expanded]
        out: dict[str, list[RunRecord]] = {}
        for (_, _, _, base), record in zip(expanded, records):
            out.setdefault(base, []).append(record)
        return out

    def _parallel(self, expanded) -> list[RunRecord]:
        import concurrent.futures as cf
        import multiprocessing as mp
        import sys

        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=len(expanded), desc=self.scenario, unit="walk", file=sys.stderr,
                       mininterval=0.5, dynamic_ncols=True)
        ok = 0
        with cf.ProcessPoolExecutor(max_workers=min(self.workers, len(expanded)),
                                    mp_context=mp.get_context("spawn")) as pool:
            futures = [pool.submit(_walk_in_worker, cfg.configured(), self.plant, name, policy)
                       for cfg, name, policy, _ in expanded]
            for future in cf.as_completed(futures):
                ok += future.result().success
                if bar is not None:
                    bar.set_postfix_str(f"{ok} succeeded", refresh=False)
                    bar.update(1)
            records = [f.result() for f in futures]
        if bar is not None:
            bar.close()
        for (_, name, policy, _), record in zip(expanded, records):
            if record.name != name or record.gait_policy != policy:
                raise RuntimeError(f"the driver returned run {record.name!r} "
                                   f"({record.gait_policy}) for {name!r} ({policy})")
        return records

    def walk(self, config: Config, name: str, policy: str) -> RunRecord:
        writer = None
        if self.video is not None:
            path = self.video if self.runs == 1 else self.video.with_name(
                f"{self.video.stem}_{name}{self.video.suffix}")
            writer = VideoWriter(path, config["video.fps"], config["video.width"],
                                 config["video.height"])
        desc = name if name == self.scenario else f"{self.scenario} {name}"
        with SimTimeBar(desc, enabled=self.progress) as bar:
            try:
                record = self.run_walk(config, self.plant, name, policy, bar, writer)
            finally:
                written = writer.close() if writer is not None else None
        if written is not None:
            self.files.append(written)
            if writer.note:
                self.notes.append(writer.note)
        if record.realtime is not None:
            self.notes += [f"{name}: {note}" for note in record.realtime.get("notes", ())]
        if record.name != name or record.gait_policy != policy:
            raise RuntimeError(f"the driver returned run {record.name!r} ({record.gait_policy}) "
                               f"for {name!r} ({policy})")
        return record

    def finish(self, runs: list[RunRecord], table: list[dict[str, Any]], summary: str
               ) -> ScenarioResult:
        path = write_result(self.out_dir, self.scenario, self.plant, self.config, runs, table)
        files = [path, *(self.out_dir / f"{r.name}_series.npz" for r in runs), *self.files]
        if any(r.realtime is not None for r in runs):
            summary += "\n\n" + realtime_markdown(runs)
        return ScenarioResult(self.scenario, json.loads(path.read_text()), path, files,
                              summary, self.notes)


def _rate_line(runs: list[RunRecord]) -> str:
    """"Success over 10 seeds: 10/10 (95 % CI 72–100 %)." (nothing for a single run)."""
    from .tables import rate_fields, rate_text

    if len(runs) < 2:
        return ""
    fields = rate_fields(runs)
    return (f"\n\nSuccess over {len(runs)} seeds: {rate_text(fields)}; closest to its limit: "
            f"{fields['closest_to_limit'] or '–'}.")


def run_sim(config: Config, *, plant: str = "hands", out_dir: str | Path,
            progress: bool = True, video: Path | None = None,
            run_walk: RunWalk | None = None, seeds: int = 1,
            workers: int = 1) -> ScenarioResult:
    """The paper's simulation (config: paper.toml + configs/sim.toml): QS for one step, then DS
    for three, chosen by the graph, once per seed; footprints_sim.png and euler_sim.png (the
    first seed)."""
    from .plots import plot_euler, plot_footprints, plot_graph_path

    s = _Session("sim", config, plant, out_dir, progress, video, run_walk, runs=1, seeds=seeds,
                 workers=workers)
    runs = s.walk_seeds([(config, "sim", config["walk.policy"])])["sim"]
    run = runs[0]
    s.files.append(plot_footprints(run, s.out_dir / "footprints_sim.png",
                                   box_length=config["box.size"][0],
                                   title="Footprints (paper: QS for one step, then DS for three)"))
    s.files.append(plot_euler(run, s.out_dir / "euler_sim.png"))
    s.files.append(plot_graph_path(run, config, s.out_dir / "graph_sim.png"))
    rows = summary_rows(runs)
    for row in rows:
        row["paper_modes"] = " ".join(PAPER_SIM_MODES)
    modes = tuple(step.mode for step in run.steps)
    summary = summary_markdown(rows) + (
        f"\n\nModes: {' '.join(modes) or 'none'}; the paper's simulation: "
        f"{' '.join(PAPER_SIM_MODES)}" + ("" if modes == PAPER_SIM_MODES else " (they differ)"))
    if len(runs) > 1:
        same = sum(tuple(st.mode for st in r.steps) == PAPER_SIM_MODES for r in runs)
        summary += f" (the paper's modes in {same}/{len(runs)} seeds)"
    return s.finish(runs, rows, summary + _rate_line(runs))


def run_exp1(config: Config, *, plant: str = "hands", out_dir: str | Path,
             progress: bool = True, video: Path | None = None,
             run_walk: RunWalk | None = None, seeds: int = 1,
             workers: int = 1) -> ScenarioResult:
    """The paper's Experiment 1: walk.steps (2) steps DS only, then QS only, each once per seed
    (sim.seed, sim.seed + 1, ...: the sensors' draws); Table 1 beside the paper's (table1.md,
    table1.json: the median time and the success rate over the seeds), euler_ds.png /
    euler_qs.png (the paper's Figs. dsCam, qsCam) and footprints_ds.png / footprints_qs.png (the
    first seed's runs)."""
    from .plots import plot_euler, plot_footprints

    s = _Session("exp1", config, plant, out_dir, progress, video, run_walk, runs=2, seeds=seeds,
                 workers=workers)
    walked = s.walk_seeds([(config.replace({"walk.policy": p}), p, p) for p in ("ds", "qs")])
    runs = {mode: walked[mode.lower()] for mode in ("DS", "QS")}
    for mode in ("DS", "QS"):
        policy = mode.lower()
        first = runs[mode][0]
        s.files.append(plot_euler(first, s.out_dir / f"euler_{policy}.png",
                                  title=f"Euler angles, {mode} only (paper: Fig. {policy}Cam)"))
        s.files.append(plot_footprints(first, s.out_dir / f"footprints_{policy}.png",
                                       box_length=config["box.size"][0]))
    rows = table1_rows(runs)
    markdown = table1_markdown(rows)
    (s.out_dir / "table1.md").write_text(markdown + "\n")
    (s.out_dir / "table1.json").write_text(json.dumps(rows, indent=2, allow_nan=False) + "\n")
    s.files += [s.out_dir / "table1.md", s.out_dir / "table1.json"]
    return s.finish(runs["DS"] + runs["QS"], rows, markdown)


def run_walk_scenario(config: Config, *, plant: str = "hands", out_dir: str | Path,
                      progress: bool = True, video: Path | None = None,
                      run_walk: RunWalk | None = None, seeds: int = 1,
                      workers: int = 1) -> ScenarioResult:
    """One walk as the configuration says (walk.policy, walk.steps or walk.distance), once per
    seed; footprints_walk.png and euler_walk.png (the first seed)."""
    from .plots import plot_euler, plot_footprints, plot_graph_path

    s = _Session("walk", config, plant, out_dir, progress, video, run_walk, runs=1, seeds=seeds,
                 workers=workers)
    runs = s.walk_seeds([(config, "walk", config["walk.policy"])])["walk"]
    run = runs[0]
    s.files.append(plot_footprints(run, s.out_dir / "footprints_walk.png",
                                   box_length=config["box.size"][0]))
    s.files.append(plot_euler(run, s.out_dir / "euler_walk.png"))
    s.files.append(plot_graph_path(run, config, s.out_dir / "graph_walk.png"))
    rows = summary_rows(runs)
    return s.finish(runs, rows, summary_markdown(rows) + _rate_line(runs))


# The paper's Table 2: (policy, bottle kg, the paper's outcome, the share of seeds that must
# give it for the row to hold: issue 13's targets).
PAPER_TABLE2 = (("ds", 0.35, True, 0.9), ("ds", 0.5, True, 0.9), ("ds", 1.0, False, 0.9),
                ("graph", 2.0, True, 0.95))
TABLE2_EXTENSION = (("graph", 3.0),)  # beyond the paper: switching with 3 kg
SWEEP_POLICIES = ("ds", "qs", "graph")
CARRIED_RATE = 0.9  # the sweep: a policy carries a bottle when this share of the seeds succeed


def row_holds(success_rate: float, paper_success: bool, required: float) -> bool:
    """A Table 2 row holds when at least ``required`` of its seeds give the paper's outcome."""
    return (success_rate if paper_success else 1.0 - success_rate) >= required - 1e-12


def heaviest_carried(sweep: list[dict], policy: str) -> float | None:
    """The heaviest bottle the policy carried with every lighter one also carried (None: not
    even the lightest)."""
    best = None
    for x in sorted((x for x in sweep if x["policy"] == policy), key=lambda x: x["bottle_kg"]):
        if x["success_rate"] < CARRIED_RATE - 1e-12:
            break
        best = x["bottle_kg"]
    return best


def _mass_name(policy: str, mass: float) -> str:
    return f"{policy}_{mass:.2f}kg".replace(".", "p")


def run_exp2(config: Config, *, plant: str = "hands", out_dir: str | Path,
             progress: bool = True, video: Path | None = None,
             run_walk: RunWalk | None = None, seeds: int = 1,
             workers: int = 1) -> ScenarioResult:
    """The paper's Experiment 2 (configs/exp2.toml): a bottle set on the box at
    disturbance.bottle.t, each walk once per seed. Table 2 (table2.md, table2.json) beside the
    paper's, each row a success rate over the seeds; with exp2.sweep_step_kg > 0 DS only, QS
    only and switching over 0..exp2.sweep_max_kg, plotted as success against bottle mass
    (success_vs_mass.png); footprints and Euler angles of the switching run with 2 kg (the
    first seed), the detection marked."""
    from .plots import plot_euler, plot_footprints, plot_success_vs_mass
    from .tables import rate_fields

    s = _Session("exp2", config, plant, out_dir, progress, video, run_walk, runs=2, seeds=seeds,
                 workers=workers)
    table_jobs = [(p, m) for p, m, *_ in PAPER_TABLE2] + list(TABLE2_EXTENSION)
    step = float(config["exp2.sweep_step_kg"])
    masses = (np.arange(0.0, float(config["exp2.sweep_max_kg"]) + 1e-9, step) if step > 0
              else np.zeros(0))
    sweep_jobs = [(p, round(float(m), 6)) for p in SWEEP_POLICIES for m in masses]
    keys = list(dict.fromkeys((p, round(m, 6)) for p, m in table_jobs + sweep_jobs))
    in_table = {(p, round(m, 6)) for p, m in table_jobs}
    sweep_only = {_mass_name(*k): int(config["exp2.sweep_seeds"]) for k in keys
                  if k not in in_table}
    walked = s.walk_seeds([(config.replace({"walk.policy": p, "disturbance.bottle.mass": m}),
                            _mass_name(p, m), p) for p, m in keys], sweep_only)
    done = {key: walked[_mass_name(*key)] for key in keys}

    rows = []
    for policy, mass, paper, required in PAPER_TABLE2 + tuple(
            (p, m, None, None) for p, m in TABLE2_EXTENSION):
        group = done[(policy, round(mass, 6))]
        run = group[0]
        detected = [d.detected_t for d in run.disturbances if d.detected_t is not None]
        row = {"run": run.name, "policy": policy, "bottle_kg": mass,
               "paper_success": paper, "required_rate": required,
               "modes": " ".join(st.mode for st in run.steps),
               "detected_t": detected[0] if detected else None,
               "switch_causes": ", ".join(sorted({m.cause for m in run.mode_switches}))}
        row.update(rate_fields(group))
        if len(group) == 1:
            row["failure"] = run.failure
        row["success"] = row["successes"] == row["runs"]
        row["holds"] = None if paper is None else row_holds(row["success_rate"], paper, required)
        rows.append(row)
    sweep = []
    if sweep_jobs:
        for policy, mass in sweep_jobs:
            group = done[(policy, mass)]
            fields = rate_fields(group)
            sweep.append({"policy": policy, "bottle_kg": mass,
                          "success": fields["successes"] == fields["runs"],
                          "success_rate": fields["success_rate"], "runs": fields["runs"],
                          "failure": fields["failure"]})
        s.files.append(plot_success_vs_mass(sweep, s.out_dir / "success_vs_mass.png"))
        (s.out_dir / "sweep.json").write_text(json.dumps(sweep, indent=2) + "\n")
        s.files.append(s.out_dir / "sweep.json")
    switching = done[("graph", 2.0)][0]
    s.files.append(plot_footprints(switching, s.out_dir / "footprints_graph_2kg.png",
                                   box_length=config["box.size"][0],
                                   title="Footprints, switching, 2 kg bottle"))
    s.files.append(plot_euler(switching, s.out_dir / "euler_graph_2kg.png",
                              title="Euler angles, switching, 2 kg bottle (red: bottle set, "
                                    "dashed: detected)"))
    markdown = table2_markdown(rows, sweep)
    (s.out_dir / "table2.md").write_text(markdown + "\n")
    (s.out_dir / "table2.json").write_text(json.dumps(rows, indent=2) + "\n")
    s.files += [s.out_dir / "table2.md", s.out_dir / "table2.json"]
    result = s.finish([r for group in done.values() for r in group], rows, markdown)
    # The scenario succeeds when the paper's pattern holds in every row's rate over the seeds
    # (DS only carries 0.35 and 0.5 kg and drops 1.0 kg in >= 90 % of them; switching carries
    # 2.0 kg in >= 95 %). Rows beyond the paper (3.0 kg) and the sweep are reported, not judged.
    result.outcome = all(r["holds"] for r in rows if r["paper_success"] is not None)
    return result


def table2_markdown(rows, sweep=()) -> str:
    def yes(v):
        return "—" if v is None else ("yes" if v else "no")

    from .tables import rate_text

    several = any(r.get("runs", 1) > 1 for r in rows)
    lines = ["Table 2: a bottle set on the box mid-walk (ours in simulation, the paper's on the "
             "robot)" + (f"; ours over {rows[0]['runs']} seeds (modes and detection: the first)"
                         if several else ""), "",
             "| Policy | Bottle (kg) | Success, paper | Success, ours | Holds | Modes "
             "| Detected at (s) | Switch cause | Failure | Closest to its limit |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        policy = {"ds": "DS only", "qs": "QS only"}.get(r["policy"], "DS + QS (switching)")
        det = "—" if r["detected_t"] is None else f"{r['detected_t']:.2f}"
        ours = rate_text(r) if r.get("runs", 1) > 1 else yes(r["success"])
        holds = "—" if r.get("holds") is None else (
            f"{yes(r['holds'])} (needs {100 * r['required_rate']:.0f} %)")
        lines.append(f"| {policy} | {r['bottle_kg']:g} | {yes(r['paper_success'])} "
                     f"| {ours} | {holds} | {r['modes']} | {det} "
                     f"| {r['switch_causes'] or '—'} | {r['failure'] or ''} "
                     f"| {r.get('closest_to_limit') or '—'} |")
    if sweep:
        lines += ["", "Sweep: largest bottle each policy carried (in >= "
                  f"{100 * CARRIED_RATE:.0f} % of the seeds) with every lighter one also carried:"]
        best = {p: heaviest_carried(list(sweep), p) for p in SWEEP_POLICIES}
        for policy in SWEEP_POLICIES:
            lines.append(f"- {policy}: "
                         f"{'none' if best[policy] is None else f'{best[policy]:g} kg'}")
        ds, qs = best["ds"], best["qs"]
        claim = (qs is not None and (ds is None or qs > ds))
        lines.append(f"- the paper's claim, QS only carries a heavier bottle than DS only: "
                     f"{'holds' if claim else 'does not hold'} here")
    return "\n".join(lines)


# Experiment 3's two variants: every detector (the hands' force residuals feel the push first),
# and the cameras alone, as the paper saw its push: the hands' thresholds out of reach.
EXP3_VARIANTS = (("exp3", {}),
                 ("exp3_cameras", {"sensing.force_residual_thr_n": 1e6,
                                   "sensing.force_difference_thr_n": 1e6}))
EXP3_REQUIRED_RATE = 0.9  # issue 13's target: the QS walk with the push succeeds on >= 9 of 10


def run_exp3(config: Config, *, plant: str = "hands", out_dir: str | Path,
             progress: bool = True, video: Path | None = None,
             run_walk: RunWalk | None = None, seeds: int = 1,
             workers: int = 1) -> ScenarioResult:
    """The paper's Experiment 3 (configs/exp3.toml): a push on the box while it walks in QS
    (exp3.qs_first: graph.beta_g = 0), once per seed with every detector and once with the
    cameras alone (EXP3_VARIANTS). The
    summary says which detector fired first in each; euler_exp3.png (estimated against true,
    the detection marked) and the footprints of the first seed with every detector. Succeeds
    when each variant succeeds on EXP3_REQUIRED_RATE of its seeds."""
    from .plots import plot_euler, plot_footprints, plot_graph_path
    from .tables import rate_fields, rate_text

    s = _Session("exp3", config, plant, out_dir, progress, video, run_walk,
                 runs=len(EXP3_VARIANTS), seeds=seeds, workers=workers)
    base = config.replace({"graph.beta_g": 0.0}) if config["exp3.qs_first"] else config
    done = s.walk_seeds([(base.replace(values) if values else base, name,
                          config["walk.policy"]) for name, values in EXP3_VARIANTS])
    run = done["exp3"][0]
    s.files.append(plot_euler(run, s.out_dir / "euler_exp3.png",
                              title="Euler angles, push mid-walk (red: push, dashed: detected)"))
    s.files.append(plot_footprints(run, s.out_dir / "footprints_exp3.png",
                                   box_length=config["box.size"][0]))
    s.files.append(plot_graph_path(run, config, s.out_dir / "graph_exp3.png"))
    runs = [r for name, _ in EXP3_VARIANTS for r in done[name]]
    rows = summary_rows(runs)
    summary = summary_markdown(rows)
    holds = []
    for name, _ in EXP3_VARIANTS:
        group = done[name]
        fields = rate_fields(group)
        holds.append(fields["success_rate"] >= EXP3_REQUIRED_RATE - 1e-12)
        summary += f"\n\n{name}: {_first_detections(group)}"
        if len(group) > 1:
            summary += (f" Success over {len(group)} seeds: {rate_text(fields)} (needs "
                        f"{EXP3_REQUIRED_RATE:.0%}); closest to its limit: "
                        f"{fields['closest_to_limit'] or '–'}.")
    if run.sensing is not None:
        summary += (f"\n\nCameras: {run.sensing['frames']} frame sets, estimate "
                    f"{run.sensing['estimate_ms_p50']:.1f} ms (p50); real-time factor "
                    f"{run.sensing['real_time_factor']:.2f} ({run.name}).")
    result = s.finish(runs, rows, summary)
    result.outcome = all(holds)
    return result


def _first_detections(runs: list[RunRecord]) -> str:
    """"push at 1.10 s, first detected by force at 1.12 s (10 of 10)." over a variant's seeds
    (every seed pushes at the same time: the config's)."""
    push = next((d for d in runs[0].disturbances if d.kind == "push"), None)
    firsts: dict[str, list[float]] = {}
    missed = 0
    for r in runs:
        after = [d for d in r.detections if push is None or d["t"] >= push.t - 1e-9]
        if not after:
            missed += 1
            continue
        firsts.setdefault(str(after[0]["cause"]), []).append(float(after[0]["t"]))
    text = f"push at {push.t:.2f} s" if push is not None else "no push"
    parts = [f"first detected by {cause} at {min(ts):.2f}"
             + (f"–{max(ts):.2f}" if max(ts) - min(ts) > 5e-3 else "")
             + f" s ({len(ts)} of {len(runs)})" for cause, ts in sorted(firsts.items())]
    if missed:
        parts.append(f"not detected in {missed} of {len(runs)}")
    return text + ", " + "; ".join(parts) + "."


def realtime_markdown(runs: list[RunRecord]) -> str:
    """The timing of the --realtime runs (RunRecord.realtime), one row per run."""
    lines = ["Real time (--realtime: the plant at wall-clock pace, the controller in its "
             "thread):", "",
             "| run | sim / wall (s) | real-time factor | late periods | stale commands "
             "| thread ticks (thread s / period) | overruns | missed | jitter p50 / p99 / max (µs) "
             "| tick p50 / p99 (µs) | scheduling |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        rt = r.realtime
        if rt is None:
            continue
        us = {k: 1e6 * rt[k] for k in ("jitter_p50_s", "jitter_p99_s", "jitter_max_s",
                                      "cycle_p50_s", "cycle_p99_s")}
        lines.append(
            f"| {r.name} | {rt['sim_s']:.2f} / {rt['wall_s']:.2f} | {rt['real_time_factor']:.3f} "
            f"| {rt['late_periods']} of {rt['periods']} | {rt['stale_commands']} "
            f"| {rt['ticks']} ({rt['thread_s'] / rt['thread_period_s']:.0f}) "
            f"| {rt['overruns']} | {rt['missed_deadlines']} "
            f"| {us['jitter_p50_s']:.0f} / {us['jitter_p99_s']:.0f} / {us['jitter_max_s']:.0f} "
            f"| {us['cycle_p50_s']:.0f} / {us['cycle_p99_s']:.0f} | {rt['os_note'] or '-'} |")
    return "\n".join(lines)


SCENARIOS: dict[str, Callable[..., ScenarioResult]] = {
    "sim": run_sim, "exp1": run_exp1, "exp2": run_exp2, "exp3": run_exp3,
    "walk": run_walk_scenario}


def run_scenario(name: str, config: Config, *, realtime: bool = False,
                 **kwargs: Any) -> ScenarioResult:
    """SCENARIOS[name](config, **kwargs); config should come from
    ``load_config(..., overlays=OVERLAYS[name])``. realtime: every walk runs with the plant at
    wall-clock pace against the controller's real-time thread (the driver's ``realtime=True``)."""
    try:
        scenario = SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r} (have: {', '.join(SCENARIOS)})") from None
    if realtime:
        driver = kwargs.get("run_walk") or _default_driver()
        kwargs["run_walk"] = functools.partial(driver, realtime=True)
    return scenario(config, **kwargs)
