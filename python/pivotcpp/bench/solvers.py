# ruff: noqa: E741  (l, u: the bounds l <= Cx <= u, named as in the API)
"""Every solver behind one interface: ``prepare(H, g, C, l, u)`` (untimed: the conversion to the
solver's own problem format) then ``solve()`` (timed: the solver call through its Python
binding), returning (x, iterations, ok). Solvers whose package is missing are left out."""

from __future__ import annotations

import numpy as np

from .. import qp as _qp

_BIG = 1e20  # "no bound" for the solvers that want finite numbers


class Ours:
    """pivotcpp.qp.DenseQp: one solver reused along the sequence (warm) or reset before each
    instance (cold)."""

    def __init__(self, n: int, m: int, warm: bool):
        self.name = "ours-warm" if warm else "ours-cold"
        self._warm = warm
        self._solver = _qp.DenseQp(n, m)

    def prepare(self, H, g, C, l, u):
        self._args = (H, g, C, l, u)

    def solve(self):
        if not self._warm:
            self._solver.reset_warm_start()
        res = self._solver.solve(*self._args)
        return res.x, res.iterations, res.status == _qp.Status.solved


class ProxsuiteWarm:
    """proxsuite.proxqp.dense.QP: init on the first instance, update() on the next ones and
    solve() warm-started from the previous solution (WARM_START_WITH_PREVIOUS_RESULT)."""

    name = "proxsuite-warm"

    def __init__(self, n: int, m: int, eps_abs: float = 1e-9):
        import proxsuite

        self._px = proxsuite.proxqp
        self._qp = proxsuite.proxqp.dense.QP(n, 0, m)
        self._qp.settings.eps_abs = eps_abs
        self._qp.settings.eps_rel = 0.0
        self._qp.settings.verbose = False
        self._qp.settings.initial_guess = self._px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._initialised = False

    def prepare(self, H, g, C, l, u):
        self._args = (H, g, None, None, C, np.maximum(l, -_BIG), np.minimum(u, _BIG))

    def solve(self):
        if self._initialised:
            self._qp.update(*self._args)
        else:
            self._qp.init(*self._args)
            self._initialised = True
        self._qp.solve()
        r = self._qp.results
        return r.x, r.info.iter, r.info.status == self._px.QPSolverOutput.PROXQP_SOLVED


class Daqp:
    """daqp.solve (a dual active-set method), warm-started with the previous solve's
    multipliers as dual_start (which sets its initial active set)."""

    name = "daqp-warm"

    def __init__(self, n: int, m: int):
        import daqp

        self._daqp = daqp
        self._lam = None

    def prepare(self, H, g, C, l, u):
        sense = np.where(l == u, 5, 0).astype(np.int32)
        self._args = (H, g, C, np.minimum(u, _BIG), np.maximum(l, -_BIG), sense)

    def solve(self):
        kwargs = {} if self._lam is None else {"dual_start": self._lam}
        x, _, exitflag, info = self._daqp.solve(*self._args, **kwargs)
        ok = exitflag == 1
        self._lam = np.asarray(info["lam"]) if ok else None
        return np.asarray(x), int(info["iterations"]), ok


class Quadprog:
    """quadprog.solve_qp (Goldfarb-Idnani, cold): min 1/2 x'Gx - a'x s.t. A'x >= b, the first
    meq rows equalities."""

    name = "quadprog"

    def __init__(self, n: int, m: int):
        import quadprog

        self._solve_qp = quadprog.solve_qp

    def prepare(self, H, g, C, l, u):
        self._args = quadprog_arguments(H, g, C, l, u)

    def solve(self):
        try:
            out = self._solve_qp(*self._args)
        except ValueError:  # "constraints are inconsistent, no solution"
            return None, 0, False
        return out[0], int(out[3][0]), True


def quadprog_arguments(H, g, C, l, u):
    eq = np.isfinite(l) & (l == u)
    lower = np.isfinite(l) & ~eq
    upper = np.isfinite(u) & ~eq
    A = np.vstack([C[eq], C[lower], -C[upper]])
    b = np.concatenate([l[eq], l[lower], -u[upper]])
    return H, -g, np.ascontiguousarray(A.T), b, int(eq.sum())


class Osqp:
    """OSQP (ADMM), eps_abs = eps_rel = 1e-6, warm_starting on; set up on the first instance
    with dense sparsity patterns, then update(q, l, u, Px, Ax)."""

    name = "osqp-warm"

    def __init__(self, n: int, m: int, eps: float = 1e-6):
        import osqp
        from scipy import sparse

        self._osqp = osqp
        self._sparse = sparse
        self._eps = eps
        self._solver = None
        rows, cols = np.triu_indices(n)
        order = np.lexsort((rows, cols))  # column-major, as CSC stores them
        self._p_rows, self._p_cols = rows[order], cols[order]
        self._n, self._m = n, m

    def prepare(self, H, g, C, l, u):
        self._px = H[self._p_rows, self._p_cols]
        self._ax = C.T.reshape(-1)  # column-major values of C
        self._q, self._l, self._u = g, np.maximum(l, -_BIG), np.minimum(u, _BIG)
        self._H, self._C = H, C

    def _setup(self):
        n, m = self._n, self._m
        P = self._sparse.csc_matrix((self._px, (self._p_rows, self._p_cols)), shape=(n, n))
        a_rows = np.tile(np.arange(m), n)
        a_cols = np.repeat(np.arange(n), m)
        A = self._sparse.csc_matrix((self._ax, (a_rows, a_cols)), shape=(m, n))
        # Keep the full pattern even where a first instance has zeros.
        P.data[:] = self._px
        A.data[:] = self._ax
        self._solver = self._osqp.OSQP()
        self._solver.setup(P=P, q=self._q, A=A, l=self._l, u=self._u, eps_abs=self._eps,
                           eps_rel=self._eps, warm_starting=True, verbose=False)

    def solve(self):
        if self._solver is None:
            self._setup()
        else:
            self._solver.update(q=self._q, l=self._l, u=self._u, Px=self._px, Ax=self._ax)
        res = self._solver.solve()
        ok = res.info.status_val == self._osqp.SolverStatus.OSQP_SOLVED
        return res.x, int(res.info.iter), ok


# name -> factory(n, m); the order is the table's.
SOLVERS = {
    "ours-warm": lambda n, m: Ours(n, m, warm=True),
    "ours-cold": lambda n, m: Ours(n, m, warm=False),
    "proxsuite-warm": ProxsuiteWarm,
    "daqp-warm": Daqp,
    "quadprog": Quadprog,
    "osqp-warm": Osqp,
}
PEERS = ("proxsuite-warm", "daqp-warm", "quadprog", "osqp-warm")


def available_solvers(n: int, m: int, names=None):
    """Instances of the requested solvers whose packages import; returns (solvers, missing)."""
    solvers, missing = [], []
    for name in names or SOLVERS:
        try:
            solvers.append(SOLVERS[name](n, m))
        except ImportError as exc:
            missing.append(f"{name} ({exc})")
    return solvers, missing
