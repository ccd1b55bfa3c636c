"""The ``sda5f`` plant: the dual-arm robot of urdf/sda5f.urdf walking the box in PyBullet.

Same world and interface as the ``hands`` plant (table, AprilTag box, ``reset() -> sensors``,
``step(command) -> sensors``, ``measure()``), with the two balls on the robot's tool flanges:

- **Joints are velocity-controlled**, as on the FS100: each control period applies the command's
  ``arm1_joint_velocity`` / ``arm2_joint_velocity`` (rad/s, the arm's 7 joints from the shoulder)
  with PyBullet's VELOCITY_CONTROL and the URDF's effort limits as the motor force limits. The
  torso joint is held still. Hand 1 (the box's −y face) is the arm nearer that face.
- **Wrist force sensors**: ``enableJointForceTorqueSensor`` on the fixed ``*_joint_ft_sensor``;
  the reading is turned into the force the ball applies ON the box (world frame) by removing the
  weight of what hangs below the sensor (sensor body and ball), as a real sensor's gravity
  compensation does. ``hand{i}_force`` is its mean over the period's physics steps.
- **Sensors** add ``arm{i}_joint_position`` / ``arm{i}_joint_velocity`` (7 each) to the hands
  plant's keys; ``hand{i}_position`` is the ball centre from the simulated link state.
- The ball is a soft contact (``sda5f.contact_stiffness`` / ``contact_damping``, a rubber ball):
  the force loop around a velocity-controlled arm needs a finite contact stiffness (docs/traps.md,
  "Admittance on stiff contact").

``reset()`` places the arms by inverse kinematics so that the balls touch the faces at the grasp
(``hands.contact_ahead``) with the approach set by ``sda5f.approach_*_deg``; the box is never
moved by anything but contact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

import numpy as np
import pybullet as p

from .. import _core
from .bullet_plant import HANDS, INWARD_NORMAL_BODY, START_GAP_M, BulletPlant
from .config import PlantConfigError, _show
from .hands import command_array, parse_hand_commands
from .rotation import quat_from_matrix, quat_to_matrix

__all__ = ["ARM_JOINTS", "ARM_NAMES", "RobotModel", "Sda5fPlant", "default_urdf_path",
           "grasp_rotation_body"]

ARM_JOINTS = 7
ARM_NAMES = ("arm_left", "arm_right")
_TORSO_JOINT = "torso_joint_b1"
_ARM_BASE_LINK = "torso_link_b1"


def default_urdf_path() -> Path:
    """urdf/sda5f.urdf: installed inside the package, or the source tree's copy."""
    installed = Path(str(resources.files("pivotcpp"))) / "urdf" / "sda5f.urdf"
    if installed.is_file():
        return installed
    return Path(__file__).resolve().parents[3] / "urdf" / "sda5f.urdf"


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def grasp_rotation_body(hand: int, yaw_deg: float, pitch_deg: float, roll_deg: float):
    """Orientation of the ball link in the box frame at the grasp (hand 1 on −y, 2 on +y).

    With all angles 0 the flange's z (the approach) is the face's inward normal and its x points
    down. ``yaw`` turns the approach about the box's z towards +x (the robot's side), ``pitch``
    tilts it to come from above, ``roll`` turns the flange about its own z; hand 2 mirrors
    hand 1.
    """
    n = INWARD_NORMAL_BODY[hand]
    x = np.array([0.0, 0.0, -1.0])
    R0 = np.column_stack([x, np.cross(n, x), n])
    s = 1.0 if hand == 1 else -1.0
    return (_rot(2, s * math.radians(yaw_deg)) @ _rot(0, -s * math.radians(pitch_deg)) @ R0
            @ _rot(2, math.radians(roll_deg)))


class RobotModel:
    """What every SDA5F plant knows of the robot, whatever its engine: the URDF (checked before
    an engine meets it: a bad one leaves nothing behind), its kinematics, where the robot stands,
    the grasp, the controller's ``ArmSettings`` and the command's joint velocities. ``plant``
    gives ``config``, ``hand_contact_body(hand)`` and ``_require_built()``; the engine's part
    sets ``arm_of_hand`` when it builds the robot."""

    def __init__(self, plant, urdf_path=None):
        self.plant = plant
        cfg = plant.config
        self.urdf_path = Path(urdf_path) if urdf_path is not None else (
            Path(cfg.sda5f_urdf) if cfg.sda5f_urdf else default_urdf_path())
        if not self.urdf_path.is_file():
            raise PlantConfigError(f"sda5f.urdf: no such file {str(self.urdf_path)!r}")
        self._kin: dict[str, object] = {}
        self._check_urdf()
        self.arm_of_hand: dict[int, str] = {}

    def _check_urdf(self):
        """The URDF must parse and hold the chains and links the plant drives (base_link ->
        torso_link_b1 -> arm_*_ball, the wrist sensors): PlantConfigError naming sda5f.urdf and
        the kinematics' reason (a joint without limits, an unknown link, ...) otherwise, before
        PyBullet meets it (its own error is only 'Cannot load URDF file')."""
        try:
            for name in ("torso", *ARM_NAMES):
                self.kinematics(name)
        except ValueError as exc:
            raise PlantConfigError(f"sda5f.urdf {str(self.urdf_path)!r}: {exc}") from None

    # ------------------------------------------------------------------ placement
    def base_pose(self):
        """(position, 3×3 rotation) of the robot's base_link in the world."""
        cfg = self.plant.config
        return np.asarray(cfg.sda5f_base_position, float), _rot(2, math.radians(
            cfg.sda5f_base_yaw_deg))

    def arm_base_pose(self):
        """(position, rotation) of torso_link_b1 (the arms' chain base) at torso angle 0."""
        pos, R = self.base_pose()
        torso = self.kinematics("torso")
        t, q = torso.fk(np.zeros(1))
        return pos + R @ np.asarray(t), R @ quat_to_matrix(q)

    def kinematics(self, name: str):
        if name not in self._kin:
            path = str(self.urdf_path)
            if name == "torso":
                self._kin[name] = _core.kinematics.ArmKinematics(path, "base_link",
                                                                 _ARM_BASE_LINK, 1)
            else:
                self._kin[name] = _core.kinematics.ArmKinematics(path, _ARM_BASE_LINK,
                                                                 f"{name}_ball", ARM_JOINTS)
        return self._kin[name]

    def grasp_pose(self, hand: int, box_position, box_quaternion):
        """World (position, rotation) of the ball centre touching its face at the grasp."""
        cfg = self.plant.config
        R = quat_to_matrix(box_quaternion)
        n = R @ INWARD_NORMAL_BODY[hand]
        centre = (np.asarray(box_position, float) + R @ self.plant.hand_contact_body(hand)
                  - (cfg.hands_ball_radius + START_GAP_M) * n)
        G = grasp_rotation_body(hand, cfg.sda5f_approach_yaw_deg, cfg.sda5f_approach_pitch_deg,
                                cfg.sda5f_approach_roll_deg)
        return centre, R @ G

    def arm_settings(self):
        """``runtime.ArmSettings`` for the controller's arm layer: this URDF, the chains from
        torso_link_b1 to the balls of the arms serving hands 1 and 2, and the chain base's pose
        in the world. Gains stay at their defaults (pivotcpp.settings sets them from
        ``arms.*``)."""
        self.plant._require_built()
        s = _core.runtime.ArmSettings()
        s.enabled = True
        s.urdf_path = str(self.urdf_path)
        s.base_link = _ARM_BASE_LINK
        s.tip_link = (f"{self.arm_of_hand[1]}_ball", f"{self.arm_of_hand[2]}_ball")
        s.min_joints = ARM_JOINTS
        pos, R = self.arm_base_pose()
        s.base_position_world = pos
        s.base_quaternion_world = quat_from_matrix(R)
        return s

    def check_placement(self, pedestal_half_m: float) -> None:
        """The pedestal (base_link's collision box, half its larger horizontal side as the
        engine built it) must stand clear of the table top."""
        cfg = self.plant.config
        pos, _ = self.base_pose()
        half = np.asarray(cfg.table_size) / 2
        gap = np.abs(pos[:2] - np.asarray(cfg.table_center)) - half - pedestal_half_m
        if pos[2] < cfg.table_height and np.all(gap < 0):
            raise PlantConfigError(
                f"sda5f.base_position {_show(pos)} puts the robot's pedestal inside the table "
                f"(table.center {_show(cfg.table_center)}, table.size {_show(cfg.table_size)}); "
                f"lay configs/sda5f.toml over the scenario (the CLI's --plant sda5f does) or "
                f"move the table or the robot")

    def assign_arms(self, shoulders: Mapping, box_position, box_quaternion) -> None:
        """Which arm serves which face: the one whose shoulder (``shoulders``: arm name → world
        position of its link_1_s) is on that side of the box."""
        R = quat_to_matrix(box_quaternion)
        side = {arm: float((R.T @ (np.asarray(shoulders[arm], float)
                                   - np.asarray(box_position, float)))[1]) for arm in ARM_NAMES}
        order = sorted(ARM_NAMES, key=side.get)
        self.arm_of_hand = {1: order[0], 2: order[1]}

    def start_joints(self, hand: int, box_position, box_quaternion) -> np.ndarray:
        """The joint angles (shoulder first) of the arm serving ``hand`` that put its ball at the
        grasp of the box as it stands (inverse kinematics from the URDF's posture)."""
        arm = self.arm_of_hand[hand]
        kin = self.kinematics(arm)
        arm_pos, arm_R = self.arm_base_pose()
        target, R_target = self.grasp_pose(hand, box_position, box_quaternion)
        q, result = kin.ik_result(arm_R.T @ (target - arm_pos),
                                  quat_from_matrix(arm_R.T @ R_target), kin.posture)
        if not result.ok:
            raise PlantConfigError(
                f"sda5f: the {arm} cannot reach the box's grasp at the start (IK error "
                f"{1000 * result.position_error_m:.1f} mm); move the robot "
                f"(sda5f.base_position) or the box (box.initial_position)")
        return np.asarray(q, float)

    def parse(self, command: Mapping) -> dict:
        parsed = parse_hand_commands(command)
        for i in HANDS:
            parsed[i]["joint_velocity"] = command_array(
                command, f"arm{i}_joint_velocity", ARM_JOINTS,
                ": joint velocities, rad/s; the sda5f plant needs the arm controller's output")
        return parsed


class RobotArms(RobotModel):
    """The sda5f plant's drive: the SDA5F of the URDF in PyBullet, its balls on the tool
    flanges, joints velocity-controlled, wrist force sensors."""

    def __init__(self, plant: BulletPlant, urdf_path=None):
        super().__init__(plant, urdf_path)
        self.robot_id = -1
        self.ball_ids: dict[int, int] = {}
        self._joints: dict[int, list[int]] = {}
        self._ft_joint: dict[int, int] = {}
        self._ball_link: dict[int, int] = {}
        self._below_sensor_kg: dict[int, float] = {}
        self._force_sum = {i: np.zeros(3) for i in HANDS}
        self._forces = {i: np.zeros(3) for i in HANDS}
        self._contacts = {i: False for i in HANDS}

    # ------------------------------------------------------------------ world
    def _check_placement(self):
        shapes = p.getCollisionShapeData(self.robot_id, -1, physicsClientId=self.plant.client)
        self.check_placement(max(float(np.max(np.asarray(shape[3][:2]))) / 2
                                 for shape in shapes))

    def build(self):
        c, cfg = self.plant.client, self.plant.config
        base_pos, base_R = self.base_pose()
        self.robot_id = p.loadURDF(str(self.urdf_path), basePosition=list(base_pos),
                                   baseOrientation=list(quat_from_matrix(base_R)),
                                   useFixedBase=True,
                                   flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        self._check_placement()
        names = {}
        for j in range(p.getNumJoints(self.robot_id, physicsClientId=c)):
            info = p.getJointInfo(self.robot_id, j, physicsClientId=c)
            names[info[1].decode()] = j
            names[info[12].decode()] = j  # child link name -> its index (link j)
            # No joint friction/damping: the motors do the work.
            p.changeDynamics(self.robot_id, j, linearDamping=0.0, angularDamping=0.0,
                             physicsClientId=c)
        required = [_TORSO_JOINT] + [f"{arm}_{part}" for arm in ARM_NAMES
                                     for part in ("link_1_s", "joint_ft_sensor", "link_ft_sensor",
                                                  "ball")]
        missing = [name for name in required if name not in names]
        if missing:
            raise PlantConfigError(f"sda5f.urdf {str(self.urdf_path)!r}: has no joint or link "
                                   f"{', '.join(repr(n) for n in missing)} (the sda5f plant "
                                   f"drives the SDA5F of urdf/sda5f.urdf)")
        self._torso = names[_TORSO_JOINT]

        box_pos, box_quat = self.plant.world.box_state()[:2]
        self.assign_arms({arm: p.getLinkState(self.robot_id, names[f"{arm}_link_1_s"],
                                              physicsClientId=c)[4] for arm in ARM_NAMES},
                         box_pos, box_quat)
        self.ball_ids = {}
        for i in HANDS:
            arm = self.arm_of_hand[i]
            kin = self.kinematics(arm)
            self._joints[i] = [names[n] for n in kin.joint_names]
            self._ft_joint[i] = names[f"{arm}_joint_ft_sensor"]
            self._ball_link[i] = names[f"{arm}_ball"]
            self._below_sensor_kg[i] = sum(
                p.getDynamicsInfo(self.robot_id, names[link], physicsClientId=c)[0]
                for link in (f"{arm}_link_ft_sensor", f"{arm}_ball"))
            q = self.start_joints(i, box_pos, box_quat)
            for j, qj in zip(self._joints[i], q):
                p.resetJointState(self.robot_id, j, float(qj), 0.0, physicsClientId=c)
            p.enableJointForceTorqueSensor(self.robot_id, self._ft_joint[i], True,
                                           physicsClientId=c)
            p.changeDynamics(self.robot_id, self._ball_link[i],
                             lateralFriction=cfg.friction_hand, spinningFriction=0.0,
                             rollingFriction=0.0, restitution=0.0,
                             contactStiffness=cfg.sda5f_contact_stiffness,
                             contactDamping=cfg.sda5f_contact_damping, physicsClientId=c)
            self.ball_ids[i] = self.robot_id
        self._effort = {j: cfg.sda5f_effort_scale * p.getJointInfo(
            self.robot_id, j, physicsClientId=c)[10] for i in HANDS for j in self._joints[i]}
        self._effort[self._torso] = cfg.sda5f_effort_scale * p.getJointInfo(
            self.robot_id, self._torso, physicsClientId=c)[10]
        self._joint_velocity = {i: np.zeros(ARM_JOINTS) for i in HANDS}
        self._apply_joint_velocities()

    # ------------------------------------------------------------------ commands
    def settle_command(self) -> dict:
        command = self.plant.command_following_box(*self.plant.world.box_state())
        for i in HANDS:
            command[f"arm{i}_joint_velocity"] = np.zeros(ARM_JOINTS)
        return command

    def settle_step(self, parsed: dict) -> None:
        pass  # reset()'s settling: joints held still (the velocities set in build())

    def begin_period(self, parsed: dict) -> None:
        """The joint velocities for the whole control period (the FS100 takes one per tick)."""
        for i in HANDS:
            self._joint_velocity[i] = parsed[i]["joint_velocity"]
        self._apply_joint_velocities()
        self._force_sum = {i: np.zeros(3) for i in HANDS}

    def before_physics_step(self, parsed: dict, tau: float) -> None:
        pass  # the motors hold the velocities set in begin_period()

    def after_physics_step(self) -> None:
        for i in HANDS:
            self._force_sum[i] += self._wrist_force(i)
            self._contacts[i] = self.in_contact(i)

    def end_period(self, substeps: int) -> None:
        self._forces = {i: self._force_sum[i] / substeps for i in HANDS}

    def reset_readings(self) -> None:
        self._forces = {i: np.zeros(3) for i in HANDS}
        self._contacts = {i: self.in_contact(i) for i in HANDS}

    def _apply_joint_velocities(self) -> None:
        c = self.plant.client
        joints = [self._torso] + [j for i in HANDS for j in self._joints[i]]
        velocities = [0.0] + [float(v) for i in HANDS for v in self._joint_velocity[i]]
        p.setJointMotorControlArray(self.robot_id, joints, p.VELOCITY_CONTROL,
                                    targetVelocities=velocities,
                                    forces=[self._effort[j] for j in joints],
                                    physicsClientId=c)

    # ------------------------------------------------------------------ sensing
    def _wrist_force(self, hand: int) -> np.ndarray:
        """Force of the ball ON the box (world, N) from the wrist sensor, weight removed."""
        c = self.plant.client
        reaction = p.getJointState(self.robot_id, self._ft_joint[hand], physicsClientId=c)[2]
        link = p.getLinkState(self.robot_id, self._ft_joint[hand], physicsClientId=c)
        R = quat_to_matrix(link[5])  # the joint frame = the sensor link's URDF frame
        on_child = R @ np.asarray(reaction[:3])  # the parent's force on the sensor body
        weight = np.array([0.0, 0.0, -self.plant.config.sim_gravity * self._below_sensor_kg[hand]])
        return on_child + weight

    def contact_force(self, hand: int) -> np.ndarray:
        """Ground truth: the ball's force on the box from the contact points (for tests)."""
        return self.plant.world.force_on_box(self.robot_id, self._ball_link[hand])[0]

    def in_contact(self, hand: int) -> bool:
        return self.plant.world.force_on_box(self.robot_id, self._ball_link[hand])[1]

    def joint_state(self, hand: int):
        """(positions, velocities) of the arm serving ``hand``, shoulder first."""
        states = p.getJointStates(self.robot_id, self._joints[hand],
                                  physicsClientId=self.plant.client)
        return (np.array([s[0] for s in states]), np.array([s[1] for s in states]))

    def sensors(self) -> dict:
        c = self.plant.client
        out = {}
        for i in HANDS:
            state = p.getLinkState(self.robot_id, self._ball_link[i], computeLinkVelocity=1,
                                   physicsClientId=c)
            out[f"hand{i}_position"], out[f"hand{i}_velocity"] = (np.array(state[4]),
                                                                  np.array(state[6]))
            out[f"hand{i}_quaternion"] = np.array(state[5])
            out[f"hand{i}_force"] = self._forces[i].copy()
            out[f"hand{i}_in_contact"] = bool(self._contacts[i])
        for i in HANDS:
            q, qd = self.joint_state(i)
            out[f"arm{i}_joint_position"] = q
            out[f"arm{i}_joint_velocity"] = qd
        return out


class Sda5fPlant(BulletPlant):
    """The box walked by the SDA5F's two arms. ``with Sda5fPlant(cfg) as plant: ...``"""

    name = "sda5f"

    def __init__(self, config: Mapping | None = None, *, gui: bool | None = None,
                 cache_dir=None, urdf_path=None):
        super().__init__(config, RobotArms, gui=gui, cache_dir=cache_dir, urdf_path=urdf_path)

    # The robot's own parts, for tests and tools.
    @property
    def urdf_path(self) -> Path:
        return self.drive.urdf_path

    @property
    def robot_id(self) -> int:
        return self.drive.robot_id

    @property
    def arm_of_hand(self) -> dict:
        return self.drive.arm_of_hand

    def base_pose(self):
        return self.drive.base_pose()

    def arm_base_pose(self):
        return self.drive.arm_base_pose()

    def grasp_pose(self, hand: int, box_position, box_quaternion):
        return self.drive.grasp_pose(hand, box_position, box_quaternion)

    def joint_state(self, hand: int):
        return self.drive.joint_state(hand)

    def contact_force(self, hand: int) -> np.ndarray:
        return self.drive.contact_force(hand)

    def kinematics(self, name: str):
        return self.drive.kinematics(name)
