"""What the mujoco plant builds (pivotcpp.sim.mujoco_hands): the world of the configuration as
an ``mujoco.MjSpec`` (table, box with its tag atlas, the two balls, the cameras), its MJCF text,
the cameras with MuJoCo's image model, and the contact model measured against Coulomb's law
(docs/plant.md, "The MuJoCo plant")."""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np

from .. import tags
from .bullet_plant import HANDS, INWARD_NORMAL_BODY, START_GAP_M, hand_contact_body
from .camera import Camera, camera_views
from .config import PlantConfig, resolve_config
from .rotation import quat_from_euler, quat_to_matrix
from .world import box_inertia_diagonal, box_vertices_body

__all__ = ["GEOM", "MujocoCamera", "build_spec", "contact_parameters", "coulomb_slide", "mjcf",
           "views", "wxyz", "xyzw"]

_BALL_COLOURS = {1: (0.75, 0.2, 0.2, 1.0), 2: (0.2, 0.3, 0.75, 1.0)}
GEOM = mujoco.mjtGeom


def xyzw(wxyz) -> np.ndarray:
    """MuJoCo's quaternion (w, x, y, z) as the plants' (x, y, z, w)."""
    w, x, y, z = wxyz
    return np.array([x, y, z, w], float)


def wxyz(xyzw) -> np.ndarray:
    x, y, z, w = xyzw
    return np.array([w, x, y, z], float)


class MujocoCamera(Camera):
    """A fixed pinhole camera rendered by MuJoCo: the same pose and vertical field of view as
    the Bullet plants' ``Camera``, with MuJoCo's image model. MuJoCo renders a symmetric
    frustum whose pixel (i, j) covers [j, j + 1) × [i, i + 1), so in OpenCV's convention (pixel
    centres at integer coordinates) the principal point is ((W − 1)/2, (H − 1)/2)."""

    def intrinsics(self, width: int, height: int) -> np.ndarray:
        fy = height / 2 / math.tan(math.radians(self.fov_deg) / 2)
        return np.array([[fy, 0, (width - 1) / 2], [0, fy, (height - 1) / 2], [0, 0, 1.0]])

    def camera_to_world(self) -> np.ndarray:
        """3×3 orientation of MuJoCo's camera frame (x right, y up, looking along −z)."""
        opencv = self.world_to_opencv()[:3, :3]  # rows: x right, y down, z forward (world)
        return (np.diag([1.0, -1.0, -1.0]) @ opencv).T


def _camera(cam: Camera) -> MujocoCamera:
    return MujocoCamera(eye=cam.eye, target=cam.target, up=cam.up, fov_deg=cam.fov_deg,
                        near=cam.near, far=cam.far)


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, float).reshape(9))
    return q


def contact_parameters(cfg: PlantConfig) -> tuple[list, list]:
    """(solref, solimp) of every contact geom, from mujoco.* (solimp's midpoint and power at
    MuJoCo's defaults, 0.5 and 2)."""
    return ([cfg.mujoco_solref_timeconst, cfg.mujoco_solref_dampratio],
            [*cfg.mujoco_solimp, 0.5, 2.0])


def build_spec(cfg: PlantConfig, views: dict, cache_dir=None, *, hands: bool = True,
                box_quat=None) -> mujoco.MjSpec:
    """The world of ``cfg`` as an MjSpec: table, box (named "box"), the two balls ("hand1",
    "hand2") touching the box's ±y faces (``hands``), the cameras of ``views``, a light.
    ``box_quat`` (x, y, z, w): the box's start orientation instead of box.initial_yaw_deg."""
    spec = mujoco.MjSpec()
    spec.modelname = "pivotcpp_hands"
    opt = spec.option
    opt.timestep = cfg.sim_dt
    opt.gravity = [0.0, 0.0, -cfg.sim_gravity]
    opt.iterations = cfg.sim_solver_iterations
    opt.cone = (mujoco.mjtCone.mjCONE_ELLIPTIC if cfg.mujoco_cone == "elliptic"
                else mujoco.mjtCone.mjCONE_PYRAMIDAL)
    opt.impratio = cfg.mujoco_impratio
    opt.noslip_iterations = cfg.mujoco_noslip_iterations
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = max(cfg.camera_width, 1280)
    spec.visual.global_.offheight = max(cfg.camera_height, 960)
    spec.visual.headlight.ambient = [0.45, 0.45, 0.45]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.quality.shadowsize = 0
    solref, solimp = contact_parameters(cfg)
    world = spec.worldbody

    half = [cfg.table_size[0] / 2, cfg.table_size[1] / 2, cfg.table_height / 2]
    world.add_geom(name="table", type=GEOM.mjGEOM_BOX, size=half,
                   pos=[cfg.table_center[0], cfg.table_center[1], cfg.table_height / 2],
                   friction=[cfg.friction_table, 0, 0], condim=3, solref=solref,
                   solimp=solimp, rgba=[0.6, 0.45, 0.3, 1])
    world.add_light(name="sun", pos=[0, 0, cfg.table_height + 3.0], dir=[0, 0, -1],
                    diffuse=[0.35, 0.35, 0.35], castshadow=False)

    size = np.asarray(cfg.box_size, float)
    start = [cfg.box_initial_position[0], cfg.box_initial_position[1],
             cfg.table_height + size[2] / 2]
    start_quat = wxyz(quat_from_euler(0.0, 0.0, math.radians(cfg.box_initial_yaw_deg))
                       if box_quat is None else box_quat)
    box = world.add_body(name="box", pos=start, quat=start_quat)
    box.add_freejoint(name="box")
    box.explicitinertial = True
    box.mass = cfg.box_mass
    box.ipos = list(cfg.box_com_offset)  # the body frame is the geometric centre
    box.iquat = [1.0, 0.0, 0.0, 0.0]
    box.inertia = list(box_inertia_diagonal(size, cfg.box_mass))
    box.add_geom(name="box", type=GEOM.mjGEOM_BOX, size=list(size / 2), friction=[0, 0, 0],
                 condim=3, solref=solref, solimp=solimp, group=3, rgba=[1, 1, 1, 0])
    vertices, indices, uvs, normals = tags.box_mesh(size)
    spec.add_texture(name="atlas", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     file=str(tags.atlas_path(size, cache_dir=cache_dir)))
    material = spec.add_material(name="tags", rgba=[1, 1, 1, 1])
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "atlas"
    spec.add_mesh(name="box_visual", uservert=np.ravel(vertices).tolist(),
                  userface=list(indices), usertexcoord=np.ravel(
                      [[u, 1.0 - v] for u, v in uvs]).tolist(),
                  usernormal=np.ravel(normals).tolist())
    box.add_geom(name="box_visual", type=GEOM.mjGEOM_MESH, meshname="box_visual",
                 material="tags", contype=0, conaffinity=0, group=1, mass=0.0)

    R = quat_to_matrix(xyzw(start_quat))
    r = cfg.hands_ball_radius
    for i in HANDS if hands else ():
        centre = np.asarray(start) + R @ (hand_contact_body(cfg, i)
                                          - (r + START_GAP_M) * INWARD_NORMAL_BODY[i])
        ball = world.add_body(name=f"hand{i}", pos=list(centre), quat=start_quat)
        ball.add_freejoint(name=f"hand{i}")
        ball.explicitinertial = True
        ball.mass = cfg.hands_ball_mass
        ball.ipos, ball.iquat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]  # unset: NaN (MjSpec)
        ball.inertia = [cfg.hands_ball_inertia] * 3
        ball.add_geom(name=f"hand{i}", type=GEOM.mjGEOM_SPHERE, size=[r, 0, 0],
                      friction=[cfg.friction_hand, 0, 0], condim=3, solref=solref,
                      solimp=solimp, rgba=list(_BALL_COLOURS[i]))

    for name, cam in views.items():
        world.add_camera(name=name, pos=list(cam.eye),
                         quat=list(_quat_from_matrix(cam.camera_to_world())),
                         fovy=cam.fov_deg)
    return spec


def mjcf(config: Mapping | None = None) -> str:
    """The MJCF text of the world the ``mujoco`` plant builds for ``config`` (before a bottle
    appears): for reading, or for MuJoCo's own viewer (``python -m mujoco.viewer``)."""
    cfg = PlantConfig.from_config(resolve_config(config))
    return build_spec(cfg, views(cfg)).to_xml()


def coulomb_slide(config: Mapping | None = None, force_ratio: float = 1.2,
                  duration_s: float = 0.5, *, on_edge: bool = False) -> dict:
    """The contact model against Coulomb's law (docs/plant.md, "The MuJoCo plant"): the box
    alone on the table (no hands), at rest, pushed along x through its centre of mass by
    ``force_ratio`` × μ m g (μ = friction.table) for ``duration_s``. Returns the distance it
    slid and Coulomb's: 0 below the ratio 1, ½ (F/m − μ g) t² above. ``on_edge``: the box
    stands balanced on one bottom edge along x (two vertex contacts, as a pivot has), its centre
    of mass above the edge, instead of on its bottom face."""
    cfg = PlantConfig.from_config(resolve_config(config))
    size = np.asarray(cfg.box_size, float)
    if on_edge:  # rotate about x until the centre of mass is over the −y bottom edge
        angle = math.atan2(size[1], size[2])
        quat = np.array([math.sin(angle / 2), 0.0, 0.0, math.cos(angle / 2)])
    else:
        quat = np.array([0.0, 0.0, 0.0, 1.0])
    spec = build_spec(cfg, {}, hands=False, box_quat=wxyz(quat))
    model = spec.compile()
    data = mujoco.MjData(model)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "box")
    a = int(model.jnt_qposadr[model.body_jntadr[body]])
    if on_edge:  # the edge's vertices on the table: the centre half the diagonal above it
        data.qpos[a + 2] = cfg.table_height + 0.5 * math.hypot(size[1], size[2])
    for _ in range(200):  # settle
        mujoco.mj_step(model, data)
    corners = box_vertices_body(size)

    def lowest():  # the bottom vertices touching the table (world), as the box stands now
        R = quat_to_matrix(xyzw(data.qpos[a + 3:a + 7]))
        world = data.qpos[a:a + 3] + corners @ R.T
        return world[world[:, 2] < cfg.table_height + 1e-3]

    start, start_feet = data.qpos[a:a + 3].copy(), lowest()
    mu, g, m = cfg.friction_table, cfg.sim_gravity, cfg.box_mass
    force = force_ratio * mu * m * g
    steps = int(round(duration_s / cfg.sim_dt))
    for _ in range(steps):
        data.xfrc_applied[body, :3] = [force, 0.0, 0.0]
        mujoco.mj_step(model, data)
    t = steps * cfg.sim_dt
    feet = lowest()
    coulomb = 0.5 * max(0.0, force / m - mu * g) * t * t
    return {"force_ratio": float(force_ratio), "duration_s": t,
            "slid_m": float(data.qpos[a] - start[0]),
            "feet_slid_m": float(np.mean(feet[:, 0]) - np.mean(start_feet[:, 0]))
            if len(feet) == len(start_feet) else float("nan"),
            "coulomb_m": coulomb, "feet": len(start_feet),
            "drift_yz_m": float(np.linalg.norm(data.qpos[a + 1:a + 3] - start[1:]))}


def views(cfg: PlantConfig) -> dict:
    """The Bullet plants' three cameras of ``camera.*`` as MujocoCameras (name → camera)."""
    return {name: _camera(cam) for name, cam in camera_views(
        cfg.table_height, cfg.box_initial_position, side=cfg.camera_side,
                        box_yaw_deg=cfg.box_initial_yaw_deg, distance=cfg.camera_distance,
                        side_offset=cfg.camera_side_offset, elevation=cfg.camera_elevation,
                        target_height=cfg.camera_target_height, fov_deg=cfg.camera_fov_deg).items()}
