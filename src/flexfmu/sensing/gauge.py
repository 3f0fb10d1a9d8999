"""The piezoresistive strain gauge pair: thesis Eq. 5.1.

Sign convention (used by every module of the sensor chain)
-----------------------------------------------------------
``strain`` (epsilon) is the thesis' epsilon: the mean bending strain of the
gauge section (Eqs. 3.9 / 3.12), taken **positive for a positive hinge
moment**, i.e. for thrust bending the arm tip up (interfaces.md: positive
``beta`` bends the tip toward the thrust). The two gauges sit on opposite
faces, so they see opposite strains and (Eq. 5.1 applied to each gauge)

    dr_top    = +GF * epsilon
    dr_bottom = -GF * epsilon

``dr_top`` is the thesis' Delta R / R of Eq. 5.2. With GF = -4.6741 (Sec.
5.2.2, resistance falls under tension) a positive thrust gives dr_top < 0,
dr_bottom > 0 and, through the bridge of :mod:`flexfmu.sensing.bridge`, a
**positive** output voltage V_o/V_ex = -dr_top/2 (Eq. 5.2), as in the
thesis' plots. Which physical face is in tension depends on the mounting
(the thesis' linear-actuator bench is inverted, Sec. 5.2); the convention
above fixes the sign of the chain so that the thesis' Eq. 5.2 and its
positive voltages hold.
"""
from __future__ import annotations

import math

from flexfmu import _checks


def gauge_resistance_change(strain, GF: float):
    """Relative resistance change of the top and bottom gauge (Eq. 5.1).

    strain : array_like [-], mean strain of the gauge section (sign above).
    GF     : gauge factor [-] (thesis design 2: -4.6741).
    Returns ``(dr_top, dr_bottom)`` [-]: ``GF*strain`` and ``-GF*strain``.
    """
    if type(strain) is float and type(GF) is float:      # the FMU's per-step call: no array round trip
        if not (math.isfinite(strain) and math.isfinite(GF)) or GF == 0.0:
            _checks.scalar("GF", GF, nonzero=True)
            _checks.scalar("strain", strain)
        dr_top = GF * strain
        return dr_top, -dr_top
    GF = _checks.scalar("GF", GF, nonzero=True)
    eps = _checks.array("strain", strain)
    dr_top = GF * eps
    return dr_top, -dr_top
