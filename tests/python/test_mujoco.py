"""The ``mujoco`` plant (pivotcpp.sim.mujoco_hands) against physics and against the PyBullet
hands plant: Coulomb's law in its contacts, a box at rest carried by the table, the wrist forces
equal to the contact forces, a bottle landing on the top by contact, a push moving the box, the
cameras giving the box's pose, and a closed-loop walk succeeding under the unchanged controller
(docs/plant.md, "The MuJoCo plant")."""

import json

import numpy as np
import pytest

from pivotcpp import vision
from pivotcpp.config import load_config
from pivotcpp.sim.config import PlantConfigError
from pivotcpp.sim.mujoco_hands import coulomb_slide, mjcf
from pivotcpp.sim.plant import make_plant
from pivotcpp.tags import face_tags

G = 9.81


def _hold(plant, seconds, squeeze=30.0):
    """Steps the plant with both balls following the box, squeezing; returns the last sensors."""
    s = None
    for _ in range(int(round(seconds / plant.config.sim_control_period_s))):
        s = plant.step(plant.command_following_box(*plant.box_state(), squeeze_n=squeeze))
    return s


@pytest.mark.parametrize("ratio", [0.5, 0.9])
def test_a_box_pushed_below_its_friction_limit_does_not_creep(ratio):
    """Coulomb: no slip below μ m g. MuJoCo's soft friction creeps; with the chosen contacts
    (mujoco.* in configs/paper.toml) 0.5 s at 90 % of the limit creeps under 0.01 mm (with
    MuJoCo's default solref of 20 ms it creeps 0.03 mm, docs/plant.md)."""
    out = coulomb_slide(None, ratio, 0.5)
    assert out["coulomb_m"] == 0.0
    assert abs(out["slid_m"]) < 1e-5


@pytest.mark.parametrize("ratio", [1.1, 1.25])
def test_a_box_pushed_beyond_its_friction_limit_slides_as_coulomb_says(ratio):
    """Above μ m g the box accelerates at F/m − μ g: the slide after 0.5 s within 1.5 %."""
    out = coulomb_slide(None, ratio, 0.5)
    assert out["coulomb_m"] > 0.05
    assert out["slid_m"] == pytest.approx(out["coulomb_m"], rel=0.015)


def test_coulomb_slide_follows_the_table_friction():
    """The same push slides a box on a slipperier table farther (the pair friction is the
    table's: the box's geoms carry 0)."""
    grippy = coulomb_slide({"friction.table": 0.5}, 1.2, 0.3)
    slippery = coulomb_slide({"friction.table": 0.3}, 1.2, 0.3)
    # the same ratio of a smaller μ: Coulomb's slide scales with μ
    assert slippery["slid_m"] == pytest.approx(grippy["slid_m"] * 0.3 / 0.5, rel=0.03)


def test_the_box_rests_on_its_four_bottom_vertices_and_resets_bit_identically():
    with make_plant("mujoco", None) as plant:
        first = plant.reset()
        truth = plant.measure()
        _hold(plant, 0.2)
        second = plant.reset()
    assert truth["table_contact_vertices"] == [0, 1, 2, 3]
    assert truth["tilt_deg"] < 0.01
    # the table carries the box's weight (the balls, not yet squeezing, carry nothing)
    total = sum(truth["table_contact_normal_force"].values())
    assert total == pytest.approx(plant.config.box_mass * G, rel=0.02)
    for key, value in first.items():
        np.testing.assert_array_equal(value, second[key], err_msg=key)


def test_the_wrist_forces_are_the_contact_forces_of_the_squeeze():
    """Each ball presses its face with the commanded 30 N (less the small damping of a
    settled ball) and the two forces cancel along the grip."""
    with make_plant("mujoco", None) as plant:
        plant.reset()
        s = _hold(plant, 0.5)
        R = np.eye(3)
        f1, f2 = s["hand1_force"], s["hand2_force"]
    assert s["hand1_in_contact"] and s["hand2_in_contact"]
    assert f1 @ R[:, 1] == pytest.approx(30.0, rel=0.01)  # hand 1 on −y pushes +y
    assert f2 @ R[:, 1] == pytest.approx(-30.0, rel=0.01)
    assert abs(f1[1] + f2[1]) < 0.1


def test_a_bottle_lands_on_the_top_and_the_table_carries_it():
    cfg = load_config(None, ["disturbance.bottle.mass=1.5", "disturbance.bottle.t=0.1",
                             "disturbance.bottle.drop=0.02"])
    with make_plant("mujoco", cfg) as plant:
        plant.reset()
        _hold(plant, 1.0)
        truth = plant.measure()
        applied = plant.disturbances_applied
    assert [d["kind"] for d in applied] == ["bottle"]
    assert truth["bottle_on_box"] and truth["bottle_in_contact"]
    total = sum(truth["table_contact_normal_force"].values())
    # box and bottle on the table, less what the balls' friction holds (the balls follow the
    # box and carry at most a few newtons of it)
    assert total == pytest.approx((plant.config.box_mass + 1.5) * G, abs=4.0)


def test_a_push_moves_the_box_and_is_recorded():
    with make_plant("mujoco", None) as plant:
        plant.reset()
        start = plant.box_state()[0]
        plant.push_box([80.0, 0.0, 0.0], 0.1)
        for _ in range(20):  # the balls follow the box without squeezing: the push wins
            plant.step(plant.command_following_box(*plant.box_state(), squeeze_n=0.0))
        moved = plant.box_state()[0] - start
    assert moved[0] > 2e-3
    assert abs(moved[1]) < 0.2 * moved[0]


def test_the_cameras_give_the_resting_box_within_two_tenths_of_a_millimetre():
    """MuJoCo's renderer with MujocoCamera.intrinsics: the principal point at ((W − 1)/2,
    (H − 1)/2) (a half-pixel error puts the box ~1.7 mm off, docs/traps.md)."""
    with make_plant("mujoco", load_config(None, [], overlays=("exp1",))) as plant:
        plant.reset()
        cameras = vision.plant_cameras(plant, plant.config.camera_width,
                                       plant.config.camera_height)
        names = list(cameras)
        estimator = vision.BoxPoseEstimator(
            vision.layout_from_face_tags(face_tags(plant.config.box_size)),
            list(cameras.values()), vision.estimator_settings())
        images = plant.render_cameras()
        estimate = estimator.estimate([images[n] for n in names], 0.0)
        truth = plant.measure()
        seg = plant.segmentation()
    assert estimate.valid and estimate.tags_used >= 6
    assert np.linalg.norm(estimate.position - truth["box_position"]) < 2e-4
    assert {images[n].shape for n in names} == {(plant.config.camera_height,
                                                 plant.config.camera_width, 3)}
    assert (seg == plant.box_body).any() and (seg == -1).any()


def test_the_unchanged_controller_walks_the_box_in_mujoco(tmp_path):
    """Closed loop, the cameras on (sensing): two DS steps of exp1 succeed by the plant's
    verdict, the steps as long as the paper's within the tolerance."""
    from pivotcpp.cli import main

    code = main(["run", "walk", "--plant", "mujoco", "--config",
                 "python/pivotcpp/configs/exp1.toml", "--set", "walk.policy=ds",
                 "--set", "walk.steps=2", "--out", str(tmp_path), "--no-progress"])
    result = json.loads((tmp_path / "result.json").read_text())
    run = result["runs"][0]
    assert code == 0 and result["plant"] == "mujoco"
    assert run["success"], run["failure"]
    assert run["sensing"]["frames"] > 10 and run["sensing"]["invalid_frames"] == 0
    assert [s["mode"] for s in run["steps"]] == ["DS", "DS"]


def test_the_mjcf_is_generated_from_the_configuration():
    import mujoco  # after pivotcpp, which chose MuJoCo's headless backend (MUJOCO_GL=egl)

    text = mjcf({"box.mass": 2.5, "box.size": [0.5, 0.3, 0.25]})
    for name in ('name="box"', 'name="hand1"', 'name="hand2"', 'name="front"',
                 'name="table"'):
        assert name in text
    model = mujoco.MjModel.from_xml_string(text)  # the MJCF stands on its own
    assert model.body("box").mass[0] == pytest.approx(2.5)
    assert model.geom("box").size == pytest.approx([0.25, 0.15, 0.125])


def test_the_mujoco_plant_refuses_a_gui_with_a_way_out():
    with pytest.raises(PlantConfigError, match="sim.gui.*headless.*--plant hands"):
        make_plant("mujoco", {"sim.gui": True})


@pytest.mark.parametrize("plant_name, contacts", [("hands", [0, 1, 2, 3]), ("mujoco", [])])
def test_a_box_held_just_above_the_table_is_on_it_by_the_gap_measure(plant_name, contacts):
    """sim.contact_measure: the balls, on the faces' centres (hands.contact_ahead = 0), lift
    the box 0.2-0.4 mm (their feedforward carries its weight). By the gap all four bottom
    vertices are on the table in either engine (within hands.contact_tolerance = 1 mm). By
    the contacts, MuJoCo has none (it reports contacts while shapes overlap) and Bullet keeps
    all four: its contact manifold keeps a point from its touch until it is farther than the
    tolerance (docs/plant.md, "Which vertices are on the table")."""
    found = {}
    for measure in ("contacts", "gap"):
        with make_plant(plant_name, {"sim.contact_measure": measure,
                                     "hands.contact_ahead": 0.0}) as plant:
            plant.reset()
            pos, quat = plant.box_state()[:2]
            weight = {i: np.array([0.0, 0.0, plant.config.box_mass * G / 2]) for i in (1, 2)}
            lifted = pos + np.array([0.0, 0.0, 4e-4])
            for _ in range(30):
                plant.step(plant.command_following_box(lifted, quat, squeeze_n=30.0,
                                                       extra_force=weight))
            truth = plant.measure()
        height = truth["box_position"][2] - plant.config.box_size[2] / 2 - 0.8
        assert 1e-4 < height < 8e-4, height
        assert not truth["table_contact_normal_force"] or max(
            truth["table_contact_normal_force"].values()) == 0.0
        found[measure] = truth["table_contact_vertices"]
    assert found == {"contacts": contacts, "gap": [0, 1, 2, 3]}


def test_the_engine_probe_prints_the_docs_coulomb_rows():
    """tools/engine_probe.py (the commands docs/plant.md and docs/results.md quote) runs: the
    slides it prints follow Coulomb's law as the test above asserts."""
    import os
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    # the package as this test imports it (installed by make setup, or PYTHONPATH=python)
    out = subprocess.run([sys.executable, str(root / "tools" / "engine_probe.py"), "coulomb"],
                         capture_output=True, text=True, timeout=120, env=dict(os.environ),
                         cwd=root)
    assert out.returncode == 0, out.stderr
    rows = re.findall(r"([\d.]+) x mu m g: slid\s+([-\d.]+) mm, Coulomb\s+([\d.]+) mm", out.stdout)
    assert [r[0] for r in rows] == ["0.5", "0.9", "1.1", "1.25"]
    for _, slid, coulomb in rows:
        assert abs(float(slid) - float(coulomb)) <= 0.015 * float(coulomb) + 0.01
