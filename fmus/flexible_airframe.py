"""FlexibleAirframe FMU: the 2D multirotor with elastic hinges (flexfmu.flight.flexible).

Equations from the Lagrangian of thesis Eq. 3.40 (derived with sympy, see
flexfmu/derive.py), hinge damping Eq. 3.44, integrated by ETDRK4 with the linear
hinge dynamics exact (parameter ``integrator``; "rk4": the reference RK4 with
substeps sized for the hinge mode at the K and c set), docs/flight-integrator.md.
"""
from flexfmu.fmu.flight_slaves import FlexibleAirframeSlave


class FlexibleAirframe(FlexibleAirframeSlave):
    description = ("Planar multirotor with an elastic hinge in each arm (thesis 3.4.2, Table 6.1): "
                   "coordinates x, z, phi, beta1, beta2")
