"""The one place where configuration keys become the C++ settings structs.

    from pivotcpp import settings
    s = settings.controller_settings(config, "graph", arms=plant.arm_settings())
    loop = settings.loop_settings(config)                 # the real-time thread
    vision = settings.estimator_settings(config)          # the AprilTag estimator

``controller_settings`` fills ``runtime.ControllerSettings`` — the box, the hands' contacts, the
MPC (``mpc.*``, ``model.friction.*``), the gait graph (``gait.*``, ``graph.*``, ``detection.*``),
the impedance (``impedance.*``), the arm layer (``arms.*``) and, with ``sensing.enabled``, the
sensing estimator (``sensing.*``) — and validates it. What the controller believes of the box
and its frictions it reads from the ``model.*`` keys only (``model.box.size``, ``model.box.mass``,
``model.friction.table``, ``model.friction.hand``: each the plant's value unless set; the plant
reads ``box.*`` and ``friction.*`` themselves; docs/configuration.md, "The controller's
model"). Every C++ default equals what ``configs/paper.toml`` gives here (docs/configuration.md,
"C++ defaults"; a test fails when one drifts), so a C++ program that embeds the library gets the
paper's controller from ``ControllerSettings{}``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ._core import graph, runtime, vision
from .realtime import loop_settings as _loop_settings

__all__ = ["POLICIES", "arm_gains", "controller_settings", "cost_weights", "estimator_settings",
           "graph_settings", "loop_settings", "mpc_settings", "sensing_settings"]

POLICIES = {"graph": graph.Policy.graph, "ds": graph.Policy.ds_only, "qs": graph.Policy.qs_only}


def controller_settings(config: Mapping, policy: str | None = None,
                        arms=None) -> runtime.ControllerSettings:
    """``runtime.ControllerSettings`` from a resolved configuration (pivotcpp.config.Config),
    validated (ValueError naming the field).

    policy: "ds", "qs" or "graph" (default ``walk.policy``). arms: the plant's
    ``runtime.ArmSettings`` (``plant.arm_settings()``) for a plant with arms; its gains are set
    here from ``arms.*``. None: the controller commands hands only."""
    policy = policy or config["walk.policy"]
    if policy not in POLICIES:
        raise ValueError(f"walk.policy must be one of {sorted(POLICIES)}, got {policy!r}")
    s = runtime.ControllerSettings()
    s.box_size_m = np.asarray(config["model.box.size"], float)
    s.box_mass_kg = float(config["model.box.mass"])
    s.contact_ahead_m = float(config["hands.contact_ahead"])
    s.ball_radius_m = float(config["hands.ball_radius"])
    s.min_squeeze_n = float(config["hands.min_squeeze_n"])
    s.normal_hold_band_m = float(config["hands.normal_hold_band"])
    s.velocity_from_mpc_output = config["hands.velocity"] == "mpc_output"
    s.period_s = float(config["sim.control_period_s"])
    imp = s.impedance
    imp.mass = np.full(3, float(config["impedance.mass"]))
    imp.damping = np.full(3, float(config["impedance.damping"]))
    horizontal = float(config["impedance.horizontal_stiffness"])
    imp.stiffness = np.array([horizontal, horizontal, float(config["impedance.stiffness"])])
    imp.max_offset_m = float(config["impedance.max_offset_m"])
    s.impedance = imp
    if arms is not None:
        s.arms = arm_gains(config, arms)
        s.arms.enabled = True
    s.mpc = mpc_settings(config, s.mpc)
    s.graph = graph_settings(config, policy, s.graph)
    if config["sensing.enabled"]:
        s.sensing = sensing_settings(config, s.sensing)
    s.validate()
    return s


def arm_gains(config: Mapping, arms):
    """``arms`` (a ``runtime.ArmSettings``: the plant's chains and placement) with the gains of
    ``arms.*``."""
    arms.position_gain = float(config["arms.position_gain"])
    arms.normal_damping = float(config["arms.normal_damping"])
    arms.orientation_gain = float(config["arms.orientation_gain"])
    arms.velocity_limit_fraction = float(config["arms.velocity_limit_fraction"])
    return arms


def mpc_settings(config: Mapping, m=None):
    """``mpc.Settings`` (a copy of ``m`` or the defaults) from ``mpc.*``, ``model.friction.*``
    and ``sim.gravity``."""
    m = m if m is not None else runtime.ControllerSettings().mpc
    m.horizon = int(config["mpc.horizon"])
    m.period_s = float(config["mpc.period_s"])
    m.alpha = float(config["mpc.alpha"])
    m.beta = float(config["mpc.beta"])
    m.f_max = float(config["mpc.f_max"])
    m.no_slip = bool(config["mpc.no_slip"])
    m.mu_hand = float(config["model.friction.hand"])
    m.mu_table = float(config["model.friction.table"])
    m.no_slip_friction_fraction = float(config["mpc.no_slip_friction_fraction"])
    m.gravity = np.array([0.0, 0.0, -float(config["sim.gravity"])])
    return m


def cost_weights(entry: Mapping) -> graph.CostWeights:
    """``graph.CostWeights`` from {alpha_g, beta_g, gamma_g} (``graph.*`` or a
    ``graph.schedule`` entry)."""
    w = graph.CostWeights()
    w.alpha_g, w.beta_g, w.gamma_g = (float(entry[k]) for k in ("alpha_g", "beta_g", "gamma_g"))
    return w


def graph_settings(config: Mapping, policy: str, g=None):
    """``graph.Settings`` from ``model.box.size``, ``gait.*``, ``graph.*`` and ``detection.*``."""
    g = g if g is not None else graph.Settings()
    g.box_size_m = np.asarray(config["model.box.size"], float)
    g.step_length_m = float(config["gait.step_length"])
    g.pitch_ds_rad = math.radians(config["gait.pitch_ds_deg"])
    g.pitch_ss_rad = math.radians(config["gait.pitch_ss_deg"])
    g.roll_ss_rad = math.radians(config["gait.roll_ss_deg"])
    g.lift_s = float(config["graph.rest_s"])
    g.ds_to_rest_s = float(config["graph.rest_s"])
    g.qs_to_rest_s = float(config["graph.rest_s"])
    g.ss_to_ds_s = float(config["graph.ds_swing_s"])
    g.ds_to_ss_s = float(config["graph.ds_lift_s"])
    g.ss_to_qs_s = float(config["graph.qs_swing_s"])
    g.qs_to_ss_s = float(config["graph.qs_lift_s"])
    g.weights = cost_weights({k: config[f"graph.{k}"] for k in ("alpha_g", "beta_g", "gamma_g")})
    g.delta_ds = float(config["graph.delta_ds"])
    g.delta_qs = float(config["graph.delta_qs"])
    g.horizon_edges = int(config["graph.path_edges"])
    thr = math.radians(config["detection.euler_thr_deg"])
    g.euler_jump_threshold_rad = np.array([thr, thr, thr])
    g.force_jump_threshold_n = float(config["detection.force_thr_n"])
    g.detection_start_delay_s = float(config["detection.start_delay_s"])
    g.hold_on_disturbance = bool(config["detection.hold"])
    g.reaim_held_step = bool(config["detection.hold_reaim"])
    g.hold_min_s = float(config["detection.hold_min_s"])
    g.hold_max_s = float(config["detection.hold_max_s"])
    g.policy = POLICIES[policy]
    return g


def sensing_settings(config: Mapping, s=None):
    """``runtime.SensingSettings`` from ``sensing.*``: the controller estimates the box's state
    from the cameras, the hands' kinematics and the wrist forces (docs/sensing.md)."""
    s = s if s is not None else runtime.SensingSettings()
    s.source = runtime.StateSource.sensing
    s.vision_max_age_s = float(config["sensing.vision_max_age_s"])
    s.omega_filter_s = float(config["sensing.omega_filter_s"])
    s.force_filter_s = float(config["sensing.force_filter_s"])
    s.level_at_start = bool(config["sensing.level_at_start"])
    s.vision_blend_s = float(config["sensing.vision_blend_s"])
    s.vision_snap_rad = math.radians(float(config["sensing.vision_snap_deg"]))
    s.vision_confirm_rad = math.radians(float(config["sensing.vision_confirm_deg"]))
    s.innovation_threshold_rad = float(np.radians(config["sensing.innovation_thr_deg"]))
    s.force_residual_threshold_n = float(config["sensing.force_residual_thr_n"])
    s.force_difference_threshold_n = float(config["sensing.force_difference_thr_n"])
    s.load_adapt_s = float(config["sensing.load_adapt_s"])
    s.contact_track_s = float(config["sensing.contact_track_s"])
    s.load_track_s = float(config["sensing.load_track_s"])
    return s


def loop_settings(config: Mapping, *, realtime_priority: int = 50,
                  max_consecutive_overruns: int = 0) -> runtime.LoopSettings:
    """``runtime.LoopSettings`` of the controller's real-time thread (``realtime.period_s``)."""
    return _loop_settings(float(config["realtime.period_s"]), realtime_priority,
                          max_consecutive_overruns)


def estimator_settings(config: Mapping | None = None) -> vision.BoxEstimatorSettings:
    """``vision.BoxEstimatorSettings`` of the sensing feed's AprilTag estimator. No key sets
    them yet: the C++ defaults (docs/vision.md) are the configuration."""
    s = vision.BoxEstimatorSettings()
    s.validate()
    return s
