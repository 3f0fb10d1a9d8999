"""Geometry, allocation and rotations of flexfmu.flight.multirotor, checked against
hand-written vectors (the conventions of docs/multirotor-3d.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.flight import multirotor as mr


def test_fiberthex_sources():
    p = mr.FIBERTHEX
    assert p.n == 6 and p.m == 2.5
    # span with 13 inch propellers: 2 L + D = 1.12 m (thesis 1.3, 5.4)
    assert 2 * p.L + 13 * 0.0254 == pytest.approx(1.12)
    assert p.m_body == pytest.approx(2.5 - 6 * 0.13)
    assert math.degrees(p.alpha) == pytest.approx(20.0)


def test_hexarotor_axes_by_hand():
    p = mr.fiberthex(alpha=math.radians(30))
    n = mr.rotor_axes(p)
    # arm 1 on +x: e_t = +y, tilt +30 deg about +x turns z toward -y
    np.testing.assert_allclose(n[0], [0, -0.5, math.sqrt(3) / 2], atol=1e-15)
    # arm 2 at 60 deg, tilt -30 deg: z toward +e_t = (-sin60, cos60, 0)
    et = np.array([-math.sin(math.pi / 3), math.cos(math.pi / 3), 0])
    np.testing.assert_allclose(n[1], 0.5 * et + [0, 0, math.sqrt(3) / 2], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_array_equal(mr.spins(p), [1, -1, 1, -1, 1, -1])


def test_quadrotor_in_x_allocation_by_hand():
    p = mr.quadrotor_x(kappa=0.01)
    A = mr.allocation_matrix(p)
    a = p.L / math.sqrt(2)
    # rotor 1 at (a, a) spinning CCW: roll moment +a, pitch -a, yaw -kappa
    np.testing.assert_allclose(A[:, 0], [0, 0, 1, a, -a, -0.01], atol=1e-15)
    np.testing.assert_allclose(A[:, 1], [0, 0, 1, a, a, 0.01], atol=1e-15)
    np.testing.assert_allclose(A[:, 2], [0, 0, 1, -a, a, -0.01], atol=1e-15)
    np.testing.assert_allclose(A[:, 3], [0, 0, 1, -a, -a, 0.01], atol=1e-15)
    assert np.linalg.matrix_rank(A) == 4


def test_tilted_hexarotor_is_fully_actuated_and_hovers_evenly():
    p = mr.FIBERTHEX
    A = mr.allocation_matrix(p)
    assert np.linalg.matrix_rank(A) == 6
    f = mr.hover_thrusts(p)
    np.testing.assert_allclose(f, p.m * p.g / (6 * math.cos(p.alpha)), rtol=1e-12)
    np.testing.assert_allclose(A @ f, [0, 0, p.m * p.g, 0, 0, 0], atol=1e-12)
    # untilted: only 4 independent directions (no lateral force)
    assert np.linalg.matrix_rank(mr.allocation_matrix(p.with_(alpha=0.0))) == 4


def test_lumped_inertia_by_hand():
    p = mr.FIBERTHEX
    mb, r, h = p.m_body, mr.R_BODY, mr.H_BODY
    jzz = mb * r**2 / 2 + 6 * (p.m_a * p.L**2 + p.J_a)
    jxx = mb * (3 * r**2 + h**2) / 12 + 3 * p.m_a * p.L**2 + 6 * p.J_a
    assert p.Jzz == pytest.approx(jzz) and p.Jxx == pytest.approx(jxx) and p.Jyy == pytest.approx(jxx)


def test_rotations_round_trip_and_convention():
    q = mr.euler_to_quat(0.1, -0.2, 0.3)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(mr.quat_to_euler(q), (0.1, -0.2, 0.3), atol=1e-14)
    R = mr.quat_to_rot(q)
    np.testing.assert_allclose(mr.rot_to_quat(R), q, atol=1e-14)
    cz, sz, cy, sy, cx, sx = (math.cos(0.3), math.sin(0.3), math.cos(-0.2), math.sin(-0.2),
                              math.cos(0.1), math.sin(0.1))
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-14)
    # a pure positive roll lifts body +y toward world +z (body -> world)
    Rr = mr.quat_to_rot(mr.euler_to_quat(0.5, 0, 0))
    assert (Rr @ [0, 1, 0])[2] == pytest.approx(math.sin(0.5))
    assert mr.rotation_angle(np.eye(3), Rr) == pytest.approx(0.5)
    for big in (np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])):
        np.testing.assert_allclose(mr.quat_to_rot(mr.rot_to_quat(big)), big, atol=1e-14)


def test_bad_parameters_are_named():
    with pytest.raises(FlexError, match="n = 1"):
        mr.MultirotorParams(n=1)
    with pytest.raises(FlexError, match="kappa"):
        mr.fiberthex(kappa=-1.0)
    with pytest.raises(FlexError, match="f_max"):
        mr.fiberthex(f_min=5.0, f_max=4.0)
