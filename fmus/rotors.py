"""Rotors FMU: thrust f = c_f |w| w of thesis Eq. 3.26 (flexfmu.flight.rotors)."""
from flexfmu.fmu.flight_slaves import QuadraticRotorsSlave


class Rotors(QuadraticRotorsSlave):
    description = "Two rotors with the quadratic thrust of thesis Eq. 3.26, f = c_f |w| w"
