"""The thesis' numbers, each written once with where it is printed.

Every module that uses a number the thesis reports (a measurement, a table entry, a
printed result it is compared with) takes it from here, so 83.9 N m/rad is typed in one
place. :data:`SOURCES` lists each with its unit, source and one description, the text the
docs and the FMU port descriptions use. Values the project derives (the consistent damping
0.0218, the equivalent rigid inertia) are not here: they live with the model that derives
them (:mod:`flexfmu.flight.params`).
"""
from __future__ import annotations

# ------------------------------------------------------------------ the hinge and the arm (ch. 5)
#: hinge stiffness, measured by a static load on the arm [N m/rad] (Sec. 5.2.2)
K_MEASURED = 83.9
#: damped natural frequency of the arm with its motor, from an impulse [Hz] (Sec. 5.3)
FN_MEASURED = 21.3
#: logarithmic decrement of that impulse response [-] (Sec. 5.3)
LOGDEC_MEASURED = 0.1094
#: damping ratio printed from that decrement [-] (Sec. 5.3, Eq. 3.25)
ZETA_PRINTED = 0.0174
#: hinge damping as printed: 2 zeta omega_n m with the arm mass [N m s/rad] (Sec. 5.3)
C_PRINTED = 0.606
#: mass of one arm with its motor [kg] (Table 6.1)
M_ARM = 0.13
#: hinge-to-motor distance [m] (Table 6.1)
LEVER_TABLE61 = 0.1542
#: gravitational acceleration [m/s2] (Table 6.1)
G = 9.81

# ------------------------------------------------------------------ the sensor design (ch. 3, 4, 7)
#: rotational stiffness of sensor design 2 [N m/rad] (Eq. 3.20)
K_DESIGN2 = 288.48
#: stiffness printed as needed "for b = 49 mm" [N m/rad] (Sec. 7.1)
K_REQUIRED = 6209.0
#: width printed for it [m] (Sec. 7.1)
B_REQUIRED = 0.049
#: relative resistance change needed for the SNR target [-] (Sec. 7.1)
DR_REQUIRED = 1.94e-4
#: SNR target [dB] (Sec. 7.1)
SNR_DB = 25.0
#: readout noise power [dB re 1 V^2] (Fig. 5.11)
NOISE_DB = -104.8
#: Table 4.1's printed heights [m]: tall and square sections, full size and mini
TABLE41_HEIGHTS = {"tall": 0.0301, "square": 0.0244, "tall_mini": 0.0085, "square_mini": 0.0069}

# ------------------------------------------------------------------ flight (ch. 6)
#: the thesis' two stability statements (Sec. 6.2): converges at K = 0.4 (c = 0.606) ...
K_STABLE_PRINTED = 0.4
#: ... and at c = 0.18 (K = 83.9)
C_STABLE_PRINTED = 0.18

#: name -> (value, unit, source, description): one description per number
SOURCES = {
    "K_MEASURED": (K_MEASURED, "N.m/rad", "Sec. 5.2.2", "hinge stiffness, measured by a static load"),
    "FN_MEASURED": (FN_MEASURED, "Hz", "Sec. 5.3", "damped natural frequency of the arm with its motor"),
    "LOGDEC_MEASURED": (LOGDEC_MEASURED, "1", "Sec. 5.3", "logarithmic decrement of the arm's impulse response"),
    "ZETA_PRINTED": (ZETA_PRINTED, "1", "Sec. 5.3, Eq. 3.25", "damping ratio from that decrement"),
    "C_PRINTED": (C_PRINTED, "N.m.s/rad", "Sec. 5.3", "hinge damping as printed (2 zeta omega_n m, arm mass)"),
    "M_ARM": (M_ARM, "kg", "Table 6.1", "mass of one arm with its motor"),
    "LEVER_TABLE61": (LEVER_TABLE61, "m", "Table 6.1", "hinge-to-motor distance"),
    "G": (G, "m/s2", "Table 6.1", "gravitational acceleration"),
    "K_DESIGN2": (K_DESIGN2, "N.m/rad", "Eq. 3.20", "rotational stiffness of sensor design 2"),
    "K_REQUIRED": (K_REQUIRED, "N.m/rad", "Sec. 7.1", "stiffness printed for b = 49 mm"),
    "B_REQUIRED": (B_REQUIRED, "m", "Sec. 7.1", "sensor width printed for that stiffness"),
    "DR_REQUIRED": (DR_REQUIRED, "1", "Sec. 7.1", "relative resistance change for the SNR target"),
    "SNR_DB": (SNR_DB, "dB", "Sec. 7.1", "SNR target"),
    "NOISE_DB": (NOISE_DB, "dB", "Fig. 5.11", "readout noise power (re 1 V^2)"),
    "K_STABLE_PRINTED": (K_STABLE_PRINTED, "N.m/rad", "Sec. 6.2", "lowest K the thesis flies (c = 0.606)"),
    "C_STABLE_PRINTED": (C_STABLE_PRINTED, "N.m.s/rad", "Sec. 6.2", "lowest c the thesis flies (K = 83.9)"),
}


def description(name: str) -> str:
    """``"<description> (<source>: <value> <unit>)"``, the one wording of a thesis number."""
    value, unit, source, text = SOURCES[name]
    return f"{text} ({source}: {value:g} {unit})"
