"""Our dense QP solver from Python: ``solve(H, g, C, l, u)`` and ``DenseQp(n, m)``.

Solves ``min 1/2 x'Hx + g'x  s.t.  l <= Cx <= u`` exactly (a Goldfarb-Idnani dual active-set
method). ``l[i] == u[i]`` makes row i an equality; ``-inf``/``inf`` leave a side open.
"""

from __future__ import annotations

import numpy as np

from ._core import qp as _qp

Settings = _qp.Settings
Result = _qp.Result
Status = _qp.Status

__all__ = ["DenseQp", "Result", "Settings", "Status", "solve"]


def _matrix(name: str, value, rows: int | None, cols: int | None) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {a.shape}")
    if (rows is not None and a.shape[0] != rows) or (cols is not None and a.shape[1] != cols):
        want = (rows if rows is not None else "m", cols if cols is not None else "n")
        raise ValueError(f"{name} has shape {a.shape}, expected ({want[0]}, {want[1]})")
    return a


def _vector(name: str, value, size: int) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 2 and 1 in a.shape:
        a = a.reshape(-1)
    if a.ndim != 1 or a.shape[0] != size:
        raise ValueError(f"{name} has shape {a.shape}, expected ({size},)")
    return a


def _arguments(H, g, C, l, u, n=None, m=None):
    H = _matrix("H", H, n, n)
    n = H.shape[0]
    if H.shape[1] != n:
        raise ValueError(f"H must be square, got shape {H.shape}")
    g = _vector("g", g, n)
    if C is None:
        if l is not None or u is not None:
            raise ValueError("l and u given without C: pass C (m, n) too")
        C = np.zeros((0, n))
    C = _matrix("C", C, m, n)
    m = C.shape[0]
    l = np.full(m, -np.inf) if l is None else _vector("l", l, m)
    u = np.full(m, np.inf) if u is None else _vector("u", u, m)
    return H, g, C, l, u


class DenseQp:
    """A solver for problems of n variables and m rows that warm-starts each solve from the
    previous one's active set (what a controller wants from tick to tick)."""

    def __init__(self, n: int, m: int, settings: Settings | None = None):
        self._n, self._m = int(n), int(m)
        self._solver = _qp.DenseQp(self._n, self._m, settings or Settings())

    @property
    def n(self) -> int:
        return self._n

    @property
    def m(self) -> int:
        return self._m

    def solve(self, H, g, C=None, l=None, u=None) -> Result:
        args = _arguments(H, g, C, l, u, self._n, self._m)
        return self._solver.solve(*args)

    def reset_warm_start(self) -> None:
        self._solver.reset_warm_start()


def solve(H, g, C=None, l=None, u=None, settings: Settings | None = None) -> Result:
    """Solves one QP from scratch. Returns a Result with .status, .x, .multipliers,
    .iterations, .objective (and .message saying why when the status is bad_input)."""
    H, g, C, l, u = _arguments(H, g, C, l, u)
    solver = _qp.DenseQp(H.shape[0], C.shape[0], settings or Settings())
    return solver.solve(H, g, C, l, u)
