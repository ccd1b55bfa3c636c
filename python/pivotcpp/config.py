"""Scenario configuration: TOML layers checked against one schema.

    cfg = load_config()                                        # the paper's defaults
    cfg = load_config("my.toml", ["box.size=[0.5,0.35,0.25]", "walk.policy=qs"])
    cfg["box.size"]      -> (0.5, 0.35, 0.25)
    cfg.section("mpc")   -> {"horizon": 10, "period_s": 0.02, ...}
    cfg.as_dict()        -> the resolved nested dict (JSON-ready; what result.json stores)

Layers, the later one wins: the packaged ``configs/paper.toml`` (it sets every key: the paper's
numbers live there and nowhere else), packaged overlays named by a scenario (``configs/sim.toml``),
the user's ``--config`` file, then each ``--set dotted.key=value`` in order. Each layer is checked
against ``SCHEMA`` as it is read and the merged result against the cross-key rules, so an unknown
key, a wrong type, a value out of range, a TOML syntax error or an inconsistent pair raises one
``ConfigError`` whose one-line message names the source, the key and what is allowed.

``python -m pivotcpp.config`` prints the key table of docs/configuration.md.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import re
import sys
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

__all__ = ["SCHEMA", "Config", "ConfigError", "Key", "load_config", "parse_override",
           "schema_markdown"]


class ConfigError(ValueError):
    """A configuration the schema rejects; the message is one line naming the key."""


@dataclasses.dataclass(frozen=True)
class Key:
    """One configuration key: its kind, its allowed values and a one-line description.

    kind: "float", "int", "bool", "str", "vec2", "vec3" (lists of numbers; the bounds apply to
    each element) or "schedule" (a list of tables, see graph.schedule). Bounds: gt/ge/lt/le.
    """

    kind: str
    doc: str
    unit: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple = ()
    optional: bool = False  # may be left unset (None): no default exists

    def allowed(self) -> str:
        """What the key accepts, in words: "a number > 0", "one of 'ds', 'qs', 'graph'"."""
        if self.choices:
            return "one of " + ", ".join(json.dumps(c) for c in self.choices)
        noun = {"float": "a number", "int": "an integer", "bool": "true or false",
                "str": "a string", "vec2": "a list of 2 numbers", "vec3": "a list of 3 numbers",
                "schedule": "a list of tables {from_step = N, alpha_g/beta_g/gamma_g = w}"}[
            self.kind]
        bounds = self._bounds()
        if bounds:
            noun += (", each " if self.kind.startswith("vec") else " ") + bounds
        return noun

    def _bounds(self) -> str:
        parts = [f"{op} {v:g}" for op, v in
                 ((">", self.gt), (">=", self.ge), ("<", self.lt), ("<=", self.le))
                 if v is not None]
        return " and ".join(parts)

    def in_range(self, x: float) -> bool:
        return ((self.gt is None or x > self.gt) and (self.ge is None or x >= self.ge)
                and (self.lt is None or x < self.lt) and (self.le is None or x <= self.le))


_POLICIES = ("ds", "qs", "graph")
_WEIGHT = Key("float", "", ge=0.0)

# Every key the project reads. Defaults are in configs/paper.toml (one source of the numbers).
SCHEMA: dict[str, Key] = {
    # The box walks along its body +x; the hind edge (at -x) has width size[1].
    "box.size": Key("vec3", "edge lengths x (walking direction), y (hind-edge width), z", "m",
                    gt=0.0),
    "box.mass": Key("float", "mass; the inertia is the solid box's", "kg", gt=0.0),
    "box.initial_position": Key("vec2", "world x, y of the box's centre at the start", "m"),
    "box.initial_yaw_deg": Key("float", "yaw of the box at the start", "deg", ge=-180.0,
                               le=180.0),
    "table.height": Key("float", "height of the table top above the floor (z of the top)", "m",
                        gt=0.0),
    "table.size": Key("vec2", "x, y extent of the table top", "m", gt=0.0),
    "table.center": Key("vec2", "world x, y of the table top's centre", "m"),
    "friction.table": Key("float", "box-table friction coefficient", gt=0.0, le=2.0),
    "friction.hand": Key("float", "ball-box friction coefficient (grip needs >= 0.8 or a "
                         "25-30 N squeeze: TRAPS.md)", gt=0.0, le=2.0),
    "hands.ball_radius": Key("float", "radius of each ball end effector", "m", gt=0.0),
    "hands.contact_ahead": Key("float", "body x of the hand contacts, ahead of the centre "
                               "(away from the hind edge: TRAPS.md)", "m", gt=0.0),
    "hands.min_squeeze_n": Key("float", "minimum force each ball presses along the face "
                               "normal", "N", ge=0.0),
    "gait.step_length": Key("float", "distance the swinging hind foot travels along the "
                            "walking direction per step (about w sin(theta))", "m", gt=0.0),
    "gait.pitch_ds_deg": Key("float", "DS key pose: front lifted about the hind edge by this",
                             "deg", gt=0.0, lt=45.0),
    "gait.pitch_ss_deg": Key("float", "SS key pose: front lifted by this", "deg", gt=0.0,
                             lt=45.0),
    "gait.roll_ss_deg": Key("float", "SS key pose: the free hind foot lifted by this roll",
                            "deg", gt=0.0, lt=45.0),
    "graph.alpha_g": dataclasses.replace(_WEIGHT, doc="weight of J_s (pose change along the "
                                                      "path) in J_path"),
    "graph.beta_g": dataclasses.replace(_WEIGHT, doc="weight of J_t (time along the path)"),
    "graph.gamma_g": dataclasses.replace(_WEIGHT, doc="weight of J_dst (disturbance cost)"),
    "graph.delta_ds": Key("float", "J_dst of a DS path after a disturbance", gt=0.0),
    "graph.delta_qs": Key("float", "J_dst of a QS path after a disturbance", ge=0.0),
    "graph.path_edges": Key("int", "edges n in a candidate path (the paper: 4)", ge=1, le=16),
    "graph.rest_s": Key("float", "duration of REST -> SS (start) and of the last edge -> REST "
                        "(end)", "s", gt=0.0),
    "graph.ds_swing_s": Key("float", "duration of SS -> DS (yaw swing, land on the hind edge)",
                            "s", gt=0.0),
    "graph.ds_lift_s": Key("float", "duration of DS -> SS (lift the other foot)", "s", gt=0.0),
    "graph.qs_swing_s": Key("float", "duration of SS -> QS (yaw swing, land on the face)", "s",
                            gt=0.0),
    "graph.qs_lift_s": Key("float", "duration of QS -> SS (lift front and foot)", "s", gt=0.0),
    "graph.schedule": Key("schedule", "J_path weights from a step on (from_step counts from 0); "
                          "empty: alpha_g, beta_g, gamma_g throughout"),
    "disturbance.euler_thr_deg": Key("float", "an Euler-angle jump between samples of at least "
                                     "this is a disturbance", "deg", gt=0.0),
    "disturbance.start_delay_s": Key("float", "detections are ignored for this long after the "
                                     "walk starts (the hands' first squeeze)", "s", ge=0.0),
    "disturbance.force_thr_n": Key("float", "a hand-force jump between samples of at least "
                                   "this is a disturbance", "N", gt=0.0),
    "disturbance.hold": Key("bool", "the switching controller stops where it is on the first "
                            "detection and waits (the paper's Sec. IV-C), then runs the edge on"),
    "disturbance.hold_min_s": Key("float", "a hold lasts at least this", "s", ge=0.0),
    "disturbance.hold_max_s": Key("float", "a hold lasts at most this (sensing: it ends earlier "
                                  "once the force residuals are back under half their "
                                  "thresholds)", "s", ge=0.0),
    "disturbance.bottle_mass": Key("float", "plant: mass of a bottle set on the box's top at "
                                   "disturbance.bottle_t; 0: no bottle", "kg", ge=0.0),
    "disturbance.bottle_t": Key("float", "plant: when the bottle appears (plant time, from the "
                                "start of the walk)", "s", ge=0.0),
    "disturbance.bottle_position": Key("vec2", "plant: where the bottle stands, box body x, y "
                                       "on the top (0, 0: the top's centre)", "m"),
    "disturbance.bottle_radius": Key("float", "plant: radius of the bottle (a solid cylinder)",
                                     "m", gt=0.0),
    "disturbance.bottle_height": Key("float", "plant: height of the bottle (it tips at a tilt "
                                     "of atan(2 radius / height))", "m", gt=0.0),
    "disturbance.bottle_friction": Key("float", "plant: bottle-box friction coefficient (it "
                                       "slides at a tilt of atan(friction))", gt=0.0, le=2.0),
    "disturbance.bottle_drop": Key("float", "plant: the bottle appears this far above the top "
                                   "and lands by physics", "m", ge=0.0, le=0.05),
    "disturbance.push_force": Key("float", "plant: magnitude of a push on the box from "
                                  "disturbance.push_t; 0: no push", "N", ge=0.0),
    "disturbance.push_direction": Key("vec3", "plant: direction of the push, world (normalised;"
                                      " not all zero)"),
    "disturbance.push_t": Key("float", "plant: when the push starts (plant time)", "s",
                              ge=0.0),
    "disturbance.push_duration": Key("float", "plant: how long the push lasts (every physics "
                                     "step)", "s", gt=0.0),
    "disturbance.push_point": Key("vec3", "plant: where the push acts, box body frame (0: the "
                                  "centre of mass)", "m"),
    "camera.rate_hz": Key("float", "frame rate of the plant's cameras (frames at multiples of "
                          "1/rate)", "1/s", gt=0.0, le=240.0),
    "camera.width": Key("int", "camera image width", "px", ge=16, le=4096),
    "camera.height": Key("int", "camera image height", "px", ge=16, le=4096),
    "camera.fov_deg": Key("float", "vertical field of view of the cameras", "deg", gt=0.0,
                          lt=180.0),
    "camera.side": Key("str", "side of the box (at its start pose) the three cameras stand on; "
                       "front: its +x, the walking direction",
                       choices=("front", "back", "left", "right")),
    "camera.distance": Key("float", "horizontal distance of the centre camera from the box's "
                           "start", "m", gt=0.0),
    "camera.side_offset": Key("vec2", "the two side cameras: out along the side's normal and "
                              "across it, from the box's start", "m"),
    "camera.elevation": Key("float", "height of the cameras above the table top", "m"),
    "camera.target_height": Key("float", "height of the cameras' look-at point (above the box's "
                                "start) over the table top", "m"),
    "mpc.horizon": Key("int", "prediction steps n_p", ge=1, le=200),
    "mpc.period_s": Key("float", "prediction period T", "s", gt=0.0),
    "mpc.alpha": Key("float", "weight of the state error (the paper's alpha)", gt=0.0),
    "mpc.beta": Key("float", "weight of the hand forces (the paper's beta)", "1/N^2", ge=0.0),
    "mpc.f_max": Key("float", "upper bound of each hand's normal force", "N", gt=0.0),
    "mpc.no_slip_friction_fraction": Key("float", "share of friction.table the no-slip rows "
                                         "may use (margin for model error)", gt=0.0, le=1.0),
    "mpc.no_slip": Key("bool", "constrain the pivot's ground reaction to the friction "
                       "pyramid"),
    "walk.steps": Key("int", "steps to walk (ignored when walk.distance is set)", ge=1,
                      le=100),
    "walk.distance": Key("float", "target advance of the box's centre along its walking "
                         "direction; unset: walk.steps decides", "m", gt=0.0, optional=True),
    "walk.policy": Key("str", "gait: DS only, QS only, or chosen by the graph",
                       choices=_POLICIES),
    "walk.timeout_s": Key("float", "simulated time after which a walk fails", "s", gt=0.0),
    "success.position_tol_m": Key("float", "final box position error for success", "m",
                                  gt=0.0),
    "success.yaw_tol_deg": Key("float", "final yaw error for success", "deg", gt=0.0),
    "success.support_slip_tol_m": Key("float", "largest slip of a support foot for success",
                                      "m", gt=0.0),
    "success.step_length_tol_m": Key("float", "each step's advance_m within gait.step_length "
                                     "+- this", "m", gt=0.0),
    "success.tip_over_deg": Key("float", "a tilt (roll or pitch) beyond this is a tip-over",
                                "deg", gt=0.0, le=90.0),
    "impedance.mass": Key("float", "M of the hands' impedance along the face (each axis); 0: "
                          "first order", "kg", ge=0.0),
    "impedance.damping": Key("float", "D of the hands' impedance along the face", "N s/m",
                             gt=0.0),
    "impedance.stiffness": Key("float", "K of the hands' impedance along the face", "N/m",
                               ge=0.0),
    "impedance.max_offset_m": Key("float", "largest compliance offset of a hand", "m", gt=0.0),
    "arms.position_gain": Key("float", "sda5f: hand position feedback along the face", "1/s",
                              gt=0.0),
    "arms.normal_damping": Key("float", "sda5f: admittance D along the normal (force loop; "
                               "stable while sda5f.contact_stiffness * period / D < 1)",
                               "N s/m", gt=0.0),
    "arms.orientation_gain": Key("float", "sda5f: hand orientation feedback (the ball turns "
                                 "with the box)", "1/s", gt=0.0),
    "arms.velocity_limit_fraction": Key("float", "sda5f: share of the URDF's joint velocity "
                                        "limits the arm layer may command", gt=0.0, le=1.0),
    "sda5f.urdf": Key("str", "robot URDF; empty: the packaged urdf/sda5f.urdf"),
    "sda5f.base_position": Key("vec3", "world position of the robot's base_link", "m"),
    "sda5f.base_yaw_deg": Key("float", "yaw of the robot (180: facing -x, the box walks "
                              "towards it)", "deg", ge=-180.0, le=180.0),
    "sda5f.approach_yaw_deg": Key("float", "grasp: approach turned about the box's z towards "
                                  "its +x", "deg", ge=-90.0, le=90.0),
    "sda5f.approach_pitch_deg": Key("float", "grasp: approach tilted to come from above", "deg",
                                    ge=-90.0, le=90.0),
    "sda5f.approach_roll_deg": Key("float", "grasp: flange turned about the approach", "deg",
                                   ge=-360.0, le=360.0),
    "sda5f.contact_stiffness": Key("float", "ball contact stiffness (a rubber ball)", "N/m",
                                   gt=0.0),
    "sda5f.contact_damping": Key("float", "ball contact damping", "N s/m", gt=0.0),
    "sda5f.effort_scale": Key("float", "motor force limits = URDF effort x this", gt=0.0),
    "exp2.sweep_max_kg": Key("float", "exp2's sweep: bottle masses from 0 up to this", "kg",
                             ge=0.0),
    "exp2.sweep_step_kg": Key("float", "exp2's sweep step; 0: no sweep (Table 2 only)", "kg",
                              ge=0.0),
    "sensing.enabled": Key("bool", "the controller sees no ground truth: the box's state from "
                           "the cameras (AprilTags), the hands' kinematics and wrist forces"),
    "sensing.vision_latency_s": Key("float", "delay from a camera frame to its estimate "
                                    "reaching the controller (modelled in lockstep)", "s",
                                    ge=0.0),
    "sensing.vision_max_age_s": Key("float", "an estimate older than this is not used (the "
                                    "hands carry the state on)", "s", gt=0.0),
    "sensing.omega_filter_s": Key("float", "time constant of the angular-rate filter", "s",
                                  ge=0.0),
    "sensing.force_filter_s": Key("float", "time constant of the force-residual filter", "s",
                                  ge=0.0),
    "sensing.innovation_thr_deg": Key("float", "a camera sample turned this far from what the "
                                      "hands predict is a disturbance (vision)", "deg", gt=0.0),
    "sensing.force_residual_thr_n": Key("float", "|sum of measured minus commanded vertical "
                                        "hand forces| (filtered) from this is a disturbance "
                                        "(force)", "N", gt=0.0),
    "sensing.force_difference_thr_n": Key("float", "|difference of the two hands' measured "
                                          "minus commanded vertical forces| (filtered) from "
                                          "this is a disturbance (force): a push off the hands' "
                                          "midline that the table carries", "N", gt=0.0),
    "sensing.load_adapt_s": Key("float", "after a force detection the unexpected load is learnt "
                                "into the hands' vertical feedforward with this time constant "
                                "(0: off)", "s", ge=0.0),
    "realtime.period_s": Key("float", "--realtime: the controller thread's period (the plant "
                             "still steps every sim.control_period_s)", "s", gt=0.0, le=0.1),
    # issue 6: what the wire between plant and controller does (pivotcpp.experiments.faults)
    "noise.force_std_n": Key("float", "Gaussian noise on each wrist-force component the "
                             "controller sees", "N", ge=0.0),
    "noise.image_std": Key("float", "Gaussian noise added to each camera image's pixels "
                           "(needs sensing.enabled)", "gray levels", ge=0.0, le=128.0),
    "fault.camera_dropout_t": Key("float", "no camera frames from this plant time (needs "
                                  "sensing.enabled); unset: none", "s", ge=0.0, optional=True),
    "fault.camera_dropout_s": Key("float", "how long the cameras stay dark", "s", gt=0.0),
    "fault.occluded_face": Key("str", "the box face whose tag is painted over in every image "
                               "(needs sensing.enabled); unset: none",
                               choices=("+x", "-x", "+y", "-y", "+z", "-z"), optional=True),
    "fault.occlusion_t": Key("float", "when the occlusion begins (plant time)", "s", ge=0.0),
    "fault.occlusion_s": Key("float", "how long the occlusion lasts", "s", gt=0.0),
    "fault.force_hand": Key("int", "the wrist sensor (hand 1 or 2) that spikes and drifts",
                            ge=1, le=2),
    "fault.force_spike_t": Key("float", "a force spike on fault.force_hand from this plant "
                               "time; unset: none", "s", ge=0.0, optional=True),
    "fault.force_spike_n": Key("vec3", "the spike, added to the measured force (world)", "N"),
    "fault.force_spike_s": Key("float", "how long the spike lasts (0.01: one sample)", "s",
                               gt=0.0),
    "fault.force_offset_t": Key("float", "a constant force offset on fault.force_hand from "
                                "this plant time on; unset: none", "s", ge=0.0, optional=True),
    "fault.force_offset_n": Key("vec3", "the offset, added to the measured force (world)", "N"),
    "fault.nan_t": Key("float", "NaN in fault.nan_sensor from this plant time; unset: none",
                       "s", ge=0.0, optional=True),
    "fault.nan_s": Key("float", "how long the sensor reads NaN", "s", gt=0.0),
    "fault.nan_sensor": Key("str", "the sensor that reads NaN",
                            choices=("hand1_force", "hand2_force", "hand1_position",
                                     "hand2_position", "hand1_velocity", "hand2_velocity",
                                     "box_quaternion")),
    "fault.qp_t": Key("float", "the controller's QP fails from this plant time; unset: never",
                      "s", ge=0.0, optional=True),
    "fault.qp_s": Key("float", "how long the QP fails", "s", gt=0.0),
    "fault.qp_kind": Key("str", "how: capped at fault.qp_max_iterations iterations, or its "
                         "answer discarded as infeasible",
                         choices=("max_iterations", "infeasible")),
    "fault.qp_max_iterations": Key("int", "the iteration cap while fault.qp_kind = "
                                   "\"max_iterations\"", ge=1, le=100000),
    "fault.overrun_t": Key("float", "--realtime: from this plant time, fault.overrun_ticks "
                           "ticks of the controller thread overrun; unset: none", "s", ge=0.0,
                           optional=True),
    "fault.overrun_extra_s": Key("float", "how long each overrunning tick busy-waits", "s",
                                 gt=0.0, le=1.0),
    "fault.overrun_ticks": Key("int", "how many ticks overrun", ge=1, le=100000),
    "sim.dt": Key("float", "physics step", "s", gt=0.0, le=0.01),
    "sim.control_period_s": Key("float", "controller tick period (a multiple of sim.dt)", "s",
                                gt=0.0),
    "sim.seed": Key("int", "seed of every random choice in a run", ge=0),
    "sim.gui": Key("bool", "open PyBullet's GUI (set by --gui)"),
    "video.fps": Key("float", "frame rate of --video", "1/s", gt=0.0, le=120.0),
    "video.width": Key("int", "frame width of --video", "px", ge=16, le=4096),
    "video.height": Key("int", "frame height of --video", "px", ge=16, le=4096),
}

# The disturbances' keys may also be written a level deeper, as the issue names them:
# disturbance.bottle.mass = disturbance.bottle_mass, [disturbance.push] force = ... .
ALIASES: dict[str, str] = {
    key.replace(f"disturbance.{kind}_", f"disturbance.{kind}.", 1): key
    for key in SCHEMA for kind in ("bottle", "push") if key.startswith(f"disturbance.{kind}_")}

_SCHEDULE_WEIGHTS = ("alpha_g", "beta_g", "gamma_g")
_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)+$")


def _show(value: Any, depth: int = 0) -> str:
    """A value as TOML spells it: strings quoted, lists in brackets, true/false."""
    if depth == 8 and isinstance(value, (tuple, list, Mapping)):
        return "..."  # deep nesting (tomllib builds a.b.c... = 1 without limit): not recursed into
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_show(v, depth + 1) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_show(v, depth + 1)}" for k, v in value.items()) + "}"
    if isinstance(value, float):
        return repr(value)
    return json.dumps(value, default=str)  # TOML dates and times print as text


def _kind_of(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a table"}.get(type(value), type(value).__name__)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _finite(x: int | float) -> bool:
    """math.isfinite that is False, not OverflowError, for an int beyond the float range."""
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def _check_value(key: str, spec: Key, value: Any) -> Any:
    """The value converted to its stored form, or ConfigError naming the key."""

    def bad(got: Any = value) -> ConfigError:
        return ConfigError(f"{key} must be {spec.allowed()}{_unit(spec)}, got {_show(got)}"
                           + ("" if _number(got) or isinstance(got, list)
                              else f" ({_kind_of(got)})"))

    if spec.kind == "float":
        if not _number(value):
            raise bad()
        if not _finite(value) or not spec.in_range(value):
            raise bad()
        return float(value)
    if spec.kind == "int":
        if not isinstance(value, int) or isinstance(value, bool) or not spec.in_range(value):
            raise bad()
        return value
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise bad()
        return value
    if spec.kind == "str":
        if not isinstance(value, str) or (spec.choices and value not in spec.choices):
            raise bad()
        return value
    if spec.kind in ("vec2", "vec3"):
        n = int(spec.kind[-1])
        if not isinstance(value, list) or len(value) != n:
            raise bad()
        for x in value:
            if not _number(x) or not _finite(x) or not spec.in_range(x):
                raise bad()
        return tuple(float(x) for x in value)
    if spec.kind == "schedule":
        return _check_schedule(key, spec, value)
    raise AssertionError(f"unknown kind {spec.kind}")  # a bug in SCHEMA


def _check_schedule(key: str, spec: Key, value: Any) -> tuple:
    if not isinstance(value, list):
        raise ConfigError(f"{key} must be {spec.allowed()}, got {_show(value)}")
    entries, last = [], -1
    for i, entry in enumerate(value):
        where = f"{key}[{i}]"
        if not isinstance(entry, dict):
            raise ConfigError(f"{where} must be a table {{from_step = N, ...}}, got "
                              f"{_show(entry)}")
        unknown = sorted(set(entry) - {"from_step", *_SCHEDULE_WEIGHTS})
        if unknown:
            raise ConfigError(f"unknown key '{where}.{unknown[0]}' (allowed: from_step, "
                              + ", ".join(_SCHEDULE_WEIGHTS) + ")")
        step = entry.get("from_step")
        if not isinstance(step, int) or isinstance(step, bool) or step < 0:
            raise ConfigError(f"{where}.from_step must be an integer >= 0, got "
                              f"{_show(step) if step is not None else 'nothing'}")
        if step <= last:
            raise ConfigError(f"{where}.from_step = {step} must be > the previous entry's "
                              f"{last} (entries in increasing from_step)")
        last = step
        weights = {name: _check_value(f"{where}.{name}", _WEIGHT, entry[name])
                   for name in _SCHEDULE_WEIGHTS if name in entry}
        entries.append(MappingProxyType({"from_step": step, **weights}))
    return tuple(entries)


def _unit(spec: Key) -> str:
    return f" ({spec.unit})" if spec.unit else ""


def _sections() -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for key in SCHEMA:
        section, _, rest = key.partition(".")
        out.setdefault(section, []).append(rest)
    return out


def _unknown(path: str) -> ConfigError:
    sections = _sections()
    section, _, rest = path.partition(".")
    if section not in sections:
        near = difflib.get_close_matches(section, sections, n=1)
        hint = f"did you mean '{near[0]}'? " if near else ""
        what = "key" if rest else "section"
        return ConfigError(f"unknown {what} '{path}' ({hint}sections: {', '.join(sections)})")
    near = difflib.get_close_matches(rest, sections[section], n=1)
    hint = f"did you mean '{section}.{near[0]}'? " if near else ""
    return ConfigError(f"unknown key '{path}' ({hint}{section} has: "
                       f"{', '.join(sorted(sections[section]))})")


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables → {dotted key: value}, stopping at schema keys; unknown keys raise."""
    flat: dict[str, Any] = {}
    for name, value in table.items():
        path = f"{prefix}{name}"
        path = ALIASES.get(path, path)
        if path in SCHEMA:
            flat[path] = value
        elif any(k.startswith(path + ".") for k in (*SCHEMA, *ALIASES)):
            if not isinstance(value, dict):
                raise ConfigError(f"{path} must be a table ([{path}] with its keys), got "
                                  f"{_show(value)}")
            flat.update(_flatten(value, path + "."))
        else:
            raise _unknown(path)
    return flat


def _check_layer(flat: Mapping[str, Any]) -> dict[str, Any]:
    return {key: _check_value(key, SCHEMA[key], value) for key, value in flat.items()}


def _cross_check(values: Mapping[str, Any]) -> None:
    """Rules between keys; each message names both keys and the reason."""
    size = values["box.size"]
    rules = [
        (values["gait.step_length"] < size[1],
         f"gait.step_length = {_show(values['gait.step_length'])} must be < box.size[1] = "
         f"{_show(size[1])} (a step is w sin(theta) with w the hind edge's width)"),
        (values["hands.contact_ahead"] < size[0] / 2,
         f"hands.contact_ahead = {_show(values['hands.contact_ahead'])} must be < box.size[0]/2"
         f" = {_show(size[0] / 2)} (the contacts are on the side faces)"),
        (values["hands.ball_radius"] < size[2] / 2,
         f"hands.ball_radius = {_show(values['hands.ball_radius'])} must be < box.size[2]/2 = "
         f"{_show(size[2] / 2)} (the balls press at mid-height and must clear the table)"),
        (values["hands.min_squeeze_n"] < values["mpc.f_max"],
         f"hands.min_squeeze_n = {_show(values['hands.min_squeeze_n'])} must be < mpc.f_max = "
         f"{_show(values['mpc.f_max'])} (the normal force lies between them)"),
        (values["graph.delta_ds"] > values["graph.delta_qs"],
         f"graph.delta_ds = {_show(values['graph.delta_ds'])} must be > graph.delta_qs = "
         f"{_show(values['graph.delta_qs'])} (a disturbance hurts DS more: the paper)"),
        (values["disturbance.hold_max_s"] >= values["disturbance.hold_min_s"],
         f"disturbance.hold_max_s = {_show(values['disturbance.hold_max_s'])} must be >= "
         f"disturbance.hold_min_s = {_show(values['disturbance.hold_min_s'])}"),
        (values["graph.ds_swing_s"] < values["graph.qs_swing_s"],
         f"graph.ds_swing_s = {_show(values['graph.ds_swing_s'])} must be < graph.qs_swing_s = "
         f"{_show(values['graph.qs_swing_s'])} (DS is the fast mode)"),
        (values["graph.ds_lift_s"] < values["graph.qs_lift_s"],
         f"graph.ds_lift_s = {_show(values['graph.ds_lift_s'])} must be < graph.qs_lift_s = "
         f"{_show(values['graph.qs_lift_s'])} (DS is the fast mode)"),
        (values["success.step_length_tol_m"] < values["gait.step_length"],
         f"success.step_length_tol_m = {_show(values['success.step_length_tol_m'])} must be < "
         f"gait.step_length = {_show(values['gait.step_length'])}"),
    ]
    centre, half = values["table.center"], [s / 2 for s in values["table.size"]]
    start = values["box.initial_position"]
    rules.append((all(abs(start[i] - centre[i]) < half[i] for i in range(2)),
                  f"box.initial_position = {_show(start)} must be on the table top (table.center"
                  f" = {_show(centre)} +- table.size/2 = {_show(half)})"))
    dt, period = values["sim.dt"], values["sim.control_period_s"]
    ratio = period / dt
    rules.append((math.isfinite(ratio) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6,
                  f"sim.control_period_s = {_show(period)} must be a whole multiple of sim.dt = "
                  f"{_show(dt)} (the plant steps whole physics steps per tick)"))
    for ok, message in rules:
        if not ok:
            raise ConfigError(message)


def _freeze(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, dict):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    return value


def _thaw(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items()}
    return value


class Config(Mapping):
    """A resolved, validated, immutable configuration: every key of SCHEMA has a value.

    A read-only mapping from dotted key to value (vectors as tuples, walk.distance None when
    unset); ``as_dict()`` gives the nested plain dict, ``with_overrides()`` a new Config.
    """

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]):
        for key in values:
            if key not in SCHEMA:
                raise _unknown(key)
        given = {k: _thaw(v) for k, v in values.items() if v is not None}
        missing = [k for k in SCHEMA if k not in given and not SCHEMA[k].optional]
        if missing:
            raise ConfigError(f"{missing[0]} has no value (every key needs one; "
                              f"configs/paper.toml sets them all)")
        checked = _check_layer(given)
        resolved = {k: _freeze(checked.get(k)) for k in SCHEMA}
        _cross_check(resolved)
        object.__setattr__(self, "_values", MappingProxyType(resolved))

    def __setattr__(self, name, value):
        raise AttributeError("Config is immutable: use with_overrides()")

    def __getitem__(self, key: str) -> Any:
        return self._values[ALIASES.get(key, key)]  # KeyError for unknown keys, as a Mapping

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"Config({dict(self._values)!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Config) and dict(self._values) == dict(other._values)

    def __hash__(self):
        return hash(json.dumps(self.as_dict(), sort_keys=True))

    def as_dict(self) -> dict[str, Any]:
        """The nested plain dict ({"box": {"size": [0.6, 0.4, 0.2], ...}, ...})."""
        nested: dict[str, Any] = {}
        for key, value in self._values.items():
            *parents, leaf = key.split(".")
            node = nested
            for p in parents:
                node = node.setdefault(p, {})
            node[leaf] = _thaw(value)
        return nested

    def section(self, name: str) -> dict[str, Any]:
        """One top-level table as a plain dict: ``cfg.section("mpc")["horizon"]``."""
        if name not in _sections():
            raise KeyError(f"no section {name!r} (sections: {', '.join(_sections())})")
        return self.as_dict()[name]

    def with_overrides(self, overrides: Iterable[str], source: str = "--set") -> Config:
        """A new Config with "dotted.key=value" strings applied in order."""
        merged = {k: _thaw(v) for k, v in self._values.items()}
        for text in overrides:
            merged.update(_with_source(source, text, lambda t=text: _override_layer(t)))
        return _with_source("config", "", lambda: Config(merged))

    def replace(self, values: Mapping[str, Any]) -> Config:
        """A new Config with these {dotted key: value} pairs (checked like a file's)."""
        values = {ALIASES.get(k, k): v for k, v in values.items()}
        for key in values:
            if key not in SCHEMA:
                raise _unknown(key)
        merged = {k: _thaw(v) for k, v in self._values.items()}
        merged.update(_check_layer({k: _thaw(v) for k, v in values.items()}))
        return _with_source("config", "", lambda: Config(merged))


def _with_source(source: str, text: str, fn):
    """Runs fn, prefixing a ConfigError's message with where the value came from."""
    try:
        return fn()
    except ConfigError as exc:
        where = f"{source} {text}".strip() if text else source
        raise ConfigError(f"{where}: {exc}") from None


# What tomllib.loads raises for text it refuses: TOMLDecodeError, but also a plain ValueError for an
# integer of more than 4300 digits (Python's int-from-str limit) and RecursionError for arrays or
# inline tables nested past the interpreter's recursion limit.
_TOML_ERRORS = (ValueError, RecursionError)


def _toml_reason(exc: Exception) -> str:
    return "nested too deeply" if isinstance(exc, RecursionError) else str(exc)


def parse_override(text: str) -> tuple[str, Any]:
    """"dotted.key=value" → (key, value). The value is parsed as TOML (``[0.5, 0.35, 0.25]``,
    ``"qs"``, ``2``, ``true``); a bare word that is not TOML (``qs``) is taken as a string."""
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not _KEY_RE.match(key):
        raise ConfigError("expected dotted.key=value (e.g. box.mass=2.0)")
    if not raw:
        raise ConfigError(f"{key}: no value after '='")
    try:
        return key, tomllib.loads(f"v = {raw}")["v"]
    except _TOML_ERRORS as exc:
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", raw):
            return key, raw  # a bare word: the string fallback
        spec = SCHEMA.get(ALIASES.get(key, key))
        hint = (f"; a string with other characters than letters, digits, _ and - needs quotes: "
                f"{key}='\"{raw}\"'" if spec is not None and spec.kind == "str" else "")
        message = f"{key}: '{raw}' is not a TOML value ({_toml_reason(exc)}){hint}"
        raise ConfigError(message) from None


def _override_layer(text: str) -> dict[str, Any]:
    key, value = parse_override(text)
    key = ALIASES.get(key, key)
    if key not in SCHEMA:
        # A sub-key of a schedule entry is not settable alone: name the whole key.
        raise _unknown(key)
    return _check_layer({key: value})


def _read_toml(text: str, source: str) -> dict[str, Any]:
    try:
        table = tomllib.loads(text)
    except _TOML_ERRORS as exc:
        raise ConfigError(f"{source}: TOML syntax error: {_toml_reason(exc)}") from None
    return _with_source(source, "", lambda: _check_layer(_flatten(table)))


def _packaged(name: str) -> tuple[str, str]:
    resource = resources.files("pivotcpp") / "configs" / f"{name}.toml"
    try:
        return resource.read_text(encoding="utf-8"), f"configs/{name}.toml"
    except FileNotFoundError:
        names = sorted(p.name[:-5] for p in (resources.files("pivotcpp") / "configs").iterdir()
                       if p.name.endswith(".toml"))
        raise ConfigError(f"no packaged config '{name}' (have: {', '.join(names)})") from None


def packaged_configs() -> list[str]:
    """Names of the packaged TOML files (paper, sim, exp1, ...)."""
    return sorted(p.name[:-5] for p in (resources.files("pivotcpp") / "configs").iterdir()
                  if p.name.endswith(".toml"))


def load_config(path: str | Path | None = None, overrides: Iterable[str] = (), *,
                overlays: Iterable[str] = ()) -> Config:
    """The resolved configuration: paper.toml, then each packaged overlay (by name, e.g.
    "sim"), then the file at ``path``, then each "dotted.key=value" override.

    Raises ConfigError (a ValueError) with a one-line message naming the source and the key.
    """
    if isinstance(overrides, str):
        raise TypeError("overrides is a list of 'dotted.key=value' strings, not one string")
    values = _read_toml(*_packaged("paper"))
    for name in overlays:
        values.update(_read_toml(*_packaged(name)))
    if path is not None:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"--config {path}: cannot read it ({exc.strerror})") from None
        except UnicodeDecodeError:
            raise ConfigError(f"--config {path}: not a UTF-8 text file") from None
        values.update(_read_toml(text, str(path)))
    for text in overrides:
        values.update(_with_source("--set", text, lambda t=text: _override_layer(t)))
    values = {k: _thaw(v) for k, v in values.items()}
    return _with_source("config", "", lambda: Config(values))


def schema_markdown() -> str:
    """The key table of docs/configuration.md, defaults from configs/paper.toml."""
    defaults = load_config()
    lines = ["| key | default | allowed | meaning |", "|---|---|---|---|"]
    for key, spec in SCHEMA.items():
        value = defaults[key]
        shown = "unset" if value is None else ("[]" if value == () else _show(value))
        allowed = spec.allowed() + _unit(spec)
        lines.append(f"| `{key}` | `{shown}` | {allowed} | {spec.doc} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.stdout.write(schema_markdown() + "\n")
