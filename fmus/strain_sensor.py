"""StrainSensor FMU: Strain sensor of one arm, linear baseline (thesis Eqs. 3.12, 5.1; flexfmu.sensing.strain_sensor)."""
from flexfmu.fmu.sensing_slaves import StrainSensorSlave


class StrainSensor(StrainSensorSlave):
    variant, description = "linear", "Strain sensor of one arm, linear baseline (thesis Eqs. 3.12, 5.1; flexfmu.sensing.strain_sensor)"
