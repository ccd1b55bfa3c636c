"""Fixed pinhole cameras for TinyRenderer, with the matrices the vision code needs.

Conventions (docs/traps.md): PyBullet's view/projection matrices are column-major 16-lists; the
world → OpenGL camera transform is ``np.array(V).reshape(4, 4).T`` (looking along −z, y up); the
OpenCV camera (x right, y down, z forward) is diag(1, −1, −1, 1) · that. ``fov_deg`` is vertical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

# Rendering only the box (camera.render_window): the window is the box's projected outline grown
# by this margin, in whole pixels; the pixels outside it are this flat grey. The tags lie on the
# box's faces, so every pixel the detector reads is inside the outline, and whatever hides a tag
# (a hand, a bottle) is in front of the box, so inside it too.
WINDOW_MARGIN_PX = 8
WINDOW_FILL = 128


def window_frustum(width: int, height: int, window, top: float) -> tuple:
    """(left, right, bottom, top) on the near plane of the off-axis frustum that shows only
    ``window`` = (column, row, w, h) of a ``width`` × ``height`` image whose symmetric frustum
    reaches ``top`` (the near plane's half height; its half width is top · width / height).
    Row 0 is the image's top."""
    c0, r0, w, h = window
    right = top * width / height
    return (-right + 2 * right * c0 / width, -right + 2 * right * (c0 + w) / width,
            top - 2 * top * (r0 + h) / height, top - 2 * top * r0 / height)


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

    def window_projection_matrix(self, width: int, height: int, window) -> list:
        """The projection of ``window`` = (column, row, w, h) of the ``width`` × ``height``
        image alone (an off-axis frustum): a w × h render with it has the full render's pixels
        (column + j, row + i) at (j, i)."""
        top = self.near * np.tan(np.radians(self.fov_deg) / 2)
        left, right, bottom, top = window_frustum(width, height, window, top)
        return list(p.computeProjectionMatrix(left, right, bottom, top, self.near, self.far))

    def window(self, points_world, width: int, height: int,
               margin: int = WINDOW_MARGIN_PX) -> tuple | None:
        """(column, row, w, h): the whole pixels of a ``width`` × ``height`` image within
        ``margin`` of the projection of ``points_world`` (N × 3, e.g. the box's 8 corners),
        clipped to the image; the whole image if a point is not in front of the camera; None if
        the points are out of view."""
        pts = np.atleast_2d(np.asarray(points_world, float))
        depth = (self.world_to_opencv() @ np.c_[pts, np.ones(len(pts))].T)[2]
        if (depth <= self.near).any():
            return (0, 0, int(width), int(height))
        uv = self.project(pts, width, height)
        lo = np.floor(uv.min(axis=0) + 0.5 - margin).astype(int)  # pixel k covers [k-½, k+½)
        hi = np.floor(uv.max(axis=0) + 0.5 + margin).astype(int) + 1
        c0, r0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
        c1, r1 = min(int(hi[0]), int(width)), min(int(hi[1]), int(height))
        if c1 <= c0 or r1 <= r0:
            return None
        return (c0, r0, c1 - c0, r1 - r0)

    def world_to_opencv(self) -> np.ndarray:
        """4×4 transform from world to the OpenCV camera frame."""
        gl = np.array(self.view_matrix()).reshape(4, 4).T
        return np.diag([1.0, -1.0, -1.0, 1.0]) @ gl

    def intrinsics(self, width: int, height: int) -> np.ndarray:
        """3×3 K of TinyRenderer's image, pixel centres at integer coordinates (OpenCV's
        convention, which pivotcpp.vision's corners follow). Measured against the vision
        pipeline on rendered frames of the resting box (docs/traps.md): TinyRenderer's image sits
        1 px up from the pinhole model and 0 px across; the earlier +0.5 / −0.5 offsets had been
        measured on raw apriltag corners, whose pixel centres are at +0.5, and put the box's
        estimated position 1.7 mm off (0.1 mm with these)."""
        P = self.projection_matrix(width, height)
        fx, fy = P[0] * width / 2, P[5] * height / 2
        cx = width / 2 * (1 - P[8])
        cy = height / 2 * (1 + P[9]) - 1.0
        return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])

    def project(self, points_world, width: int, height: int) -> np.ndarray:
        """(N, 2) pixel coordinates (column, row) of world points."""
        pts = np.atleast_2d(np.asarray(points_world, float))
        cam = (self.world_to_opencv() @ np.c_[pts, np.ones(len(pts))].T)[:3]
        uvw = self.intrinsics(width, height) @ cam
        return (uvw[:2] / uvw[2]).T


# The box's sides at its start pose: body direction (x, y) of each side's outward normal.
_SIDES = {"front": (1.0, 0.0), "back": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}
# The two sides flanking each side, for the names of the side cameras.
_FLANKS = {"front": ("left", "right"), "back": ("left", "right"), "left": ("front", "back"),
           "right": ("front", "back")}


def camera_views(table_height: float = 0.8, look_at_xy=(0.0, 0.0), *, side: str = "front",
                 box_yaw_deg: float = 0.0, distance: float = 1.1, side_offset=(0.7, 0.9),
                 elevation: float = 0.5, target_height: float = 0.1,
                 fov_deg: float = 50.0) -> dict:
    """Three fixed cameras on one ``side`` of the box's start pose (centre ``look_at_xy``, yaw
    ``box_yaw_deg``; "front" is its +x, the walking direction, "back" −x, "left" +y, "right"
    −y), all ``elevation`` above the table top, looking at ``target_height`` above it over the
    box's start.

    The camera named ``side`` stands ``distance`` out along the side's normal (it sees that face
    and the top); the two others stand ``side_offset[0]`` out and ``side_offset[1]`` across, and
    are named after the side they lean to: "front_left" (+y) and "front_right" (−y) for the
    front and back sets ("back_left", ...), "left_front" (+x) and "left_back" (−x) for the left
    and right ones. Each sees the top, the side's face and one flank at ~50° from its normal.
    The defaults are the original set: at +x, 1.1 m out, 0.5 m above the table.
    """
    if side not in _SIDES:
        raise ValueError(f"camera side must be one of {', '.join(_SIDES)}, got {side!r}")
    yaw = np.radians(box_yaw_deg)
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    centre = np.asarray(look_at_xy, float)
    target = (float(centre[0]), float(centre[1]), table_height + target_height)
    z = table_height + elevation

    def camera(xy):
        return Camera(eye=(float(xy[0]), float(xy[1]), z), target=target, fov_deg=fov_deg)

    out = R @ np.asarray(_SIDES[side])
    along, lateral = side_offset
    views = {side: camera(centre + distance * out)}
    for flank in _FLANKS[side]:
        views[f"{side}_{flank}"] = camera(centre + along * out
                                          + lateral * (R @ np.asarray(_SIDES[flank])))
    return views
