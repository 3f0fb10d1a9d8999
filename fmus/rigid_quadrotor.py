"""RigidQuadrotor FMU: Rigid 6-DOF quadrotor in X of the same parts (flexfmu.flight.rigid3d)"""
from flexfmu.fmu.multirotor_slaves import RigidMultirotorSlave
from flexfmu.flight.multirotor import QUADROTOR


class RigidQuadrotor(RigidMultirotorSlave):
    description = "Rigid 6-DOF quadrotor in X of the same parts (flexfmu.flight.rigid3d)"
    craft = QUADROTOR
