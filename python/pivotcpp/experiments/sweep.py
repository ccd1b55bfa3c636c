"""Monte Carlo sweeps (``pivotcpp sweep``, docs/reliability.md): many walks on random
disturbances, frictions and masses, the switching controller beside DS only.

Trial i of a sweep with seed S draws its disturbance and its plant from
``numpy.random.default_rng((S, i))`` (``draw_trial``): the draw depends on (S, i) and the
configuration's nominal values only, never on the number of trials or the order they run in.
Each trial has one disturbance, a bottle or a push (even odds), and the box's mass and both
frictions scaled by up to +-20 % (and sensor noise when the build has the ``noise.*`` keys).
``run_trial`` walks the same draw twice through the lockstep driver
(pivotcpp.experiments.driver.run_walk): ``walk.policy = "graph"`` (DS or QS, switching on a
detection) and ``"ds"`` (DS only); the plant's verdict is the outcome.

``run_sweep`` runs the trials on a local process pool (one PyBullet client per process) or as
Ray tasks, appends one JSON line per finished trial to DIR/trials.jsonl (flushed and fsynced),
resumes from that file (skipping the trials it holds, refusing one written with another seed or
configuration), and writes DIR/summary.json, DIR/summary.md and DIR/success_vs_<var>.png.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import datetime
import hashlib
import json
import math
import multiprocessing
import os
import re
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import SCHEMA, Config

__all__ = ["DRAW_VARIABLES", "POLICIES", "SweepError", "SweepResult", "draw_trial",
           "read_trials", "run_sweep", "run_trial", "summarize", "wilson_interval"]

TRIALS_NAME = "trials.jsonl"
SUMMARY_NAME = "summary.json"
POLICIES = ("graph", "ds")  # the switching controller, and DS only
DRAW_VERSION = 1  # bump when draw_trial changes: a sweep written by another draw will not resume

# What each trial draws, uniformly in [lo, hi] (docs/reliability.md says why these ranges). The
# order is the order of the draw: append, never reorder, or old sweeps stop resuming.
DRAW_VARIABLES: tuple[tuple[str, float, float, str], ...] = (
    ("bottle_mass_kg", 0.0, 2.0, "bottle mass (kg); the paper's bottles: 0.35, 0.5, 1, 2 kg"),
    ("bottle_t_s", 0.6, 3.0, "bottle set at (s, plant time): the four DS steps' window"),
    ("push_force_n", 0.0, 40.0, "push force (N); exp3's push: 40 N"),
    ("push_tilt_deg", 0.0, 30.0, "push direction: angle from straight down (deg)"),
    ("push_azimuth_deg", -180.0, 180.0, "push direction: azimuth of its tilt (deg, world)"),
    ("push_t_s", 0.6, 3.0, "push starts at (s, plant time)"),
    ("box_mass_scale", 0.8, 1.2, "box.mass x this"),
    ("friction_table_scale", 0.8, 1.2, "friction.table x this"),
    ("friction_hand_scale", 0.8, 1.2, "friction.hand x this"),
    ("force_std_n", 0.0, 1.0, "wrist-force noise, std of each component (N)"),
    ("image_std", 0.0, 4.0, "camera image noise, std (gray levels)"),
)
# The noise keys another part of the project adds; the sweep uses them once they exist.
NOISE_KEYS = {"force_std_n": "noise.force_std_n", "image_std": "noise.image_std"}
# The variables plotted against success: (name in the draw record, label, trials it applies to).
PLOTTED = (("bottle_mass_kg", "bottle mass (kg)", "bottle"),
           ("bottle_t_s", "bottle set at (s)", "bottle"),
           ("push_force_n", "push force (N)", "push"),
           ("push_tilt_deg", "push tilt from straight down (deg)", "push"),
           ("push_t_s", "push starts at (s)", "push"),
           ("box_mass_kg", "box mass (kg)", None),
           ("friction_table", "table friction", None),
           ("friction_hand", "hand friction", None),
           ("force_std_n", "wrist-force noise std (N)", None),
           ("image_std", "image noise std (gray levels)", None))
_Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


class SweepError(ValueError):
    """A sweep that cannot start as asked (e.g. DIR holds another sweep): one line."""


def noise_available() -> bool:
    """Whether this build's configuration has the sensor-noise keys."""
    return all(key in SCHEMA for key in NOISE_KEYS.values())


def draw_trial(seed: int, index: int, nominal: Mapping[str, Any]) -> dict[str, Any]:
    """Trial ``index`` of the sweep with ``seed``: what it draws (``"draw"``, recorded in
    trials.jsonl) and the configuration keys that apply it (``"overrides"``).

    nominal: the configuration the ±20 % scales apply to (box.mass, friction.table,
    friction.hand). The generator is seeded by (seed, index) alone, and every variable is drawn
    in every trial (an unused one is discarded), so a trial's draw depends on nothing else."""
    rng = np.random.default_rng((int(seed), int(index)))
    kind = "bottle" if rng.random() < 0.5 else "push"
    u = rng.random(len(DRAW_VARIABLES))
    v = {name: lo + float(x) * (hi - lo) for (name, lo, hi, _), x in zip(DRAW_VARIABLES, u)}
    sim_seed = int(rng.integers(0, 2**31 - 1))
    tilt, azimuth = math.radians(v["push_tilt_deg"]), math.radians(v["push_azimuth_deg"])
    direction = [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth),
                 -math.cos(tilt)]
    draw: dict[str, Any] = {
        "kind": kind,
        "bottle_mass_kg": v["bottle_mass_kg"] if kind == "bottle" else None,
        "bottle_t_s": v["bottle_t_s"] if kind == "bottle" else None,
        "push_force_n": v["push_force_n"] if kind == "push" else None,
        "push_tilt_deg": v["push_tilt_deg"] if kind == "push" else None,
        "push_azimuth_deg": v["push_azimuth_deg"] if kind == "push" else None,
        "push_direction": direction if kind == "push" else None,
        "push_t_s": v["push_t_s"] if kind == "push" else None,
        "box_mass_kg": float(nominal["box.mass"]) * v["box_mass_scale"],
        "friction_table": float(nominal["friction.table"]) * v["friction_table_scale"],
        "friction_hand": float(nominal["friction.hand"]) * v["friction_hand_scale"],
        "force_std_n": None, "image_std": None, "sim_seed": sim_seed}
    overrides: dict[str, Any] = {
        "disturbance.bottle_mass": draw["bottle_mass_kg"] or 0.0,
        "disturbance.bottle_t": v["bottle_t_s"],
        "disturbance.push_force": draw["push_force_n"] or 0.0,
        "disturbance.push_direction": direction,
        "disturbance.push_t": v["push_t_s"],
        "box.mass": draw["box_mass_kg"], "friction.table": draw["friction_table"],
        "friction.hand": draw["friction_hand"], "sim.seed": sim_seed}
    if noise_available():
        for name, key in NOISE_KEYS.items():
            draw[name] = v[name]
            overrides[key] = v[name]
    return {"draw": draw, "overrides": overrides}


def _plain(value: Any) -> Any:
    """A Config value as plain JSON-ready (and picklable) data."""
    if isinstance(value, (tuple, list)):
        return [_plain(x) for x in value]
    if isinstance(value, Mapping):
        return {k: _plain(x) for k, x in value.items()}
    return value


def config_digest(config: Config, plant: str) -> str:
    """What a resumed sweep must share with the one that wrote trials.jsonl: the resolved base
    configuration, the plant, the draw (its variables and version) and whether noise applies."""
    doc = {"config": config.as_dict(), "plant": plant, "draw_version": DRAW_VERSION,
           "variables": [list(v[:3]) for v in DRAW_VARIABLES], "noise": noise_available()}
    text = json.dumps(doc, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---- the trial --------------------------------------------------------------------------------

def _outcome(run, wall_s: float) -> dict[str, Any]:
    detected = [d.detected_t for d in run.disturbances if d.detected_t is not None]
    return {"success": bool(run.success), "failure": run.failure,
            "duration_s": float(run.duration_s),
            "final_position_error_m": float(run.final_position_error_m),
            "final_yaw_error_deg": float(run.final_yaw_error_deg),
            "max_support_slip_m": float(run.max_support_slip_m),
            "max_tilt_deg": float(run.max_tilt_deg),
            "modes": " ".join(s.mode for s in run.steps),
            "disturbance_t": run.disturbances[0].t if run.disturbances else None,
            "detected_t": float(detected[0]) if detected else None,
            "mode_switches": [m.to_json() for m in run.mode_switches],
            "holds": int(run.holds["count"]) if run.holds else 0,
            "held_s": float(run.holds["held_s"]) if run.holds else 0.0,
            "wall_s": wall_s}


def _exception_text(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def run_trial(task: Mapping[str, Any]) -> dict[str, Any]:
    """Walks one trial: its draw under each policy, through the lockstep driver. Returns the
    trial's line of trials.jsonl. A walk that raises becomes ``{"error": "Type: message"}`` in
    its policy's place (and the line's ``"error"``), so that one bad draw cannot stop a sweep.

    task: {"index", "seed", "plant", "digest", "config" (flat {key: value}), "draw",
    "overrides", "run_walk" (None: the driver's)}."""
    started = time.monotonic()
    run_walk = task.get("run_walk")
    if run_walk is None:
        from .driver import run_walk
    line: dict[str, Any] = {"trial": task["index"], "seed": task["seed"], "plant": task["plant"],
                            "config_digest": task["digest"], "draw": task["draw"]}
    errors = []
    for policy in POLICIES:
        t0 = time.monotonic()
        try:
            config = Config(task["config"]).replace({**task["overrides"], "walk.policy": policy})
            run = run_walk(config, task["plant"], f"trial{task['index']}_{policy}", policy,
                           None, None)
            line[policy] = _outcome(run, time.monotonic() - t0)
        except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
            line[policy] = {"error": _exception_text(exc), "wall_s": time.monotonic() - t0}
            errors.append(f"{policy}: {line[policy]['error']}")
    line["error"] = "; ".join(errors) or None
    line["wall_s"] = time.monotonic() - started
    line["finished_at"] = datetime.datetime.now(datetime.timezone.utc).isoformat(
        timespec="seconds")
    return line


def _crashed_line(task: Mapping[str, Any], text: str) -> dict[str, Any]:
    """The line of a trial whose worker process died under it (no Python exception to catch)."""
    line = {"trial": task["index"], "seed": task["seed"], "plant": task["plant"],
            "config_digest": task["digest"], "draw": task["draw"]}
    for policy in POLICIES:
        line[policy] = {"error": text, "wall_s": 0.0}
    line.update(error=text, wall_s=0.0, finished_at=datetime.datetime.now(
        datetime.timezone.utc).isoformat(timespec="seconds"))
    return line


# ---- trials.jsonl --------------------------------------------------------------------------------

def read_trials(path: Path, *, repair: bool = False) -> dict[int, dict[str, Any]]:
    """The trials a trials.jsonl holds, by index (the first line of an index wins). A last line
    without its newline (the sweep was killed while writing it) is ignored, and with ``repair``
    cut off the file so that the next line starts clean; a bad line elsewhere is a SweepError."""
    if not path.exists():
        return {}
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if repair and end < len(data):
        with open(path, "r+b") as f:
            f.truncate(end)
            f.flush()
            os.fsync(f.fileno())
    trials: dict[int, dict[str, Any]] = {}
    for number, raw in enumerate(data[:end].splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            line = json.loads(raw)
            index = line["trial"]
        except (ValueError, KeyError, TypeError):
            raise SweepError(f"{path}:{number}: not a trial line (a sweep writes one JSON object "
                             f"per line): move the file away to start again") from None
        if not isinstance(index, int) or isinstance(index, bool) or index < 0:
            raise SweepError(f"{path}:{number}: trial must be an integer >= 0, got {index!r}")
        trials.setdefault(index, line)
    return trials


def _check_resumable(path: Path, trials: Mapping[int, Mapping[str, Any]], seed: int,
                     digest: str, plant: str) -> None:
    for index, line in sorted(trials.items()):
        if line.get("seed") != seed:
            raise SweepError(f"{path} holds a sweep with --seed {line.get('seed')} (trial "
                             f"{index}), not {seed}: use that seed to resume, or another --out")
        if line.get("plant") != plant:
            raise SweepError(f"{path} holds a sweep on --plant {line.get('plant')}, not {plant}: "
                             f"use that plant to resume, or another --out")
        if line.get("config_digest") != digest:
            raise SweepError(f"{path} holds a sweep with another configuration (digest "
                             f"{line.get('config_digest')}, this one {digest}): resume with the "
                             f"same --config/--set, or use another --out")


@contextlib.contextmanager
def _locked_log(path: Path):
    """trials.jsonl opened for appending, locked against a second sweep on the same DIR."""
    import fcntl

    with open(path, "ab") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"{path}: another sweep is writing it (wait for it, or use another "
                             f"--out)") from None
        yield f


def _append(f, line: Mapping[str, Any]) -> None:
    f.write(json.dumps(line, allow_nan=False).encode() + b"\n")
    f.flush()
    os.fsync(f.fileno())


# ---- backends ---------------------------------------------------------------------------------

def _worker_init() -> None:
    # Ctrl-C reaches the whole process group: the sweep's process stops the workers itself.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _new_pool(workers: int) -> cf.ProcessPoolExecutor:
    # spawn, not fork: a worker starts clean (no copied threads, no inherited PyBullet state).
    return cf.ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                                  mp_context=multiprocessing.get_context("spawn"))


def _stop_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Stops the pool now, trials in flight included (their lines are not written)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    # Before 3.14 there is no public way: shutdown() forgets the processes, so take them first.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()


def _local_results(tasks: list[dict], workers: int) -> Iterator[dict[str, Any]]:
    """Trial lines as they finish, from a pool of ``workers`` processes. At most ``workers``
    trials are in flight, so a worker that dies takes only those with it: each is then run
    alone in a fresh process, and recorded as an error if that process dies too."""
    queue = list(reversed(tasks))
    pool = _new_pool(workers)
    running: dict[cf.Future, dict] = {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                task = queue.pop()
                running[pool.submit(run_trial, task)] = task
            done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            broken = []
            for future in done:
                task = running.pop(future)
                try:
                    yield future.result()
                except cf.process.BrokenProcessPool:
                    broken.append(task)
            if broken:
                broken += running.values()
                running.clear()
                _stop_pool(pool)
                for task in sorted(broken, key=lambda t: t["index"]):
                    yield _alone(task)
                pool = _new_pool(workers)
    finally:
        _stop_pool(pool)


def _alone(task: dict) -> dict[str, Any]:
    pool = _new_pool(1)
    try:
        return pool.submit(run_trial, task).result()
    except cf.process.BrokenProcessPool:
        return _crashed_line(task, "the worker process died during the trial (twice)")
    finally:
        _stop_pool(pool)


def _ray_results(tasks: list[dict], address: str) -> Iterator[dict[str, Any]]:
    """Trial lines as they finish, from Ray tasks (one CPU each): ``address`` is ray.init's —
    "local" starts a Ray instance on this machine for the sweep, "auto" joins a running one
    (``ray start --head``), else an address (host:port, or ray://host:port for Ray Client)."""
    try:
        import ray
    except ModuleNotFoundError:
        raise SweepError("--ray needs Ray: pip install 'pivotcpp[ray]' (ray>=2.9)") from None
    kwargs: dict[str, Any] = {"address": address, "include_dashboard": False,
                              "logging_level": "error", "log_to_driver": False}
    if address == "local":
        # Workers of a local instance run from this machine's files: hand them our sys.path
        # (a working copy on PYTHONPATH, a relative entry) as absolute paths.
        paths = [str(Path(p).resolve()) for p in os.environ.get("PYTHONPATH", "").split(
            os.pathsep) if p]
        if paths:
            kwargs["runtime_env"] = {"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}}
        kwargs["object_store_memory"] = 256 * 1024 * 1024  # results are small dicts
    running: dict[Any, dict] = {}
    try:
        ray.init(**kwargs)
    except Exception as exc:  # noqa: BLE001 - Ray raises ConnectionError, ValueError, ...
        raise SweepError(f"--ray {address}: cannot start or join Ray "
                         f"({_exception_text(exc)})") from None
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(run_trial)
        slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = list(reversed(tasks))
        while queue or running:
            while queue and len(running) < slots:
                task = queue.pop()
                running[remote.remote(task)] = task
            (ref,), _ = ray.wait(list(running), num_returns=1)
            task = running.pop(ref)
            try:
                yield ray.get(ref)
            except ray.exceptions.RayError as exc:  # the worker died, or Ray lost the task
                yield _crashed_line(task, f"Ray: {type(exc).__name__}: "
                                          f"{str(exc).splitlines()[0] if str(exc) else ''}")
    finally:
        for ref in running:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        ray.shutdown()


# ---- the sweep ---------------------------------------------------------------------------------

@dataclass
class SweepResult:
    """What run_sweep did: the summary document, the files written, the trials run now."""

    summary: dict[str, Any]
    files: list[Path]
    ran: int
    markdown: str

    @property
    def errors(self) -> int:
        return int(self.summary["errors"])


def run_sweep(config: Config, *, plant: str = "hands", trials: int, seed: int,
              out_dir: str | Path, workers: int | None = None, ray_address: str | None = None,
              progress: bool = True, run_walk: Callable | None = None) -> SweepResult:
    """Runs trials 0..trials-1 of the sweep (seed, config, plant) that DIR/trials.jsonl does not
    hold yet, appending each as it finishes, then writes the summary and the plots.

    config: the base configuration (the sweep sets the drawn keys and walk.policy per walk).
    workers: local processes (default os.cpu_count()); ray_address: run as Ray tasks instead.
    run_walk: the driver (default pivotcpp.experiments.driver.run_walk); a replacement must be
    picklable by reference (a module-level function) for the process pool.
    Raises SweepError (DIR holds another sweep, Ray cannot start) before running anything."""
    if trials < 1:
        raise SweepError(f"--trials must be >= 1, got {trials}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    path = out / TRIALS_NAME
    digest = config_digest(config, plant)
    flat = {key: _plain(config[key]) for key in config}
    started = time.monotonic()
    with _locked_log(path) as log:
        done = read_trials(path, repair=True)
        _check_resumable(path, done, seed, digest, plant)
        todo = [i for i in range(trials) if i not in done]
        tasks = [{"index": i, "seed": seed, "plant": plant, "digest": digest, "config": flat,
                  "run_walk": run_walk, **draw_trial(seed, i, config)} for i in todo]
        workers = max(1, workers or os.cpu_count() or 1)
        backend = f"ray {ray_address}" if ray_address is not None else f"{workers} processes"
        if tasks:
            if ray_address is not None:
                results = _ray_results(tasks, ray_address)
            else:
                results = _local_results(tasks, min(workers, len(tasks)))
            with _TrialBar(trials, [done[i] for i in done if i < trials], progress) as bar, \
                    contextlib.closing(results), _terminate_as_interrupt():
                for line in results:
                    _append(log, line)
                    done[line["trial"]] = line
                    bar.add(line)
    lines = [done[i] for i in range(trials) if i in done]
    summary = summarize(lines, trials=trials, seed=seed, plant=plant, config=config,
                        digest=digest, wall_s=time.monotonic() - started, ran=len(todo),
                        backend=backend)
    summary["ranges_absolute"] = {k: list(v) for k, v in variable_ranges(config).items()}
    files = [path]
    summary["plots"] = []
    bounds = variable_ranges(config)
    for name, label, kind in PLOTTED:
        plot = plot_success_vs(lines, name, label, kind, bounds[name],
                               out / f"success_vs_{name}.png")
        if plot is not None:
            files.append(plot)
            summary["plots"].append(plot.name)
    (out / SUMMARY_NAME).write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    markdown = summary_markdown(summary)
    (out / "summary.md").write_text(markdown + "\n")
    files += [out / SUMMARY_NAME, out / "summary.md"]
    return SweepResult(summary, files, len(todo), markdown)


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM (kill) stops the sweep like Ctrl-C: the workers are stopped, the lines written
    stay (the main thread only: signals cannot be set elsewhere)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class _TrialBar:
    """A tqdm bar over trials with the running success counts of both policies."""

    def __init__(self, total: int, done: list[dict], enabled: bool):
        self.counts = Counter()
        for line in done:
            self._count(line)
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=len(done), desc="sweep", unit="trial",
                             file=sys.stderr, mininterval=0.5, dynamic_ncols=True)
            self._bar.set_postfix_str(self._text(), refresh=False)

    def _count(self, line: Mapping[str, Any]) -> None:
        self.counts["n"] += 1
        for policy in POLICIES:
            self.counts[policy] += _succeeded(line, policy)

    def _text(self) -> str:
        n = self.counts["n"]
        return ", ".join(f"{p} {self.counts[p]}/{n}" for p in POLICIES)

    def add(self, line: Mapping[str, Any]) -> None:
        self._count(line)
        if self._bar is not None:
            self._bar.set_postfix_str(self._text(), refresh=False)
            self._bar.update(1)

    def __enter__(self) -> _TrialBar:
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()


# ---- summary --------------------------------------------------------------------------------

def _succeeded(line: Mapping[str, Any], policy: str) -> bool:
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


def failure_reason(outcome: Mapping[str, Any]) -> str | None:
    """A failure's reason without its numbers ("the support foot slipped # mm (> # mm)"), or
    "raised <Type>" for a walk that raised; None for a success."""
    if "error" in outcome:
        return "raised " + outcome["error"].split(":", 1)[0]
    if outcome.get("success"):
        return None
    return re.sub(r"-?\d+(\.\d+)?", "#", outcome.get("failure") or "no reason given")


def _rates(lines: list[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(lines)
    out: dict[str, Any] = {"trials": n, "success_rate": {}, "successes": {}, "wilson95": {}}
    for policy in POLICIES:
        k = sum(_succeeded(line, policy) for line in lines)
        out["successes"][policy] = k
        out["success_rate"][policy] = k / n if n else None
        out["wilson95"][policy] = list(wilson_interval(k, n))
    return out


def ds_phase(t: float, config: Mapping[str, Any]) -> str:
    """The edge of the DS walk's plan under way at time t (s from the start): "start" (REST ->
    SS), "step k swing" (SS -> DS), "step k lift" (DS -> SS), "set down" (the last DS -> REST),
    "after". Both policies walk DS until a detection, so this is where a disturbance met them."""
    end = 0.0
    for name, duration in _ds_edges(config):
        end += duration
        if t < end:
            return name
    return "after"


def _ds_edges(config: Mapping[str, Any]) -> list[tuple[str, float]]:
    rest, swing, lift = (float(config[k]) for k in ("graph.rest_s", "graph.ds_swing_s",
                                                   "graph.ds_lift_s"))
    steps = int(config["walk.steps"])
    edges = [("start", rest)]
    for k in range(1, steps + 1):
        edges.append((f"step {k} swing", swing))
        edges.append((f"step {k} lift", lift) if k < steps else ("set down", rest))
    return edges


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
        out.append({"trial": x["trial"], "kind": x["draw"]["kind"], "size": size, "t": t,
                    "phase": ds_phase(t, config), "detected_t": detected,
                    "detected_phase": None if detected is None else ds_phase(detected, config),
                    "modes": o.get("modes"), "failure": o.get("failure") or o.get("error")})
    return out


def summarize(lines: list[Mapping[str, Any]], *, trials: int, seed: int, plant: str,
              config: Config, digest: str, wall_s: float, ran: int, backend: str
              ) -> dict[str, Any]:
    """summary.json's document from the trial lines (trials 0..trials-1 that are done)."""
    doc = _rates(lines)
    doc.update(requested=trials, seed=seed, plant=plant, backend=backend)
    doc["errors"] = sum(1 for line in lines if line.get("error"))
    doc["by_kind"] = {kind: _rates([x for x in lines if x["draw"]["kind"] == kind])
                      for kind in ("bottle", "push")}
    doc["failures_by_reason"] = {
        policy: dict(Counter(r for r in (failure_reason(x[policy]) for x in lines)
                             if r is not None).most_common()) for policy in POLICIES}
    doc["switched"] = {policy: sum(bool(x[policy].get("mode_switches")) for x in lines)
                       for policy in POLICIES}
    doc["detected"] = {policy: sum(x[policy].get("detected_t") is not None for x in lines)
                       for policy in POLICIES}
    phases: dict[str, list] = {}
    for x in lines:
        phases.setdefault(ds_phase(_magnitude(x["draw"])[1], config), []).append(x)
    order = [name for name, _ in _ds_edges(config)] + ["after"]
    doc["by_phase"] = {phase: _rates(phases[phase]) for phase in order if phase in phases}
    # Where the switching controller's first detection fell: a re-plan during a swing re-aims the
    # swing in progress, one during a lift takes effect at the next node (docs/graph.md).
    seen: dict[str, list] = {}
    for x in lines:
        t = x["graph"].get("detected_t")
        edge = "not detected" if t is None else ds_phase(t, config)
        edge = edge.split(" ")[-1] if edge.startswith("step") else edge  # swing, lift
        seen.setdefault(edge, []).append(x)
    doc["by_detection_edge"] = {edge: _rates(group) for edge, group in sorted(seen.items())}
    doc["failed"] = {policy: _failed(lines, policy, config) for policy in POLICIES}
    doc["ranges"] = {name: {"low": lo, "high": hi, "meaning": meaning}
                     for name, lo, hi, meaning in DRAW_VARIABLES}
    doc["drawn"] = {}
    for name, _label, _kind in PLOTTED:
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
    """summary.md: the rates with their intervals, by kind, the failure reasons, the ranges."""
    names = {"graph": "DS + QS (switching)", "ds": "DS only"}
    lines = [f"Monte Carlo sweep: {doc['trials']} of {doc['requested']} trials, seed "
             f"{doc['seed']}, plant {doc['plant']} ({doc['backend']})", "",
             "| Policy | Success | 95 % interval (Wilson) | bottle trials | push trials |",
             "|---|---|---|---|---|"]
    for policy in POLICIES:
        lo, hi = doc["wilson95"][policy]
        kinds = []
        for kind in ("bottle", "push"):
            k = doc["by_kind"][kind]
            kinds.append(f"{k['successes'][policy]}/{k['trials']}")
        lines.append(f"| {names[policy]} | {doc['successes'][policy]}/{doc['trials']} = "
                     f"{_percent(doc['success_rate'][policy])} | {_percent(lo)} – "
                     f"{_percent(hi)} | {kinds[0]} | {kinds[1]} |")
    lines += ["", f"Walks that raised: {doc['errors']} trial(s). Detections: graph "
                  f"{doc['detected']['graph']}, ds {doc['detected']['ds']}; mode switches: graph "
                  f"{doc['switched']['graph']}.", "", "Failures by reason:", ""]
    for policy in POLICIES:
        reasons = doc["failures_by_reason"][policy]
        lines.append(f"- {names[policy]}: " + ("none" if not reasons else "; ".join(
            f"{count} × {reason}" for reason, count in reasons.items())))
    for title, first, key in (
            ("Success by the DS edge under way when the disturbance came (both policies walk DS "
             "until a detection):", "edge", "by_phase"),
            ("Success by the DS edge under way at the switching controller's first detection:",
             "detected during", "by_detection_edge")):
        lines += ["", title, "", f"| {first} | trials | DS + QS (switching) | DS only |",
                  "|---|---|---|---|"]
        lines += [f"| {name} | {r['trials']} | {r['successes']['graph']} | "
                  f"{r['successes']['ds']} |" for name, r in doc[key].items()]
    lines += ["", "Failures of the switching controller:", "",
              "| trial | disturbance | at (s) | edge | detected (s) | modes | failure |",
              "|---|---|---|---|---|---|---|"]
    for f in doc["failed"]["graph"]:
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
                    bounds: tuple[float, float], path: Path) -> Path | None:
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
    styles = {"graph": ("tab:blue", "o", "DS + QS (switching)"),
              "ds": ("tab:orange", "s", "DS only")}
    shift = 0.06 * (edges[1] - edges[0])
    counts = np.bincount(which, minlength=len(centres))
    for j, policy in enumerate(POLICIES):
        colour, marker, legend = styles[policy]
        ok = np.asarray([_succeeded(x, policy) for x in chosen], bool)
        xs, rates, lows, highs = [], [], [], []
        for b in range(len(centres)):
            n = int(counts[b])
            if n == 0:
                continue
            k = int(ok[which == b].sum())
            lo, hi = wilson_interval(k, n)
            xs.append(centres[b] + (j - 0.5) * shift)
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
