"""The ``mujoco-sda5f`` plant: the SDA5F of urdf/sda5f.urdf walking the box in MuJoCo
(docs/plant.md, "The `mujoco-sda5f` plant").

The world of the ``mujoco`` plant (pivotcpp.sim.mujoco_world: table, box, bottle, pushes,
cameras) with the robot in place of the free balls, the same robot the ``sda5f`` plant loads in
PyBullet and through the same code for everything that is not the engine's
(pivotcpp.sim.sda5f.RobotModel: the URDF's kinematics, where the robot stands, the grasp, the
IK that places the arms at the start, the controller's ``ArmSettings``):

- **The URDF compiled by MuJoCo** (``MjSpec.from_file``) with its fixed joints kept
  (``fusestatic`` off), so the wrist sensor's link is a body of its own; the robot does not
  collide with itself (as PyBullet loads it) and collides with the box, table and bottle.
- **Joints velocity-controlled**, as on the FS100: one velocity actuator per joint (torso held
  at 0) with ``mujoco.joint_velocity_gain``, integrated implicitly, its command clamped to the
  URDF's velocity limit and its torque to the URDF's effort × ``sda5f.effort_scale``. Each
  joint carries a reflected motor inertia (``mujoco.armature_per_effort`` × its effort; the
  URDF gives none): without it the wrist's links are so light next to the servo's gain that
  the ball's contact with the box rings and the hands let go (tools/engine_probe.py servo).
- **The rubber ball**: MuJoCo's contacts are stiff (mujoco.*), and the force loop around a
  velocity-controlled arm needs a finite stiffness (docs/traps.md, "Admittance on stiff
  contact"); the ball rides on a sprung slide along the face's normal
  (``sda5f.contact_stiffness`` and ``sda5f.contact_damping``: the compliance PyBullet gives the
  ball's contact). The hand's position is the ball's rest position on the flange.
- **Wrist force sensors** at the ``*_link_ft_sensor`` links: the force the tool flange applies
  to the sensor's side (MuJoCo's interaction force of that body with its parent), turned into
  the force the ball applies ON the box by removing the weight below the sensor, as the PyBullet
  robot's are; the mean over the period's physics steps. The interaction force is computed from
  the accelerations the implicit step produced.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from .bullet_plant import HANDS, INWARD_NORMAL_BODY
from .config import PlantConfigError
from .mujoco_hands import MujocoHandsPlant
from .mujoco_world import build_spec, contact_parameters, wxyz, xyzw
from .rotation import quat_from_matrix
from .sda5f import ARM_JOINTS, ARM_NAMES, RobotModel, grasp_rotation_body

__all__ = ["MujocoSda5fPlant", "robot_spec"]

_TORSO_JOINT = "torso_joint_b1"
_PREFIX = "sda5f/"  # the robot's names in the world model (the URDF's, prefixed)
_ROBOT_GEOM_TYPE = 2  # contype: the robot's geoms touch the world's (conaffinity 1), not each other
_MOTION = 6  # mj_objectVelocity's (angular, linear) vector


def robot_spec(robot: RobotModel) -> mujoco.MjSpec:
    """The URDF compiled by MuJoCo with its fixed joints kept as bodies; PlantConfigError naming
    the file if MuJoCo cannot read it or it lacks what the plant drives."""
    try:
        spec = mujoco.MjSpec.from_file(str(robot.urdf_path))
    except ValueError as exc:
        raise PlantConfigError(f"sda5f.urdf {str(robot.urdf_path)!r}: MuJoCo cannot read it "
                               f"({exc})") from None
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = True
    names = {b.name for b in spec.bodies} | {j.name for j in spec.joints}
    required = [_TORSO_JOINT] + [f"{arm}_{part}" for arm in ARM_NAMES
                                 for part in ("link_1_s", "link_ft_sensor", "ball")]
    missing = [n for n in required if n not in names]
    if missing:
        raise PlantConfigError(f"sda5f.urdf {str(robot.urdf_path)!r}: has no joint or link "
                               f"{', '.join(repr(n) for n in missing)} (the mujoco-sda5f plant "
                               f"drives the SDA5F of urdf/sda5f.urdf)")
    return spec


class MujocoSda5fPlant(MujocoHandsPlant):
    """The box walked by the SDA5F's two arms in MuJoCo.
    ``with MujocoSda5fPlant(cfg) as plant: ...`` (pivotcpp.sim.plant.Plant)."""

    name = "mujoco-sda5f"

    def __init__(self, config: Mapping | None = None, *, gui: bool | None = None,
                 cache_dir=None, urdf_path=None):
        super().__init__(config, gui=gui, cache_dir=cache_dir)
        self.robot = RobotModel(self, urdf_path)  # checks the URDF before anything is built
        self._joint_velocity = {i: np.zeros(ARM_JOINTS) for i in HANDS}
        self._force_sum = {i: np.zeros(3) for i in HANDS}

    @property
    def urdf_path(self):
        return self.robot.urdf_path

    @property
    def arm_of_hand(self) -> dict:
        return self.robot.arm_of_hand

    def kinematics(self, name: str):
        return self.robot.kinematics(name)

    def base_pose(self):
        return self.robot.base_pose()

    def arm_base_pose(self):
        return self.robot.arm_base_pose()

    def grasp_pose(self, hand: int, box_position, box_quaternion):
        return self.robot.grasp_pose(hand, box_position, box_quaternion)

    # ------------------------------------------------------------------ building
    def _world(self, slides: bool) -> mujoco.MjSpec:
        """The world with the robot on its base; ``slides``: the balls on their sprung slides
        (their axes need to know which arm serves which face, so the first build has none)."""
        cfg = self.config
        spec = build_spec(cfg, self._views, self._cache_dir, hands=False)
        spec.modelname = "pivotcpp_sda5f"
        robot = robot_spec(self.robot)
        solref, solimp = contact_parameters(cfg)
        for geom in robot.geoms:
            geom.contype, geom.conaffinity = _ROBOT_GEOM_TYPE, 1
            geom.friction = [cfg.friction_hand, 0.0, 0.0]
            geom.condim, geom.solref, geom.solimp = 3, solref, solimp
            geom.rgba = [0.3, 0.4, 0.75, 1.0]
        kv = cfg.mujoco_joint_velocity_gain
        self._urdf_effort = {}
        for joint in robot.joints:
            self._urdf_effort[joint.name] = float(joint.actfrcrange[1])
            joint.damping, joint.frictionloss = [0.0, 0.0, 0.0], 0.0
            joint.armature = (cfg.mujoco_armature_per_effort * cfg.sda5f_effort_scale
                              * self._urdf_effort[joint.name])
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # the actuator's clamp
            actuator = robot.add_actuator(name=joint.name, target=joint.name,
                                          trntype=mujoco.mjtTrn.mjTRN_JOINT)
            actuator.set_to_velocity(kv=kv)
            effort = cfg.sda5f_effort_scale * self._urdf_effort[joint.name]
            actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            actuator.forcerange = [-effort, effort]
        for arm in ARM_NAMES:
            ft = robot.body(f"{arm}_link_ft_sensor")
            ball = robot.body(f"{arm}_ball")
            ft.add_site(name=f"{arm}_ball_rest", pos=list(ball.pos), quat=list(ball.quat))
        if slides:
            for hand, arm in self.robot.arm_of_hand.items():
                G = grasp_rotation_body(hand, cfg.sda5f_approach_yaw_deg,
                                        cfg.sda5f_approach_pitch_deg,
                                        cfg.sda5f_approach_roll_deg)
                robot.body(f"{arm}_ball").add_joint(
                    name=f"{arm}_rubber", type=mujoco.mjtJoint.mjJNT_SLIDE,
                    axis=list(G.T @ INWARD_NORMAL_BODY[hand]),
                    stiffness=[cfg.sda5f_contact_stiffness, 0.0, 0.0],
                    damping=[cfg.sda5f_contact_damping, 0.0, 0.0])
        pos, R = self.robot.base_pose()
        frame = spec.worldbody.add_frame(pos=list(pos), quat=list(wxyz(quat_from_matrix(R))))
        spec.attach(robot, frame=frame, prefix=_PREFIX)
        return spec

    def _restart(self) -> None:
        if not self._open:
            raise RuntimeError("the plant is closed")
        model = self._world(slides=False).compile()
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        pedestal = model.body(_PREFIX + "base_link").geomadr[0]
        self.robot.check_placement(float(np.max(model.geom_size[pedestal][:2])))
        box_pos, box_quat = self._box_start(model, data)
        self.robot.assign_arms({arm: data.body(f"{_PREFIX}{arm}_link_1_s").xpos.copy()
                                for arm in ARM_NAMES}, box_pos, box_quat)
        self.spec = self._world(slides=True)
        model = self.spec.compile()
        self._compiled(model, mujoco.MjData(model))
        for i in HANDS:
            q = self.robot.start_joints(i, box_pos, box_quat)
            self.data.qpos[self._arm_qadr[i]] = q
        mujoco.mj_forward(self.model, self.data)
        self._restart_records()

    @staticmethod
    def _box_start(model, data):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "box")
        a = int(model.jnt_qposadr[model.body_jntadr[body]])
        return data.qpos[a:a + 3].copy(), xyzw(data.qpos[a + 3:a + 7])

    def _find_hands(self, model) -> None:
        arms = self.robot.arm_of_hand

        def ids(kind, name):
            return mujoco.mj_name2id(model, kind, _PREFIX + name)

        body, site = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_SITE
        self.ball_bodies = {i: ids(body, f"{arms[i]}_ball") for i in HANDS}
        self.ball_geoms = {i: int(model.body_geomadr[b]) for i, b in self.ball_bodies.items()}
        self._rest_site = {i: ids(site, f"{arms[i]}_ball_rest") for i in HANDS}
        ft_body = {i: ids(body, f"{arms[i]}_link_ft_sensor") for i in HANDS}
        self._below_sensor_kg = {i: float(model.body_subtreemass[b]) for i, b in ft_body.items()}
        joints = {i: [ids(mujoco.mjtObj.mjOBJ_JOINT, n)
                      for n in self.robot.kinematics(arms[i]).joint_names] for i in HANDS}
        self._arm_qadr = {i: np.array([model.jnt_qposadr[j] for j in js])
                          for i, js in joints.items()}
        self._arm_vadr = {i: np.array([model.jnt_dofadr[j] for j in js])
                          for i, js in joints.items()}
        names = [model.actuator(a).name.removeprefix(_PREFIX) for a in range(model.nu)]
        actuator = {n: a for a, n in enumerate(names)}
        self._arm_ctrl = {i: np.array([actuator[n] for n in self.robot.kinematics(
            arms[i]).joint_names]) for i in HANDS}
        limits = dict(zip(self.robot.kinematics("torso").joint_names,
                          self.robot.kinematics("torso").velocity_limits))
        for arm in ARM_NAMES:
            kin = self.robot.kinematics(arm)
            limits.update(zip(kin.joint_names, kin.velocity_limits))
        self._servo_vmax = np.array([float(limits[n]) for n in names])
        self.servo_effort = np.array([self.config.sda5f_effort_scale * self._urdf_effort[n]
                                      for n in names])  # N m, the actuators' order
        self._servo_target = np.zeros(model.nu)
        self._qvel_before = np.zeros(model.nv)
        self._ft_body = ft_body

    # ------------------------------------------------------------------ stepping
    def reset(self) -> dict:
        """Build a fresh world with the arms at the grasp (inverse kinematics), let contacts
        form holding the joints still, return the first sensors at t = 0."""
        self._restart()
        self._joint_velocity = {i: np.zeros(ARM_JOINTS) for i in HANDS}
        self._servo_target[:] = 0.0
        for _ in range(max(1, self.config.sim_settle_steps)):
            self._physics_step()
        self._forces = {i: np.zeros(3) for i in HANDS}
        self._contacts = {i: self.in_contact(i) for i in HANDS}
        return self._sensors()

    def step(self, command: Mapping) -> dict:
        """Apply the command's joint velocities for one control period (the FS100 takes one per
        tick); return the sensors at its end."""
        self._require_built()
        parsed = self.robot.parse(command)
        for i in HANDS:
            self._joint_velocity[i] = parsed[i]["joint_velocity"]
            a = self._arm_ctrl[i]
            self._servo_target[a] = np.clip(self._joint_velocity[i], -self._servo_vmax[a],
                                            self._servo_vmax[a])
        force_sum = {i: np.zeros(3) for i in HANDS}
        dt, n_sub = self.config.sim_dt, self.config.substeps
        for k in range(n_sub):
            for d in self.disturbances:
                record = d.start_if_due(self, self._t + k * dt)
                if record is not None:
                    self.disturbances_applied.append(record)
            self._physics_step()
            for i in HANDS:
                force_sum[i] += self._wrist_force(i)
                self._contacts[i] = self._force_on_box(self.ball_geoms[i])[1]
        self._forces = {i: force_sum[i] / n_sub for i in HANDS}
        self._t += n_sub * dt
        return self._sensors()

    def _engine_step(self) -> None:
        """One physics step, each joint's servo at its target velocity, then the bodies'
        interaction forces for the accelerations the step produced: mj_step's own come from its
        explicit forward pass, before the implicit damping of the servos, and read a stiff
        servo's torque as large forces on the wrist."""
        m, d = self.model, self.data
        self._qvel_before[:] = d.qvel
        d.ctrl[:] = self._servo_target
        mujoco.mj_step(m, d)
        d.qacc[:] = (d.qvel - self._qvel_before) / m.opt.timestep
        mujoco.mj_rnePostConstraint(m, d)

    # ------------------------------------------------------------------ sensing
    def _wrist_force(self, hand: int) -> np.ndarray:
        """Force of the ball ON the box (world, N) from the wrist sensor, weight removed."""
        on_sensor = self.data.cfrc_int[self._ft_body[hand], 3:]  # the flange's, world
        return on_sensor + np.array([0.0, 0.0, -self.config.sim_gravity
                                     * self._below_sensor_kg[hand]])

    def contact_force(self, hand: int) -> np.ndarray:
        """Ground truth: the ball's force on the box from the contacts (for tests)."""
        return self._force_on_box(self.ball_geoms[hand])[0]

    def joint_state(self, hand: int):
        """(positions, velocities) of the arm serving ``hand``, shoulder first."""
        return (self.data.qpos[self._arm_qadr[hand]].copy(),
                self.data.qvel[self._arm_vadr[hand]].copy())

    def _sensors(self) -> dict:
        pos, quat, lin, ang = self.box_state()
        out = {"t": self._t, "box_position": pos, "box_quaternion": quat,
               "box_linear_velocity": lin, "box_angular_velocity": ang}
        motion = np.zeros(_MOTION)
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)  # the sites where the state is now (after mj_step)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        for i in HANDS:
            site = self._rest_site[i]
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, site,
                                     motion, 0)
            out[f"hand{i}_position"] = self.data.site_xpos[site].copy()
            out[f"hand{i}_velocity"] = motion[3:].copy()
            out[f"hand{i}_quaternion"] = xyzw(self.data.xquat[self.ball_bodies[i]])
            out[f"hand{i}_force"] = self._forces[i].copy()
            out[f"hand{i}_in_contact"] = bool(self._contacts[i])
        for i in HANDS:
            q, qd = self.joint_state(i)
            out[f"arm{i}_joint_position"] = q
            out[f"arm{i}_joint_velocity"] = qd
        return out

    def arm_settings(self):
        return self.robot.arm_settings()
