#!/usr/bin/env python3
"""Writes urdf/sda5f.urdf, our URDF of the Yaskawa SDA5F (torso + two 7-joint SIA5 arms).

The kinematic facts (joint origins, axes, limits) are copied below from the reference table of
the public description. What is ours: one torso joint instead of the public mimic pair, effort
limits where the table has 0, primitive shapes (a cylinder from each link's origin to its child
joint), plausible masses and solid-cylinder inertias on every link, and on each arm a fixed wrist
joint (tool flange -> F/T sensor link) with a 0.03 m ball end effector behind it.

Usage: python tools/make_sda5f_urdf.py [out.urdf]   (default: urdf/sda5f.urdf)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

# (joint, type, parent, child, xyz, rpy, axis, lower, upper, velocity, effort): the reference
# table's rows, with the mimic torso joint torso_joint_b2 left out (one torso joint).
JOINTS = [
    ("torso_joint_b1", "revolute", "base_link", "torso_link_b1",
     "0.045 0 0.7296", "0 0 0", "0 0 1", -2.9570, 2.9570, 3.14, 100.0),
    ("arm_left_joint_1_s", "revolute", "torso_link_b1", "arm_left_link_1_s",
     "0.150 0.101 0.1704", "-1.5707963268 0.0 0", "0 0 1", -1.57, 4.71, 3.48, 0.0),
    ("arm_left_joint_2_l", "revolute", "arm_left_link_1_s", "arm_left_link_2_l",
     "0.0195 0.0 0.142", "-1.5707963268 0 -1.5707963268", "0 0 1", -1.90, 1.90, 3.48, 0.0),
    ("arm_left_joint_3_e", "revolute", "arm_left_link_2_l", "arm_left_link_3_e",
     "0.0 -0.165 -0.0195", "-1.5707963268 0 3.14", "0 0 1", -2.95, 2.95, 3.48, 0.0),
    ("arm_left_joint_4_u", "revolute", "arm_left_link_3_e", "arm_left_link_4_u",
     "-0.085 0.017 0.105", "-1.5707963268 0 0", "0 0 1", -1.57, 2.00, 3.48, 0.0),
    ("arm_left_joint_5_r", "revolute", "arm_left_link_4_u", "arm_left_link_5_r",
     "-0.134 -0.060 -0.017", "-1.5707963268 0 -1.5707963268", "0 0 1", -3.13, 3.13, 3.48, 14.7),
    ("arm_left_joint_6_b", "revolute", "arm_left_link_5_r", "arm_left_link_6_b",
     "0 0.015 -0.136", "0 1.5707963268 -1.5707963268", "0 0 1", -1.90, 1.90, 4.00, 14.7),
    ("arm_left_joint_7_t", "revolute", "arm_left_link_6_b", "arm_left_link_7_t",
     "0.148 0.0 0.015", "-1.5707963268 0 1.5707963268", "0 0 1", -3.13, 3.13, 6.10, 7.35),
    ("arm_left_joint_tool0", "fixed", "arm_left_link_7_t", "arm_left_link_tool0",
     "0 0 -0.05", "0 3.14 0", None, None, None, None, None),
    ("arm_right_joint_1_s", "revolute", "torso_link_b1", "arm_right_link_1_s",
     "0.150 -0.101 0.1704", "1.5707963268 3.14159265359 0", "0 0 -1", -1.57, 4.71, 3.48, 0.0),
    ("arm_right_joint_2_l", "revolute", "arm_right_link_1_s", "arm_right_link_2_l",
     "0.0195 0.0 0.142", "-1.5707963268 0 -1.5707963268", "0 0 1", -1.90, 1.90, 3.48, 0.0),
    ("arm_right_joint_3_e", "revolute", "arm_right_link_2_l", "arm_right_link_3_e",
     "0.0 -0.165 -0.0195", "-1.5707963268 0 3.14", "0 0 -1", -2.95, 2.95, 3.48, 0.0),
    ("arm_right_joint_4_u", "revolute", "arm_right_link_3_e", "arm_right_link_4_u",
     "-0.085 0.017 0.105", "-1.5707963268 0 0", "0 0 1", -1.57, 2.00, 3.48, 0.0),
    ("arm_right_joint_5_r", "revolute", "arm_right_link_4_u", "arm_right_link_5_r",
     "-0.134 -0.060 -0.017", "-1.5707963268 0 -1.5707963268", "0 0 -1", -3.13, 3.13, 3.48, 14.7),
    ("arm_right_joint_6_b", "revolute", "arm_right_link_5_r", "arm_right_link_6_b",
     "0 0.015 -0.136", "0 1.5707963268 -1.5707963268", "0 0 1", -1.90, 1.90, 4.00, 14.7),
    ("arm_right_joint_7_t", "revolute", "arm_right_link_6_b", "arm_right_link_7_t",
     "0.148 0.0 0.015", "-1.5707963268 0 1.5707963268", "0 0 -1", -3.13, 3.13, 6.10, 7.35),
    ("arm_right_joint_tool0", "fixed", "arm_right_link_7_t", "arm_right_link_tool0",
     "0 0 -0.05", "0 3.14 0", None, None, None, None, None),
]

# Ours. The table gives 0 effort for the four big joints of each arm: use a plausible value.
DEFAULT_EFFORT_NM = 100.0
BALL_RADIUS_M = 0.03
FT_SENSOR_LENGTH_M = 0.035  # the F/T sensor's thickness along the flange's z
BALL_STEM_M = 0.04  # from the sensor's far face to the ball's surface

# Masses (kg) and cylinder radii (m) of each arm link; an SIA5 arm weighs about 30 kg.
ARM_LINKS = {
    "link_1_s": (4.5, 0.065), "link_2_l": (4.0, 0.060), "link_3_e": (3.5, 0.055),
    "link_4_u": (3.0, 0.050), "link_5_r": (2.5, 0.045), "link_6_b": (1.5, 0.040),
    "link_7_t": (0.8, 0.040), "link_tool0": (0.1, 0.035),
}


def vec(s: str) -> np.ndarray:
    return np.array([float(x) for x in s.split()])


def fmt(v) -> str:
    return " ".join(f"{x:.10g}" for x in v)


def rpy_aligning_z_to(d: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw (URDF: R = Rz(y) Ry(p) Rx(r)) of a frame whose z axis points along d."""
    d = d / np.linalg.norm(d)
    # Rotation taking z to d: R = Rz(yaw) Ry(pitch), pitch = angle from z, yaw = azimuth.
    pitch = math.acos(max(-1.0, min(1.0, d[2])))
    yaw = math.atan2(d[1], d[0]) if abs(pitch) > 1e-12 else 0.0
    return np.array([0.0, pitch, yaw])


def cylinder_inertia(m: float, r: float, h: float) -> tuple[float, float, float]:
    """Solid cylinder along z about its centre: ixx = iyy = m(3r² + h²)/12, izz = m r²/2."""
    ixx = m * (3 * r * r + h * h) / 12.0
    return ixx, ixx, 0.5 * m * r * r


def box_inertia(m: float, size) -> tuple[float, float, float]:
    x, y, z = size
    return m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12


def inertial(m, xyz, rpy, ixyz) -> str:
    ixx, iyy, izz = ixyz
    return (f'    <inertial>\n      <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n'
            f'      <mass value="{m:.6g}"/>\n'
            f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" '
            f'izz="{izz:.6g}"/>\n    </inertial>\n')


def shape(kind: str, geometry: str, xyz, rpy, colour: str) -> str:
    s = f'    <{kind}>\n      <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n'
    s += f"      <geometry>{geometry}</geometry>\n"
    if kind == "visual":
        s += f'      <material name="{colour}"/>\n'
    return s + f"    </{kind}>\n"


def cylinder_link(name: str, m: float, r: float, along: np.ndarray, colour: str) -> str:
    """A solid cylinder from the link origin to `along` (its child joint's origin)."""
    h = float(np.linalg.norm(along))
    if h < 0.02:  # a short link: a disc along z
        along, h = np.array([0.0, 0.0, 0.02]), 0.02
    centre, rpy = along / 2.0, rpy_aligning_z_to(along)
    geometry = f'<cylinder radius="{r:.4g}" length="{h:.6g}"/>'
    return (f'  <link name="{name}">\n' + inertial(m, centre, rpy, cylinder_inertia(m, r, h))
            + shape("visual", geometry, centre, rpy, colour)
            + shape("collision", geometry, centre, rpy, colour) + "  </link>\n")


def box_link(name: str, m: float, size, centre, colour: str) -> str:
    geometry = f'<box size="{fmt(size)}"/>'
    z = np.zeros(3)
    return (f'  <link name="{name}">\n' + inertial(m, centre, z, box_inertia(m, size))
            + shape("visual", geometry, centre, z, colour)
            + shape("collision", geometry, centre, z, colour) + "  </link>\n")


def sphere_link(name: str, m: float, r: float, colour: str) -> str:
    geometry = f'<sphere radius="{r:.4g}"/>'
    z = np.zeros(3)
    i = 0.4 * m * r * r
    return (f'  <link name="{name}">\n' + inertial(m, z, z, (i, i, i))
            + shape("visual", geometry, z, z, colour)
            + shape("collision", geometry, z, z, colour) + "  </link>\n")


def joint_xml(name, jtype, parent, child, xyz, rpy, axis=None, lower=None, upper=None,
              velocity=None, effort=None) -> str:
    s = (f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n'
         f'    <child link="{child}"/>\n    <origin xyz="{xyz}" rpy="{rpy}"/>\n')
    if jtype != "fixed":
        eff = effort if effort and effort > 0 else DEFAULT_EFFORT_NM
        s += (f'    <axis xyz="{axis}"/>\n    <limit lower="{lower:.6g}" upper="{upper:.6g}" '
              f'effort="{eff:.6g}" velocity="{velocity:.6g}"/>\n')
    return s + "  </joint>\n"


def build() -> str:
    child_offset = {}  # link -> origin of its (single) child joint, for its cylinder
    for j in JOINTS:
        child_offset.setdefault(j[2], vec(j[4]))
    out = ['<?xml version="1.0"?>\n',
           "<!-- Generated by tools/make_sda5f_urdf.py: edit the script, not this file. -->\n",
           '<robot name="sda5f">\n',
           '  <material name="blue"><color rgba="0.2 0.3 0.7 1"/></material>\n',
           '  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>\n',
           '  <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>\n',
           '  <material name="red"><color rgba="0.8 0.2 0.2 1"/></material>\n']
    # Pedestal up to the torso joint, and the torso box carrying both shoulders.
    out.append(box_link("base_link", 40.0, (0.3, 0.3, 0.7296), (0.045, 0.0, 0.3648), "grey"))
    out.append(box_link("torso_link_b1", 15.0, (0.2, 0.3, 0.2), (0.1, 0.0, 0.1), "blue"))
    for j in JOINTS:
        out.append(joint_xml(*j))
        child = j[3]
        if child.startswith("arm_"):
            side, key = child.split("_", 2)[1], child.split("_", 2)[2]
            m, r = ARM_LINKS[key]
            along = child_offset.get(child, np.array([0.0, 0.0, 0.01]))
            out.append(cylinder_link(child, m, r, along, "dark" if key == "link_tool0" else "blue"))
            if key == "link_tool0":
                out.append(wrist(side))
    out.append("</robot>\n")
    return "".join(out)


def wrist(side: str) -> str:
    """Flange -> fixed F/T sensor joint -> sensor link (sensor + stem) -> fixed joint -> ball,
    the ball link's origin at the ball's centre."""
    tool0, ft, ball = (f"arm_{side}_link_tool0", f"arm_{side}_link_ft_sensor",
                       f"arm_{side}_ball")
    stem_end = FT_SENSOR_LENGTH_M + BALL_STEM_M
    return (joint_xml(f"arm_{side}_joint_ft_sensor", "fixed", tool0, ft, "0 0 0", "0 0 0")
            + cylinder_link(ft, 0.3, 0.035, np.array([0.0, 0.0, stem_end]), "dark")
            + joint_xml(f"arm_{side}_joint_ball", "fixed", ft, ball,
                        f"0 0 {stem_end + BALL_RADIUS_M:.6g}", "0 0 0")
            + sphere_link(ball, 0.2, BALL_RADIUS_M, "red"))


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else (
        Path(__file__).resolve().parents[1] / "urdf" / "sda5f.urdf")
    out.write_text(build())
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
