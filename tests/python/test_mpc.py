"""pivotcpp.mpc bindings: prediction against an independent numpy RK4, the QP, constraints,
hold-still statics, validation and shape errors, and the closed-loop recorder."""

import math

import numpy as np
import pytest

from pivotcpp import model, mpc

MASS = 1.4
SIZE = np.array([0.6, 0.4, 0.2])
PIVOT = np.array([-0.3, -0.2, -0.1])  # vertex 0
C1, N1 = np.array([0.2, 0.2, 0.0]), np.array([0.0, -1.0, 0.0])
C2, N2 = np.array([0.2, -0.2, 0.0]), np.array([0.0, 1.0, 0.0])
G = np.array([0.0, 0.0, -9.81])


# ---- independent physics in numpy ----------------------------------------------------------
def rot(e):
    cr, sr = math.cos(e[0]), math.sin(e[0])
    cp, sp = math.cos(e[1]), math.sin(e[1])
    cy, sy = math.cos(e[2]), math.sin(e[2])
    return (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
            @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))


def inertia_about(d):
    s2 = SIZE ** 2
    i_com = MASS / 12 * np.diag([s2[1] + s2[2], s2[0] + s2[2], s2[0] + s2[1]])
    return i_com + MASS * (d @ d * np.eye(3) - np.outer(d, d))


I_P = inertia_about(PIVOT)


def hat(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def rk4_rotation(R, w, f1, f2, duration, steps=40):
    """Rotation matrix + body omega, integrated with RK4 (R re-orthonormalised)."""
    def deriv(R, w):
        tau = (np.cross(C1 - PIVOT, R.T @ f1) + np.cross(C2 - PIVOT, R.T @ f2)
               + np.cross(-PIVOT, R.T @ (MASS * G)))
        return R @ hat(w), np.linalg.solve(I_P, tau - np.cross(w, I_P @ w))
    h = duration / steps
    for _ in range(steps):
        k1 = deriv(R, w)
        k2 = deriv(R + h / 2 * k1[0], w + h / 2 * k1[1])
        k3 = deriv(R + h / 2 * k2[0], w + h / 2 * k2[1])
        k4 = deriv(R + h * k3[0], w + h * k3[1])
        R = R + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        w = w + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    return R, w


def euler_of(R):
    return np.array([math.atan2(R[2, 1], R[2, 2]), -math.asin(R[2, 0]),
                     math.atan2(R[1, 0], R[0, 0])])


def angle_between(Ra, Rb):
    c = (np.trace(Ra.T @ Rb) - 1) / 2
    return math.acos(max(-1.0, min(1.0, c)))


def make(settings=None):
    body = model.RigidBody.make_solid_box(*SIZE, MASS)
    return mpc.PivotMpc(body, settings or mpc.Settings())


def update(m, x0, x_ref, pivot=0):
    return m.update(x0, x_ref, pivot, C1, N1, C2, N2, 0.03)


X0 = np.array([0.06, -0.12, 0.1, 0.0, 0.0, 0.0])
U_TEST = np.array([0.8, -12.0, 5.5, -0.3, 12.0, 3.0])


# ---- tests -------------------------------------------------------------------------------
def test_horizon_prediction_matches_numpy_rk4_to_first_order():
    errors = []
    for T, n in ((0.02, 10), (0.01, 20)):
        s = mpc.Settings()
        s.period_s, s.horizon = T, n
        m = make(s)
        x0 = X0.copy()
        x0[3:] = [0.4, -0.3, 0.8]
        R, w = rot(x0[:3]), x0[3:].copy()
        truth = np.zeros((6, n))
        for k in range(n):
            R, w = rk4_rotation(R, w, U_TEST[:3], U_TEST[3:], T)
            truth[:3, k], truth[3:, k] = euler_of(R), w
        assert update(m, x0, truth) == mpc.Status.ok
        X = m.predict(np.tile(U_TEST, n)).reshape(n, 6)
        errors.append(max(angle_between(rot(X[k, :3]), rot(truth[:3, k])) for k in range(n)))
    assert errors[0] < 2e-2
    assert errors[0] / errors[1] == pytest.approx(2.0, abs=0.5)


def test_qp_gradient_matches_finite_difference_of_predicted_cost():
    s = mpc.Settings()
    s.horizon, s.alpha, s.beta = 3, 2.0, 0.01
    m = make(s)
    ref = np.tile(X0[:, None], (1, 3)) + 0.01
    assert update(m, X0, ref) == mpc.Status.ok
    H, g = m.H, m.g
    w = np.tile(np.asarray(s.state_weights), 3)

    def cost(U):
        X = m.predict(U)
        return 0.5 * s.alpha * np.sum(w * (X - ref.T.ravel()) ** 2) + 0.5 * s.beta * U @ U

    U = np.tile(U_TEST, 3)
    h = 0.1
    fd = np.array([(cost(U + h * e) - cost(U - h * e)) / (2 * h) for e in np.eye(18)])
    np.testing.assert_allclose(fd, H @ U + g, rtol=1e-7, atol=1e-9 * np.abs(g).max())
    np.testing.assert_allclose(H, H.T)


def test_hold_still_balances_gravity_and_respects_cones():
    s = mpc.Settings()
    m = make(s)
    assert update(m, X0, np.tile(X0[:, None], (1, s.horizon))) == mpc.Status.ok
    assert m.solve() == _qp_solved()
    R = rot(X0[:3])
    f1, f2 = m.hand1_force, m.hand2_force
    grav = np.cross(R @ -PIVOT, MASS * G)
    moment = np.cross(R @ (C1 - PIVOT), f1) + np.cross(R @ (C2 - PIVOT), f2) + grav
    assert np.linalg.norm(moment) / np.linalg.norm(grav) < 0.02
    for f, n in ((f1, N1), (f2, N2)):
        fn = (R @ n) @ f
        ft = f - fn * (R @ n)
        assert 0 < fn <= s.f_max + 1e-9
        assert np.linalg.norm(ft) <= math.sqrt(2) * s.mu_hand * fn + 1e-9
    # floor reaction f0 = m a_com - f1 - f2 - m g (ω = 0: a_com = ω̇ × r_com), in the pyramid
    wdot = np.linalg.solve(I_P, R.T @ moment)
    f0 = MASS * np.cross(R @ wdot, R @ -PIVOT) - f1 - f2 - MASS * G
    assert f0[2] >= -1e-9
    assert abs(f0[0]) <= s.mu_table * f0[2] + 1e-9
    assert abs(f0[1]) <= s.mu_table * f0[2] + 1e-9
    # the QP's own rows hold
    U = m.forces
    assert np.all(m.C @ U >= m.l - 1e-8) and np.all(m.C @ U <= m.u + 1e-8)


def _qp_solved():
    import pivotcpp
    return pivotcpp._core.qp.Status.solved


def test_shapes_and_sizes():
    s = mpc.Settings()
    m = make(s)
    assert m.H.shape == (60, 60) and m.C.shape == (150, 60)
    s.no_slip = False
    assert make(s).C.shape == (100, 60)
    assert s.num_constraints == 100


def test_wrong_shapes_raise_value_error():
    m = make()
    ref = np.tile(X0[:, None], (1, 10))
    with pytest.raises(ValueError, match=r"x0: expected shape \(6,\), got \(5,\)"):
        update(m, X0[:5], ref)
    with pytest.raises(ValueError, match=r"x_ref: expected shape \(6, 10\), got \(10, 6\)"):
        update(m, X0, ref.T)
    with pytest.raises(ValueError, match="hand1_normal"):
        m.update(X0, ref, 0, C1, [0, 1], C2, N2, 0.03)
    with pytest.raises(ValueError, match="pivot"):
        update(m, X0, ref, pivot=[0.1, 0.2])
    with pytest.raises(ValueError, match="U: expected shape"):
        m.predict(np.zeros(7))
    s = mpc.Settings()
    with pytest.raises(ValueError, match="state_weights"):
        s.state_weights = np.ones(5)


def test_update_status_for_bad_values():
    m = make()
    ref = np.tile(X0[:, None], (1, 10))
    assert update(m, X0, ref, pivot=9) == mpc.Status.bad_input
    assert m.update(X0, ref, 0, C1, [0, 0, 0], C2, N2, 0.03) == mpc.Status.bad_input
    locked = X0.copy()
    locked[1] = math.pi / 2
    assert update(m, locked, ref) == mpc.Status.singular
    assert update(m, X0, ref, pivot=PIVOT) == mpc.Status.ok


@pytest.mark.parametrize("field,value", [
    ("horizon", 0), ("period_s", -1.0), ("alpha", 0.0), ("beta", -1.0), ("mu_hand", 0.0),
    ("mu_table", float("nan")), ("f_max", 0.0), ("max_qp_iterations", 0)])
def test_settings_validation(field, value):
    s = mpc.Settings()
    setattr(s, field, value)
    with pytest.raises(ValueError, match=field):
        s.validate()
    with pytest.raises(ValueError, match=field):
        make(s)


def test_record_closed_loop_returns_qps():
    s = mpc.Settings()
    qps = mpc.record_closed_loop(s, 8)
    assert len(qps) == 8
    for qp in qps:
        assert set(qp) == {"H", "g", "C", "l", "u"}
        assert qp["H"].shape == (60, 60) and qp["g"].shape == (60,)
        assert qp["C"].shape == (150, 60) and qp["l"].shape == qp["u"].shape == (150,)
    log = mpc.run_closed_loop(s, 160)
    assert log["states"].shape == (160, 6)
    assert all(st == _qp_solved() for st in log["statuses"])
    yaw = log["states"][:, 2]
    sc = mpc.ClosedLoopScenario()
    assert yaw.max() == pytest.approx(sc.yaw_amplitude_rad, abs=0.01)
    assert np.abs(log["states"][:, :3] - log["references"][:, :3]).max() < math.radians(0.5)
    with pytest.raises(ValueError, match="ticks"):
        mpc.record_closed_loop(s, 0)
