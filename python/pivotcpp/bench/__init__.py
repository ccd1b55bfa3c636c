"""Benchmarks of pivotcpp's QP solver against its peers, through their Python bindings.

``run(sequences, ...)`` times every solver on every instance, interleaved instance by instance;
``mpc_sequences`` / ``random_sequences`` build the QP sequences; ``report`` turns the timings
into the table (Markdown) and the JSON document. The command line is ``pivotcpp bench``.
"""

from .problems import QpSequence, mpc_sequences, mpc_standin_sequences, random_sequences
from .report import markdown_table, summary_json
from .runner import run
from .solvers import SOLVERS, available_solvers

__all__ = [
    "SOLVERS",
    "QpSequence",
    "available_solvers",
    "markdown_table",
    "mpc_sequences",
    "mpc_standin_sequences",
    "random_sequences",
    "run",
    "summary_json",
]
