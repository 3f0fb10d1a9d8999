"""FlexibleHexarotor FMU: the Fiberthex-like hexarotor with a flap and a lead-lag elastic hinge
in each arm (flexfmu.flight.flexible3d; equations from the Lagrangian derived with sympy in
flexfmu/flight/derive3d.py)."""
from flexfmu.fmu.multirotor_flexible import FlexibleMultirotorSlave
from flexfmu.flight.multirotor import FIBERTHEX


class FlexibleHexarotor(FlexibleMultirotorSlave):
    description = ("Fiberthex-like hexarotor with flexible, strain-sensing arms: 6 rigid DOF + a flap "
                   "and a lead-lag hinge per arm (flexfmu.flight.flexible3d)")
    craft = FIBERTHEX
