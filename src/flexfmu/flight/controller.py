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

from math import atan2, cos, pi, sin

from flexfmu.flight.params import ControllerParams

_TWO_PI = 2 * pi


def allocate(ref, state, p: ControllerParams = ControllerParams()):
    """Steps 1-5: the thrusts (f1, f2) [N] the rigid model allocates (before Eq. 3.26 and clipping).
    The parameters are read as one tuple (``ControllerParams._allocation``), the wrap of step 4
    inline: the same operations in the same order as written above."""
    xr, zr, vxr, vzr, axr, azr = ref
    x, z, phi, vx, vz, om = state
    m, g, kp, kd, kr, kw, J, L = p._allocation
    Fx = m * (axr + kp * (xr - x) + kd * (vxr - vx))
    Fz = m * (azr + kp * (zr - z) + kd * (vzr - vz) + g)
    phi_d = atan2(-Fx, Fz)
    T = -Fx * sin(phi) + Fz * cos(phi)
    tau = J * (kr * ((phi_d - phi + pi) % _TWO_PI - pi) - kw * om)      # kr wrap(phi_d - phi)
    return 0.5 * (T - tau / L), 0.5 * (T + tau / L)


def control(ref, state, p: ControllerParams = ControllerParams()):
    """One controller evaluation.

    ref = (x_ref, z_ref, vx_ref, vz_ref, ax_ref, az_ref),
    state = (x, z, phi, vx, vz, omega).
    Returns (u1, u2, f1_cmd, f2_cmd): rotor commands [rad2/s2] and the
    thrusts [N] they stand for (after clipping to [u_min, u_max]; a NaN passes, as through
    min(max(u, u_min), u_max)).
    """
    f1, f2 = allocate(ref, state, p)
    c_f, lo, hi = p._limits
    u1, u2 = f1 / c_f, f2 / c_f
    if u1 < lo:
        u1 = lo
    elif u1 > hi:
        u1 = hi
    if u2 < lo:
        u2 = lo
    elif u2 > hi:
        u2 = hi
    return u1, u2, u1 * c_f, u2 * c_f
