"""HexarotorController FMU: Full-pose controller with the lateral force cylinder, rigid hexarotor model (flexfmu.flight.controller3d)"""
from flexfmu.fmu.multirotor_slaves import PoseControllerSlave
from flexfmu.flight.multirotor import FIBERTHEX


class HexarotorController(PoseControllerSlave):
    description = "Full-pose controller with the lateral force cylinder, rigid hexarotor model (flexfmu.flight.controller3d)"
    craft = FIBERTHEX
