"""What the controller sees in sensing mode (``sensing.enabled``; issue 5, section 3).

``SensingFeed`` sits between a plant and the controller: each control period it renders the
plant's three cameras when a frame is due (``camera.rate_hz``), estimates the box's pose from
the AprilTags (pivotcpp.vision, the C++ estimator, with cameras calibrated a little off the
plant's: ``camera.calibration_*``) and delivers that estimate ``sensing.vision_latency_s`` plus a
jitter of up to ``sensing.vision_jitter_s`` after the frames were taken (the pipeline's delay,
modelled in lockstep and drawn from ``sim.seed`` so that runs stay deterministic).
``sensors(plant_sensors)`` is the controller's input: the plant's sensors *without* the box's
ground truth (every ``box_*`` key removed) plus the newest delivered camera estimate
(``vision_valid``, ``vision_t``, ``vision_position``, ``vision_quaternion``). The hands'
positions, orientations and wrist forces stay: robot kinematics and force sensing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

import numpy as np

from .. import settings, vision
from ..tags import face_tags
from .sensor_models import FrameLatency, perturbed_camera

__all__ = ["SensingFeed", "plant_and_believed_cameras"]

# The vision thread's period when threaded: it looks for a new frame set this often (an idle
# look costs microseconds), so an estimate is picked up within it.
_THREAD_PERIOD_S = 0.002


def plant_and_believed_cameras(plant, config: Mapping) -> tuple[dict, list]:
    """The plant's cameras as it renders them (name → ``vision.CameraModel``) and, in the same
    order, the ones the estimator is given: each drawn a little off by the calibration error
    (``camera.calibration_*``), from a generator seeded by ``sim.seed``."""
    cfg = plant.config
    views = plant.camera_views()
    cameras = {n: vision.camera_model(views[n], cfg.camera_width, cfg.camera_height)
               for n in views}
    rng = np.random.default_rng([int(config["sim.seed"]), 0xCA1])
    return cameras, [perturbed_camera(c, config, rng) for c in cameras.values()]


class SensingFeed:
    """Cameras → AprilTag estimate → the controller's sensor dict, for one plant.

    ``threaded``: the frames are estimated in the C++ vision thread (``vision.VisionThread``,
    the other core) instead of in ``capture``; each estimate is delivered at the latency model's
    time or when the thread has it, whichever is later (a real-time run: the driver's period
    then holds the rendering only). A threaded feed on a plant that can stage a frame set
    (``stage_cameras``/``render_staged``: the mujoco plants) renders one camera per capture from
    the state of the frame's time, so that no period carries a whole set. ``close()`` stops the
    thread."""

    def __init__(self, plant, config: Mapping, channel=None, threaded: bool = False):
        self.plant = plant
        self.channel = channel  # pivotcpp.experiments.faults.SensorChannel: image faults, noise
        cfg = plant.config
        self.cameras, believed = plant_and_believed_cameras(plant, config)
        self.names = list(self.cameras)  # self.cameras: the true ones (the plant renders them)
        layout = vision.layout_from_face_tags(face_tags(cfg.box_size))
        self.estimator = vision.BoxPoseEstimator(layout, believed,
                                                 settings.estimator_settings(config))
        self.latency = FrameLatency(config)
        self._pending: deque = deque()  # (t_available, estimate)
        self.current = None  # the newest delivered estimate
        self.frames = 0
        self.invalid = 0
        self.detect_s: list[float] = []
        self.thread = None
        self._written: deque = deque()  # frame times written to the thread, not yet estimated
        self._staging = None  # (frame time, truth pose, {name: image}) of a staged frame set
        self.staged = threaded and callable(getattr(plant, "stage_cameras", None))
        if threaded:
            self.thread = vision.VisionThread(
                layout, believed, period_s=_THREAD_PERIOD_S, max_age_s=1.0,
                width=cfg.camera_width, height=cfg.camera_height,
                settings=settings.estimator_settings(config)).start()

    def close(self) -> None:
        """Stops the vision thread, if any (idempotent)."""
        if self.thread is not None:
            self.thread.stop()

    def capture(self, t: float, immediate: bool = False) -> None:
        """Renders and estimates if a frame is due at plant time ``t``; delivers every estimate
        whose latency has passed (``immediate``: this one at once, e.g. at the start, estimated
        here even when threaded)."""
        if self.staged and not immediate:
            self._render_staged(t)
        elif self.plant.frames_due(t):
            images = self.plant.render_cameras()
            self._frame_set(t, images, self._truth_pose(), immediate,
                            getattr(self.plant, "last_windows", None))
        if self.thread is not None:
            reading = self.thread.read(float(t))
            if reading.fresh:
                e = reading.estimate
                while self._written and self._written[0] < e.timestamp_s - 1e-9:
                    self._written.popleft()  # overwritten before the thread took it: dropped
                if self._written:
                    self._written.popleft()
                self._estimated(e, float(e.timestamp_s), False, now=t)
        self._deliver(t)

    def _truth_pose(self):
        """The box's true pose now (the fault channel's occlusion masks need it), or None."""
        if self.channel is None or not self.channel.enabled:
            return None
        truth = self.plant.measure()
        return truth["box_position"], _rotation(truth["box_quaternion"])

    def _render_staged(self, t: float) -> None:
        """One camera of the staged frame set per call; a new set is staged when the last one
        is complete and a frame is due."""
        if self._staging is None and self.plant.frames_due(t):
            self.plant.stage_cameras()
            self._staging = (float(t), self._truth_pose(), {}, dict(self.plant.last_windows))
        if self._staging is None:
            return
        t_frame, pose, images, windows = self._staging
        staged = self.plant.render_staged()
        if staged is None:  # the model was rebuilt under it (a bottle): the set is lost
            self._staging = None
            return
        images[staged[0]] = staged[1]
        if len(images) == len(self.names):
            self._staging = None
            self._frame_set(t_frame, images, pose, False, windows)

    def _frame_set(self, t: float, images: dict, pose, immediate: bool,
                   windows=None) -> None:
        """A rendered frame set of time ``t`` (``windows``: the pixels the plant rendered):
        through the fault channel, then estimated (here, or in the thread)."""
        if pose is not None:
            images = self.channel.images(t, images, self.cameras, pose, windows)
        if images is None:  # a camera dropout: no frame at all
            return
        frame = [images[n] for n in self.names]
        if self.thread is None or immediate:
            self._estimated(self.estimator.estimate(frame, float(t)), t, immediate)
        else:
            self.thread.write_frames(frame, float(t))
            self._written.append(float(t))

    def _estimated(self, estimate, t_frame: float, immediate: bool, now: float | None = None):
        self.frames += 1
        self.invalid += not estimate.valid
        self.detect_s.append(float(estimate.total_time_s))
        arrival = t_frame if immediate else self.latency.arrival(t_frame)
        self._pending.append((arrival if now is None else max(arrival, now), estimate))

    def _deliver(self, t: float) -> None:
        while self._pending and self._pending[0][0] <= t + 1e-9:
            self.current = self._pending.popleft()[1]

    def sensors(self, plant_sensors: Mapping) -> dict:
        """The controller's input: no ground truth, the newest delivered camera estimate."""
        out = {k: v for k, v in plant_sensors.items() if not k.startswith("box_")}
        e = self.current
        if e is not None and e.valid:
            out["vision_valid"] = True
            out["vision_t"] = float(e.timestamp_s)
            out["vision_position"] = np.asarray(e.position, float)
            out["vision_quaternion"] = np.asarray(e.quaternion, float)
        else:
            out["vision_valid"] = False
        return out


def _rotation(quaternion) -> np.ndarray:
    """3×3 R from (x, y, z, w)."""
    from .._core import model

    return np.asarray(model.rotation_from_quaternion(np.asarray(quaternion, float)), float)
