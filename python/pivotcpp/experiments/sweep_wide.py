"""The wide draw of a Monte Carlo sweep (``pivotcpp sweep --draw wide``, docs/reliability.md,
"The wide draw"): bottles of 0-3 kg anywhere on the top at any time of the walk, pushes on any
visible face in any direction into it, a plant that is not the box the controller believes,
sensors from ideal to twice the realistic defaults, walks of 2-6 steps from any start yaw, and
the other boxes of docs/results.md.

Like the narrow draw, trial i of seed S draws from ``numpy.random.default_rng((S, i))`` alone:
every variable in a fixed order, in every trial, the unused ones discarded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["FACES", "OTHER_BOXES", "PLANT_REACH", "SENSOR_GROUPS", "WIDE_PLOTTED", "WIDE_VARIABLES",
           "boxes", "draw_wide", "ds_plan_edges", "ds_plan_end_s"]

# What each trial draws, uniformly in [lo, hi]; append, never reorder (old sweeps would stop
# resuming). A *_frac is a fraction of a range that depends on another drawn value.
WIDE_VARIABLES: tuple[tuple[str, float, float, str], ...] = (
    ("bottle_mass_kg", 0.0, 3.0, "bottle mass (kg); the paper's: 0.35-2 kg, ours up to 3"),
    ("bottle_t_frac", 0.0, 1.0, "bottle set at: 0.6 s + this x (the DS plan's end - 0.6 s)"),
    ("bottle_x_frac", -1.0, 1.0, "bottle position along x, a fraction of where it can stand"),
    ("bottle_y_frac", -1.0, 1.0, "bottle position along y, a fraction of where it can stand"),
    ("bottle_drop_m", 0.0, 0.03, "bottle dropped from this height above the top (m)"),
    ("push_force_n", 0.0, 60.0, "push force (N)"),
    ("push_duration_s", 0.05, 0.5, "push duration (s)"),
    ("push_t_frac", 0.0, 1.0, "push starts at: 0.6 s + this x (the DS plan's end - 0.6 s)"),
    ("push_face_pick", 0.0, 1.0, "the face pushed: one of FACES, even odds"),
    ("push_u", -1.0, 1.0, "push point across the face (a fraction of 0.9 x its half extent)"),
    ("push_v", -1.0, 1.0, "push point up/along the face (a fraction of 0.9 x its half extent)"),
    ("push_angle_deg", 0.0, 60.0, "push direction: angle from the face's inward normal (deg)"),
    ("push_azimuth_deg", -180.0, 180.0, "push direction: azimuth about that normal (deg)"),
    ("box_pick", 0.0, 1.0, "the box: one of boxes(nominal), even odds"),
    ("box_mass_scale", 0.8, 1.2, "the plant's box mass = the believed one x this"),
    ("friction_table_scale", 0.7, 1.3, "the plant's table friction = the believed one x this"),
    ("friction_hand_scale", 0.7, 1.3, "the plant's hand friction = the believed one x this"),
    ("box_dx_m", -0.01, 0.01, "the plant's box length = the believed one + this (m)"),
    ("box_dy_m", -0.01, 0.01, "the plant's box width = the believed one + this (m)"),
    ("box_dz_m", -0.01, 0.01, "the plant's box height = the believed one + this (m)"),
    ("force_noise_scale", 0.0, 2.0, "wrist-force noise = the default x this"),
    ("ft_bias_scale", 0.0, 2.0, "wrist-force bias drift = the default x this"),
    ("image_noise_scale", 0.0, 2.0, "camera image noise = the default x this"),
    ("latency_scale", 0.0, 2.0, "camera latency and its jitter = the defaults x this"),
    ("calibration_scale", 0.0, 2.0, "camera calibration errors = the defaults x this"),
    ("steps_pick", 0.0, 1.0, "steps to walk: 2-6, even odds"),
    ("start_yaw_deg", -180.0, 180.0, "the box's yaw at the start (deg)"),
    ("com_dx_m", -0.03, 0.03, "the plant's centre of mass off the box's centre along x (m)"),
    ("com_dy_m", -0.03, 0.03, "the plant's centre of mass off the box's centre along y (m)"),
    ("com_dz_m", -0.02, 0.02, "the plant's centre of mass off the box's centre along z (m)"),
)
# The boxes besides the configured one the controller may be set to believe (docs/results.md,
# "Other boxes"): name, size (m), mass (kg), table and hand friction.
OTHER_BOXES: tuple[tuple[str, tuple[float, float, float], float, float, float], ...] = (
    ("small heavy", (0.5, 0.35, 0.25), 2.0, 0.4, 0.7),
    ("large light", (0.7, 0.45, 0.3), 1.0, 0.5, 0.8),
)


def boxes(nominal: Mapping[str, Any]) -> tuple:
    """The boxes a wide trial picks from: the configured one (box.*, friction.*; the paper's by
    default) and OTHER_BOXES. The plant's box is drawn around the picked one."""
    configured = ("configured", tuple(float(x) for x in nominal["box.size"]),
                  float(nominal["box.mass"]), float(nominal["friction.table"]),
                  float(nominal["friction.hand"]))
    return (configured, *OTHER_BOXES)
# The faces a push can reach (the bottom stands on the table): name, outward normal (body),
# and the two body axes that span the face.
FACES: tuple[tuple[str, tuple[int, int, int], int, int], ...] = (
    ("top", (0, 0, 1), 0, 1), ("front", (1, 0, 0), 1, 2), ("back", (-1, 0, 0), 1, 2),
    ("left", (0, 1, 0), 0, 2), ("right", (0, -1, 0), 0, 2),
)
# Sensor imperfections scaled together: drawn scale -> the configuration keys it multiplies.
SENSOR_GROUPS: dict[str, tuple[str, ...]] = {
    "force_noise_scale": ("noise.force_std_n",),
    "ft_bias_scale": ("ft.bias_walk_n",),
    "image_noise_scale": ("noise.image_std",),
    "latency_scale": ("sensing.vision_latency_s", "sensing.vision_jitter_s"),
    "calibration_scale": ("camera.calibration_position_m", "camera.calibration_angle_deg",
                          "camera.calibration_focal", "camera.calibration_center_px"),
}
STEPS = (2, 3, 4, 5, 6)
# Where a plant's robot reaches (plant -> (largest start yaw in deg, the steps drawn)): the
# SDA5F stands in front of the box (sda5f.base_position) and grasps its side faces, so a box
# turned further than this, or walked further towards the pedestal, is out of its arms' reach
# (the plant refuses it at the start: "cannot reach the box's grasp"). The start_yaw_deg draw
# is scaled to the plant's limit; the balls of the hands plants reach anywhere. The robot is the
# same in both engines, and so is its reach.
_ROBOT_REACH = (15.0, (2, 3, 4))
PLANT_REACH: dict[str, tuple[float, tuple[int, ...]]] = {
    "hands": (180.0, STEPS), "mujoco": (180.0, STEPS),
    "sda5f": _ROBOT_REACH, "mujoco-sda5f": _ROBOT_REACH,
}
# The variables plotted against success: (name in the draw record, label, trials it applies to,
# plot range).
WIDE_PLOTTED: tuple[tuple[str, str, str | None, tuple[float, float]], ...] = (
    ("bottle_mass_kg", "bottle mass (kg)", "bottle", (0.0, 3.0)),
    ("bottle_t_s", "bottle set at (s)", "bottle", (0.6, 6.0)),
    ("bottle_offset_m", "bottle's distance from the top's centre (m)", "bottle", (0.0, 0.4)),
    ("push_force_n", "push force (N)", "push", (0.0, 60.0)),
    ("push_duration_s", "push duration (s)", "push", (0.05, 0.5)),
    ("push_angle_deg", "push angle from the face's inward normal (deg)", "push", (0.0, 60.0)),
    ("push_t_s", "push starts at (s)", "push", (0.6, 6.0)),
    ("mass_error", "plant's box mass / believed - 1", None, (-0.2, 0.2)),
    ("friction_table_error", "plant's table friction / believed - 1", None, (-0.3, 0.3)),
    ("friction_hand_error", "plant's hand friction / believed - 1", None, (-0.3, 0.3)),
    ("size_error_mm", "largest box size error (mm)", None, (0.0, 10.0)),
    ("com_offset_mm", "centre of mass off the box's centre (mm)", None, (0.0, 45.0)),
    ("force_noise_scale", "wrist-force noise / default", None, (0.0, 2.0)),
    ("latency_scale", "camera latency / default", None, (0.0, 2.0)),
    ("calibration_scale", "camera calibration error / default", None, (0.0, 2.0)),
    ("steps", "steps walked", None, (2.0, 6.0)),
)


def _pick(u: float, options: tuple) -> Any:
    return options[min(int(u * len(options)), len(options) - 1)]


def ds_plan_edges(config: Mapping[str, Any], steps: int | None = None
                  ) -> list[tuple[str, float]]:
    """The DS walk's plan of ``steps`` steps (default walk.steps), edge by edge with its
    duration (docs/graph.md): "start" (REST -> SS), "step k swing" (SS -> DS), "step k lift"
    (DS -> SS) between the steps, "set down" (the last DS -> REST)."""
    rest, swing, lift = (float(config[k]) for k in ("graph.rest_s", "graph.ds_swing_s",
                                                   "graph.ds_lift_s"))
    steps = int(config["walk.steps"]) if steps is None else int(steps)
    edges = [("start", rest)]
    for k in range(1, steps + 1):
        edges.append((f"step {k} swing", swing))
        edges.append((f"step {k} lift", lift) if k < steps else ("set down", rest))
    return edges


def ds_plan_end_s(config: Mapping[str, Any], steps: int) -> float:
    """When the DS walk of ``steps`` steps comes to rest."""
    return sum(duration for _, duration in ds_plan_edges(config, steps))


def _push_direction(normal: np.ndarray, angle_deg: float, azimuth_deg: float) -> np.ndarray:
    """A unit direction into the face (against its outward normal), tilted by angle_deg."""
    inward = -normal
    helper = np.array([0.0, 0.0, 1.0]) if abs(inward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    t1 = np.cross(inward, helper)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(inward, t1)
    a, b = math.radians(angle_deg), math.radians(azimuth_deg)
    return math.cos(a) * inward + math.sin(a) * (math.cos(b) * t1 + math.sin(b) * t2)


# The horizontal-push draw (--draw horizontal): the issue's push target, "horizontal pushes up to
# 20 N for 0.2 s anywhere on the side, front and back faces", on the wide draw's boxes, model
# errors, sensors and walks. The same variables, read differently: the force is push_force_n x
# HORIZONTAL_FORCE_N / 60, the face one of HORIZONTAL_FACES, the direction the face's inward
# normal turned about the vertical by push_angle_deg (to the side push_azimuth_deg's sign says).
HORIZONTAL_FORCE_N = 20.0
HORIZONTAL_DURATION_S = 0.2
HORIZONTAL_FACES = ("front", "back", "left", "right")


def draw_wide(rng: np.random.Generator, nominal: Mapping[str, Any],
              plant: str = "hands", horizontal: bool = False) -> dict[str, Any]:
    """One wide trial from ``rng`` (seeded by (seed, index)): {"draw": the record,
    "overrides": the configuration keys}. ``nominal``: the configuration whose sensor defaults
    the scales multiply and whose graph durations time the walk; ``plant``: whose reach bounds
    the start yaw and the steps (PLANT_REACH)."""
    if plant not in PLANT_REACH:
        raise ValueError(f"sweep: no reach is known for plant {plant!r} (known: "
                         f"{', '.join(PLANT_REACH)}); add it to sweep_wide.PLANT_REACH")
    max_yaw, steps_drawn = PLANT_REACH[plant]
    kind = "bottle" if rng.random() < 0.5 else "push"
    u = rng.random(len(WIDE_VARIABLES))
    if horizontal:
        kind = "push"
    v = {name: lo + float(x) * (hi - lo) for (name, lo, hi, _), x in zip(WIDE_VARIABLES, u)}
    sim_seed = int(rng.integers(0, 2**31 - 1))
    box_name, size, mass, mu_table, mu_hand = _pick(v["box_pick"], boxes(nominal))
    plant_size = [size[0] + v["box_dx_m"], size[1] + v["box_dy_m"], size[2] + v["box_dz_m"]]
    steps = _pick(v["steps_pick"], steps_drawn)
    v["start_yaw_deg"] *= max_yaw / 180.0
    window = ds_plan_end_s(nominal, steps) - 0.6
    yaw = math.radians(v["start_yaw_deg"])
    to_world = np.array([[math.cos(yaw), -math.sin(yaw), 0.0],
                         [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    # The bottle stands where its whole base is on the top.
    radius = float(nominal["disturbance.bottle.radius"])
    reach = [max(0.0, plant_size[0] / 2 - radius), max(0.0, plant_size[1] / 2 - radius)]
    bottle_xy = [v["bottle_x_frac"] * reach[0], v["bottle_y_frac"] * reach[1]]
    faces = [f for f in FACES if f[0] in HORIZONTAL_FACES] if horizontal else FACES
    face, normal, ax_u, ax_v = _pick(v["push_face_pick"], tuple(faces))
    n = np.asarray(normal, float)
    point = n * np.asarray(plant_size) / 2
    point[ax_u] = 0.9 * v["push_u"] * plant_size[ax_u] / 2
    point[ax_v] = 0.9 * v["push_v"] * plant_size[ax_v] / 2
    if horizontal:
        v["push_force_n"] *= HORIZONTAL_FORCE_N / 60.0
        v["push_duration_s"] = HORIZONTAL_DURATION_S
        turn = math.radians(math.copysign(v["push_angle_deg"], v["push_azimuth_deg"]))
        inward = -n
        body = (math.cos(turn) * inward
                + math.sin(turn) * np.array([-inward[1], inward[0], 0.0]))
        direction = to_world @ body
    else:
        direction = to_world @ _push_direction(n, v["push_angle_deg"], v["push_azimuth_deg"])
    is_bottle, is_push = kind == "bottle", kind == "push"
    draw: dict[str, Any] = {
        "kind": kind,
        "bottle_mass_kg": v["bottle_mass_kg"] if is_bottle else None,
        "bottle_t_s": 0.6 + v["bottle_t_frac"] * window if is_bottle else None,
        "bottle_position_m": bottle_xy if is_bottle else None,
        "bottle_offset_m": math.hypot(*bottle_xy) if is_bottle else None,
        "bottle_drop_m": v["bottle_drop_m"] if is_bottle else None,
        "push_force_n": v["push_force_n"] if is_push else None,
        "push_duration_s": v["push_duration_s"] if is_push else None,
        "push_t_s": 0.6 + v["push_t_frac"] * window if is_push else None,
        "push_face": face if is_push else None,
        "push_point_m": point.tolist() if is_push else None,
        "push_angle_deg": v["push_angle_deg"] if is_push else None,
        "push_direction": direction.tolist() if is_push else None,
        "box": box_name, "believed_size_m": list(size), "box_size_m": plant_size,
        "believed_mass_kg": mass, "box_mass_kg": mass * v["box_mass_scale"],
        "mass_error": v["box_mass_scale"] - 1.0,
        "friction_table": mu_table * v["friction_table_scale"],
        "friction_table_error": v["friction_table_scale"] - 1.0,
        "friction_hand": mu_hand * v["friction_hand_scale"],
        "friction_hand_error": v["friction_hand_scale"] - 1.0,
        "size_error_mm": 1000 * max(abs(v[k]) for k in ("box_dx_m", "box_dy_m", "box_dz_m")),
        "com_offset_m": [v["com_dx_m"], v["com_dy_m"], v["com_dz_m"]],
        "com_offset_mm": 1000 * math.sqrt(v["com_dx_m"]**2 + v["com_dy_m"]**2
                                          + v["com_dz_m"]**2),
        **{name: v[name] for name in SENSOR_GROUPS},
        "steps": steps, "start_yaw_deg": v["start_yaw_deg"], "sim_seed": sim_seed}
    overrides: dict[str, Any] = {
        "disturbance.bottle.mass": draw["bottle_mass_kg"] or 0.0,
        "disturbance.bottle.t": 0.6 + v["bottle_t_frac"] * window,
        "disturbance.bottle.position": bottle_xy,
        "disturbance.bottle.drop": v["bottle_drop_m"],
        "disturbance.push.force": draw["push_force_n"] or 0.0,
        "disturbance.push.duration": v["push_duration_s"],
        "disturbance.push.t": 0.6 + v["push_t_frac"] * window,
        "disturbance.push.point": point.tolist(),
        "disturbance.push.direction": direction.tolist(),
        "box.size": plant_size, "box.mass": draw["box_mass_kg"],
        "box.com_offset": draw["com_offset_m"],
        "friction.table": draw["friction_table"], "friction.hand": draw["friction_hand"],
        "model.box.size": list(size), "model.box.mass": mass,
        "model.friction.table": mu_table, "model.friction.hand": mu_hand,
        "walk.steps": steps, "box.initial_yaw_deg": v["start_yaw_deg"], "sim.seed": sim_seed}
    for scale, keys in SENSOR_GROUPS.items():
        for key in keys:
            overrides[key] = float(nominal[key]) * v[scale]
    return {"draw": draw, "overrides": overrides}
