"""PropellerRotors FMU: Rotors with the measured thrust curve Eq. 5.7 and 16 Hz idle (thesis 5.3)."""
from flexfmu.fmu.sensing_slaves import PropellerRotorsSlave


class PropellerRotors(PropellerRotorsSlave):
    description = ("Two rotors with the bench-measured thrust of thesis Eq. 5.7 (speed in Hz), "
                   "clipped at the idle speed (16 Hz: 0.32 N)")
