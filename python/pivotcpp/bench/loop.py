"""``pivotcpp bench loop``: the real-time loop's timing on this machine.

For each rate (500 Hz, 1 kHz by default) and each tick — ``idle`` (an empty C++ tick: what the
OS gives) and ``controller`` (the controller tick on a resting box) — runs the loop for a few
seconds and reports the wake-up jitter (how late the thread woke after its absolute deadline)
p50/p99/max, the cycle time p50/p99/max, overruns and missed deadlines. A benchmark, not a test:
numbers depend on the machine and its load (docs/realtime.md).
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

from .._core import graph, runtime
from ..realtime import RealtimeController, loop_settings
from .report import write_outputs

TICKS = ("idle", "controller")


def resting_sensors(settings, t: float = 0.0) -> dict:
    """The box at rest on the table, the hands squeezing it with settings.min_squeeze_n."""
    box = [0.0, 0.0, 0.9]
    half_y = settings.box_size_m[1] / 2.0 + settings.ball_radius_m
    sensors = {"t": t, "box_position": box, "box_quaternion": [0.0, 0.0, 0.0, 1.0],
               "box_linear_velocity": [0.0] * 3, "box_angular_velocity": [0.0] * 3}
    for i, side in enumerate((-1.0, 1.0)):
        h = f"hand{i + 1}_"
        sensors[h + "position"] = [box[0] + settings.contact_ahead_m, box[1] + side * half_y,
                                   box[2] + settings.contact_height_m]
        sensors[h + "velocity"] = [0.0] * 3
        sensors[h + "force"] = [0.0, -side * settings.min_squeeze_n, 0.0]
    return sensors


def _measure(rate_hz: float, tick: str, seconds: float, priority: int) -> dict:
    period = 1.0 / rate_hz
    if tick == "idle":
        loop = runtime.RealtimeLoop(loop_settings(period, priority))
        loop.start()
        time.sleep(seconds)
        loop.stop()
        stats = loop.stats()
    else:
        settings = runtime.ControllerSettings()
        settings.period_s = period
        sensors = resting_sensors(settings)
        rt = RealtimeController(settings, sensors=sensors, target=graph.WalkTarget(),
                                realtime_priority=priority)
        with rt:
            t0 = time.monotonic()
            while time.monotonic() - t0 < seconds:  # feed sensors at the loop's rate
                sensors["t"] = time.monotonic() - t0
                rt.write_sensors(sensors)
                rt.read_command()
                time.sleep(period)
        stats = rt.stats()
    us = 1e6
    return {
        "rate_hz": rate_hz, "tick": tick, "seconds": seconds, "ticks": stats["ticks"],
        "jitter_us": {"p50": stats["jitter_p50_s"] * us, "p99": stats["jitter_p99_s"] * us,
                      "max": stats["jitter_max_s"] * us},
        "cycle_us": {"p50": stats["cycle_p50_s"] * us, "p99": stats["cycle_p99_s"] * us,
                     "max": stats["max_cycle_s"] * us},
        "overruns": stats["overruns"], "missed_deadlines": stats["missed_deadlines"],
        "realtime_priority": stats["realtime_priority"], "os_note": stats["os_note"],
    }


def run(rates=(500.0, 1000.0), seconds: float = 3.0, ticks=TICKS, priority: int = 50) -> dict:
    """Measures every (rate, tick); returns the JSON document."""
    results = [_measure(r, t, seconds, priority) for r in rates for t in ticks]
    return {"benchmark": "bench loop", "machine": platform.node(),
            "python": platform.python_version(),
            "settings": {"rates_hz": list(rates), "seconds": seconds, "ticks": list(ticks),
                         "realtime_priority": priority},
            "results": results}


def markdown_table(doc: dict) -> str:
    lines = ["| rate | tick | ticks | jitter p50 / p99 / max (µs) | cycle p50 / p99 / max (µs) "
             "| overruns | missed | scheduling |",
             "|---|---|---|---|---|---|---|---|"]
    for r in doc["results"]:
        j, c = r["jitter_us"], r["cycle_us"]
        lines.append(
            f"| {r['rate_hz']:g} Hz | {r['tick']} | {r['ticks']} "
            f"| {j['p50']:.0f} / {j['p99']:.0f} / {j['max']:.0f} "
            f"| {c['p50']:.1f} / {c['p99']:.1f} / {c['max']:.1f} "
            f"| {r['overruns']} | {r['missed_deadlines']} | {r['os_note']} |")
    return "\n".join(lines)


def main(json_path: Path | None = None, out_dir: Path | None = None, seconds: float = 3.0,
         rates=(500.0, 1000.0), priority: int = 50) -> int:
    doc = run(rates=rates, seconds=seconds, priority=priority)
    write_outputs("loop", doc, markdown_table(doc), json_path, out_dir)
    return 0
