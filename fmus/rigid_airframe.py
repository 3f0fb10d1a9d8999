"""RigidAirframe FMU: the rigid 2D multirotor of thesis Eq. 3.36 (flexfmu.flight.rigid)."""
from flexfmu.fmu.flight_slaves import RigidAirframeSlave


class RigidAirframe(RigidAirframeSlave):
    description = ("Rigid planar multirotor, thesis Eq. 3.36. Default inertia: the flexible model's "
                   "mass distribution (0.02678 kg m2); Table 6.1 prints 0.0146")
