"""The ``pivotcpp`` command line.

    pivotcpp bench mpc [--ticks N] [--horizons 10 20] [--json FILE] [--out DIR]
    pivotcpp bench qp  [--instances N] [--sizes 30 90] [--json FILE] [--out DIR]
    (both: [--solvers NAME ...] [--no-progress])
    pivotcpp bench loop [--rates 500 1000] [--seconds S] [--json FILE] [--out DIR]
    pivotcpp bench plant [--plants hands,mujoco] [--periods N] [--frames N] [--out DIR]
    pivotcpp run sim|exp1|exp2|exp3|walk [--config FILE] [--set KEY=VALUE]...
                 [--plant hands|sda5f|mujoco|mujoco-sda5f] [--out DIR] [--seed N] [--gui]
                 [--video PATH] [--no-progress] [--realtime]
    pivotcpp sweep --trials N [--seed S] [--out DIR] [--workers K | --ray ADDRESS]
                   [--config FILE] [--set KEY=VALUE]... [--plant hands] [--no-progress]

Bad arguments (a bad configuration too) print one line and exit with status 2; `run` exits 1
when a walk failed (result.json says why; `exp2` exits 1 when its rows break the paper's
pattern); `sweep` (Monte Carlo trials, docs/reliability.md)
exits 1 when a trial's walk raised (trials.jsonl says what), its success rates being the finding.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from pathlib import Path

from .bench.solvers import SOLVERS
from .experiments.sweep_draw import DEFAULT_DRAW, DEFAULT_POLICIES, DRAWS, POLICIES
from .sim.plant import PLANTS, plant_names


class _Parser(argparse.ArgumentParser):
    """Reports a usage error as one line on stderr and exits 2 (argparse prints the usage too)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


class UsageError(Exception):
    """A bad argument found after parsing: one line, exit 2."""


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{value} must be a finite number > 0")
    return value


def _output_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", type=Path, metavar="FILE", help="write the results as JSON here")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="write <name>.json and <name>.md into this directory")
    p.add_argument("--solvers", nargs="+", choices=list(SOLVERS), metavar="SOLVER",
                   help="run only these (default: all of " + ", ".join(SOLVERS) + ")")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pivotcpp", description="pivotcpp: graph MPC for pivoting gait")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                     metavar="COMMAND")
    bench = commands.add_parser("bench", help="benchmark the QP solver against its peers")
    kinds = bench.add_subparsers(dest="kind", required=True, parser_class=_Parser, metavar="KIND")

    mpc = kinds.add_parser(
        "mpc", help="condensed pivot-MPC QPs of closed-loop runs",
        description="Times our QP solver (warm and cold) and its peers (proxsuite, DAQP, "
                    "quadprog, OSQP) on the QPs of each tick of a closed-loop run of the pivot "
                    "MPC, interleaved instance by instance.")
    mpc.add_argument("--ticks", type=_positive_int, default=150,
                     help="controller ticks per run (default 150: the whole scenario)")
    mpc.add_argument("--horizons", type=_positive_int, nargs="+", default=[10, 20],
                     metavar="N_P", help="prediction horizons (default 10 20)")
    _output_options(mpc)

    rand = kinds.add_parser(
        "qp", help="random dense QP sequences",
        description="The same comparison on seeded random strictly convex QPs (n variables, "
                    "2n rows) drifting along a sequence.")
    rand.add_argument("--instances", type=_positive_int, default=200,
                      help="QPs per sequence (default 200)")
    rand.add_argument("--sizes", type=_positive_int, nargs="+", default=[30, 90], metavar="N",
                      help="numbers of variables (default 30 90)")
    rand.add_argument("--seed", type=int, default=0)
    _output_options(rand)

    loop = kinds.add_parser(
        "loop", help="the real-time loop's period jitter and overruns (docs/realtime.md)",
        description="Runs the C++ real-time loop (an empty tick and the controller tick) at "
                    "each rate and reports wake-up jitter p50/p99/max and overruns.")
    loop.add_argument("--rates", type=_positive_int, nargs="+", default=[500, 1000],
                      metavar="HZ", help="loop rates (default 500 1000)")
    loop.add_argument("--seconds", type=_positive_float, default=3.0,
                      help="per rate and tick (default 3)")
    loop.add_argument("--json", type=Path, metavar="FILE", help="write the results as JSON here")
    loop.add_argument("--out", type=Path, metavar="DIR",
                      help="write bench_loop.json and bench_loop.md into this directory")
    tick = kinds.add_parser(
        "tick", help="the controller tick of closed-loop sda5f walks, by part",
        description="Walks the box on the sda5f plant in lockstep (exp1: DS and QS, n_p = 10) "
                    "and reports the C++ tick's wall time p50/p99/max, in total and by part "
                    "(graph, mpc, impedance, ik), as timed inside the tick.")
    tick.add_argument("--plant", choices=("sda5f", "hands"), default="sda5f",
                      help="plant to walk (default sda5f: the tick includes the arms' IK)")
    tick.add_argument("--repeats", type=_positive_int, default=2,
                      help="walks per gait mode (default 2)")
    tick.add_argument("--json", type=Path, metavar="FILE", help="write the results as JSON here")
    tick.add_argument("--out", type=Path, metavar="DIR",
                      help="write bench_tick.json and bench_tick.md into this directory")
    tick.add_argument("--no-progress", action="store_true", help="no progress bar")
    vision = kinds.add_parser(
        "vision", help="AprilTag box pose from rendered frames of a walk",
        description="Walks the box in a hands plant (exp1 QS; --plant), renders the three cameras, "
                    "estimates the box's pose with pivotcpp.vision and reports the Euler-angle "
                    "error against the plant's truth and the detection time per frame.")
    vision.add_argument("--frames", type=_positive_int, default=60,
                        help="frame sets (three images each) to estimate (default 60)")
    vision.add_argument("--json", type=Path, metavar="FILE",
                        help="write the results as JSON here")
    vision.add_argument("--out", type=Path, metavar="DIR",
                        help="write bench_vision.json and bench_vision.md into this directory")
    vision.add_argument("--plant", choices=("hands", "mujoco"), default="hands",
                        help="the plant whose renderer draws the frames (default hands: "
                             "PyBullet's TinyRenderer; mujoco: MuJoCo's, on EGL)")
    vision.add_argument("--no-progress", action="store_true", help="no progress bar")
    plant = kinds.add_parser(
        "plant", help="the cost of a physics step and a camera frame in each engine",
        description="Steps each plant with the hands holding the box and renders its cameras "
                    "(at the configured size and at 640 x 480); reports p50/p99/max wall time "
                    "per control period, per physics step and per camera frame.")
    plant.add_argument("--plants", default="hands,mujoco", metavar="LIST",
                       help=f"comma-separated plants (default hands,mujoco; any of "
                            f"{', '.join(RUN_PLANTS)})")
    plant.add_argument("--periods", type=_positive_int, default=200,
                       help="control periods timed per plant (default 200)")
    plant.add_argument("--frames", type=_positive_int, default=10,
                       help="renders per camera and size (default 10)")
    plant.add_argument("--json", type=Path, metavar="FILE", help="write the results as JSON here")
    plant.add_argument("--out", type=Path, metavar="DIR",
                       help="write bench_plant.json and bench_plant.md into this directory")
    plant.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_run(commands)
    _add_sweep(commands)
    return parser


RUN_SCENARIOS = ("sim", "exp1", "exp2", "exp3", "walk")
RUN_PLANTS = plant_names()
PLANT_HELP = "the simulated plant (default hands): " + "; ".join(
    f"{name}, {PLANTS[name].doc}" for name in RUN_PLANTS)


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be >= 0")
    return value


def _add_run(commands) -> None:
    run = commands.add_parser(
        "run", help="walk the box in the simulator: the paper's scenarios",
        description="Runs a walking scenario in a simulated plant and writes DIR/result.json "
                    "(docs/results-format.md) with its tables and figures. sim: the paper's "
                    "simulation (QS for one step, then DS for three); exp1: two steps DS only "
                    "and two QS only, Table 1 beside the paper's; walk: one walk as configured. "
                    "Configuration keys: docs/configuration.md.")
    run.add_argument("scenario", choices=RUN_SCENARIOS, metavar="SCENARIO",
                     help="one of " + ", ".join(RUN_SCENARIOS))
    run.add_argument("--config", type=Path, metavar="FILE",
                     help="a TOML file over the paper's defaults (configs/paper.toml)")
    run.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE",
                     help="override one key, the value in TOML (box.size=[0.5,0.35,0.25], "
                          "walk.policy=qs); repeatable, applied in order after --config")
    run.add_argument("--plant", choices=RUN_PLANTS, default="hands", help=PLANT_HELP)
    run.add_argument("--out", type=Path, metavar="DIR",
                     help="output directory (default out/<scenario>)")
    run.add_argument("--seed", type=_non_negative_int, metavar="N", help="sets sim.seed")
    run.add_argument("--seeds", type=_positive_int, default=1, metavar="N",
                     help="walk every run once per seed, sim.seed to sim.seed + N - 1 (the "
                          "sensors' draws); the tables give success rates (default 1)")
    run.add_argument("--workers", type=_positive_int, default=1, metavar="K",
                     help="walk the runs in K worker processes (default 1; no --video, "
                          "--realtime or --gui with more)")
    run.add_argument("--gui", action="store_true", help="open PyBullet's GUI (sets sim.gui)")
    run.add_argument("--video", type=Path, metavar="PATH",
                     help="write the run seen from a fixed camera: MP4 with ffmpeg, else GIF "
                          "(one file per run, <stem>_<run> when a scenario has several)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--oracle", action="store_true",
                     help="debugging: give the controller the plant's true box state instead of "
                          "the cameras' estimate (sets sensing.enabled = false)")
    run.add_argument("--realtime", action="store_true",
                     help="run the plant at wall-clock pace against the controller in its "
                          "fixed-rate C++ thread instead of lockstep; result.json adds the "
                          "timing (docs/realtime.md)")


def _import_pybullet_quietly() -> None:
    """pybullet prints its build time on stderr when it is imported: import it with stderr
    muted, so that an error found once the plant is built is still the only line there."""
    if "pybullet" in sys.modules:
        return
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet  # noqa: F401
    except ImportError:
        pass  # the plant's own import says so, unmuted
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _make_directory(option: str, given: Path, directory: Path) -> None:
    """Creates ``directory`` (for ``option given``), or UsageError saying why it cannot be."""
    for parent in (directory, *directory.parents):
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"{option} {given}: {parent} exists and is not a directory")
            break
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {given}: cannot create {directory} ({exc.strerror})") from None


def _run(args) -> int:
    from .config import ConfigError, load_config
    from .experiments.scenarios import OVERLAYS, DriverMissing, run_scenario
    from .sim.plant import plant_overlays

    overrides = list(args.overrides)
    if args.seed is not None:
        overrides.append(f"sim.seed={args.seed}")
    if args.gui:
        overrides.append("sim.gui=true")
    if args.oracle:
        overrides.append("sensing.enabled=false")
    try:
        config = load_config(args.config, overrides,
                             overlays=OVERLAYS[args.scenario] + plant_overlays(args.plant))
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    if args.workers > 1 and (args.video is not None or args.realtime or args.gui):
        raise UsageError("--workers > 1 walks in worker processes: run --video, --realtime or "
                         "--gui with --workers 1")
    _import_pybullet_quietly()
    from .experiments.faults import check_fault_config
    from .sim.config import PlantConfig, PlantConfigError

    try:
        check_fault_config(config, realtime=args.realtime)
        PlantConfig.from_mapping(config)  # the plant's own rules, before anything is written
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    out = args.out if args.out is not None else Path("out") / args.scenario
    _make_directory("--out", out, out)
    if args.video is not None:
        _make_directory("--video", args.video, args.video.parent)
    try:
        result = run_scenario(args.scenario, config, plant=args.plant, out_dir=out,
                              progress=not args.no_progress, video=args.video,
                              realtime=args.realtime, seeds=args.seeds, workers=args.workers)
    except (DriverMissing, PlantConfigError) as exc:  # the plant could not be built as set
        raise UsageError(str(exc)) from None
    print(result.summary)
    for note in result.notes:
        print(f"pivotcpp: note: {note}", file=sys.stderr)
    print(f"\nwrote {', '.join(str(p) for p in result.files)}")
    return 0 if result.success else 1


def _add_sweep(commands) -> None:
    sweep = commands.add_parser(
        "sweep", help="Monte Carlo trials: random disturbances, each policy on the same draws",
        description="Walks N trials, each a random bottle or push, box, model error, sensors "
                    "and walk (--draw) drawn from (seed, trial), with every policy of --policies "
                    "(default: the switching controller and DS only) on the same draw, in "
                    "sensing mode (configs/exp3.toml). "
                    "Appends DIR/trials.jsonl as trials finish and resumes from it; writes "
                    "DIR/summary.json, summary.md and success_vs_<var>.png "
                    "(docs/reliability.md).")
    sweep.add_argument("--trials", type=_positive_int, required=True, metavar="N",
                       help="trials 0..N-1 (a resumed sweep runs those not yet done)")
    sweep.add_argument("--seed", type=_non_negative_int, default=0, metavar="S",
                       help="the sweep's seed: trial i draws from numpy's default_rng((S, i)) "
                            "(default 0)")
    sweep.add_argument("--out", type=Path, default=Path("out/sweep"), metavar="DIR",
                       help="output directory (default out/sweep)")
    backend = sweep.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=_positive_int, metavar="K",
                         help="local worker processes (default: the CPU count)")
    backend.add_argument("--ray", metavar="ADDRESS",
                         help="run the trials as Ray tasks: 'local' starts Ray on this machine, "
                              "'auto' joins a running cluster, or a cluster address")
    sweep.add_argument("--config", type=Path, metavar="FILE",
                       help="a TOML file over configs/paper.toml and configs/exp3.toml")
    sweep.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="KEY=VALUE", help="override one key (TOML value); repeatable")
    sweep.add_argument("--plant", choices=RUN_PLANTS, default="hands", help=PLANT_HELP)
    sweep.add_argument("--policies", default=",".join(DEFAULT_POLICIES), metavar="LIST",
                       help="comma-separated policies every draw is walked with, the first "
                            "paired against the others (default graph,ds; any of "
                            f"{', '.join(POLICIES)}: docs/reliability.md)")
    sweep.add_argument("--draw", choices=DRAWS, default=DEFAULT_DRAW,
                       help="what each trial draws: wide (any bottle, push, box, model error, "
                            "sensors and walk: docs/reliability.md), narrow (bottles up to "
                            "2 kg on the top's centre, pushes down on the hind edge) or "
                            "horizontal (the wide draw with every trial a horizontal push of "
                            f"0-20 N for 0.2 s on a side, front or back face); default "
                            f"{DEFAULT_DRAW}")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")


def _sweep(args) -> int:
    from .config import ConfigError, load_config
    from .experiments.scenarios import OVERLAYS
    from .experiments.sweep import SweepError, run_sweep
    from .sim.plant import plant_overlays

    try:
        config = load_config(args.config, args.overrides,
                             overlays=OVERLAYS["exp3"] + plant_overlays(args.plant))
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    if args.ray is not None and not args.ray.strip():
        raise UsageError("--ray: expected an address ('local', 'auto' or host:port)")
    try:
        result = run_sweep(config, plant=args.plant, trials=args.trials, seed=args.seed,
                           out_dir=args.out, workers=args.workers, ray_address=args.ray,
                           progress=not args.no_progress, policies=args.policies,
                           draw=args.draw)
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    print(result.markdown)
    print(f"\nwrote {', '.join(str(p) for p in result.files)}")
    return 1 if result.errors else 0


def _check_outputs(args) -> None:
    if args.json is not None and not args.json.parent.is_dir():
        raise UsageError(f"--json {args.json}: directory {args.json.parent} does not exist")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out}: exists and is not a directory")


def _bench(args) -> int:
    from . import bench

    _check_outputs(args)
    if args.kind in ("plant", "vision"):
        _import_pybullet_quietly()  # the plants import it: an error stays the only stderr line
    if args.kind == "plant":
        from .bench import plant

        names = [n.strip() for n in args.plants.split(",") if n.strip()]
        unknown = [n for n in names if n not in RUN_PLANTS]
        if not names or unknown:
            raise UsageError(f"--plants {args.plants}: expected plants among "
                             f"{', '.join(RUN_PLANTS)}")
        return plant.main(args.json, args.out, plants=names, periods=args.periods,
                          frames=args.frames, progress=not args.no_progress)
    if args.kind == "vision":
        from .bench import vision

        return vision.main(args.json, args.out, frames=args.frames,
                           progress=not args.no_progress, plant=args.plant)
    if args.kind == "tick":
        from .bench import tick

        return tick.main(args.json, args.out, plant=args.plant, repeats=args.repeats,
                         progress=not args.no_progress)
    if args.kind == "loop":
        from .bench import loop

        return loop.main(args.json, args.out, seconds=args.seconds,
                         rates=[float(r) for r in args.rates])
    if args.kind == "mpc":
        if bench.problems.record_closed_loop_available():
            try:
                sequences = bench.mpc_sequences(args.horizons, args.ticks)
            except ValueError as exc:  # the C++ side rejected a setting (std::invalid_argument)
                raise UsageError(str(exc)) from None
        else:
            print("pivotcpp: note: pivotcpp.mpc.record_closed_loop is not in this build; "
                  "timing MPC-shaped stand-in QPs instead (labelled so in the results)",
                  file=sys.stderr)
            sequences = bench.mpc_standin_sequences(args.horizons, args.ticks)
        settings = {"ticks": args.ticks, "horizons": args.horizons}
    else:
        sequences = bench.random_sequences(args.sizes, args.instances, args.seed)
        settings = {"instances": args.instances, "sizes": args.sizes, "seed": args.seed}
    results = bench.run(sequences, solver_names=args.solvers, progress=not args.no_progress)
    summary = bench.summary_json(results, f"bench {args.kind}", settings)
    from .bench.report import write_outputs

    write_outputs(args.kind, summary, bench.markdown_table(summary), args.json, args.out)
    return 0


def _warn_in_one_line(message, category, filename, lineno, file=None, line=None) -> None:
    """A deprecated config key is one line on stderr, as an error is; other warnings as
    Python shows them."""
    from .config import ConfigDeprecationWarning

    if issubclass(category, ConfigDeprecationWarning):
        print(f"pivotcpp: warning: {message}", file=sys.stderr)
    else:
        _show_warning(message, category, filename, lineno, file, line)


_show_warning = warnings.showwarning


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _warn_in_one_line
    try:
        if args.command == "bench":
            return _bench(args)
        if args.command == "run":
            return _run(args)
        if args.command == "sweep":
            return _sweep(args)
    except UsageError as exc:
        print(f"pivotcpp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pivotcpp: interrupted", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":
    sys.exit(main())
