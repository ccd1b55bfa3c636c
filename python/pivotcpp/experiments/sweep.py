"""Monte Carlo sweeps (``pivotcpp sweep``, docs/reliability.md): many walks on random
disturbances, frictions and masses, each policy on the same draws.

Trial i of a sweep with seed S draws its disturbance and its plant from
``numpy.random.default_rng((S, i))`` (``draw_trial``): the draw depends on (S, i) and the
configuration's nominal values only, never on the number of trials or the order they run in.
Each trial has one disturbance, a bottle or a push (even odds), and the box's mass and both
frictions scaled by up to +-20 % (and sensor noise when the build has the ``noise.*`` keys).
``run_trial`` walks the same draw once per policy through the lockstep driver
(pivotcpp.experiments.driver.run_walk): by default ``graph`` (DS or QS, switching on a
detection) and ``ds`` (DS only); ``--policies`` picks any of ``sweep_draw.POLICIES``, QS only
and the switching controller's ablations included. The plant's verdict is the outcome.

``run_sweep`` runs the trials on a local process pool (one PyBullet client per process) or as
Ray tasks, appends one JSON line per finished trial to DIR/trials.jsonl (flushed and fsynced),
resumes from that file (skipping the trials it holds, refusing one written with another seed or
configuration), and writes DIR/summary.json, DIR/summary.md and DIR/success_vs_<var>.png.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import datetime
import json
import multiprocessing
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Config
from .sweep_draw import (
    DEFAULT_DRAW,
    DEFAULT_POLICIES,
    DRAW_VARIABLES,
    DRAWS,
    POLICIES,
    SUMMARY_NAME,
    TRIALS_NAME,
    SweepError,
    config_digest,
    draw_trial,
    draw_variables,
    noise_available,
    parse_policies,
)
from .sweep_summary import (
    plot_success_vs,
    plotted,
    succeeded,
    summarize,
    summary_markdown,
    wilson_interval,
)

__all__ = ["DEFAULT_POLICIES", "DRAWS", "DRAW_VARIABLES", "POLICIES", "SUMMARY_NAME", "TRIALS_NAME",
           "SweepError", "SweepResult", "draw_trial", "noise_available", "parse_policies",
           "read_trials", "run_sweep", "run_trial", "summarize", "wilson_interval"]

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
    "overrides", "policies" (names in POLICIES; default DEFAULT_POLICIES), "run_walk" (None:
    the driver's)}. Every policy walks the same draw: the same overrides, the same sim.seed."""
    started = time.monotonic()
    run_walk = task.get("run_walk")
    if run_walk is None:
        from .driver import run_walk
    line: dict[str, Any] = {"trial": task["index"], "seed": task["seed"], "plant": task["plant"],
                            "config_digest": task["digest"], "draw": task["draw"]}
    errors = []
    for policy in task.get("policies", DEFAULT_POLICIES):
        variant = POLICIES[policy]
        t0 = time.monotonic()
        try:
            config = Config(task["config"]).replace(
                {**task["overrides"], **variant.keys, "walk.policy": variant.walk_policy})
            run = run_walk(config, task["plant"], f"trial{task['index']}_{policy}",
                           variant.walk_policy, None, None)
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
    for policy in task.get("policies", DEFAULT_POLICIES):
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
              progress: bool = True, run_walk: Callable | None = None,
              policies: tuple[str, ...] | str = DEFAULT_POLICIES,
              draw: str = DEFAULT_DRAW) -> SweepResult:
    """Runs trials 0..trials-1 of the sweep (seed, config, plant) that DIR/trials.jsonl does not
    hold yet, appending each as it finishes, then writes the summary and the plots.

    config: the base configuration (the sweep sets the drawn keys and walk.policy per walk).
    workers: local processes (default os.cpu_count()); ray_address: run as Ray tasks instead.
    policies: the controllers every draw is walked with (names in POLICIES, or "graph,ds,qs");
    the first is the one the others are paired against in the summary. draw: "narrow" or
    "wide" or "horizontal" (docs/reliability.md, "The narrow draw", "The wide draw").
    run_walk: the driver (default pivotcpp.experiments.driver.run_walk); a replacement must be
    picklable by reference (a module-level function) for the process pool.
    Raises SweepError (DIR holds another sweep, Ray cannot start) before running anything."""
    if trials < 1:
        raise SweepError(f"--trials must be >= 1, got {trials}")
    policies = parse_policies(policies if isinstance(policies, str) else ",".join(policies))
    draw_variables(draw)  # SweepError naming the choices
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    path = out / TRIALS_NAME
    digest = config_digest(config, plant, policies, draw)
    flat = config.configured()  # not config[key]: that would fix the model at the nominal box
    started = time.monotonic()
    with _locked_log(path) as log:
        done = read_trials(path, repair=True)
        _check_resumable(path, done, seed, digest, plant)
        todo = [i for i in range(trials) if i not in done]
        tasks = [{"index": i, "seed": seed, "plant": plant, "digest": digest, "config": flat,
                  "policies": policies, "run_walk": run_walk,
                  **draw_trial(seed, i, config, draw, plant)}
                 for i in todo]
        workers = max(1, workers or os.cpu_count() or 1)
        backend = f"ray {ray_address}" if ray_address is not None else f"{workers} processes"
        if tasks:
            if ray_address is not None:
                results = _ray_results(tasks, ray_address)
            else:
                results = _local_results(tasks, min(workers, len(tasks)))
            with _TrialBar(trials, [done[i] for i in done if i < trials], progress,
                           policies) as bar, \
                    contextlib.closing(results), _terminate_as_interrupt():
                for line in results:
                    _append(log, line)
                    done[line["trial"]] = line
                    bar.add(line)
    lines = [done[i] for i in range(trials) if i in done]
    summary = summarize(lines, trials=trials, seed=seed, plant=plant, config=config,
                        digest=digest, wall_s=time.monotonic() - started, ran=len(todo),
                        backend=backend, policies=policies, draw=draw)
    shown = plotted(draw, config)
    summary["ranges_absolute"] = {name: list(bounds) for name, _, _, bounds in shown}
    files = [path]
    summary["plots"] = []
    for name, label, kind, bounds in shown:
        plot = plot_success_vs(lines, name, label, kind, bounds,
                               out / f"success_vs_{name}.png", policies)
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
    """A tqdm bar over trials with the running success counts of every policy."""

    def __init__(self, total: int, done: list[dict], enabled: bool,
                 policies: tuple[str, ...] = DEFAULT_POLICIES):
        self.policies = policies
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
        for policy in self.policies:
            self.counts[policy] += succeeded(line, policy)

    def _text(self) -> str:
        n = self.counts["n"]
        return ", ".join(f"{p} {self.counts[p]}/{n}" for p in self.policies)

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


