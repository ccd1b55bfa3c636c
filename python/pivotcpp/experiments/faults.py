"""Sensor noise and injected faults between the plant and the controller (issue 6; the keys are
``noise.*`` and ``fault.*``, docs/reliability.md).

``SensorChannel(config)`` is the wire from the plant's sensors to the controller. The plant
stays truthful (its own record, ``plant.measure()``, is never touched); what the controller is
given goes through the channel:

* ``sensors(s)``: the wrist sensors' model (``pivotcpp.experiments.sensor_models.WristSensor``:
  bandwidth, sample rate, drifting bias and the noise ``noise.force_std_n``), a force
  offset (``fault.force_offset_*``) and spike (``fault.force_spike_*``) on one hand, and NaN in one
  sensor for a while (``fault.nan_*``);
* ``images(t, images)``: Gaussian noise on the camera images (``noise.image_std``), one face's
  tag painted over (``fault.occluded_face``, ``fault.occlusion_*``) and camera dropout
  (``fault.camera_dropout_*``: no frame at all);
* ``controller(t, ctrl)``: the QP capped at ``fault.qp_max_iterations`` iterations, or its answer
  discarded as infeasible, during ``[fault.qp_t, fault.qp_t + fault.qp_s)``;
* ``loop(t, rt)`` (``--realtime`` only): ``fault.overrun_ticks`` ticks of the controller thread
  that each overrun their period by ``fault.overrun_extra_s``.

Times are plant time, as for ``disturbance.*``. ``applied`` lists each fault as it began
(``{"kind", "t", "duration_s"}``) for the run's record. The noise draws come from a generator
seeded by ``sim.seed``, so a run is repeatable.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..tags import face_tags
from .sensor_models import WristSensor

__all__ = ["FAULT_KINDS", "SensorChannel", "check_fault_config"]

FAULT_KINDS = ("camera_dropout", "occlusion", "force_spike", "force_offset", "nan", "qp",
               "overrun")
_CAMERA_FAULTS = ("fault.camera_dropout_t", "fault.occluded_face")
_ALWAYS_S = 1e9  # "until the end of the run"


def check_fault_config(config: Mapping, realtime: bool) -> None:
    """Raises ValueError (one line, naming the key) for faults the run cannot inject: camera
    faults without cameras (sensing.enabled = false), a thread overrun without --realtime."""
    for key in _CAMERA_FAULTS:
        if config[key] is not None and not config["sensing.enabled"]:
            raise ValueError(f"{key} is set but the controller does not use the cameras: set "
                             "sensing.enabled = true (or unset the key)")
    if (config["fault.nan_t"] is not None and config["fault.nan_sensor"] == "box_quaternion"
            and config["sensing.enabled"]):
        raise ValueError("fault.nan_sensor = \"box_quaternion\": in sensing mode the controller "
                         "never sees the plant's box_* sensors; choose a hand sensor")
    if config["fault.qp_t"] is not None and realtime:
        raise ValueError("fault.qp_t changes the controller's QP, which the real-time thread "
                         "owns while it runs: inject it in lockstep (without --realtime)")
    if config["fault.overrun_t"] is not None and not realtime:
        raise ValueError("fault.overrun_t overruns the controller thread's ticks: run with "
                         "--realtime (or unset the key)")


class _Window:
    """[t, t + duration) of plant time, or never (t None)."""

    def __init__(self, t, duration):
        self.t = None if t is None else float(t)
        self.duration = float(duration)

    def active(self, t: float) -> bool:
        return self.t is not None and self.t - 1e-9 <= t < self.t + self.duration - 1e-9


class SensorChannel:
    """Noise and faults on what the controller sees of one plant (see the module's doc)."""

    def __init__(self, config: Mapping):
        self.config = config
        self.rng = np.random.default_rng([int(config["sim.seed"]), 0x6E6F15E])
        self.wrist = WristSensor(config)  # noise.force_std_n is the sensor's noise
        self.image_std = float(config["noise.image_std"])
        hand = int(config["fault.force_hand"])
        self.force_key = f"hand{hand}_force"
        self.spike = _Window(config["fault.force_spike_t"], config["fault.force_spike_s"])
        self.spike_n = np.asarray(config["fault.force_spike_n"], float)
        self.offset = _Window(config["fault.force_offset_t"], _ALWAYS_S)
        self.offset_n = np.asarray(config["fault.force_offset_n"], float)
        self.nan = _Window(config["fault.nan_t"], config["fault.nan_s"])
        self.nan_key = str(config["fault.nan_sensor"])
        self.dropout = _Window(config["fault.camera_dropout_t"], config["fault.camera_dropout_s"])
        face = config["fault.occluded_face"]
        self.occlusion = _Window(config["fault.occlusion_t"] if face is not None else None,
                                 config["fault.occlusion_s"])
        self.occluded_corners = None
        if face is not None:
            self.occluded_corners = face_tags(config["box.size"])[face].corners_body()
        self.qp = _Window(config["fault.qp_t"], config["fault.qp_s"])
        self.qp_kind = str(config["fault.qp_kind"])
        self.qp_max_iterations = int(config["fault.qp_max_iterations"])
        self.overrun_t = config["fault.overrun_t"]
        self.overrun_extra_s = float(config["fault.overrun_extra_s"])
        self.overrun_ticks = int(config["fault.overrun_ticks"])
        self.applied: list[dict] = []
        self.dropped_frames = 0
        self._began: set = set()
        self._qp_on = False
        self._qp_default_iterations = None

    @property
    def enabled(self) -> bool:
        """Whether the channel changes anything at all (a plain run skips it)."""
        windows = (self.spike, self.offset, self.nan, self.dropout, self.occlusion, self.qp)
        return (self.wrist.enabled or self.image_std > 0 or self.overrun_t is not None
                or any(w.t is not None for w in windows))

    def _begin(self, kind: str, t: float, duration: float) -> None:
        if kind not in self._began:
            self._began.add(kind)
            self.applied.append({"kind": kind, "t": float(t),
                                 "duration_s": None if duration >= _ALWAYS_S else duration})

    # ---------------------------------------------------------------- sensors
    def sensors(self, s: Mapping) -> dict:
        """A copy of the sensor dict as the controller sees it."""
        t = float(s["t"])
        out = self.wrist.read(t, s) if self.wrist.enabled else dict(s)
        if self.offset.active(t):
            self._begin("force_offset", t, _ALWAYS_S)
            out[self.force_key] = np.asarray(out[self.force_key], float) + self.offset_n
        if self.spike.active(t):
            self._begin("force_spike", t, self.spike.duration)
            out[self.force_key] = np.asarray(out[self.force_key], float) + self.spike_n
        if self.nan.active(t):
            self._begin("nan", t, self.nan.duration)
            if self.nan_key not in out:
                raise ValueError(f"fault.nan_sensor = {self.nan_key!r}: this plant's sensors have "
                                 f"no such key (they have {', '.join(sorted(out))})")
            out[self.nan_key] = np.full(np.shape(out[self.nan_key]), np.nan)
        return out

    # ---------------------------------------------------------------- cameras
    def images(self, t: float, images: Mapping, cameras: Mapping | None = None,
               box_pose=None, windows: Mapping | None = None):
        """The frames the estimator gets: None during a camera dropout (no frame at all), else
        the images with the occluded tag painted over and noise added. cameras: name →
        pivotcpp.vision.CameraModel (``K``, ``T_camera_world``) and box_pose (position, 3×3 R,
        the plant's truth: the occluder is in the scene) are needed for the occlusion.
        windows: name → (column, row, w, h) the plant rendered (``plant.last_windows``); the
        noise goes on those pixels only, the flat grey around them carries nothing to read
        (None: the whole images)."""
        if self.dropout.active(t):
            self._begin("camera_dropout", t, self.dropout.duration)
            self.dropped_frames += 1
            return None
        out = dict(images)
        if self.occluded_corners is not None and self.occlusion.active(t):
            self._begin("occlusion", t, self.occlusion.duration)
            p, R = box_pose
            world = np.asarray(p, float) + self.occluded_corners @ np.asarray(R, float).T
            for name, cam in cameras.items():
                out[name] = _paint_over(out[name], world, cam)
        if self.image_std > 0:
            for name, img in out.items():
                c0, r0, w, h = (windows or {}).get(name, (0, 0, img.shape[1], img.shape[0]))
                if w * h == 0:
                    continue
                noisy = self.rng.standard_normal((h, w) + img.shape[2:], dtype=np.float32)
                noisy *= self.image_std
                noisy += img[r0:r0 + h, c0:c0 + w]
                np.rint(noisy, out=noisy)
                np.clip(noisy, 0, 255, out=noisy)
                out[name] = img.copy()
                out[name][r0:r0 + h, c0:c0 + w] = noisy
        return out

    # ---------------------------------------------------------------- controller
    def controller(self, t: float, ctrl) -> None:
        """Starts or ends the QP fault on a runtime.Controller (lockstep runs)."""
        from .._core import qp

        on = self.qp.active(t)
        if on and not self._qp_on:
            self._begin("qp_" + self.qp_kind, t, self.qp.duration)
            if self.qp_kind == "max_iterations":
                self._qp_default_iterations = int(ctrl.qp_max_iterations)
                ctrl.set_qp_max_iterations(self.qp_max_iterations)
            else:
                ctrl.inject_qp_fault(qp.Status.infeasible, self.qp.t + self.qp.duration)
        elif not on and self._qp_on and self._qp_default_iterations is not None:
            ctrl.set_qp_max_iterations(self._qp_default_iterations)
            self._qp_default_iterations = None
        self._qp_on = on

    def loop(self, t: float, rt) -> None:
        """Starts the thread overrun on a RealtimeController (--realtime runs)."""
        if self.overrun_t is not None and t >= float(self.overrun_t) - 1e-9 \
                and "overrun" not in self._began:
            self._begin("overrun", t, self.overrun_ticks * self.overrun_extra_s)
            rt.inject_overrun(self.overrun_extra_s, self.overrun_ticks)


def _paint_over(image: np.ndarray, corners_world: np.ndarray, camera) -> np.ndarray:
    """The image with the quadrilateral's bounding box (its projection, grown by 10 %) filled
    with mid grey: an object in front of the tag. Corners behind the camera: unchanged."""
    T = np.asarray(camera.T_camera_world, float)
    K = np.asarray(camera.K, float)
    pc = corners_world @ T[:3, :3].T + T[:3, 3]
    if np.any(pc[:, 2] <= 1e-6):
        return image
    uv = (pc @ K.T)[:, :2] / pc[:, 2:3]
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    grow = 0.1 * (hi - lo)
    h, w = image.shape[:2]
    u0, v0 = (int(np.clip(np.floor(x), 0, n)) for x, n in zip(lo - grow, (w, h)))
    u1, v1 = (int(np.clip(np.ceil(x) + 1, 0, n)) for x, n in zip(hi + grow, (w, h)))
    if u1 <= u0 or v1 <= v0:
        return image
    out = image.copy()
    out[v0:v1, u0:u1] = 128
    return out
