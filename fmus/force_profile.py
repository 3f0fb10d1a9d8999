"""ForceProfile FMU: Bench force profile: profile_id 0 sine, 1 sweep, 2 stair, 3 impulse (thesis 5.2.2; flexfmu.bench)."""
from flexfmu.bench_fmus import ForceProfileSlave


class ForceProfile(ForceProfileSlave):
    description = "Bench force profile: profile_id 0 sine, 1 sweep, 2 stair, 3 impulse (thesis 5.2.2; flexfmu.bench)"
