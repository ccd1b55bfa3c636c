"""pivotcpp.realtime: the context manager starts and stops the C++ loop (twice, idempotently),
commands arrive at the set rate on average over a second, a parked loop error (the overrun
watchdog) is re-raised on stop / __exit__, bad loop settings are ValueErrors, and
`pivotcpp bench loop` writes its JSON. No assertion on jitter (docs/realtime.md)."""

from __future__ import annotations

import json
import time

import pytest

from pivotcpp import graph, runtime
from pivotcpp.bench.loop import resting_sensors
from pivotcpp.cli import main
from pivotcpp.realtime import RealtimeController, loop_settings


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
