"""Readout FMU: Half Wheatstone bridge, amplifier, sample-and-hold, ADC and seeded noise (thesis 5.1; flexfmu.sensing.bridge)."""
from flexfmu.fmu.sensing_slaves import ReadoutSlave


class Readout(ReadoutSlave):
    description = "Half Wheatstone bridge, amplifier, sample-and-hold, ADC and seeded noise (thesis 5.1; flexfmu.sensing.bridge)"
