"""RotorsEffects FMU: Rotors (Eq. 3.26) with every rotor effect of
flexfmu.flight.rotor_effects as a parameter: motor lag tau_m, ground effect R,
thrust factors k1, k2, speed saturation w_max. Every default is neutral: swapped in
for Rotors it changes nothing until a parameter is set."""
from flexfmu.fmu.flight_slaves import RotorEffectsSlave


class RotorsEffects(RotorEffectsSlave):
    description = ("Two rotors, Eq. 3.26 with motor lag, Cheeseman-Bennett ground effect, per-rotor "
                   "thrust factors and speed saturation; neutral (= Rotors) at the defaults")
