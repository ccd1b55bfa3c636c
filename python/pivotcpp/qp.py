"""Our dense QP solver from Python: ``solve(H, g, C, l, u)`` and ``DenseQp(n, m)``.

Solves ``min 1/2 x'Hx + g'x  s.t.  l <= Cx <= u`` exactly (a Goldfarb-Idnani dual active-set
method, docs/qp.md). ``l[i] == u[i]`` makes row i an equality; ``-inf``/``inf`` leave a side
open. Arrays are used without a copy when they are C-contiguous float64. Wrong shapes raise
``ValueError`` naming the argument with the expected and the actual shape; NaN/Inf, ``l > u`` or
an indefinite H give ``Status.bad_input`` with the reason in ``Result.message``.
"""

from __future__ import annotations

import numpy as np

from ._core import qp as _qp

DenseQp = _qp.DenseQp
Settings = _qp.Settings
Result = _qp.Result
Status = _qp.Status

__all__ = ["DenseQp", "Result", "Settings", "Status", "solve"]


def solve(H, g, C=None, l=None, u=None, settings: Settings | None = None) -> Result:  # noqa: E741
    """Solves one QP from scratch. Returns a Result with .status, .x, .multipliers,
    .iterations, .objective (and .message saying why when the status is bad_input).

    C may be None (no rows); l or u may be None (that side open on every row)."""
    H = np.asarray(H, dtype=np.float64)
    if C is None:
        if l is not None or u is not None:
            raise ValueError("l and u given without C: pass C (m, n) too")
        n = H.shape[0] if H.ndim == 2 else 0
        C = np.zeros((0, n))
    C = np.asarray(C, dtype=np.float64)
    m = C.shape[0] if C.ndim >= 1 else 0
    if l is None:
        l = np.full(m, -np.inf)  # noqa: E741
    if u is None:
        u = np.full(m, np.inf)
    return _qp.solve_once(H, g, C, l, u, settings or Settings())
