"""The rigid airframe's hinge moments (flexfmu.flight.rigid3d) against Newton-Euler written
another way: in world axes, about the hub instead of the hinge, with the hub's acceleration
and the angular acceleration taken by finite differences of the simulated motion."""
from __future__ import annotations

import numpy as np

from flexfmu.flight import multirotor as mr
from flexfmu.flight.rigid3d import RigidMultirotor


def test_hinge_moments_by_finite_differences_in_world_axes():
    p = mr.FIBERTHEX
    a = RigidMultirotor(p, q=mr.euler_to_quat(0.4, -0.3, 1.2), omega=(1.5, -2.0, 2.5),
                        velocity=(0.3, -0.1, 0.2))
    f = mr.hover_thrusts(p) * np.array([0.6, 1.4, 0.9, 1.2, 0.7, 1.3])
    h = 1e-4
    states = []
    for _ in range(3):
        states.append(np.array(a.state))
        a.substeps = 4
        a.step(f, h)
    mid = RigidMultirotor(p, position=states[1][0:3], q=states[1][6:10], velocity=states[1][3:6],
                          omega=states[1][10:13])
    out = mid.outputs(f)
    r, n, s = mr.rotor_positions(p), mr.rotor_axes(p), mr.spins(p)
    er = mr.radial_units(p)
    R = [mr.quat_to_rot(x[6:10]) for x in states]
    Rm = R[1]
    w_world = [Ri @ x[10:13] for Ri, x in zip(R, states)]
    w_dot_world = (w_world[2] - w_world[0]) / (2 * h)
    grav = np.array([0.0, 0.0, -p.g])
    # seen: within 9e-9 N m; the arm inertia's own term J_a |w'| is 3.8e-3 N m here
    for i in range(p.n):
        hub = [x[0:3] + Ri @ r[i] for Ri, x in zip(R, states)]
        acc = (hub[2] - 2 * hub[1] + hub[0]) / h**2
        thrust = f[i] * (Rm @ n[i])
        F_h = p.m_a * acc - thrust - p.m_a * grav              # force of the body on the arm
        drag = -s[i] * p.kappa * f[i] * (Rm @ n[i])
        hinge_minus_hub = -p.l_a * (Rm @ er[i])
        M_h = p.J_a * w_dot_world - np.cross(hinge_minus_hub, F_h) - drag   # Euler about the hub
        load = -M_h                                           # what the section carries
        flap = load @ (Rm @ np.cross(er[i], [0.0, 0.0, 1.0]))
        lag = load @ (Rm @ [0.0, 0.0, 1.0])
        assert abs(flap - out[f"moment{i + 1}"]) < 1e-7, (i, flap, out[f"moment{i + 1}"])
        assert abs(lag - out[f"moment_lag{i + 1}"]) < 1e-7, (i, lag, out[f"moment_lag{i + 1}"])
    # the moments move with the motion: not the hover values
    assert np.ptp([out[f"moment{i}"] for i in range(1, 7)]) > 0.1
