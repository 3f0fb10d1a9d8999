"""Rigid 2D multirotor, thesis Eq. 3.36.

    m x''   = -sin(phi) (f1 + f2)
    m z''   =  cos(phi) (f1 + f2) - m g
    J phi'' =  L (f2 - f1)              (omega x J omega = 0 in the plane)

with rotor 1 at -L (left) and rotor 2 at +L (right) on the body x axis and
the rotation of Eq. 3.33. There is no hinge, so beta = 0; ``moment1/2`` is
the bending moment the arm would carry at the hinge section, from
Newton-Euler on the part of the arm beyond it (motor mass ``m_a`` and
inertia ``J_a`` at ``l_a`` beyond the section), so the output means the
same as the flexible airframe's K beta + c beta'.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexfmu import _checks
from flexfmu.flight.airframe import Airframe
from flexfmu.flight.params import FlexibleParams, RigidParams

_ARM = FlexibleParams()     # the arm of the flexible model (Table 6.1)


@dataclass(frozen=True)
class RigidExtras:
    """The rigid airframe's parameters beyond Eq. 3.36: the arm beyond the hinge section that
    the hinge-moment output needs (:func:`arm_moments`, defaults the flexible model's arm), a
    linear drag and the centre-of-mass offset (:func:`rates`; 0: Eq. 3.36)."""

    m_a: float = _checks.param(_ARM.m_a, "kg", "arm mass at the motor (for the hinge moment output)", nonneg=True)
    J_a: float = _checks.param(_ARM.J_a, "kg.m2", "arm inertia about the motor (hinge moment)", nonneg=True)
    l_a: float = _checks.param(_ARM.l_a, "m", "hinge section to motor (hinge moment)", nonneg=True)
    drag: float = _checks.param(0.0, "N.s/m", "linear drag on the body velocity (0: Eq. 3.36)")
    cog: float = _checks.param(0.0, "m", "centre of mass along body x toward rotor 2 (0: Eq. 3.36)")

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field


_EXTRAS = RigidExtras()


def rates(phi, vx, vz, omega, f1, f2, p: RigidParams, drag: float = 0.0, cog: float = 0.0,
          sin=np.sin, cos=np.cos, ext=None):
    """(vx', vz', omega') of Eq. 3.36, optionally with a linear drag ``drag`` [N s/m] on the
    body velocity and the centre of mass ``cog`` [m] along body x from the geometric centre
    (toward rotor 2): rotor 1 then acts at -(L + cog), rotor 2 at L - cog. ``ext`` = (fx, fz,
    m) [N, N, N m] is an external disturbance (a gust): a force in world axes at the centre of
    mass and a pitching moment (None: none). Works on floats (``sin=math.sin``, the FMU's
    per-step path) and on arrays (many windows at once, the flight diagnosis); with drag = cog
    = 0 and no ``ext`` it is Eq. 3.36 to the last bit."""
    T = f1 + f2
    ax = -sin(phi) * T / p.m - drag * vx / p.m
    az = cos(phi) * T / p.m - p.g - drag * vz / p.m
    alpha = (p.L * (f2 - f1) - cog * T) / p.J
    if ext is not None:
        ax = ax + ext[0] / p.m
        az = az + ext[1] / p.m
        alpha = alpha + ext[2] / p.J
    return ax, az, alpha


def arm_moments(phi, ax, az, alpha, f1, f2, L: float, g: float, m_a: float, J_a: float, l_a: float,
                sin=np.sin, cos=np.cos):
    """Bending moments [N m] at the two hinge sections: Newton-Euler on the part of each arm
    beyond the section (motor mass ``m_a`` and inertia ``J_a`` at ``l_a``), with the body's
    acceleration (ax, az), angular acceleration alpha and the thrusts (module docstring)."""
    a_n = -ax * sin(phi) + (az + g) * cos(phi)      # specific force along the thrust axis
    m1 = l_a * (f1 - m_a * (a_n - alpha * L)) + J_a * alpha
    m2 = l_a * (f2 - m_a * (a_n + alpha * L)) - J_a * alpha
    return m1, m2


class RigidAirframe(Airframe):
    def __init__(self, p: RigidParams = RigidParams(), x0=1.0, z0=1.0, phi0=0.0,
                 vx0=0.0, vz0=0.0, omega0=0.0, m_a=_EXTRAS.m_a, J_a=_EXTRAS.J_a, l_a=_EXTRAS.l_a,
                 drag: float = _EXTRAS.drag, cog: float = _EXTRAS.cog):
        """``drag`` [N s/m] and ``cog`` [m] as in :func:`rates` (0: Eq. 3.36); ``m_a``, ``J_a``,
        ``l_a`` as in :func:`arm_moments` (:class:`RigidExtras` holds the defaults)."""
        self.p = p
        self.drag, self.cog = drag, cog
        self.m_a, self.J_a, self.l_a = m_a, J_a, l_a
        self.state = [x0, z0, phi0, vx0, vz0, omega0]

    def derivatives(self, y, f1, f2):
        """Eq. 3.36 as a first-order system (x, z, phi, vx, vz, omega)."""
        _, _, phi, vx, vz, om = y
        ax, az, alpha = rates(phi, vx, vz, om, f1, f2, self.p, self.drag, self.cog,
                              sin=math.sin, cos=math.cos, ext=self.ext_or_none())
        return [vx, vz, om, ax, az, alpha]

    def outputs(self, f1: float = 0.0, f2: float = 0.0) -> dict:
        x, z, phi, vx, vz, om = self.state
        ax, az, alpha = rates(phi, vx, vz, om, f1, f2, self.p, self.drag, self.cog,
                              sin=math.sin, cos=math.cos, ext=self.ext_or_none())
        m1, m2 = arm_moments(phi, ax, az, alpha, f1, f2, self.p.L, self.p.g, self.m_a, self.J_a,
                             self.l_a, sin=math.sin, cos=math.cos)
        return dict(x=x, z=z, phi=phi, vx=vx, vz=vz, omega=om, beta1=0.0, beta2=0.0,
                    beta1_dot=0.0, beta2_dot=0.0, moment1=m1, moment2=m2,
                    ax=ax, az=az, omega_dot=alpha)
