"""The drivers: step a plant against the C++ controller and measure the walk in the plant (never
from the controller's own belief).

``run_walk(config, plant_name, name, policy, progress, video, realtime=False) -> RunRecord`` is
what the scenarios call (pivotcpp.experiments.scenarios). Lockstep (the default): each control
period ``command = ctrl.tick(sensors)``, then ``sensors = plant.step(command)``.
``realtime=True`` (``pivotcpp run --realtime``, docs/realtime.md): the controller ticks in its
fixed-rate C++ thread (pivotcpp.realtime) while the plant steps at wall-clock pace against the
newest command; the record adds the timing (``RunRecord.realtime``).
``controller_settings(config, policy)`` maps the scenario config onto the C++
ControllerSettings; it is the one place where config keys meet the controller's fields.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .. import _core
from ..realtime import RealtimeController
from ..sim import HandsPlant
from ..sim.sda5f import Sda5fPlant
from .faults import SensorChannel, check_fault_config
from .results import Disturbance, Footprint, ModeSwitch, RunRecord, Step
from .sensing import SensingFeed, apply_sensing_settings

graph = _core.graph
model = _core.model
runtime = _core.runtime

RIGHT_FOOT, LEFT_FOOT = graph.RIGHT_FOOT_VERTEX, graph.LEFT_FOOT_VERTEX  # the hind feet
SETTLE_S = 0.3  # simulated time after the rest pose is reached, before the final measurement

_POLICIES = {"graph": graph.Policy.graph, "ds": graph.Policy.ds_only, "qs": graph.Policy.qs_only}
PLANTS = ("hands", "sda5f")


def controller_settings(config: Mapping, policy: str | None = None, arms=None):
    """ControllerSettings from the resolved scenario config (pivotcpp.config.Config).

    arms: the plant's ``runtime.ArmSettings`` (``Sda5fPlant.arm_settings()``) for a plant with
    arms; its gains are set here from ``arms.*``. None: the controller commands hands only."""
    policy = policy or config["walk.policy"]
    if policy not in _POLICIES:
        raise ValueError(f"walk.policy must be one of {sorted(_POLICIES)}, got {policy!r}")
    s = runtime.ControllerSettings()
    size = np.asarray(config["box.size"], float)
    s.box_size_m = size
    s.box_mass_kg = float(config["box.mass"])
    s.contact_ahead_m = float(config["hands.contact_ahead"])
    s.ball_radius_m = float(config["hands.ball_radius"])
    s.min_squeeze_n = float(config["hands.min_squeeze_n"])
    s.period_s = float(config["sim.control_period_s"])
    imp = s.impedance
    imp.mass = np.full(3, float(config["impedance.mass"]))
    imp.damping = np.full(3, float(config["impedance.damping"]))
    imp.stiffness = np.full(3, float(config["impedance.stiffness"]))
    imp.max_offset_m = float(config["impedance.max_offset_m"])
    s.impedance = imp
    if arms is not None:
        arms.enabled = True
        arms.position_gain = float(config["arms.position_gain"])
        arms.normal_damping = float(config["arms.normal_damping"])
        arms.orientation_gain = float(config["arms.orientation_gain"])
        arms.velocity_limit_fraction = float(config["arms.velocity_limit_fraction"])
        s.arms = arms

    m = s.mpc
    m.horizon = int(config["mpc.horizon"])
    m.period_s = float(config["mpc.period_s"])
    m.alpha = float(config["mpc.alpha"])
    m.beta = float(config["mpc.beta"])
    m.f_max = float(config["mpc.f_max"])
    m.no_slip = bool(config["mpc.no_slip"])
    m.mu_hand = float(config["friction.hand"])
    m.mu_table = float(config["friction.table"])
    m.no_slip_friction_fraction = float(config["mpc.no_slip_friction_fraction"])

    g = s.graph
    g.box_size_m = size
    g.step_length_m = float(config["gait.step_length"])
    g.pitch_ds_rad = math.radians(config["gait.pitch_ds_deg"])
    g.pitch_ss_rad = math.radians(config["gait.pitch_ss_deg"])
    g.roll_ss_rad = math.radians(config["gait.roll_ss_deg"])
    g.lift_s = float(config["graph.rest_s"])
    g.ds_to_rest_s = float(config["graph.rest_s"])
    g.qs_to_rest_s = float(config["graph.rest_s"])
    g.ss_to_ds_s = float(config["graph.ds_swing_s"])
    g.ds_to_ss_s = float(config["graph.ds_lift_s"])
    g.ss_to_qs_s = float(config["graph.qs_swing_s"])
    g.qs_to_ss_s = float(config["graph.qs_lift_s"])
    weights = graph.CostWeights()
    weights.alpha_g = float(config["graph.alpha_g"])
    weights.beta_g = float(config["graph.beta_g"])
    weights.gamma_g = float(config["graph.gamma_g"])
    g.weights = weights
    g.delta_ds = float(config["graph.delta_ds"])
    g.delta_qs = float(config["graph.delta_qs"])
    g.horizon_edges = int(config["graph.path_edges"])
    thr = math.radians(config["disturbance.euler_thr_deg"])
    g.euler_jump_threshold_rad = np.array([thr, thr, thr])
    g.force_jump_threshold_n = float(config["disturbance.force_thr_n"])
    g.detection_start_delay_s = float(config["disturbance.start_delay_s"])
    g.hold_on_disturbance = bool(config["disturbance.hold"])
    g.hold_min_s = float(config["disturbance.hold_min_s"])
    g.hold_max_s = float(config["disturbance.hold_max_s"])
    g.policy = _POLICIES[policy]
    s.validate()
    return s


def make_plant(plant_name: str, config: Mapping):
    if plant_name == "hands":
        return HandsPlant(config)
    if plant_name == "sda5f":
        return Sda5fPlant(config)
    raise ValueError(f"--plant must be one of {', '.join(PLANTS)}, got {plant_name!r}")


def _weights(entry: Mapping):
    w = graph.CostWeights()
    w.alpha_g, w.beta_g, w.gamma_g = (float(entry[k]) for k in ("alpha_g", "beta_g", "gamma_g"))
    return w


@dataclass
class _Series:
    t: list
    euler: list
    euler_ref: list
    position: list
    force: list
    vertices: list
    on_table: list
    tilt: list
    contact: list

    def add(self, t: float, truth: Mapping, command: Mapping, sensors: Mapping) -> None:
        """One sample: the plant's truth, the reference the command carried, the measured
        hand forces."""
        self.t.append(t)
        self.euler.append(truth["box_euler"])
        self.euler_ref.append(command["euler_reference"])
        self.position.append(truth["box_position"])
        self.force.append([sensors["hand1_force"], sensors["hand2_force"]])
        self.vertices.append(truth["box_vertices"])
        self.on_table.append(truth["vertex_on_table"])
        self.tilt.append(truth["tilt_deg"])
        self.contact.append(truth["hand1_in_contact"] and truth["hand2_in_contact"])


class _Recorder:
    """What both drivers do with each sample: record it (plant truth, reference, forces), film
    it, and say when the walk ends — SETTLE_S after the command says done, or at the timeout."""

    def __init__(self, video, timeout: float):
        self.series = _Series(*([] for _ in range(9)))
        self.video, self.timeout = video, timeout
        self.t_done = None
        self._next_frame = 0.0

    def add(self, t: float, plant, command: Mapping, sensors: Mapping) -> bool:
        self.series.add(t, plant.measure(), command, sensors)
        if self.video is not None and t >= self._next_frame:
            self.video.add_frame(plant.render(self.video.width, self.video.height))
            self._next_frame += 1.0 / self.video.fps
        if command["done"] and self.t_done is None:
            self.t_done = t
        return (self.t_done is not None and t - self.t_done >= SETTLE_S) or t >= self.timeout


def run_walk(config: Mapping, plant_name: str, name: str, policy: str, progress=None,
             video=None, realtime: bool = False) -> RunRecord:
    """Walks the box once in the plant under the C++ controller and measures the outcome:
    lockstep, or (realtime) against the controller's real-time thread (run_walk_realtime)."""
    if realtime:
        if config["sensing.enabled"]:
            raise ValueError("--realtime with sensing.enabled is not supported yet: run the "
                             "sensing scenarios in lockstep (their real-time factor is in "
                             "result.json)")
        return run_walk_realtime(config, plant_name, name, policy, progress, video)
    check_fault_config(config, realtime=False)
    schedule = sorted(config["graph.schedule"], key=lambda e: e["from_step"])
    distance = config["walk.distance"]
    target = graph.WalkTarget(int(config["walk.steps"]), float(distance or 0.0))
    timeout = float(config["walk.timeout_s"])
    with make_plant(plant_name, config) as plant:
        sensors = plant.reset()
        arms = plant.arm_settings() if hasattr(plant, "arm_settings") else None
        settings = controller_settings(config, policy, arms)
        channel = SensorChannel(config)
        seen = channel.sensors if channel.enabled else (lambda s: s)
        feed = None
        if config["sensing.enabled"]:
            apply_sensing_settings(settings, config)
            feed = SensingFeed(plant, config, channel)
            feed.capture(float(sensors["t"]), immediate=True)
        ctrl = runtime.Controller(settings)
        t0 = float(sensors["t"])
        wall0 = time.monotonic()
        ctrl.start(feed.sensors(sensors) if feed else sensors, target)
        walker = ctrl.walker
        rec = _Recorder(video, timeout)
        euler_est = []
        applied = -1
        statuses: dict = {}
        while True:
            t = float(sensors["t"]) - t0
            # Weights that change during the walk (graph.schedule, e.g. the paper's simulation).
            for k, entry in enumerate(schedule):
                if k > applied and walker.steps_started >= int(entry["from_step"]):
                    walker.set_cost_weights(_weights(entry))
                    applied = k
            if channel.enabled:
                channel.controller(float(sensors["t"]), ctrl)
            if feed is not None:
                feed.capture(float(sensors["t"]))
                command = ctrl.tick(feed.sensors(seen(sensors)))
                euler_est.append(model.euler_from_quaternion(
                    np.asarray(ctrl.estimate["box_quaternion"], float)))
            else:
                command = ctrl.tick(seen(sensors))
            statuses[command["status"]] = statuses.get(command["status"], 0) + 1
            if rec.add(t, plant, command, sensors):
                break
            if progress is not None:
                progress(t, max(t, _planned_end(walker) - t0 + SETTLE_S))
            sensors = plant.step(command)
        final = plant.measure()
        applied_disturbances = list(getattr(plant, "disturbances_applied", []))
        wall = time.monotonic() - wall0
    record = _measure(config, name, policy, walker, rec.series, final, t0, rec.t_done, timeout,
                      applied_disturbances)
    record.faults = _faults(channel, ctrl.faults, statuses, t0, feed)
    if feed is not None:
        record.euler_est_deg = np.degrees(np.asarray(euler_est))
        record.sensing = {"frames": feed.frames, "invalid_frames": feed.invalid,
                          "estimate_ms_p50": float(np.percentile(feed.detect_s, 50) * 1e3),
                          "estimate_ms_p99": float(np.percentile(feed.detect_s, 99) * 1e3),
                          "wall_s": wall, "real_time_factor": float(rec.series.t[-1]) / wall}
    return record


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
    RunRecord.realtime holds the timing."""
    schedule = sorted(config["graph.schedule"], key=lambda e: e["from_step"])
    distance = config["walk.distance"]
    target = graph.WalkTarget(int(config["walk.steps"]), float(distance or 0.0))
    timeout = float(config["walk.timeout_s"])
    check_fault_config(config, realtime=True)
    with make_plant(plant_name, config) as plant:
        sensors = plant.reset()
        arms = plant.arm_settings() if hasattr(plant, "arm_settings") else None
        settings = controller_settings(config, policy, arms)
        channel = SensorChannel(config)
        statuses: dict = {}
        thread_period = float(config["realtime.period_s"])
        settings.period_s = thread_period  # the impedance integrates over the thread's period
        period = float(config["sim.control_period_s"])
        t0 = float(sensors["t"])
        # A walker planned from the same start, ticked by time only: the progress bar's estimate
        # of the walk's length, nothing else.
        planner = graph.Walker(graph.GaitGraph(settings.graph))
        yaw0 = float(model.euler_from_quaternion(np.asarray(sensors["box_quaternion"], float))[2])
        planner.start(t0, np.asarray(sensors["box_position"], float), yaw0, target)
        rec = _Recorder(video, timeout)
        periods = late = stale = 0
        applied = -1
        work = []
        thread_start = time.monotonic()
        with RealtimeController(settings, thread_period, sensors=sensors, target=target) as rt:
            t_wall0 = deadline = time.monotonic()
            while True:
                begun = time.monotonic()
                t = float(sensors["t"]) - t0
                sensors["sequence"] = periods + 1
                if channel.enabled:
                    channel.loop(float(sensors["t"]), rt)
                    rt.write_sensors(channel.sensors(sensors))
                else:
                    rt.write_sensors(sensors)
                command, answered = _answer(rt, periods + 1, thread_period)
                stale += not answered
                statuses[command["status"]] = statuses.get(command["status"], 0) + 1
                for k, entry in enumerate(schedule):
                    if k > applied and int(command["steps_started"]) >= int(entry["from_step"]):
                        rt.set_cost_weights(_weights(entry))
                        applied = k
                if rec.add(t, plant, command, sensors):
                    break
                if progress is not None:
                    planner.update(t + t0)
                    progress(t, max(t, _planned_end(planner) - t0 + SETTLE_S))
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
        stale_sensor_ticks = rt.stale_sensor_ticks
        walker = rt.controller.walker  # the thread has stopped: its controller is ours again
        final = plant.measure()
        record = _measure(config, name, policy, walker, rec.series, final, t0, rec.t_done,
                          timeout, list(getattr(plant, "disturbances_applied", [])))
        record.faults = _faults(channel, rt.controller.faults, statuses, t0)
        if record.faults is not None:
            record.faults["injected_overruns"] = int(rt.injected_overruns)
    sim_s = float(sensors["t"]) - t0
    work = np.asarray(work if work else [0.0])
    record.realtime = {
        "period_s": period, "thread_period_s": thread_period, "sim_s": sim_s, "wall_s": wall,
        "real_time_factor": sim_s / wall if wall > 0 else 0.0,
        "periods": periods, "late_periods": late, "stale_commands": stale,
        "work_p50_s": float(np.percentile(work, 50)), "work_p99_s": float(np.percentile(work, 99)),
        "work_max_s": float(work.max()), "thread_s": thread_s,
        "ticks": int(stats["ticks"]), "overruns": int(stats["overruns"]),
        "missed_deadlines": int(stats["missed_deadlines"]),
        "stale_sensor_ticks": int(stale_sensor_ticks),
        **{k: float(stats[k]) for k in ("jitter_p50_s", "jitter_p99_s", "jitter_max_s",
                                        "cycle_p50_s", "cycle_p99_s")},
        "cycle_max_s": float(stats["max_cycle_s"]),
        "realtime_priority": bool(stats["realtime_priority"]), "os_note": str(stats["os_note"]),
        "notes": []}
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


def _faults(channel, counters, statuses, t0, feed=None) -> dict | None:
    """RunRecord.faults: what was injected (times from the walk's start) and what the controller
    met and answered (its counters, the command statuses it returned); None for a clean run."""
    counters = dict(counters)
    if not channel.enabled and not any(counters[k] for k in ("bad_sensor_ticks", "qp_failures")):
        return None
    applied = [{**f, "t": f["t"] - t0} for f in channel.applied]
    out = {"applied": applied, "controller": dict(counters),
           "statuses": {str(k): int(v) for k, v in sorted(statuses.items())}}
    if feed is not None:
        out["dropped_frames"] = channel.dropped_frames
    return out


def _planned_end(walker) -> float:
    plan = walker.plan
    if not plan:
        return 0.0
    last = plan[-1]
    return float(last.t_start + last.duration_s)


def _disturbances(applied, walker, t0) -> list:
    """The plant's applied disturbances, each with the first detection at or after it."""
    detections = sorted(float(d.t) - t0 for d in walker.disturbances)
    out = []
    for d in applied:
        t = float(d["t"]) - t0
        seen = next((td for td in detections if td >= t - 1e-9), None)
        out.append(Disturbance(kind=d["kind"], t=t, detected_t=seen,
                               mass_kg=d.get("mass_kg"), force_n=d.get("force_n")))
    return out


def _measure(config, name, policy, walker, series, final, t0, t_done, timeout,
             applied=()) -> RunRecord:
    t = np.asarray(series.t)
    euler = np.asarray(series.euler)
    vertices = np.asarray(series.vertices)  # (N, 8, 3)
    on_table = np.asarray(series.on_table, bool)  # (N, 8)
    heading0 = walker.initial_yaw_rad
    direction = np.array([math.cos(heading0), math.sin(heading0)])

    steps, footprints = [], []
    feet0 = vertices[0, [RIGHT_FOOT, LEFT_FOOT], :2]
    footprints.append(Footprint(step=None, mode="QS", pivot=None, feet_xy=feet0))
    max_slip = 0.0
    support_of = np.full(t.size, -1)
    for rec in walker.steps:
        t_start, t_end = rec.t_start - t0, min(rec.t_end - t0, t[-1])
        sel = (t >= t_start) & (t <= t_end)
        if not np.any(sel):
            continue
        i0, i1 = np.flatnonzero(sel)[[0, -1]]
        pivot = "right" if rec.pivot == graph.Foot.right else "left"
        stand = RIGHT_FOOT if pivot == "right" else LEFT_FOOT
        swing = LEFT_FOOT if pivot == "right" else RIGHT_FOOT
        support_of[sel] = stand
        slip = np.linalg.norm(vertices[i0:i1 + 1, stand, :2] - vertices[i0, stand, :2], axis=1)
        max_slip = max(max_slip, float(slip.max()))
        advance = float((vertices[i1, swing, :2] - vertices[i0, swing, :2]) @ direction)
        com = np.asarray(series.position)
        box_advance = float((com[i1, :2] - com[i0, :2]) @ direction)
        mode = graph.to_string(rec.mode)
        steps.append(Step(mode=mode, pivot=pivot, t_start=float(t_start), t_end=float(t_end),
                          advance_m=advance, box_advance_m=box_advance))
        footprints.append(Footprint(step=len(steps) - 1, mode=mode, pivot=pivot,
                                    feet_xy=vertices[i1, [RIGHT_FOOT, LEFT_FOOT], :2],
                                    swing_arc_xy=vertices[i0:i1 + 1, swing, :2]))

    # Dragging: a bottom vertex other than the standing foot that slides while on the table
    # during a step (its horizontal travel while in contact).
    # A vertex landing at the very end of a swing touches while still moving: the last 15 % of
    # each step is the landing and does not count.
    drag = 0.0
    moved = np.linalg.norm(np.diff(vertices[:, :, :2], axis=0), axis=2)  # (N-1, 8)
    swinging = np.zeros(t.size, bool)
    for s in steps:
        swinging |= (t >= s.t_start) & (t <= s.t_start + 0.85 * (s.t_end - s.t_start))
    for v in range(4):  # bottom vertices (z bit clear): 0, 1, 2, 3
        dragging = (on_table[1:, v] & on_table[:-1, v] & swinging[1:]
                    & (support_of[1:] != v))
        drag = max(drag, float(np.sum(moved[:, v] * dragging)))

    # The target is the walk's planned rest pose: the reference after the last edge holds it.
    rest = walker.reference_at(t0 + float(t[-1]) + 1.0)
    target_pos = np.asarray(rest.box_position_world)
    target_yaw = float(rest.euler[2])
    pos_err = float(np.linalg.norm(np.asarray(final["box_position"])[:2] - target_pos[:2]))
    yaw_final = float(final["box_euler"][2])
    yaw_err = abs(math.degrees(math.remainder(yaw_final - target_yaw, 2 * math.pi)))
    max_tilt = float(np.max(series.tilt)) if series.tilt else 0.0
    contact_kept = bool(np.all(series.contact))

    tol_pos = float(config["success.position_tol_m"])
    tol_yaw = float(config["success.yaw_tol_deg"])
    tol_slip = float(config["success.support_slip_tol_m"])
    tip = float(config["success.tip_over_deg"])
    failure = None
    if t_done is None:
        failure = f"the walk did not reach its rest pose within walk.timeout_s = {timeout} s"
    elif max_tilt > tip:
        failure = f"the box tipped over (tilt {max_tilt:.1f} deg > {tip} deg)"
    elif not contact_kept:
        failure = "a hand lost contact with the box"
    elif max_slip > tol_slip:
        failure = f"the support foot slipped {1000 * max_slip:.1f} mm (> {1000 * tol_slip:.1f} mm)"
    elif drag > tol_slip:
        failure = f"a non-support vertex dragged {1000 * drag:.1f} mm on the table"
    elif pos_err > tol_pos:
        failure = f"final position {100 * pos_err:.1f} cm from the target (> {100 * tol_pos} cm)"
    elif yaw_err > tol_yaw:
        failure = f"final yaw {yaw_err:.2f} deg from the target (> {tol_yaw} deg)"
    elif final.get("bottle_present") and not final.get("bottle_on_box"):
        failure = "the bottle fell off the box"

    switches = [ModeSwitch(t=float(s.t - t0), from_mode=graph.to_string(s.from_mode),
                           to_mode=graph.to_string(s.to_mode), cause=graph.to_string(s.cause))
                for s in walker.mode_switches
                if s.from_mode != graph.Mode.none and s.to_mode != graph.Mode.none]
    return RunRecord(
        name=name, gait_policy=policy, success=failure is None, failure=failure,
        duration_s=float(t_done if t_done is not None else t[-1]), steps=steps,
        final_position_error_m=pos_err, final_yaw_error_deg=yaw_err, max_tilt_deg=max_tilt,
        max_support_slip_m=max_slip, mode_switches=switches,
        disturbances=_disturbances(applied, walker, t0),
        t=t, euler_deg=np.degrees(euler), euler_ref_deg=np.degrees(np.asarray(series.euler_ref)),
        box_position=np.asarray(series.position), hand_force=np.asarray(series.force),
        footprints=footprints,
        holds=({"count": int(walker.holds), "held_s": float(walker.held_s)}
               if walker.holds else None))
