"""The plant's parameters, read once from the scenario configuration and validated."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

TABLE_HEIGHT_M = 0.8  # api-contract.md: the table top is the plane z = 0.8 m
CAMERA_SIDES = ("front", "back", "left", "right")  # the box's +x, -x, +y, -y at its start


class PlantConfigError(ValueError):
    """The plant cannot be built as configured, found when it is built (the sda5f plant's URDF,
    where the robot stands, whether its arms reach the box): one line naming the key (the
    command line reports it like a ConfigError, exit status 2). A bad value of PlantConfig
    itself is a plain ValueError naming the key."""


def _show(value) -> str:
    """A value for a message: numpy scalars and arrays as plain numbers and lists."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    return repr(value)


def _is_number(value) -> bool:
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def config_key(f) -> str:
    """The dotted configuration key of a PlantConfig field (a ``dataclasses.Field``): the name
    with its first underscore made a dot (``disturbance_bottle_mass`` ↔
    ``disturbance.bottle_mass``)."""
    return f.name.replace("_", ".", 1)


@dataclass(frozen=True)
class PlantConfig:
    """Everything the ``hands`` plant needs. Units SI (m, kg, s, N, rad).

    Built from a scenario configuration by ``from_mapping``: nested (``cfg["box"]["size"]``) or
    flat dotted (``cfg["box.size"]``) keys, missing keys take these defaults, other sections of
    the scenario are ignored.
    """

    # box.* — the object
    box_size: tuple = (0.6, 0.4, 0.2)
    box_mass: float = 1.4
    box_initial_position: tuple = (0.0, 0.0)  # xy of the centre; z = table top + size_z / 2
    box_initial_yaw_deg: float = 0.0  # degrees (the scenario config's key)
    # friction.* — pair coefficients (the box's own coefficient is 1: Bullet multiplies them)
    friction_table: float = 0.5
    friction_hand: float = 0.8
    # table.*
    table_height: float = TABLE_HEIGHT_M
    table_size: tuple = (1.6, 1.2)  # xy extent of the top
    table_center: tuple = (0.2, 0.0)  # xy of the top's centre
    # hands.* — the two balls and their drive
    hands_ball_radius: float = 0.03
    hands_contact_ahead: float = 0.2  # body x of both contacts (ahead of the CoM)
    hands_ball_mass: float = 0.2
    hands_ball_inertia: float = 1.0  # kg m², each axis: large on purpose (TRAPS.md)
    hands_kp_tangential: float = 4000.0  # N/m, PD along the face
    hands_kd_tangential: float = 120.0  # N s/m
    hands_kd_normal: float = 40.0  # N s/m, damping on the normal velocity error
    hands_kp_normal: float = 0.0  # N/m, optional weak spring along the normal (off)
    hands_kp_orientation: float = 400.0  # N m/rad
    hands_kd_orientation: float = 60.0  # N m s/rad
    hands_contact_tolerance: float = 1e-3  # m: contact reported when the gap is below this
    # sda5f.* — the robot plant (pivotcpp.sim.sda5f); the hands plant ignores these
    sda5f_urdf: str = ""  # "" = the packaged urdf/sda5f.urdf
    sda5f_base_position: tuple = (0.72, 0.0, 0.25)  # base_link in the world, m
    sda5f_base_yaw_deg: float = 180.0  # facing -x: the box walks towards the robot
    sda5f_approach_yaw_deg: float = 20.0  # grasp approach, see grasp_rotation_body
    sda5f_approach_pitch_deg: float = 0.0
    sda5f_approach_roll_deg: float = 180.0
    sda5f_contact_stiffness: float = 3.0e4  # N/m, the ball's (rubber) contact
    sda5f_contact_damping: float = 300.0  # N s/m
    sda5f_effort_scale: float = 1.0  # motor force limits = URDF effort x this
    # disturbance.bottle_* — a bottle set on the box's top at plant time t (mass 0: none)
    disturbance_bottle_mass: float = 0.0  # kg
    disturbance_bottle_t: float = 1.0  # s of plant time
    disturbance_bottle_position: tuple = (0.0, 0.0)  # m, box x, y on the top
    disturbance_bottle_radius: float = 0.04  # m, cylinder
    disturbance_bottle_height: float = 0.15  # m
    disturbance_bottle_friction: float = 0.6  # pair μ
    disturbance_bottle_drop: float = 0.002  # m above the top
    # disturbance.push_* — a force on the box for a while (force 0: none)
    disturbance_push_force: float = 0.0  # N
    disturbance_push_direction: tuple = (1.0, 0.0, 0.0)
    disturbance_push_t: float = 1.0  # s of plant time
    disturbance_push_duration: float = 0.1  # s
    disturbance_push_point: tuple = (0.0, 0.0, 0.0)  # m, box frame (the CoM)
    # camera.* — the fixed set of three cameras
    camera_rate_hz: float = 30.0
    camera_width: int = 640
    camera_height: int = 480
    camera_fov_deg: float = 50.0  # vertical
    camera_side: str = "front"  # one of CAMERA_SIDES
    camera_distance: float = 1.1  # m, centre camera to the look-at point, horizontally
    camera_side_offset: tuple = (0.7, 0.9)  # m, side cameras: out along the side, across
    camera_elevation: float = 0.5  # m, the eyes above the table top
    camera_target_height: float = 0.1  # m, the look-at point above the table top
    # sim.*
    sim_dt: float = 0.001  # physics step, s
    sim_control_period_s: float = 0.01  # one plant.step(), a whole number of physics steps
    sim_solver_iterations: int = 50
    sim_gravity: float = 9.81
    sim_settle_steps: int = 20  # physics steps run by reset() before the first sensors
    sim_gui: bool = False  # HandsPlant(gui=None) takes it from here

    @property
    def substeps(self) -> int:
        return int(round(self.sim_control_period_s / self.sim_dt))

    @classmethod
    def from_mapping(cls, config: Mapping | None = None, **overrides) -> PlantConfig:
        """Read the plant's keys (``box.size``, ``friction.table``, ``hands.ball_radius``,
        ``sim.dt``, ...) from ``config``; ``overrides`` use the field names (``box_size=...``).
        Raises TypeError if ``config`` is not a Mapping, ValueError naming the key for a bad
        value."""
        if config is not None and not isinstance(config, Mapping):
            raise TypeError(f"config: expected a Mapping (a pivotcpp.config.Config or a nested "
                            f"dict) or None, got {type(config).__name__}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(f"PlantConfig has no field {unknown[0]!r}")
        values = {}
        for f in fields(cls):
            value = _lookup(config or {}, config_key(f))
            if value is not None:
                values[f.name] = value
        values.update(overrides)
        return cls(**values)

    def with_values(self, **changes) -> PlantConfig:
        return replace(self, **changes)

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _checked_field(f, getattr(self, f.name)))
        keys = {f.name: config_key(f) for f in fields(self)}
        positive = ("box_mass", "table_height", "hands_ball_radius", "hands_ball_mass",
                    "hands_ball_inertia", "sim_dt", "sim_control_period_s",
                    "sim_solver_iterations", "hands_contact_tolerance",
                    "disturbance_bottle_radius", "disturbance_bottle_height",
                    "disturbance_bottle_friction", "disturbance_push_duration",
                    "camera_rate_hz", "camera_width", "camera_height", "camera_fov_deg",
                    "camera_distance", "sda5f_contact_stiffness", "sda5f_contact_damping",
                    "sda5f_effort_scale")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"{keys[name]}: must be > 0, got {getattr(self, name)}")
        non_negative = ("friction_table", "friction_hand", "hands_kp_tangential",
                        "hands_kd_tangential", "hands_kd_normal", "hands_kp_normal",
                        "hands_kp_orientation", "hands_kd_orientation", "sim_gravity",
                        "sim_settle_steps", "disturbance_bottle_mass", "disturbance_bottle_t",
                        "disturbance_bottle_drop", "disturbance_push_force",
                        "disturbance_push_t")
        for name in non_negative:
            if getattr(self, name) < 0:
                raise ValueError(f"{keys[name]}: must be >= 0, got {getattr(self, name)}")
        if not np.linalg.norm(self.disturbance_push_direction) > 1e-9:
            raise ValueError(f"disturbance.push_direction: must be non-zero (it is "
                             f"normalised), got {_show(self.disturbance_push_direction)}")
        if self.camera_side not in CAMERA_SIDES:
            raise ValueError(f"camera.side: must be one of {', '.join(CAMERA_SIDES)}, got "
                             f"{self.camera_side!r}")
        if not 0 < self.camera_fov_deg < 180:
            raise ValueError(f"camera.fov_deg: must be in (0, 180), got "
                             f"{self.camera_fov_deg}")
        half_top = [s / 2 for s in self.box_size[:2]]
        if any(abs(x) > h for x, h in zip(self.disturbance_bottle_position, half_top)):
            raise ValueError(f"disturbance.bottle_position = "
                             f"{_show(self.disturbance_bottle_position)} must be on the "
                             f"box's top (|x|, |y| <= box.size[:2]/2 = {_show(half_top)})")
        if min(self.box_size) <= 0 or min(self.table_size) <= 0:
            raise ValueError(f"box.size and table.size must be positive, got "
                             f"{_show(self.box_size)}, {_show(self.table_size)}")
        ratio = self.sim_control_period_s / self.sim_dt
        if not math.isfinite(ratio) or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"sim.control_period_s ({self.sim_control_period_s}) must be a "
                             f"whole number of sim.dt ({self.sim_dt}); hint: 0.01 with dt "
                             f"0.001")
        if not 0 <= self.hands_contact_ahead < self.box_size[0] / 2:
            raise ValueError(f"hands.contact_ahead must be in [0, box.size x / 2 = "
                             f"{self.box_size[0] / 2}), got {self.hands_contact_ahead}")


def _checked_field(f, value):
    """One field's value in its stored form, or PlantConfigError naming its key: the kind of
    the default decides (str, bool, int, float, a tuple of that many finite numbers)."""
    key = config_key(f)
    if isinstance(f.default, str):
        if not isinstance(value, str):
            raise ValueError(f"{key}: expected a string, got {_show(value)}")
        return value
    if isinstance(f.default, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{key}: expected true or false, got {_show(value)}")
        return bool(value)
    if isinstance(f.default, tuple):
        n = len(f.default)
        items = list(value) if isinstance(value, (tuple, list, np.ndarray)) else None
        if (items is None or len(items) != n or not all(_is_number(x) for x in items)
                or not all(math.isfinite(x) for x in items)):
            raise ValueError(f"{key}: expected {n} finite numbers, got {_show(value)}")
        return tuple(float(x) for x in items)
    if not _is_number(value):
        raise ValueError(f"{key}: expected a number, got {_show(value)}")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an int beyond the float range
        finite = False
    if not finite:
        raise ValueError(f"{key}: expected a finite number, got {_show(value)}")
    if isinstance(f.default, int):
        if value != int(value):
            raise ValueError(f"{key}: expected an integer, got {_show(value)}")
        return int(value)
    return float(value)


def _lookup(config: Mapping, key: str):
    """The value of the dotted ``key`` in ``config``, else None. Each dot may be a level of
    nesting or part of a flat key: ``config["a.b.c"]``, ``config["a"]["b"]["c"]``,
    ``config["a"]["b.c"]`` and ``config["a.b"]["c"]`` all work."""
    if not isinstance(config, Mapping):
        return None
    if key in config:
        return config[key]
    parts = key.split(".")
    for i in range(1, len(parts)):
        head = ".".join(parts[:i])
        sub = config.get(head)
        if isinstance(sub, Mapping):
            value = _lookup(sub, ".".join(parts[i:]))
            if value is not None:
                return value
    return None
