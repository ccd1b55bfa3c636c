# ruff: noqa: E741  (l, u: the bounds l <= Cx <= u, named as in the API)
"""The QP sequences the benchmarks run: condensed pivot-MPC QPs of closed-loop runs (recorded
by the C++ closed-loop recorder), or seeded random dense QPs that drift along a sequence."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class QpSequence:
    """One sequence of QPs min 1/2 x'Hx + g'x s.t. l <= Cx <= u sharing (n, m)."""

    label: str  # e.g. "n_p=10"
    source: str  # where the instances come from
    instances: list[tuple[np.ndarray, ...]] = field(default_factory=list)  # (H, g, C, l, u)
    params: dict = field(default_factory=dict)  # e.g. {"horizon": 10}

    @property
    def n(self) -> int:
        return self.instances[0][0].shape[0]

    @property
    def m(self) -> int:
        return self.instances[0][2].shape[0]


def _as_instance(q) -> tuple[np.ndarray, ...]:
    if isinstance(q, (tuple, list)):
        parts = q
    elif isinstance(q, dict):  # what pivotcpp.mpc.record_closed_loop returns
        parts = [q[k] for k in ("H", "g", "C", "l", "u")]
    else:
        parts = [getattr(q, k) for k in ("H", "g", "C", "l", "u")]
    return tuple(np.ascontiguousarray(p, dtype=np.float64) for p in parts)


def record_closed_loop_available() -> bool:
    from .. import mpc

    return hasattr(mpc, "record_closed_loop")


def mpc_sequences(horizons, ticks: int) -> list[QpSequence]:
    """The QPs of each tick of a closed-loop run of the pivot MPC, one sequence per horizon.
    Raises RuntimeError when the recorder is not in the extension (see mpc_standin_sequences)."""
    from .. import mpc

    if not record_closed_loop_available():
        raise RuntimeError(
            "pivotcpp.mpc.record_closed_loop is not in this build of the extension; "
            "rebuild with `make setup`")
    sequences = []
    for horizon in horizons:
        settings = mpc.Settings()
        settings.horizon = int(horizon)
        qps = [_as_instance(q) for q in mpc.record_closed_loop(settings, int(ticks))]
        sequences.append(QpSequence(label=f"n_p={horizon}", source="record_closed_loop",
                                    instances=qps, params={"horizon": int(horizon)}))
    return sequences


def random_sequences(sizes, instances: int, seed: int = 0) -> list[QpSequence]:
    """For each n in sizes: a strictly convex QP with n variables and 2n rows (n/6 equalities,
    bounds and general two- and one-sided rows) whose g and bounds drift smoothly along the
    sequence, as a controller's QP does from tick to tick."""
    sequences = []
    for n in sizes:
        rng = np.random.default_rng(seed + int(n))
        n = int(n)
        Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        H = (Q * np.logspace(0.0, 2.0, n)) @ Q.T
        H = 0.5 * (H + H.T)
        m = 2 * n
        n_eq = n // 6
        C = np.vstack([rng.standard_normal((n_eq, n)), np.eye(n)[: n // 2],
                       rng.standard_normal((m - n_eq - n // 2, n))])
        x0 = rng.standard_normal(n)
        c0 = C @ x0
        l0 = c0 - rng.uniform(0.1, 1.0, m)
        u0 = c0 + rng.uniform(0.1, 1.0, m)
        kind = rng.uniform(size=m)
        l0[kind < 0.2] = -np.inf
        u0[kind > 0.8] = np.inf
        l0[:n_eq] = u0[:n_eq] = c0[:n_eq]
        g0, dg = 5.0 * rng.standard_normal(n), rng.standard_normal(n)
        db = rng.standard_normal(m)
        seq = []
        for k in range(int(instances)):
            s = np.sin(0.05 * k)
            shift = 0.05 * s * db
            l, u = l0 + shift, u0 + shift
            l[:n_eq] = u[:n_eq]
            seq.append((H, g0 + s * dg, C, l, u))
        sequences.append(QpSequence(label=f"n={n}", source=f"random (seed {seed})",
                                    instances=seq, params={"n": n, "m": m}))
    return sequences


def mpc_standin_sequences(horizons, ticks: int, seed: int = 0) -> list[QpSequence]:
    """Stand-ins for the closed-loop MPC QPs while the recorder is not bound: the same sizes
    (6 n_p forces, 15 n_p rows) and block structure (per step: 5 friction-cone rows per hand on
    its force, 5 no-slip rows on the floor reaction f0 = w - f1 - f2), H = Gamma' Gamma + beta I
    with Gamma block lower triangular, and g, w drifting smoothly from tick to tick. Their
    source is labelled as such in every table."""
    mu, f_max, beta = 0.5, 40.0, 1e-4
    sequences = []
    for horizon in horizons:
        rng = np.random.default_rng(seed + int(horizon))
        n, m = 6 * int(horizon), 15 * int(horizon)
        Gamma = np.tril(rng.standard_normal((n, n))) * 0.05
        H = Gamma.T @ Gamma + beta * np.eye(n)
        C = np.zeros((m, n))
        sides = []  # (row, lower?, f0 component weights on w)
        nrm = [np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])]
        t_dir, o_dir = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
        for k in range(int(horizon)):
            r = 15 * k
            for hand in range(2):
                cols = slice(6 * k + 3 * hand, 6 * k + 3 * hand + 3)
                C[r, cols] = t_dir - mu * nrm[hand]
                C[r + 1, cols] = t_dir + mu * nrm[hand]
                C[r + 2, cols] = o_dir - mu * nrm[hand]
                C[r + 3, cols] = o_dir + mu * nrm[hand]
                C[r + 4, cols] = nrm[hand]
                r += 5
            minus = np.zeros((3, n))
            minus[:, 6 * k:6 * k + 3] = -np.eye(3)
            minus[:, 6 * k + 3:6 * k + 6] = -np.eye(3)
            ex, ey, ez = minus
            C[r:r + 5] = [ez, ex - mu * ez, ex + mu * ez, ey - mu * ez, ey + mu * ez]
            sides.append(r)
        g0, dg = 0.05 * rng.standard_normal(n), 0.05 * rng.standard_normal(n)
        seq = []
        for tick in range(int(ticks)):
            s = np.sin(0.04 * tick)
            l, u = np.full(m, -np.inf), np.full(m, np.inf)
            for k, r in enumerate(sides):
                for hand in range(2):
                    h = 15 * k + 5 * hand
                    u[h], l[h + 1], u[h + 2], l[h + 3] = 0.0, 0.0, 0.0, 0.0
                    l[h + 4], u[h + 4] = 0.0, f_max
                w_z = 13.7 * (0.45 + 0.15 * np.sin(0.04 * tick + 0.3 * k))
                l[r] = -w_z  # f0_z >= 0
                u[r + 1], l[r + 2] = mu * w_z, -mu * w_z  # |f0_x| <= mu f0_z
                u[r + 3], l[r + 4] = mu * w_z, -mu * w_z  # |f0_y| <= mu f0_z
            seq.append((H, g0 + s * dg, C, l, u))
        sequences.append(QpSequence(
            label=f"n_p={horizon}", source="stand-in (record_closed_loop not bound yet)",
            instances=seq, params={"horizon": int(horizon)}))
    return sequences
