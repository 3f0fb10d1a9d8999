"""Readout FMU: Half Wheatstone bridge, amplifier, sample-and-hold, ADC and seeded noise (thesis 5.1; flexfmu.bridge)."""
from flexfmu.bench_fmus import ReadoutSlave


class Readout(ReadoutSlave):
    description = "Half Wheatstone bridge, amplifier, sample-and-hold, ADC and seeded noise (thesis 5.1; flexfmu.bridge)"
