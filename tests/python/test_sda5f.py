"""The robot plants (pivotcpp.sim.sda5f in PyBullet, pivotcpp.sim.mujoco_sda5f in MuJoCo) and
the controller's arm layer, in closed loop.

Wrist sensing against the contact ground truth, the errors a user meets first (placement,
reach, missing commands and joint vectors), IK in the walk's workspace, and exp1 / sim walked by
the robot meeting the walking issue's criteria, measured in the plant. Every test a robot plant
can answer runs on both engines.
"""

from __future__ import annotations

import numpy as np
import pytest

from pivotcpp import _core
from pivotcpp.config import load_config
from pivotcpp.experiments.driver import run_walk
from pivotcpp.settings import controller_settings
from pivotcpp.sim.hands import HANDS
from pivotcpp.sim.plant import make_plant
from pivotcpp.sim.rotation import quat_to_matrix
from pivotcpp.sim.sda5f import ARM_JOINTS, Sda5fPlant

graph, runtime = _core.graph, _core.runtime
ROBOTS = ("sda5f", "mujoco-sda5f")
robots = pytest.mark.parametrize("robot", ROBOTS)


def config(*overrides, scenario="exp1"):
    return load_config(None, list(overrides), overlays=(scenario, "sda5f"))


_EXP1: dict = {}


def exp1_records(robot: str) -> dict:
    """exp1's two walks on ``robot``, walked once per test session."""
    if robot not in _EXP1:
        _EXP1[robot] = {policy: run_walk(config(), robot, policy, policy)
                        for policy in ("ds", "qs")}
    return _EXP1[robot]


def hold_command(plant, sensors, joint_velocity=None):
    command = plant.command_following_box(sensors["box_position"], sensors["box_quaternion"])
    for i in HANDS:
        command[f"arm{i}_joint_velocity"] = (np.zeros(ARM_JOINTS) if joint_velocity is None
                                             else joint_velocity[i])
    return command


@robots
def test_reset_places_both_balls_on_their_faces(robot):
    with make_plant(robot, config()) as plant:
        s = plant.reset()
        R = quat_to_matrix(s["box_quaternion"])
        for i in HANDS:
            ball_in_box = R.T @ (s[f"hand{i}_position"] - s["box_position"])
            expected = plant.hand_contact_body(i) + plant.config.hands_ball_radius * (
                np.array([0.0, -1.0, 0.0]) if i == 1 else np.array([0.0, 1.0, 0.0]))
            assert np.linalg.norm(ball_in_box - expected) < 2e-3, (i, ball_in_box, expected)
            assert s[f"arm{i}_joint_position"].shape == (ARM_JOINTS,)
        assert plant.arm_of_hand == {1: "arm_left", 2: "arm_right"}  # facing -x: left is -y


@robots
def test_wrist_sensor_gives_the_contact_force_on_the_box(robot):
    """The gravity-compensated wrist reading equals the contact points' force (ground truth)
    while the arms press in and move (period mean vs. physics-step truth: at steady state)."""
    with make_plant(robot, config()) as plant:
        s = plant.reset()
        arm = {i: plant.kinematics(plant.arm_of_hand[i]) for i in HANDS}
        _, arm_R = plant.arm_base_pose()
        # Press each ball 2 mm/s into its face for 0.3 s, then hold.
        for k in range(60):
            velocity = {}
            for i in HANDS:
                n = quat_to_matrix(s["box_quaternion"]) @ (
                    np.array([0.0, 1.0, 0.0]) if i == 1 else np.array([0.0, -1.0, 0.0]))
                twist = np.concatenate([arm_R.T @ (0.002 * n if k < 30 else 0.0 * n),
                                        np.zeros(3)])
                velocity[i] = arm[i].velocity_ik(s[f"arm{i}_joint_position"], twist)
            s = plant.step(hold_command(plant, s, velocity))
        for i in HANDS:
            truth = plant.contact_force(i)
            assert np.linalg.norm(truth) > 5.0, f"hand {i} does not press: {truth}"
            assert np.linalg.norm(s[f"hand{i}_force"] - truth) < 0.5, (i, s[f"hand{i}_force"],
                                                                      truth)


@robots
def test_pedestal_inside_the_table_is_refused(robot):
    cfg = load_config(None, [], overlays=("exp1",))  # the hands plant's table, no sda5f overlay
    with pytest.raises(ValueError, match=r"sda5f\.base_position.*pedestal inside the table"):
        with make_plant(robot, cfg) as plant:
            plant.reset()


@robots
def test_unreachable_box_is_refused_with_a_hint(robot):
    cfg = config("box.initial_position=[-0.45, 0.0]")
    with pytest.raises(ValueError, match=r"cannot reach .*sda5f\.base_position"):
        with make_plant(robot, cfg) as plant:
            plant.reset()


@robots
def test_missing_urdf_is_named(tmp_path, robot):
    with pytest.raises(ValueError, match="no such file"):
        make_plant(robot, config(f"sda5f.urdf='{tmp_path / 'robot.urdf'}'"))


@robots
def test_command_without_joint_velocities_is_named(robot):
    with make_plant(robot, config()) as plant:
        s = plant.reset()
        command = hold_command(plant, s)
        del command["arm2_joint_velocity"]
        with pytest.raises(ValueError, match="arm2_joint_velocity"):
            plant.step(command)
        command["arm2_joint_velocity"] = np.zeros(6)
        with pytest.raises(ValueError, match=r"arm2_joint_velocity: expected shape \(7,\)"):
            plant.step(command)
        command["arm2_joint_velocity"] = [0, 0, np.nan, 0, 0, 0, 0]
        with pytest.raises(ValueError, match="non-finite"):
            plant.step(command)


@robots
def test_arm_controller_names_missing_or_wrong_joint_positions(robot):
    cfg = config("sensing.enabled=false")  # the plant's sensor dict as it is
    with make_plant(robot, cfg) as plant:
        s = plant.reset()
        ctrl = runtime.Controller(controller_settings(cfg, "qs", plant.arm_settings()))
        assert ctrl.has_arms
        ctrl.start(s, graph.WalkTarget(2, 0.0))
        command = ctrl.tick(s)
        assert command["arm1_joint_velocity"].shape == (ARM_JOINTS,)
        bad = dict(s)
        del bad["arm1_joint_position"]
        with pytest.raises(ValueError, match="arm1_joint_position"):
            ctrl.tick(bad)
        bad = dict(s, arm2_joint_position=np.zeros(5))
        with pytest.raises(ValueError, match="arm2_joint_position"):
            ctrl.tick(bad)
    # The hands-only controller has no joint outputs.
    assert "arm1_joint_velocity" not in runtime.Controller(
        controller_settings(cfg, "qs")).tick(s)


@robots
@pytest.mark.parametrize("policy, paper_s", [("ds", 2.2), ("qs", 5.6)])
def test_exp1_walked_by_the_robot(robot, policy, paper_s):
    """Issue 3's criteria on the robot: success measured in the plant, the paper's times within
    10 %, two steps of 0.085 m +- 5 mm, support slip and final error inside the tolerances."""
    cfg = config()
    r = exp1_records(robot)[policy]
    assert r.success, r.failure
    assert [s.mode for s in r.steps] == [policy.upper()] * 2
    assert abs(r.duration_s - paper_s) <= 0.1 * paper_s
    for step in r.steps:
        assert abs(step.advance_m - cfg["gait.step_length"]) <= cfg["success.step_length_tol_m"]
    assert r.max_support_slip_m < cfg["success.support_slip_tol_m"]
    assert r.final_position_error_m < cfg["success.position_tol_m"]


@robots
def test_sim_walked_by_the_robot_switches_qs_then_ds(robot):
    r = run_walk(config(scenario="sim"), robot, "sim", "graph")
    assert r.success, r.failure
    assert [s.mode for s in r.steps] == ["QS", "DS", "DS", "DS"]


def test_ik_solves_reachable_targets_in_the_walk_workspace():
    """Targets: FK of joint configurations sampled around those the arms took during the walk
    (reachable by construction); IK from the grasp posture at the start must solve >= 99 %."""
    cfg = config("sensing.enabled=false", scenario="sim")  # the plant's sensors as they are
    rng = np.random.default_rng(7)
    with Sda5fPlant(cfg) as plant:
        s = plant.reset()
        ctrl = runtime.Controller(controller_settings(cfg, "graph", plant.arm_settings()))
        ctrl.start(s, graph.WalkTarget(4, 0.0))
        seeds = {i: s[f"arm{i}_joint_position"].copy() for i in HANDS}
        visited = {i: [] for i in HANDS}
        for k in range(int(cfg["walk.timeout_s"] / cfg["sim.control_period_s"])):
            command = ctrl.tick(s)
            if k % 10 == 0:
                for i in HANDS:
                    visited[i].append(s[f"arm{i}_joint_position"].copy())
            if command["done"]:
                break
            s = plant.step(command)
        solved = total = 0
        for i in HANDS:
            arm = plant.kinematics(plant.arm_of_hand[i])
            lower, upper = arm.joint_limits
            for q in visited[i]:
                for _ in range(3):
                    sample = np.clip(q + rng.uniform(-0.1, 0.1, ARM_JOINTS), lower, upper)
                    position, quaternion = arm.fk(sample)
                    _, result = arm.ik_result(position, quaternion, seeds[i])
                    solved += bool(result.ok)
                    total += 1
    assert total >= 200
    assert solved / total >= 0.99, f"IK solved {solved}/{total}"


# ---------------------------------------------------------------------- the MuJoCo robot's servos
def _mujoco_robot(*overrides):
    plant = make_plant("mujoco-sda5f", config(*overrides))
    return plant, plant.reset()


def test_mujoco_robot_keeps_the_urdf_s_fixed_links_and_drives_every_joint():
    """fusestatic off: the wrist sensor's link is a body of its own (its frame is where the
    wrist force is read); one velocity actuator per revolute joint (torso + 2 x 7)."""
    plant, _ = _mujoco_robot()
    with plant:
        names = {plant.model.body(b).name for b in range(plant.model.nbody)}
        for arm in ("arm_left", "arm_right"):
            assert f"sda5f/{arm}_link_ft_sensor" in names and f"sda5f/{arm}_link_tool0" in names
        assert plant.model.nu == 1 + 2 * ARM_JOINTS


def test_mujoco_robot_joint_velocities_are_held_within_the_urdf_limits():
    """A command beyond a joint's URDF velocity limit is clamped to it (the wrist roll: 6.1
    rad/s); getting there takes the joint's effort (7.35 N m), never more: in the first period
    the roll gains effort x period / its inertia (armature included)."""
    plant, s = _mujoco_robot()
    with plant:
        m, d = plant.model, plant.data
        arm = plant.kinematics(plant.arm_of_hand[1])
        limit = arm.velocity_limits[-1]
        roll = plant._arm_ctrl[1][-1]  # its actuator
        dof = m.jnt_dofadr[m.actuator_trnid[roll, 0]]
        import mujoco  # after pivotcpp, which picks the headless renderer (MUJOCO_GL)

        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        inertia = M[dof, dof]  # the roll's own inertia, armature included
        velocity = {1: np.zeros(ARM_JOINTS), 2: np.zeros(ARM_JOINTS)}
        velocity[1][-1] = 100.0
        peak, reached = 0.0, []
        for _ in range(10):
            s = plant.step(hold_command(plant, s, velocity))
            peak = max(peak, abs(d.actuator_force[roll]))
            reached.append(s["arm1_joint_velocity"][-1])
        effort = plant.servo_effort[roll]
        assert effort == pytest.approx(7.35)
        assert reached[0] == pytest.approx(effort * 0.01 / inertia, rel=0.1), (reached, inertia)
        assert peak == pytest.approx(effort)
        # Up to the limit, never past it (the ball spinning on the face drags it a little).
        assert max(reached) <= limit + 1e-6 and min(reached[-3:]) > 0.95 * limit, reached


def test_mujoco_robot_servo_lags_its_holding_torque_over_its_gain():
    """Within its effort each servo is a velocity loop of gain mujoco.joint_velocity_gain: a
    joint holding a torque tau (the arm's weight) lags its command by tau / gain, so doubling
    the gain halves the lag of the joints told to stand still."""
    lags = []
    for gain in (1.0e3, 2.0e3):
        plant, s = _mujoco_robot(f"mujoco.joint_velocity_gain={gain}")
        with plant:
            velocity = {1: np.zeros(ARM_JOINTS), 2: np.zeros(ARM_JOINTS)}
            s = plant.step(hold_command(plant, s, velocity))
            lags.append(np.abs(s["arm1_joint_velocity"][:3]))
            torque = np.abs(plant.data.actuator_force[plant._arm_ctrl[1][:3]])
            assert np.allclose(lags[-1], torque / gain, rtol=0.05), (lags[-1], torque / gain)
    assert np.all(lags[0] > 5e-3)  # the shoulder and elbow carry the arm
    # Half, give or take the torque's change with the slightly different sag (~10 %).
    assert np.all((lags[1] / lags[0] > 0.45) & (lags[1] / lags[0] < 0.6)), lags
