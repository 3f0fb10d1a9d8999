"""FlexibleQuadrotor FMU: the quadrotor in X of the same parts with a flap and a lead-lag elastic
hinge in each arm (flexfmu.flight.flexible3d)."""
from flexfmu.fmu.multirotor_flexible import FlexibleMultirotorSlave
from flexfmu.flight.multirotor import QUADROTOR


class FlexibleQuadrotor(FlexibleMultirotorSlave):
    description = ("Quadrotor in X with flexible, strain-sensing arms: 6 rigid DOF + a flap and a "
                   "lead-lag hinge per arm (flexfmu.flight.flexible3d)")
    craft = QUADROTOR
