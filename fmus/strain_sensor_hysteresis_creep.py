"""StrainSensorHysteresisCreep FMU: Strain sensor with creep then hysteresis (flexfmu.strain_sensor)."""
from flexfmu.bench_fmus import StrainSensorSlave


class StrainSensorHysteresisCreep(StrainSensorSlave):
    variant, description = "hysteresis_creep", "Strain sensor with creep then hysteresis (flexfmu.strain_sensor)"
