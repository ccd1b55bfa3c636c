"""pivotcpp.kinematics: FK of the SDA5F against PyBullet's link states (the same URDF read by
urdfdom/KDL and by PyBullet), IK round trips inside the limits, and the argument errors."""

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from pivotcpp import kinematics

URDF = Path(__file__).resolve().parents[2] / "urdf" / "sda5f.urdf"
ARMS = ("left", "right")
N_CONFIGS = 150
# Hands ahead of the torso, tool z pointing inwards (see tests/cpp/test_kinematics.cpp).
NOMINAL = np.array([1.33, -0.22, 0.25, -0.33, -0.06, -1.45, -1.57])


@pytest.fixture(scope="module")
def bullet():
    client = p.connect(p.DIRECT)
    robot = p.loadURDF(str(URDF), useFixedBase=True, physicsClientId=client)
    index = {}
    for j in range(p.getNumJoints(robot, physicsClientId=client)):
        info = p.getJointInfo(robot, j, physicsClientId=client)
        index[info[1].decode()] = j  # joint name -> index (= its child link's index)
        index[info[12].decode()] = j
    yield client, robot, index
    p.disconnect(client)


def quat_angle(a, b):
    """Angle (rad) of the rotation between two unit quaternions (x, y, z, w): 2 atan2(|v|, |w|)
    of d = a⁻¹ b (well conditioned near 0, unlike arccos of the dot product)."""
    ax, ay, az, aw = -a[0], -a[1], -a[2], a[3]  # conjugate
    bx, by, bz, bw = b
    d = np.array([aw * bx + ax * bw + ay * bz - az * by,
                  aw * by - ax * bz + ay * bw + az * bx,
                  aw * bz + ax * by - ay * bx + az * bw,
                  aw * bw - ax * bx - ay * by - az * bz])
    return 2.0 * np.arctan2(np.linalg.norm(d[:3]), abs(d[3]))


def set_joints(bullet, names, q):
    client, robot, index = bullet
    for name, value in zip(names, q):
        p.resetJointState(robot, index[name], float(value), physicsClientId=client)


def link_pose(bullet, link):
    client, robot, index = bullet
    s = p.getLinkState(robot, index[link], computeForwardKinematics=True,
                       physicsClientId=client)
    return np.array(s[4]), np.array(s[5])  # the URDF link frame, not the CoM frame


def test_urdf_loads_in_pybullet(bullet):
    client, robot, index = bullet
    assert p.getNumJoints(robot, physicsClientId=client) == 21  # 1 torso + 2 × (7 + 3 fixed)
    revolute = [j for j in range(21)
                if p.getJointInfo(robot, j, physicsClientId=client)[2] == p.JOINT_REVOLUTE]
    assert len(revolute) == 15
    for link in ("arm_left_ball", "arm_right_ball", "arm_left_link_ft_sensor"):
        assert link in index
    # Every link has a real inertial (PyBullet would default to 1 kg otherwise).
    masses = [p.getDynamicsInfo(robot, j, physicsClientId=client)[0] for j in range(21)]
    assert all(0.05 <= m <= 20.0 for m in masses)


@pytest.mark.parametrize("side", ARMS)
def test_fk_matches_pybullet(bullet, side):
    arm = kinematics.ArmKinematics(str(URDF), "base_link", f"arm_{side}_ball", 8)
    assert arm.num_joints == 8 and arm.joint_names[0] == "torso_joint_b1"
    lower, upper = arm.joint_limits
    rng = np.random.default_rng(7)
    worst_p, worst_r = 0.0, 0.0
    for _ in range(N_CONFIGS):
        q = rng.uniform(lower, upper)
        set_joints(bullet, arm.joint_names, q)
        pos_pb, quat_pb = link_pose(bullet, f"arm_{side}_ball")
        pos, quat = arm.fk(q)
        worst_p = max(worst_p, float(np.linalg.norm(pos - pos_pb)))
        worst_r = max(worst_r, quat_angle(quat, quat_pb))
    print(f"{side}: FK vs PyBullet over {N_CONFIGS} configurations: "
          f"max position error {worst_p:.2e} m, max orientation error {worst_r:.2e} rad")
    assert worst_p <= 1e-6
    assert worst_r <= 1e-6


@pytest.mark.parametrize("side", ARMS)
def test_torso_chain_fk_matches_pybullet_relative_pose(bullet, side):
    arm = kinematics.ArmKinematics(str(URDF), "torso_link_b1", f"arm_{side}_ball", 7)
    lower, upper = arm.joint_limits
    rng = np.random.default_rng(11)
    client = bullet[0]
    for _ in range(N_CONFIGS):
        q_torso = rng.uniform(-2.9, 2.9)
        q = rng.uniform(lower, upper)
        set_joints(bullet, ["torso_joint_b1", *arm.joint_names], [q_torso, *q])
        p_torso, r_torso = link_pose(bullet, "torso_link_b1")
        p_ball, r_ball = link_pose(bullet, f"arm_{side}_ball")
        inv_p, inv_r = p.invertTransform(p_torso, r_torso, physicsClientId=client)
        rel_p, rel_r = p.multiplyTransforms(inv_p, inv_r, p_ball, r_ball, physicsClientId=client)
        pos, quat = arm.fk(q)
        assert np.linalg.norm(pos - np.array(rel_p)) <= 1e-6
        assert quat_angle(quat, np.array(rel_r)) <= 1e-6


@pytest.mark.parametrize("side", ARMS)
def test_ik_round_trip_within_limits(side):
    arm = kinematics.ArmKinematics(str(URDF), "torso_link_b1", f"arm_{side}_ball", 7)
    arm.posture = NOMINAL
    lower, upper = arm.joint_limits
    rng = np.random.default_rng(3)
    trials, solved = 200, 0
    for _ in range(trials):
        q_true = np.clip(NOMINAL + rng.uniform(-0.5, 0.5, 7), lower, upper)
        pos, quat = arm.fk(q_true)
        q, ok, err = arm.ik(pos, quat, NOMINAL)
        assert np.all(q >= lower) and np.all(q <= upper)
        if ok:
            solved += 1
            pos2, quat2 = arm.fk(q)
            assert np.linalg.norm(pos2 - pos) <= 1e-5 and err <= 1e-5
            assert quat_angle(quat2, quat) <= 1e-4
    print(f"{side}: IK solve rate {100 * solved / trials:.1f} %")
    assert solved / trials >= 0.99


def test_ik_result_and_velocity_ik():
    arm = kinematics.ArmKinematics(str(URDF), "torso_link_b1", "arm_left_ball", 7)
    pos, quat = arm.fk(NOMINAL + 0.05)
    q, result = arm.ik_result(pos, quat, NOMINAL)
    assert result.ok and result.iterations >= 1
    assert result.orientation_error_rad <= arm.settings.orientation_tolerance_rad
    twist = np.array([0.05, 0.0, -0.02, 0.0, 0.1, 0.0])
    qdot = arm.velocity_ik(NOMINAL, twist)
    J = arm.jacobian(NOMINAL)
    assert J.shape == (6, 7)
    assert np.linalg.norm(J @ qdot - twist) <= 0.05 * np.linalg.norm(twist)
    assert np.all(arm.velocity_limits > 0)


def test_errors_are_value_errors(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        kinematics.ArmKinematics(str(tmp_path / "missing.urdf"), "a", "b")
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="x"><link name="a">')
    with pytest.raises(ValueError, match="could not parse.*broken.urdf"):
        kinematics.ArmKinematics(str(broken), "a", "a")
    inertial = ('<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" '
                'izz="1"/></inertial>')
    no_limits = tmp_path / "no_limits.urdf"
    no_limits.write_text(
        f'<robot name="r"><link name="a">{inertial}</link><link name="b">{inertial}</link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/></joint></robot>')
    with pytest.raises(ValueError, match="could not parse.*limit"):
        kinematics.ArmKinematics(str(no_limits), "a", "b")
    with pytest.raises(ValueError, match="unknown link 'hand'.*arm_left_ball"):
        kinematics.ArmKinematics(str(URDF), "torso_link_b1", "hand")
    with pytest.raises(ValueError, match="has 0 joints, expected at least 7"):
        kinematics.ArmKinematics(str(URDF), "arm_left_link_tool0", "arm_left_ball", 7)
    settings = kinematics.IkSettings()
    settings.max_step_rad = 0.0
    with pytest.raises(ValueError, match="max_step_rad"):
        kinematics.ArmKinematics(str(URDF), "torso_link_b1", "arm_left_ball", 7, settings)


def test_wrong_shapes_name_the_argument():
    arm = kinematics.ArmKinematics(str(URDF), "torso_link_b1", "arm_right_ball", 7)
    with pytest.raises(ValueError, match=r"q: expected shape \(7,\), got \(6,\)"):
        arm.fk(np.zeros(6))
    with pytest.raises(ValueError, match="target_position"):
        arm.ik(np.zeros(2), np.array([0, 0, 0, 1.0]), NOMINAL)
    with pytest.raises(ValueError, match="target_quaternion"):
        arm.ik(np.zeros(3), np.zeros(3), NOMINAL)
    with pytest.raises(ValueError, match="q_seed"):
        arm.ik(np.zeros(3), np.array([0, 0, 0, 1.0]), np.zeros(8))
    with pytest.raises(ValueError, match="twist"):
        arm.velocity_ik(NOMINAL, np.zeros(5))
    with pytest.raises(ValueError, match="posture"):
        arm.posture = np.zeros(3)
