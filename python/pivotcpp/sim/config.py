"""The plant's parameters: a typed view of the validated configuration.

The keys, their ranges and their defaults live in one place, ``pivotcpp.config`` (the schema)
and ``configs/paper.toml`` (the values); ``PlantConfig`` only reads them, under attribute names
made from the keys (``box.size`` → ``box_size``, ``hands.kp_tangential`` →
``hands_kp_tangential``: the key's first dot becomes an underscore).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from ..config import SCHEMA, Config, ConfigError, load_config


class PlantConfigError(ValueError):
    """The plant cannot be built as configured, found when it is built (the sda5f plant's URDF,
    where the robot stands, whether its arms reach the box): one line naming the key (the
    command line reports it like a ConfigError, exit status 2)."""


def _show(value) -> str:
    """A value for a message: numpy scalars and arrays as plain numbers and lists."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    return repr(value)


def config_key(f) -> str:
    """The dotted configuration key of a PlantConfig field (a ``dataclasses.Field``): the name
    with its first underscore made a dot (``hands_ball_radius`` ↔ ``hands.ball_radius``)."""
    return f.name.replace("_", ".", 1)


def resolve_config(config: Mapping | None = None) -> Config:
    """A validated Config: ``config`` itself, the packaged defaults (None), or the defaults with
    a mapping's values laid over them (nested ``{"box": {"size": ...}}`` or flat dotted
    ``{"box.size": ...}`` keys, mixed as you like). Raises ConfigError naming a bad key or value,
    TypeError if ``config`` is not a Mapping."""
    if isinstance(config, Config):
        return config
    if config is not None and not isinstance(config, Mapping):
        raise TypeError(f"config: expected a Mapping (a pivotcpp.config.Config or a nested "
                        f"dict) or None, got {type(config).__name__}")
    defaults = load_config()
    return defaults if not config else defaults.replace(_flat(config))


def _flat(table: Mapping, prefix: str = "") -> dict:
    flat = {}
    for name, value in table.items():
        key = f"{prefix}{name}"
        if isinstance(value, Mapping) and key not in SCHEMA:
            flat.update(_flat(value, key + "."))
        else:
            flat[key] = value
    return flat


@dataclass(frozen=True)
class PlantConfig:
    """What the PyBullet plants read of the configuration. Units SI (m, kg, s, N); angles in
    degrees where the key says ``_deg``. Build it with ``from_config`` or ``from_mapping``."""

    # box.*, friction.*, table.*
    box_size: tuple
    box_mass: float
    box_com_offset: tuple
    box_initial_position: tuple
    box_initial_yaw_deg: float
    friction_table: float
    friction_hand: float
    table_height: float
    table_size: tuple
    table_center: tuple
    # hands.* — the contacts (both plants) and the hands plant's ball drive
    hands_ball_radius: float
    hands_contact_ahead: float
    hands_ball_mass: float
    hands_ball_inertia: float
    hands_kp_tangential: float
    hands_kd_tangential: float
    hands_kd_normal: float
    hands_kp_normal: float
    hands_kp_orientation: float
    hands_kd_orientation: float
    hands_contact_tolerance: float
    # sda5f.* — the robot plant (pivotcpp.sim.sda5f)
    sda5f_urdf: str
    sda5f_base_position: tuple
    sda5f_base_yaw_deg: float
    sda5f_approach_yaw_deg: float
    sda5f_approach_pitch_deg: float
    sda5f_approach_roll_deg: float
    sda5f_contact_stiffness: float
    sda5f_contact_damping: float
    sda5f_effort_scale: float
    # mujoco.* — the mujoco plant's contacts (pivotcpp.sim.mujoco_hands)
    mujoco_solref_timeconst: float
    mujoco_solref_dampratio: float
    mujoco_solimp: tuple
    mujoco_cone: str
    mujoco_impratio: float
    mujoco_noslip_iterations: int
    mujoco_joint_velocity_gain: float
    mujoco_armature_per_effort: float
    # camera.* — the fixed set of three cameras
    camera_rate_hz: float
    camera_width: int
    camera_height: int
    camera_fov_deg: float
    camera_side: str
    camera_distance: float
    camera_side_offset: tuple
    camera_elevation: float
    camera_target_height: float
    camera_render_window: bool
    # sim.*
    sim_dt: float
    sim_control_period_s: float
    sim_solver_iterations: int
    sim_gravity: float
    sim_settle_steps: int
    sim_contact_measure: str
    sim_gui: bool

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return int(round(self.sim_control_period_s / self.sim_dt))

    @classmethod
    def from_config(cls, config: Config) -> PlantConfig:
        """The plant's keys of a validated Config."""
        return cls(**{f.name: config[config_key(f)] for f in fields(cls)})

    @classmethod
    def from_mapping(cls, config: Mapping | None = None, **overrides) -> PlantConfig:
        """``resolve_config(config)`` with ``overrides`` given by field name (``box_mass=2.0``)
        laid over it, validated by the schema: ConfigError (a ValueError) naming the key."""
        return cls.from_config(_with_fields(resolve_config(config), overrides))

    def with_values(self, **changes) -> PlantConfig:
        """A copy with these fields changed, checked like a configuration file."""
        values = {config_key(f): getattr(self, f.name) for f in fields(self)}
        base = load_config().replace(values)
        return type(self).from_config(_with_fields(base, changes))


def _with_fields(config: Config, changes: Mapping) -> Config:
    names = {f.name: config_key(f) for f in fields(PlantConfig)}
    unknown = sorted(set(changes) - set(names))
    if unknown:
        raise TypeError(f"PlantConfig has no field {unknown[0]!r}")
    if not changes:
        return config
    return config.replace({names[k]: _plain(v) for k, v in changes.items()})


def _plain(value):
    """numpy values as the plain Python values a configuration file holds."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value


__all__ = ["ConfigError", "PlantConfig", "PlantConfigError", "config_key", "resolve_config"]
