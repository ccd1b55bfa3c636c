"""The ``hands`` plant: table, AprilTag-textured box and two force-driven balls in PyBullet.

The balls stand in for the robot's two arms and present the interface the arm plant has
(pivotcpp.sim.plant.Plant; docs/api-contract.md, "Walking"): ``reset() -> sensors``,
``step(command) -> sensors`` (one control period of several physics steps), ``measure() ->
ground truth``. The box is moved only by contact.

Ball drive, every physics step (docs/plant.md, "The hands plant"): with n the commanded inward
normal and P = I − n nᵀ,

    F = P (Kp (p* − p) + Kd (v* − v) + f*) + (f*·n) n + Dn (n·(v* − v)) n + Kn (n·(p* − p)) n
        + m_ball g ẑ                                           (gravity compensation)
    τ = Kr log(q* q⁻¹) + Dr (ω* − ω)

stiff along the face, force control along the normal (a stiff normal PD explodes against Bullet's
rigid contact), and an orientation that turns with the box (a ball that keeps its orientation
rolls along the face and the pivot slips). Within a control period the targets move on with the
commanded velocity: p*(τ) = p_cmd + v_cmd τ, q*(τ) = exp(ω* τ) q_cmd, ω* from successive
quaternion commands. The gains are the ``hands.*`` keys.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pybullet as p

from .bullet_plant import HANDS, INWARD_NORMAL_BODY, START_GAP_M, BulletPlant
from .rotation import orientation_error, quat_multiply, quat_to_matrix, rotvec_to_quat
from .world import box_inertia_diagonal, box_vertices_body

__all__ = ["HANDS", "BallHands", "CommandTypeError", "HandsPlant", "ball_wrench", "commanded_rates",
           "box_inertia_diagonal", "box_vertices_body", "command_array"]

_COMMAND_SHAPES = (("position", 3), ("velocity", 3), ("quaternion", 4), ("force", 3),
                   ("normal", 3))


class CommandTypeError(TypeError, ValueError):
    """A command value that is not numbers (a string, None, bool or complex array). A TypeError,
    as everywhere in pivotcpp (docs/api-contract.md, "Bad input"), and a ValueError, as the
    plants' command errors were before."""


def command_array(command: Mapping, key: str, size: int, missing_hint: str = "") -> np.ndarray:
    """``command[key]`` as ``size`` finite floats (integers and float32 converted); ValueError
    naming the key for a missing key, a wrong shape or NaN/Inf, CommandTypeError (a TypeError)
    for values that are not real numbers."""
    if key not in command:
        raise ValueError(f"command is missing {key!r} ({size} numbers{missing_hint})")
    value = command[key]
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):  # ragged lists
        raw = None
    if value is None or raw is None or raw.dtype.kind not in "iuf":
        what = (f"an array of dtype {raw.dtype}" if isinstance(value, np.ndarray)
                else f"{value!r} ({type(value).__name__})")
        raise CommandTypeError(f"{key}: expected {size} real numbers (float64; integers and "
                               f"float32 are converted), got {what}")
    arr = raw.astype(float)
    if arr.shape != (size,):
        raise ValueError(f"{key}: expected shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{key}: non-finite value {arr.tolist()}")
    return arr


def parse_hand_commands(command: Mapping) -> dict:
    """Validated per-hand arrays {hand: {position, velocity, quaternion, force, normal}}, the
    quaternion and normal normalised; ValueError naming the key on anything wrong."""
    if not isinstance(command, Mapping):
        raise CommandTypeError(f"command: expected a mapping of hand arrays (the controller's "
                               f"command dict), got {type(command).__name__}")
    parsed = {}
    for i in HANDS:
        hand = {}
        for name, size in _COMMAND_SHAPES:
            key = f"hand{i}_{name}"
            arr = command_array(command, key, size)
            if name in ("quaternion", "normal"):
                norm = float(np.linalg.norm(arr))
                if norm < 1e-9:
                    raise ValueError(f"{key}: must be non-zero (it is normalised)")
                arr = arr / norm
            hand[name] = arr
        parsed[i] = hand
    return parsed


def commanded_rates(parsed: dict, q_prev: dict, period: float) -> dict:
    """{hand: the angular velocity its successive quaternion commands ask for} (world, rad/s),
    from the previous period's commands in ``q_prev``, which it updates (none yet: 0)."""
    rates = {}
    for i in HANDS:
        q = parsed[i]["quaternion"]
        rates[i] = orientation_error(q, q_prev.get(i, q)) / period
        q_prev[i] = q
    return rates


def ball_wrench(cfg, hand: dict, tau: float, omega_ref, pos, orn, lin, ang) -> tuple:
    """(force, torque) on one ball for the next physics step, world (the drive of this module's
    docstring; every engine's hands plant applies it): ``hand`` the ball's parsed command,
    ``tau`` the time into the control period, ``omega_ref`` the commanded angular velocity (None:
    0), the ball's position, quaternion (x, y, z, w), linear and angular velocity."""
    n = hand["normal"]
    err_p = hand["position"] + hand["velocity"] * tau - pos
    err_v = hand["velocity"] - lin
    tangential = cfg.hands_kp_tangential * err_p + cfg.hands_kd_tangential * err_v + hand["force"]
    tangential -= (tangential @ n) * n
    normal = (hand["force"] @ n + cfg.hands_kd_normal * (err_v @ n)
              + cfg.hands_kp_normal * (err_p @ n))
    force = tangential + normal * n
    force[2] += cfg.hands_ball_mass * cfg.sim_gravity
    w_ref = np.zeros(3) if omega_ref is None else omega_ref
    q_target = (quat_multiply(rotvec_to_quat(w_ref * tau), hand["quaternion"]) if tau
                else hand["quaternion"])
    torque = (cfg.hands_kp_orientation * orientation_error(q_target, orn)
              + cfg.hands_kd_orientation * (w_ref - ang))
    return force, torque


class BallHands:
    """The hands plant's drive: two force-driven balls touching the ±y faces at body
    x = hands.contact_ahead, z = 0."""

    def __init__(self, plant: BulletPlant):
        self.plant = plant
        self.ball_ids: dict[int, int] = {}
        self._q_cmd_prev: dict[int, np.ndarray] = {}
        self._omega_ref: dict[int, np.ndarray] = {}
        self._force_sum = {i: np.zeros(3) for i in HANDS}
        self._forces = {i: np.zeros(3) for i in HANDS}
        self._contacts = {i: False for i in HANDS}

    def build(self) -> None:
        world, cfg = self.plant.world, self.plant.config
        c = world.client
        r = cfg.hands_ball_radius
        box_pos, box_quat = world.box_state()[:2]
        R = quat_to_matrix(box_quat)
        self.ball_ids = {}
        for i in HANDS:
            center_body = (self.plant.hand_contact_body(i)
                           - (r + START_GAP_M) * INWARD_NORMAL_BODY[i])
            ball = p.createMultiBody(
                cfg.hands_ball_mass,
                p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=c),
                p.createVisualShape(p.GEOM_SPHERE, radius=r,
                                    rgbaColor=[0.75, 0.2, 0.2, 1] if i == 1
                                    else [0.2, 0.3, 0.75, 1], physicsClientId=c),
                basePosition=list(box_pos + R @ center_body), baseOrientation=list(box_quat),
                physicsClientId=c)
            p.changeDynamics(ball, -1, lateralFriction=cfg.friction_hand, spinningFriction=0.0,
                             rollingFriction=0.0, restitution=0.0, linearDamping=0.0,
                             angularDamping=0.0,
                             localInertiaDiagonal=[cfg.hands_ball_inertia] * 3,
                             physicsClientId=c)
            self.ball_ids[i] = ball
        self._q_cmd_prev = {}

    # ------------------------------------------------------------------ commands
    def settle_command(self) -> dict:
        """What reset() applies while contacts form: hold the hands on the box."""
        return self.plant.command_following_box(*self.plant.world.box_state())

    def parse(self, command: Mapping) -> dict:
        return parse_hand_commands(command)

    def settle_step(self, parsed: dict) -> None:
        self._drive(parsed, 0.0, {})

    def begin_period(self, parsed: dict) -> None:
        self._omega_ref = commanded_rates(parsed, self._q_cmd_prev,
                                          self.plant.config.sim_control_period_s)
        self._force_sum = {i: np.zeros(3) for i in HANDS}

    def before_physics_step(self, parsed: dict, tau: float) -> None:
        self._drive(parsed, tau, self._omega_ref)

    def after_physics_step(self) -> None:
        for i in HANDS:
            force, touching = self.plant.world.force_on_box(self.ball_ids[i])
            self._force_sum[i] += force
            self._contacts[i] = touching

    def end_period(self, substeps: int) -> None:
        self._forces = {i: self._force_sum[i] / substeps for i in HANDS}

    def reset_readings(self) -> None:
        """After reset()'s settling: no force measured yet, the contacts as they are."""
        self._forces = {i: np.zeros(3) for i in HANDS}
        self._contacts = {i: self.in_contact(i) for i in HANDS}
        self._q_cmd_prev = {}

    def _drive(self, cmd: dict, tau: float, omega_ref: dict) -> None:
        cfg, c = self.plant.config, self.plant.world.client
        for i, ball in self.ball_ids.items():
            pos, orn = p.getBasePositionAndOrientation(ball, physicsClientId=c)
            lin, ang = p.getBaseVelocity(ball, physicsClientId=c)
            pos = np.array(pos)
            force, torque = ball_wrench(cfg, cmd[i], tau, omega_ref.get(i), pos, orn,
                                        np.array(lin), np.array(ang))
            p.applyExternalForce(ball, -1, force.tolist(), pos.tolist(), p.WORLD_FRAME,
                                 physicsClientId=c)
            p.applyExternalTorque(ball, -1, torque.tolist(), p.WORLD_FRAME, physicsClientId=c)

    # ------------------------------------------------------------------ sensing
    def in_contact(self, hand: int) -> bool:
        return self.plant.world.force_on_box(self.ball_ids[hand])[1]

    def sensors(self) -> dict:
        c = self.plant.world.client
        out = {}
        for i in HANDS:
            ball = self.ball_ids[i]
            pos, quat = p.getBasePositionAndOrientation(ball, physicsClientId=c)
            vel = p.getBaseVelocity(ball, physicsClientId=c)[0]
            out[f"hand{i}_position"], out[f"hand{i}_velocity"] = np.array(pos), np.array(vel)
            out[f"hand{i}_quaternion"] = np.array(quat)
            out[f"hand{i}_force"] = self._forces[i].copy()
            out[f"hand{i}_in_contact"] = bool(self._contacts[i])
        return out

    def arm_settings(self):
        return None  # the balls are the hands: no arms for the controller to drive


class HandsPlant(BulletPlant):
    """Box on a table held by two force-driven balls. ``with HandsPlant(cfg) as plant: ...``"""

    name = "hands"

    def __init__(self, config: Mapping | None = None, *, gui: bool | None = None,
                 cache_dir=None):
        super().__init__(config, BallHands, gui=gui, cache_dir=cache_dir)

    @property
    def ball_ids(self) -> dict:
        return self.drive.ball_ids
