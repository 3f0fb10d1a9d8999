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

from flexfmu.flight.airframe import Airframe
from flexfmu.flight.params import RigidParams


class RigidAirframe(Airframe):
    def __init__(self, p: RigidParams = RigidParams(), x0=1.0, z0=1.0, phi0=0.0,
                 vx0=0.0, vz0=0.0, omega0=0.0, m_a=0.13, J_a=0.00026, l_a=0.1542):
        self.p = p
        self.m_a, self.J_a, self.l_a = m_a, J_a, l_a
        self.state = [x0, z0, phi0, vx0, vz0, omega0]

    def derivatives(self, y, f1, f2):
        """Eq. 3.36 as a first-order system (x, z, phi, vx, vz, omega)."""
        p = self.p
        _, _, phi, vx, vz, om = y
        T = f1 + f2
        return [vx, vz, om, -math.sin(phi) * T / p.m, math.cos(phi) * T / p.m - p.g,
                p.L * (f2 - f1) / p.J]

    def outputs(self, f1: float = 0.0, f2: float = 0.0) -> dict:
        x, z, phi, vx, vz, om = self.state
        d = self.derivatives(self.state, f1, f2)
        ax, az, alpha = d[3], d[4], d[5]
        # specific force along the thrust axis b_z = (-sin phi, cos phi)
        a_n = -ax * math.sin(phi) + (az + self.p.g) * math.cos(phi)
        L, la = self.p.L, self.l_a
        m1 = la * (f1 - self.m_a * (a_n - alpha * L)) + self.J_a * alpha
        m2 = la * (f2 - self.m_a * (a_n + alpha * L)) - self.J_a * alpha
        return dict(x=x, z=z, phi=phi, vx=vx, vz=vz, omega=om, beta1=0.0, beta2=0.0,
                    beta1_dot=0.0, beta2_dot=0.0, moment1=m1, moment2=m2,
                    ax=ax, az=az, omega_dot=alpha)
