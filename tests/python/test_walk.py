"""Closed-loop walks under the C++ controller, in both engines' hands plants (PyBullet's
`hands`, MuJoCo's `mujoco`): the outcome is what the plant measures
(pivotcpp.experiments.driver), not what the controller believes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pivotcpp.config import load_config
from pivotcpp.experiments.driver import run_walk
from pivotcpp.experiments.plots import plot_graph_path, walked_nodes
from pivotcpp.experiments.results import validate_result

STEP = 0.085  # the paper's step length (m)
ENGINES = ["hands", "mujoco"]  # the same controller and settings in each physics engine


def _walk(policy, *overrides, plant="hands"):
    config = load_config(overrides=list(overrides))
    return run_walk(config, plant, policy, policy)


@pytest.mark.parametrize("plant", ENGINES)
@pytest.mark.parametrize("policy, mode", [("ds", "DS"), ("qs", "QS")])
def test_one_step_walks_and_the_plant_says_so(policy, mode, plant):
    run = _walk(policy, "walk.steps=1", plant=plant)
    assert run.success, run.failure
    assert [s.mode for s in run.steps] == [mode]
    assert run.steps[0].pivot == "right"
    assert abs(run.steps[0].advance_m - STEP) <= 0.005
    assert run.final_position_error_m <= 0.01
    assert run.final_yaw_error_deg <= 2.0
    assert run.max_support_slip_m <= 0.005
    assert run.max_tilt_deg < 20.0
    # The box really moved forward, by contact alone.
    assert run.box_position[-1, 0] - run.box_position[0, 0] > 0.01


@pytest.mark.parametrize("plant", ENGINES)
def test_two_steps_meet_the_paper_times(plant):
    ds = _walk("ds", plant=plant)
    qs = _walk("qs", plant=plant)
    assert ds.success, ds.failure
    assert qs.success, qs.failure
    assert ds.duration_s <= 2.2  # the paper's Table 1
    assert qs.duration_s <= 5.6
    for run in (ds, qs):
        assert [s.pivot for s in run.steps] == ["right", "left"]
        for step in run.steps:
            assert abs(step.advance_m - STEP) <= 0.005, step


@pytest.mark.parametrize("plant", ENGINES)
def test_a_walk_is_deterministic(plant):
    a = _walk("ds", "walk.steps=1", plant=plant)
    b = _walk("ds", "walk.steps=1", plant=plant)
    np.testing.assert_array_equal(a.box_position, b.box_position)
    np.testing.assert_array_equal(a.hand_force, b.hand_force)


@pytest.mark.parametrize("plant", ENGINES)
def test_another_box_and_other_frictions_walk_too(plant):
    run = _walk("ds", "box.size=[0.5,0.35,0.25]", "box.mass=2.0", "friction.table=0.4",
                "friction.hand=0.7", plant=plant)
    assert run.success, run.failure
    for step in run.steps:
        assert abs(step.advance_m - STEP) <= 0.005, step


@pytest.mark.parametrize("plant", ENGINES)
def test_the_graph_switches_modes_when_the_weights_change(tmp_path, plant):
    """The paper's simulation: weights that favour QS for the first step and speed after."""
    config = load_config(overlays=("sim",))
    run = run_walk(config, plant, "sim", "graph")
    assert run.success, run.failure
    assert [s.mode for s in run.steps] == ["QS", "DS", "DS", "DS"]
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("QS", "DS", "weights")]
    assert walked_nodes(run) == ["REST", "SS_RIGHT", "QS", "SS_LEFT", "DS", "SS_RIGHT", "DS",
                                 "SS_LEFT", "DS", "REST"]
    png = plot_graph_path(run, config, tmp_path / "graph.png")
    assert png.stat().st_size > 20000


def test_run_exp1_writes_a_valid_result(tmp_path):
    out = tmp_path / "exp1"
    proc = subprocess.run([sys.executable, "-m", "pivotcpp.cli", "run", "exp1", "--out",
                           str(out), "--no-progress"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "result.json").read_text())
    validate_result(doc)
    assert [r["gait_policy"] for r in doc["runs"]] == ["ds", "qs"]
    assert all(r["success"] for r in doc["runs"])
    assert "| DS |" in (out / "table1.md").read_text()
    for png in ("euler_ds.png", "euler_qs.png", "footprints_ds.png"):
        assert (out / png).stat().st_size > 5000


def test_seeds_walk_in_worker_processes_each_with_its_own_sensor_draws(tmp_path):
    """pivotcpp run walk --seeds 2 --workers 2: two real walks in two processes; each seed's
    sensors draw differently (the wrist noise), both succeed, the table gives the rate."""
    from pivotcpp.experiments.scenarios import run_scenario

    config = load_config(overrides=["walk.policy=ds", "walk.steps=1", "sim.seed=3"])
    result = run_scenario("walk", config, out_dir=tmp_path, progress=False, seeds=2, workers=2)
    runs = result.document["runs"]
    assert [r["name"] for r in runs] == ["walk_s3", "walk_s4"]
    assert all(r["success"] for r in runs), [r["failure"] for r in runs]
    a, b = (np.load(tmp_path / f"{r['name']}_series.npz")["hand_force"] for r in runs)
    n = min(len(a), len(b))
    assert n > 50 and not np.array_equal(a[:n], b[:n])  # the plant differs through the loop
    assert "Success over 2 seeds: 2/2" in result.summary


def test_the_mpc_output_equation_gives_the_hands_the_predicted_motion():
    """hands.velocity = "mpc_output": the hands' feed-forward velocity is the MPC's predicted
    motion, not the reference's. Two controllers, differing in that key alone, ticked on the
    same sensors (a DS step walked by the first): through the lift and the swing they point
    the same way, and differ where the prediction corrects the reference."""
    from pivotcpp import graph, runtime
    from pivotcpp.settings import controller_settings
    from pivotcpp.sim.plant import make_plant

    base = load_config(overrides=["walk.steps=1", "sensing.enabled=false"])
    output = load_config(overrides=["walk.steps=1", "sensing.enabled=false",
                                    "hands.velocity=mpc_output"])
    assert not controller_settings(base, "ds").velocity_from_mpc_output
    assert controller_settings(output, "ds").velocity_from_mpc_output
    with make_plant("hands", base) as plant:
        s = plant.reset()
        walker, other = (runtime.Controller(controller_settings(c, "ds")) for c in (base, output))
        for ctrl in (walker, other):
            ctrl.start(s, graph.WalkTarget(1, 0.0))
        pairs = []
        for _ in range(120):  # 1.2 s: the lift and the swing
            a, b = walker.tick(s), other.tick(s)
            pairs.append((np.asarray(a["hand1_velocity"]), np.asarray(b["hand1_velocity"])))
            s = plant.step(a)
    ref, out = (np.array(v) for v in zip(*pairs, strict=True))
    moving = np.linalg.norm(ref, axis=1) > 0.01  # m/s
    assert moving.sum() > 20
    cos = np.sum(ref[moving] * out[moving], axis=1) / (
        np.linalg.norm(ref[moving], axis=1) * np.linalg.norm(out[moving], axis=1))
    assert np.median(cos) > 0.9  # the same motion ...
    assert np.abs(out[moving] - ref[moving]).max() > 1e-3  # ... not the same numbers


@pytest.mark.parametrize("plant", ENGINES)
@pytest.mark.parametrize("policy", ["ds", "qs"])
def test_two_steps_walk_on_the_mpc_output_equation(policy, plant):
    run = _walk(policy, "hands.velocity=mpc_output", plant=plant)
    assert run.success, run.failure
    for step in run.steps:
        assert abs(step.advance_m - STEP) <= 0.005, step
