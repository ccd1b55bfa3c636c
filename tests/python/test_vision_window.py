"""Rendering only the box (``camera.render_window``): the window that can show the box, the
pixels a whole render gives there, and the same detections and estimates as whole images, in
every plant; the window's arithmetic on known answers; a box out of view gives blank images."""

import numpy as np
import pytest

from pivotcpp import vision
from pivotcpp.bench.vision import HEIGHT, WIDTH, quaternion_angle_deg, walk_frame_pairs
from pivotcpp.config import load_config
from pivotcpp.sim.camera import WINDOW_FILL, WINDOW_MARGIN_PX, Camera
from pivotcpp.sim.plant import make_plant, plant_overlays
from pivotcpp.sim.world import box_corners
from pivotcpp.tags import face_tags

PLANTS = ("hands", "mujoco", "sda5f", "mujoco-sda5f")
FULL_SIZE = (f"camera.width={WIDTH}", f"camera.height={HEIGHT}", "camera.fov_deg=50")


def _config(plant_name: str, *keys: str):
    return load_config(None, [*FULL_SIZE, *keys], overlays=("exp3",) + plant_overlays(plant_name))


def test_window_holds_the_points_and_the_margin_in_whole_pixels():
    cam = Camera(eye=(1.0, 0.0, 1.3), target=(0.0, 0.0, 0.9), fov_deg=50.0)
    point = np.array([[0.0, 0.02, 0.92]])
    u, v = cam.project(point, WIDTH, HEIGHT)[0]
    c0, r0, w, h = cam.window(point, WIDTH, HEIGHT)
    # pixel k covers [k - 1/2, k + 1/2): the point's pixel, WINDOW_MARGIN_PX either side
    assert (c0, r0) == (int(np.floor(u + 0.5)) - WINDOW_MARGIN_PX,
                        int(np.floor(v + 0.5)) - WINDOW_MARGIN_PX)
    assert (w, h) == (2 * WINDOW_MARGIN_PX + 1, 2 * WINDOW_MARGIN_PX + 1)
    assert cam.window(point, WIDTH, HEIGHT, margin=0)[2:] == (1, 1)
    # clipped at the image's edges
    corner = cam.window(np.array([[0.0, 0.02, 0.92], [0.0, -5.0, 0.92]]), WIDTH, HEIGHT)
    assert corner[0] == 0 and corner[2] == int(np.floor(u + 0.5)) + WINDOW_MARGIN_PX + 1
    # a point behind the camera: the whole image; points out of view: nothing
    assert cam.window(np.array([[2.0, 0.0, 1.3]]), WIDTH, HEIGHT) == (0, 0, WIDTH, HEIGHT)
    assert cam.window(np.array([[0.0, 3.0, 0.9]]), WIDTH, HEIGHT) is None


def _estimates(plant, images: dict):
    layout = vision.layout_from_face_tags(face_tags(plant.config.box_size))
    cameras = vision.plant_cameras(plant, WIDTH, HEIGHT)
    estimator = vision.BoxPoseEstimator(layout, list(cameras.values()))
    return estimator.estimate([images[n] for n in cameras], 0.0)


@pytest.mark.parametrize("plant_name", PLANTS)
def test_windowed_frames_have_the_whole_renders_pixels_and_detections(plant_name):
    with make_plant(plant_name, _config(plant_name, "camera.render_window=true")) as plant:
        plant.reset()
        windowed = plant.render_cameras()
        whole = {n: plant.render(WIDTH, HEIGHT, n) for n in plant.camera_views()}
        corners = box_corners(plant.box_state(), plant.config)
        for name, view in plant.camera_views().items():
            c0, r0, w, h = view.window(corners, WIDTH, HEIGHT)
            assert w * h < 0.4 * WIDTH * HEIGHT, (name, w, h)  # what makes it cheaper
            inside = np.zeros((HEIGHT, WIDTH), bool)
            inside[r0:r0 + h, c0:c0 + w] = True
            assert (windowed[name][~inside] == WINDOW_FILL).all()
            diff = np.abs(windowed[name].astype(int) - whole[name].astype(int)).max(axis=-1)
            # the window's pixels are the whole render's, but for a rounding at a few edges
            assert np.count_nonzero(diff[inside] > 2) <= 0.002 * w * h, (name, diff.max())
            ids = sorted(d.id for d in vision.detect(whole[name]))
            assert ids and sorted(d.id for d in vision.detect(windowed[name])) == ids
            for a, b in zip(sorted(vision.detect(whole[name]), key=lambda d: d.id),
                            sorted(vision.detect(windowed[name]), key=lambda d: d.id),
                            strict=True):
                # the few edge pixels that round the other way move a raw corner a little
                # (measured: up to 0.25 px); the fused estimate below far less
                assert np.abs(a.corners - b.corners).max() < 0.5
        a, b = _estimates(plant, whole), _estimates(plant, windowed)
        assert a.valid and b.valid and a.tags_used == b.tags_used
        # a window one pixel off moves the estimate by 2 mm and 0.05-0.1 degrees
        assert quaternion_angle_deg(a.quaternion, b.quaternion) < 0.03
        assert np.linalg.norm(a.position - b.position) < 5e-5


@pytest.mark.parametrize("plant_name", ["hands", "mujoco"])
def test_windowed_estimates_follow_the_whole_images_over_a_walk(plant_name):
    pairs = list(walk_frame_pairs(6, 60, plant_name=plant_name))
    assert len(pairs) == 6
    tilt = [np.degrees(np.arccos(np.clip(1 - 2 * (q[0] ** 2 + q[1] ** 2), -1, 1)))
            for q in (p.truth["box_quaternion"] for p in pairs)]
    assert max(tilt) > 3.0  # frames of the tilted box, not only of it resting
    with make_plant(plant_name, _config(plant_name)) as plant:
        plant.reset()
        for pair in pairs:
            a = _estimates(plant, dict(zip(plant.camera_views(), pair.full, strict=True)))
            b = _estimates(plant, dict(zip(plant.camera_views(), pair.windowed, strict=True)))
            assert a.valid and b.valid and a.tags_used == b.tags_used
            assert quaternion_angle_deg(a.quaternion, b.quaternion) < 0.03
            assert np.linalg.norm(a.position - b.position) < 5e-5


@pytest.mark.parametrize("plant_name", ["hands", "mujoco"])
def test_a_box_out_of_view_gives_blank_frames_and_no_estimate(plant_name):
    # the cameras look level, 0.5 m above the table, with 5 degrees of view: the box is below
    # every image (and in front of the cameras: a box behind one gets the whole image)
    with make_plant(plant_name, _config(plant_name, "camera.target_height=0.5",
                                        "camera.fov_deg=5")) as plant:
        plant.reset()
        images = plant.render_cameras()
        assert all((im == WINDOW_FILL).all() and im.shape == (HEIGHT, WIDTH, 3)
                   for im in images.values())
        assert not _estimates(plant, images).valid


@pytest.mark.parametrize("plant_name", ["hands", "mujoco"])
def test_render_window_off_renders_the_whole_image(plant_name):
    with make_plant(plant_name, _config(plant_name, "camera.render_window=false")) as plant:
        plant.reset()
        images = plant.render_cameras()
        for name in plant.camera_views():
            assert np.array_equal(images[name], plant.render(WIDTH, HEIGHT, name))


def test_a_staged_frame_set_is_the_state_of_its_time_rendered_later():
    # stage_cameras() keeps the state now; render_staged() draws it one camera per call while
    # the plant goes on (the real-time driver renders one camera per period this way); the
    # robot plant inherits it
    with make_plant("mujoco", _config("mujoco")) as plant:
        s = plant.reset()
        weight = plant.config.box_mass * plant.config.sim_gravity / 2
        # the balls lift the box 1 cm, carrying its weight: the scene moves
        command = plant.command_following_box(s["box_position"] + [0.0, 0.0, 0.01],
                                              s["box_quaternion"], squeeze_n=30.0,
                                              extra_force={i: np.array([0.0, 0.0, weight])
                                                           for i in (1, 2)})
        for _ in range(3):
            s = plant.step(command)
        now = plant.render_cameras()
        assert plant.stage_cameras() == list(plant.camera_views())
        assert not plant.frames_due()  # the frame is served, as by render_cameras()
        later = {}
        while (staged := plant.render_staged()) is not None:
            later[staged[0]] = staged[1]
            for _ in range(3):
                s = plant.step(command)
        assert list(later) == list(plant.camera_views())
        moved = plant.render_cameras()
        for name in later:
            assert np.array_equal(later[name], now[name])
        assert any(not np.array_equal(moved[n], now[n]) for n in now)
