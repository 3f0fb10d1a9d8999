"""QuadrotorController FMU: Full-pose controller, under-actuated limit (cylinder radius 0), rigid quadrotor model (flexfmu.flight.controller3d)"""
from flexfmu.fmu.multirotor_slaves import PoseControllerSlave
from flexfmu.flight.multirotor import QUADROTOR


class QuadrotorController(PoseControllerSlave):
    description = "Full-pose controller, under-actuated limit (cylinder radius 0), rigid quadrotor model (flexfmu.flight.controller3d)"
    craft = QUADROTOR
