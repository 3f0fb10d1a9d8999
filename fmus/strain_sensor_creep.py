"""StrainSensorCreep FMU: Strain sensor with Prony-series creep (flexfmu.sensing.strain_sensor)."""
from flexfmu.fmu.sensing_slaves import StrainSensorSlave


class StrainSensorCreep(StrainSensorSlave):
    variant, description = "creep", "Strain sensor with Prony-series creep (flexfmu.sensing.strain_sensor)"
