"""The ``pivotcpp`` command line.

    pivotcpp bench mpc [--ticks N] [--horizons 10 20] [--json FILE] [--out DIR]
    pivotcpp bench qp  [--instances N] [--sizes 30 90] [--json FILE] [--out DIR]
    (both: [--solvers NAME ...] [--no-progress])

Bad arguments print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .bench.solvers import SOLVERS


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
    return parser


def _check_outputs(args) -> None:
    if args.json is not None and not args.json.parent.is_dir():
        raise UsageError(f"--json {args.json}: directory {args.json.parent} does not exist")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out}: exists and is not a directory")


def _bench(args) -> int:
    from . import bench

    _check_outputs(args)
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
    table = bench.markdown_table(summary)
    print(table)
    text = json.dumps(summary, indent=2) + "\n"
    if args.json is not None:
        args.json.write_text(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / f"bench_{args.kind}.json").write_text(text)
        (args.out / f"bench_{args.kind}.md").write_text(table + "\n")
    return 0


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "bench":
            return _bench(args)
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
