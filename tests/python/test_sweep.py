"""Monte Carlo sweeps (``pivotcpp sweep``, issue 6): the draw is deterministic and independent
of the number and order of trials; an interrupted sweep resumes losing and repeating nothing
and refuses a file written by another sweep; summary.json counts what trials.jsonl holds; a
trial that raises is recorded; the process pool and Ray give the same outcomes.

The closed-loop trials walk two steps with small cameras (a few seconds each)."""

from __future__ import annotations

import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from fake_records import fake_record
from pivotcpp.config import load_config
from pivotcpp.experiments import sweep, sweep_draw, sweep_summary, sweep_wide

CHEAP = ("walk.steps=2", "camera.width=160", "camera.height=120", "camera.rate_hz=10")
CHEAP_SETS = tuple(arg for key in CHEAP for arg in ("--set", key))
VOLATILE = ("wall_s", "finished_at")  # what may differ between two runs of the same trial


def pivotcpp(*args):
    return subprocess.run([sys.executable, "-m", "pivotcpp.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600)


def read_lines(path):
    return [json.loads(raw) for raw in path.read_text().splitlines()]


def outcome(line, policy):
    return {k: v for k, v in line[policy].items() if k not in VOLATILE}


def cheap_config(*more):
    return load_config(None, [*CHEAP, *more], overlays=("exp3",))


# ---- the draw -------------------------------------------------------------------------------

def test_a_trials_draw_depends_on_its_seed_and_index_only():
    cfg = cheap_config()
    forward = [sweep.draw_trial(7, i, cfg, "narrow") for i in range(40)]
    backward = [sweep.draw_trial(7, i, cfg, "narrow") for i in reversed(range(40))][::-1]
    assert forward == backward
    assert sweep.draw_trial(7, 5, cfg, "narrow") == forward[5]
    assert sweep.draw_trial(8, 5, cfg, "narrow") != forward[5]
    assert forward[5] != forward[6]
    bounds = {name: (lo, hi) for name, lo, hi, _ in sweep.DRAW_VARIABLES}
    for d in forward:
        draw, over = d["draw"], d["overrides"]
        # One disturbance per trial: the other one's magnitude is 0 in the configuration.
        if draw["kind"] == "bottle":
            assert over["disturbance.bottle.mass"] > 0 and over["disturbance.push.force"] == 0
            assert draw["push_force_n"] is None
        else:
            assert over["disturbance.push.force"] > 0 and over["disturbance.bottle.mass"] == 0
            assert draw["bottle_mass_kg"] is None
            assert over["disturbance.push.direction"][2] < 0  # pressing down
        for name in ("bottle_mass_kg", "bottle_t_s", "push_force_n", "push_tilt_deg",
                     "push_t_s"):
            if draw[name] is not None:
                assert bounds[name][0] <= draw[name] <= bounds[name][1]
        assert 0.8 * 1.4 <= over["box.mass"] <= 1.2 * 1.4
        assert 0.8 * 0.5 <= over["friction.table"] <= 1.2 * 0.5
        assert 0.8 * 0.8 <= over["friction.hand"] <= 1.2 * 0.8
    # The +-20 % scales apply to the configured nominal, the rest of the draw is unchanged.
    heavy = sweep.draw_trial(7, 5, cheap_config("box.mass=2.0"), "narrow")["draw"]
    assert heavy["box_mass_kg"] / 2.0 == pytest.approx(forward[5]["draw"]["box_mass_kg"] / 1.4)
    assert {k: v for k, v in heavy.items() if k != "box_mass_kg"} == {
        k: v for k, v in forward[5]["draw"].items() if k != "box_mass_kg"}


def test_bottles_and_pushes_come_at_even_odds():
    cfg = cheap_config()
    kinds = [sweep.draw_trial(1, i, cfg, "narrow")["draw"]["kind"] for i in range(400)]
    assert 160 <= kinds.count("bottle") <= 240  # binomial(400, 1/2): +-4 sigma


def test_noise_is_drawn_whether_or_not_it_applies(monkeypatch):
    cfg = cheap_config()
    with_noise = sweep.draw_trial(3, 4, cfg, "narrow")
    assert (with_noise["draw"]["force_std_n"] is not None) == sweep.noise_available()
    assert ("noise.force_std_n" in with_noise["overrides"]) == sweep.noise_available()
    monkeypatch.setattr(sweep_draw, "noise_available", lambda: False)
    without = sweep.draw_trial(3, 4, cfg, "narrow")
    assert without["draw"]["force_std_n"] is None and without["draw"]["image_std"] is None
    assert "noise.force_std_n" not in without["overrides"]
    # The other variables do not move when the noise keys come or go.
    rest = {k: v for k, v in with_noise["draw"].items() if k not in ("force_std_n", "image_std")}
    assert rest == {k: v for k, v in without["draw"].items()
                    if k not in ("force_std_n", "image_std")}


def test_wilson_interval_known_values():
    # Wilson (1927) score interval, 95 %: 95 of 100 -> [0.8882, 0.9785]; 0 of 2 -> [0, 0.6576].
    assert sweep.wilson_interval(95, 100) == pytest.approx((0.88825, 0.97846), abs=5e-5)
    assert sweep.wilson_interval(0, 2) == pytest.approx((0.0, 0.65762), abs=5e-5)
    assert sweep.wilson_interval(2, 2)[1] == 1.0


# ---- a closed-loop sweep, interrupted and resumed --------------------------------------------

@pytest.fixture(scope="module")
def resumed(tmp_path_factory):
    """Two trials on the process pool; the last line cut in half (a kill while writing it);
    then the same command with --trials 3."""
    out = tmp_path_factory.mktemp("sweep")
    common = ("--seed", "1", "--out", out, "--workers", "2", "--draw", "narrow", *CHEAP_SETS,
              "--no-progress")
    first = pivotcpp("sweep", "--trials", "2", *common)
    assert first.returncode == 0, first.stderr
    path = out / sweep.TRIALS_NAME
    raw = path.read_bytes().splitlines(keepends=True)
    assert len(raw) == 2
    path.write_bytes(raw[0] + raw[1][: len(raw[1]) // 2])
    second = pivotcpp("sweep", "--trials", "3", *common)
    assert second.returncode == 0, second.stderr
    return SimpleNamespace(out=out, path=path, first_raw=raw,
                           first=[json.loads(r) for r in raw], second=second)


def test_resume_loses_nothing_and_repeats_nothing(resumed):
    after = resumed.path.read_bytes()
    assert after.endswith(b"\n")
    lines = read_lines(resumed.path)
    assert sorted(line["trial"] for line in lines) == [0, 1, 2]
    # The complete line stayed as it was; the cut one was run again, with the same outcome.
    assert after.startswith(resumed.first_raw[0])
    cut = resumed.first[1]
    (rerun,) = [line for line in lines if line["trial"] == cut["trial"]]
    assert rerun["draw"] == cut["draw"]
    for policy in sweep.DEFAULT_POLICIES:
        assert outcome(rerun, policy) == outcome(cut, policy)
    # The new trial's draw is the one draw_trial gives it: it does not depend on N.
    (third,) = [line for line in lines if line["trial"] == 2]
    assert third["draw"] == sweep.draw_trial(1, 2, cheap_config(), "narrow")["draw"]
    for line in lines:
        assert line["error"] is None, line["error"]
        for policy in sweep.DEFAULT_POLICIES:
            assert isinstance(line[policy]["success"], bool)
            assert line[policy]["success"] == (line[policy]["failure"] is None)
            assert line[policy]["duration_s"] > 0
    assert "3 of 3 trials" in resumed.second.stdout


def test_summary_counts_what_the_trials_file_holds(resumed):
    lines = read_lines(resumed.path)
    summary = json.loads((resumed.out / sweep.SUMMARY_NAME).read_text())
    assert summary["trials"] == len(lines) == 3 and summary["seed"] == 1
    for policy in sweep.DEFAULT_POLICIES:
        wins = sum(line[policy]["success"] for line in lines)
        assert summary["successes"][policy] == wins
        assert summary["success_rate"][policy] == wins / 3
        assert summary["wilson95"][policy] == list(sweep.wilson_interval(wins, 3))
        failures = sum(summary["failures_by_reason"][policy].values())
        assert failures == 3 - wins
    for kind in ("bottle", "push"):
        assert summary["by_kind"][kind]["trials"] == sum(
            line["draw"]["kind"] == kind for line in lines)
    assert summary["config"]["walk"]["steps"] == 2
    assert summary["plots"], "no plot written"
    for name in summary["plots"]:
        assert (resumed.out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Monte Carlo sweep: 3 of 3 trials" in (resumed.out / "summary.md").read_text()


@pytest.mark.parametrize("change, fragment", [
    (("--seed", "2"), "--seed 1"),
    (("--seed", "1", "--set", "box.mass=2.0"), "another configuration"),
])
def test_a_sweep_does_not_resume_another_sweeps_file(resumed, change, fragment):
    before = resumed.path.read_bytes()
    proc = pivotcpp("sweep", "--trials", "4", "--out", resumed.out, *CHEAP_SETS, *change,
                    "--no-progress")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pivotcpp: error:"), proc.stderr
    assert fragment in lines[0]
    assert resumed.path.read_bytes() == before


def test_ray_gives_the_process_pools_outcomes(resumed, tmp_path):
    proc = pivotcpp("sweep", "--trials", "2", "--seed", "1", "--out", tmp_path, "--ray",
                    "local", "--draw", "narrow", *CHEAP_SETS, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    by_ray = {line["trial"]: line for line in read_lines(tmp_path / sweep.TRIALS_NAME)}
    assert sorted(by_ray) == [0, 1]
    for line in resumed.first:
        other = by_ray[line["trial"]]
        assert other["draw"] == line["draw"]
        for policy in sweep.DEFAULT_POLICIES:
            assert outcome(other, policy) == outcome(line, policy)
    assert json.loads((tmp_path / sweep.SUMMARY_NAME).read_text())["backend"] == "ray local"


# ---- trials that raise ----------------------------------------------------------------------

def flaky_driver(config, plant_name, name, policy, progress=None, video=None):
    """A plant-free driver (picklable by reference for the workers): trial 1 raises, the
    others succeed with the switching controller and drag a corner with DS only."""
    if name.startswith("trial1_"):
        raise RuntimeError("the plant caught fire")
    return fake_record(name, policy, modes=["DS", "DS"],
                       failure=None if policy == "graph" else "a corner dragged 7.7 mm")


def test_a_trial_that_raises_is_recorded_and_the_sweep_goes_on(tmp_path):
    result = sweep.run_sweep(cheap_config(), trials=3, seed=0, out_dir=tmp_path, workers=2,
                             progress=False, run_walk=flaky_driver)
    lines = {line["trial"]: line for line in read_lines(tmp_path / sweep.TRIALS_NAME)}
    assert sorted(lines) == [0, 1, 2]
    for policy in sweep.DEFAULT_POLICIES:
        assert lines[1][policy]["error"] == "RuntimeError: the plant caught fire"
    assert "the plant caught fire" in lines[1]["error"]
    for i in (0, 2):
        assert lines[i]["error"] is None
        assert lines[i]["graph"]["success"] and not lines[i]["ds"]["success"]
    summary = result.summary
    assert result.errors == summary["errors"] == 1
    assert summary["successes"] == {"graph": 2, "ds": 0}
    assert summary["failures_by_reason"]["ds"] == {"a corner dragged # mm": 2,
                                                   "raised RuntimeError": 1}
    assert summary["failures_by_reason"]["graph"] == {"raised RuntimeError": 1}


def believing_driver(config, plant, name, policy, gui, video):
    """A fake walk whose failure text says what the plant's box weighs and what the controller
    believes it weighs."""
    return fake_record(name, policy, failure=f"plant {config['box.mass']!r} believed "
                                             f"{config['model.box.mass']!r}")


@pytest.mark.parametrize("believed", [None, 1.4])
def test_the_controller_knows_the_drawn_box_unless_its_model_is_set(tmp_path, believed):
    more = () if believed is None else (f"model.box.mass={believed}",)
    sweep.run_sweep(cheap_config(*more), trials=2, seed=0, out_dir=tmp_path, workers=1,
                    progress=False, run_walk=believing_driver, draw="narrow")
    for line in read_lines(tmp_path / sweep.TRIALS_NAME):
        drawn = line["draw"]["box_mass_kg"]
        assert drawn != 1.4
        expected = drawn if believed is None else believed
        assert line["ds"]["failure"] == f"plant {drawn!r} believed {expected!r}", line["ds"]


def test_a_bad_config_is_refused_before_any_trial(tmp_path):
    # The bottle's place is off the 0.6 x 0.4 m top: the configuration refuses it.
    proc = pivotcpp("sweep", "--trials", "2", "--out", tmp_path / "out", "--workers", "1",
                    *CHEAP_SETS, "--set", "disturbance.bottle.position=[0.5,0.0]", "--no-progress")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert "disturbance.bottle.position = [0.5, 0.0] must be on the box's top" in line
    assert not (tmp_path / "out").exists()


def test_a_plant_that_refuses_the_config_is_an_error_line_and_exit_1(tmp_path):
    # The robot stands too far from the box to reach it: the plant raises for every walk.
    proc = pivotcpp("sweep", "--trials", "2", "--out", tmp_path, "--workers", "1", *CHEAP_SETS,
                    "--plant", "sda5f", "--set", "sda5f.base_position=[2.5,0.0,0.25]",
                    "--no-progress")
    assert proc.returncode == 1, proc.stderr
    lines = read_lines(tmp_path / sweep.TRIALS_NAME)
    assert sorted(line["trial"] for line in lines) == [0, 1]
    for line in lines:
        assert line["graph"]["error"].startswith("PlantConfigError: sda5f: the arm_"), line
        assert "cannot reach the box" in line["graph"]["error"]
    summary = json.loads((tmp_path / sweep.SUMMARY_NAME).read_text())
    assert summary["errors"] == 2 and summary["successes"] == {"graph": 0, "ds": 0}


# ---- the command line -----------------------------------------------------------------------

@pytest.mark.parametrize("args, fragment", [
    (["--trials", "0"], "--trials"),
    (["--trials", "two"], "--trials"),
    ([], "--trials"),
    (["--trials", "2", "--workers", "2", "--ray", "local"], "not allowed with"),
    (["--trials", "2", "--workers", "0"], "--workers"),
    (["--trials", "2", "--ray", " "], "--ray"),
    (["--trials", "2", "--set", "box.mass=-1"], "box.mass"),
])
def test_bad_sweep_arguments_exit_2_with_one_line(args, fragment, tmp_path):
    proc = pivotcpp("sweep", "--out", tmp_path / "out", *args, "--no-progress")
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pivotcpp"), proc.stderr
    assert fragment in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_out_must_be_a_directory(tmp_path):
    taken = tmp_path / "file"
    taken.write_text("x")
    proc = pivotcpp("sweep", "--trials", "1", "--out", taken, "--no-progress")
    assert proc.returncode == 2 and "not a directory" in proc.stderr
    assert taken.read_text() == "x"


# ---- policies side by side ----------------------------------------------------------------

def telling_driver(config, plant, name, policy, gui, video):
    """A fake walk that tells, in its failure text, what it was given: the drawn keys, the
    policy and the ablation keys. Of trials 0-5: graph fails trial 5, ds the even ones, qs
    every third, graph-replan the odd ones."""
    trial = int(name.split("_", 1)[0].removeprefix("trial"))
    variant = name.split("_", 1)[1]
    fails = {"graph": trial == 5, "ds": trial % 2 == 0, "qs": trial % 3 == 0,
             "graph-replan": trial % 2 == 1}[variant]
    told = json.dumps({key: config[key] for key in (
        "sim.seed", "box.mass", "friction.table", "disturbance.bottle.mass",
        "disturbance.push.force", "walk.policy", "detection.hold", "sensing.load_adapt_s")})
    return fake_record(name, policy, modes=["DS", "DS"], failure=told if fails else None)


def test_every_policy_walks_the_same_draw_and_the_pairs_count_the_records(tmp_path):
    policies = ("graph", "ds", "qs", "graph-replan")
    result = sweep.run_sweep(cheap_config(), trials=6, seed=3, out_dir=tmp_path, workers=2,
                             progress=False, run_walk=telling_driver,
                             policies=",".join(policies))
    lines = sorted(read_lines(tmp_path / sweep.TRIALS_NAME), key=lambda x: x["trial"])
    assert [x["trial"] for x in lines] == list(range(6))
    for x in lines:
        draw = sweep.draw_trial(3, x["trial"], cheap_config())["overrides"]
        for policy in policies:
            o = x[policy]
            if o["success"]:
                continue
            told = json.loads(o["failure"])
            for key in ("sim.seed", "box.mass", "friction.table", "disturbance.bottle.mass",
                        "disturbance.push.force"):
                assert told[key] == draw[key], (policy, key)  # the same draw for every policy
            assert told["walk.policy"] == sweep.POLICIES[policy].walk_policy
            ablated = policy == "graph-replan"
            assert told["detection.hold"] is not ablated
            assert (told["sensing.load_adapt_s"] == 0.0) is ablated
    summary = result.summary
    assert summary["policies"] == list(policies)
    assert summary["successes"] == {"graph": 5, "ds": 3, "qs": 4, "graph-replan": 3}
    for policy in policies:
        assert summary["successes"][policy] == sum(x[policy]["success"] for x in lines)
    # Known answers: only graph carried / only the other carried, from the pattern above.
    pairs = {p["b"]: (p["a"], p["only_a"], p["only_b"]) for p in summary["paired"]}
    assert pairs == {"ds": ("graph", 3, 1), "qs": ("graph", 2, 1), "graph-replan": ("graph", 2, 0)}
    for pair in summary["paired"]:
        assert pair["p_value"] == pytest.approx(
            sweep_summary.mcnemar_exact(pair["only_a"], pair["only_b"]))
    text = (tmp_path / "summary.md").read_text()
    assert "QS only" in text and "switching: re-plan only" in text and "McNemar" in text


def test_the_exact_mcnemar_test_is_scipys_binomial_test():
    from scipy.stats import binomtest

    assert sweep_summary.mcnemar_exact(0, 0) == 1.0
    assert sweep_summary.mcnemar_exact(5, 0) == pytest.approx(2 / 32)
    for a, b in ((10, 2), (3, 9), (7, 7), (0, 1), (20, 4), (1, 30)):
        expected = binomtest(min(a, b), a + b, 0.5).pvalue
        assert sweep_summary.mcnemar_exact(a, b) == pytest.approx(expected, rel=1e-12), (a, b)


@pytest.mark.parametrize("text, fragment", [
    ("graph,dss", "unknown policy 'dss'"),
    ("graph,ds,graph", "graph given twice"),
    (" , ", "no policy given"),
])
def test_a_bad_policy_list_is_refused_naming_the_choices(tmp_path, text, fragment):
    proc = pivotcpp("sweep", "--trials", "1", "--out", tmp_path, "--policies", text,
                    "--no-progress")
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert fragment in line, line
    if "unknown" in fragment:
        assert "graph-replan" in line  # the choices are listed
    assert not (tmp_path / sweep.TRIALS_NAME).exists()


def test_a_sweep_does_not_resume_with_other_policies(tmp_path):
    sweep.run_sweep(cheap_config(), trials=2, seed=0, out_dir=tmp_path, workers=1,
                    progress=False, run_walk=telling_driver)
    with pytest.raises(sweep.SweepError, match="another configuration"):
        sweep.run_sweep(cheap_config(), trials=2, seed=0, out_dir=tmp_path, workers=1,
                        progress=False, run_walk=telling_driver, policies="graph,ds,qs")


# ---- the wide draw --------------------------------------------------------------------------

def test_the_wide_draw_is_deterministic_and_stays_where_it_can_happen():
    cfg = cheap_config()
    draws = [sweep.draw_trial(5, i, cfg, "wide") for i in range(200)]
    assert draws == [sweep.draw_trial(5, i, cfg, "wide") for i in range(200)]
    assert draws[3] != sweep.draw_trial(6, 3, cfg, "wide")
    kinds, faces, boxes, steps = set(), set(), set(), set()
    for d in draws:
        draw, over = d["draw"], d["overrides"]
        kinds.add(draw["kind"])
        boxes.add(draw["box"])
        steps.add(over["walk.steps"])
        believed = {b[0]: b for b in sweep_wide.boxes(cfg)}[draw["box"]]
        # The controller believes the nominal box; the plant's is drawn around it.
        assert over["model.box.size"] == list(believed[1])
        assert over["model.box.mass"] == believed[2]
        assert (over["model.friction.table"], over["model.friction.hand"]) == believed[3:]
        assert 0.8 * believed[2] <= over["box.mass"] <= 1.2 * believed[2]
        assert 0.7 * believed[3] <= over["friction.table"] <= 1.3 * believed[3]
        for plant, nominal in zip(over["box.size"], believed[1]):
            assert abs(plant - nominal) <= 0.01 + 1e-12
        # The plant's centre of mass is off the box's centre; the controller's is at it.
        com = np.asarray(over["box.com_offset"])
        assert np.all(np.abs(com) <= [0.03, 0.03, 0.02]) and np.any(com != 0.0)
        assert draw["com_offset_mm"] == pytest.approx(1000 * np.linalg.norm(com))
        end = sweep_wide.ds_plan_end_s(cfg, over["walk.steps"])
        size = over["box.size"]
        if draw["kind"] == "bottle":
            assert 0.0 < over["disturbance.bottle.mass"] <= 3.0
            assert over["disturbance.push.force"] == 0.0
            assert 0.6 <= over["disturbance.bottle.t"] <= end
            r = cfg["disturbance.bottle.radius"]
            x, y = over["disturbance.bottle.position"]
            assert abs(x) <= size[0] / 2 - r and abs(y) <= size[1] / 2 - r  # it stands on top
        else:
            faces.add(draw["push_face"])
            assert over["disturbance.bottle.mass"] == 0.0
            assert 0.0 <= over["disturbance.push.force"] <= 60.0
            assert 0.05 <= over["disturbance.push.duration"] <= 0.5
            assert 0.6 <= over["disturbance.push.t"] <= end
            # The point is on the face pushed, and the push presses into it.
            name, normal, _, _ = {f[0]: f for f in sweep_wide.FACES}[draw["push_face"]]
            n = np.asarray(normal, float)
            point = np.asarray(over["disturbance.push.point"])
            assert point @ n == pytest.approx(np.abs(n) @ np.asarray(size) / 2)
            assert np.all(np.abs(point) <= np.asarray(size) / 2 + 1e-12)
            yaw = np.radians(over["box.initial_yaw_deg"])
            body = np.array([[np.cos(yaw), np.sin(yaw), 0], [-np.sin(yaw), np.cos(yaw), 0],
                             [0, 0, 1]]) @ np.asarray(over["disturbance.push.direction"])
            assert np.linalg.norm(body) == pytest.approx(1.0)
            assert -body @ n >= np.cos(np.radians(60.0)) - 1e-9
        for scale, keys in sweep_wide.SENSOR_GROUPS.items():
            for key in keys:
                assert over[key] == pytest.approx(cfg[key] * draw[scale])
        # Every draw is a configuration the schema accepts.
        cfg.replace(over)
    assert kinds == {"bottle", "push"}
    assert faces == {"top", "front", "back", "left", "right"}
    assert boxes == {b[0] for b in sweep_wide.boxes(cfg)}
    assert sweep_wide.boxes(cfg)[0] == ("configured", tuple(cfg["box.size"]), cfg["box.mass"],
                                        cfg["friction.table"], cfg["friction.hand"])
    assert steps == {2, 3, 4, 5, 6}
    # The wide draw is the default one.
    assert sweep.draw_trial(5, 3, cfg) == draws[3]
    # The horizontal draw: the same trials, every one a push of at most 20 N for 0.2 s,
    # horizontal, on a side, front or back face, within 60 deg of its inward normal.
    flat = [sweep.draw_trial(5, i, cfg, "horizontal") for i in range(200)]
    forces = []
    for d, h in zip(flat, draws):
        draw, over = d["draw"], d["overrides"]
        assert draw["kind"] == "push" and over["disturbance.bottle.mass"] == 0.0
        assert draw["push_face"] in sweep_wide.HORIZONTAL_FACES
        assert over["disturbance.push.duration"] == sweep_wide.HORIZONTAL_DURATION_S
        forces.append(over["disturbance.push.force"])
        direction = np.asarray(over["disturbance.push.direction"])
        assert direction[2] == pytest.approx(0.0, abs=1e-12)
        yaw = np.radians(over["box.initial_yaw_deg"])
        body = np.array([[np.cos(yaw), np.sin(yaw), 0], [-np.sin(yaw), np.cos(yaw), 0],
                         [0, 0, 1]]) @ direction
        n = np.asarray({f[0]: f for f in sweep_wide.FACES}[draw["push_face"]][1], float)
        assert -body @ n >= np.cos(np.radians(60.0)) - 1e-9
        assert over["box.com_offset"] == h["overrides"]["box.com_offset"]  # the same world
    assert 0.0 <= min(forces) and max(forces) <= sweep_wide.HORIZONTAL_FORCE_N
    assert max(forces) > 0.9 * sweep_wide.HORIZONTAL_FORCE_N
    # On the robot the walk stays where its arms reach: a start yaw within its limit, fewer
    # steps; the rest of the draw is the hands plant's.
    limit, robot_steps = sweep_wide.PLANT_REACH["sda5f"]
    # every registered plant has its reach, the robot's the same in both engines
    from pivotcpp.sim.plant import PLANTS, plant_overlays
    assert set(sweep_wide.PLANT_REACH) == set(PLANTS)
    for name in PLANTS:
        robot_plant = "sda5f" in plant_overlays(name)
        assert (sweep_wide.PLANT_REACH[name] == sweep_wide.PLANT_REACH["sda5f"]) == robot_plant
    robot = [sweep.draw_trial(5, i, cfg, "wide", "sda5f") for i in range(200)]
    yaws = [d["overrides"]["box.initial_yaw_deg"] for d in robot]
    assert max(map(abs, yaws)) <= limit and max(map(abs, yaws)) > 0.9 * limit
    assert {d["overrides"]["walk.steps"] for d in robot} == set(robot_steps)
    for d, h in zip(robot, draws):
        assert d["overrides"]["box.initial_yaw_deg"] == pytest.approx(
            h["overrides"]["box.initial_yaw_deg"] * limit / 180.0)
        assert d["draw"]["bottle_mass_kg"] == h["draw"]["bottle_mass_kg"]


def test_a_wide_sweep_groups_its_failures_by_phase_and_cause(tmp_path):
    result = sweep.run_sweep(cheap_config(), trials=4, seed=2, out_dir=tmp_path, workers=1,
                             progress=False, run_walk=flaky_driver, draw="wide")
    summary = result.summary
    assert summary["draw"] == "wide" and summary["trials"] == 4
    lines = {x["trial"]: x for x in read_lines(tmp_path / sweep.TRIALS_NAME)}
    for i, x in lines.items():
        assert x["draw"] == sweep.draw_trial(2, i, cheap_config(), "wide")["draw"]
    by_phase = summary["failures_by_phase"]["ds"]
    assert {"phase": "whole walk", "cause": "a corner dragged # mm", "trials": 3} in by_phase
    assert {"phase": "whole walk", "cause": "raised RuntimeError", "trials": 1} in by_phase
    assert set(summary["ranges"]) == {v[0] for v in sweep_wide.WIDE_VARIABLES}
    assert "Failures by the phase" in (tmp_path / "summary.md").read_text()
    # A resumed wide sweep is the same sweep; a narrow one on the same DIR is another.
    again = sweep.run_sweep(cheap_config(), trials=4, seed=2, out_dir=tmp_path, workers=1,
                            progress=False, run_walk=flaky_driver, draw="wide")
    assert again.ran == 0 and again.summary["successes"] == summary["successes"]
    with pytest.raises(sweep.SweepError, match="another configuration"):
        sweep.run_sweep(cheap_config(), trials=4, seed=2, out_dir=tmp_path, workers=1,
                        progress=False, run_walk=flaky_driver, draw="narrow")


def test_failure_kind_reads_the_phase_the_verdict_named():
    slid = {"success": False, "failure": "the right hind foot slid 3.6 mm as it landed (> "
            "success.touchdown_slip_tol_m = 3.0 mm), in SS_LEFT -> DS (1.20-2.07 s)"}
    assert sweep_summary.failure_reason(slid).endswith("in SS_LEFT -> DS (#-# s)")
    assert sweep_summary.failure_kind(slid) == (
        "SS_LEFT -> DS", "the right hind foot slid # mm as it landed (> "
        "success.touchdown_slip_tol_m = # mm)")
    dragged = {"success": False, "failure": "the left front vertex dragged (not a support) "
               "7.1 mm on the table (> success.support_slip_tol_m = 5.0 mm), in QS -> SS_LEFT "
               "(2.00-3.41 s) at 2.75 s"}
    phase, cause = sweep_summary.failure_kind(dragged)
    assert phase == "QS -> SS_LEFT" and "at" not in cause.split(")")[-1]
    assert sweep_summary.failure_kind({"success": True, "failure": None}) is None
    assert sweep_summary.failure_kind({"error": "RuntimeError: x"}) == (
        "whole walk", "raised RuntimeError")
