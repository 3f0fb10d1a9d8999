"""RigidHexarotor FMU: Rigid 6-DOF Fiberthex-like hexarotor, alternately tilted rotors (flexfmu.flight.rigid3d)"""
from flexfmu.fmu.multirotor_slaves import RigidMultirotorSlave
from flexfmu.flight.multirotor import FIBERTHEX


class RigidHexarotor(RigidMultirotorSlave):
    description = "Rigid 6-DOF Fiberthex-like hexarotor, alternately tilted rotors (flexfmu.flight.rigid3d)"
    craft = FIBERTHEX
