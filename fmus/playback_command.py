"""PlaybackCommand FMU: one CSV column played back as rotor commands u1 = u2 [rad2/s2] (flexfmu.sensing.playback)."""
from flexfmu.fmu.sensing_slaves import PlaybackCommandSlave


class PlaybackCommand(PlaybackCommandSlave):
    description = ("One CSV column played back on the master's grid as the rotor commands "
                   "u1 = u2 = |w| w (flexfmu.sensing.playback)")
