"""ForceProfile FMU: Bench force profile: profile_id 0 sine, 1 sweep, 2 stair, 3 impulse (thesis 5.2.2; flexfmu.sensing.rig)."""
from flexfmu.fmu.sensing_slaves import ForceProfileSlave


class ForceProfile(ForceProfileSlave):
    description = "Bench force profile: profile_id 0 sine, 1 sweep, 2 stair, 3 impulse (thesis 5.2.2; flexfmu.sensing.rig)"
