"""HysteresisCompensator FMU: the analytic Prandtl-Ishlinskii inverse of a gauge's fitted hysteresis
applied to the recorded voltage before the observer (thesis 7.3.2; flexfmu.sensing.hysteresis)."""
from flexfmu.fmu.sensing_slaves import HysteresisCompensatorSlave


class HysteresisCompensator(HysteresisCompensatorSlave):
    description = ("Hysteresis compensation: v_out = scale_out * PI^-1(v_in / scale_in), the analytic "
                   "inverse of the fitted Prandtl-Ishlinskii model (thesis 7.3.2; flexfmu.sensing.hysteresis)")
