"""RotorsLag FMU: Rotors (Eq. 3.26) with a first-order motor lag on the rotor speed
(flexfmu.flight.rotor_effects). Default tau_m = 0.08 s from thesis 5.3 (the motor does
not follow a 1 Hz, 12 N thrust sine); tau_m = 0 gives Rotors exactly."""
from flexfmu.fmu.flight_slaves import RotorEffectsSlave
from flexfmu.flight.rotor_effects import TAU_M_THESIS


class RotorsLag(RotorEffectsSlave):
    description = ("Two rotors, thrust c_f |w| w (Eq. 3.26) of a motor speed lagging the command "
                   "with time constant tau_m (exact first order per step; 0.08 s from thesis 5.3)")
    effects = ("tau_m", "w_max")
    defaults = {"tau_m": TAU_M_THESIS}
