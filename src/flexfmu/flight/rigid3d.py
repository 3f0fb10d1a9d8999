"""Rigid 6-DOF multirotor with N rotors: the 3D form of thesis Eqs. 3.31-3.35.

    p'  = v
    m v' = R(q) F_B + F_ext - m g e_z            (world axes)
    q'  = q (x) (0, w) / 2                       (Hamilton, scalar first, body -> world)
    J w' = M_B + R(q)^T M_ext - w x J w          (body axes)

with the body wrench (F_B, M_B) = A f of :func:`flexfmu.flight.multirotor.allocation_matrix`
(thrust f_i along n_i at r_i and the drag reaction -s_i kappa f_i n_i). The thrusts are held
over a step (zero-order hold) and the state is advanced by RK4 substeps
(:func:`flexfmu.flight.integrate.rk4`); the quaternion is renormalised after every step.
The external force F_ext and moment M_ext are given in world axes.

Plain floats, not numpy: with the wrench formed once per step, a derivative evaluation is
a few dozen float operations, where numpy's per-call overhead on 3-vectors dominates
(``docs/multirotor-3d.md`` gives the measurement).

There are no hinges, so beta = gamma = 0; ``moment<i>`` / ``moment_lag<i>`` are the
bending moments the arm would carry at its hinge section (l_a before the hub), from
Newton-Euler on the part beyond it (motor mass m_a at the hub, isotropic inertia J_a, the
thrust and the drag torque on it), the 3D form of :func:`flexfmu.flight.rigid.arm_moments`:

    M_i = l_a e_r,i x (f_i n_i + m_a (g_B - a_i)) - J_a w' - s_i kappa f_i n_i
    moment_i = M_i . (e_r,i x z_B)     (flap: tip toward +z_B, the planar sign)
    moment_lag_i = M_i . z_B           (lead-lag: tip toward +e_t,i)

with a_i = a_B + w' x r_i + w x (w x r_i) the hub's acceleration and g_B = R^T (0, 0, -g).
"""
from __future__ import annotations

import math

import numpy as np

from flexfmu.errors import SimulationError
from flexfmu.flight import multirotor as mr
from flexfmu.flight.integrate import rk4

#: state layout
STATE = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz")


def output_names(n: int) -> tuple:
    """The airframe outputs of the 3D port contract, in order."""
    arms = []
    for i in range(1, n + 1):
        arms += [f"beta{i}", f"beta{i}_dot", f"moment{i}", f"gamma{i}", f"gamma{i}_dot",
                 f"moment_lag{i}"]
    return STATE + ("roll", "pitch", "yaw") + tuple(arms) + (
        "ax", "ay", "az", "wx_dot", "wy_dot", "wz_dot")


def _rot(qw, qx, qy, qz):
    return ((1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)),
            (2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)),
            (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)))


def rates(y, wrench, p: mr.MultirotorParams, ext=None):
    """State derivative (module docstring) for the body wrench ``wrench`` = (Fx, Fy, Fz, Mx,
    My, Mz) [N, N m] in body axes and ``ext`` = (fx, fy, fz, mx, my, mz) in world axes (None:
    none)."""
    _, _, _, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = y
    Fx, Fy, Fz, Mx, My, Mz = wrench
    R = _rot(qw, qx, qy, qz)
    m = p.m
    ax = (R[0][0] * Fx + R[0][1] * Fy + R[0][2] * Fz) / m
    ay = (R[1][0] * Fx + R[1][1] * Fy + R[1][2] * Fz) / m
    az = (R[2][0] * Fx + R[2][1] * Fy + R[2][2] * Fz) / m - p.g
    if ext is not None:
        ax += ext[0] / m
        ay += ext[1] / m
        az += ext[2] / m
        mx, my, mz = ext[3], ext[4], ext[5]
        Mx += R[0][0] * mx + R[1][0] * my + R[2][0] * mz
        My += R[0][1] * mx + R[1][1] * my + R[2][1] * mz
        Mz += R[0][2] * mx + R[1][2] * my + R[2][2] * mz
    Jx, Jy, Jz = p.Jxx, p.Jyy, p.Jzz
    return [vx, vy, vz, ax, ay, az,
            -0.5 * (qx * wx + qy * wy + qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy + qz * wx - qx * wz),
            0.5 * (qw * wz + qx * wy - qy * wx),
            (Mx - (Jz - Jy) * wy * wz) / Jx,
            (My - (Jx - Jz) * wz * wx) / Jy,
            (Mz - (Jy - Jx) * wx * wy) / Jz]


def arm_moments(R, a_world, w, w_dot, f, p: mr.MultirotorParams):
    """(flap, lead-lag) bending moments [N m] at each arm's hinge section (module docstring),
    arrays of length N, from the attitude matrix R, the body centre's acceleration
    ``a_world`` (world axes, the kinematic one: -g e_z in free fall), angular velocity and acceleration (body) and the thrusts f."""
    R = np.asarray(R)
    f = np.asarray(f, dtype=float)
    w, w_dot = np.asarray(w, dtype=float), np.asarray(w_dot, dtype=float)
    r, n, s = mr.rotor_positions(p), mr.rotor_axes(p), mr.spins(p)
    er = mr.radial_units(p)
    a_B = R.T @ np.asarray(a_world, dtype=float)
    g_B = R.T @ np.array([0.0, 0.0, -p.g])
    a_i = a_B + np.cross(w_dot, r) + np.cross(w, np.cross(w, r))
    load = f[:, None] * n + p.m_a * (g_B - a_i)
    M = (np.cross(p.l_a * er, load) - p.J_a * w_dot
         - (s * p.kappa * f)[:, None] * n)
    flap_axis = np.cross(er, [0.0, 0.0, 1.0])
    return np.einsum("ij,ij->i", M, flap_axis), M[:, 2]


class RigidMultirotor:
    """The rigid N-rotor airframe: ``state`` (13 floats, :data:`STATE`), :meth:`step`
    with the thrusts held, :meth:`outputs` the port contract's values."""

    substeps: int = 1

    def __init__(self, p: mr.MultirotorParams = mr.FIBERTHEX, position=(0.0, 0.0, 1.0),
                 q=(1.0, 0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)):
        self.p = p
        q = np.asarray(q, dtype=float)
        nq = float(np.linalg.norm(q))
        if not (math.isfinite(nq) and nq > 0):
            raise SimulationError(f"initial attitude quaternion {tuple(q)} is not a rotation")
        self.state = [float(v) for v in (*position, *velocity, *(q / nq), *omega)]
        self._A = mr.allocation_matrix(p)
        self._At = [tuple(float(v) for v in col) for col in self._A.T]
        # per arm, plain floats: hub r, axis n, radial e_r, flap axis e_r x z_B, spin
        self._arms = [tuple(map(float, (*r, *n, *e, *np.cross(e, (0.0, 0.0, 1.0)), s)))
                      for r, n, e, s in zip(mr.rotor_positions(p), mr.rotor_axes(p),
                                            mr.radial_units(p), mr.spins(p))]
        #: external force and moment (world axes) [N, N m], held over a step
        self.ext = (0.0,) * 6

    def ext_or_none(self):
        return None if not any(self.ext) else self.ext

    def wrench(self, f) -> list:
        """Body force and moment about the centre of mass (body axes) of the thrusts f."""
        w = [0.0] * 6
        for col, fi in zip(self._At, f):
            for k in range(6):
                w[k] += col[k] * fi
        return w

    def _arm_moments(self, q, a_world, w, w_dot, f):
        """:func:`arm_moments` in plain floats with the geometry precomputed."""
        p = self.p
        R = _rot(*q)
        gx, gy, gz = (-p.g * R[2][k] for k in range(3))
        aB = [R[0][k] * a_world[0] + R[1][k] * a_world[1] + R[2][k] * a_world[2] for k in range(3)]
        wx, wy, wz = w
        dx, dy, dz = w_dot
        flap, lag = [], []
        for (rx, ry, rz, nx, ny, nz, ex, ey, ez, hx, hy, hz, s), fi in zip(self._arms, f):
            # hub acceleration a_B + w' x r + w x (w x r)
            cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
            ax = aB[0] + dy * rz - dz * ry + wy * cz - wz * cy
            ay = aB[1] + dz * rx - dx * rz + wz * cx - wx * cz
            az = aB[2] + dx * ry - dy * rx + wx * cy - wy * cx
            lx = fi * nx + p.m_a * (gx - ax)
            ly = fi * ny + p.m_a * (gy - ay)
            lz = fi * nz + p.m_a * (gz - az)
            k = s * p.kappa * fi
            Mx = p.l_a * (ey * lz - ez * ly) - p.J_a * dx - k * nx
            My = p.l_a * (ez * lx - ex * lz) - p.J_a * dy - k * ny
            Mz = p.l_a * (ex * ly - ey * lx) - p.J_a * dz - k * nz
            flap.append(Mx * hx + My * hy + Mz * hz)
            lag.append(Mz)
        return flap, lag

    def derivatives(self, y, f):
        return rates(y, self.wrench(f), self.p, self.ext_or_none())

    def step(self, f, h: float, t: float = float("nan")) -> None:
        """Advance the state by h [s] with the thrusts f [N] held."""
        f = [float(v) for v in f]
        if len(f) != self.p.n or not all(math.isfinite(v) for v in f):
            raise SimulationError(f"thrust input {f} at t={t:g} s: need {self.p.n} finite values")
        wr, ext, p = self.wrench(f), self.ext_or_none(), self.p
        y = rk4(lambda s: rates(s, wr, p, ext), self.state, h, self.substeps)
        if not all(math.isfinite(v) for v in y):
            raise SimulationError(f"airframe state diverged (non-finite) during the step from "
                                  f"t={t:g} s")
        nq = math.sqrt(y[6] ** 2 + y[7] ** 2 + y[8] ** 2 + y[9] ** 2)
        y[6:10] = [v / nq for v in y[6:10]]
        self.state = y

    def outputs(self, f=None) -> dict:
        p = self.p
        f = [0.0] * p.n if f is None else [float(v) for v in f]
        y = self.state
        d = rates(y, self.wrench(f), p, self.ext_or_none())
        out = dict(zip(STATE, y))
        q = y[6:10]
        out["roll"], out["pitch"], out["yaw"] = mr.quat_to_euler(q)
        flap, lag = self._arm_moments(q, d[3:6], y[10:13], d[10:13], f)
        for i in range(p.n):
            k = i + 1
            out[f"beta{k}"] = out[f"beta{k}_dot"] = 0.0
            out[f"gamma{k}"] = out[f"gamma{k}_dot"] = 0.0
            out[f"moment{k}"] = flap[i]
            out[f"moment_lag{k}"] = lag[i]
        out["ax"], out["ay"], out["az"] = d[3], d[4], d[5]
        out["wx_dot"], out["wy_dot"], out["wz_dot"] = d[10], d[11], d[12]
        return out

    def simulate(self, t, f):
        """Run on a time grid with piecewise-constant thrusts f (len(t) x N); returns a dict of
        output arrays sampled at the grid points."""
        t = np.asarray(t, dtype=float)
        f = np.asarray(f, dtype=float)
        names = output_names(self.p.n)
        rec = {k: np.empty(len(t)) for k in names}
        for i in range(len(t)):
            out = self.outputs(f[i])
            for k in names:
                rec[k][i] = out[k]
            if i + 1 < len(t):
                self.step(f[i], t[i + 1] - t[i], t[i])
        return rec
