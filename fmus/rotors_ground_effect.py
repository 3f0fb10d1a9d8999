"""RotorsGroundEffect FMU: Rotors (Eq. 3.26) with the Cheeseman-Bennett ground effect
1 / (1 - (R / 4 z)^2) from the input height (flexfmu.flight.rotor_effects). Default R:
the thesis' 13 inch propeller (5.3), 0.1651 m; R = 0 gives Rotors exactly."""
from flexfmu.fmu.flight_slaves import RotorEffectsSlave
from flexfmu.flight.rotor_effects import R_THESIS


class RotorsGroundEffect(RotorEffectsSlave):
    description = ("Two rotors, thrust c_f |w| w (Eq. 3.26) times the Cheeseman-Bennett ground effect "
                   "1/(1-(R/4z)^2) at the input height (clamped at z_min_ratio R)")
    effects = ("R", "z_min_ratio")
    defaults = {"R": R_THESIS}
