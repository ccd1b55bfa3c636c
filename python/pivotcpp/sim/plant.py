"""The plant interface: what the driver, the measurement and the disturbances may call, and the
registry of plants (docs/plant.md, "A new plant").

    from pivotcpp.sim.plant import make_plant
    with make_plant("hands", config) as plant:
        sensors = plant.reset()
        while ...:
            sensors = plant.step(command)      # one control period
        truth = plant.measure()                # the plant's record, never the controller's

A plant is a ``Plant``: Gymnasium's few verbs (``reset``, ``step``, ``close``) around an engine
it hides. Everything is plain dicts of numpy arrays in world coordinates; the keys are those of
docs/api-contract.md ("Walking"). The registry maps a name (``--plant NAME``) to the class that
builds it and the packaged overlays its scenarios need; it imports a plant's module only when
that plant is made, so ``pivotcpp.sim.plant`` itself needs no physics engine.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["PLANTS", "ClosingPlant", "Plant", "PlantSpec", "make_plant", "plant_names",
           "plant_overlays"]


@runtime_checkable
class Plant(Protocol):
    """What a plant provides. ``config`` is its ``PlantConfig`` (pivotcpp.sim.config)."""

    config: Any
    disturbances_applied: list  # the record of every disturbance as it began (dicts)

    # -- life cycle and stepping
    def reset(self) -> dict:
        """Builds a fresh world, lets contacts form, returns the first sensors at t = 0."""

    def step(self, command: Mapping) -> dict:
        """Applies the controller's command for one control period (sim.control_period_s),
        starting due disturbances before each physics step; returns the sensors at its end."""

    def close(self) -> None: ...

    def __enter__(self) -> Plant: ...

    def __exit__(self, *exc) -> None: ...

    # -- the plant's own record (ground truth for the verdict, never given to the controller)
    def measure(self) -> dict:
        """Box pose, vertices and which of them touch the table, tilt, hand contact, bottle."""

    # -- what the controller's arm layer needs (None: the controller commands hands only)
    def arm_settings(self):
        """``runtime.ArmSettings`` for a plant with arms, else None."""

    # -- cameras
    def camera_views(self) -> dict: ...

    def frames_due(self, t: float | None = None) -> bool: ...

    def render_cameras(self) -> dict: ...

    def render(self, width: int | None = None, height: int | None = None,
               camera=None) -> np.ndarray: ...

    # -- engine-neutral calls the disturbances make (pivotcpp.sim.disturbances)
    def box_state(self) -> tuple:
        """(position, quaternion (x, y, z, w), linear velocity, angular velocity), world."""

    def spawn_cylinder(self, *, radius_m: float, height_m: float, mass_kg: float,
                       friction: float, position, quaternion, linear_velocity,
                       angular_velocity) -> int:
        """A free solid cylinder in the world, moving as given; returns its handle."""

    def body_pose(self, handle: int) -> tuple:
        """(position, quaternion) of a body spawn_cylinder made."""

    def touching_box(self, handle: int) -> bool:
        """Whether that body touches the box (gap below hands.contact_tolerance)."""

    def push_box(self, force_world, duration_s: float, point_body=None) -> None:
        """Applies ``force_world`` (N) at ``point_body`` (box frame, fixed on the box; None: the
        centre of mass) on every physics step of the next ``duration_s`` seconds."""


class ClosingPlant:
    """The ``with`` protocol of every plant: ``close()`` on leaving the block, and when the
    plant is collected. A plant class provides ``close()`` (safe to call twice)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


@dataclass(frozen=True)
class PlantSpec:
    """One registry line: where the plant's class is (``"module:Class"``), the packaged
    overlays (configs/<name>.toml) laid over a scenario's configuration for it, and a line
    for ``--help``."""

    factory: str
    overlays: tuple[str, ...] = ()
    doc: str = ""

    def load(self):
        module, _, name = self.factory.partition(":")
        return getattr(importlib.import_module(module), name)


PLANTS: dict[str, PlantSpec] = {
    "hands": PlantSpec("pivotcpp.sim.hands:HandsPlant", (),
                       "PyBullet: two force-driven balls stand in for the arms"),
    "sda5f": PlantSpec("pivotcpp.sim.sda5f:Sda5fPlant", ("sda5f",),
                       "PyBullet: the SDA5F's velocity-controlled arms, IK, wrist sensors"),
    "mujoco": PlantSpec("pivotcpp.sim.mujoco_hands:MujocoHandsPlant", (),
                        "MuJoCo: the hands plant's world and ball drive in a second engine"),
    "mujoco-sda5f": PlantSpec("pivotcpp.sim.mujoco_sda5f:MujocoSda5fPlant", ("sda5f",),
                              "MuJoCo: the SDA5F of the sda5f plant, its URDF compiled by "
                              "MuJoCo"),
}


def plant_names() -> tuple[str, ...]:
    return tuple(PLANTS)


def _spec(name: str) -> PlantSpec:
    if name not in PLANTS:
        raise ValueError(f"--plant must be one of {', '.join(PLANTS)}, got {name!r}")
    return PLANTS[name]


def plant_overlays(name: str) -> tuple[str, ...]:
    """The packaged overlays plant ``name`` needs (configs/sda5f.toml for sda5f)."""
    return _spec(name).overlays


def make_plant(name: str, config: Mapping | None = None, **kwargs) -> Plant:
    """The plant registered as ``name``, built from ``config`` (a pivotcpp.config.Config; None:
    the packaged defaults); ``kwargs`` go to its class (``gui=True``, ``cache_dir=...``)."""
    return _spec(name).load()(config, **kwargs)
