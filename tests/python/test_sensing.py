"""Sensing mode in closed loop (issue 5): the controller walks the box from the cameras' AprilTag
estimate, the hands' kinematics and the wrist forces only — never the plant's ground truth —
and sees a bottle (force), a push (vision) and a push the table carries (the difference of the
hands' force residuals; the switching controller stops and waits it out), measured in the plant.
"""

from __future__ import annotations

import numpy as np
import pytest

from pivotcpp.config import load_config
from pivotcpp.experiments import driver

ENGINES = ["hands", "mujoco"]  # the same controller and settings in each physics engine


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


@pytest.mark.parametrize("plant", ENGINES)
def test_a_walk_from_the_cameras_alone(controller_inputs, plant):
    cfg = load_config(None, ["sensing.enabled=true", "camera.rate_hz=10"], overlays=("exp1",))
    run = driver.run_walk(cfg, plant, "ds", "ds")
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


@pytest.mark.parametrize("plant", ENGINES)
def test_a_bottle_is_felt_the_graph_switches_and_the_load_is_learnt(plant):
    cfg = load_config(None, ["walk.steps=2", "camera.rate_hz=10", "disturbance.bottle.mass=2.0"],
                      overlays=("exp2",))
    run = driver.run_walk(cfg, plant, "graph", "graph")
    assert run.success, run.failure
    (bottle,) = run.disturbances
    assert bottle.kind == "bottle" and bottle.mass_kg == 2.0
    assert bottle.detected_t is not None and bottle.detected_t - bottle.t < 0.15
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("DS", "QS", "force")]
    assert [s.mode for s in run.steps] == ["DS", "QS"]


@pytest.mark.parametrize("reaim", [True, False], ids=["reaimed", "landed-as-planned"])
def test_a_bottle_felt_mid_landing_is_landed_in_qs(reaim):
    """A 1.0 kg bottle is felt late (the residual creeps over its threshold ~0.5 s after it
    is set, in the middle of the second swing's DS landing). Held and learnt, the swing then
    lands where the re-planned path would, in QS, and touches down quietly; landed in DS as
    first planned (detection.hold_reaim = false), its foot slides on touchdown."""
    cfg = load_config(None, ["walk.steps=2", "disturbance.bottle.mass=1.0",
                             f"detection.hold_reaim={str(reaim).lower()}"], overlays=("exp2",))
    run = driver.run_walk(cfg, "hands", "graph", "graph")
    (bottle,) = run.disturbances
    assert bottle.detected_t is not None and bottle.detected_t - bottle.t > 0.3, "felt late"
    second = run.steps[1]
    assert second.t_start < bottle.detected_t < second.t_end, "during the second swing"
    assert run.holds is not None and run.holds["count"] == 1
    if reaim:
        assert run.success, run.failure
        assert [s.mode for s in run.steps] == ["DS", "QS"]
        assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
            ("DS", "QS", "force")]
    else:
        assert not run.success and "as it landed" in run.failure, run.failure
        assert [s.mode for s in run.steps] == ["DS", "DS"]


@pytest.mark.parametrize("plant, carried", [("hands", False), ("mujoco", True)])
def test_without_learning_the_heavy_bottle_drags_the_box_in_pybullet(plant, carried):
    """The same walk with sensing.load_adapt_s = 0. In PyBullet the hands sag under the unknown
    load and a landing foot of the box slides on the table (what the learnt load prevents). In
    MuJoCo the same walk succeeds: its grip gives less under a load, and its landings touch down
    later (docs/results.md, "The second engine"). Either outcome flipping is a change to look
    at."""
    cfg = load_config(None, ["walk.steps=2", "camera.rate_hz=10", "disturbance.bottle.mass=2.0",
                             "sensing.load_adapt_s=0"], overlays=("exp2",))
    run = driver.run_walk(cfg, plant, "graph", "graph")
    if carried:
        assert run.success, run.failure
    else:
        assert not run.success and ("dragged" in run.failure or "slid" in run.failure), \
            run.failure


@pytest.mark.parametrize("plant", ENGINES)
def test_a_push_is_seen_by_the_cameras(plant):
    """exp3's push with the hands' force difference turned off: the cameras alone see it (the
    paper's Experiment 3), the graph stops, re-plans and walks on to the target."""
    cfg = load_config(None, ["walk.steps=2", "sensing.force_difference_thr_n=1000"],
                      overlays=("exp3",))
    run = driver.run_walk(cfg, plant, "exp3", "graph")
    assert run.success, run.failure
    (push,) = run.disturbances
    assert push.kind == "push" and push.detected_t is not None
    assert push.detected_t - push.t < 0.15
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("DS", "QS", "vision")]
    assert run.holds is not None and run.holds["count"] == 1
    assert run.final_position_error_m < 0.02


@pytest.mark.parametrize("plant", ENGINES)
def test_exp3s_push_is_felt_by_the_hands_before_the_cameras_see_it(plant):
    """The same push with every detector: the pitch in the grip loads the hands unevenly, and the
    force difference crosses its threshold 20 ms after the push begins, a camera frame earlier
    than the vision detection above."""
    cfg = load_config(None, ["walk.steps=2"], overlays=("exp3",))
    run = driver.run_walk(cfg, plant, "exp3", "graph")
    assert run.success, run.failure
    (push,) = run.disturbances
    assert push.detected_t is not None and push.detected_t - push.t < 0.05
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("DS", "QS", "force")]
    assert run.final_position_error_m < 0.02


@pytest.fixture
def learnt_load(monkeypatch):
    """The controller's learnt load per hand at its last tick, N."""
    last = {}
    original = driver.runtime.Controller

    class Learning(original):
        def tick(self, sensors):
            command = super().tick(sensors)
            last["n"] = np.array(self.estimate["learnt_load_n"])
            return command

    monkeypatch.setattr(driver.runtime, "Controller", Learning)
    return last


def test_a_bottle_nobody_feels_is_learnt_slowly(learnt_load):
    """exp2's 0.5 kg bottle under QS only: the hands carry about 3 N of its 4.9 N, under the 5 N
    threshold, so no detection ever starts the fast learning. The slow one
    (sensing.load_track_s) learns it over the walk and the box ends on its target; without it
    the compliant hands sag under the load for 10 s and the box ends about 6 mm off (3 mm with
    it; before the hands held the box across the grip, hands.kp_normal, about 1 cm off)."""
    base = ["walk.policy=qs", "disturbance.bottle.mass=0.5"]
    ends = {}
    for tau in (3.0, 0.0):
        cfg = load_config(None, base + [f"sensing.load_track_s={tau}"], overlays=("exp2",))
        run = driver.run_walk(cfg, "hands", "qs", "qs")
        assert run.detections == [], "nobody feels it"
        ends[tau] = run.final_position_error_m
        if tau > 0.0:
            assert run.success, run.failure
            assert 2.0 < learnt_load["n"].sum() < 0.5 * 9.81, learnt_load["n"]
        else:
            assert np.all(learnt_load["n"] == 0.0)
    assert ends[0.0] > ends[3.0] + 0.002, ends


@pytest.fixture
def balls_in_the_box_frame(monkeypatch):
    """Where the plant's balls are in the box's true frame, and where the controller believes
    they touch (its estimate's contact points), after the walk: (true [2, 3], believed [2, 3])."""
    from pivotcpp.sim.rotation import quat_to_matrix

    last = {}
    plant_factory, controller = driver.make_plant, driver.runtime.Controller

    class Tracking(controller):
        def tick(self, sensors):
            command = super().tick(sensors)
            last["believed"] = np.array(self.estimate["contact_points_body"])
            return command

    def make_plant(name, config):
        manager = plant_factory(name, config)

        class Wrapped:
            def __enter__(self):
                plant = manager.__enter__()
                step = plant.step

                def recording_step(command):
                    s = step(command)
                    R = quat_to_matrix(s["box_quaternion"])
                    last["true"] = np.array([R.T @ (s[f"hand{i}_position"] - s["box_position"])
                                             for i in (1, 2)])
                    return s

                plant.step = recording_step
                return plant

            def __exit__(self, *exc):
                return manager.__exit__(*exc)

        return Wrapped()

    monkeypatch.setattr(driver, "make_plant", make_plant)
    monkeypatch.setattr(driver.runtime, "Controller", Tracking)
    return last


@pytest.mark.parametrize("track", [True, False])
def test_exp3_in_qs_as_the_paper_ran_it(balls_in_the_box_frame, track):
    """exp3's push while the box walks in QS (graph.beta_g = 0), every detector on: the force
    difference fires first, the walk stops, and the pitch in the grip slides one ball ~1 cm up
    its face. The controller re-estimates where each ball touches (sensing.contact_track_s) and
    walks on in QS to the target; with the nominal points it presses the box to the pose where
    the slid ball would sit at its nominal point, and a later QS landing slides (10.8 mm)."""
    cfg = load_config(None, ["walk.steps=2", "graph.beta_g=0",
                             f"sensing.contact_track_s={0.2 if track else 0.0}"],
                      overlays=("exp3",))
    run = driver.run_walk(cfg, "hands", "exp3", "graph")
    (push,) = run.disturbances
    assert push.detected_t is not None and push.detected_t - push.t < 0.05
    assert run.detections[0]["cause"] == "force"
    assert [s.mode for s in run.steps] == ["QS", "QS"]
    true, believed = balls_in_the_box_frame["true"], balls_in_the_box_frame["believed"]
    along = (true - believed)[:, [0, 2]]  # components on the faces (x, z of the body frame)
    assert np.abs(true[:, 2]).max() > 0.005, "the push slid a ball along its face"
    if track:
        assert run.success, run.failure
        assert np.abs(along).max() < 0.0015, (true, believed)
        assert run.final_position_error_m < 0.005
    else:
        assert not run.success and "slid" in run.failure, run.failure
        assert np.abs(along).max() > 0.005


# A push the table carries: down on the top's hind edge during the second step's swing, 17 N and
# 11 deg off vertical (trial 21 of `pivotcpp sweep --seed 1 --draw narrow`, without its noise
# and scales). It turns the box by less than the vision threshold and hardly changes what the
# hands carry in sum, but it presses the swinging foot onto the table.
PUSH_ON_THE_SWING = ["walk.steps=2", "disturbance.push.force=17.0",
                     "disturbance.push.direction=[-0.087, -0.175, -0.981]",
                     "disturbance.push.t=1.36"]


def test_a_push_the_table_carries_is_felt_between_the_hands_and_waited_out():
    cfg = load_config(None, PUSH_ON_THE_SWING, overlays=("exp3",))
    run = driver.run_walk(cfg, "hands", "graph", "graph")
    assert run.success, run.failure
    (push,) = run.disturbances
    assert push.detected_t is not None and push.detected_t - push.t < 0.05
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("DS", "QS", "force")]
    assert run.holds is not None and run.holds["count"] == 1
    assert cfg["detection.hold_min_s"] <= run.holds["held_s"] <= cfg["detection.hold_max_s"]
    assert run.to_json()["holds"] == {"count": 1, "held_s": run.holds["held_s"]}


@pytest.mark.parametrize("extra, policy", [
    (["detection.hold=false"], "graph"),  # seen, re-planned, but the swing goes on
    (["sensing.force_difference_thr_n=1000"], "graph"),  # not seen at all
    (["detection.hold=false"], "ds"),  # DS only without the hold: seen, walks on
], ids=["no-hold", "no-difference-detector", "ds-only-no-hold"])
def test_without_the_difference_detector_or_the_hold_the_pushed_foot_drags(extra, policy):
    """The push on the second swing (PUSH_ON_THE_SWING) presses the swinging foot onto the
    table: unseen, or seen without stopping, the swing drags it."""
    cfg = load_config(None, PUSH_ON_THE_SWING + extra, overlays=("exp3",))
    run = driver.run_walk(cfg, "hands", policy, policy)
    assert not run.success and ("dragged" in run.failure or "slid" in run.failure), run.failure
    assert run.holds is None
    (push,) = run.disturbances
    assert (push.detected_t is None) == ("sensing.force_difference_thr_n=1000" in extra)


@pytest.mark.parametrize("policy", ["ds", "graph"])
def test_every_policy_stops_on_the_pushed_swing_and_walks_on(policy):
    """The same push with the hold (every policy's, docs/sensing.md): the hands stand still
    while it lasts and the walk ends on target, DS only included."""
    cfg = load_config(None, PUSH_ON_THE_SWING, overlays=("exp3",))
    run = driver.run_walk(cfg, "hands", policy, policy)
    assert run.success, run.failure
    assert run.holds is not None and run.holds["count"] == 1
    if policy == "ds":
        assert {s.mode for s in run.steps} == {"DS"}


@pytest.mark.parametrize("kp_normal", [2000.0, 0.0])
def test_the_hands_hold_a_box_pushed_sideways_into_a_held_face(kp_normal):
    """15 N for 0.2 s into the -y face at the hand, in the second step of a 4-step switching
    walk: with the normal spring (hands.kp_normal) and the controller's normal targets the hands
    carry the push and the support foot stays put; with pure force control along the normals
    the box and both balls yield together and the foot slides about 2 cm."""
    cfg = load_config(None, ["walk.steps=4", "disturbance.push.force=15.0",
                             "disturbance.push.direction=[0.0, 1.0, 0.0]",
                             "disturbance.push.t=2.0", "disturbance.push.duration=0.2",
                             "disturbance.push.point=[0.2, 0.0, 0.0]",
                             f"hands.kp_normal={kp_normal}"])
    run = driver.run_walk(cfg, "hands", "pushed", "graph")
    slip = max(phase["max_slip_m"] for phase in run.phases)
    if kp_normal > 0:
        assert run.success, run.failure
        assert slip < 0.004, slip
    else:
        assert not run.success and "slid" in run.failure, run.failure
        assert slip > 0.01, slip


@pytest.mark.parametrize("plant_name", ["hands", "mujoco"])
def test_a_threaded_feed_delivers_the_same_estimates_no_sooner(plant_name):
    """The real-time driver's feed (the C++ vision thread estimates): each estimate is the one
    the feed computes itself from the same frame, and reaches the sensors no sooner than the
    latency model says (later when the thread is slower than the plant's clock)."""
    import time

    from pivotcpp.experiments.sensing import SensingFeed
    from pivotcpp.sim.plant import make_plant

    cfg = load_config(None, [], overlays=("exp1",))
    deliveries = {}
    for threaded in (False, True):
        with make_plant(plant_name, cfg) as plant:
            s = plant.reset()
            feed = SensingFeed(plant, cfg, threaded=threaded)
            got = deliveries[threaded] = {}
            try:
                feed.capture(s["t"], immediate=True)
                for _ in range(40):  # 0.4 s at rest, held: six frame sets at 15 Hz
                    s = plant.step(plant.command_following_box(s["box_position"],
                                                               s["box_quaternion"]))
                    if threaded:
                        time.sleep(0.002)  # the thread works on the other core meanwhile
                    feed.capture(s["t"])
                    e = feed.current
                    if e is not None and e.timestamp_s not in got:
                        got[e.timestamp_s] = (s["t"], np.asarray(e.position).copy())
            finally:
                feed.close()
    sync, thread = deliveries[False], deliveries[True]
    assert len(sync) >= 6 and len(thread) >= 5
    assert set(thread) <= set(sync)  # frames of the same times ...
    for t_frame, (arrived, position) in thread.items():
        assert arrived >= sync[t_frame][0] - 1e-9  # ... no sooner than the latency model
        assert arrived >= t_frame + cfg["sensing.vision_latency_s"] - 1e-9 or t_frame == 0.0
        assert np.allclose(position, sync[t_frame][1], atol=1e-9)  # ... the same estimate
