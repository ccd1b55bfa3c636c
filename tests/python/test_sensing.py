"""Sensing mode in closed loop (issue 5): the controller walks the box from the cameras' AprilTag
estimate, the hands' kinematics and the wrist forces only — never the plant's ground truth —
and sees a bottle (force) and a push (vision), measured in the plant.
"""

from __future__ import annotations

import numpy as np
import pytest

from pivotcpp.config import load_config
from pivotcpp.experiments import driver


@pytest.fixture
def controller_inputs(monkeypatch):
    """Every sensor dict the controller gets, recorded (to check it saw no ground truth)."""
    seen = []
    original = driver.runtime.Controller

    class Recording(original):
        def start(self, sensors, target):
            seen.append(dict(sensors))
            return super().start(sensors, target)

        def tick(self, sensors):
            seen.append(dict(sensors))
            return super().tick(sensors)

    monkeypatch.setattr(driver.runtime, "Controller", Recording)
    return seen


def test_a_walk_from_the_cameras_alone(controller_inputs):
    cfg = load_config(None, ["sensing.enabled=true", "camera.rate_hz=10"], overlays=("exp1",))
    run = driver.run_walk(cfg, "hands", "ds", "ds")
    assert run.success, run.failure
    assert [s.mode for s in run.steps] == ["DS", "DS"]
    assert run.max_support_slip_m < 0.002
    # No ground truth reached the controller; camera samples did, and they were fresh.
    assert controller_inputs and not any(k.startswith("box_") for s in controller_inputs
                                         for k in s)
    assert sum(bool(s["vision_valid"]) for s in controller_inputs) == len(controller_inputs)
    # The estimate the MPC used (cameras carried by the hands) follows the true angles.
    error = np.abs(run.euler_est_deg - run.euler_deg).max(axis=1)
    assert np.percentile(error, 50) < 0.5 and np.percentile(error, 99) < 1.5
    assert run.sensing["frames"] >= 24 and run.sensing["invalid_frames"] == 0


def test_a_bottle_is_felt_the_graph_switches_and_the_load_is_learnt():
    cfg = load_config(None, ["walk.steps=2", "camera.rate_hz=10", "disturbance.bottle_mass=2.0"],
                      overlays=("exp2",))
    run = driver.run_walk(cfg, "hands", "graph", "graph")
    assert run.success, run.failure
    (bottle,) = run.disturbances
    assert bottle.kind == "bottle" and bottle.mass_kg == 2.0
    assert bottle.detected_t is not None and bottle.detected_t - bottle.t < 0.15
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("DS", "QS", "force")]
    assert [s.mode for s in run.steps] == ["DS", "QS"]


def test_without_learning_the_heavy_bottle_drags_the_box():
    """The same walk with sensing.load_adapt_s = 0: the hands sag under the unknown load and a
    corner of the box drags on the table (what the learnt load prevents)."""
    cfg = load_config(None, ["walk.steps=2", "camera.rate_hz=10", "disturbance.bottle_mass=2.0",
                             "sensing.load_adapt_s=0"], overlays=("exp2",))
    run = driver.run_walk(cfg, "hands", "graph", "graph")
    assert not run.success and "dragged" in run.failure


def test_a_push_is_seen_by_the_cameras():
    cfg = load_config(None, ["walk.steps=2"], overlays=("exp3",))
    run = driver.run_walk(cfg, "hands", "exp3", "graph")
    assert run.success, run.failure
    (push,) = run.disturbances
    assert push.kind == "push" and push.detected_t is not None
    assert push.detected_t - push.t < 0.15
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("DS", "QS", "vision")]
    assert run.final_position_error_m < 0.02
