"""StrainSensorHysteresis FMU: Strain sensor with rate-independent Prandtl-Ishlinskii hysteresis (flexfmu.strain_sensor)."""
from flexfmu.bench_fmus import StrainSensorSlave


class StrainSensorHysteresis(StrainSensorSlave):
    variant, description = "hysteresis", "Strain sensor with rate-independent Prandtl-Ishlinskii hysteresis (flexfmu.strain_sensor)"
