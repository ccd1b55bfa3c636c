"""The hands plant is physically sound: scripted (non-MPC) checks in PyBullet DIRECT mode.

Every run is deterministic (PyBullet in DIRECT mode is bit-reproducible), so the numbers below
are what the plant does, not a sample of it.
"""

import ctypes
import math

import numpy as np
import pytest

from pivotcpp.sim import HandsPlant, PlantConfig, box_inertia_diagonal
from pivotcpp.sim.rotation import orientation_error, quat_from_euler, quat_to_matrix
from pivotcpp.tags import face_tags

SQUEEZE_N = 30.0


@pytest.fixture(autouse=True)
def texture_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PIVOTCPP_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture
def plant():
    with HandsPlant() as p:
        p.reset()
        yield p


def _smooth(a):
    a = min(1.0, max(0.0, a))
    return a * a * (3 - 2 * a)


def _hold(plant, seconds, squeeze_n=SQUEEZE_N, ramp_s=0.2):
    """Keep the balls on the box's initial contact points; squeeze ramped over ``ramp_s``."""
    s = plant.reset()
    pos, quat = s["box_position"], s["box_quaternion"]
    T = plant.config.sim_control_period_s
    for k in range(int(round(seconds / T))):
        squeeze = squeeze_n * _smooth((k + 1) * T / ramp_s)
        s = plant.step(plant.command_following_box(pos, quat, squeeze_n=squeeze))
    return s


def test_config_reads_nested_and_dotted_keys_and_rejects_bad_values():
    cfg = PlantConfig.from_mapping({"box": {"size": [0.5, 0.35, 0.25]}, "friction.table": 0.4,
                                    "walk": {"steps": 2}})
    assert cfg.box_size == (0.5, 0.35, 0.25) and cfg.friction_table == 0.4
    assert cfg.substeps == 10
    with pytest.raises(ValueError, match="box.mass"):
        PlantConfig.from_mapping({"box": {"mass": -1.0}})
    with pytest.raises(ValueError, match="box.size"):
        PlantConfig.from_mapping({"box": {"size": [0.5, 0.3]}})
    with pytest.raises(ValueError, match="control_period_s"):
        PlantConfig.from_mapping({"sim": {"control_period_s": 0.0105}})


def test_reset_places_box_on_table_with_true_inertia_and_balls_touching(plant):
    import pybullet as p

    m = plant.measure()
    cfg = plant.config
    assert m["table_contact_vertices"] == [0, 1, 2, 3]
    assert abs(m["box_position"][2] - (0.8 + cfg.box_size[2] / 2)) < 1e-4
    assert m["tilt_deg"] < 0.01
    assert m["hand1_in_contact"] and m["hand2_in_contact"]
    info = p.getDynamicsInfo(plant.box_id, -1, physicsClientId=plant.client)
    assert info[0] == pytest.approx(1.4)
    np.testing.assert_allclose(info[2], box_inertia_diagonal(cfg.box_size, 1.4), rtol=1e-6)
    s = plant.step(plant.command_following_box(m["box_position"], m["box_quaternion"]))
    assert s["t"] == pytest.approx(0.01)
    # ball 1 on the -y face, ball 2 on the +y face, at body x = contact_ahead, z = 0
    np.testing.assert_allclose(s["hand1_position"], [0.2, -0.23, 0.9], atol=2e-4)
    np.testing.assert_allclose(s["hand2_position"], [0.2, 0.23, 0.9], atol=2e-4)


def test_box_at_rest_stays_put_while_squeezed(plant):
    s0 = _hold(plant, 0.3)
    T = plant.config.sim_control_period_s
    pos, quat = s0["box_position"], s0["box_quaternion"]
    for _ in range(int(round(1.0 / T))):
        s = plant.step(plant.command_following_box(pos, quat, squeeze_n=SQUEEZE_N))
    assert np.linalg.norm(s["box_position"] - pos) < 1e-4
    # the measured squeeze is the commanded one, pushing inward (hand 1 along +y), give or take
    # the normal spring (hands.kp_normal, 2000 N/m) on the balls' 0.04 mm sink into the faces
    assert s["hand1_force"][1] == pytest.approx(SQUEEZE_N, abs=0.2)
    assert s["hand2_force"][1] == pytest.approx(-SQUEEZE_N, abs=0.2)
    assert s["hand1_in_contact"] and s["hand2_in_contact"]


def test_measured_hand_forces_carry_the_weight_of_a_lifted_box():
    """The sign check of docs/traps.md ("Contact physics"): contacts through the CoM, box lifted
    2 cm clear of the table;
    the vertical sum of the forces the balls apply on the box is m g."""
    with HandsPlant({"hands": {"contact_ahead": 0.0}}) as plant:
        s = _hold(plant, 0.3)
        cfg = plant.config
        mg = cfg.box_mass * cfg.sim_gravity
        pos0, quat = s["box_position"], s["box_quaternion"]
        T, n = cfg.sim_control_period_s, 40
        for k in range(n + 30):
            a = min(1.0, (k + 1) / n)
            lift = np.array([0, 0, 0.02 * _smooth(a)])
            vel = np.array([0, 0, 0.02 * 6 * a * (1 - a) / (n * T)])
            share = {i: [0, 0, mg / 2 * _smooth(a)] for i in (1, 2)}
            s = plant.step(plant.command_following_box(pos0 + lift, quat, vel, squeeze_n=SQUEEZE_N,
                                                       extra_force=share))
        m = plant.measure()
    assert m["table_contact_vertices"] == [] and s["box_position"][2] - pos0[2] > 0.015
    total = s["hand1_force"] + s["hand2_force"]
    assert total[2] == pytest.approx(mg, rel=0.02)
    assert np.linalg.norm(total[:2]) < 0.02 * mg


def _tilt_about_right_foot(plant, yaw_deg=-12.0, pitch_deg=-5.0, roll_deg=3.0):
    """Scripted step: pitch the front up, roll the left foot up, yaw about the right foot, set
    down. The balls follow the contact points of that ideal motion and turn with the box."""
    cfg = plant.config
    s = plant.reset()
    T = cfg.sim_control_period_s
    mg = cfg.box_mass * cfg.sim_gravity
    half = np.asarray(cfg.box_size) / 2
    right_foot_body = -half  # vertex 0
    foot = s["box_position"] + quat_to_matrix(s["box_quaternion"]) @ right_foot_body
    # statics about the hind edge: the hands carry m g (L/2) / (L/2 + c), half each
    share = mg * half[0] / (half[0] + cfg.hands_contact_ahead) / 2
    phases = (("squeeze", 0.3), ("pitch", 0.6), ("roll", 0.5), ("yaw", 1.5), ("unroll", 0.5),
              ("unpitch", 0.6), ("hold", 0.3))

    def pose(t):
        progress, start = {}, 0.0
        for name, duration in phases:
            progress[name] = _smooth((t - start) / duration)
            start += duration
        lifted = progress["pitch"] - progress["unpitch"]
        q = quat_from_euler(math.radians(roll_deg) * (progress["roll"] - progress["unroll"]),
                            math.radians(pitch_deg) * lifted,
                            math.radians(yaw_deg) * progress["yaw"])
        return foot - quat_to_matrix(q) @ right_foot_body, q, progress["squeeze"], lifted

    h, max_slip, max_tilt, contact_ok = 1e-4, 0.0, 0.0, True
    duration = sum(d for _, d in phases)
    for k in range(int(round(duration / T))):
        t = k * T
        c, q, squeeze, lifted = pose(t)
        c_next, q_next, *_ = pose(t + h)
        c_prev, q_prev, *_ = pose(t - h)
        v = (c_next - c_prev) / (2 * h)
        w = orientation_error(q_next, q_prev) / (2 * h)
        s = plant.step(plant.command_following_box(
            c, q, v, w, squeeze_n=SQUEEZE_N * squeeze,
            extra_force={i: [0, 0, share * lifted] for i in (1, 2)}))
        contact_ok &= s["hand1_in_contact"] and s["hand2_in_contact"]
        m = plant.measure()
        max_tilt = max(max_tilt, m["tilt_deg"])
        if m["vertex_on_table"][0]:
            max_slip = max(max_slip, float(np.linalg.norm((m["box_vertices"][0] - foot)[:2])))
    m = plant.measure()
    return m, max_slip, max_tilt, contact_ok, foot


def test_scripted_tilt_yaws_the_box_about_its_right_foot(plant):
    m, max_slip, max_tilt, contact_ok, foot = _tilt_about_right_foot(plant)
    yaw = math.degrees(m["box_euler"][2])
    final_slip = float(np.linalg.norm((m["box_vertices"][0] - foot)[:2]))
    print(f"yaw {yaw:.3f} deg, right-foot slip final {final_slip * 1e3:.3f} mm, "
          f"max {max_slip * 1e3:.3f} mm, max tilt {max_tilt:.2f} deg")
    assert yaw == pytest.approx(-12.0, abs=1.5)
    assert max_slip < 3e-3 and final_slip < 3e-3
    assert contact_ok
    assert m["table_contact_vertices"] == [0, 1, 2, 3]  # set down flat
    assert 4.0 < max_tilt < 7.0
    # the left foot swung forward by about w sin(12°)
    left_advance = m["box_vertices"][2][0] - (foot[0])
    assert left_advance == pytest.approx(0.4 * math.sin(math.radians(12)), abs=0.01)


def test_two_runs_are_bit_identical():
    poses = []
    for _ in range(2):
        with HandsPlant() as plant:
            s = _hold(plant, 0.3)
            pos, quat = s["box_position"], s["box_quaternion"]
            lift = {i: [0, 0, 4.0] for i in (1, 2)}
            for k in range(30):
                cmd = plant.command_following_box(pos + [0, 0, 0.0005 * k], quat,
                                                  squeeze_n=SQUEEZE_N, extra_force=lift)
                s = plant.step(cmd)
            poses.append(np.r_[s["box_position"], s["box_quaternion"], s["hand1_force"]])
    assert np.array_equal(poses[0], poses[1])
    # and reset() on the same plant starts from the same state
    with HandsPlant() as plant:
        a = plant.reset()
        plant.step(plant.command_following_box(a["box_position"], a["box_quaternion"], squeeze_n=5))
        b = plant.reset()
    assert all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("key, value, message", [
    ("hand1_position", [0.0, float("nan"), 0.9], "hand1_position: non-finite"),
    ("hand2_force", [0.0, 1.0], r"hand2_force: expected shape \(3,\)"),
    ("hand2_quaternion", [0, 0, 0, 0], "hand2_quaternion: must be non-zero"),
    ("hand1_normal", "up", "hand1_normal"),
])
def test_bad_command_raises_value_error_naming_the_key(plant, key, value, message):
    s = plant.measure()
    cmd = plant.command_following_box(s["box_position"], s["box_quaternion"])
    cmd[key] = value
    with pytest.raises(ValueError, match=message):
        plant.step(cmd)
    del cmd[key]
    with pytest.raises(ValueError, match=f"missing '{key}'"):
        plant.step(cmd)
    # the plant is untouched and still steps
    good = plant.command_following_box(s["box_position"], s["box_quaternion"])
    assert plant.step(good)["t"] == pytest.approx(0.01)


def test_box_push_moves_the_box(plant):
    s = plant.measure()
    plant.add_box_force([0.0, 0.0, 0.0])  # a no-op push is fine
    plant.add_box_force([30.0, 0.0, 0.0], duration_s=0.1)
    for _ in range(20):
        plant.step(plant.command_following_box(s["box_position"], s["box_quaternion"]))
    # the balls (no squeeze, only face-tangential PD) hold the box; it moves along x while pushed
    moved = plant.measure()["box_position"] - s["box_position"]
    assert moved[0] > 1e-3
    with pytest.raises(ValueError, match="force_world"):
        plant.add_box_force([1.0, float("inf"), 0.0])


# --------------------------------------------------------------------------- textures
def _detect_tag36h11(gray):
    """Minimal ctypes binding of the apriltag detector: [(id, corners (4, 2))]."""
    lib = ctypes.CDLL("libapriltag.so.3")

    class Image(ctypes.Structure):
        _fields_ = [("width", ctypes.c_int32), ("height", ctypes.c_int32),
                    ("stride", ctypes.c_int32), ("buf", ctypes.POINTER(ctypes.c_uint8))]

    class ZArray(ctypes.Structure):
        _fields_ = [("el_sz", ctypes.c_size_t), ("size", ctypes.c_int), ("alloc", ctypes.c_int),
                    ("data", ctypes.c_void_p)]

    class Detection(ctypes.Structure):
        _fields_ = [("family", ctypes.c_void_p), ("id", ctypes.c_int), ("hamming", ctypes.c_int),
                    ("decision_margin", ctypes.c_float), ("H", ctypes.c_void_p),
                    ("c", ctypes.c_double * 2), ("p", (ctypes.c_double * 2) * 4)]

    for name, res in (("tag36h11_create", ctypes.c_void_p),
                      ("apriltag_detector_create", ctypes.c_void_p),
                      ("apriltag_detector_detect", ctypes.POINTER(ZArray))):
        getattr(lib, name).restype = res
    lib.tag36h11_destroy.argtypes = [ctypes.c_void_p]
    lib.apriltag_detector_destroy.argtypes = [ctypes.c_void_p]
    lib.apriltag_detector_add_family_bits.argtypes = [ctypes.c_void_p, ctypes.c_void_p,
                                                      ctypes.c_int]
    lib.apriltag_detector_detect.argtypes = [ctypes.c_void_p, ctypes.POINTER(Image)]
    lib.apriltag_detections_destroy.argtypes = [ctypes.POINTER(ZArray)]
    gray = np.ascontiguousarray(gray, dtype=np.uint8)
    im = Image(gray.shape[1], gray.shape[0], gray.shape[1],
               gray.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)))
    family, detector = lib.tag36h11_create(), lib.apriltag_detector_create()
    lib.apriltag_detector_add_family_bits(detector, family, 1)
    found = lib.apriltag_detector_detect(detector, ctypes.byref(im))
    out = []
    pointers = ctypes.cast(found.contents.data, ctypes.POINTER(ctypes.POINTER(Detection)))
    for k in range(found.contents.size):
        det = pointers[k].contents
        out.append((det.id, np.array([[det.p[j][0], det.p[j][1]] for j in range(4)])))
    lib.apriltag_detections_destroy(found)
    lib.apriltag_detector_destroy(detector)
    lib.tag36h11_destroy(family)
    return out


def test_rendered_tags_decode_with_their_ids_and_documented_corners(plant):
    width, height = 640, 480
    layout = face_tags(plant.config.box_size)
    m = plant.measure()
    R, pos = quat_to_matrix(m["box_quaternion"]), m["box_position"]
    seen = {}
    for name, camera in plant.camera_views().items():
        image = plant.render(width, height, name)
        assert image.shape == (height, width, 3) and image.dtype == np.uint8
        gray = (image @ np.array([0.299, 0.587, 0.114])).astype(np.uint8)
        for tag_id, corners in _detect_tag36h11(gray):
            face = next(f for f in layout.values() if f.tag_id == tag_id)
            expected = camera.project(pos + face.corners_body() @ R.T, width, height)
            error = np.abs(corners - expected).max()
            seen[(name, face.face)] = error
            assert error < 1.5, (name, face.face, corners, expected)
    print(seen)
    faces_seen = {face for _, face in seen}
    assert {"+x", "+z", "+y", "-y"} <= faces_seen
    # the same frame twice is bit-identical
    assert np.array_equal(plant.render(160, 120), plant.render(160, 120))


def test_plant_reads_the_scenario_config_with_start_pose():
    from pivotcpp.config import load_config

    cfg = load_config(overrides=["box.initial_position=[0.1, -0.05]", "box.initial_yaw_deg=10.0"])
    plant_cfg = PlantConfig.from_mapping(cfg)
    assert plant_cfg.box_size == tuple(cfg["box.size"])
    assert plant_cfg.friction_hand == cfg["friction.hand"]
    with HandsPlant(cfg) as plant:
        m = plant.reset()
        np.testing.assert_allclose(m["box_position"][:2], [0.1, -0.05], atol=1e-4)
        yaw = math.degrees(plant.measure()["box_euler"][2])
        assert yaw == pytest.approx(10.0, abs=0.01)
        assert m["hand1_in_contact"] and m["hand2_in_contact"]


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.12, -0.06, 0.03)])
def test_the_box_rests_on_its_centre_of_mass_wherever_the_key_puts_it(offset):
    """box.com_offset moves the plant's centre of mass, not the box: the box frame (where the
    shapes, the tags and box_state() are) stays at the geometric centre, and the table's normal
    forces press under the centre of mass (their centre of pressure is its projection)."""
    import pybullet as p

    yaw = 30.0
    with HandsPlant({"box.com_offset": list(offset), "box.initial_yaw_deg": yaw}) as plant:
        plant.reset()
        m = plant.measure()
        cfg = plant.config
        np.testing.assert_allclose(m["box_position"], [0.0, 0.0, 0.8 + cfg.box_size[2] / 2],
                                   atol=2e-4)
        assert m["tilt_deg"] < 0.01
        # Both balls touch (an offset makes the box a compound shape in Bullet, whose contact
        # manifold misses the balls' 0.1 mm start gap) and the four bottom vertices stand.
        assert m["hand1_in_contact"] and m["hand2_in_contact"]
        assert m["table_contact_vertices"] == [0, 1, 2, 3]
        R = quat_to_matrix(m["box_quaternion"])
        com = m["box_position"] + R @ np.asarray(offset)
        contacts = p.getContactPoints(bodyA=plant.box_id, bodyB=plant.world.table_id,
                                      physicsClientId=plant.client)
        forces = np.array([pt[9] for pt in contacts])
        points = np.array([pt[5] for pt in contacts])
        pressure = forces @ points / forces.sum()
        np.testing.assert_allclose(pressure[:2], com[:2], atol=3e-3)
        # the box frame's velocity is the centre's: at rest, zero
        assert np.linalg.norm(plant.world.box_state()[2]) < 1e-3
