"""pivotcpp.realtime: the context manager starts and stops the C++ loop (twice, idempotently),
commands arrive at the set rate on average over a second, a parked loop error (the overrun
watchdog) is re-raised on stop / __exit__, bad loop settings are ValueErrors, and
`pivotcpp bench loop` writes its JSON. `pivotcpp run --realtime`: walks on the hands and sda5f
plants against the thread succeed in the plant, paced by the wall clock, the thread ticking at
its rate on average; the flag reaches the driver; result.json's realtime object is validated.
No assertion on jitter (docs/realtime.md)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from fake_records import fake_record
from pivotcpp import graph, runtime
from pivotcpp.bench.loop import resting_sensors
from pivotcpp.cli import build_parser, main
from pivotcpp.config import load_config
from pivotcpp.experiments.driver import run_walk
from pivotcpp.experiments.results import (
    ResultFormatError,
    read_result,
    result_document,
    validate_result,
    write_result,
)
from pivotcpp.experiments.scenarios import OVERLAYS, run_scenario
from pivotcpp.realtime import RealtimeController, loop_settings
from pivotcpp.sim.plant import plant_overlays

STEP = 0.085  # the paper's step length (m)


def _settings(period_s: float):
    s = runtime.ControllerSettings()
    s.period_s = period_s
    return s


def test_context_manager_delivers_commands_at_the_rate():
    settings = _settings(0.002)  # 500 Hz
    sensors = resting_sensors(settings)
    rt = RealtimeController(settings, sensors=sensors, target=graph.WalkTarget())
    t0 = time.monotonic()
    fresh = 0
    with rt:
        assert rt.running
        while time.monotonic() - t0 < 1.2:
            sensors["t"] = time.monotonic() - t0
            rt.write_sensors(sensors)
            fresh += rt.read_command()["fresh"]
            time.sleep(0.002)
        command = rt.read_command()
    elapsed = time.monotonic() - t0
    assert not rt.running
    stats = rt.stats()
    expected = elapsed / 0.002
    assert stats["ticks"] == pytest.approx(expected, rel=0.10)
    assert fresh > 100
    assert command["status"] == "ok"
    assert len(command["hand1_force"]) == 3
    assert stats["realtime_priority"] or "refused" in stats["os_note"]


def test_start_stop_are_idempotent_and_restartable():
    rt = RealtimeController(_settings(0.001), period_s=0.001)
    rt.stop()  # never started
    with rt:
        rt.start()  # already running
        time.sleep(0.05)
        rt.write_sensors(resting_sensors(_settings(0.001)))
        assert rt.read_command()["status"] == "not_started"
    rt.stop()
    first = rt.ticks
    assert first > 0
    with rt:
        time.sleep(0.05)
    assert not rt.running
    assert rt.ticks > 0


def test_parked_error_is_reraised_on_exit():
    # A period no tick can meet: the watchdog parks an error after 5 overruns in a row.
    rt = RealtimeController(_settings(0.002), period_s=1e-6, max_consecutive_overruns=5,
                            sensors=resting_sensors(_settings(0.002)), target=graph.WalkTarget())
    with pytest.raises(RuntimeError, match="5 overruns in a row"):
        with rt:
            deadline = time.monotonic() + 5.0
            while not rt.failed and time.monotonic() < deadline:
                time.sleep(0.005)
            assert rt.failed
    assert not rt.running
    rt.stop()  # the error was reported once


def test_body_exception_wins_over_the_loop_error():
    rt = RealtimeController(_settings(0.002), period_s=1e-6, max_consecutive_overruns=2)
    with pytest.raises(KeyError):
        with rt:
            deadline = time.monotonic() + 5.0
            while not rt.failed and time.monotonic() < deadline:
                time.sleep(0.005)
            raise KeyError("body")


def test_bad_settings_and_sensors_are_value_errors():
    with pytest.raises(ValueError, match="period_s"):
        loop_settings(0.0)
    with pytest.raises(ValueError, match="realtime_priority"):
        loop_settings(0.001, realtime_priority=150)
    rt = RealtimeController(_settings(0.001))
    with pytest.raises(ValueError, match="box_position"):
        rt.write_sensors({"t": 0.0})


def test_bench_loop_writes_json(tmp_path, capsys):
    out = tmp_path / "loop.json"
    assert main(["bench", "loop", "--rates", "500", "--seconds", "0.3", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert [(r["rate_hz"], r["tick"]) for r in doc["results"]] == [(500.0, "idle"),
                                                                   (500.0, "controller")]
    for r in doc["results"]:
        assert set(r["jitter_us"]) == {"p50", "p99", "max"}
        assert r["ticks"] > 0
    assert "jitter p50 / p99 / max" in capsys.readouterr().out


# ---- pivotcpp run --realtime -------------------------------------------------------------

def _realtime_walk(plant, policy, *overrides):
    # against the plant's state (--oracle): the thread's pace without the cameras' cost
    config = load_config(overrides=["sensing.enabled=false", *overrides],
                         overlays=OVERLAYS["exp1"] + plant_overlays(plant))
    calls = []
    run = run_walk(config, plant, policy, policy, progress=lambda t, total: calls.append(
        (t, total)), realtime=True)
    return config, run, calls


def _assert_paced_by_the_wall_clock(rt):
    period = rt["period_s"]
    assert period == pytest.approx(0.01)  # sim.control_period_s
    assert rt["thread_period_s"] == pytest.approx(0.001)  # realtime.period_s
    # The thread ticked at its rate on average (generous bound; no jitter assertion) ...
    assert rt["ticks"] == pytest.approx(rt["thread_s"] / rt["thread_period_s"], rel=0.10)
    # ... and answered nearly every period's sensors within a few of its ticks ...
    assert rt["stale_commands"] <= 0.05 * rt["periods"]
    # ... and the plant stepped one period at a time, never ahead of the wall clock (it may
    # fall behind on a loaded machine: late periods, a real-time factor below 1).
    assert rt["sim_s"] == pytest.approx(rt["periods"] * period, rel=1e-9)
    assert rt["wall_s"] >= rt["periods"] * period - 1e-6
    assert 0.0 < rt["real_time_factor"] <= 1.0 + 1e-6
    assert 0 <= rt["late_periods"] <= rt["periods"]
    assert rt["overruns"] <= rt["ticks"]


@pytest.mark.parametrize("plant", ["hands", "mujoco"])
def test_realtime_walk_on_the_hands_plant_succeeds_at_the_set_rate(tmp_path, plant):
    config, run, calls = _realtime_walk(plant, "ds")  # exp1's DS walk: 2.1 s + 0.3 s settle
    assert run.success, run.failure
    assert [(s.mode, s.pivot) for s in run.steps] == [("DS", "right"), ("DS", "left")]
    for step in run.steps:
        assert abs(step.advance_m - STEP) <= 0.005, step
    assert run.duration_s == pytest.approx(2.1, abs=0.05)
    assert run.box_position[-1, 0] - run.box_position[0, 0] > 0.03  # the box really walked
    rt = run.realtime
    _assert_paced_by_the_wall_clock(rt)
    assert rt["wall_s"] >= 2.4
    assert rt["notes"] == []
    assert calls and all(total >= t for t, total in calls)
    doc = read_result(write_result(tmp_path, "exp1", plant, config, [run]))
    assert doc["runs"][0]["realtime"]["ticks"] == rt["ticks"]


@pytest.mark.parametrize("plant", ["hands", "mujoco"])
def test_realtime_walk_with_the_cameras_succeeds_on_their_estimate(plant):
    # exp1's DS walk with sensing (the default): each frame is rendered and estimated in the
    # driver when due, its estimate delivered after the latency, as in lockstep.
    config = load_config(overrides=[], overlays=OVERLAYS["exp1"] + plant_overlays(plant))
    assert config["sensing.enabled"]
    run = run_walk(config, plant, "ds", "ds", realtime=True)
    assert run.success, run.failure
    assert [(s.mode, s.pivot) for s in run.steps] == [("DS", "right"), ("DS", "left")]
    rt, sensing = run.realtime, run.sensing
    _assert_paced_by_the_wall_clock(rt)
    # a frame set at the walk's frame times (k / camera.rate_hz, k = 0 ...), each estimated
    # from its tags; the vision thread may drop a set a newer one overwrote before it took it
    frame_times = int(np.floor(rt["sim_s"] * config["camera.rate_hz"] + 1e-9)) + 1
    assert 0.8 * frame_times <= sensing["frames"] <= frame_times + 1
    assert sensing["invalid_frames"] == 0
    assert sensing["wall_s"] == pytest.approx(rt["wall_s"], rel=0.01)
    assert sensing["real_time_factor"] == pytest.approx(rt["real_time_factor"], rel=0.01)


@pytest.mark.parametrize("plant", ["sda5f", "mujoco-sda5f"])
def test_realtime_walk_on_the_sda5f_plant_succeeds(plant):
    # exp1's DS walk on the robot (2.1 s + 0.3 s). It needs the thread's answer to each period's
    # sensors: a command one plant period old slips the support foot 5.2 mm (docs/realtime.md).
    _, run, _ = _realtime_walk(plant, "ds")
    assert run.success, run.failure
    assert [(s.mode, s.pivot) for s in run.steps] == [("DS", "right"), ("DS", "left")]
    for step in run.steps:
        assert abs(step.advance_m - STEP) <= 0.005
    _assert_paced_by_the_wall_clock(run.realtime)


@pytest.mark.parametrize("plant", ["hands", "mujoco"])
def test_realtime_walk_applies_the_weight_schedule_through_the_thread(plant):
    """The paper's simulation: the weights change at step 1 (QS, then DS) while the thread runs;
    the causes come from the thread's own walker, read after it stopped."""
    config = load_config(overrides=["walk.steps=2", "sensing.enabled=false"],
                         overlays=OVERLAYS["sim"])
    run = run_walk(config, plant, "sim", "graph", realtime=True)
    assert run.success, run.failure
    assert [s.mode for s in run.steps] == ["QS", "DS"]
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("QS", "DS", "weights")]


_TIMING = {"period_s": 0.01, "thread_period_s": 0.001, "sim_s": 2.43, "wall_s": 2.44,
           "thread_s": 2.46,
           "real_time_factor": 0.996, "periods": 243, "late_periods": 3, "stale_commands": 1,
           "work_p50_s": 0.002, "work_p99_s": 0.004, "work_max_s": 0.012, "ticks": 245,
           "overruns": 0, "missed_deadlines": 0, "stale_sensor_ticks": 0, "jitter_p50_s": 9e-5,
           "jitter_p99_s": 1e-3, "jitter_max_s": 2e-3, "cycle_p50_s": 1.7e-4,
           "cycle_p99_s": 3e-4, "cycle_max_s": 5e-4, "realtime_priority": True,
           "os_note": "SCHED_FIFO 50", "notes": []}


def _timed_record(name="ds", policy="ds", modes=None, **timing):
    run = fake_record(name, policy, modes)
    run.realtime = {**_TIMING, **timing}
    return run


def test_run_realtime_reaches_the_driver_and_the_summary(tmp_path):
    assert build_parser().parse_args(["run", "exp1", "--realtime"]).realtime is True
    assert build_parser().parse_args(["run", "exp1"]).realtime is False
    calls = []

    def driver(config, plant, name, policy, progress=None, video=None, realtime=False):
        calls.append(realtime)
        return _timed_record(name, policy, notes=["graph.schedule: not applied"]) if realtime \
            else fake_record(name, policy)

    config = load_config(overrides=["walk.policy=ds"])
    result = run_scenario("walk", config, out_dir=tmp_path / "rt", progress=False,
                          run_walk=driver, realtime=True)
    assert calls == [True]
    assert result.document["runs"][0]["realtime"]["late_periods"] == 3
    assert "| walk | 2.43 / 2.44 | 0.996 | 3 of 243 |" in result.summary
    assert result.notes == ["walk: graph.schedule: not applied"]
    lockstep = run_scenario("walk", config, out_dir=tmp_path / "lock", progress=False,
                            run_walk=driver)
    assert calls == [True, False]
    assert "realtime" not in lockstep.document["runs"][0]
    assert "Real time" not in lockstep.summary


@pytest.mark.parametrize(
    "key, value, fragment",
    [
        ("ticks", 1.5, "runs[0].realtime.ticks: expected an integer >= 0"),
        ("late_periods", 300, "runs[0].realtime.late_periods: 300 is more than periods 243"),
        ("period_s", 0.0, "runs[0].realtime.period_s: must be > 0"),
        ("wall_s", -1.0, "runs[0].realtime.wall_s: must be >= 0"),
        ("realtime_priority", 1, "runs[0].realtime.realtime_priority: expected true or false"),
        ("notes", [""], "runs[0].realtime.notes[0]"),
        ("late", 1, "runs[0].realtime: unknown key 'late'"),
    ],
)
def test_the_realtime_object_is_validated(key, value, fragment):
    config = load_config()
    doc = result_document("exp1", "hands", config, [_timed_record()])
    assert set(doc["runs"][0]["realtime"]) == set(_TIMING)
    doc["runs"][0]["realtime"][key] = value
    with pytest.raises(ResultFormatError) as info:
        validate_result(doc)
    assert fragment in str(info.value), str(info.value)


