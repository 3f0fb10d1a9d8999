"""Planar geometric controller (thesis 3.5.1) that knows only the rigid model.

The thesis restricts a full-pose geometric controller to the xz plane with a
zero-radius cylinder of lateral forces: the body can only push along its own
z axis, so a horizontal force needs a tilt. What is left is PD control on
position and attitude:

1. desired force  F = m (a_ref + kp (p_ref - p) + kd (v_ref - v) + g e_z)
2. the thrust axis of Eq. 3.33 is b_z = R(phi) e_z = (-sin phi, cos phi), so
   the desired attitude is phi_d = atan2(-F_x, F_z)
3. collective thrust T = F . b_z (projection on the current thrust axis)
4. attitude: tau = J (kr wrap(phi_d - phi) - kw omega)
5. allocation with the arms at -L (rotor 1, left) and +L (rotor 2, right):
   T = f1 + f2, tau = L (f2 - f1) (Eq. 3.35)
6. rotor commands u_i = f_i / c_f = |w_i| w_i (Eq. 3.26), clipped to
   [u_min, u_max].

At zero error and zero reference acceleration this gives the hover command
f1 = f2 = m g / 2.
"""
from __future__ import annotations

import math

from flexfmu.flight.params import ControllerParams


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def allocate(ref, state, p: ControllerParams = ControllerParams()):
    """Steps 1-5: the thrusts (f1, f2) [N] the rigid model allocates (before Eq. 3.26 and clipping)."""
    xr, zr, vxr, vzr, axr, azr = ref
    x, z, phi, vx, vz, om = state
    k = p.gains
    Fx = p.m * (axr + k.kp * (xr - x) + k.kd * (vxr - vx))
    Fz = p.m * (azr + k.kp * (zr - z) + k.kd * (vzr - vz) + p.g)
    phi_d = math.atan2(-Fx, Fz)
    T = -Fx * math.sin(phi) + Fz * math.cos(phi)
    tau = p.J * (k.kr * _wrap(phi_d - phi) - k.kw * om)
    return 0.5 * (T - tau / p.L), 0.5 * (T + tau / p.L)


def control(ref, state, p: ControllerParams = ControllerParams()):
    """One controller evaluation.

    ref = (x_ref, z_ref, vx_ref, vz_ref, ax_ref, az_ref),
    state = (x, z, phi, vx, vz, omega).
    Returns (u1, u2, f1_cmd, f2_cmd): rotor commands [rad2/s2] and the
    thrusts [N] they stand for (after clipping).
    """
    f1, f2 = allocate(ref, state, p)
    u1 = min(max(f1 / p.c_f, p.u_min), p.u_max)
    u2 = min(max(f2 / p.c_f, p.u_min), p.u_max)
    return u1, u2, u1 * p.c_f, u2 * p.c_f
