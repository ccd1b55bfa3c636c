"""``pivotcpp bench plant``: what a plant costs, engine by engine (docs/benchmarks.md).

For each plant of ``--plants`` (default: the two engines' hands plants, ``hands`` and
``mujoco``; any registered plant): the wall time of one control period (``plant.step``:
sim.control_period_s of physics steps with the ball drive, the hands holding the box and
squeezing; a robot's joints told to hold still), reported per
physics step too; of the engine's bare step (``plant.physics_step``: the engine alone, the
ball drive's Python left out); and of one camera frame (``plant.render`` of each camera, at
the run's configured size and at 640 × 480, after one untimed frame that builds the renderer).
p50 / p99 / max over the samples. A benchmark, not a test: the times depend on the machine and
on what else runs on it.
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

from ..config import load_config
from ..sim.plant import make_plant, plant_overlays
from ..sim.sda5f import ARM_JOINTS
from .report import write_outputs

DEFAULT_PLANTS = ("hands", "mujoco")
FULL = (640, 480)  # the plant's full-resolution cameras (issue 16's default set)


def _stats(seconds) -> dict:
    v = 1e3 * np.asarray(seconds, float)
    return {"p50_ms": float(np.percentile(v, 50)), "p99_ms": float(np.percentile(v, 99)),
            "max_ms": float(v.max()), "samples": int(v.size)}


def measure(plant_name: str, periods: int = 200, frames: int = 10) -> dict:
    """Times ``periods`` control periods and ``frames`` renders of each camera at both sizes."""
    cfg = load_config(None, [], overlays=plant_overlays(plant_name))
    with make_plant(plant_name, cfg) as plant:
        plant.reset()
        step = []
        arms = plant.arm_settings() is not None  # a robot: its joints hold still
        for _ in range(periods):
            command = plant.command_following_box(*plant.box_state(), squeeze_n=30.0)
            if arms:
                command.update({f"arm{i}_joint_velocity": np.zeros(ARM_JOINTS) for i in (1, 2)})
            t0 = time.perf_counter()
            plant.step(command)
            step.append(time.perf_counter() - t0)
        engine = []
        for _ in range(periods):
            t0 = time.perf_counter()
            plant.physics_step()
            engine.append(time.perf_counter() - t0)
        sizes = {"configured": (plant.config.camera_width, plant.config.camera_height),
                 "full": FULL}
        render = {}
        for label, (w, h) in sizes.items():
            for name in plant.camera_views():  # untimed: the renderer is made on first use
                plant.render(w, h, name)
            times = []
            for _ in range(frames):
                for name in plant.camera_views():
                    t0 = time.perf_counter()
                    plant.render(w, h, name)
                    times.append(time.perf_counter() - t0)
            render[label] = {"size": [w, h], **_stats(times)}
        substeps = plant.config.substeps
    period = _stats(step)
    return {"plant": plant_name, "control_period": period,
            "physics_step_p50_ms": period["p50_ms"] / substeps, "substeps": substeps,
            "engine_step": _stats(engine), "render": render}


def run(plants=DEFAULT_PLANTS, periods: int = 200, frames: int = 10, progress=None) -> dict:
    rows = []
    for k, name in enumerate(plants):
        rows.append(measure(name, periods, frames))
        if progress is not None:
            progress(k + 1, len(plants))
    return {"benchmark": "bench plant", "machine": platform.node(),
            "python": platform.python_version(),
            "settings": {"periods": periods, "frames_per_camera": frames,
                         "command": "both hands follow the box, 30 N squeeze"},
            "plants": rows}


def markdown_table(doc: dict) -> str:
    lines = ["| plant | control period p50 / p99 / max (ms) | physics step with the drive, p50 "
             "(ms) | the engine's bare step p50 / p99 (ms) | camera frame, configured size: "
             "p50 / p99 (ms) | camera frame, 640 × 480: p50 / p99 (ms) |",
             "|---|---|---|---|---|---|"]
    for row in doc["plants"]:
        c, r = row["control_period"], row["render"]
        conf, full = r["configured"], r["full"]
        lines.append(
            f"| {row['plant']} | {c['p50_ms']:.2f} / {c['p99_ms']:.2f} / {c['max_ms']:.2f} | "
            f"{row['physics_step_p50_ms']:.3f} | {row['engine_step']['p50_ms']:.4f} / "
            f"{row['engine_step']['p99_ms']:.4f} | {conf['size'][0]} × {conf['size'][1]}: "
            f"{conf['p50_ms']:.1f} / {conf['p99_ms']:.1f} | {full['p50_ms']:.1f} / "
            f"{full['p99_ms']:.1f} |")
    return "\n".join(lines) + "\n"


def main(json_path: Path | None = None, out_dir: Path | None = None, plants=DEFAULT_PLANTS,
         periods: int = 200, frames: int = 10, progress: bool = True) -> int:
    from tqdm import tqdm

    with tqdm(total=len(plants), desc="bench plant", unit="plant", file=sys.stderr,
              disable=not progress) as bar:
        doc = run(plants, periods, frames, progress=lambda done, total: bar.update(done - bar.n))
    write_outputs("plant", doc, markdown_table(doc), json_path, out_dir)
    return 0
