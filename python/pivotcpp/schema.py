"""The configuration's schema: every key the project reads, its kind, range, unit and meaning
(``SCHEMA``), the rules between keys (``cross_check``), and the spellings of earlier releases
(``DEPRECATED``). The values live in ``configs/paper.toml``; loading and checking them is
``pivotcpp.config``'s. The ranges are at least as tight as what the C++ settings' ``validate()``
accept, so that a value the configuration takes never fails in C++ (tests/python/test_config.py
walks every bound).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["DEPRECATED", "MODEL", "MODEL_KEYS", "MODEL_PREFIX", "SCHEDULE_WEIGHTS", "SCHEMA",
           "WEIGHT", "ConfigDeprecationWarning", "ConfigError", "Key", "cross_check", "show"]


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
SCHEDULE_WEIGHTS = ("alpha_g", "beta_g", "gamma_g")  # what a graph.schedule entry may set
WEIGHT = Key("float", "", ge=0.0)

# Every key the project reads. Defaults are in configs/paper.toml (one source of the numbers).
SCHEMA: dict[str, Key] = {
    # The box walks along its body +x; the hind edge (at -x) has width size[1].
    "box.size": Key("vec3", "edge lengths x (walking direction), y (hind-edge width), z", "m",
                    gt=0.0),
    "box.mass": Key("float", "mass; the inertia is the solid box's", "kg", gt=0.0),
    "box.com_offset": Key("vec3", "the plant's centre of mass from the box's centre, body frame "
                          "(the controller's model has it at the centre; the inertia stays the "
                          "solid box's about it)", "m"),
    "box.initial_position": Key("vec2", "world x, y of the box's centre at the start", "m"),
    "box.initial_yaw_deg": Key("float", "yaw of the box at the start", "deg", ge=-180.0,
                               le=180.0),
    "table.height": Key("float", "height of the table top above the floor (z of the top)", "m",
                        gt=0.0),
    "table.size": Key("vec2", "x, y extent of the table top", "m", gt=0.0),
    "table.center": Key("vec2", "world x, y of the table top's centre", "m"),
    "friction.table": Key("float", "box-table friction coefficient", gt=0.0, le=2.0),
    "friction.hand": Key("float", "ball-box friction coefficient (grip needs >= 0.8 or a "
                         "25-30 N squeeze: docs/traps.md)", gt=0.0, le=2.0),
    "hands.ball_radius": Key("float", "radius of each ball end effector", "m", gt=0.0),
    "hands.contact_ahead": Key("float", "body x of the hand contacts, ahead of the centre "
                               "(away from the hind edge; at 0 the box pitches freely in the "
                               "grip: docs/plant.md)", "m", ge=0.0),
    "hands.min_squeeze_n": Key("float", "minimum force each ball presses along the face "
                               "normal", "N", ge=0.0),
    "hands.normal_hold_band": Key("float", "the controller's normal targets hold the box "
                                  "across the grip beyond this error both hands share (within "
                                  "it: force control along the normal)", "m", ge=0.0),
    "hands.velocity": Key("str", "the hands' feed-forward velocity along the faces: the "
                          "reference's angular velocity about the measured pivot, or the MPC's "
                          "output equation (its predicted motion over the first period; the "
                          "reference's when the QP fails)", choices=("reference", "mpc_output")),
    # The hands plant's ball drive (pivotcpp.sim.hands; docs/plant.md): the plant, not the
    # controller.
    "hands.ball_mass": Key("float", "hands plant: mass of each ball (light: its inertia eats "
                           "the sideways force, docs/traps.md)", "kg", gt=0.0),
    "hands.ball_inertia": Key("float", "hands plant: each ball's inertia about every axis "
                              "(large on purpose: a 3 cm ball's own blows up the orientation "
                              "PD)", "kg m^2", gt=0.0),
    "hands.kp_tangential": Key("float", "hands plant: the balls' PD along the face, stiffness",
                               "N/m", ge=0.0),
    "hands.kd_tangential": Key("float", "hands plant: the balls' PD along the face, damping",
                               "N s/m", ge=0.0),
    "hands.kd_normal": Key("float", "hands plant: damping of the normal velocity error (force "
                           "control along the normal)", "N s/m", ge=0.0),
    "hands.kp_normal": Key("float", "hands plant: the spring along the normal toward the "
                           "commanded position, which the controller moves only across the "
                           "grip (0: pure force control)", "N/m", ge=0.0),
    "hands.kp_orientation": Key("float", "hands plant: the balls' orientation PD, stiffness",
                                "N m/rad", ge=0.0),
    "hands.kd_orientation": Key("float", "hands plant: the balls' orientation PD, damping",
                                "N m s/rad", ge=0.0),
    "hands.contact_tolerance": Key("float", "plant: a contact counts when the gap is below "
                                   "this", "m", gt=0.0, le=0.01),
    "gait.step_length": Key("float", "distance the swinging hind foot travels along the "
                            "walking direction per step (about w sin(theta))", "m", gt=0.0),
    "gait.pitch_ds_deg": Key("float", "DS key pose: front lifted about the hind edge by this",
                             "deg", gt=0.0, lt=45.0),
    "gait.pitch_ss_deg": Key("float", "SS key pose: front lifted by this", "deg", gt=0.0,
                             lt=45.0),
    "gait.roll_ss_deg": Key("float", "SS key pose: the free hind foot lifted by this roll",
                            "deg", gt=0.0, lt=45.0),
    "graph.alpha_g": dataclasses.replace(WEIGHT, doc="weight of J_s (pose change along the "
                                                      "path) in J_path"),
    "graph.beta_g": dataclasses.replace(WEIGHT, doc="weight of J_t (time along the path)"),
    "graph.gamma_g": dataclasses.replace(WEIGHT, doc="weight of J_dst (disturbance cost)"),
    "graph.delta_ds": Key("float", "J_dst of a DS path after a disturbance", gt=0.0),
    "graph.delta_qs": Key("float", "J_dst of a QS path after a disturbance", ge=0.0),
    "graph.path_edges": Key("int", "edges n in a candidate path (the paper: 4)", ge=1, le=8),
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
    # The controller's detection of a disturbance and its hold (graph::Settings).
    "detection.euler_thr_deg": Key("float", "an Euler-angle jump between samples of at least "
                                   "this is a disturbance (ground-truth mode)", "deg", gt=0.0),
    "detection.start_delay_s": Key("float", "detections are ignored for this long after the walk "
                                   "starts (the hands' first squeeze)", "s", ge=0.0),
    "detection.force_thr_n": Key("float", "a hand-force jump between samples of at least this is "
                                 "a disturbance (ground-truth mode)", "N", gt=0.0),
    "detection.hold": Key("bool", "every policy stops where it is on the first detection and "
                          "waits (the paper's Sec. IV-C), then runs the edge on"),
    "detection.hold_reaim": Key("bool", "a swing held on a detection lands where the disturbed "
                                "plan would (switching: in QS instead of DS), re-aimed from rest "
                                "after the hold"),
    "detection.hold_min_s": Key("float", "a hold lasts at least this", "s", ge=0.0),
    "detection.hold_max_s": Key("float", "a hold lasts at most this (sensing: it ends earlier "
                                "once the force residuals are back under half their "
                                "thresholds)", "s", ge=0.0),
    # What the plant does to the box (pivotcpp.sim.disturbances).
    "disturbance.bottle.mass": Key("float", "plant: mass of a bottle set on the box's top at "
                                   "disturbance.bottle.t; 0: no bottle", "kg", ge=0.0),
    "disturbance.bottle.t": Key("float", "plant: when the bottle appears (plant time, from the "
                                "start of the walk)", "s", ge=0.0),
    "disturbance.bottle.position": Key("vec2", "plant: where the bottle stands, box body x, y "
                                       "on the top (0, 0: the top's centre)", "m"),
    "disturbance.bottle.radius": Key("float", "plant: radius of the bottle (a solid cylinder)",
                                     "m", gt=0.0),
    "disturbance.bottle.height": Key("float", "plant: height of the bottle (it tips at a tilt "
                                     "of atan(2 radius / height))", "m", gt=0.0),
    "disturbance.bottle.friction": Key("float", "plant: bottle-box friction coefficient (it "
                                       "slides at a tilt of atan(friction))", gt=0.0, le=2.0),
    "disturbance.bottle.drop": Key("float", "plant: the bottle appears this far above the top "
                                   "and lands by physics", "m", ge=0.0, le=0.05),
    "disturbance.push.force": Key("float", "plant: magnitude of a push on the box from "
                                  "disturbance.push.t; 0: no push", "N", ge=0.0),
    "disturbance.push.direction": Key("vec3", "plant: direction of the push, world (normalised;"
                                      " not all zero)"),
    "disturbance.push.t": Key("float", "plant: when the push starts (plant time)", "s",
                              ge=0.0),
    "disturbance.push.duration": Key("float", "plant: how long the push lasts (every physics "
                                     "step)", "s", gt=0.0),
    "disturbance.push.point": Key("vec3", "plant: where the push acts, box body frame (0: the "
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
    "camera.render_window": Key("bool", "render each camera only in the window that can show "
                                "the box (its outline + pivotcpp.sim.camera.WINDOW_MARGIN_PX, "
                                "the pixels a full render gives there), the rest flat grey; "
                                "false: the whole image"),
    "mpc.horizon": Key("int", "prediction steps n_p", ge=1, le=200),
    "mpc.period_s": Key("float", "prediction period T", "s", gt=0.0, le=1.0),
    "mpc.alpha": Key("float", "weight of the state error (the paper's alpha)", gt=0.0),
    "mpc.beta": Key("float", "weight of the hand forces (the paper's beta; > 0 keeps the QP "
                    "strictly convex)", "1/N^2", gt=0.0),
    "mpc.f_max": Key("float", "upper bound of each hand's normal force", "N", gt=0.0),
    "mpc.no_slip_friction_fraction": Key("float", "share of friction.table the no-slip rows "
                                         "may use (margin for model error)", gt=0.0, le=1.0),
    "mpc.no_slip": Key("bool", "constrain the pivot's ground reaction to the friction "
                       "pyramid"),
    "walk.steps": Key("int", "steps to walk (ignored when walk.distance is set; the walker "
                      "logs at most 64)", ge=1, le=64),
    "walk.distance": Key("float", "target advance of the box's centre along its walking "
                         "direction; unset: walk.steps decides", "m", gt=0.0, optional=True),
    "walk.policy": Key("str", "gait: DS only, QS only, or chosen by the graph",
                       choices=_POLICIES),
    "walk.timeout_s": Key("float", "simulated time after which a walk fails", "s", gt=0.0),
    "success.position_tol_m": Key("float", "final box position error for success", "m",
                                  gt=0.0),
    "success.yaw_tol_deg": Key("float", "final yaw error for success", "deg", gt=0.0),
    "success.support_slip_tol_m": Key("float", "largest slide of any bottom vertex on the "
                                      "table, in any phase (a landing's touchdown excepted)",
                                      "m", gt=0.0),
    "success.step_length_tol_m": Key("float", "each step's measured advance_m within the "
                                     "walker's planned advance +- this", "m", gt=0.0),
    "success.touchdown_slip_tol_m": Key("float", "largest slide of a landing vertex from its "
                                        "first contact to the end of the edge that lands it",
                                        "m", gt=0.0),

    "success.final_tilt_deg": Key("float", "the box ends flat: its final roll and pitch "
                                  "within this", "deg", gt=0.0, le=45.0),
    "success.tip_over_deg": Key("float", "a tilt (roll or pitch) beyond this is a tip-over",
                                "deg", gt=0.0, le=90.0),
    "impedance.mass": Key("float", "M of the hands' impedance along the face (each axis); 0: "
                          "first order", "kg", ge=0.0),
    "impedance.damping": Key("float", "D of the hands' impedance along the face", "N s/m",
                             gt=0.0),
    "impedance.stiffness": Key("float", "K of the hands' impedance along the face, vertically "
                               "(world z)", "N/m", ge=0.0),
    "impedance.horizontal_stiffness": Key("float", "K of the hands' impedance along the face, "
                                          "horizontally (world x, y)", "N/m", ge=0.0),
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
    "mujoco.solref_timeconst": Key("float", "mujoco plant: the contacts' solref time constant "
                                   "(stiffness; at least 2 sim.dt, MuJoCo's own floor)", "s",
                                   gt=0.0),
    "mujoco.solref_dampratio": Key("float", "mujoco plant: the contacts' solref damping ratio "
                                   "(1: critical)", gt=0.0),
    "mujoco.solimp": Key("vec3", "mujoco plant: the contacts' solimp (dmin, dmax, width in m): "
                         "the impedance from a touch to width deep", ge=0.0),
    "mujoco.cone": Key("str", "mujoco plant: the friction cone", choices=("elliptic", "pyramidal")),
    "mujoco.impratio": Key("float", "mujoco plant: frictional to normal impedance (larger: less "
                           "creep of a loaded contact)", ge=1.0),
    "mujoco.noslip_iterations": Key("int", "mujoco plant: iterations of MuJoCo's no-slip "
                                    "post-solver (0: off)", ge=0, le=1000),
    "mujoco.joint_velocity_gain": Key("float", "mujoco-sda5f plant: the joints' velocity "
                                      "actuators' gain (torque per velocity error; a holding "
                                      "torque tau lags the command by tau / gain)", "N m s/rad",
                                      gt=0.0),
    "mujoco.armature_per_effort": Key("float", "mujoco-sda5f plant: each joint's reflected "
                                      "motor inertia (armature; the URDF gives none) as this "
                                      "times its effort limit", "kg m^2 / (N m)", ge=0.0),
    "exp2.sweep_max_kg": Key("float", "exp2's sweep: bottle masses from 0 up to this", "kg",
                             ge=0.0),
    "exp2.sweep_seeds": Key("int", "the sweep's masses outside Table 2 are walked with the "
                            "first this many seeds of pivotcpp run --seeds (Table 2's rows with "
                            "them all)", ge=1),
    "exp3.qs_first": Key("bool", "exp3 walks QS before the push, as the paper did "
                         "(graph.beta_g = 0 for its walks); false: the graph's own choice"),
    "exp2.sweep_step_kg": Key("float", "exp2's sweep step; 0: no sweep (Table 2 only)", "kg",
                              ge=0.0),
    "sensing.enabled": Key("bool", "the controller sees no ground truth: the box's state from "
                           "the cameras (AprilTags), the hands' kinematics and wrist forces"),
    "sensing.vision_latency_s": Key("float", "delay from a camera frame to its estimate "
                                    "reaching the controller (modelled in lockstep)", "s",
                                    ge=0.0),
    "sensing.vision_jitter_s": Key("float", "the latency's jitter: each estimate arrives up to "
                                   "this much later than sensing.vision_latency_s (uniform), in "
                                   "frame order; 0: off", "s", ge=0.0),
    "sensing.vision_max_age_s": Key("float", "an estimate older than this is not used (the "
                                    "hands carry the state on)", "s", gt=0.0),
    "sensing.omega_filter_s": Key("float", "time constant of the angular-rate filter", "s",
                                  ge=0.0),
    "sensing.level_at_start": Key("bool", "the box starts flat on the table: the tilt the first "
                                  "camera estimate shows is calibration error and is removed "
                                  "from every later one"),
    "sensing.vision_blend_s": Key("float", "a camera sample corrects the hands-carried "
                                  "orientation by the share 1 - exp(-dt / this) of the "
                                  "discrepancy (dt: since the previous sample), all of it from "
                                  "a detection to the end of the edge it came in; 0: every "
                                  "sample resets it", "s", ge=0.0),
    "sensing.vision_snap_deg": Key("float", "a discrepancy this large is taken whole (the box "
                                   "turned in the grip)", "deg", gt=0.0),
    "sensing.vision_confirm_deg": Key("float", "a camera sample this far from the hands-carried "
                                      "orientation waits for the next one: used if that one "
                                      "agrees, dropped as an outlier if not (0: off)", "deg",
                                      ge=0.0),
    "sensing.force_filter_s": Key("float", "time constant of the force-residual filter", "s",
                                  ge=0.0),
    "sensing.innovation_thr_deg": Key("float", "a camera sample turned this far from where the "
                                      "plan has the box at its instant is a disturbance "
                                      "(vision)", "deg", gt=0.0),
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
    "sensing.load_track_s": Key("float", "before any force detection the load is learnt the same "
                                "way, slowly, with this time constant (0: off): a load under the "
                                "force threshold", "s", ge=0.0),
    "sensing.contact_track_s": Key("float", "where each ball touches its face is re-estimated at "
                                   "every camera sample (box orientation from the estimate, "
                                   "position from the edge's pivot) and low-passed with this "
                                   "time constant (0: off, the nominal contact points)", "s",
                                   ge=0.0),
    "realtime.period_s": Key("float", "--realtime: the controller thread's period (the plant "
                             "still steps every sim.control_period_s)", "s", gt=0.0, le=0.1),
    # issue 6: what the wire between plant and controller does (pivotcpp.experiments.faults)
    "noise.force_std_n": Key("float", "white noise on each wrist-force component the "
                             "controller sees (std; 0: off)", "N", ge=0.0),
    "noise.image_std": Key("float", "Gaussian noise added to each camera image's pixels (std; "
                           "0: off; only where the cameras are used)", "gray levels", ge=0.0,
                           le=128.0),
    "ft.rate_hz": Key("float", "the wrist sensors' sample rate: a reading is held until the "
                      "next sample (0: a new one every control period)", "Hz", ge=0.0),
    "ft.bandwidth_hz": Key("float", "the wrist sensors' first-order low-pass cut-off (0: off)",
                           "Hz", ge=0.0),
    "ft.bias_walk_n": Key("float", "the wrist sensors' bias drift: a random walk of this std "
                          "after 1 s, per component, from zero at the start (tared; 0: off)",
                          "N/sqrt(s)", ge=0.0),
    "camera.calibration_position_m": Key("float", "calibration error: each camera's position as "
                                         "the estimator has it is off by a normal draw of "
                                         "this std per axis (0: off)", "m", ge=0.0),
    "camera.calibration_angle_deg": Key("float", "calibration error: each camera's orientation "
                                        "is off by a normal angle of this std (0: off)", "deg",
                                        ge=0.0),
    "camera.calibration_focal": Key("float", "calibration error: each focal length is off by a "
                                    "factor 1 + a normal draw of this std (0: off)", ge=0.0,
                                    lt=0.5),
    "camera.calibration_center_px": Key("float", "calibration error: the principal point is off "
                                        "by a normal draw of this std per axis (0: off)", "px",
                                        ge=0.0),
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
    "sim.gravity": Key("float", "magnitude of gravity (along -z), for the plant and the "
                       "controller's model", "m/s^2", ge=0.0, le=100.0),
    "sim.solver_iterations": Key("int", "plant: the physics engine's contact solver "
                                 "iterations per step", ge=1, le=10000),
    "sim.contact_measure": Key("str", "plant: how measure() finds the box's vertices on the "
                               "table: contacts (the engine's contact points within "
                               "hands.contact_tolerance) or gap (every vertex within "
                               "hands.contact_tolerance of the top, touching or not)",
                               choices=("contacts", "gap")),
    "sim.settle_steps": Key("int", "plant: physics steps reset() runs while the contacts form, "
                            "before the first sensors", ge=1, le=100000),
    "sim.seed": Key("int", "seed of every random choice in a run", ge=0),
    "sim.gui": Key("bool", "open PyBullet's GUI (set by --gui)"),
    "video.fps": Key("float", "frame rate of --video", "1/s", gt=0.0, le=120.0),
    "video.width": Key("int", "frame width of --video", "px", ge=16, le=4096),
    "video.height": Key("int", "frame height of --video", "px", ge=16, le=4096),
}

# The controller's model of the box and its contacts (docs/configuration.md, "The controller's
# model"): the plant's keys that the controller also reads as facts of the world. Each has a twin
# model.<key> of the same kind and range; unset, it is the plant's value (pivotcpp.config.Config
# resolves it), set, the controller believes it while the plant keeps <key>. The centre of mass
# and the inertia are not among them: the plant has no key for either (the box is a solid one,
# its centre of mass at the centre, its inertia from box.mass and box.size), so the model's
# follow from model.box.mass and model.box.size.
MODEL_KEYS = ("box.size", "box.mass", "friction.table", "friction.hand")
MODEL_PREFIX = "model."
MODEL: dict[str, str] = {MODEL_PREFIX + key: key for key in MODEL_KEYS}  # model key -> plant's
SCHEMA.update({model: dataclasses.replace(SCHEMA[plant], optional=True,
                                          doc=f"what the controller believes of {plant}; "
                                              f"unset: the plant's value")
               for model, plant in MODEL.items()})

# Spellings of earlier releases, still read: each use prints one deprecation line (a
# ConfigDeprecationWarning) naming the key to write instead.
_MOVED_TO_DETECTION = ("euler_thr_deg", "force_thr_n", "start_delay_s", "hold", "hold_min_s",
                       "hold_max_s")
DEPRECATED: dict[str, str] = {
    **{f"disturbance.{name}": f"detection.{name}" for name in _MOVED_TO_DETECTION},
    **{key.replace(f"disturbance.{kind}.", f"disturbance.{kind}_", 1): key
       for key in SCHEMA for kind in ("bottle", "push") if key.startswith(f"disturbance.{kind}.")},
}


class ConfigDeprecationWarning(FutureWarning):
    """A configuration key spelt as an earlier release did; the message names the new key."""



def show(value: Any, depth: int = 0) -> str:
    """A value as TOML spells it: strings quoted, lists in brackets, true/false."""
    if depth == 8 and isinstance(value, (tuple, list, Mapping)):
        return "..."  # deep nesting (tomllib builds a.b.c... = 1 without limit): not recursed into
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(show(v, depth + 1) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {show(v, depth + 1)}" for k, v in value.items()) + "}"
    if isinstance(value, float):
        return repr(value)
    return json.dumps(value, default=str)  # TOML dates and times print as text



def cross_check(values) -> None:
    """Rules between keys; each message names both keys and the reason.

    ``values`` is a ``pivotcpp.config.Config``: ``values[k]`` of an unset model.* key is the
    plant's value and ``values.source(k)`` the key it came from, so that a message names the key
    that was set. A rule on the box is the plant's (box.size: what PyBullet builds) or the
    controller's (model.box.size: what the C++ settings get, whose validate() must not fail), as
    each says."""
    size = values["box.size"]
    believed = values.source("model.box.size")  # box.size unless model.box.size is set
    model_size = values["model.box.size"]
    rules = [
        # The controller's: the gait graph plans a step of w sin(theta) with the width it
        # believes (graph::Settings::validate refuses a step beyond it); the plant's box takes
        # whatever step it is made to.
        (values["gait.step_length"] < model_size[1],
         f"gait.step_length = {show(values['gait.step_length'])} must be < {believed}[1] = "
         f"{show(model_size[1])} (a step is w sin(theta) with w the hind edge's width)"),
        # The plant's: the centre of mass lies inside the box.
        (all(abs(c) < s / 2 for c, s in zip(values["box.com_offset"], size)),
         f"box.com_offset = {show(values['box.com_offset'])} must lie inside the box: each "
         f"|component| < box.size/2 = {show([x / 2 for x in size])}"),
        # The plant's: its balls start on the side faces of the box PyBullet builds.
        (values["hands.contact_ahead"] < size[0] / 2,
         f"hands.contact_ahead = {show(values['hands.contact_ahead'])} must be < box.size[0]/2"
         f" = {show(size[0] / 2)} (the contacts are on the side faces)"),
        # The controller's too: it commands the contacts on its model's side faces
        # (ControllerSettings::validate refuses them beyond).
        (values["hands.contact_ahead"] < model_size[0] / 2,
         f"hands.contact_ahead = {show(values['hands.contact_ahead'])} must be < "
         f"{believed}[0]/2 = {show(model_size[0] / 2)} (the contacts are on the side faces of "
         f"the box the controller believes)"),
        # The plant's: real balls at the real box's mid-height must clear the real table (the
        # controller's contacts are at its model's mid-height, and no C++ rule ties the radius
        # to the height).
        (values["hands.ball_radius"] < size[2] / 2,
         f"hands.ball_radius = {show(values['hands.ball_radius'])} must be < box.size[2]/2 = "
         f"{show(size[2] / 2)} (the balls press at mid-height and must clear the table)"),
        (values["hands.min_squeeze_n"] < values["mpc.f_max"],
         f"hands.min_squeeze_n = {show(values['hands.min_squeeze_n'])} must be < mpc.f_max = "
         f"{show(values['mpc.f_max'])} (the normal force lies between them)"),
        (values["graph.delta_ds"] > values["graph.delta_qs"],
         f"graph.delta_ds = {show(values['graph.delta_ds'])} must be > graph.delta_qs = "
         f"{show(values['graph.delta_qs'])} (a disturbance hurts DS more: the paper)"),
        (values["detection.hold_max_s"] >= values["detection.hold_min_s"],
         f"detection.hold_max_s = {show(values['detection.hold_max_s'])} must be >= "
         f"detection.hold_min_s = {show(values['detection.hold_min_s'])}"),
        (values["graph.ds_swing_s"] < values["graph.qs_swing_s"],
         f"graph.ds_swing_s = {show(values['graph.ds_swing_s'])} must be < graph.qs_swing_s = "
         f"{show(values['graph.qs_swing_s'])} (DS is the fast mode)"),
        (values["graph.ds_lift_s"] < values["graph.qs_lift_s"],
         f"graph.ds_lift_s = {show(values['graph.ds_lift_s'])} must be < graph.qs_lift_s = "
         f"{show(values['graph.qs_lift_s'])} (DS is the fast mode)"),
        (values["success.step_length_tol_m"] < values["gait.step_length"],
         f"success.step_length_tol_m = {show(values['success.step_length_tol_m'])} must be < "
         f"gait.step_length = {show(values['gait.step_length'])}"),
    ]
    # The plant's: the bottle stands on the top of the box PyBullet builds.
    half_top = [x / 2 for x in size[:2]]
    bottle = values["disturbance.bottle.position"]
    rules.append((all(abs(b) <= h for b, h in zip(bottle, half_top)),
                  f"disturbance.bottle.position = {show(bottle)} must be on the box's top "
                  f"(|x|, |y| <= box.size[:2]/2 = {show(half_top)})"))
    direction = values["disturbance.push.direction"]
    rules.append((math.hypot(*direction) > 1e-9,
                  f"disturbance.push.direction = {show(direction)} must be non-zero (it is "
                  f"normalised)"))
    distance = values["walk.distance"]
    if distance is not None:
        # The controller's walker turns a distance into round(2 d / step length) steps, at most
        # walk.steps' bound (the length of its logs): no box geometry, so neither plant nor model.
        most = SCHEMA["walk.steps"].le * values["gait.step_length"] / 2
        rules.append((math.floor(2 * distance / values["gait.step_length"] + 0.5)
                      <= SCHEMA["walk.steps"].le,
                      f"walk.distance = {show(distance)} must be <= {most:.3f} m (at most "
                      f"{SCHEMA['walk.steps'].le:g} steps of gait.step_length = "
                      f"{show(values['gait.step_length'])})"))
    # The plant's: its box starts on its table (the controller reads the start pose from the
    # sensors, not from box.initial_position).
    centre, half = values["table.center"], [s / 2 for s in values["table.size"]]
    start = values["box.initial_position"]
    rules.append((all(abs(start[i] - centre[i]) < half[i] for i in range(2)),
                  f"box.initial_position = {show(start)} must be on the table top (table.center"
                  f" = {show(centre)} +- table.size/2 = {show(half)})"))
    dt, period = values["sim.dt"], values["sim.control_period_s"]
    ratio = period / dt
    rules.append((math.isfinite(ratio) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6,
                  f"sim.control_period_s = {show(period)} must be a whole multiple of sim.dt = "
                  f"{show(dt)} (the plant steps whole physics steps per tick)"))
    for ok, message in rules:
        if not ok:
            raise ConfigError(message)
