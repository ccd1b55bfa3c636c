"""The ``pivotcpp`` command line: `bench mpc` writes its JSON; bad arguments exit 2 with one
line on stderr and no traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SOLVERS = {"ours-warm", "ours-cold", "proxsuite-warm", "daqp-warm", "quadprog", "osqp-warm"}


def pivotcpp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pivotcpp.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def test_bench_mpc_writes_json_and_table(tmp_path):
    out = tmp_path / "bench.json"
    proc = pivotcpp("bench", "mpc", "--ticks", "6", "--horizons", "10", "--json", str(out),
                    "--out", str(tmp_path / "dir"), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(out.read_text())
    assert summary["benchmark"] == "bench mpc"
    assert summary["settings"] == {"ticks": 6, "horizons": [10]}
    (seq,) = summary["sequences"]
    assert (seq["n"], seq["m"]) == (60, 150)
    assert seq["label"] == "n_p=10"
    assert {row["solver"] for row in seq["solvers"]} == SOLVERS
    for row in seq["solvers"]:
        assert set(row) >= {"median_us", "p99_us", "mean_iterations", "max_error_vs_quadprog",
                            "failures", "instances"}
        assert row["instances"] == 6
        assert row["median_us"] > 0 and row["p99_us"] >= row["median_us"]
    ours = {row["solver"]: row for row in seq["solvers"]}
    assert ours["ours-warm"]["max_error_vs_quadprog"] <= 1e-8
    assert ours["ours-warm"]["failures"] == 0
    assert seq["ratio_ours_warm_to_fastest_peer"] > 0
    assert seq["fastest_peer"] in SOLVERS - {"ours-warm", "ours-cold"}
    # The table went to stdout, and --out got both files.
    assert "| n_p=10 | 60 x 150 | ours-warm |" in proc.stdout
    assert json.loads((tmp_path / "dir" / "bench_mpc.json").read_text())["sequences"]
    assert "ours-warm" in (tmp_path / "dir" / "bench_mpc.md").read_text()


def test_bench_qp_runs(tmp_path):
    out = tmp_path / "qp.json"
    proc = pivotcpp("bench", "qp", "--instances", "3", "--sizes", "8", "--json", str(out),
                    "--no-progress")
    assert proc.returncode == 0, proc.stderr
    (seq,) = json.loads(out.read_text())["sequences"]
    assert (seq["n"], seq["m"]) == (8, 16)
    assert all(row["failures"] == 0 for row in seq["solvers"] if row["solver"] != "osqp-warm")


def test_bench_plant_times_both_engines(tmp_path):
    proc = pivotcpp("bench", "plant", "--periods", "5", "--frames", "1", "--out",
                    str(tmp_path), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "bench_plant.json").read_text())
    assert [row["plant"] for row in doc["plants"]] == ["hands", "mujoco"]
    for row in doc["plants"]:
        assert row["control_period"]["samples"] == 5 and row["control_period"]["p50_ms"] > 0
        assert row["render"]["full"]["size"] == [640, 480]
        assert row["render"]["full"]["p50_ms"] > 0
        assert row["engine_step"]["samples"] == 5 and row["engine_step"]["p50_ms"] > 0
    assert "| mujoco |" in proc.stdout


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["bench", "mpc", "--ticks", "0"], "--ticks"),
        (["bench", "mpc", "--ticks", "many"], "--ticks"),
        (["bench", "mpc", "--horizons"], "--horizons"),
        (["bench", "mpc", "--frobnicate"], "unrecognized"),
        (["bench", "nope"], "invalid choice"),
        (["bench"], "KIND"),
        ([], "COMMAND"),
        (["bench", "mpc", "--ticks", "2", "--json", "/no/such/dir/x.json"], "does not exist"),
        (["bench", "tick", "--repeats", "0"], "--repeats"),
        (["bench", "vision", "--frames", "0"], "--frames"),
        (["bench", "plant", "--plants", "hands,ode"], "--plants"),
        (["bench", "plant", "--periods", "0"], "--periods"),
        (["bench", "vision", "--plant", "sda5f"], "--plant"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, fragment):
    proc = pivotcpp(*args)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("pivotcpp") and fragment in lines[0], lines[0]
    assert "Traceback" not in proc.stderr


def test_console_script_is_installed():
    import shutil

    exe = shutil.which("pivotcpp") or str(__import__("pathlib").Path(sys.executable).parent
                                            / "pivotcpp")
    proc = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "bench" in proc.stdout


def test_bench_tick_writes_the_parts(tmp_path):
    out = tmp_path / "tick.json"
    proc = pivotcpp("bench", "tick", "--plant", "hands", "--repeats", "1", "--no-progress",
                    "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert set(doc["parts_us"]) == {"graph", "mpc", "impedance", "ik"}
    tick = doc["tick_us"]
    assert 0 < tick["p50"] <= tick["p99"] <= tick["max"]
    # The hands plant has no arms: the IK part is two clock reads. Its p50, not its max (one
    # preemption on a shared machine made the max 18.7 us in CI), against the whole tick's.
    assert doc["parts_us"]["ik"]["p50"] < 0.1 * tick["p50"]
    assert doc["parts_us"]["mpc"]["p50"] > doc["parts_us"]["impedance"]["p50"]
    assert doc["ticks"] > 500 and "Target tick p99" in proc.stdout
