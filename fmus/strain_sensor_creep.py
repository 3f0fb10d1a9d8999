"""StrainSensorCreep FMU: Strain sensor with Prony-series creep (flexfmu.strain_sensor)."""
from flexfmu.bench_fmus import StrainSensorSlave


class StrainSensorCreep(StrainSensorSlave):
    variant, description = "creep", "Strain sensor with Prony-series creep (flexfmu.strain_sensor)"
