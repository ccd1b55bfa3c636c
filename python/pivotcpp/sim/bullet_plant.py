"""A PyBullet plant: one ``BulletWorld`` (table, box, cameras, measurement), the hands that grip
the box (a *drive*: the hands plant's force-driven balls, or the SDA5F's arms), and the
configured disturbances. It implements ``pivotcpp.sim.plant.Plant``; ``HandsPlant`` and
``Sda5fPlant`` are this class with their drive.

A drive provides: ``build()`` (its bodies, after the box), ``settle_command()`` and
``parse(command)``, ``settle_step(parsed)`` (each physics step of reset()'s settling),
``begin_period(parsed)``, ``before_physics_step(parsed, tau)``, ``after_physics_step()`` and
``end_period(substeps)`` around the physics steps of one control period, ``sensors()`` (its
hand keys), ``in_contact(hand)`` (the plant's truth) and ``arm_settings()``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from . import disturbances as disturbance_kinds
from .config import PlantConfig, resolve_config
from .plant import ClosingPlant
from .rotation import quat_to_matrix
from .world import BulletWorld

__all__ = ["HANDS", "INWARD_NORMAL_BODY", "START_GAP_M", "BulletPlant", "hand_contact_body"]

HANDS = (1, 2)
# Inward normal of each hand's face in the box frame: hand 1 on the −y face, hand 2 on +y.
INWARD_NORMAL_BODY = {1: np.array([0.0, 1.0, 0.0]), 2: np.array([0.0, -1.0, 0.0])}
START_GAP_M = 1e-4  # the balls start this far outside the faces: touching, no force


def hand_contact_body(config: PlantConfig, hand: int) -> np.ndarray:
    """Contact point of ``hand`` on the box surface, box frame."""
    half_y = config.box_size[1] / 2
    return np.array([config.hands_contact_ahead, -half_y if hand == 1 else half_y, 0.0])


class BulletPlant(ClosingPlant):
    """World + drive + disturbances. ``with HandsPlant(cfg) as plant: ...``"""

    name = "bullet"

    def __init__(self, config: Mapping | None, drive_type, *, gui: bool | None = None,
                 cache_dir=None, **drive_options):
        """``config``: a pivotcpp.config.Config, a mapping laid over the packaged defaults, or
        None (the defaults). ``gui=None`` takes ``sim.gui`` from the config."""
        self.full_config = resolve_config(config)
        self.config = PlantConfig.from_config(self.full_config)
        self.disturbances = disturbance_kinds.from_config(self.full_config)
        self.drive = drive_type(self, **drive_options)  # may refuse before we connect
        self.gui = self.config.sim_gui if gui is None else bool(gui)
        self.world = BulletWorld(self.config, gui=self.gui, cache_dir=cache_dir)
        self.disturbances_applied: list[dict] = []
        self._t = 0.0
        self._built = False

    # ------------------------------------------------------------------ life cycle
    @property
    def client(self) -> int:
        return self.world.client

    @property
    def box_id(self) -> int:
        return self.world.box_id

    @property
    def table_id(self) -> int:
        return self.world.table_id

    @property
    def bottle_id(self) -> int:
        """The bottle's body (−1 before it appears, or without one)."""
        return next((d.handle for d in self.disturbances if d.kind == "bottle"), -1)

    @property
    def last_frame_t(self):
        return self.world.last_frame_t

    @property
    def last_windows(self) -> dict:
        """name → (column, row, w, h) each camera rendered at the last render_cameras() (the
        whole image without camera.render_window; NO_WINDOW: the box out of view)."""
        return self.world.last_windows

    def close(self) -> None:
        world = getattr(self, "world", None)
        if world is not None:
            world.close()


    # ------------------------------------------------------------------ stepping
    def reset(self) -> dict:
        """Build a fresh world, let contacts form, return the first sensors at t = 0. Every
        reset gives bit-identical states."""
        self._require_open()
        self.world.build()
        self.drive.build()
        self.world.finish_build()
        self._built = True
        self._t = 0.0
        self.disturbances_applied = []
        for d in self.disturbances:
            d.reset()
        hold = self.drive.parse(self.drive.settle_command())
        # Contacts appear only after a step (getContactPoints is empty right after
        # createMultiBody): settle a few steps holding the hands where they are.
        for _ in range(max(1, self.config.sim_settle_steps)):
            self.drive.settle_step(hold)
            self.world.step()
        self.drive.reset_readings()
        return self._sensors()

    def step(self, command: Mapping) -> dict:
        """Apply ``command`` for one control period; return the sensors at its end. Hand forces
        are the mean over the period's physics steps of the force each ball applies ON the box."""
        self._require_built()
        parsed = self.drive.parse(command)
        self.drive.begin_period(parsed)
        dt = self.config.sim_dt
        n_sub = self.config.substeps
        for k in range(n_sub):
            self._start_due_disturbances(self._t + k * dt)
            self.drive.before_physics_step(parsed, k * dt)
            self.world.step()
            self.drive.after_physics_step()
        self.drive.end_period(n_sub)
        self._t += n_sub * dt
        return self._sensors()

    def physics_step(self) -> None:
        """One bare physics step of the engine (no drive, no disturbance, the plant's time
        unchanged): what `pivotcpp bench plant` times as the engine's own cost."""
        self._require_built()
        self.world.step()

    def _start_due_disturbances(self, t: float) -> None:
        for d in self.disturbances:
            record = d.start_if_due(self, t)
            if record is not None:
                self.disturbances_applied.append(record)

    def _sensors(self) -> dict:
        pos, quat, lin, ang = self.world.box_state()
        sensors = {"t": self._t, "box_position": pos, "box_quaternion": quat,
                   "box_linear_velocity": lin, "box_angular_velocity": ang}
        sensors.update(self.drive.sensors())
        return sensors

    # ------------------------------------------------------------------ the plant's record
    def measure(self) -> dict:
        """Ground truth for the success criteria (never given to the controller)."""
        self._require_built()
        out = self.world.measure_box(self._t)
        for i in HANDS:
            out[f"hand{i}_in_contact"] = bool(self.drive.in_contact(i))
        bottle = next((d for d in self.disturbances if d.kind == "bottle"), None)
        out.update(bottle.truth(self) if bottle is not None
                   else disturbance_kinds.no_bottle_truth())
        return out

    def arm_settings(self):
        """``runtime.ArmSettings`` of the plant's arms, None for hands without arms."""
        return self.drive.arm_settings()

    # ------------------------------------------------------------------ engine-neutral calls
    def box_state(self):
        return self.world.box_state()

    def spawn_cylinder(self, **kwargs) -> int:
        self._require_built()
        return self.world.spawn_cylinder(**kwargs)

    def body_pose(self, handle: int):
        return self.world.body_pose(handle)

    def touching_box(self, handle: int) -> bool:
        return self.world.touching_box(handle)

    def push_box(self, force_world, duration_s: float, point_body=None) -> None:
        self._require_built()
        self.world.push_box(force_world, duration_s, point_body=point_body)

    def add_box_force(self, force_world, point_world=None, duration_s=None, *,
                      point_body=None) -> None:
        """Push the box with ``force_world`` (N) at ``point_world`` (fixed in the world) or
        ``point_body`` (fixed on the box, box frame; default: its centre of mass) during the next
        ``duration_s`` seconds (default: one control period), every physics step."""
        self._require_built()
        duration = self.config.sim_control_period_s if duration_s is None else float(duration_s)
        self.world.push_box(force_world, duration, point_body=point_body,
                            point_world=point_world)

    # ------------------------------------------------------------------ hands on the box
    def hand_contact_body(self, hand: int) -> np.ndarray:
        return hand_contact_body(self.config, hand)

    def command_following_box(self, position, quaternion, linear_velocity=(0, 0, 0),
                              angular_velocity=(0, 0, 0), squeeze_n: float = 0.0,
                              extra_force=None) -> dict:
        """A command that keeps both balls on their contact points of a box at this pose and
        velocity, squeezing with ``squeeze_n`` along the normals; ``extra_force`` maps a hand to
        a world force added to its feedforward (e.g. its share of the box's weight)."""
        pos = np.asarray(position, float)
        quat = np.asarray(quaternion, float)
        v, w = np.asarray(linear_velocity, float), np.asarray(angular_velocity, float)
        R = quat_to_matrix(quat)
        r = self.config.hands_ball_radius
        command = {}
        for i in HANDS:
            n = R @ INWARD_NORMAL_BODY[i]
            hand = pos + R @ self.hand_contact_body(i) - r * n
            force = squeeze_n * n
            if extra_force is not None and i in extra_force:
                force = force + np.asarray(extra_force[i], float)
            command[f"hand{i}_position"] = hand
            command[f"hand{i}_velocity"] = v + np.cross(w, hand - pos)
            command[f"hand{i}_quaternion"] = quat.copy()
            command[f"hand{i}_force"] = force
            command[f"hand{i}_normal"] = n
        return command

    # ------------------------------------------------------------------ cameras
    def camera_views(self) -> dict:
        return self.world.camera_views()

    def camera_intrinsics(self, camera: str | None = None) -> np.ndarray:
        """3×3 K of ``camera``'s images at ``camera.width`` × ``camera.height``."""
        return self.world.camera(camera).intrinsics(self.config.camera_width,
                                                    self.config.camera_height)

    def camera_extrinsics(self, camera: str | None = None) -> np.ndarray:
        """4×4 world → OpenCV camera frame (x right, y down, z forward) of ``camera``."""
        return self.world.camera(camera).world_to_opencv()

    def render(self, width: int | None = None, height: int | None = None, camera=None):
        """(height, width, 3) uint8 RGB from a fixed camera (default: the centre one of the set,
        at ``camera.width`` × ``camera.height``), TinyRenderer (deterministic)."""
        self._require_built()
        return self.world.camera_image(width, height, camera)[0][:, :, :3].copy()

    def segmentation(self, width: int | None = None, height: int | None = None, camera=None):
        """(height, width) body id seen in each pixel (−1: nothing), same camera as render()."""
        self._require_built()
        return self.world.camera_image(width, height, camera)[1].astype(int)

    def frames_due(self, t: float | None = None) -> bool:
        """Whether a camera frame is due at plant time ``t`` (default: now)."""
        return self.world.frames_due(self._t if t is None else float(t))

    def render_cameras(self) -> dict:
        """{name: (H, W, 3) uint8} from the three cameras, of the state now."""
        self._require_built()
        return self.world.render_cameras(self._t)

    # ------------------------------------------------------------------ checks
    def _require_open(self):
        if not self.world.connected:
            raise RuntimeError("the plant is closed")

    def _require_built(self):
        self._require_open()
        if not self._built:
            raise RuntimeError("call reset() before step()/measure()/render()")
