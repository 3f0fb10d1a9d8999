"""StrainSensorHysteresisCreep FMU: Strain sensor with creep then hysteresis (flexfmu.sensing.strain_sensor)."""
from flexfmu.fmu.sensing_slaves import StrainSensorSlave


class StrainSensorHysteresisCreep(StrainSensorSlave):
    variant, description = "hysteresis_creep", "Strain sensor with creep then hysteresis (flexfmu.sensing.strain_sensor)"
