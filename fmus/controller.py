"""Controller FMU: planar geometric PD controller on the rigid model (flexfmu.flight.controller)."""
from flexfmu.fmu.flight_slaves import ControllerSlave


class Controller(ControllerSlave):
    description = ("Geometric controller of thesis 3.5.1 restricted to the xz plane: PD on position "
                   "and attitude with the rigid model only, allocation to u = |w| w")
