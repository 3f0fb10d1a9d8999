"""ClampedArm FMU: Clamped-arm bench rig, I beta'' + c beta' + K beta = F lever (thesis 5.2; flexfmu.sensing.rig)."""
from flexfmu.fmu.sensing_slaves import ClampedArmSlave


class ClampedArm(ClampedArmSlave):
    description = "Clamped-arm bench rig, I beta'' + c beta' + K beta = F lever (thesis 5.2; flexfmu.sensing.rig)"
