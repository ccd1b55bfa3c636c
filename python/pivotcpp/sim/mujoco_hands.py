"""The ``mujoco`` plant: the hands plant in MuJoCo (docs/plant.md, "The MuJoCo plant").

The same world as ``HandsPlant`` (pivotcpp.sim.hands), built from the same configuration keys:
a static table, the box as a free body (mass, centre of mass and inertia of ``box.*``) with the
AprilTag atlas on a visual mesh, two free balls driven by forces on every physics step (the ball
drive of pivotcpp.sim.hands, applied through ``xfrc_applied``: never a weld or a mocap body that
would move the box kinematically), the bottle as a free body that lands on the top by contact,
the push as an applied force, and the three tag cameras rendered by ``mujoco.Renderer``. The
model is generated from the configuration with ``mujoco.MjSpec`` every reset (``mjcf()`` gives
it as MJCF text); nothing is kept by hand.

MuJoCo's contacts are soft: ``mujoco.*`` (solref, solimp, the friction cone, impratio) decide
how stiff a contact is and how far a loaded vertex creeps; docs/plant.md gives the values and
the measurements that chose them. Pair friction: MuJoCo takes the larger of two geoms'
coefficients, so the box's geoms carry 0 and the table, the balls and the bottle the pair values
(``friction.table``, ``friction.hand``, the bottle's), as the Bullet plant does with its
products.

Headless rendering uses EGL (``MUJOCO_GL=egl``, set by ``import pivotcpp`` when unset; Debian:
libegl1 and libgl1-mesa-dri, tools/apt-packages.txt).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping

import mujoco
import numpy as np

from . import disturbances as disturbance_kinds
from .bullet_plant import HANDS, hand_contact_body
from .camera import WINDOW_FILL, Camera, window_frustum
from .config import PlantConfig, PlantConfigError, resolve_config
from .hands import ball_wrench, commanded_rates, parse_hand_commands
from .mujoco_world import (
    GEOM,
    MujocoCamera,
    build_spec,
    contact_parameters,
    coulomb_slide,
    mjcf,
    views,
    wxyz,
    xyzw,
)
from .plant import ClosingPlant
from .rotation import (
    quat_to_matrix,
)
from .world import (
    _TIME_EPS_S,
    NO_WINDOW,
    _pixels,
    blank_image,
    box_truth,
    camera_windows,
    push_entry,
)

__all__ = ["MujocoCamera", "MujocoHandsPlant", "coulomb_slide", "mjcf"]


class MujocoHandsPlant(ClosingPlant):
    """Box on a table held by two force-driven balls, in MuJoCo.
    ``with MujocoHandsPlant(cfg) as plant: ...`` (pivotcpp.sim.plant.Plant)."""

    name = "mujoco"

    def __init__(self, config: Mapping | None = None, *, gui: bool | None = None,
                 cache_dir=None):
        self.full_config = resolve_config(config)
        self.config = PlantConfig.from_config(self.full_config)
        if (self.config.sim_gui if gui is None else bool(gui)):
            raise PlantConfigError("sim.gui = true: the mujoco plant runs headless (open "
                                   "pivotcpp.sim.mujoco_hands.mjcf(config) in MuJoCo's viewer, "
                                   "or use --plant hands for a GUI)")
        self.disturbances = disturbance_kinds.from_config(self.full_config)
        self.disturbances_applied: list[dict] = []
        self._cache_dir = cache_dir
        self._views = views(self.config)
        self.spec = self.model = self.data = None
        self._renderers: dict = {}
        self._open = True
        self._t = 0.0
        self._pushes: list = []  # [force, world point or None, steps left, body point or None]
        self._next_frame = 0
        self.last_frame_t = None
        self._staged, self._frame_data, self._staged_windows = [], None, {}
        self.last_windows: dict = {}  # name -> the window each camera rendered (last frame set)
        self._q_cmd_prev: dict = {}
        self._forces = {i: np.zeros(3) for i in HANDS}
        self._contacts = {i: False for i in HANDS}

    # ------------------------------------------------------------------ life cycle
    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers = {}
        self.model = self.data = self.spec = None
        self._open = False

    def _compiled(self, model, data) -> None:
        """A (re)compiled model: the ids every call uses, renderers dropped (they hold the
        model)."""
        self.model, self.data = model, data
        ids = mujoco.mj_name2id
        self.box_body = ids(model, mujoco.mjtObj.mjOBJ_BODY, "box")
        self.box_geom = ids(model, mujoco.mjtObj.mjOBJ_GEOM, "box")
        self.table_geom = ids(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
        self._find_hands(model)
        free = [b for b in range(1, model.nbody) if model.body_jntnum[b] == 1 and
                model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_FREE]
        self._qadr = {b: int(model.jnt_qposadr[model.body_jntadr[b]]) for b in free}
        self._vadr = {b: int(model.jnt_dofadr[model.body_jntadr[b]]) for b in free}
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers = {}
        self._staged = []  # a staged frame set does not survive a new model (a bottle's)
        self._frame_data = None

    def _find_hands(self, model) -> None:
        """The bodies and geoms of the two balls (hand 1, hand 2)."""
        ids = mujoco.mj_name2id
        self.ball_bodies = {i: ids(model, mujoco.mjtObj.mjOBJ_BODY, f"hand{i}") for i in HANDS}
        self.ball_geoms = {i: ids(model, mujoco.mjtObj.mjOBJ_GEOM, f"hand{i}") for i in HANDS}

    def _restart(self) -> None:
        """A fresh world: the model compiled from the configuration, time and records at 0."""
        if not self._open:
            raise RuntimeError("the plant is closed")
        self.spec = build_spec(self.config, self._views, self._cache_dir)
        model = self.spec.compile()
        self._compiled(model, mujoco.MjData(model))
        mujoco.mj_forward(self.model, self.data)
        self._restart_records()

    def _restart_records(self) -> None:
        self._t = 0.0
        self._pushes = []
        self._next_frame = 0
        self.last_frame_t = None
        self.disturbances_applied = []
        for d in self.disturbances:
            d.reset()

    def reset(self) -> dict:
        """Build a fresh world, let contacts form, return the first sensors at t = 0. Every
        reset gives bit-identical states."""
        self._restart()
        self._q_cmd_prev = {}
        hold = parse_hand_commands(self.command_following_box(*self.box_state()))
        for _ in range(max(1, self.config.sim_settle_steps)):
            self._drive(hold, 0.0, {})
            self._physics_step()
        self._forces = {i: np.zeros(3) for i in HANDS}
        self._contacts = {i: self.in_contact(i) for i in HANDS}
        self._q_cmd_prev = {}
        return self._sensors()

    def step(self, command: Mapping) -> dict:
        """Apply ``command`` for one control period; return the sensors at its end. Hand forces
        are the mean over the period's physics steps of the force each ball applies ON the box."""
        self._require_built()
        parsed = parse_hand_commands(command)
        omega_ref = commanded_rates(parsed, self._q_cmd_prev, self.config.sim_control_period_s)
        force_sum = {i: np.zeros(3) for i in HANDS}
        dt, n_sub = self.config.sim_dt, self.config.substeps
        for k in range(n_sub):
            for d in self.disturbances:
                record = d.start_if_due(self, self._t + k * dt)
                if record is not None:
                    self.disturbances_applied.append(record)
            self._drive(parsed, k * dt, omega_ref)
            self._physics_step()
            for i in HANDS:
                force, touching = self._force_on_box(self.ball_geoms[i])
                force_sum[i] += force
                self._contacts[i] = touching
        self._forces = {i: force_sum[i] / n_sub for i in HANDS}
        self._t += n_sub * dt
        return self._sensors()

    def physics_step(self) -> None:
        """One bare physics step of the engine (no drive, no disturbance, the plant's time
        unchanged): what `pivotcpp bench plant` times as the engine's own cost."""
        self._require_built()
        mujoco.mj_step(self.model, self.data)

    def _physics_step(self) -> None:
        self._apply_pushes()
        self._engine_step()

    def _engine_step(self) -> None:
        mujoco.mj_step(self.model, self.data)

    def _apply_pushes(self) -> None:
        """The pushes' force on the box for the next physics step (their steps counted down)."""
        d = self.data
        d.xfrc_applied[self.box_body] = 0.0
        if self._pushes:
            centre, quat = self.box_state()[:2]
            R = quat_to_matrix(quat)
            com = centre + R @ np.asarray(self.config.box_com_offset, float)
            for push in self._pushes:
                point = com if push[1] is None else push[1]
                if push[3] is not None:
                    point = centre + R @ push[3]
                d.xfrc_applied[self.box_body, :3] += push[0]
                d.xfrc_applied[self.box_body, 3:] += np.cross(point - com, push[0])
                push[2] -= 1
            self._pushes = [push for push in self._pushes if push[2] > 0]

    # ------------------------------------------------------------------ the ball drive
    def _body_state(self, body: int):
        """(position, quaternion xyzw, linear velocity, angular velocity) of a free body's
        frame, world, from qpos and qvel (current after mj_step; the free joint's angular
        velocity is in the body frame)."""
        d = self.data
        a, v = self._qadr[body], self._vadr[body]
        pos = d.qpos[a:a + 3].copy()
        quat = xyzw(d.qpos[a + 3:a + 7])
        R = quat_to_matrix(quat)
        return pos, quat, d.qvel[v:v + 3].copy(), R @ d.qvel[v + 3:v + 6]

    def _drive(self, cmd: dict, tau: float, omega_ref: dict) -> None:
        """The force and torque on each ball for the next physics step (pivotcpp.sim.hands)."""
        for i, ball in self.ball_bodies.items():
            force, torque = ball_wrench(self.config, cmd[i], tau, omega_ref.get(i),
                                        *self._body_state(ball))
            self.data.xfrc_applied[ball, :3] = force
            self.data.xfrc_applied[ball, 3:] = torque

    # ------------------------------------------------------------------ contacts
    def _contact_forces(self, geom: int, other: int):
        """[(force ON ``other`` from ``geom``, world; contact point; distance)] of the last
        physics step's contacts between the two geoms."""
        m, d = self.model, self.data
        out = []
        f6 = np.zeros(6)
        for k in range(d.ncon):
            c = d.contact[k]
            if {c.geom1, c.geom2} != {geom, other}:
                continue
            mujoco.mj_contactForce(m, d, k, f6)
            on_geom2 = c.frame.reshape(3, 3).T @ f6[:3]  # geom1 on geom2, world
            out.append((on_geom2 if c.geom2 == other else -on_geom2, c.pos.copy(), c.dist))
        return out

    def _force_on_box(self, geom: int):
        """(force of ``geom`` ON the box, world; touching) from the last physics step."""
        force = np.zeros(3)
        touching = False
        for f, _, dist in self._contact_forces(geom, self.box_geom):
            force += f
            touching = touching or dist <= self.config.hands_contact_tolerance
        if not touching:
            touching = self._gap(geom) <= self.config.hands_contact_tolerance
        return force, touching

    def _gap(self, geom: int) -> float:
        tol = self.config.hands_contact_tolerance
        mujoco.mj_kinematics(self.model, self.data)
        return mujoco.mj_geomDistance(self.model, self.data, geom, self.box_geom, 2 * tol, None)

    def in_contact(self, hand: int) -> bool:
        return self._force_on_box(self.ball_geoms[hand])[1]

    # ------------------------------------------------------------------ sensors and truth
    def _sensors(self) -> dict:
        pos, quat, lin, ang = self.box_state()
        out = {"t": self._t, "box_position": pos, "box_quaternion": quat,
               "box_linear_velocity": lin, "box_angular_velocity": ang}
        for i in HANDS:
            bpos, bquat, blin, _ = self._body_state(self.ball_bodies[i])
            out[f"hand{i}_position"], out[f"hand{i}_velocity"] = bpos, blin
            out[f"hand{i}_quaternion"] = bquat
            out[f"hand{i}_force"] = self._forces[i].copy()
            out[f"hand{i}_in_contact"] = bool(self._contacts[i])
        return out

    def measure(self) -> dict:
        """Ground truth for the success criteria (never given to the controller). The vertices
        on the table: MuJoCo's box-table contacts within the tolerance (it reports contacts
        once the shapes overlap, as Bullet's manifold does in practice), or with
        sim.contact_measure = "gap" every vertex within the tolerance of the top (docs/plant.md,
        "Which vertices are on the table")."""
        self._require_built()
        contacts = [(point, point, force[2], dist) for force, point, dist
                    in self._contact_forces(self.table_geom, self.box_geom)]
        out = box_truth(self._t, self.box_state(), contacts, self.config)
        for i in HANDS:
            out[f"hand{i}_in_contact"] = bool(self.in_contact(i))
        bottle = next((d for d in self.disturbances if d.kind == "bottle"), None)
        out.update(bottle.truth(self) if bottle is not None
                   else disturbance_kinds.no_bottle_truth())
        return out

    def arm_settings(self):
        return None  # the balls are the hands: no arms for the controller to drive

    # ------------------------------------------------------------------ engine-neutral calls
    def box_state(self):
        """The box frame's (its geometric centre's) position, quaternion (x, y, z, w), linear
        and angular velocity in the world."""
        return self._body_state(self.box_body)

    def spawn_cylinder(self, *, radius_m, height_m, mass_kg, friction, position, quaternion,
                       linear_velocity, angular_velocity) -> int:
        """A free cylinder added to the running model (MjSpec.recompile keeps every other
        body's state), moving as given; returns its body id."""
        self._require_built()
        r, h, m = float(radius_m), float(height_m), float(mass_kg)
        n = sum(1 for b in range(self.model.nbody) if self.model.body(b).name.startswith("body"))
        name = f"body{n}"
        body = self.spec.worldbody.add_body(name=name, pos=list(position),
                                            quat=list(wxyz(quaternion)))
        body.add_freejoint(name=name)
        body.explicitinertial = True
        body.mass = m
        body.ipos, body.iquat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
        body.inertia = [m * (3 * r * r + h * h) / 12] * 2 + [m * r * r / 2]
        solref, solimp = contact_parameters(self.config)
        body.add_geom(name=name, type=GEOM.mjGEOM_CYLINDER, size=[r, h / 2, 0],
                      friction=[float(friction), 0, 0], condim=3, solref=solref,
                      solimp=solimp, rgba=[0.15, 0.55, 0.25, 1])
        model, data = self.spec.recompile(self.model, self.data)
        self._compiled(model, data)
        handle = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        a, v = self._qadr[handle], self._vadr[handle]
        data.qpos[a:a + 3] = position
        data.qpos[a + 3:a + 7] = wxyz(quaternion)
        data.qvel[v:v + 3] = linear_velocity
        data.qvel[v + 3:v + 6] = quat_to_matrix(quaternion).T @ np.asarray(angular_velocity)
        mujoco.mj_forward(model, data)
        return handle

    def body_pose(self, handle: int):
        return self._body_state(handle)[:2]

    def touching_box(self, handle: int) -> bool:
        """Whether that body is within hands.contact_tolerance of the box."""
        tol = self.config.hands_contact_tolerance
        geoms = [g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == handle]
        return any(self._gap(g) <= tol for g in geoms)

    def push_box(self, force_world, duration_s: float, point_body=None,
                 point_world=None) -> None:
        """Push the box with ``force_world`` (N) at ``point_world`` (fixed in the world) or
        ``point_body`` (fixed on the box, box frame; default: its centre of mass) during the next
        ``duration_s`` seconds, every physics step."""
        self._require_built()
        self._pushes.append(push_entry(force_world, duration_s, point_body, point_world,
                                       self.config.sim_dt))

    def add_box_force(self, force_world, point_world=None, duration_s=None, *,
                      point_body=None) -> None:
        """As the Bullet plants' (default duration: one control period)."""
        duration = self.config.sim_control_period_s if duration_s is None else float(duration_s)
        self.push_box(force_world, duration, point_body=point_body, point_world=point_world)

    # ------------------------------------------------------------------ hands on the box
    def hand_contact_body(self, hand: int) -> np.ndarray:
        return hand_contact_body(self.config, hand)

    def command_following_box(self, position, quaternion, linear_velocity=(0, 0, 0),
                              angular_velocity=(0, 0, 0), squeeze_n: float = 0.0,
                              extra_force=None) -> dict:
        """As ``BulletPlant.command_following_box``."""
        from .bullet_plant import BulletPlant
        return BulletPlant.command_following_box(self, position, quaternion, linear_velocity,
                                                 angular_velocity, squeeze_n, extra_force)

    # ------------------------------------------------------------------ cameras
    def camera_views(self) -> dict:
        """The three fixed cameras of ``camera.*`` (name → MujocoCamera), as the Bullet plants
        place them."""
        return dict(self._views)

    def _camera_name(self, camera) -> str:
        if camera is None:
            return self.config.camera_side
        if isinstance(camera, Camera):
            for name, view in self._views.items():
                if (view.eye, view.target, view.fov_deg) == (camera.eye, camera.target,
                                                             camera.fov_deg):
                    return name
            raise ValueError("the mujoco plant renders its own cameras only "
                             f"({sorted(self._views)})")
        if camera not in self._views:
            raise ValueError(f"unknown camera {camera!r}; known: {sorted(self._views)}")
        return camera

    def camera_intrinsics(self, camera: str | None = None) -> np.ndarray:
        return self._views[self._camera_name(camera)].intrinsics(self.config.camera_width,
                                                                 self.config.camera_height)

    def camera_extrinsics(self, camera: str | None = None) -> np.ndarray:
        return self._views[self._camera_name(camera)].world_to_opencv()

    def _image(self, width, height, camera, segmentation=False, window=None,
               data=None) -> np.ndarray:
        self._require_built()
        width = self.config.camera_width if width is None else _pixels("width", width)
        height = self.config.camera_height if height is None else _pixels("height", height)
        key = (width, height)
        if key not in self._renderers:
            if (width > self.model.vis.global_.offwidth
                    or height > self.model.vis.global_.offheight):
                raise ValueError(f"the mujoco plant renders at most "
                                 f"{self.model.vis.global_.offwidth} × "
                                 f"{self.model.vis.global_.offheight} pixels, asked "
                                 f"{width} × {height}")
            try:
                self._renderers[key] = mujoco.Renderer(self.model, height, width)
            except mujoco.FatalError as exc:
                raise RuntimeError(
                    f"MuJoCo cannot render ({exc}) with MUJOCO_GL="
                    f"{os.environ.get('MUJOCO_GL', '')!r}: headless rendering needs "
                    "MUJOCO_GL=egl set before mujoco is first imported (import pivotcpp first, "
                    "or export MUJOCO_GL=egl) and the Debian packages libegl1 and "
                    "libgl1-mesa-dri (tools/apt-packages.txt)") from exc
        renderer = self._renderers[key]
        if data is None:  # a staged snapshot has its kinematics already
            data = self.data
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_camlight(self.model, data)
        if segmentation:
            renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera=self._camera_name(camera))
        if (window is not None and not segmentation
                and tuple(window) != (0, 0, width, height)):
            return _render_window(renderer, window, width, height)
        image = renderer.render().copy()
        if segmentation:
            renderer.disable_segmentation_rendering()
        return image

    def render(self, width: int | None = None, height: int | None = None, camera=None):
        """(height, width, 3) uint8 RGB from a fixed camera (default: the centre one)."""
        return self._image(width, height, camera)

    def segmentation(self, width: int | None = None, height: int | None = None, camera=None):
        """(height, width) body id seen in each pixel (−1: nothing), same camera as render()."""
        ids = self._image(width, height, camera, segmentation=True)
        geom = ids[:, :, 0].astype(int)
        body = np.where(geom >= 0, self.model.geom_bodyid[np.clip(geom, 0, None)], -1)
        return np.where(ids[:, :, 1] == int(mujoco.mjtObj.mjOBJ_GEOM), body, -1)

    def frames_due(self, t: float | None = None) -> bool:
        t = self._t if t is None else float(t)
        return t >= self._next_frame / self.config.camera_rate_hz - _TIME_EPS_S

    def render_cameras(self) -> dict:
        """{name: (H, W, 3) uint8} from the three cameras, of the state now."""
        images = {}
        self.last_windows = camera_windows(self._views, self.box_state(), self.config)
        for name, window in self.last_windows.items():
            images[name] = (blank_image(self.config) if window == NO_WINDOW
                            else self._image(None, None, name, window=window))
        self._frame_served()
        return images

    def _frame_served(self) -> None:
        self._next_frame = int(math.floor(self._t * self.config.camera_rate_hz
                                          + _TIME_EPS_S)) + 1
        self.last_frame_t = self._t

    def stage_cameras(self) -> list:
        """A frame set of the state now, to be rendered one camera at a time later
        (render_staged), as three hardware-triggered cameras expose together and deliver one
        after another: the state is copied (a snapshot of MuJoCo's data, microseconds) and the
        frame marked served as render_cameras() does. Returns the cameras' names, in the order
        render_staged() gives them."""
        self._require_built()
        if self._frame_data is None:
            self._frame_data = mujoco.MjData(self.model)
        mujoco.mj_copyData(self._frame_data, self.model, self.data)
        mujoco.mj_kinematics(self.model, self._frame_data)
        mujoco.mj_camlight(self.model, self._frame_data)
        self._staged_windows = camera_windows(self._views, self.box_state(), self.config)
        self.last_windows = dict(self._staged_windows)
        self._staged = list(self._views)
        self._frame_served()
        return list(self._staged)

    def render_staged(self):
        """(name, (H, W, 3) uint8) of the next camera of the staged frame set, rendered from its
        snapshot (camera.render_window as render_cameras()); None when none is left, or when the
        model was rebuilt since (a bottle appeared: that frame set is lost)."""
        if not self._staged:
            return None
        name = self._staged.pop(0)
        window = self._staged_windows[name]
        if window == NO_WINDOW:
            return name, blank_image(self.config)
        return name, self._image(None, None, name, window=window, data=self._frame_data)

    # ------------------------------------------------------------------ checks
    def _require_built(self):
        if not self._open:
            raise RuntimeError("the plant is closed")
        if self.model is None:
            raise RuntimeError("call reset() before step()/measure()/render()")


def _render_window(renderer, window, width: int, height: int) -> np.ndarray:
    """The ``width`` × ``height`` image of the scene ``renderer`` was last updated with,
    rendered only in ``window`` = (column, row, w, h) and WINDOW_FILL grey elsewhere: the
    scene's camera frustum narrowed to the window (MuJoCo's pixel (i, j) covers [j, j + 1) ×
    [i, i + 1) of the frustum's extent, so the window's pixels are the full render's), drawn
    into the window's corner of the offscreen buffer. mujoco.Renderer renders its whole buffer
    only, so this uses its context (``_gl_context``, ``_mjr_context``) with MuJoCo's own calls;
    tests/python/test_vision_window.py checks the pixels against a full render."""
    c0, r0, w, h = window
    for cam in renderer.scene.camera:  # the two eyes of the stereo pair: both the same here
        left, right, bottom, top = window_frustum(width, height, window, cam.frustum_top)
        cam.frustum_center, cam.frustum_width = (left + right) / 2, (right - left) / 2
        cam.frustum_bottom, cam.frustum_top = bottom, top
    rect = mujoco.MjrRect(0, 0, w, h)
    if renderer._gl_context is not None:
        renderer._gl_context.make_current()
    mujoco.mjr_render(rect, renderer.scene, renderer._mjr_context)
    pixels = np.empty((h, w, 3), np.uint8)
    mujoco.mjr_readPixels(pixels, None, rect, renderer._mjr_context)
    image = np.full((height, width, 3), WINDOW_FILL, np.uint8)
    image[r0:r0 + h, c0:c0 + w] = pixels[::-1]  # OpenGL's rows run bottom up
    return image
