"""StrainSensorHysteresis FMU: Strain sensor with rate-independent Prandtl-Ishlinskii hysteresis (flexfmu.sensing.strain_sensor)."""
from flexfmu.fmu.sensing_slaves import StrainSensorSlave


class StrainSensorHysteresis(StrainSensorSlave):
    variant, description = "hysteresis", "Strain sensor with rate-independent Prandtl-Ishlinskii hysteresis (flexfmu.sensing.strain_sensor)"
