"""Sensor noise and injected faults (issue 6, section 2): what the channel between the plant and
the controller does to the sensors and images (known answers), and closed-loop walks under each
fault, judged by the plant: the box is never dropped and the walk completes."""

from __future__ import annotations

import numpy as np
import pytest

from pivotcpp import vision
from pivotcpp._core import qp, runtime
from pivotcpp.config import ConfigError, load_config
from pivotcpp.experiments import driver
from pivotcpp.experiments.faults import SensorChannel, check_fault_config
from pivotcpp.sim import HandsPlant
from pivotcpp.tags import face_tags


def _sensors(t):
    return {"t": t, "hand1_force": np.array([0.0, 30.0, 0.0]),
            "hand2_force": np.array([0.0, -30.0, 0.0]), "hand1_position": np.zeros(3)}


# ---------------------------------------------------------------------------- the channel
# The sensor models off: the channel then passes the plant's sensors through unless a fault is on.
IDEAL = ["noise.force_std_n=0", "noise.image_std=0", "ft.rate_hz=0", "ft.bandwidth_hz=0",
         "ft.bias_walk_n=0"]


def test_ideal_sensors_and_no_fault_change_nothing():
    assert SensorChannel(load_config()).enabled  # the defaults: the realistic sensors
    channel = SensorChannel(load_config(None, IDEAL))
    assert not channel.enabled
    s = _sensors(1.0)
    out = channel.sensors(s)
    assert all(np.array_equal(out[k], s[k]) for k in s)


def test_force_noise_has_the_configured_spread_and_is_repeatable():
    cfg = load_config(None, ["noise.force_std_n=2.0", "sim.seed=7"])
    draws = np.array([SensorChannel(cfg).sensors(_sensors(0.0))["hand1_force"]
                      for _ in range(3)])
    assert np.array_equal(draws[0], draws[1])  # same seed, same first draw
    channel = SensorChannel(cfg)
    f = np.array([channel.sensors(_sensors(0.01 * k))["hand2_force"] for k in range(4000)])
    assert np.allclose(f.mean(axis=0), [0.0, -30.0, 0.0], atol=0.15)
    assert np.allclose(f.std(axis=0), 2.0, rtol=0.05)
    other = SensorChannel(load_config(None, ["noise.force_std_n=2.0", "sim.seed=8"]))
    assert not np.array_equal(other.sensors(_sensors(0.0))["hand1_force"], draws[0])


def test_spike_offset_and_nan_act_in_their_windows_only():
    cfg = load_config(None, [*IDEAL, "fault.force_spike_t=1.0", "fault.force_spike_s=0.02",
                             "fault.force_spike_n=[0, 0, 50]", "fault.force_offset_t=0.5",
                             "fault.force_offset_n=[1, 2, 3]", "fault.force_hand=2",
                             "fault.nan_t=2.0", "fault.nan_s=0.01", "fault.nan_sensor=hand1_force"])
    channel = SensorChannel(cfg)
    seen = {round(t, 2): channel.sensors(_sensors(t)) for t in np.arange(0.0, 2.5, 0.01)}
    base = np.array([0.0, -30.0, 0.0])
    assert np.array_equal(seen[0.49]["hand2_force"], base)
    assert np.array_equal(seen[0.5]["hand2_force"], base + [1, 2, 3])
    for t in (1.0, 1.01):
        assert np.array_equal(seen[t]["hand2_force"], base + [1, 2, 53])
    assert np.array_equal(seen[1.02]["hand2_force"], base + [1, 2, 3])
    assert np.array_equal(seen[0.99]["hand1_force"], [0.0, 30.0, 0.0])  # the other hand
    assert np.isnan(seen[2.0]["hand1_force"]).all()
    assert np.isfinite(seen[1.99]["hand1_force"]).all()
    assert np.isfinite(seen[2.01]["hand1_force"]).all()
    assert [(a["kind"], a["t"]) for a in channel.applied] == [
        ("force_offset", 0.5), ("force_spike", 1.0), ("nan", 2.0)]


def test_a_nan_in_a_sensor_the_plant_lacks_is_named():
    channel = SensorChannel(load_config(None, ["fault.nan_t=0", "fault.nan_sensor=box_quaternion"]))
    with pytest.raises(ValueError, match="fault.nan_sensor = 'box_quaternion'.*no such key"):
        channel.sensors(_sensors(0.0))


ORACLE = "sensing.enabled=false"  # the controller on the plant's state (pivotcpp run --oracle)


def test_faults_the_run_cannot_inject_are_refused():
    with pytest.raises(ValueError, match="fault.camera_dropout_t.*sensing.enabled = true"):
        check_fault_config(load_config(None, ["fault.camera_dropout_t=1", ORACLE]), realtime=False)
    with pytest.raises(ValueError, match="fault.occluded_face.*sensing.enabled"):
        check_fault_config(load_config(None, ['fault.occluded_face="+z"', ORACLE]),
                           realtime=False)
    # Image noise is on by default (the realistic sensors): without the cameras there is nothing
    # to add it to, and that is not an error.
    check_fault_config(load_config(None, ["noise.image_std=3", ORACLE]), realtime=False)
    with pytest.raises(ValueError, match="fault.overrun_t.*--realtime"):
        check_fault_config(load_config(None, ["fault.overrun_t=1"]), realtime=False)
    with pytest.raises(ValueError, match="box_quaternion.*sensing mode"):
        check_fault_config(load_config(None, ["fault.nan_t=1", "fault.nan_sensor=box_quaternion"]),
                           realtime=False)  # the default: the cameras' estimate
    check_fault_config(load_config(None, ["fault.nan_t=1", "fault.nan_sensor=box_quaternion",
                                          ORACLE]),
                       realtime=False)  # the plant's state is the controller's input here
    with pytest.raises(ValueError, match="fault.qp_t.*lockstep"):
        check_fault_config(load_config(None, ["fault.qp_t=1"]), realtime=True)
    with pytest.raises(ConfigError, match="fault.occluded_face"):
        load_config(None, ["fault.occluded_face=top"])
    with pytest.raises(ConfigError, match="fault.camera_dropout_s"):
        load_config(None, ["fault.camera_dropout_s=0"])


@pytest.fixture(scope="module")
def camera_frames():
    """The plant's images of the resting box, its cameras and the box's true pose."""
    cfg = load_config(None, ["camera.width=320", "camera.height=240", "camera.fov_deg=30"])
    with HandsPlant(cfg) as plant:
        plant.reset()
        images = plant.render_cameras()
        cams = vision.plant_cameras(plant, 320, 240)
        truth = plant.measure()
    from pivotcpp._core import model

    pose = (truth["box_position"], np.asarray(model.rotation_from_quaternion(
        np.asarray(truth["box_quaternion"], float))))
    return cfg, images, cams, pose


def _tag_ids(image):
    return {d.id for d in vision.detect(image)}


def test_an_occluded_tag_is_gone_from_every_image_and_the_others_stay(camera_frames):
    cfg, images, cams, pose = camera_frames
    ids = {name: _tag_ids(img) for name, img in images.items()}
    tags = face_tags(cfg["box.size"])
    seen = set().union(*ids.values())
    face = next(f for f, tag in tags.items() if tag.tag_id in seen)
    hidden = tags[face].tag_id
    channel = SensorChannel(load_config(None, [f"fault.occluded_face=\"{face}\"",
                                               "sensing.enabled=true"]))
    out = channel.images(0.0, images, cams, pose)
    for name in images:
        after = _tag_ids(out[name])
        assert hidden not in after
        assert after == ids[name] - {hidden}, name  # only that tag is covered
    assert channel.applied[0]["kind"] == "occlusion"


def test_a_dropout_gives_no_frames_and_image_noise_has_its_spread(camera_frames):
    cfg, images, cams, pose = camera_frames
    channel = SensorChannel(load_config(None, ["fault.camera_dropout_t=1.0",
                                               "fault.camera_dropout_s=0.5",
                                               "noise.image_std=4", "sensing.enabled=true"]))
    assert channel.images(1.0, images, cams, pose) is None
    assert channel.images(1.49, images, cams, pose) is None
    out = channel.images(1.5, images, cams, pose)
    assert out is not None and channel.dropped_frames == 2
    name = next(iter(images))
    diff = out[name].astype(float) - images[name].astype(float)
    mid = (images[name] > 20) & (images[name] < 235)  # unclipped pixels
    assert abs(diff[mid].std() - 4.0) < 0.3 and abs(diff[mid].mean()) < 0.2
    assert out[name].dtype == np.uint8 and out[name].shape == images[name].shape


def test_image_noise_goes_on_the_rendered_window_only(camera_frames):
    # camera.render_window: the plant renders the box's window, the rest is flat grey with
    # nothing to read; the noise goes where the pixels are, and a camera that rendered nothing
    # gets none
    cfg, images, cams, pose = camera_frames
    channel = SensorChannel(load_config(None, ["noise.image_std=4", "sensing.enabled=true"]))
    first, second = list(images)[:2]
    h, w = images[first].shape[:2]
    window = (w // 4, h // 3, w // 2, h // 3)
    out = channel.images(0.0, images, cams, pose,
                         windows={first: window, second: (0, 0, 0, 0)})
    c0, r0, ww, hh = window
    inside = np.zeros((h, w), bool)
    inside[r0:r0 + hh, c0:c0 + ww] = True
    diff = out[first].astype(float) - images[first].astype(float)
    assert (diff[~inside] == 0).all()
    mid = inside[..., None] & (images[first] > 20) & (images[first] < 235)
    assert abs(diff[mid].std() - 4.0) < 0.3 and abs(diff[mid].mean()) < 0.2
    assert np.array_equal(out[second], images[second])
    third = [n for n in images if n not in (first, second)]
    for name in third:  # no window given: the whole image
        assert (out[name].astype(int) != images[name].astype(int)).mean() > 0.5


# ---------------------------------------------------------------------------- the controller
def test_the_qp_iteration_cap_can_be_changed_but_not_to_zero():
    ctrl = runtime.Controller(runtime.ControllerSettings())
    default = ctrl.qp_max_iterations
    ctrl.set_qp_max_iterations(3)
    assert ctrl.qp_max_iterations == 3 and default != 3
    with pytest.raises(ValueError, match="max_iterations must be > 0, got 0"):
        ctrl.set_qp_max_iterations(0)
    ctrl.inject_qp_fault(qp.Status.infeasible, 1.0)  # accepted before start


# ---------------------------------------------------------------------------- closed loop
ENGINES = ("hands", "mujoco")  # each fault walked in both physics engines
engines = pytest.mark.parametrize("engine", ENGINES)


def _walk(sets, policy="graph", overlays=("exp3",), realtime=False, *, engine):
    """A 2-step walk from the cameras (exp3's small, 15 Hz cameras) without the push."""
    base = ["walk.steps=2", "disturbance.push.force=0"] if "exp3" in overlays else ["walk.steps=2"]
    cfg = load_config(None, base + list(sets), overlays=overlays)
    return driver.run_walk(cfg, engine, "fault", policy, realtime=realtime)


def _completed(run):
    assert run.success, run.failure
    assert run.max_tilt_deg < 20 and run.final_position_error_m < 0.02


@pytest.mark.slow
@engines
def test_a_half_second_camera_dropout_is_bridged_by_the_hands(engine):
    run = _walk(["fault.camera_dropout_t=0.8", "fault.camera_dropout_s=0.5"], engine=engine)
    _completed(run)
    assert [a["kind"] for a in run.faults["applied"]] == ["camera_dropout"]
    assert 7 <= run.faults["dropped_frames"] <= 8  # 0.5 s at 15 Hz
    # Bridged without a false alarm when the frames came back.
    assert [s.mode for s in run.steps] == ["DS", "DS"]
    assert run.faults["statuses"].get("bad_sensors", 0) == 0


@pytest.mark.slow
@engines
def test_an_occluded_tag_leaves_the_walk_unchanged(engine):
    run = _walk(["fault.occluded_face=\"+z\""], engine=engine)
    _completed(run)
    assert [s.mode for s in run.steps] == ["DS", "DS"]
    assert run.sensing["invalid_frames"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("fault", [
    ["fault.force_spike_t=1.0", "fault.force_spike_n=[0, 0, 60]"],
    ["fault.force_offset_t=0.0", "fault.force_offset_n=[0, 0, 3]"],
    ["noise.force_std_n=1.0", "noise.image_std=2"],
], ids=["spike", "offset", "noise"])
@engines
def test_wrist_force_faults_and_noise_do_not_drop_the_box(fault, engine):
    _completed(_walk(fault, engine=engine))


@pytest.mark.slow
@pytest.mark.parametrize("seconds", [0.01, 0.05, 0.5])
@engines
def test_nan_sensor_samples_hold_the_previous_command(seconds, engine):
    """A glitch coasts on the last command; longer, the hands hold and, back, the plan waits for
    the time they held (without that, half a second ahead the support foot slipped 57 mm)."""
    run = _walk(["fault.nan_t=1.0", f"fault.nan_s={seconds}"], overlays=("exp1",),
                engine=engine)
    _completed(run)
    ticks = round(seconds / 0.01)
    assert run.faults["statuses"]["bad_sensors"] == ticks
    assert run.faults["controller"]["bad_sensor_ticks"] == ticks
    coast = runtime.ControllerSettings().blind_coast_s
    held = seconds - coast if seconds - coast > 0.005 else 0.0
    assert run.faults["controller"]["postponed_s"] == pytest.approx(held, abs=1e-9)
    # No false alarm from the controller's own stop and restart: DS all the way.
    assert [s.mode for s in run.steps] == ["DS", "DS"] and not run.mode_switches


@pytest.mark.slow
@pytest.mark.parametrize("t", [1.0, 1.5])
@engines
def test_an_infeasible_qp_falls_back_and_the_graph_slows_to_qs(t, engine):
    run = _walk([f"fault.qp_t={t}", "fault.qp_s=0.2", "fault.qp_kind=infeasible"],
                overlays=("exp1",), engine=engine)
    _completed(run)
    c = run.faults["controller"]
    assert c["qp_failures"] == 20 and c["qp_failure_onsets"] == 1
    assert c["last_qp_failure"] == "infeasible"
    assert [(m.from_mode, m.to_mode, m.cause) for m in run.mode_switches] == [
        ("DS", "QS", "solver")]
    clean = _walk([], overlays=("exp1",), engine=engine)
    assert run.duration_s > clean.duration_s + 0.5  # slower: QS


@pytest.mark.slow
@engines
def test_a_capped_qp_falls_back_and_the_walk_completes(engine):
    run = _walk(["fault.qp_t=0.6", "fault.qp_s=0.5", "fault.qp_kind=max_iterations",
                 "fault.qp_max_iterations=1"], overlays=("exp1",), engine=engine)
    _completed(run)
    c = run.faults["controller"]
    assert c["qp_failures"] > 0 and c["last_qp_failure"] == "max_iterations"
    assert run.mode_switches and run.mode_switches[0].cause == "solver"


@pytest.mark.slow
@engines
def test_tick_overruns_in_the_realtime_thread_are_ridden_out(engine):
    run = _walk(["fault.overrun_t=1.0", "fault.overrun_extra_s=0.005", "fault.overrun_ticks=10",
                 ORACLE],  # --realtime runs against the plant's state
                policy="ds", overlays=("exp1",), realtime=True, engine=engine)
    _completed(run)
    assert run.faults["injected_overruns"] == 10
    assert run.realtime["overruns"] >= 10


def test_the_command_line_refuses_a_fault_it_cannot_inject_in_one_line():
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "pivotcpp.cli", "run", "exp1", "--set",
                           "fault.overrun_t=1", "--no-progress", "--out", "unused-dir"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "pivotcpp: error: fault.overrun_t overruns the controller thread's ticks: run with "
        "--realtime (or unset the key)"]


def test_the_documented_fault_matrix_covers_every_fault_and_renders():
    from pivotcpp.experiments.fault_matrix import MATRIX, case_config, matrix_markdown
    from pivotcpp.experiments.faults import FAULT_KINDS

    keys = {s.split("=")[0] for *_, sets, _p, _r in MATRIX for s in sets}
    prefix = {"camera_dropout": "fault.camera_dropout_t", "occlusion": "fault.occluded_face",
              "force_spike": "fault.force_spike_t", "force_offset": "fault.force_offset_t",
              "nan": "fault.nan_t", "qp": "fault.qp_t", "overrun": "fault.overrun_t"}
    assert set(prefix) == set(FAULT_KINDS)
    assert all(prefix[k] in keys for k in FAULT_KINDS)
    # Every case is one the driver walks: --realtime refuses the cameras.
    for name, overlays, sets, _policy, realtime in MATRIX:
        config = case_config(overlays, sets)
        assert not (realtime and config["sensing.enabled"]), f"{name}: the driver refuses it"
    row = {"case": "x", "policy": "graph", "realtime": False, "success": False,
           "failure": "the box tipped over", "duration_s": 1.0, "final_position_error_m": 0.002,
           "modes": ["DS"], "switches": [{"t": 1.2, "cause": "solver"}],
           "statuses": {"ok": 3, "qp_not_solved": 2}, "dropped_frames": 4,
           "thread_overruns": None}
    line = matrix_markdown([row]).splitlines()[2]
    assert line == ("| x | graph | FAIL: the box tipped over | 1.00 | 2.0 | DS | solver at 1.20 s "
                    "| qp_not_solved 2; 4 frame sets dropped |")
