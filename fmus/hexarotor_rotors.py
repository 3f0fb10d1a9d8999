"""HexarotorRotors FMU: Six rotors with the quadratic thrust of thesis Eq. 3.26, f = c_f |w| w"""
from flexfmu.fmu.multirotor_slaves import MultirotorRotorsSlave
from flexfmu.flight.multirotor import FIBERTHEX


class HexarotorRotors(MultirotorRotorsSlave):
    description = "Six rotors with the quadratic thrust of thesis Eq. 3.26, f = c_f |w| w"
    craft = FIBERTHEX
