"""pivotcpp.model bindings: rotations against scipy-free closed forms, box, inertia, support."""

import math

import numpy as np
import pytest

from pivotcpp import model


def rot_zyx(roll, pitch, yaw):
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def test_rotation_matches_zyx_product_and_round_trips():
    rng = np.random.default_rng(1)
    for _ in range(50):
        e = np.array([rng.uniform(-3, 3), rng.uniform(-1.4, 1.4), rng.uniform(-3, 3)])
        R = model.rotation_from_euler(e)
        np.testing.assert_allclose(R, rot_zyx(*e), atol=1e-12)
        np.testing.assert_allclose(model.euler_from_rotation(R), e, atol=1e-10)
        q = model.quaternion_from_euler(e)
        np.testing.assert_allclose(model.euler_from_quaternion(q), e, atol=1e-10)
        np.testing.assert_allclose(model.rotation_from_quaternion(q), R, atol=1e-12)
        q2 = model.quaternion_from_rotation(R)
        assert abs(abs(np.dot(q, q2)) - 1.0) < 1e-12


def test_pybullet_quaternion_known_answer():
    # pybullet.getQuaternionFromEuler([0.1, 0.2, 0.3])
    q = model.quaternion_from_euler([0.1, 0.2, 0.3])
    np.testing.assert_allclose(
        q, [0.034270798550482096, 0.10602051106179562, 0.14357217502739192, 0.9833474432563558],
        atol=1e-12)


def test_skew_and_euler_rate_matrix():
    v, a = np.array([0.3, -1.2, 2.5]), np.array([-0.7, 0.4, 1.1])
    np.testing.assert_allclose(model.skew(v) @ a, np.cross(v, a), atol=1e-15)
    e = np.array([0.3, -0.4, 1.0])
    W = model.euler_rate_matrix(e)
    np.testing.assert_allclose(W @ model.euler_rate_matrix_inverse(e), np.eye(3), atol=1e-12)
    # W omega_body equals the finite difference of Euler angles under body rotation.
    omega, dt = np.array([0.7, -1.3, 0.4]), 1e-6
    R = model.rotation_from_euler(e)
    th = np.linalg.norm(omega) * dt
    k = model.skew(omega / np.linalg.norm(omega))
    step = np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * k @ k
    rate = (model.euler_from_rotation(R @ step) - model.euler_from_rotation(R @ step.T)) / (2 * dt)
    np.testing.assert_allclose(rate, W @ omega, rtol=1e-6, atol=1e-8)


def test_wrong_shapes_raise_value_error_naming_argument():
    with pytest.raises(ValueError, match=r"euler: expected shape \(3,\), got \(4,\)"):
        model.rotation_from_euler([1, 2, 3, 4])
    with pytest.raises(ValueError, match=r"R: expected shape \(3, 3\), got \(2, 3\)"):
        model.euler_from_rotation(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="quaternion"):
        model.euler_from_quaternion([0, 0, 1])
    with pytest.raises(ValueError, match=r"vertices: expected shape \(N, 3\)"):
        model.ConvexPolyhedron(np.zeros((4, 2)), [])


def test_box_and_inertia():
    box = model.ConvexPolyhedron.make_box(0.6, 0.4, 0.2)
    assert box.vertices.shape == (8, 3)
    assert len(box.faces) == 6 and len(box.edges) == 12
    body = model.RigidBody.make_solid_box(0.6, 0.4, 0.2, 1.4)
    m = 1.4
    np.testing.assert_allclose(
        np.diag(body.inertia_com_body),
        [m / 12 * (0.16 + 0.04), m / 12 * (0.36 + 0.04), m / 12 * (0.36 + 0.16)], rtol=1e-14)
    corner = body.shape.vertices[0]
    Ip = body.inertia_about(corner)
    assert Ip[0, 0] == pytest.approx(m * (0.16 + 0.04) / 3)
    assert Ip[0, 1] == pytest.approx(-m * 0.6 * 0.4 / 4)


def test_invalid_values_raise_value_error():
    with pytest.raises(ValueError, match="size_y"):
        model.ConvexPolyhedron.make_box(1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="mass_kg"):
        model.RigidBody.make_solid_box(1.0, 1.0, 1.0, -1.0)


def test_find_support_states():
    box = model.ConvexPolyhedron.make_box(0.6, 0.4, 0.2)
    s = model.find_support(box, np.eye(3))
    assert s.state == model.SupportState.QS
    s = model.find_support(box, model.rotation_from_euler([0, -0.1, 0]))
    assert s.state == model.SupportState.DS
    e = box.edges[s.edge]
    assert (e.a, e.b) == (0, 2)
    s = model.find_support(box, model.rotation_from_euler([0.06, -0.12, 0.3]))
    assert s.state == model.SupportState.SS and s.vertex == 0
