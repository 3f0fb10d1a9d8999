"""QuadrotorRotors FMU: Four rotors with the quadratic thrust of thesis Eq. 3.26, f = c_f |w| w"""
from flexfmu.fmu.multirotor_slaves import MultirotorRotorsSlave
from flexfmu.flight.multirotor import QUADROTOR


class QuadrotorRotors(MultirotorRotorsSlave):
    description = "Four rotors with the quadratic thrust of thesis Eq. 3.26, f = c_f |w| w"
    craft = QUADROTOR
