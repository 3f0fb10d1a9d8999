"""Write propeller_sine.csv: the motor command for a clean 0-11 N thrust sine (thesis 5.3).

The speed is the inverse of Eq. 5.7 (:func:`flexfmu.sensing.rig.propeller_sine_speed`,
0.2 Hz, 0-11 N, clipped at the 16 Hz idle), sampled every 10 ms over two
periods. Columns: ``time`` [s], ``speed_hz`` [Hz = rev/s] and ``u`` = |w| w
[rad2/s2] with w = 2 pi speed_hz [rad/s], the Rotors command that
PlaybackCommand plays into PropellerRotors (orchestration/systems/propeller_bench.toml).
Run: ``python orchestration/propeller_sine.py`` (tests/test_propeller_bench.py
checks the committed file equals its output).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from flexfmu.flight.rotors import speed_to_command
from flexfmu.sensing.rig import propeller_sine_speed

HERE = Path(__file__).resolve().parent / "systems" / "data"
STEP, STOP = 0.01, 10.0


def table():
    t = np.round(np.arange(int(round(STOP / STEP)) + 1) * STEP, 10)
    speed = propeller_sine_speed(t)
    return t, speed, speed_to_command(2 * np.pi * speed)


def write(path: Path = HERE / "propeller_sine.csv") -> Path:
    t, speed, u = table()
    np.savetxt(path, np.column_stack([t, speed, u]), delimiter=",", header="time,speed_hz,u",
               comments="", fmt="%.12g")
    return path


if __name__ == "__main__":
    print(write(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "propeller_sine.csv"))
