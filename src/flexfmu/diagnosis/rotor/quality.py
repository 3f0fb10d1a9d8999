"""Data quality of a static thrust-stand record: rows that are not a steady operating point.

:func:`check` looks at every row of a rotor measurement (speed, thrust and,
where the rig names them, the ESC ``command``, ``voltage`` and ``current``
columns, :data:`flexfmu.sensing.measurement.ROTOR_AUX`) and returns the rows
to leave out of the fits and of the scoring, with one finding per problem in
the ``diagnosis.json`` form ``{"rows": [...], "what": ..., "treated": ...}``
(rows 1-based, as in the CSV).

Two problems are recognised:

* **speed reads ~0 while the thrust shows the motor spinning**: the speed is
  below :data:`ZERO_SPEED_FRAC` of the record's top speed and the thrust is
  above :data:`SPIN_THRUST_FRAC` of the record's largest |thrust|. A motor at
  rest reads the load cell's offset (within about 0.6 % of the top thrust on
  the RC Benchmark stand); a brushless motor does not spin steadily at a few
  per cent of its top speed, so such a row is a speed sensor that has not
  locked on (the electrical-speed reading needs a minimum speed), not an
  operating point. Rows at rest (speed ~0, thrust ~0) are kept: they are the
  origin of the curve.
* **current limit**: the speed falls below the top speed reached on earlier
  rows (by more than :data:`FALL_FRAC`) while the ESC command rises. The
  ESC's current limiter then holds the current at its maximum and the battery
  voltage sags: the row is not the steady point the command asks for. With no
  ``command`` column the record order stands for it, but only on rows whose
  current is at the limit (>= :data:`LIMIT_FRAC` of the record's largest
  current); with neither column nothing is flagged (a falling speed alone
  may be a down-ramp).

Both are excluded (weight 0): 11-point records leave too little to estimate
robust weights.
"""
from __future__ import annotations

import numpy as np

from flexfmu.sensing.measurement import SPEED_UNITS

ZERO_SPEED_FRAC = 0.10   # "reads ~0": below this fraction of the record's top speed
SPIN_THRUST_FRAC = 0.01  # "thrust shows spinning": above this fraction of the largest |thrust|
FALL_FRAC = 0.01         # the speed falls: below (1 - this) x the top speed of the earlier rows
LIMIT_FRAC = 0.97        # at the current limit: current >= this fraction of the record's largest
TREATED = "excluded from the fits and from the scoring"


def _speed_text(w, unit: str) -> str:
    f = SPEED_UNITS.get(str(unit).strip().lower(), 1.0)
    return f"{w / f:.5g} {unit}"


def check(m) -> tuple[np.ndarray, list]:
    """(excluded mask, findings) of a rotor :class:`~flexfmu.sensing.measurement.Measurement`."""
    w = np.abs(np.asarray(m.u, float))
    f = np.asarray(m.y, float)
    n = w.size
    aux = getattr(m, "aux", {}) or {}
    cmd, volt, cur = aux.get("command"), aux.get("voltage"), aux.get("current")
    unit = (getattr(m, "units", {}) or {}).get("speed", "rad/s")
    excluded = np.zeros(n, bool)
    findings: list = []
    if n == 0:
        return excluded, findings
    w_top = float(np.max(w))
    f_top = float(np.max(np.abs(f)))

    # speed reads ~0 while the thrust shows the motor spinning
    zero = (w < ZERO_SPEED_FRAC * w_top) & (f > SPIN_THRUST_FRAC * f_top) if w_top > 0 else np.zeros(n, bool)
    for i in np.flatnonzero(zero):
        what = (f"speed reads {_speed_text(w[i], unit)} ({100 * w[i] / w_top:.2g} % of the top speed) "
                f"while the thrust is {f[i]:.4g} N ({100 * f[i] / f_top:.2g} % of the largest): the motor spins")
        extra = []
        if cmd is not None:
            extra.append(f"ESC command {cmd[i]:.5g}")
        if cur is not None:
            rest = w < ZERO_SPEED_FRAC * w_top
            rest_i = rest & ~zero
            ref = f", at rest {float(np.min(cur[rest_i])):.3g} A" if rest_i.any() else ""
            extra.append(f"current {cur[i]:.3g} A{ref}")
        if extra:
            what += " (" + "; ".join(extra) + ")"
        findings.append({"rows": [int(i) + 1], "what": what, "treated": TREATED, "kind": "zero_speed"})
    excluded |= zero

    # current limit: the speed falls while the command rises
    cur_top = float(np.max(cur)) if cur is not None and cur.size else None
    for i in range(1, n):
        prev = [j for j in range(i) if not zero[j]]
        if not prev:
            continue
        j = max(prev, key=lambda k: w[k])
        if not w[i] < (1.0 - FALL_FRAC) * w[j]:
            continue
        at_limit = cur is not None and cur_top > 0 and cur[i] >= LIMIT_FRAC * cur_top
        if cmd is not None:
            if not cmd[i] > cmd[j]:
                continue
            what = (f"speed falls to {_speed_text(w[i], unit)} from {_speed_text(w[j], unit)} (row {j + 1}) "
                    f"while the ESC command rises from {cmd[j]:.5g} to {cmd[i]:.5g}")
        elif at_limit:
            what = (f"speed falls to {_speed_text(w[i], unit)} from {_speed_text(w[j], unit)} (row {j + 1}) "
                    f"at the current limit")
        else:
            continue
        extra = []
        if cur is not None:
            extra.append(f"current {cur[i]:.4g} A" + (" = the record's limit" if at_limit else
                                                       f", the record's largest is {cur_top:.4g} A"))
        if volt is not None:
            extra.append(f"voltage sags from {volt[j]:.4g} V to {volt[i]:.4g} V")
        if extra:
            what += " (" + "; ".join(extra) + ")"
        findings.append({"rows": [i + 1], "what": what, "treated": TREATED, "kind": "current_limit"})
        excluded[i] = True
    findings.sort(key=lambda d: d["rows"][0])
    return excluded, findings
