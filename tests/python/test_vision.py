"""pivotcpp.vision against the PyBullet hands plant (DIRECT mode): the box pose estimated from the
three rendered cameras during a walk matches the plant's ground truth; detection ids, corner order
and tag poses on a plant frame; strided input used in place; the vision thread delivers fresh
estimates, flags stale ones and re-raises its errors; bad images are rejected with errors naming
the argument."""

import time

import numpy as np
import pytest

from pivotcpp import vision
from pivotcpp.bench.vision import BENCH_CONFIG, HEIGHT, WIDTH, euler_error_deg, walk_frames
from pivotcpp.config import load_config
from pivotcpp.sim import HandsPlant
from pivotcpp.tags import face_tags

W, H = WIDTH, HEIGHT  # the benchmark's cameras (walk_frames renders with them)
FRAMES, EVERY = 27, 20  # frame sets over the whole two-step walk (~540 ticks)


@pytest.fixture(scope="module")
def scene():
    """The cameras, the layout and one resting frame set with its ground truth."""
    with HandsPlant(load_config(None, BENCH_CONFIG)) as plant:
        plant.reset()
        views = plant.camera_views()
        cameras = vision.plant_cameras(plant, W, H)
        images = {name: plant.render(W, H, name) for name in views}
        truth = plant.measure()
        tags = face_tags(plant.config.box_size)
    return {"views": views, "cameras": cameras, "images": images, "truth": truth, "tags": tags,
            "layout": vision.layout_from_face_tags(tags)}


@pytest.fixture(scope="module")
def walk(scene):
    """Estimates and ground truth over a walk (lockstep controller, qs policy)."""
    estimator = vision.BoxPoseEstimator(scene["layout"], list(scene["cameras"].values()))
    out = []
    for t, images, truth in walk_frames(FRAMES, EVERY):
        out.append((estimator.estimate(images, t), truth))
    return out


def test_walk_estimates_match_the_plant(walk):
    assert len(walk) >= FRAMES - 1  # the walk lasts long enough to give them
    assert all(e.valid for e, _ in walk)
    assert all(e.cameras_used == 3 for e, _ in walk)
    euler = np.array([euler_error_deg(e.euler, truth["box_euler"]).max() for e, truth in walk])
    position = np.array([np.linalg.norm(e.position - truth["box_position"]) for e, truth in walk])
    assert np.median(euler) <= 0.5, euler
    assert np.percentile(euler, 99) <= 1.5, euler
    assert np.median(position) <= 0.003, position
    # The frames are worth it: the box tilted and turned during the walk.
    angles = np.degrees(np.array([truth["box_euler"] for _, truth in walk]))
    assert np.ptp(angles[:, 1]) > 2.0 or np.ptp(angles[:, 0]) > 2.0
    assert np.ptp(angles[:, 2]) > 2.0
    assert all(e.timestamp_s == pytest.approx(truth["t"]) for e, truth in walk)


def test_detections_on_a_plant_frame_have_the_face_ids_and_corner_order(scene):
    cam = scene["views"]["front"]
    by_id = {t.tag_id: t for t in scene["tags"].values()}
    truth = scene["truth"]
    from pivotcpp.sim.rotation import quat_to_matrix
    R, p = quat_to_matrix(truth["box_quaternion"]), truth["box_position"]
    detections = vision.detect(scene["images"]["front"])
    assert [d.id for d in detections] == [0, 4]  # the +x face and the top
    for d in detections:
        projected = cam.project(p + by_id[d.id].corners_body() @ R.T, W, H)
        assert d.corners.shape == (4, 2)
        # Corner k is the projection of FaceTag.corners_body()[k] (half-pixel conventions aside).
        dist = np.linalg.norm(d.corners[:, None, :] - projected[None, :, :], axis=2)
        assert list(np.argmin(dist, axis=1)) == [0, 1, 2, 3]
        assert dist.diagonal().max() < 1.5
        assert d.hamming == 0 and d.decision_margin > 50


def test_tag_pose_from_detect_with_intrinsics(scene):
    cam, model = scene["views"]["front"], scene["cameras"]["front"]
    tag = scene["tags"]["+x"]
    truth = scene["truth"]
    from pivotcpp.sim.rotation import quat_to_matrix
    R = quat_to_matrix(truth["box_quaternion"])
    centre_world = truth["box_position"] + R @ tag.center_body
    centre_cam = (cam.world_to_opencv() @ np.r_[centre_world, 1.0])[:3]
    (d,) = [d for d in vision.detect(scene["images"]["front"], intrinsics=model.K,
                                     tag_size=tag.size_m) if d.id == 0]
    assert d.has_pose
    assert np.linalg.norm(d.t_camera_tag - centre_cam) < 0.005
    # tag z (into the box) = −normal, seen from the camera. One ~70 px tag seen nearly head-on
    # tilts poorly (1.6° here): the box estimate's fusion and joint refinement are what fix it.
    normal_cam = cam.world_to_opencv()[:3, :3] @ (R @ tag.normal_body)
    assert np.degrees(np.arccos(np.clip(-d.R_camera_tag[:, 2] @ normal_cam, -1, 1))) < 3.0


def test_strided_grey_is_used_in_place_and_rgb_is_converted(scene):
    rgb = scene["images"]["front_left"]
    grey = np.ascontiguousarray(rgb[:, :, 0])  # the plant's images are grey in all channels
    wide = np.zeros((H, W + 64), np.uint8)
    wide[:, :W] = grey
    plain = vision.detect(grey)
    strided = vision.detect(wide[:, :W])
    colour = vision.detect(rgb)
    assert [d.id for d in plain] == [d.id for d in strided] == [d.id for d in colour] == [0, 2, 4]
    for a, b, c in zip(plain, strided, colour):
        np.testing.assert_array_equal(a.corners, b.corners)
        np.testing.assert_allclose(a.corners, c.corners, atol=0.05)


def _poll(thread, now, timeout=5.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        r = thread.read(now)
        if r.fresh:
            return r
        time.sleep(0.002)
    return thread.read(now)


def test_vision_thread_delivers_estimates_and_flags_stale_ones(scene):
    cams = list(scene["cameras"].values())
    images = [scene["images"][n].copy() for n in scene["cameras"]]
    with vision.VisionThread(scene["layout"], cams, period_s=0.005, max_age_s=0.1) as vt:
        assert vt.read(0.0).stale  # nothing yet
        vt.write_frames(images, 3.0)
        for im in images:  # copied: the thread does not see later changes
            im[:] = 0
        r = _poll(vt, 3.05)
        assert r.fresh and not r.stale
        assert r.estimate.valid and r.estimate.timestamp_s == 3.0
        assert r.age_s == pytest.approx(0.05)
        err = euler_error_deg(r.estimate.euler, scene["truth"]["box_euler"]).max()
        assert err < 0.5
        again = vt.read(3.5)
        assert not again.fresh and again.stale
        stats = vt.stats()
    assert not vt.running
    assert stats["frames_written"] == 1 and stats["frames_processed"] == 1
    assert stats["valid_estimates"] == 1
    assert 0 < stats["detect_p50_s"] <= stats["detect_p99_s"]


def test_vision_thread_error_is_reraised_by_stop(scene):
    cams = list(scene["cameras"].values())
    images = [scene["images"][n] for n in scene["cameras"]]
    vt = vision.VisionThread(scene["layout"], cams, period_s=1e-4, max_consecutive_overruns=2)
    vt.start()
    t0 = time.monotonic()
    while not vt.failed and time.monotonic() - t0 < 10.0:
        vt.write_frames(images, 0.0)
    assert vt.failed
    with pytest.raises(RuntimeError, match="watchdog"):
        vt.stop()
    vt.stop()  # once only


@pytest.mark.parametrize("image, error, words", [
    (np.zeros((48, 64), np.float32), TypeError, "uint8"),
    (np.zeros((48, 64, 2), np.uint8), ValueError, "(H, W, 3)"),
    (np.zeros(64, np.uint8), ValueError, "(H, W)"),
    (np.zeros((0, 64), np.uint8), ValueError, "non-empty"),
    (np.zeros((48, 64, 3), np.uint8)[:, :, 1], ValueError, "contiguous"),
    (np.zeros((48, 64, 3), np.uint8)[:, ::2], ValueError, "contiguous"),
    (np.zeros((48, 64), np.uint8).T, ValueError, "contiguous"),
    ([[0, 1], [2, 3]], TypeError, "numpy uint8 array"),
])
def test_detect_rejects_bad_images(image, error, words):
    with pytest.raises(error, match="image") as info:
        vision.detect(image)
    assert words in str(info.value)


def test_estimate_box_rejects_bad_arguments(scene):
    cams = list(scene["cameras"].values())
    images = [scene["images"][n] for n in scene["cameras"]]
    with pytest.raises(ValueError, match=r"one image per camera \(3\), got 2"):
        vision.estimate_box(images[:2], cams, scene["layout"])
    with pytest.raises(TypeError, match=r"images\[1\]: expected dtype uint8"):
        vision.estimate_box([images[0], images[1].astype(float), images[2]], cams,
                            scene["layout"])
    with pytest.raises(TypeError, match=r"layout\[0\].*no 'tag_id'"):
        vision.estimate_box(images, cams, [object()])
    with pytest.raises(TypeError, match=r"cameras\[0\]"):
        vision.estimate_box(images, ["front"], scene["layout"])
    with pytest.raises(ValueError, match="twice"):
        vision.BoxTagLayout(list(scene["tags"].values()) * 2)
    with pytest.raises(ValueError, match="intrinsics and tag_size"):
        vision.detect(images[0], intrinsics=cams[0].K)
    with pytest.raises(ValueError, match=r"K: expected K \(3, 3\)"):
        vision.CameraModel(np.eye(2), np.eye(4))
    with pytest.raises(ValueError, match="decimate"):
        vision.detect(images[0], decimate=0.5)


def test_estimate_box_accepts_face_tags_directly(scene):
    names = list(scene["cameras"])
    e = vision.estimate_box([scene["images"][n] for n in names], list(scene["cameras"].values()),
                            scene["tags"], timestamp_s=1.25)
    assert e.valid and e.timestamp_s == 1.25 and e.tags_used == 8 and e.tags_rejected == 0
    assert euler_error_deg(e.euler, scene["truth"]["box_euler"]).max() < 0.5
    d = e.as_dict()
    assert set(d) >= {"position", "quaternion", "euler", "valid", "tags_used", "cameras_used"}


def test_resting_box_position_is_within_half_a_millimetre():
    """The cameras' intrinsics and the detector's pixel convention agree: a 0.5 px disagreement
    puts the estimated position ~1.7 mm off (docs/traps.md)."""
    from pivotcpp.config import load_config
    from pivotcpp.sim.plant import make_plant
    from pivotcpp.tags import face_tags

    with make_plant("hands", load_config(None, [], overlays=("exp1",))) as plant:
        plant.reset()
        views = plant.camera_views()
        names = list(views)
        estimator = vision.BoxPoseEstimator(
            vision.layout_from_face_tags(face_tags(plant.config.box_size)),
            [vision.camera_model(views[n], plant.config.camera_width,
                                 plant.config.camera_height) for n in names],
            vision.estimator_settings())
        images = plant.render_cameras()
        estimate = estimator.estimate([images[n] for n in names], 0.0)
        truth = plant.measure()
    assert estimate.valid
    assert np.linalg.norm(estimate.position - truth["box_position"]) < 5e-4


def test_calibration_error_shifts_the_box_but_does_not_turn_it():
    """The estimator's cameras drawn off by the calibration error at its defaults (what a
    checkerboard calibration leaves, docs/plant.md), six draws, the resting box: refined camera
    by camera and averaged by information, the orientation stays within 0.25°; one rigid fit to
    all three cameras at once turns it to reconcile their errors (docs/vision.md,
    "Refinement")."""
    from pivotcpp import model
    from pivotcpp.experiments.sensing import plant_and_believed_cameras

    config = load_config(None, [], overlays=("exp1",))
    assert min(config[f"camera.calibration_{k}"] for k in ("position_m", "angle_deg", "focal",
                                                          "center_px")) > 0
    layout = vision.layout_from_face_tags(face_tags(config["box.size"]))
    errors = {True: [], False: []}
    with HandsPlant(config) as plant:
        plant.reset()
        images = plant.render_cameras()
        truth = model.rotation_from_quaternion(plant.measure()["box_quaternion"])
        for seed in range(6):
            cameras, believed = plant_and_believed_cameras(plant, {**config, "sim.seed": seed})
            for per_camera in (True, False):
                settings = vision.estimator_settings()
                settings.fusion.refine_per_camera = per_camera
                e = vision.BoxPoseEstimator(layout, believed, settings).estimate(
                    [images[n] for n in cameras], 0.0)
                assert e.valid and e.cameras_used == 3
                R = model.rotation_from_quaternion(e.quaternion)
                turn = model.log_rotation(R @ truth.T)
                errors[per_camera].append(np.degrees(np.linalg.norm(turn)))
    assert max(errors[True]) < 0.25, errors
    assert np.mean(errors[False]) > np.mean(errors[True]) + 0.2, errors
