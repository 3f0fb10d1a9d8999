"""RigidAirframe FMU: the rigid 2D multirotor of thesis Eq. 3.36 (flexfmu.flight.rigid)."""
from flexfmu.fmu.flight import AirframeSlave
from flexfmu.flight.params import EQUIVALENT_RIGID, RigidParams
from flexfmu.flight.rigid import RigidAirframe as Model


class RigidAirframe(AirframeSlave):
    description = ("Rigid planar multirotor, thesis Eq. 3.36. Default inertia: the flexible model's "
                   "mass distribution (0.02678 kg m2); Table 6.1 prints 0.0146")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = EQUIVALENT_RIGID
        self.port("m", "parameter", "kg", "total mass", d.m)
        self.port("J", "parameter", "kg.m2", "inertia about the centre of mass", d.J)
        self.port("L", "parameter", "m", "centre-to-motor distance", d.L)
        self.port("g", "parameter", "m/s2", "gravitational acceleration", d.g)
        self.port("m_a", "parameter", "kg", "arm mass at the motor (for the hinge moment output)", 0.13)
        self.port("J_a", "parameter", "kg.m2", "arm inertia about the motor (hinge moment)", 0.00026)
        self.port("l_a", "parameter", "m", "hinge section to motor (hinge moment)", 0.1542)
        self.port("drag", "parameter", "N.s/m", "linear drag on the body velocity (0: Eq. 3.36)", 0.0)
        self.port("cog", "parameter", "m", "centre of mass along body x toward rotor 2 (0: Eq. 3.36)", 0.0)
        self.airframe_ports()

    def make_model(self):
        return Model(RigidParams(m=self.m, J=self.J, L=self.L, g=self.g), x0=self.x0, z0=self.z0,
                     phi0=self.phi0, vx0=self.vx0, vz0=self.vz0, omega0=self.omega0,
                     m_a=self.m_a, J_a=self.J_a, l_a=self.l_a, drag=self.drag, cog=self.cog)
