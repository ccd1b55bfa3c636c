"""The box's pose from AprilTags seen by fixed cameras (docs/vision.md).

    from pivotcpp import vision
    cams = vision.plant_cameras(plant, 640, 480)           # name -> CameraModel
    layout = vision.layout_from_face_tags(face_tags(cfg.box_size))
    estimate = vision.estimate_box([plant.render(640, 480, n) for n in cams], list(cams.values()),
                                   layout)
    with vision.VisionThread(layout, list(cams.values())) as vt:
        vt.write_frames(images, t)     # copied: the C++ thread never holds Python memory
        reading = vt.read(now)         # newest estimate, .fresh, .stale

The C++ side is ``pivotcpp._core.vision`` (re-exported here). ``VisionThread`` stops its thread
explicitly (``stop()``, the ``with`` block, or an ``atexit`` hook), joining with the GIL released
and re-raising an error the thread parked.
"""

from __future__ import annotations

import atexit
import weakref

import numpy as np

from ._core.vision import (
    BoxEstimatorSettings,
    BoxPoseEstimate,
    BoxPoseEstimator,
    BoxTag,
    BoxTagLayout,
    CameraModel,
    FusionSettings,
    TagDetection,
    TagDetector,
    TagDetectorSettings,
    VisionLoop,
    VisionLoopSettings,
    VisionReading,
    detect,
    estimate_box,
)

__all__ = ["BoxEstimatorSettings", "BoxPoseEstimate", "BoxPoseEstimator", "BoxTag",
           "BoxTagLayout", "CameraModel", "FusionSettings", "TagDetection", "TagDetector",
           "TagDetectorSettings", "VisionLoop", "VisionLoopSettings", "VisionReading",
           "VisionThread", "camera_model", "detect", "estimate_box", "estimator_settings",
           "layout_from_face_tags", "plant_cameras"]

_live: weakref.WeakSet = weakref.WeakSet()


def _integer(name: str, value, what: str = "an integer") -> int:
    """``value`` as an int (an int or numpy integer, not a bool); TypeError naming it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: expected {what}, got {value!r} ({type(value).__name__})")
    return int(value)


def _real(name: str, value, what: str = "a number") -> float:
    """``value`` as a float (an int or float, not a bool or a string); TypeError naming it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                     np.floating)):
        raise TypeError(f"{name}: expected {what}, got {value!r} ({type(value).__name__})")
    return float(value)


def _image_size(name: str, value) -> int:
    """An image dimension: an integer in 1..16384 (TypeError / ValueError naming it)."""
    value = _integer(name, value, "an integer number of pixels")
    if not 1 <= value <= 16384:
        raise ValueError(f"{name}: expected 1..16384 pixels, got {value}")
    return value


def camera_model(camera, width: int, height: int) -> CameraModel:
    """A ``CameraModel`` from a ``pivotcpp.sim.Camera`` for its ``width`` × ``height`` images
    (the estimators then refuse images of another size: their poses would be wrong)."""
    for attr in ("intrinsics", "world_to_opencv"):
        if not callable(getattr(camera, attr, None)):
            raise TypeError(f"camera: expected a pivotcpp.sim.Camera (with intrinsics() and "
                            f"world_to_opencv()), got {type(camera).__name__}")
    width, height = _image_size("width", width), _image_size("height", height)
    return CameraModel(np.asarray(camera.intrinsics(width, height), float),
                       np.asarray(camera.world_to_opencv(), float), width=width, height=height)


def plant_cameras(plant, width: int = 640, height: int = 480) -> dict:
    """name → ``CameraModel`` of the plant's fixed cameras (``plant.camera_views()``)."""
    return {name: camera_model(cam, width, height) for name, cam in plant.camera_views().items()}


def layout_from_face_tags(tags) -> BoxTagLayout:
    """A validated ``BoxTagLayout`` from ``pivotcpp.sim.face_tags(...)`` (a dict or a list)."""
    return BoxTagLayout(tags)


def estimator_settings(decimate: float | None = None, nthreads: int | None = None,
                       **fusion) -> BoxEstimatorSettings:
    """``BoxEstimatorSettings`` with the given detector settings and fusion fields
    (``max_orientation_deviation_rad=...``, ``refine=...``); validated (ValueError; a value of
    the wrong type is a TypeError naming the field)."""
    s = BoxEstimatorSettings()
    d = s.detector
    if decimate is not None:
        d.decimate = _real("decimate", decimate)
    if nthreads is not None:
        d.nthreads = _integer("nthreads", nthreads)
    s.detector = d
    f = s.fusion
    for key, value in fusion.items():
        if key.startswith("_") or not hasattr(f, key) or callable(getattr(f, key)):
            fields = sorted(k for k in dir(f) if not k.startswith("_")
                            and not callable(getattr(f, k)))
            raise ValueError(f"unknown fusion setting {key!r} (FusionSettings has: "
                             f"{', '.join(fields)})")
        current = getattr(f, key)
        if isinstance(current, bool):
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"{key}: expected True or False, got {value!r}")
            value = bool(value)
        elif isinstance(current, int):
            value = _integer(key, value)
        else:
            value = _real(key, value)
        setattr(f, key, value)
    s.fusion = f
    s.validate()
    return s


class VisionThread:
    """``VisionLoop`` as a context manager: the estimator in its own C++ thread at ``period_s``.

    layout: ``BoxTagLayout`` (or what it accepts); cameras: ``CameraModel`` list (the images of
    ``write_frames`` come in this order); width, height: every image's size; max_age_s: a reading
    older than this is ``stale``.
    """

    def __init__(self, layout, cameras, *, period_s: float = 1.0 / 30.0, max_age_s: float = 0.2,
                 width: int = 640, height: int = 480, max_channels: int = 3,
                 settings: BoxEstimatorSettings | None = None, max_consecutive_overruns: int = 0):
        loop = VisionLoopSettings()
        loop.period_s = _real("period_s", period_s, "a period in seconds")
        loop.max_age_s = _real("max_age_s", max_age_s, "an age in seconds")
        loop.width = _image_size("width", width)
        loop.height = _image_size("height", height)
        loop.max_channels = _integer("max_channels", max_channels, "1, 3 or 4")
        loop.max_consecutive_overruns = _integer("max_consecutive_overruns",
                                                 max_consecutive_overruns)
        loop.validate()
        self._loop = VisionLoop(layout, list(cameras), settings, loop)

    def start(self) -> VisionThread:
        if not self._loop.running:
            self._loop.start()
            _live.add(self)
        return self

    def stop(self) -> None:
        """Stops and joins the thread (idempotent); re-raises an error it parked."""
        _live.discard(self)
        self._loop.stop()

    def __enter__(self) -> VisionThread:
        return self.start()

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.stop()
            return
        try:  # the body's exception wins; the thread's error is attached to it
            self.stop()
        except Exception as loop_error:  # noqa: BLE001
            if hasattr(exc, "add_note"):
                exc.add_note(f"the vision thread also failed: {loop_error!r}")

    def write_frames(self, images, timestamp_s: float) -> None:
        """One uint8 image per camera, copied into the newest frame set."""
        if isinstance(images, np.ndarray):
            raise TypeError("images: expected a list of images, one per camera, got one numpy "
                            "array; pass [image] for a single camera")
        self._loop.write_frames(list(images), _real("timestamp_s", timestamp_s))

    def read(self, now_s: float) -> VisionReading:
        """The newest estimate (``.estimate``), ``.fresh``, ``.stale`` and ``.age_s``."""
        return self._loop.read(float(now_s))

    def stats(self) -> dict:
        """Frames written / processed / dropped, detection and total time p50/p99 (s)."""
        return self._loop.stats()

    @property
    def running(self) -> bool:
        return self._loop.running

    @property
    def failed(self) -> bool:
        return self._loop.failed


@atexit.register
def _stop_forgotten_threads() -> None:
    for vt in list(_live):
        try:
            vt.stop()
        except Exception:  # noqa: BLE001 - at exit there is nobody left to tell
            pass

