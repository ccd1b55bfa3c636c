"""result.json (writer and validator), Table 1, plots, video and the scenarios, on plant-free
records from fake_records.py."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from fake_records import FakeDriver, fake_record
from pivotcpp.config import load_config
from pivotcpp.experiments import scenarios
from pivotcpp.experiments.plots import plot_euler, plot_footprints
from pivotcpp.experiments.progress import SimTimeBar
from pivotcpp.experiments.results import (
    ResultFormatError,
    RunRecord,
    read_result,
    result_document,
    validate_result,
    write_result,
)
from pivotcpp.experiments.tables import PAPER_TABLE1, table1_markdown, table1_rows
from pivotcpp.experiments.video import VideoWriter

RUN_KEYS = {"name", "gait_policy", "success", "failure", "duration_s", "steps",
            "final_position_error_m", "final_yaw_error_deg", "max_tilt_deg",
            "max_support_slip_m", "final_tilt_deg", "max_step_error_m", "mode_switches",
            "disturbances", "phases", "detections"}
PHASE = {"from": "REST", "to": "SS_RIGHT", "t_start": 0.0, "t_end": 0.4, "max_slip_m": 0.0,
         "max_drag_m": 0.0, "max_touchdown_m": 0.0}


@pytest.fixture(scope="module")
def config():
    return load_config()


@pytest.fixture
def document(config):
    return result_document("exp1", "hands", config,
                           [fake_record("ds", "ds"), fake_record("qs", "qs", step_time_s=2.3)],
                           table1_rows({"DS": fake_record("ds", "ds"),
                                        "QS": fake_record("qs", "qs", step_time_s=2.3)}))


def test_fake_record_walks_the_papers_step_length():
    run = fake_record("sim", "graph", ["QS", "DS", "DS", "DS"])
    assert [s.pivot for s in run.steps] == ["right", "left", "right", "left"]
    assert all(abs(s.advance_m - 0.085) < 1e-12 for s in run.steps)
    # Two steps move the box about one step length (docs/results.md).
    assert abs(sum(s.box_advance_m for s in run.steps[:2]) - 0.085) < 1e-3
    assert [(m.from_mode, m.to_mode) for m in run.mode_switches] == [("QS", "DS")]


def test_write_result_writes_the_issue_schema(tmp_path, config):
    runs = [fake_record("ds", "ds"), fake_record("qs", "qs", failure="the pivot slipped 9 mm")]
    path = write_result(tmp_path / "out", "exp1", "hands", config, runs, [{"mode": "DS"}])
    assert path == tmp_path / "out" / "result.json"
    doc = json.loads(path.read_text())
    assert set(doc) == {"scenario", "plant", "version", "commit", "config", "runs", "table"}
    import pivotcpp

    assert doc["version"] == pivotcpp.__version__
    assert doc["commit"] == pivotcpp.build_info()["commit"]
    assert doc["scenario"] == "exp1" and doc["plant"] == "hands"
    assert doc["config"] == config.as_dict()
    assert [set(run) for run in doc["runs"]] == [RUN_KEYS, RUN_KEYS]
    ds, qs = doc["runs"]
    assert ds["success"] is True and ds["failure"] is None
    assert qs["success"] is False and qs["failure"] == "the pivot slipped 9 mm"
    assert set(ds["steps"][0]) == {"mode", "pivot", "t_start", "t_end", "advance_m",
                                   "box_advance_m"}
    assert ds["steps"][0]["mode"] == "DS" and ds["steps"][1]["pivot"] == "left"
    assert read_result(path) == doc
    series = np.load(tmp_path / "out" / "ds_series.npz")
    n = series["t"].size
    assert n > 100 and series["euler_deg"].shape == (n, 3)
    assert series["hand_force"].shape == (n, 2, 3)
    assert series["footprint_feet_xy"].shape == (3, 2, 2)


def test_mode_switches_and_disturbances_serialise(config):
    from pivotcpp.experiments.results import Disturbance

    run = fake_record("sim", "graph", ["QS", "DS"])
    run.disturbances = [Disturbance("bottle", 1.0, 1.02, mass_kg=2.0),
                        Disturbance("push", 1.5, None, force_n=8.0)]
    doc = result_document("sim", "hands", config, [run])
    (out,) = doc["runs"]
    assert out["mode_switches"] == [{"t": run.steps[1].t_start, "from": "QS", "to": "DS",
                                     "cause": "weights"}]
    assert out["disturbances"] == [
        {"kind": "bottle", "t": 1.0, "detected_t": 1.02, "mass_kg": 2.0},
        {"kind": "push", "t": 1.5, "detected_t": None, "force_n": 8.0}]


def _set(doc, path, value):
    *parents, leaf = path
    node = doc
    for p in parents:
        node = node[p]
    if value is KeyError:
        del node[leaf]
    else:
        node[leaf] = value


@pytest.mark.parametrize(
    "path, value, fragment",
    [
        (["plant"], KeyError, "result: missing key 'plant'"),
        (["extra"], 1, "result: unknown key 'extra'"),
        (["runs"], [], "runs: expected at least one run"),
        (["runs", 0, "name"], "", "runs[0].name"),
        (["runs", 1, "name"], "ds", "runs[1].name: \"ds\" is used twice"),
        (["runs", 0, "gait_policy"], "fast", "runs[0].gait_policy: expected one of"),
        (["runs", 0, "success"], 1, "runs[0].success: expected true or false"),
        (["runs", 0, "failure"], "why", "runs[0].failure: must be null"),
        (["runs", 0, "duration_s"], "2.1", "runs[0].duration_s: expected a finite number"),
        (["runs", 0, "max_tilt_deg"], -1.0, "runs[0].max_tilt_deg: must be >= 0"),
        (["runs", 0, "final_yaw_error_deg"], True, "runs[0].final_yaw_error_deg"),
        (["runs", 0, "steps", 1, "mode"], "XS", "runs[0].steps[1].mode: expected one of"),
        (["runs", 0, "steps", 1, "mode"], "QS", "a gait_policy \"ds\" run steps in DS only"),
        (["runs", 1, "steps", 0, "pivot"], "middle", "runs[1].steps[0].pivot"),
        (["runs", 0, "steps", 0, "t_end"], 0.1, "runs[0].steps[0].t_end"),
        (["runs", 0, "steps", 0, "advance_m"], None, "runs[0].steps[0].advance_m"),
        (["runs", 0, "steps", 0, "box_advance_m"], KeyError, "missing key 'box_advance_m'"),
        (["runs", 0, "mode_switches"], [{"t": 1, "from": "DS", "to": "DS", "cause": "force"}],
         "runs[0].mode_switches[0]: from and to are both DS"),
        (["runs", 0, "mode_switches"], [{"t": 1, "from": "DS", "to": "QS", "cause": "luck"}],
         "runs[0].mode_switches[0].cause"),
        (["runs", 0, "disturbances"], [{"kind": "bottle", "t": 1.0, "detected_t": None}],
         "runs[0].disturbances[0]: a bottle needs mass_kg"),
        (["runs", 0, "disturbances"],
         [{"kind": "push", "t": 1.0, "detected_t": 0.5, "force_n": 3.0}],
         "runs[0].disturbances[0].detected_t"),
        (["runs", 0, "phases"], [{**PHASE, "to": "JUMP"}], "runs[0].phases[0].to: expected one"),
        (["runs", 0, "phases"], [{**PHASE, "max_drag_m": -1.0}],
         "runs[0].phases[0].max_drag_m: must be >= 0"),
        (["runs", 0, "phases"], [PHASE, {**PHASE, "t_start": 0.5, "t_end": 0.9}],
         "runs[0].phases[1].t_start: 0.5 does not continue the previous phase"),
        (["runs", 0, "phases"], [{**PHASE, "t_end": -0.1}], "runs[0].phases[0].t_end"),
        (["runs", 0, "phases"], [{k: v for k, v in PHASE.items() if k != "max_slip_m"}],
         "runs[0].phases[0]: missing key 'max_slip_m'"),
        (["runs", 0, "detections"], [{"t": 1.0, "cause": "luck"}],
         "runs[0].detections[0].cause: expected one of"),
        (["runs", 0, "detections"], KeyError, "runs[0]: missing key 'detections'"),
        (["runs", 0, "final_tilt_deg"], -0.5, "runs[0].final_tilt_deg: must be >= 0"),
        (["config", "box", "mass"], -1.0, "config: box.mass must be a number > 0"),
        (["config", "box", "colour"], "red", "config: unknown key 'box.colour'"),
        (["config", "walk"], KeyError, "config: walk.steps has no value"),
        (["config", "walk", "distance"], KeyError, "config: missing key 'walk.distance'"),
        (["table"], [{"mode": [1, 2]}], "table[0].mode"),
    ],
)
def test_validator_names_the_offending_path(document, path, value, fragment):
    validate_result(document)  # the unchanged document is valid
    bad = copy.deepcopy(document)
    _set(bad, path, value)
    if path == ["runs", 0, "failure"]:
        assert bad["runs"][0]["success"] is True
    with pytest.raises(ResultFormatError) as info:
        validate_result(bad)
    assert fragment in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_a_failed_run_needs_a_reason(document):
    document["runs"][0]["success"] = False
    with pytest.raises(ResultFormatError, match=r"runs\[0\].failure: a failed run needs"):
        validate_result(document)


def test_record_checks_its_time_series_shapes():
    run = fake_record()
    fields = {f: getattr(run, f) for f in RunRecord.__dataclass_fields__}
    fields["euler_deg"] = run.euler_deg[:-1]
    with pytest.raises(ValueError, match="euler_deg: expected shape"):
        RunRecord(**fields)
    fields["euler_deg"], fields["t"] = run.euler_deg, run.t[::-1]
    with pytest.raises(ValueError, match="strictly increasing"):
        RunRecord(**fields)


def test_table1_has_the_papers_columns_beside_ours():
    runs = {"DS": fake_record("ds", "ds"), "QS": fake_record("qs", "qs", step_time_s=2.3)}
    rows = table1_rows(runs)
    assert [r["mode"] for r in rows] == ["DS", "QS"]
    assert rows[0]["time_s"] == pytest.approx(2.1) and rows[0]["paper_time_s"] == 2.2
    assert rows[1]["time_s"] == pytest.approx(5.4) and rows[1]["paper_time_s"] == 5.6
    assert rows[0]["step_length_m"] == pytest.approx(0.085)
    assert rows[0]["paper_step_length_m"] == PAPER_TABLE1["DS"][1] == 0.085
    text = table1_markdown(rows)
    lines = text.splitlines()
    header = next(line for line in lines if line.startswith("| Mode"))
    assert header.index("Time (s), ours") < header.index("Time (s), paper")
    assert "Step length (m), paper" in header
    assert "| DS | 2.10 | 2.2 | 0.085 (0.085–0.085) | 0.085 | yes | – |" in lines
    assert "| QS | 5.40 | 5.6 | 0.085 (0.085–0.085) | 0.085 | yes | – |" in lines


def _png_is_a_figure(path, min_bytes=15_000):
    import matplotlib.image

    assert path.is_file() and path.stat().st_size > min_bytes
    image = matplotlib.image.imread(path)[:, :, :3]
    assert image.shape[0] > 400 and image.shape[1] > 500
    return image


def test_footprints_png_draws_feet_and_edges(tmp_path):
    run = fake_record("sim", "graph", ["QS", "DS", "DS", "DS"])
    image = _png_is_a_figure(plot_footprints(run, tmp_path / "fp.png", box_length=0.6))
    red = (image[:, :, 0] > 0.7) & (image[:, :, 1] < 0.3) & (image[:, :, 2] < 0.3)
    blue = (image[:, :, 2] > 0.6) & (image[:, :, 0] < 0.3)
    assert red.sum() > 500 and blue.sum() > 300
    # QS edges are drawn thicker than DS ones: a QS-only walk has more red than a DS-only one.
    plot_footprints(fake_record("qs", "qs"), tmp_path / "qs.png")
    plot_footprints(fake_record("ds", "ds"), tmp_path / "ds.png")
    reds = []
    for name in ("qs.png", "ds.png"):
        im = _png_is_a_figure(tmp_path / name)
        reds.append(((im[:, :, 0] > 0.7) & (im[:, :, 1] < 0.3) & (im[:, :, 2] < 0.3)).sum())
    assert reds[0] > 1.5 * reds[1]


def test_euler_png_is_written(tmp_path):
    image = _png_is_a_figure(plot_euler(fake_record("qs", "qs"), tmp_path / "e.png"))
    assert image.std() > 0.05


def test_progress_bar_follows_simulated_time():
    bar = SimTimeBar("test", enabled=False)
    bar(1.0, 4.0)
    bar(5.0, 4.0)  # past the plan: the total grows
    assert (bar.t_now, bar.t_total) == (5.0, 5.0)
    with SimTimeBar("test", enabled=True) as live:
        for t in np.linspace(0, 2, 50):
            live(float(t), 2.0)
        assert live._bar.n == pytest.approx(2.0)


def test_video_without_ffmpeg_writes_an_animated_gif(tmp_path, monkeypatch):
    from PIL import Image

    from pivotcpp.experiments import video

    monkeypatch.setattr(video, "ffmpeg_executable", lambda: None)
    writer = VideoWriter(tmp_path / "run.mp4", fps=10, width=64, height=48)
    for i in range(6):
        frame = np.zeros((48, 64, 3), np.uint8)
        frame[:, : 10 * (i + 1)] = (255, 0, 0)
        writer.add_frame(frame)
    with pytest.raises(ValueError, match="frame 6"):
        writer.add_frame(np.zeros((10, 10, 3), np.uint8))
    path = writer.close()
    assert path == tmp_path / "run.gif" and "GIF" in writer.note
    with Image.open(path) as gif:
        assert gif.n_frames == 6 and gif.size == (64, 48)


def test_build_info_names_the_commit_the_package_was_built_from():
    import re
    import subprocess

    import pivotcpp

    info = pivotcpp.build_info()
    assert info["version"] == pivotcpp.__version__
    # Built here from a git checkout: a commit (12 hex digits, +dirty with uncommitted changes).
    root = Path(__file__).resolve().parents[2]
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                          capture_output=True, text=True)
    if head.returncode != 0:
        assert info["commit"] == "unknown"
    else:
        assert re.fullmatch(r"[0-9a-f]{12}(\+dirty)?", info["commit"]), info


def _paper_pattern(policy, config):
    """Table 2 as the paper found it: DS only drops a bottle of 1 kg or more."""
    heavy = policy == "ds" and config["disturbance.bottle.mass"] >= 1.0
    return "a non-support vertex dragged 7.6 mm on the table" if heavy else None


@pytest.mark.parametrize("exp2_fail, success", [
    (_paper_pattern, True),
    # a row beyond the paper (3 kg) failing is reported, not judged
    (lambda p, c: _paper_pattern(p, c) or ("drag" if c["disturbance.bottle.mass"] > 2.5
                                           else None), True),
    (None, False),  # DS only carried 1 kg: the paper's pattern is broken
    (lambda p, c: "drag" if p == "graph" and c["disturbance.bottle.mass"] == 2.0
     else _paper_pattern(p, c), False),  # switching dropped 2 kg
])
def test_exp2_succeeds_exactly_when_the_papers_pattern_holds(tmp_path, exp2_fail, success):
    config = load_config(overlays=["exp2"], overrides=["exp2.sweep_step_kg=0"])
    result = scenarios.run_scenario("exp2", config, plant="hands", out_dir=tmp_path,
                                    progress=False, run_walk=FakeDriver(fail=exp2_fail))
    assert result.success is success
    rows = read_result(tmp_path / "result.json")["table"]
    assert [r["bottle_kg"] for r in rows] == [0.35, 0.5, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("name", ["sim", "exp1", "exp2", "exp3", "walk"])
def test_scenarios_write_result_tables_and_figures(tmp_path, name):
    config = load_config(overlays=scenarios.OVERLAYS[name])
    driver = FakeDriver(fail=_paper_pattern if name == "exp2" else None)
    result = scenarios.run_scenario(name, config, plant="hands", out_dir=tmp_path,
                                    progress=False, run_walk=driver)
    doc = read_result(tmp_path / "result.json")
    assert doc == result.document and doc["scenario"] == name and result.success
    for path in result.files:
        assert path.is_file(), path
    if name == "sim":
        (call,) = driver.calls
        assert call["policy"] == "graph" and call["config"]["walk.steps"] == 4
        assert doc["table"][0]["paper_modes"] == "QS DS DS DS"
        assert doc["table"][0]["modes"] == "QS DS DS DS"
        _png_is_a_figure(tmp_path / "footprints_sim.png")
        assert "QS DS DS DS" in result.summary
    elif name == "exp1":
        assert [(c["name"], c["policy"], c["config"]["walk.policy"], c["config"]["walk.steps"])
                for c in driver.calls] == [("ds", "ds", "ds", 2), ("qs", "qs", "qs", 2)]
        assert [r["gait_policy"] for r in doc["runs"]] == ["ds", "qs"]
        assert json.loads((tmp_path / "table1.json").read_text()) == doc["table"]
        assert "Time (s), paper" in (tmp_path / "table1.md").read_text()
        for png in ("euler_ds.png", "euler_qs.png", "footprints_ds.png"):
            _png_is_a_figure(tmp_path / png)
    elif name == "exp2":
        # Table 2's runs, then the sweep (exp2.toml: 0..3 kg by 0.25 kg, DS only, QS only and
        # switching), each (policy, mass) walked once.
        table = [(c["policy"], c["config"]["disturbance.bottle.mass"]) for c in driver.calls]
        assert table[:5] == [("ds", 0.35), ("ds", 0.5), ("ds", 1.0), ("graph", 2.0),
                             ("graph", 3.0)]
        assert len(table) == len(set(table)) == 5 + 3 * 13 - 4  # 0.5, 1, 2, 3 kg walked once
        assert all(c["config"]["sensing.enabled"] for c in driver.calls)
        assert [r["bottle_kg"] for r in doc["table"]] == [0.35, 0.5, 1.0, 2.0, 3.0]
        assert [r["paper_success"] for r in doc["table"]] == [True, True, False, True, None]
        assert "Success, paper" in (tmp_path / "table2.md").read_text()
        sweep = json.loads((tmp_path / "sweep.json").read_text())
        assert len(sweep) == 39
        for png in ("success_vs_mass.png", "euler_graph_2kg.png", "footprints_graph_2kg.png"):
            _png_is_a_figure(tmp_path / png)
    elif name == "exp3":
        # Walked in QS as the paper did, with every detector and with the cameras alone.
        every, cameras = driver.calls
        assert [every["name"], cameras["name"]] == ["exp3", "exp3_cameras"]
        for call in (every, cameras):
            assert call["config"]["sensing.enabled"] and call["config"]["graph.beta_g"] == 0
            assert call["config"]["disturbance.push.force"] > 0
        assert every["config"]["sensing.force_difference_thr_n"] == config[
            "sensing.force_difference_thr_n"]
        assert cameras["config"]["sensing.force_difference_thr_n"] >= 1e6
        assert cameras["config"]["sensing.force_residual_thr_n"] >= 1e6
        assert "exp3_cameras: no push" in result.summary
        _png_is_a_figure(tmp_path / "euler_exp3.png")
    else:
        assert driver.calls[0]["policy"] == config["walk.policy"]
        _png_is_a_figure(tmp_path / "euler_walk.png")


def test_exp1_writes_one_video_per_run(tmp_path, monkeypatch):
    from pivotcpp.experiments import video

    monkeypatch.setattr(video, "ffmpeg_executable", lambda: None)
    config = load_config(overlays=["exp1"], overrides=["video.width=32", "video.height=24"])
    result = scenarios.run_exp1(config, out_dir=tmp_path, progress=False,
                                video=tmp_path / "walk.mp4", run_walk=FakeDriver(frames=4))
    assert (tmp_path / "walk_ds.gif").is_file() and (tmp_path / "walk_qs.gif").is_file()
    assert len(result.notes) == 2 and all("GIF" in n for n in result.notes)


def test_video_with_ffmpeg_writes_an_mp4(tmp_path):
    from pivotcpp.experiments.video import ffmpeg_executable

    assert ffmpeg_executable() is not None, "imageio-ffmpeg (a test dependency) is missing"
    with VideoWriter(tmp_path / "run.mp4", fps=10) as writer:
        for i in range(8):
            frame = np.zeros((49, 65, 3), np.uint8)  # odd sizes: padded for yuv420p
            frame[:, : 8 * (i + 1)] = (0, 200, 0)
            writer.add_frame(frame)
    assert writer.path == tmp_path / "run.mp4" and writer.note is None
    assert (tmp_path / "run.mp4").stat().st_size > 1000


def test_the_closest_criterion_is_the_one_nearest_its_limit():
    from pivotcpp.experiments.results import closest_margin
    margins = {"slide_m": {"value": 0.0031, "limit": 0.005},
               "touchdown_m": {"value": 0.0024, "limit": 0.003},
               "step_error_m": {"value": 0.0035, "limit": 0.005},
               "yaw_error_deg": {"value": 0.5, "limit": 2.0}}
    assert closest_margin(margins) == "touchdown slide 2.4 of 3.0 mm"
    margins["step_error_m"]["value"] = 0.0046
    assert closest_margin(margins) == "step length error 4.6 of 5.0 mm"
    margins["yaw_error_deg"]["value"] = 1.9
    assert closest_margin(margins) == "final yaw error 1.9 of 2.0 deg"
    assert closest_margin({}) == ""


def test_margins_are_validated(document):
    from pivotcpp.experiments.results import MARGINS
    good = {k: {"value": 0.001, "limit": 0.005} for k in MARGINS}
    document["runs"][0]["margins"] = good
    validate_result(document)
    document["runs"][0]["margins"] = {**good, "luck_m": {"value": 0.001, "limit": 0.005}}
    with pytest.raises(ResultFormatError, match=r"runs\[0\].margins: unknown key 'luck_m'"):
        validate_result(document)
    document["runs"][0]["margins"] = {**good, "slide_m": {"value": -1.0, "limit": 0.005}}
    with pytest.raises(ResultFormatError, match=r"margins.slide_m.value: must be >= 0"):
        validate_result(document)


# ---- several seeds: rates, not single runs (issue 13, item 7) -------------------------------

def test_exp1_over_seeds_reports_rates_with_their_interval_and_names_each_run(tmp_path):
    config = load_config(overlays=["exp1"], overrides=["sim.seed=4"])
    # DS fails on seed 5 only: 2/3 succeed.
    driver = FakeDriver(fail=lambda p, c: "drag" if p == "ds" and c["sim.seed"] == 5 else None)
    result = scenarios.run_scenario("exp1", config, plant="hands", out_dir=tmp_path,
                                    progress=False, run_walk=driver, seeds=3)
    assert [(c["name"], c["config"]["sim.seed"]) for c in driver.calls] == [
        ("ds_s4", 4), ("ds_s5", 5), ("ds_s6", 6), ("qs_s4", 4), ("qs_s5", 5), ("qs_s6", 6)]
    doc = read_result(tmp_path / "result.json")
    assert [r["name"] for r in doc["runs"]] == ["ds_s4", "ds_s5", "ds_s6", "qs_s4", "qs_s5",
                                                "qs_s6"]
    ds, qs = doc["table"]
    assert (ds["runs"], ds["successes"], ds["success"]) == (3, 2, False)
    assert ds["failure"] == "ds_s5: drag"
    assert (qs["runs"], qs["successes"], qs["success"]) == (3, 3, True)
    # The Wilson interval of 2/3 and of 3/3 (known answers).
    assert ds["wilson_low"] == pytest.approx(0.2077, abs=1e-3)
    assert ds["wilson_high"] == pytest.approx(0.9385, abs=1e-3)
    assert (qs["wilson_low"], qs["wilson_high"]) == (pytest.approx(0.4385, abs=1e-3), 1.0)
    assert "2/3 (95 % CI 21–94 %)" in result.summary and not result.success
    with pytest.raises(ValueError, match="seeds: expected an integer >= 1"):
        scenarios.run_scenario("exp1", config, out_dir=tmp_path, progress=False,
                               run_walk=driver, seeds=0)


@pytest.mark.parametrize("carried, holds", [(set(), True), ({3}, True), ({3, 7}, False)])
def test_exp2_over_seeds_holds_when_each_rate_reaches_its_share(tmp_path, carried, holds):
    """Ten seeds: DS only must drop 1 kg in >= 90 % of them. Carried on no seed the pattern
    holds; on 1 of 10 too (90 % dropped, the boundary); on 2 of 10 (80 %) it is broken."""

    def fail(policy, c):
        heavy = policy == "ds" and c["disturbance.bottle.mass"] >= 1.0
        return "drag" if heavy and c["sim.seed"] not in carried else None

    config = load_config(overlays=["exp2"], overrides=["exp2.sweep_step_kg=0"])
    result = scenarios.run_scenario("exp2", config, plant="hands", out_dir=tmp_path,
                                    progress=False, run_walk=FakeDriver(fail=fail), seeds=10)
    rows = read_result(tmp_path / "result.json")["table"]
    ds1 = next(r for r in rows if r["policy"] == "ds" and r["bottle_kg"] == 1.0)
    assert ds1["successes"] == len(carried) and ds1["required_rate"] == 0.9
    assert ds1["holds"] is holds and result.success is holds
    assert "Holds" in result.summary


@pytest.mark.parametrize("failing, success", [({}, True), ({"exp3_cameras": {4}}, True),
                                              ({"exp3_cameras": {4, 8}}, False),
                                              ({"exp3": {0, 1}}, False)])
def test_exp3_succeeds_when_each_variant_reaches_nine_in_ten(tmp_path, failing, success):
    """Ten seeds of each variant (every detector; the cameras alone): one failure in ten is
    within the target, two are not, whichever variant they are in."""

    def fail(policy, c):
        name = "exp3_cameras" if c["sensing.force_residual_thr_n"] >= 1e6 else "exp3"
        return "slid" if c["sim.seed"] in failing.get(name, set()) else None

    config = load_config(overlays=["exp3"])
    result = scenarios.run_scenario("exp3", config, plant="hands", out_dir=tmp_path,
                                    progress=False, run_walk=FakeDriver(fail=fail), seeds=10)
    assert result.success is success
    assert len(read_result(tmp_path / "result.json")["runs"]) == 20
    assert "exp3_cameras: no push" in result.summary and "(needs 90%)" in result.summary


def test_the_exp2_sweep_names_each_policys_heaviest_bottle_and_the_papers_claim(tmp_path):
    def fail(policy, c):
        limit = {"ds": 0.5, "qs": 2.0, "graph": 3.0}[policy]
        return "drag" if c["disturbance.bottle.mass"] > limit + 1e-9 else None

    config = load_config(overlays=["exp2"], overrides=["exp2.sweep_step_kg=0.5"])
    result = scenarios.run_scenario("exp2", config, plant="hands", out_dir=tmp_path,
                                    progress=False, run_walk=FakeDriver(fail=fail))
    assert "- ds: 0.5 kg" in result.summary and "- qs: 2 kg" in result.summary
    assert "- graph: 3 kg" in result.summary
    assert "QS only carries a heavier bottle than DS only: holds here" in result.summary
    sweep = json.loads((tmp_path / "sweep.json").read_text())
    assert {x["policy"] for x in sweep} == {"ds", "qs", "graph"}


def test_the_exp2_sweep_walks_its_other_masses_with_the_first_sweep_seeds_only(tmp_path):
    config = load_config(overlays=["exp2"], overrides=["exp2.sweep_step_kg=0.5",
                                                       "exp2.sweep_seeds=1"])
    driver = FakeDriver(fail=_paper_pattern)
    scenarios.run_scenario("exp2", config, plant="hands", out_dir=tmp_path, progress=False,
                           run_walk=driver, seeds=2)
    # Table 2's five rows with both seeds; the sweep's 3 x 7 masses less the 4 it shares with
    # the table (ds 0.5, 1.0; graph 2.0, 3.0) with the first seed only.
    assert len(driver.calls) == 5 * 2 + (3 * 7 - 4)
    sweep = {(x["policy"], x["bottle_kg"]): x["runs"]
             for x in json.loads((tmp_path / "sweep.json").read_text())}
    assert sweep[("ds", 1.0)] == 2 and sweep[("qs", 1.0)] == 1
