"""What the PyBullet plants share: the physics client, the table, the AprilTag box, the camera
set, the pushes on the box, bodies spawned into the world, and the plant-side measurement of
the box. The plants (pivotcpp.sim.hands, pivotcpp.sim.sda5f) each compose one ``BulletWorld``
with the hands that grip the box (docs/plant.md).
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from .. import tags
from .camera import WINDOW_FILL, Camera, camera_views
from .config import PlantConfig
from .rotation import euler_from_matrix, quat_from_euler, quat_to_matrix

__all__ = ["BulletWorld", "box_inertia_diagonal", "box_truth", "box_vertices_body", "push_entry",
           "table_vertices", "vertices_within_gap"]

_VERTEX_MATCH_M = 5e-3  # a box–table contact point this close to a vertex belongs to it
_TIME_EPS_S = 1e-9  # plant times add up control periods: compare with this slack


def box_vertices_body(size) -> np.ndarray:
    """(8, 3) vertices; bit k of the index set ⇔ + on axis k (pivot::model::make_box)."""
    half = np.asarray(size, float) / 2
    return np.array([[half[0] if i & 1 else -half[0], half[1] if i & 2 else -half[1],
                      half[2] if i & 4 else -half[2]] for i in range(8)])


def box_inertia_diagonal(size, mass) -> np.ndarray:
    """Solid box about its centre: m/12 (y² + z², x² + z², x² + y²)."""
    x, y, z = size
    return mass / 12.0 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])


def vertices_within_gap(vertices, config: PlantConfig) -> np.ndarray:
    """(8,) bools: the vertices (8 × 3, world) over the table and at most
    hands.contact_tolerance above its top, touching it or not (``sim.contact_measure = "gap"``,
    the same in every engine; docs/plant.md, "Which vertices are on the table")."""
    v = np.asarray(vertices, float)
    over = np.all(np.abs(v[:, :2] - np.asarray(config.table_center, float))
                  <= np.asarray(config.table_size, float) / 2, axis=1)
    return over & (v[:, 2] - config.table_height <= config.hands_contact_tolerance)


def box_truth(t: float, state, contacts, config: PlantConfig) -> dict:
    """The box's part of every plant's measure(): its pose and velocities (``state`` as
    box_state() gives it), its vertices, which bottom ones are on the table (table_vertices of
    the engine's box-table ``contacts``), and its tilt."""
    pos, quat, lin, ang = state
    R = quat_to_matrix(quat)
    vertices = box_corners(state, config)
    on_table, positions, normal_forces, other = table_vertices(vertices, contacts, config)
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, R[2, 2]))))
    return {"t": t, "box_position": pos, "box_quaternion": quat,
            "box_euler": euler_from_matrix(R), "box_linear_velocity": lin,
            "box_angular_velocity": ang, "box_vertices": vertices,
            "vertex_on_table": on_table,
            "table_contact_vertices": [int(v) for v in np.flatnonzero(on_table)],
            "table_contact_positions": positions,
            "table_contact_normal_force": normal_forces,
            "table_contact_other_points": other, "tilt_deg": tilt}


def box_corners(state, config: PlantConfig) -> np.ndarray:
    """The box's 8 corners (world, 8 × 3) from its ``state`` as box_state() gives it."""
    pos, quat = state[0], state[1]
    return np.asarray(pos, float) + box_vertices_body(config.box_size) @ quat_to_matrix(quat).T


# The window of a camera that rendered nothing (the box out of view): no pixel to read.
NO_WINDOW = (0, 0, 0, 0)


def camera_windows(views: dict, state, config: PlantConfig) -> dict:
    """name → the window (column, row, w, h) each camera of ``views`` renders of the box in
    ``state`` (box_state()): Camera.window of its 8 corners with camera.render_window, else the
    whole image; NO_WINDOW where the box is out of view. One rule for every plant."""
    whole = (0, 0, config.camera_width, config.camera_height)
    if not config.camera_render_window:
        return {name: whole for name in views}
    corners = box_corners(state, config)
    return {name: cam.window(corners, config.camera_width, config.camera_height) or NO_WINDOW
            for name, cam in views.items()}


def blank_image(config: PlantConfig) -> np.ndarray:
    """A camera image with nothing rendered (the box out of view): WINDOW_FILL grey."""
    return np.full((config.camera_height, config.camera_width, 3), WINDOW_FILL, np.uint8)


def table_vertices(vertices, contacts, config: PlantConfig) -> tuple:
    """Which of the box's vertices (8 × 3, world) are on the table, from the engine's box-table
    ``contacts`` [(point on the box, point on the table, normal force on the box, distance)]:
    (on_table (8,) bools, {vertex: mean contact point}, {vertex: summed normal force}, the
    number of contact points at no vertex). A contact within hands.contact_tolerance belongs to
    the vertex within 5 mm of it; with ``sim.contact_measure = "gap"`` every vertex within the
    tolerance of the top is on the table too (vertices_within_gap), at its own place."""
    on_table = np.zeros(8, bool)
    points, normal_forces, other = {}, {}, 0
    for on_box, on_table_pt, normal, distance in contacts:
        if distance > config.hands_contact_tolerance:
            continue
        d = np.linalg.norm(vertices - np.asarray(on_box, float), axis=1)
        v = int(np.argmin(d))
        if d[v] > _VERTEX_MATCH_M:
            other += 1
            continue
        on_table[v] = True
        points.setdefault(v, []).append(np.asarray(on_table_pt, float))
        normal_forces[v] = normal_forces.get(v, 0.0) + float(normal)
    if config.sim_contact_measure == "gap":
        near = vertices_within_gap(vertices, config) & ~on_table
        for v in np.flatnonzero(near):
            points[int(v)] = [np.array([vertices[v, 0], vertices[v, 1], config.table_height])]
        on_table |= near
    return on_table, {v: np.mean(ps, axis=0) for v, ps in points.items()}, normal_forces, other


def push_entry(force_world, duration_s, point_body, point_world, dt: float) -> list:
    """A push as every plant keeps it, checked: [force (3), world point or None, physics steps
    left, body point or None]; ValueError naming the argument that is wrong."""
    force = np.asarray(force_world, float)
    if force.shape != (3,) or not np.all(np.isfinite(force)):
        raise ValueError(f"force_world: expected 3 finite numbers, got {force_world!r}")
    if point_world is not None and point_body is not None:
        raise ValueError("give point_world or point_body, not both")
    points = {}
    for name, value in (("point_world", point_world), ("point_body", point_body)):
        arr = None if value is None else np.asarray(value, float)
        if arr is not None and (arr.shape != (3,) or not np.all(np.isfinite(arr))):
            raise ValueError(f"{name}: expected 3 finite numbers, got {value!r}")
        points[name] = arr
    if not duration_s > 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    return [force, points["point_world"], max(1, int(round(duration_s / dt))),
            points["point_body"]]


def _pixels(name: str, value) -> int:
    """An image dimension given to render(): an integer in 1..4096 (camera.width's range)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: expected an integer number of pixels, got {value!r}")
    if not 1 <= value <= 4096:
        raise ValueError(f"{name}: expected 1..4096 pixels, got {value}")
    return int(value)


class BulletWorld:
    """The table, the box and the cameras in one PyBullet client."""

    def __init__(self, config: PlantConfig, *, gui: bool, cache_dir=None):
        self.config = config
        self.gui = bool(gui)
        self._cache_dir = cache_dir
        self.client = p.connect(p.GUI if self.gui else p.DIRECT)
        if self.client < 0:
            raise RuntimeError("pybullet.connect failed (GUI mode needs a display)")
        self.box_id = self.table_id = -1
        self._com_offset = np.zeros(3)
        self._pushes = []  # [force (3), world point or None, physics steps left, body point]
        self._next_frame = 0  # index k of the next camera frame (due at k / camera.rate_hz)
        self.last_frame_t = None  # plant time of the last render_cameras()
        self.last_windows: dict = {}  # name -> the window each camera rendered then

    @property
    def connected(self) -> bool:
        return self.client is not None and self.client >= 0

    def close(self) -> None:
        if self.connected:
            p.disconnect(physicsClientId=self.client)
        self.client = None

    # ------------------------------------------------------------------ building
    def build(self) -> None:
        """A fresh simulation with the table and the box (the hands come after)."""
        c, cfg = self.client, self.config
        p.resetSimulation(physicsClientId=c)
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 0, physicsClientId=c)
        p.setGravity(0, 0, -cfg.sim_gravity, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=cfg.sim_dt,
                                    numSolverIterations=cfg.sim_solver_iterations,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        self._pushes = []
        self._next_frame = 0
        self.last_frame_t = None

        # table: a static block whose top is the plane z = table_height
        half = [cfg.table_size[0] / 2, cfg.table_size[1] / 2, cfg.table_height / 2]
        self.table_id = p.createMultiBody(
            0, p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c),
            p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.6, 0.45, 0.3, 1],
                                physicsClientId=c),
            basePosition=[cfg.table_center[0], cfg.table_center[1], cfg.table_height / 2],
            physicsClientId=c)
        p.changeDynamics(self.table_id, -1, lateralFriction=cfg.friction_table,
                         restitution=0.0, physicsClientId=c)

        # box: box collision shape, textured mesh visual (a GEOM_BOX cannot carry a tag)
        size = cfg.box_size
        vertices, indices, uvs, normals = tags.box_mesh(size)
        visual = p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices, uvs=uvs,
                                     normals=normals, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        start = np.array([cfg.box_initial_position[0], cfg.box_initial_position[1],
                          cfg.table_height + size[2] / 2])
        start_quat = quat_from_euler(0.0, 0.0, math.radians(cfg.box_initial_yaw_deg))
        # The centre of mass is box.com_offset from the box frame (its geometric centre, where
        # the shapes and tags are). Bullet reports and resets a base by its centre of mass;
        # box_state() and the pushes convert back, so every caller sees the box frame.
        self._com_offset = np.asarray(cfg.box_com_offset, float)
        self.box_id = p.createMultiBody(
            cfg.box_mass,
            p.createCollisionShape(p.GEOM_BOX, halfExtents=[s / 2 for s in size],
                                   physicsClientId=c),
            visual, basePosition=list(start), baseOrientation=list(start_quat),
            baseInertialFramePosition=list(self._com_offset), physicsClientId=c)
        # Bullet multiplies the two bodies' coefficients: the box's is 1, the pair values sit on
        # the table, the hands and the bottle (docs/plant.md).
        p.changeDynamics(self.box_id, -1, lateralFriction=1.0, spinningFriction=0.0,
                         rollingFriction=0.0, restitution=0.0, linearDamping=0.0,
                         angularDamping=0.0,
                         localInertiaDiagonal=list(box_inertia_diagonal(size, cfg.box_mass)),
                         physicsClientId=c)
        texture = p.loadTexture(str(tags.atlas_path(size, cache_dir=self._cache_dir)),
                                physicsClientId=c)
        p.changeVisualShape(self.box_id, -1, textureUniqueId=texture, physicsClientId=c)

    def finish_build(self) -> None:
        """After the hands are in: the GUI's camera on the box, rendering back on."""
        if self.gui:
            c = self.client
            p.resetDebugVisualizerCamera(1.3, 60.0, -30.0, list(self.box_state()[0]),
                                         physicsClientId=c)
            p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 1, physicsClientId=c)

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        """One physics step: the pushes under way, then the engine."""
        self._apply_pushes()
        p.stepSimulation(physicsClientId=self.client)

    def push_box(self, force_world, duration_s: float, point_body=None,
                 point_world=None) -> None:
        """Push the box with ``force_world`` (N) at ``point_world`` (fixed in the world) or
        ``point_body`` (fixed on the box, box frame; default: its centre of mass) during the next
        ``duration_s`` seconds, every physics step."""
        self._pushes.append(push_entry(force_world, duration_s, point_body, point_world,
                                       self.config.sim_dt))

    def _apply_pushes(self) -> None:
        c = self.client
        if self._pushes:
            com, orn = p.getBasePositionAndOrientation(self.box_id, physicsClientId=c)
            centre = np.asarray(com) - quat_to_matrix(orn) @ self._com_offset
            for push in self._pushes:
                point = com if push[1] is None else push[1]
                if push[3] is not None:
                    point = centre + quat_to_matrix(orn) @ push[3]
                p.applyExternalForce(self.box_id, -1, push[0].tolist(), list(point),
                                     p.WORLD_FRAME, physicsClientId=c)
                push[2] -= 1
            self._pushes = [push for push in self._pushes if push[2] > 0]

    # ------------------------------------------------------------------ bodies
    def box_state(self):
        """The box frame's (its geometric centre's) position, quaternion, linear and angular
        velocity in the world."""
        c = self.client
        pos, quat = p.getBasePositionAndOrientation(self.box_id, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.box_id, physicsClientId=c)
        quat, ang = np.array(quat), np.array(ang)
        arm = quat_to_matrix(quat) @ self._com_offset  # centre of mass from the centre
        return np.array(pos) - arm, quat, np.array(lin) - np.cross(ang, arm), ang

    def spawn_cylinder(self, *, radius_m, height_m, mass_kg, friction, position, quaternion,
                       linear_velocity, angular_velocity) -> int:
        c = self.client
        r, h, m = radius_m, height_m, mass_kg
        body = p.createMultiBody(
            m, p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=h, physicsClientId=c),
            p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=h,
                                rgbaColor=[0.15, 0.55, 0.25, 1], physicsClientId=c),
            basePosition=list(position), baseOrientation=list(quaternion), physicsClientId=c)
        # The box's coefficient is 1 (Bullet multiplies them): the body carries the pair value.
        p.changeDynamics(body, -1, lateralFriction=friction, spinningFriction=0.0,
                         rollingFriction=0.0, restitution=0.0, linearDamping=0.0,
                         angularDamping=0.0,
                         localInertiaDiagonal=[m * (3 * r * r + h * h) / 12] * 2 + [m * r * r / 2],
                         physicsClientId=c)
        p.resetBaseVelocity(body, list(linear_velocity), list(angular_velocity),
                            physicsClientId=c)
        return body

    def body_pose(self, handle: int):
        pos, quat = p.getBasePositionAndOrientation(handle, physicsClientId=self.client)
        return np.array(pos), np.array(quat)

    def box_contact_points(self, body: int, link: int | None = None):
        """PyBullet's contact points between ``body`` (one of its links) and the box."""
        if link is None:
            return p.getContactPoints(bodyA=body, bodyB=self.box_id, physicsClientId=self.client)
        return p.getContactPoints(bodyA=body, bodyB=self.box_id, linkIndexA=link,
                                  physicsClientId=self.client)

    def touching_box(self, handle: int, link: int | None = None) -> bool:
        """Whether ``body`` (one of its links) is within hands.contact_tolerance of the box, by
        its contact points or, with a box.com_offset, the shapes' closest points: Bullet's
        contact manifold misses a small gap once the box is a compound shape (an offset centre
        of mass makes it one)."""
        tol = self.config.hands_contact_tolerance
        if any(pt[8] <= tol for pt in self.box_contact_points(handle, link)):
            return True
        if not self._com_offset.any():
            return False
        if link is None:
            near = p.getClosestPoints(handle, self.box_id, tol, physicsClientId=self.client)
        else:
            near = p.getClosestPoints(handle, self.box_id, tol, linkIndexA=link,
                                      physicsClientId=self.client)
        return any(pt[8] <= tol for pt in near)

    def force_on_box(self, body: int, link: int | None = None):
        """(force of ``body`` ON the box, world; touching) from the last physics step."""
        force = np.zeros(3)
        touching = False
        for pt in self.box_contact_points(body, link):
            n_on_b = np.asarray(pt[7])
            # force on B: −normal·n_B + friction along the lateral directions (docs/plant.md)
            on_b = (-pt[9] * n_on_b + pt[10] * np.asarray(pt[11]) + pt[12] * np.asarray(pt[13]))
            force += on_b if pt[2] == self.box_id else -on_b
            touching = touching or pt[8] <= self.config.hands_contact_tolerance
        if not touching and self._com_offset.any():
            touching = self.touching_box(body, link)
        return force, touching

    # ------------------------------------------------------------------ measurement
    def measure_box(self, t: float) -> dict:
        """The box's ground truth: pose, velocities, vertices, which bottom vertices touch the
        table (and where, and how hard), and its tilt."""
        contacts = [(pt[5] if pt[1] == self.box_id else pt[6],
                     pt[6] if pt[1] == self.box_id else pt[5], pt[9], pt[8])
                    for pt in p.getContactPoints(bodyA=self.box_id, bodyB=self.table_id,
                                                 physicsClientId=self.client)]
        return box_truth(t, self.box_state(), contacts, self.config)

    # ------------------------------------------------------------------ cameras
    def camera_views(self) -> dict:
        """The three fixed cameras of ``camera.*`` (name → Camera), looking at the box's start:
        "<side>", "<side>_left", "<side>_right" (default side "front": "front", ...)."""
        cfg = self.config
        return camera_views(cfg.table_height, cfg.box_initial_position, side=cfg.camera_side,
                            box_yaw_deg=cfg.box_initial_yaw_deg, distance=cfg.camera_distance,
                            side_offset=cfg.camera_side_offset, elevation=cfg.camera_elevation,
                            target_height=cfg.camera_target_height, fov_deg=cfg.camera_fov_deg)

    def camera(self, camera) -> Camera:
        if isinstance(camera, Camera):
            return camera
        views = self.camera_views()
        if camera is None:
            return views[self.config.camera_side]
        if camera not in views:
            raise ValueError(f"unknown camera {camera!r}; known: {sorted(views)}")
        return views[camera]

    def camera_image(self, width, height, camera, window=None):
        """(RGBA (H, W, 4) uint8, segmentation (H, W)) from TinyRenderer (deterministic).
        ``window`` = (column, row, w, h): only those pixels are rendered (the full render's
        pixels there), the rest WINDOW_FILL grey (segmentation −1); None: the whole image."""
        width = self.config.camera_width if width is None else _pixels("width", width)
        height = self.config.camera_height if height is None else _pixels("height", height)
        camera = self.camera(camera)
        if window is None or tuple(window) == (0, 0, width, height):
            _, _, rgba, _, seg = p.getCameraImage(
                width, height, camera.view_matrix(), camera.projection_matrix(width, height),
                renderer=p.ER_TINY_RENDERER, physicsClientId=self.client)
            return (np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4),
                    np.asarray(seg).reshape(height, width))
        c0, r0, w, h = window
        _, _, rgba, _, seg = p.getCameraImage(
            w, h, camera.view_matrix(), camera.window_projection_matrix(width, height, window),
            renderer=p.ER_TINY_RENDERER, physicsClientId=self.client)
        image = np.full((height, width, 4), WINDOW_FILL, np.uint8)
        image[..., 3] = 255
        image[r0:r0 + h, c0:c0 + w] = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)
        mask = np.full((height, width), -1, dtype=np.asarray(seg).dtype)
        mask[r0:r0 + h, c0:c0 + w] = np.asarray(seg).reshape(h, w)
        return image, mask

    def frames_due(self, t: float) -> bool:
        """Whether a camera frame is due at plant time ``t``: frames are due at
        k / ``camera.rate_hz``, k = 0, 1, ..., and a frame stays due until render_cameras()."""
        return t >= self._next_frame / self.config.camera_rate_hz - _TIME_EPS_S

    def render_cameras(self, t: float) -> dict:
        """{name: (H, W, 3) uint8} from the three cameras at ``camera.width`` × ``height``, of
        the state at plant time ``t`` (now); every frame due so far is served (frames missed
        between two calls are skipped, not queued)."""
        views = self.camera_views()
        self.last_windows = camera_windows(views, self.box_state(), self.config)
        images = {}
        for name, window in self.last_windows.items():
            images[name] = (blank_image(self.config) if window == NO_WINDOW else
                            self.camera_image(None, None, views[name], window)[0][:, :, :3].copy())
        self._next_frame = int(math.floor(t * self.config.camera_rate_hz + _TIME_EPS_S)) + 1
        self.last_frame_t = t
        return images
