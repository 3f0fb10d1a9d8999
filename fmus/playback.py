"""Playback FMU: one column of a CSV played back as the force [N] (thesis 5.2; flexfmu.sensing.playback)."""
from flexfmu.fmu.sensing_slaves import PlaybackSlave


class Playback(PlaybackSlave):
    description = ("One CSV column played back on the master's grid as the force at the motor "
                   "position (linear or zero-order hold; flexfmu.sensing.playback)")
