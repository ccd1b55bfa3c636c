"""Fixed pinhole cameras for TinyRenderer, with the matrices the vision code needs.

Conventions (TRAPS.md): PyBullet's view/projection matrices are column-major 16-lists; the
world → OpenGL camera transform is ``np.array(V).reshape(4, 4).T`` (looking along −z, y up); the
OpenCV camera (x right, y down, z forward) is diag(1, −1, −1, 1) · that. ``fov_deg`` is vertical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p


@dataclass(frozen=True)
class Camera:
    eye: tuple
    target: tuple
    up: tuple = (0.0, 0.0, 1.0)
    fov_deg: float = 50.0  # vertical field of view
    near: float = 0.05
    far: float = 5.0

    def view_matrix(self) -> list:
        return list(p.computeViewMatrix(self.eye, self.target, self.up))

    def projection_matrix(self, width: int, height: int) -> list:
        return list(p.computeProjectionMatrixFOV(self.fov_deg, width / height, self.near,
                                                 self.far))

    def world_to_opencv(self) -> np.ndarray:
        """4×4 transform from world to the OpenCV camera frame."""
        gl = np.array(self.view_matrix()).reshape(4, 4).T
        return np.diag([1.0, -1.0, -1.0, 1.0]) @ gl

    def intrinsics(self, width: int, height: int) -> np.ndarray:
        """3×3 K of TinyRenderer's image (pixel centres at integer coordinates; TinyRenderer's
        half-pixel offsets are +0.5 in x and −0.5 in y, measured: TRAPS.md)."""
        P = self.projection_matrix(width, height)
        fx, fy = P[0] * width / 2, P[5] * height / 2
        cx = width / 2 * (1 - P[8]) + 0.5
        cy = height / 2 * (1 + P[9]) - 0.5
        return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])

    def project(self, points_world, width: int, height: int) -> np.ndarray:
        """(N, 2) pixel coordinates (column, row) of world points."""
        pts = np.atleast_2d(np.asarray(points_world, float))
        cam = (self.world_to_opencv() @ np.c_[pts, np.ones(len(pts))].T)[:3]
        uvw = self.intrinsics(width, height) @ cam
        return (uvw[:2] / uvw[2]).T


def camera_views(table_height: float = 0.8, look_at_xy=(0.0, 0.0)) -> dict:
    """The fixed cameras in front of the table (at +x, looking back along −x at the box's start,
    ``look_at_xy``): one centred (sees the +x face and the top) and one to each side (sees the
    top and the ±y face at ~50° from its normal), 0.5 m above the table top."""
    tx, ty = look_at_xy
    target = (tx, ty, table_height + 0.1)
    z = table_height + 0.5
    return {
        "front": Camera(eye=(tx + 1.1, ty, z), target=target),
        "front_left": Camera(eye=(tx + 0.7, ty + 0.9, z), target=target),
        "front_right": Camera(eye=(tx + 0.7, ty - 0.9, z), target=target),
    }
