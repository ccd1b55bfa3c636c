"""Times the solvers on QP sequences, interleaved: for each instance every solver runs once, in
an order that rotates from instance to instance, so machine noise hits all of them alike."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .problems import QpSequence
from .solvers import available_solvers

REFERENCE = "quadprog"


@dataclass
class SolverRun:
    """One solver on one sequence: per-instance times (µs), iterations, errors vs quadprog."""

    solver: str
    times_us: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)  # |x - x_quadprog|_inf / max(1, |x_qp|)
    failures: int = 0  # instances the solver did not report solved


@dataclass
class SequenceRun:
    sequence: QpSequence
    runs: dict[str, SolverRun]
    missing: list[str]


def run(sequences: list[QpSequence], solver_names=None, progress: bool = True):
    """Runs every available solver on every instance of every sequence."""
    from tqdm import tqdm

    total = sum(len(s.instances) for s in sequences)
    results = []
    with tqdm(total=total, desc="bench", unit="qp", disable=not progress or None,
              leave=False) as bar:
        for seq in sequences:
            solvers, missing = available_solvers(seq.n, seq.m, solver_names)
            if not solvers:
                raise RuntimeError("none of the requested solvers is installed: "
                                   + ", ".join(missing))
            runs = {s.name: SolverRun(s.name) for s in solvers}
            for k, instance in enumerate(seq.instances):
                answers = {}
                shift = k % len(solvers)
                for solver in solvers[shift:] + solvers[:shift]:
                    solver.prepare(*instance)
                    start = time.perf_counter_ns()
                    x, iterations, ok = solver.solve()
                    elapsed = (time.perf_counter_ns() - start) * 1e-3
                    r = runs[solver.name]
                    r.times_us.append(elapsed)
                    r.iterations.append(iterations)
                    r.failures += not ok
                    answers[solver.name] = x if ok else None
                ref = answers.get(REFERENCE)
                for name, x in answers.items():
                    if ref is not None and x is not None:
                        err = float(np.abs(np.asarray(x) - ref).max() / max(1.0, np.abs(ref).max()))
                        runs[name].errors.append(err)
                bar.update(1)
            results.append(SequenceRun(seq, runs, missing))
    return results
