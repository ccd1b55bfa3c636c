"""``pivotcpp bench vision``: the box pose from the plant's cameras against its ground truth.

Walks the box in a hands plant under the C++ controller (lockstep, the qs policy, two steps),
renders the three fixed cameras every few ticks at 640×480 (``--plant hands``: PyBullet's
TinyRenderer; ``--plant mujoco``: MuJoCo's renderer), estimates the box's pose
from each frame set (``pivotcpp.vision.BoxPoseEstimator``: tag36h11 detection, per-tag IPPE,
fusion, joint refinement) and compares it with ``plant.measure()``. Reports the Euler error (the
largest of |Δroll|, |Δpitch|, |Δyaw| of a frame set, degrees), the rotation angle and position
errors, and the detection time per 640×480 image. A benchmark, not a test: timings depend on the
machine (docs/vision.md).
"""

from __future__ import annotations

import math
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import vision
from .._core import graph, runtime
from ..config import load_config
from ..tags import face_tags
from .report import write_outputs

WIDTH, HEIGHT = 640, 480
# The benchmark's cameras: 640 x 480 px with 50 deg of view (the run's default cameras are the
# real-time ones, 320 x 240 px with 30 deg: about the same pixels per metre on the box), and a
# walk steered by the plant's state, so that the estimator under test does not steer it.
BENCH_CONFIG = (f"camera.width={WIDTH}", f"camera.height={HEIGHT}", "camera.fov_deg=50.0",
                "sensing.enabled=false")
TARGETS = {"error_deg_p50": 0.5, "error_deg_p99": 1.5, "detect_ms_p50": 5.0}


def euler_error_deg(estimate, truth) -> np.ndarray:
    """|Δ[roll, pitch, yaw]| in degrees, each wrapped to [0, 180]."""
    d = np.asarray(estimate, float) - np.asarray(truth, float)
    return np.degrees(np.abs((d + math.pi) % (2 * math.pi) - math.pi))


def quaternion_angle_deg(a, b) -> float:
    """Angle of the rotation between two quaternions (x, y, z, w), degrees."""
    dot = abs(float(np.dot(np.asarray(a, float), np.asarray(b, float))))
    dot /= float(np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def walk_frames(frames: int = 60, every: int = 8, steps: int = 2, settings=None, progress=None,
                plant_name: str = "hands"):
    """Yields (time, images, truth) for up to ``frames`` frame sets of a walk in plant
    ``plant_name`` (its renderer draws them, the whole image), one every ``every`` control
    ticks; truth is ``plant.measure()``. Ends early when the walk is done."""
    for frame in walk_frame_pairs(frames, every, steps, progress, plant_name, windowed=False):
        yield frame.t, frame.full, frame.truth


@dataclass
class FramePair:
    """One frame set rendered both ways at the same instant: the whole images and the box's
    windows alone (``camera.render_window``), with the wall time each took."""
    t: float
    full: list
    truth: dict
    windowed: list | None
    full_s: float
    windowed_s: float


def walk_frame_pairs(frames: int = 60, every: int = 8, steps: int = 2, progress=None,
                     plant_name: str = "hands", windowed: bool = True):
    """Yields a FramePair for up to ``frames`` frame sets of a walk in plant ``plant_name``
    (lockstep C++ controller, the qs policy steered by the plant's state), one every ``every``
    control ticks; ``windowed``: each set also rendered through ``plant.render_cameras()`` with
    ``camera.render_window`` on (the run's path). Ends early when the walk is done."""
    from ..settings import controller_settings
    from ..sim.plant import make_plant  # the frames are rendered by a plant's engine

    cfg = load_config(None, BENCH_CONFIG + ("camera.render_window=true",))
    with make_plant(plant_name, cfg) as plant:
        s = plant.reset()
        ctrl = runtime.Controller(controller_settings(cfg, "qs"))
        ctrl.start(s, graph.WalkTarget(int(steps), 0.0))
        names = list(plant.camera_views())
        tick = produced = 0
        while produced < frames:
            if tick % every == 0:
                t0 = time.perf_counter()
                full = [plant.render(WIDTH, HEIGHT, n) for n in names]
                t1 = time.perf_counter()
                images = plant.render_cameras() if windowed else None
                t2 = time.perf_counter()
                yield FramePair(float(s["t"]), full, plant.measure(),
                                None if images is None else [images[n] for n in names],
                                t1 - t0, t2 - t1)
                produced += 1
                if progress is not None:
                    progress(produced, frames)
            c = ctrl.tick(s)
            if c["done"]:
                break
            s = plant.step(c)
            tick += 1


def _stats(values) -> dict:
    v = np.asarray(values, float)
    if v.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)),
            "max": float(v.max())}


def run(frames: int = 60, every: int = 8, decimate: float | None = None, progress=None,
        plant_name: str = "hands") -> dict:
    """Renders and estimates ``frames`` frame sets in plant ``plant_name`` (hands: PyBullet's
    TinyRenderer; mujoco: MuJoCo's renderer); returns the JSON document."""
    from ..sim.plant import make_plant

    cfg = load_config(None, BENCH_CONFIG)
    with make_plant(plant_name, cfg) as plant:
        plant.reset()
        cameras = vision.plant_cameras(plant, WIDTH, HEIGHT)
    tags = face_tags(cfg["box.size"])
    settings = vision.estimator_settings(decimate=decimate)
    estimator = vision.BoxPoseEstimator(vision.layout_from_face_tags(tags),
                                        list(cameras.values()), settings)
    windowed_estimator = vision.BoxPoseEstimator(vision.layout_from_face_tags(tags),
                                                 list(cameras.values()), settings)
    euler_err, angle_err, pos_err, detect_ms, total_ms, tags_used = [], [], [], [], [], []
    truth_euler, render_full_ms, render_window_ms, window_total_ms = [], [], [], []
    window_angle, window_pos, window_tags_differ = [], [], 0
    invalid = 0
    for frame in walk_frame_pairs(frames, every, progress=progress, plant_name=plant_name):
        t, images, truth = frame.t, frame.full, frame.truth
        render_full_ms.append(1e3 * frame.full_s)
        render_window_ms.append(1e3 * frame.windowed_s)
        truth_euler.append(np.degrees(truth["box_euler"]))
        e = estimator.estimate(images, t)
        w = windowed_estimator.estimate(frame.windowed, t)
        detect_ms.append(1e3 * e.detect_time_s / len(images))
        total_ms.append(1e3 * e.total_time_s)
        window_total_ms.append(1e3 * w.total_time_s)
        window_tags_differ += (e.valid != w.valid or e.tags_used != w.tags_used)
        if e.valid and w.valid:
            window_angle.append(quaternion_angle_deg(e.quaternion, w.quaternion))
            window_pos.append(1e3 * float(np.linalg.norm(e.position - w.position)))
        if not e.valid:
            invalid += 1
        else:
            euler_err.append(float(euler_error_deg(e.euler, truth["box_euler"]).max()))
            angle_err.append(quaternion_angle_deg(e.quaternion, truth["box_quaternion"]))
            pos_err.append(1e3 * float(np.linalg.norm(e.position - truth["box_position"])))
            tags_used.append(e.tags_used)
    n = len(detect_ms)
    return {
        "benchmark": "bench vision", "machine": platform.node(),
        "python": platform.python_version(),
        "settings": {"plant": plant_name, "frames": n, "every_ticks": every,
                     "image": [WIDTH, HEIGHT],
                     "cameras": list(cameras), "decimate": settings.detector.decimate,
                     "nthreads": settings.detector.nthreads, "policy": "qs", "steps": 2},
        "error_deg": _stats(euler_err),
        "rotation_error_deg": _stats(angle_err),
        "position_error_mm": _stats(pos_err),
        "detect_ms": _stats(detect_ms),
        "estimate_ms": _stats(total_ms),
        "render_ms_per_image": float(np.mean(render_full_ms)) / len(cameras) if n else 0.0,
        # A frame set (three cameras) rendered whole and in the box's windows alone, and the
        # whole run path per set (windowed render + estimate); the windowed estimate against
        # the whole images' one.
        "render_full_ms_per_set": _stats(render_full_ms),
        "render_window_ms_per_set": _stats(render_window_ms),
        "frame_set_window_ms": _stats(np.add(render_window_ms, window_total_ms)),
        "window_vs_full": {"rotation_deg": _stats(window_angle),
                           "position_mm": _stats(window_pos),
                           "frame_sets_with_other_tags": int(window_tags_differ)},
        "tags_used_mean": float(np.mean(tags_used)) if tags_used else 0.0,
        "invalid_frames": invalid,
        # How much the walk moved the box: the range of the true roll, pitch, yaw (deg).
        "truth_euler_range_deg": (np.ptp(truth_euler, axis=0).tolist() if truth_euler
                                  else [0.0, 0.0, 0.0]),
        "targets": TARGETS,
    }


def markdown_table(doc: dict) -> str:
    rows = [("Euler error (largest of Δroll, Δpitch, Δyaw), deg", doc["error_deg"], "{:.3f}"),
            ("rotation angle error, deg", doc["rotation_error_deg"], "{:.3f}"),
            ("position error, mm", doc["position_error_mm"], "{:.2f}"),
            ("detection per 640×480 image, ms", doc["detect_ms"], "{:.2f}"),
            ("estimate per frame set (3 images), ms", doc["estimate_ms"], "{:.2f}"),
            ("rendering a frame set, whole images, ms", doc["render_full_ms_per_set"], "{:.1f}"),
            ("rendering a frame set, the box's windows (camera.render_window), ms",
             doc["render_window_ms_per_set"], "{:.1f}"),
            ("a frame set as a run takes it (windows rendered + estimate), ms",
             doc["frame_set_window_ms"], "{:.1f}"),
            ("windowed estimate against the whole images' estimate: rotation, deg",
             doc["window_vs_full"]["rotation_deg"], "{:.5f}"),
            ("windowed estimate against the whole images' estimate: position, mm",
             doc["window_vs_full"]["position_mm"], "{:.5f}")]
    lines = ["| quantity | p50 | p99 | max |", "|---|---|---|---|"]
    for name, s, fmt in rows:
        lines.append(f"| {name} | {fmt.format(s['p50'])} | {fmt.format(s['p99'])} "
                     f"| {fmt.format(s['max'])} |")
    st = doc["settings"]
    lines.append("")
    lines.append(f"{st['frames']} frame sets of a {st['steps']}-step {st['policy']} walk in the "
                 f"{st['plant']} plant, one "
                 f"every {st['every_ticks']} ticks; decimate {st['decimate']:g}, "
                 f"{doc['invalid_frames']} invalid; {doc['tags_used_mean']:.1f} tags per set; "
                 f"rendering {doc['render_ms_per_image']:.0f} ms per whole image; "
                 f"{doc['window_vs_full']['frame_sets_with_other_tags']} frame sets where the "
                 f"windowed images gave other tags than the whole ones.")
    return "\n".join(lines)


def main(json_path: Path | None = None, out_dir: Path | None = None, frames: int = 60,
         progress: bool = True, plant: str = "hands") -> int:
    from tqdm import tqdm

    with tqdm(total=frames, desc="bench vision", unit="frame set", file=sys.stderr,
              disable=not progress) as bar:
        doc = run(frames=frames, progress=lambda done, total: bar.update(done - bar.n),
                  plant_name=plant)
    write_outputs("vision", doc, markdown_table(doc), json_path, out_dir)
    return 0
