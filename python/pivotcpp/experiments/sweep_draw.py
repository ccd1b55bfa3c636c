"""What one trial of a Monte Carlo sweep draws (docs/reliability.md, "The draw"): trial i of a
sweep with seed S draws from ``numpy.random.default_rng((S, i))`` only, so the draw never
depends on the number of trials or the order they run in.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import SCHEMA, Config
from .sweep_wide import WIDE_VARIABLES, draw_wide

__all__ = ["DEFAULT_POLICIES", "DRAWS", "DRAW_VARIABLES", "DRAW_VERSION", "NOISE_KEYS",
           "PLOTTED", "POLICIES", "SUMMARY_NAME", "TRIALS_NAME", "SweepError", "config_digest",
           "draw_trial", "draw_variables", "noise_available", "parse_policies", "plain",
           "policy_label"]

TRIALS_NAME = "trials.jsonl"
SUMMARY_NAME = "summary.json"


@dataclass(frozen=True)
class SweepPolicy:
    """A controller a sweep walks every draw with: walk.policy and the keys that make it."""

    walk_policy: str
    keys: Mapping[str, Any]
    label: str
    meaning: str


_NO_LEARNING = {"sensing.load_adapt_s": 0.0, "sensing.load_track_s": 0.0}
# Every controller `pivotcpp sweep --policies` can walk, by name. The graph-* ablations take the
# switching controller's answers to a detection away one at a time (docs/reliability.md).
POLICIES: dict[str, SweepPolicy] = {
    "graph": SweepPolicy("graph", {}, "DS + QS (switching)",
                         "the switching controller: every answer to a detection"),
    "ds": SweepPolicy("ds", {}, "DS only", "DS edges only (the same answers, no gait switch)"),
    "qs": SweepPolicy("qs", {}, "QS only", "QS edges only (the same answers, no gait switch)"),
    "graph-replan": SweepPolicy("graph", {"detection.hold": False, **_NO_LEARNING},
                                "switching: re-plan only",
                                "a detection re-plans to QS; no hold, no load learning"),
    "graph-hold": SweepPolicy("graph", dict(_NO_LEARNING), "switching: re-plan + hold",
                              "re-plan and hold (the held swing re-aimed); no load learning"),
    "graph-noreaim": SweepPolicy("graph", {"detection.hold_reaim": False},
                                 "switching without re-aim",
                                 "every answer but the held swing's re-aim at QS"),
}
DEFAULT_POLICIES = ("graph", "ds")  # the switching controller, and DS only


def policy_label(name: str) -> str:
    return POLICIES[name].label


def parse_policies(text: str) -> tuple[str, ...]:
    """``--policies graph,ds,qs``: the names, in the order given (the first is the one the
    others are paired against). SweepError names an unknown or repeated one."""
    names = tuple(part.strip() for part in text.split(",") if part.strip())
    if not names:
        raise SweepError(f"--policies: no policy given; choose from {', '.join(POLICIES)}")
    for name in names:
        if name not in POLICIES:
            raise SweepError(f"--policies: unknown policy {name!r}; choose from "
                             f"{', '.join(POLICIES)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise SweepError(f"--policies: {', '.join(repeated)} given twice")
    return names
DRAW_VERSION = 1  # bump when draw_trial changes: a sweep written by another draw will not resume

# What each trial draws, uniformly in [lo, hi] (docs/reliability.md says why these ranges). The
# order is the order of the draw: append, never reorder, or old sweeps stop resuming.
DRAW_VARIABLES: tuple[tuple[str, float, float, str], ...] = (
    ("bottle_mass_kg", 0.0, 2.0, "bottle mass (kg); the paper's bottles: 0.35, 0.5, 1, 2 kg"),
    ("bottle_t_s", 0.6, 3.0, "bottle set at (s, plant time): the four DS steps' window"),
    ("push_force_n", 0.0, 40.0, "push force (N); exp3's push: 40 N"),
    ("push_tilt_deg", 0.0, 30.0, "push direction: angle from straight down (deg)"),
    ("push_azimuth_deg", -180.0, 180.0, "push direction: azimuth of its tilt (deg, world)"),
    ("push_t_s", 0.6, 3.0, "push starts at (s, plant time)"),
    ("box_mass_scale", 0.8, 1.2, "box.mass x this"),
    ("friction_table_scale", 0.8, 1.2, "friction.table x this"),
    ("friction_hand_scale", 0.8, 1.2, "friction.hand x this"),
    ("force_std_n", 0.0, 1.0, "wrist-force noise, std of each component (N)"),
    ("image_std", 0.0, 4.0, "camera image noise, std (gray levels)"),
)
# The noise keys another part of the project adds; the sweep uses them once they exist.
NOISE_KEYS = {"force_std_n": "noise.force_std_n", "image_std": "noise.image_std"}
# The variables plotted against success: (name in the draw record, label, trials it applies to).
PLOTTED = (("bottle_mass_kg", "bottle mass (kg)", "bottle"),
           ("bottle_t_s", "bottle set at (s)", "bottle"),
           ("push_force_n", "push force (N)", "push"),
           ("push_tilt_deg", "push tilt from straight down (deg)", "push"),
           ("push_t_s", "push starts at (s)", "push"),
           ("box_mass_kg", "box mass (kg)", None),
           ("friction_table", "table friction", None),
           ("friction_hand", "hand friction", None),
           ("force_std_n", "wrist-force noise std (N)", None),
           ("image_std", "image noise std (gray levels)", None))


class SweepError(ValueError):
    """A sweep that cannot start as asked (e.g. DIR holds another sweep): one line."""


# The draws a sweep can make (--draw): the narrow one below, and the wide one (sweep_wide).
DRAWS = ("narrow", "wide", "horizontal")
# What a sweep draws unless told (issue 14: the wide draw is the one a robot meets; the narrow
# one stays for the figures measured with it).
DEFAULT_DRAW = "wide"


def draw_variables(draw: str = DEFAULT_DRAW) -> tuple[tuple[str, float, float, str], ...]:
    """What a draw draws: (name, low, high, meaning) of each uniform variable, in order."""
    if draw not in DRAWS:
        raise SweepError(f"--draw: unknown draw {draw!r}; choose from {', '.join(DRAWS)}")
    return DRAW_VARIABLES if draw == "narrow" else WIDE_VARIABLES


def noise_available() -> bool:
    """Whether this build's configuration has the sensor-noise keys."""
    return all(key in SCHEMA for key in NOISE_KEYS.values())


def draw_trial(seed: int, index: int, nominal: Mapping[str, Any],
               draw: str = DEFAULT_DRAW, plant: str = "hands") -> dict[str, Any]:
    """Trial ``index`` of the sweep with ``seed``: what it draws (``"draw"``, recorded in
    trials.jsonl) and the configuration keys that apply it (``"overrides"``).

    nominal: the configuration the ±20 % scales apply to (box.mass, friction.table,
    friction.hand; for the wide draw, the sensor defaults and the graph's durations). The
    generator is seeded by (seed, index) alone, and every variable is drawn in every trial (an
    unused one is discarded), so a trial's draw depends on nothing else. draw: "narrow" (the
    draw below), "wide" or "horizontal" (sweep_wide.draw_wide, which keeps the walk where
    ``plant``'s robot reaches: sweep_wide.PLANT_REACH)."""
    rng = np.random.default_rng((int(seed), int(index)))
    if draw_variables(draw) is WIDE_VARIABLES:
        return draw_wide(rng, nominal, plant, horizontal=draw == "horizontal")
    kind = "bottle" if rng.random() < 0.5 else "push"
    u = rng.random(len(DRAW_VARIABLES))
    v = {name: lo + float(x) * (hi - lo) for (name, lo, hi, _), x in zip(DRAW_VARIABLES, u)}
    sim_seed = int(rng.integers(0, 2**31 - 1))
    tilt, azimuth = math.radians(v["push_tilt_deg"]), math.radians(v["push_azimuth_deg"])
    direction = [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth),
                 -math.cos(tilt)]
    draw: dict[str, Any] = {
        "kind": kind,
        "bottle_mass_kg": v["bottle_mass_kg"] if kind == "bottle" else None,
        "bottle_t_s": v["bottle_t_s"] if kind == "bottle" else None,
        "push_force_n": v["push_force_n"] if kind == "push" else None,
        "push_tilt_deg": v["push_tilt_deg"] if kind == "push" else None,
        "push_azimuth_deg": v["push_azimuth_deg"] if kind == "push" else None,
        "push_direction": direction if kind == "push" else None,
        "push_t_s": v["push_t_s"] if kind == "push" else None,
        "box_mass_kg": float(nominal["box.mass"]) * v["box_mass_scale"],
        "friction_table": float(nominal["friction.table"]) * v["friction_table_scale"],
        "friction_hand": float(nominal["friction.hand"]) * v["friction_hand_scale"],
        "force_std_n": None, "image_std": None, "sim_seed": sim_seed}
    overrides: dict[str, Any] = {
        "disturbance.bottle.mass": draw["bottle_mass_kg"] or 0.0,
        "disturbance.bottle.t": v["bottle_t_s"],
        "disturbance.push.force": draw["push_force_n"] or 0.0,
        "disturbance.push.direction": direction,
        "disturbance.push.t": v["push_t_s"],
        "box.mass": draw["box_mass_kg"], "friction.table": draw["friction_table"],
        "friction.hand": draw["friction_hand"], "sim.seed": sim_seed}
    if noise_available():
        for name, key in NOISE_KEYS.items():
            draw[name] = v[name]
            overrides[key] = v[name]
    return {"draw": draw, "overrides": overrides}


def plain(value: Any) -> Any:
    """A Config value as plain JSON-ready (and picklable) data."""
    if isinstance(value, (tuple, list)):
        return [plain(x) for x in value]
    if isinstance(value, Mapping):
        return {k: plain(x) for k, x in value.items()}
    return value


def config_digest(config: Config, plant: str,
                  policies: Sequence[str] = DEFAULT_POLICIES, draw: str = DEFAULT_DRAW) -> str:
    """What a resumed sweep must share with the one that wrote trials.jsonl: the resolved base
    configuration, the plant, the draw (its variables and version), whether noise applies and
    the policies walked (each with its keys)."""
    variables = draw_variables(draw)
    doc = {"config": config.as_dict(), "plant": plant, "draw_version": DRAW_VERSION,
           "variables": [list(v[:3]) for v in variables], "noise": noise_available()}
    if draw != "narrow":  # the digest of a narrow sweep stays what it was
        doc["draw"] = draw
    if tuple(policies) != DEFAULT_POLICIES:  # the digest of a default sweep stays what it was
        doc["policies"] = {name: [POLICIES[name].walk_policy, plain(dict(POLICIES[name].keys))]
                           for name in policies}
    text = json.dumps(doc, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


