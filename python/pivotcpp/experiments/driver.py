"""The drivers: step a plant against the C++ controller, then let the plant's record judge the
walk (pivotcpp.experiments.measure).

``run_walk(config, plant_name, name, policy, progress, video, realtime=False) -> RunRecord`` is
what the scenarios call (pivotcpp.experiments.scenarios). The plant comes from the registry
(``pivotcpp.sim.plant.make_plant``); the controller's settings from ``pivotcpp.settings``.
Lockstep (the default): each control period ``command = ctrl.tick(sensors)``, then
``sensors = plant.step(command)``. ``realtime=True`` (``pivotcpp run --realtime``,
docs/realtime.md): the controller ticks in its fixed-rate C++ thread (pivotcpp.realtime) while
the plant steps at wall-clock pace against the newest command; the record adds the timing
(``RunRecord.realtime``). Both loops share one set-up (``_Walk``).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from contextlib import ExitStack, closing

import numpy as np

from .. import _core, settings
from ..realtime import RealtimeController
from ..sim.plant import make_plant
from .faults import SensorChannel, check_fault_config
from .measure import SETTLE_S, Recorder, faults_record, measure, planned_end
from .results import RunRecord
from .sensing import SensingFeed

graph = _core.graph
model = _core.model
runtime = _core.runtime

__all__ = ["SETTLE_S", "run_walk", "run_walk_realtime"]


class _Walk:
    """What both loops set up the same way: the plant at rest, the controller's settings, the
    fault channel, the walk's target, the weight schedule and the recording."""

    def __init__(self, config: Mapping, plant, name: str, policy: str, video):
        self.config, self.plant, self.name, self.policy = config, plant, name, policy
        self.sensors = plant.reset()
        self.settings = settings.controller_settings(config, policy, plant.arm_settings())
        self.channel = SensorChannel(config)
        self.target = graph.WalkTarget(int(config["walk.steps"]),
                                       float(config["walk.distance"] or 0.0))
        self.timeout = float(config["walk.timeout_s"])
        self.schedule = sorted(config["graph.schedule"], key=lambda e: e["from_step"])
        self._applied = -1
        self.t0 = float(self.sensors["t"])
        self.recorder = Recorder(video, self.timeout)
        self.statuses: dict = {}

    def apply_schedule(self, steps_started: int, set_weights) -> None:
        """Weights that change during the walk (graph.schedule, e.g. the paper's simulation)."""
        for k, entry in enumerate(self.schedule):
            if k > self._applied and steps_started >= int(entry["from_step"]):
                set_weights(settings.cost_weights(entry))
                self._applied = k

    def record(self, t: float, command: Mapping, sensors: Mapping) -> bool:
        """Counts the command's status and records the sample; True when the walk is over."""
        self.statuses[command["status"]] = self.statuses.get(command["status"], 0) + 1
        return self.recorder.add(t, self.plant, command, sensors)

    def measure(self, walker, controller_faults, feed=None) -> RunRecord:
        rec = self.recorder
        record = measure(self.config, self.name, self.policy, walker, rec.series,
                         self.plant.measure(), self.t0, rec.t_done, self.timeout,
                         list(self.plant.disturbances_applied))
        record.faults = faults_record(self.channel, controller_faults, self.statuses, self.t0,
                                      feed)
        return record


def run_walk(config: Mapping, plant_name: str, name: str, policy: str, progress=None,
             video=None, realtime: bool = False) -> RunRecord:
    """Walks the box once in the plant under the C++ controller and measures the outcome:
    lockstep, or (realtime) against the controller's real-time thread (run_walk_realtime)."""
    if realtime:
        return run_walk_realtime(config, plant_name, name, policy, progress, video)
    check_fault_config(config, realtime=False)
    with make_plant(plant_name, config) as plant:
        walk = _Walk(config, plant, name, policy, video)
        channel, sensors, t0 = walk.channel, walk.sensors, walk.t0
        seen = channel.sensors if channel.enabled else (lambda s: s)
        feed = None
        if config["sensing.enabled"]:
            feed = SensingFeed(plant, config, channel)
            feed.capture(t0, immediate=True)
        ctrl = runtime.Controller(walk.settings)
        wall0 = time.monotonic()
        ctrl.start(feed.sensors(sensors) if feed else sensors, walk.target)
        walker = ctrl.walker
        euler_est = []
        while True:
            t = float(sensors["t"]) - t0
            walk.apply_schedule(walker.steps_started, walker.set_cost_weights)
            if channel.enabled:
                channel.controller(float(sensors["t"]), ctrl)
            if feed is not None:
                feed.capture(float(sensors["t"]))
                command = ctrl.tick(feed.sensors(seen(sensors)))
                euler_est.append(model.euler_from_quaternion(
                    np.asarray(ctrl.estimate["box_quaternion"], float)))
            else:
                command = ctrl.tick(seen(sensors))
            if walk.record(t, command, sensors):
                break
            if progress is not None:
                progress(t, max(t, planned_end(walker) - t0 + SETTLE_S))
            sensors = plant.step(command)
        wall = time.monotonic() - wall0
        record = walk.measure(walker, ctrl.faults, feed)
    if feed is not None:
        record.euler_est_deg = np.degrees(np.asarray(euler_est))
        record.sensing = _sensing_record(feed, wall, float(walk.recorder.series.t[-1]))
    return record


def _sensing_record(feed, wall_s: float, sim_s: float) -> dict:
    """RunRecord.sensing: the camera frames, their estimates' cost and the walk's pace."""
    return {"frames": feed.frames, "invalid_frames": feed.invalid,
            "estimate_ms_p50": float(np.percentile(feed.detect_s, 50) * 1e3),
            "estimate_ms_p99": float(np.percentile(feed.detect_s, 99) * 1e3),
            "wall_s": wall_s, "real_time_factor": sim_s / wall_s if wall_s > 0 else 0.0}


def run_walk_realtime(config: Mapping, plant_name: str, name: str, policy: str, progress=None,
                      video=None) -> RunRecord:
    """Walks the box once with the plant at wall-clock pace against the controller ticking in its
    fixed-rate C++ thread (pivotcpp.realtime.RealtimeController, every ``realtime.period_s``),
    and measures the outcome in the plant as run_walk does.

    Each control period k of the plant (``sim.control_period_s``): write the sensors, numbered k
    (``sensors["sequence"]``), wait for the first command the thread computed from them
    (``command["sensor_sequence"] == k``; after ``_ANSWER_PERIODS`` thread periods without one,
    the newest command is used and counted in ``stale_commands``), step the plant with it, then
    sleep until t_wall0 + (k + 1) period. A period whose work ends after its deadline is *late*
    and the next one starts at once (no catch-up burst). graph.schedule's weights go to the
    thread through its weights mailbox when the commands report the step reached. After the
    thread has stopped, the record reads its controller's walker (steps, mode switches, causes).
    RunRecord.realtime holds the timing.

    With the cameras, a due frame is rendered in the period (one camera per period on the
    mujoco plants) and estimated in the C++ vision thread (SensingFeed(threaded=True); docs/
    realtime.md); the rendering can make a period late. RunRecord.sensing as in lockstep."""
    check_fault_config(config, realtime=True)
    with ExitStack() as stack:
        plant = stack.enter_context(make_plant(plant_name, config))
        walk = _Walk(config, plant, name, policy, video)
        channel, sensors, t0 = walk.channel, walk.sensors, walk.t0
        feed = None
        if config["sensing.enabled"]:  # estimated in the vision thread, off the period
            feed = stack.enter_context(closing(SensingFeed(plant, config, channel,
                                                           threaded=True)))
            feed.capture(t0, immediate=True)
        seen = channel.sensors if channel.enabled else (lambda s: s)

        def given(plant_sensors):
            """What the thread is given: the channel's faults and noise, then the cameras."""
            return feed.sensors(seen(plant_sensors)) if feed is not None else seen(plant_sensors)
        loop = settings.loop_settings(config)
        walk.settings.period_s = loop.period_s  # the impedance integrates over the thread's
        period = float(config["sim.control_period_s"])
        # A walker planned from the same start, ticked by time only: the progress bar's estimate
        # of the walk's length, nothing else.
        planner = graph.Walker(graph.GaitGraph(walk.settings.graph))
        yaw0 = float(model.euler_from_quaternion(np.asarray(sensors["box_quaternion"], float))[2])
        planner.start(t0, np.asarray(sensors["box_position"], float), yaw0, walk.target)
        periods = late = stale = 0
        work = []
        thread_start = time.monotonic()
        with RealtimeController(walk.settings, loop, sensors=given(sensors),
                                target=walk.target) as rt:
            t_wall0 = deadline = time.monotonic()
            while True:
                begun = time.monotonic()
                t = float(sensors["t"]) - t0
                sensors["sequence"] = periods + 1
                if channel.enabled:
                    channel.loop(float(sensors["t"]), rt)
                if feed is not None:
                    feed.capture(float(sensors["t"]))
                rt.write_sensors(given(sensors))
                command, answered = _answer(rt, periods + 1, loop.period_s)
                stale += not answered
                walk.apply_schedule(int(command["steps_started"]), rt.set_cost_weights)
                if walk.record(t, command, sensors):
                    break
                if progress is not None:
                    planner.update(t + t0)
                    progress(t, max(t, planned_end(planner) - t0 + SETTLE_S))
                sensors = plant.step(command)
                periods += 1
                deadline += period
                now = time.monotonic()
                work.append(now - begun)
                if now < deadline:
                    time.sleep(deadline - now)
                else:  # late: count it and go on from now
                    late += 1
                    deadline = now
            wall = time.monotonic() - t_wall0
        thread_s = time.monotonic() - thread_start
        stats = rt.stats()
        # The thread has stopped: its controller is ours again.
        record = walk.measure(rt.controller.walker, rt.controller.faults)
        if record.faults is not None:
            record.faults["injected_overruns"] = int(rt.injected_overruns)
    sim_s = float(sensors["t"]) - t0
    work = np.asarray(work if work else [0.0])
    record.realtime = {
        "period_s": period, "thread_period_s": loop.period_s, "sim_s": sim_s, "wall_s": wall,
        "real_time_factor": sim_s / wall if wall > 0 else 0.0,
        "periods": periods, "late_periods": late, "stale_commands": stale,
        "work_p50_s": float(np.percentile(work, 50)), "work_p99_s": float(np.percentile(work, 99)),
        "work_max_s": float(work.max()), "thread_s": thread_s,
        "ticks": int(stats["ticks"]), "overruns": int(stats["overruns"]),
        "missed_deadlines": int(stats["missed_deadlines"]),
        "stale_sensor_ticks": int(rt.stale_sensor_ticks),
        **{k: float(stats[k]) for k in ("jitter_p50_s", "jitter_p99_s", "jitter_max_s",
                                        "cycle_p50_s", "cycle_p99_s")},
        "cycle_max_s": float(stats["max_cycle_s"]),
        "realtime_priority": bool(stats["realtime_priority"]), "os_note": str(stats["os_note"]),
        "notes": []}
    if feed is not None:
        record.sensing = _sensing_record(feed, wall, sim_s)
    return record


_ANSWER_PERIODS = 5  # thread periods the driver waits for the command answering its sensors


def _answer(rt: RealtimeController, sequence: int, thread_period: float):
    """(command, answered): the first command the thread computed from sensors number
    ``sequence``, or (after _ANSWER_PERIODS thread periods, or if the thread stopped) the
    newest one with answered False."""
    give_up = time.monotonic() + _ANSWER_PERIODS * thread_period
    while True:
        command = rt.read_command()
        if int(command["sensor_sequence"]) == sequence:
            return command, True
        if time.monotonic() > give_up or not rt.running:
            if not rt.running:
                rt.stop()  # re-raises the error the loop parked, if any
            return command, False
        time.sleep(thread_period / 10)
