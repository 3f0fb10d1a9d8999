"""Rotors FMU: thrust f = c_f |w| w of thesis Eq. 3.26 (flexfmu.flight.rotors)."""
from flexfmu.fmu.flight import RotorsSlave
from flexfmu.flight.params import hover_thrust
from flexfmu.flight.rotors import C_F, thrust_quadratic


class Rotors(RotorsSlave):
    description = "Two rotors with the quadratic thrust of thesis Eq. 3.26, f = c_f |w| w"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port("c_f", "parameter", "N.s2/rad2", "lift coefficient", C_F)
        self.rotor_ports(hover_thrust() / C_F)

    def thrust(self, u):
        return float(thrust_quadratic(u, self.c_f))
