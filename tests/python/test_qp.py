# ruff: noqa: E741  (l, u: the bounds l <= Cx <= u, named as in the API)
"""pivotcpp.qp cross-checked against independent solvers: quadprog (an exact dual active-set
method) and proxsuite (dense proximal ALM), plus a KKT certificate of our own solution and
problems whose optimum is known by construction.

Problem families (all seeded):
  * random strictly convex QPs, n in [5, 150], with equality rows, bound rows (rows of the
    identity), one- and two-sided rows, +-inf sides;
  * known-optimum QPs built from the KKT conditions: duplicated active rows, more active rows than
    variables, weakly active rows (on the bound, multiplier zero);
  * provably infeasible QPs (a Farkas certificate is built in), which must come back infeasible;
  * a warm-started sequence, and the condensed pivot-MPC QPs of a closed-loop run;
  * bad input: wrong shapes (ValueError), NaN/Inf, l > u, indefinite H (status bad_input).
"""

from __future__ import annotations

import numpy as np
import proxsuite
import pytest
import quadprog

import pivotcpp
from pivotcpp import qp

Status = qp.Status

X_RTOL = 1e-8  # |x - x_ref|_inf / max(1, |x_ref|_inf)
VIOLATION_TOL = 1e-9  # per row, relative to max(1, |bound|)
KKT_TOL = 1e-8  # stationarity, relative to the problem's scale


# --- problem generators -------------------------------------------------------------------------


def spd(rng: np.random.Generator, n: int, cond: float = 1e3) -> np.ndarray:
    """A symmetric positive definite matrix with eigenvalues log-spaced in [1, cond]."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.logspace(0.0, np.log10(cond), n)) @ Q.T


def random_qp(seed: int):
    """A strictly convex QP that is feasible by construction (bounds placed around C x0)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 151))
    n_eq = int(rng.integers(0, max(1, n // 4)))
    n_bounds = int(rng.integers(0, n + 1))
    n_general = int(rng.integers(0, 2 * n))
    H = spd(rng, n, cond=10.0 ** rng.uniform(0.0, 3.0))
    g = 10.0 * rng.standard_normal(n)
    bound_rows = np.eye(n)[rng.permutation(n)[:n_bounds]]
    C = np.vstack([rng.standard_normal((n_eq, n)), bound_rows,
                   rng.standard_normal((n_general, n))])
    m = C.shape[0]
    x0 = rng.standard_normal(n)
    c0 = C @ x0
    l = c0 - rng.uniform(0.0, 2.0, m)
    u = c0 + rng.uniform(0.0, 2.0, m)
    kind = rng.uniform(size=m)
    l[kind < 0.25] = -np.inf  # upper side only
    u[kind > 0.75] = np.inf  # lower side only
    both_open = (kind > 0.45) & (kind < 0.5)
    l[both_open], u[both_open] = -np.inf, np.inf  # a row with no bound at all
    l[:n_eq] = u[:n_eq] = c0[:n_eq]
    order = rng.permutation(m)  # equality rows need not come first
    return H, g, C[order], l[order], u[order]


def known_optimum_qp(seed: int):
    """A QP whose unique optimum x* is known: rows are placed on or off their bounds at x* and
    g = -H x* - C_A' y_A with y_A of the right signs. Degenerate on purpose: some active rows are
    duplicated, some are combinations of others (so more rows can be active than variables),
    and some are weakly active (on their bound with y = 0)."""
    rng = np.random.default_rng(10_000 + seed)
    n = int(rng.integers(5, 61))
    H = spd(rng, n, cond=100.0)
    x_star = rng.standard_normal(n)
    n_active = int(rng.integers(1, n))
    A = rng.standard_normal((n_active, n))
    # Dependent active rows: duplicates and positive combinations of the others.
    dup = A[rng.integers(0, n_active, size=int(rng.integers(1, 4)))]
    w = rng.uniform(0.1, 1.0, size=(int(rng.integers(1, n + 4)), n_active))
    combo = w @ A  # with all-upper sides these stay consistent at x*
    A = np.vstack([A, dup, combo])
    k = A.shape[0]
    y = rng.uniform(0.5, 2.0, k)
    y[rng.uniform(size=k) < 0.3] = 0.0  # weakly active rows
    inactive = rng.standard_normal((int(rng.integers(0, 2 * n)), n))
    C = np.vstack([A, inactive])
    c_star = C @ x_star
    l = np.full(C.shape[0], -np.inf)
    u = np.full(C.shape[0], np.inf)
    u[:k] = c_star[:k]  # active at their upper side, y >= 0
    l[:k] = c_star[:k] - rng.uniform(0.5, 2.0, k)
    gap = rng.uniform(0.1, 1.0, C.shape[0] - k)
    l[k:] = c_star[k:] - gap
    u[k:] = c_star[k:] + gap
    # Mirror half the rows (c -> -c, [l, u] -> [-u, -l]) so lower sides are active too.
    flip = rng.uniform(size=C.shape[0]) < 0.5
    C[flip] *= -1.0
    l[flip], u[flip] = -u[flip], -l[flip].copy()
    y_full = np.zeros(C.shape[0])
    y_full[:k] = y
    y_full[flip] *= -1.0
    g = -H @ x_star - C.T @ y_full
    return H, g, C, l, u, x_star


def infeasible_qp(seed: int):
    """A QP with a built-in Farkas certificate: rows c_i'x >= b_i (i < k) and
    -(sum w_i c_i)'x >= b_k with b_k > -sum w_i b_i, w > 0, cannot all hold. The rows are hidden
    among feasible ones and written with a random mix of lower and upper sides."""
    rng = np.random.default_rng(20_000 + seed)
    n = int(rng.integers(5, 101))
    variant = seed % 4
    H = spd(rng, n, cond=100.0)
    g = rng.standard_normal(n)
    if variant == 0:  # the same row twice with disjoint intervals
        c = rng.standard_normal(n)
        rows = np.vstack([c, c])
        lo = np.array([0.0, 1.0 + rng.uniform(0.1, 1.0)])
        hi = np.array([1.0, 5.0])
    elif variant == 1:  # inconsistent equalities: c1'x = 1, c2'x = 1, (c1 + c2)'x = 3
        c1, c2 = rng.standard_normal((2, n))
        rows = np.vstack([c1, c2, c1 + c2])
        lo = hi = np.array([1.0, 1.0, 3.0])
    elif variant == 2:  # bounds: x_j >= 1 and x_j <= 0 on separate rows
        j = int(rng.integers(0, n))
        rows = np.eye(n)[[j, j]]
        lo = np.array([1.0, -np.inf])
        hi = np.array([np.inf, 0.0])
    else:  # Farkas: positive combination of k lower-bounded rows
        k = int(rng.integers(2, min(n, 12) + 1))
        base = rng.standard_normal((k, n))
        b = rng.standard_normal(k)
        wts = rng.uniform(0.2, 2.0, k)
        last = -(wts @ base)
        b_last = -(wts @ b) + rng.uniform(0.01, 1.0)
        rows = np.vstack([base, last])
        lo = np.append(b, b_last)
        hi = np.full(k + 1, np.inf)
    # Feasible filler rows around a random point, then shuffle and mirror.
    filler = rng.standard_normal((int(rng.integers(0, 2 * n)), n))
    c0 = filler @ rng.standard_normal(n)
    C = np.vstack([rows, filler])
    l = np.concatenate([lo, c0 - 10.0])
    u = np.concatenate([hi, c0 + 10.0])
    flip = rng.uniform(size=C.shape[0]) < 0.5
    C[flip] *= -1.0
    l[flip], u[flip] = -u[flip], -l[flip].copy()
    order = rng.permutation(C.shape[0])
    return H, g, C[order], l[order], u[order]


def mpc_shaped_qp(rng: np.random.Generator, np_steps: int, mu: float = 0.5,
                  f_max: float = 40.0, weight_n: float = 13.7):
    """A stand-in for the condensed pivot-MPC QP: 6 n_p forces, 15 n_p rows per the friction-cone
    block structure (per step: 5 rows per hand on its force, 5 no-slip rows on the floor
    reaction f0 = w - f1 - f2), H = Gamma' W Gamma + beta I with Gamma block lower triangular."""
    n = 6 * np_steps
    Gamma = np.tril(rng.standard_normal((n, n))) * 0.05
    H = Gamma.T @ Gamma + 1e-4 * np.eye(n)
    g = 0.05 * rng.standard_normal(n)
    C = np.zeros((15 * np_steps, n))
    l = np.full(15 * np_steps, -np.inf)
    u = np.full(15 * np_steps, np.inf)
    normals = [np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])]
    tangents = [np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])]
    others = [np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0])]
    for k in range(np_steps):
        r = 15 * k
        for hand in range(2):
            cols = slice(6 * k + 3 * hand, 6 * k + 3 * hand + 3)
            nrm, t, o = normals[hand], tangents[hand], others[hand]
            C[r, cols], u[r] = t - mu * nrm, 0.0
            C[r + 1, cols], l[r + 1] = t + mu * nrm, 0.0
            C[r + 2, cols], u[r + 2] = o - mu * nrm, 0.0
            C[r + 3, cols], l[r + 3] = o + mu * nrm, 0.0
            C[r + 4, cols], l[r + 4], u[r + 4] = nrm, 0.0, f_max
            r += 5
        # Floor reaction f0 = w - f1 - f2 (w: the weight it carries): affine in the forces.
        w = np.array([0.0, 0.0, weight_n * rng.uniform(0.3, 0.6)])
        minus = np.zeros((3, n))
        minus[:, 6 * k:6 * k + 3] = -np.eye(3)
        minus[:, 6 * k + 3:6 * k + 6] = -np.eye(3)
        ex, ey, ez = minus
        C[r], l[r] = ez, -w[2]  # f0_z >= 0
        C[r + 1], u[r + 1] = ex - mu * ez, -(w[0] - mu * w[2])  # f0_x - mu f0_z <= 0
        C[r + 2], l[r + 2] = ex + mu * ez, -(w[0] + mu * w[2])  # f0_x + mu f0_z >= 0
        C[r + 3], u[r + 3] = ey - mu * ez, -(w[1] - mu * w[2])
        C[r + 4], l[r + 4] = ey + mu * ez, -(w[1] + mu * w[2])
    return H, g, C, l, u


# --- independent references ---------------------------------------------------------------------


def quadprog_reference(H, g, C, l, u):
    """quadprog solves min 1/2 x'Gx - a'x s.t. A'x >= b (the first meq as equalities).
    Returns x, or None when quadprog reports the constraints inconsistent."""
    eq = np.isfinite(l) & (l == u)
    lower = np.isfinite(l) & ~eq
    upper = np.isfinite(u) & ~eq
    A = np.vstack([C[eq], C[lower], -C[upper]])
    b = np.concatenate([l[eq], l[lower], -u[upper]])
    try:
        if A.shape[0] == 0:
            x = quadprog.solve_qp(H, -g)[0]
        else:
            x = quadprog.solve_qp(H, -g, A.T.copy(), b, int(eq.sum()))[0]
    except ValueError as exc:
        if "inconsistent" in str(exc):
            return None
        raise
    return x


def proxsuite_reference(H, g, C, l, u):
    """proxsuite dense with tight tolerances; equality rows go to A x = b. Returns the result
    (x, y for A, z for the rows of C) and the row masks."""
    eq = np.isfinite(l) & (l == u)
    big = 1e20  # proxsuite's infinity
    n = H.shape[0]
    A = C[eq] if eq.any() else np.zeros((0, n))
    Ci = C[~eq] if (~eq).any() else np.zeros((0, n))
    res = proxsuite.proxqp.dense.solve(
        H, g, A, l[eq], Ci, np.maximum(l[~eq], -big), np.minimum(u[~eq], big),
        eps_abs=1e-12, eps_rel=0.0, max_iter=20_000, verbose=False)
    return res


def violation(C, l, u, x) -> float:
    """Max over rows of the bound violation, each relative to max(1, |bound|)."""
    if C.shape[0] == 0:
        return 0.0
    cx = C @ x
    with np.errstate(invalid="ignore"):
        over = np.where(np.isfinite(u), (cx - u) / np.maximum(1.0, np.abs(u)), 0.0)
        under = np.where(np.isfinite(l), (l - cx) / np.maximum(1.0, np.abs(l)), 0.0)
    return float(max(over.max(), under.max(), 0.0))


def kkt_residuals(H, g, C, l, u, x, y):
    """Our sign convention: Hx + g + C'y = 0, y_i > 0 only at the upper bound, < 0 at the lower.
    Returns (stationarity, primal, dual, complementarity), each scaled to be dimensionless."""
    scale = max(1.0, np.abs(g).max(), np.abs(H @ x).max())
    stationarity = np.abs(H @ x + g + C.T @ y).max() / scale
    primal = violation(C, l, u, x)
    y_up, y_lo = np.maximum(y, 0.0), np.maximum(-y, 0.0)
    dual = float(max(np.where(np.isfinite(u), 0.0, y_up).max(initial=0.0),
                     np.where(np.isfinite(l), 0.0, y_lo).max(initial=0.0))) / scale
    cx = C @ x
    gap_up = np.where(np.isfinite(u), np.abs(u - cx), 0.0)
    gap_lo = np.where(np.isfinite(l), np.abs(cx - l), 0.0)
    complementarity = float(max((y_up * gap_up).max(initial=0.0),
                                (y_lo * gap_lo).max(initial=0.0))) / scale
    return stationarity, primal, dual, complementarity


def rel_err(x, x_ref) -> float:
    return float(np.abs(x - x_ref).max() / max(1.0, np.abs(x_ref).max()))


def objective(H, g, x) -> float:
    return float(0.5 * x @ H @ x + g @ x)


def assert_kkt(H, g, C, l, u, res):
    stationarity, primal, dual, complementarity = kkt_residuals(H, g, C, l, u, res.x,
                                                                res.multipliers)
    assert stationarity <= KKT_TOL, f"stationarity {stationarity:.2e}"
    assert primal <= VIOLATION_TOL, f"constraint violation {primal:.2e}"
    assert dual <= KKT_TOL, f"multiplier on a missing bound {dual:.2e}"
    assert complementarity <= KKT_TOL, f"complementarity {complementarity:.2e}"
    assert res.objective == pytest.approx(objective(H, g, res.x), rel=1e-10, abs=1e-10)


def assert_matches_references(H, g, C, l, u, res):
    """x within X_RTOL of quadprog and of proxsuite (when proxsuite's own answer is accurate
    enough to judge by: its KKT residuals, computed here, below 1e-10), objectives agreeing."""
    x_qp = quadprog_reference(H, g, C, l, u)
    assert x_qp is not None, "quadprog says infeasible, we say solved"
    assert rel_err(res.x, x_qp) <= X_RTOL, f"vs quadprog: {rel_err(res.x, x_qp):.2e}"
    f_ref = objective(H, g, x_qp)
    assert abs(res.objective - f_ref) <= 1e-9 * max(1.0, abs(f_ref))

    px = proxsuite_reference(H, g, C, l, u)
    if px.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
        # proxsuite's infeasibility test (eps_primal_inf) misfires on a few MPC-shaped problems
        # that quadprog solves; quadprog and the KKT certificate above still judge those.
        return
    # proxsuite's multipliers in our convention: equality y first, then z, scattered back.
    eq = np.isfinite(l) & (l == u)
    y = np.zeros(C.shape[0])
    y[eq], y[~eq] = px.y, px.z
    px_stat, px_primal, _, _ = kkt_residuals(H, g, C, l, u, px.x, y)
    if max(px_stat, px_primal) <= 1e-10:
        assert rel_err(res.x, px.x) <= X_RTOL, f"vs proxsuite: {rel_err(res.x, px.x):.2e}"


# --- random problems: quadprog, proxsuite, KKT ----------------------------------------------------


@pytest.mark.parametrize("seed", range(140))
def test_random_qp_matches_references(seed):
    H, g, C, l, u = random_qp(seed)
    res = qp.solve(H, g, C, l, u)
    assert res.status == Status.solved, res.message
    assert_kkt(H, g, C, l, u, res)
    assert_matches_references(H, g, C, l, u, res)


@pytest.mark.parametrize("seed", range(50))
def test_known_optimum_degenerate(seed):
    H, g, C, l, u, x_star = known_optimum_qp(seed)
    res = qp.solve(H, g, C, l, u)
    assert res.status == Status.solved, res.message
    assert rel_err(res.x, x_star) <= X_RTOL, f"vs known optimum: {rel_err(res.x, x_star):.2e}"
    assert_kkt(H, g, C, l, u, res)
    px = proxsuite_reference(H, g, C, l, u)
    assert rel_err(px.x, x_star) <= 1e-6  # the construction, checked by a third party
    # Our answer also holds after a warm start from itself and from the unconstrained point.
    solver = qp.DenseQp(H.shape[0], C.shape[0])
    for _ in range(2):
        again = solver.solve(H, g, C, l, u)
        assert again.status == Status.solved
        assert rel_err(again.x, x_star) <= X_RTOL


@pytest.mark.parametrize("seed", range(40))
def test_infeasible_is_reported(seed):
    H, g, C, l, u = infeasible_qp(seed)
    assert quadprog_reference(H, g, C, l, u) is None  # the construction, checked by quadprog
    res = qp.solve(H, g, C, l, u)
    assert res.status == Status.infeasible, (res.status, res.message)
    # Warm: a solver that just solved a feasible problem must not carry that over.
    solver = qp.DenseQp(H.shape[0], C.shape[0])
    feasible_u = np.where(np.isfinite(u), np.inf, u)
    feasible_l = np.where(np.isfinite(l), -np.inf, l)
    assert solver.solve(H, g, C, feasible_l, feasible_u).status == Status.solved
    assert solver.solve(H, g, C, l, u).status == Status.infeasible
    assert solver.solve(H, g, C, feasible_l, feasible_u).status == Status.solved


def test_unconstrained_and_empty_rows():
    rng = np.random.default_rng(7)
    H = spd(rng, 12)
    g = rng.standard_normal(12)
    x = np.linalg.solve(H, -g)
    for res in (qp.solve(H, g), qp.solve(H, g, np.zeros((0, 12)), np.zeros(0), np.zeros(0))):
        assert res.status == Status.solved
        assert rel_err(res.x, x) <= 1e-12
        assert res.multipliers.shape == (0,)
    # Rows open on both sides and bounds beyond 1e20 impose nothing.
    C = rng.standard_normal((5, 12))
    res = qp.solve(H, g, C, np.full(5, -1e21), np.full(5, np.inf))
    assert res.status == Status.solved and rel_err(res.x, x) <= 1e-12
    assert np.all(res.multipliers == 0.0)


# --- warm starts along a sequence ---------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_warm_sequence_matches_cold_and_quadprog(seed):
    rng = np.random.default_rng(30_000 + seed)
    H, g, C, l, u = random_qp(seed + 500)
    n, m = H.shape[0], C.shape[0]
    warm = qp.DenseQp(n, m)
    drift_g = rng.standard_normal(n)
    drift_b = rng.standard_normal(m)
    warm_started = 0
    for k in range(25):
        t = 0.04 * k
        gk = g + t * drift_g
        lk, uk = l + 0.1 * t * drift_b, u + 0.1 * t * drift_b
        lk[l == u] = uk[l == u]  # equalities stay equalities
        res = warm.solve(H, gk, C, lk, uk)
        cold = qp.solve(H, gk, C, lk, uk)
        assert res.status == cold.status == Status.solved
        assert rel_err(res.x, cold.x) <= X_RTOL
        assert_kkt(H, gk, C, lk, uk, res)
        x_ref = quadprog_reference(H, gk, C, lk, uk)
        assert rel_err(res.x, x_ref) <= X_RTOL
        warm_started += res.warm_started
    assert warm_started >= 20  # the warm start was used, not silently dropped


def test_reset_warm_start_gives_cold_solve():
    H, g, C, l, u = random_qp(3)
    solver = qp.DenseQp(H.shape[0], C.shape[0])
    first = solver.solve(H, g, C, l, u)
    assert not first.warm_started
    second = solver.solve(H, g, C, l, u)
    solver.reset_warm_start()
    third = solver.solve(H, g, C, l, u)
    assert not third.warm_started
    assert third.iterations == first.iterations
    assert rel_err(second.x, first.x) <= X_RTOL and rel_err(third.x, first.x) <= X_RTOL


# --- pivot-MPC QPs ----------------------------------------------------------------------------


@pytest.mark.parametrize("horizon", [10, 20])
def test_mpc_shaped_sequence(horizon):
    """Stand-in MPC QPs (the friction-cone structure, sizes 6 n_p x 15 n_p), warm and cold."""
    rng = np.random.default_rng(horizon)
    warm = qp.DenseQp(6 * horizon, 15 * horizon)
    for _ in range(15):
        H, g, C, l, u = mpc_shaped_qp(rng, horizon)
        res = warm.solve(H, g, C, l, u)
        assert res.status == Status.solved, res.message
        assert_kkt(H, g, C, l, u, res)
        assert_matches_references(H, g, C, l, u, res)


def _record_closed_loop(horizon: int, ticks: int):
    record = getattr(pivotcpp.mpc, "record_closed_loop", None)
    if record is None:
        pytest.skip("pivotcpp.mpc.record_closed_loop is not bound yet")
    settings = pivotcpp.mpc.Settings()
    settings.horizon = horizon
    return record(settings, ticks)


def _instance(q):
    if isinstance(q, dict):  # record_closed_loop returns dicts of arrays H, g, C, l, u
        return tuple(np.asarray(q[k], dtype=float) for k in ("H", "g", "C", "l", "u"))
    return tuple(np.asarray(getattr(q, k), dtype=float) for k in ("H", "g", "C", "l", "u"))


@pytest.mark.parametrize("horizon", [10, 20])
def test_closed_loop_mpc_qps_match_references(horizon):
    qps = [_instance(q) for q in _record_closed_loop(horizon, ticks=150)]
    assert len(qps) == 150
    H0, _, C0, _, _ = qps[0]
    assert H0.shape == (6 * horizon, 6 * horizon) and C0.shape == (15 * horizon, 6 * horizon)
    warm = qp.DenseQp(6 * horizon, 15 * horizon)
    for k, (H, g, C, l, u) in enumerate(qps):
        res = warm.solve(H, g, C, l, u)
        assert res.status == Status.solved, (k, res.message)
        assert_kkt(H, g, C, l, u, res)
        if k % 5 == 0:  # the references are slow at n = 120; every fifth tick
            assert_matches_references(H, g, C, l, u, res)
        else:
            assert rel_err(res.x, quadprog_reference(H, g, C, l, u)) <= X_RTOL


# --- bad input ----------------------------------------------------------------------------------


def small_problem():
    rng = np.random.default_rng(1)
    H = spd(rng, 4, cond=10.0)
    return H, rng.standard_normal(4), rng.standard_normal((3, 4)), -np.ones(3), np.ones(3)


@pytest.mark.parametrize(
    "name, index, bad, expected, actual",
    [
        ("H", 0, np.eye(4)[:, :3], "(4, 4)", "(4, 3)"),
        ("g", 1, np.zeros(5), "(4,)", "(5,)"),
        ("C", 2, np.zeros((3, 5)), "(3, 4)", "(3, 5)"),
        ("C", 2, np.zeros((2, 4)), "(3, 4)", "(2, 4)"),
        ("l", 3, np.zeros(2), "(3,)", "(2,)"),
        ("u", 4, np.zeros(4), "(3,)", "(4,)"),
    ],
)
def test_wrong_shape_raises_value_error_naming_argument(name, index, bad, expected, actual):
    args = list(small_problem())
    args[index] = bad
    solver = qp.DenseQp(4, 3)
    with pytest.raises(ValueError) as info:
        solver.solve(*args)
    message = str(info.value)
    assert message.startswith(name + " "), message
    assert expected in message and actual in message, message


@pytest.mark.parametrize(
    "name, index, bad, fragment",
    [
        ("H", 0, np.eye(4)[:, :3], "(4, 3)"),
        ("g", 1, np.zeros(5), "(5,)"),
        ("C", 2, np.zeros((3, 5)), "(3, 5)"),
        ("l", 3, np.zeros(2), "(2,)"),
        ("u", 4, np.zeros(4), "(4,)"),
        ("H", 0, np.zeros(4), "(4,)"),
    ],
)
def test_wrong_shape_one_shot_solve(name, index, bad, fragment):
    args = list(small_problem())
    args[index] = bad
    with pytest.raises(ValueError) as info:
        qp.solve(*args)
    message = str(info.value)
    assert message.startswith(name + " ") and fragment in message, message


def test_wrong_shape_through_the_extension_directly():
    """The C++ check (DenseQp::check_shapes) names the argument too, for callers of _core."""
    H, g, C, l, u = small_problem()
    raw = pivotcpp._core.qp.DenseQp(4, 3)
    with pytest.raises(ValueError, match=r"C has shape \(3, 5\), expected \(3, 4\)"):
        raw.solve(H, g, np.zeros((3, 5)), l, u)


def _with(index, fn):
    args = [a.copy() for a in small_problem()]
    fn(args)
    return args


@pytest.mark.parametrize(
    "case, args, fragment",
    [
        ("NaN in H", _with(0, lambda a: a[0].__setitem__((1, 2), np.nan)), "NaN"),
        ("Inf in H", _with(0, lambda a: a[0].__setitem__((0, 0), np.inf)), "NaN or Inf"),
        ("NaN in g", _with(1, lambda a: a[1].__setitem__(0, np.nan)), "NaN"),
        ("Inf in g", _with(1, lambda a: a[1].__setitem__(0, -np.inf)), "NaN or Inf"),
        ("NaN in C", _with(2, lambda a: a[2].__setitem__((2, 1), np.nan)), "NaN"),
        ("NaN in l", _with(3, lambda a: a[3].__setitem__(1, np.nan)), "NaN"),
        ("NaN in u", _with(4, lambda a: a[4].__setitem__(2, np.nan)), "NaN"),
        ("l > u", _with(3, lambda a: a[3].__setitem__(0, 2.0)), "l > u"),
        ("l = +inf", _with(3, lambda a: (a[3].__setitem__(0, np.inf),
                                          a[4].__setitem__(0, np.inf))), "l > u"),
        ("u = -inf", _with(3, lambda a: (a[3].__setitem__(0, -np.inf),
                                          a[4].__setitem__(0, -np.inf))), "l > u"),
        ("indefinite H", _with(0, lambda a: a.__setitem__(0, np.diag([1.0, -1.0, 2.0, 3.0]))),
         "positive definite"),
        ("singular H", _with(0, lambda a: a.__setitem__(0, np.diag([1.0, 0.0, 2.0, 3.0]))),
         "positive definite"),
        ("zero H", _with(0, lambda a: a.__setitem__(0, np.zeros((4, 4)))), "positive definite"),
    ],
)
def test_bad_values_give_bad_input_status(case, args, fragment):
    for res in (qp.solve(*args), qp.DenseQp(4, 3).solve(*args)):
        assert res.status == Status.bad_input, case
        assert res.message.startswith("bad input") and fragment in res.message, res.message


def test_bad_input_then_good_input_recovers():
    H, g, C, l, u = small_problem()
    solver = qp.DenseQp(4, 3)
    good = solver.solve(H, g, C, l, u)
    assert solver.solve(H * np.nan, g, C, l, u).status == Status.bad_input
    again = solver.solve(H, g, C, l, u)
    assert again.status == Status.solved and rel_err(again.x, good.x) <= 1e-12


def test_accepts_any_layout_and_dtype():
    H, g, C, l, u = small_problem()
    ref = qp.solve(H, g, C, l, u)
    H_strided = np.zeros((8, 4))
    H_strided[::2] = H
    C_strided = np.zeros((3, 8))
    C_strided[:, ::2] = C
    variants = [
        (np.asfortranarray(H), g, np.asfortranarray(C), l, u),
        (H, g.reshape(-1, 1), C[:, ::1], l.tolist(), u.tolist()),
        (H_strided[::2], g, C_strided[:, ::2], l, u),  # strided views
    ]
    for args in variants:
        res = qp.solve(*args)
        assert res.status == Status.solved and rel_err(res.x, ref.x) <= 1e-12
    Hi = np.array([[2, 0], [0, 2]])  # integers
    res = qp.solve(Hi, [1, 1], [[1, 1]], [0], [0])
    assert res.status == Status.solved and np.allclose(res.x, [0.0, 0.0])


def test_constructor_rejects_bad_sizes():
    with pytest.raises(ValueError, match="n"):
        qp.DenseQp(0, 3)
    with pytest.raises(ValueError, match="m"):
        qp.DenseQp(3, -1)
