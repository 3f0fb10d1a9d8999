"""Thesis 7.3.3: what the arm sensors of the flexible hexarotor read when the thrust vector
has a fixed radial angle (docs/multirotor-3d.md).

    python orchestration/hexarotor_sensors.py --out out/hexarotor-sensors

For the Fiberthex-like hexarotor with flexible arms (flexfmu.flight.flexible3d, defaults):

1. Static tilted hovers (the fully actuated craft rests at any attitude inside its lateral
   force cylinder): rotor tilt alpha = 10, 20, 30 deg, attitude roll 0..10 deg about body x
   (and pitch for alpha = 20 deg). Per arm: the rotor axis's angle to the vertical (the
   thrust's radial angle), the thrust, the flap and lead-lag hinge moments of the static
   deflection (K beta, K_l gamma) and the half-bridge voltage (design 2, 5 V, exact bridge;
   flexfmu.sensing.cross_talk), with ideally placed gauges and with misplaced ones; the
   cross-talk in per cent of the level hover's reading (a reading near zero would blow a
   per cent of itself up).
2. The cross-talk of lead-lag bending into the bridge in per cent (beam model): per unit
   M_lag / M_flap for each misplacement, and in those hovers.
3. How much of a thrust change reaches each hinge: a 1 N step on rotor 1 at hover, the free
   flexible craft (no controller) for 0.1 s: the hinge moments' change over l_a * 1 N, its
   quasi-static value (mean over 50-100 ms: the body and motor masses accelerate) and its
   peak (the hinge mode ringing), beside the rigid craft's Newton-Euler moment.

4. With ``--flight results.csv`` (of ``flexfmu run hexarotor``, the flexible manoeuvre): per
   arm the slope of the flap moment against l_a times the thrust over the move (1 to 6.5 s)
   and the largest and rms departure of the moment from the resting craft's static load
   l_a (f cos alpha - m_a g) - s_i kappa f sin alpha_i (the inertial share of the manoeuvre).

Writes ``sensors.json``, ``report.md`` (the tables) and ``hexarotor_sensors.png``.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

ALPHAS_DEG = (10.0, 20.0, 30.0)
ROLLS_DEG = tuple(float(r) for r in range(0, 11))
#: misplacements of the gauge pair (flexfmu.sensing.cross_talk.Placement), name -> fields
PLACEMENTS = {
    "ideal": {},
    "both 1 mm off centre": {"y_offset": 1e-3},
    "top vs bottom 0.5 mm": {"dy": 0.5e-3},
    "pair turned 2 deg": {"rotation": math.radians(2.0)},
    "GF 10 % apart, both 1 mm off": {"gf_mismatch": 0.10, "y_offset": 1e-3},
}


def hover_table(alpha_deg: float, angles_deg, axis: str = "roll"):
    """Rows (one per attitude and arm) of the static tilted hover at rotor tilt ``alpha_deg``."""
    from flexfmu.flight import flexible3d as f3
    from flexfmu.flight import multirotor as mr
    from flexfmu.sensing import cross_talk as ct

    p = f3.Flexible3DParams(alpha=math.radians(alpha_deg))
    m_ref = float(p.K_f * f3.hover_equilibrium(p)[1][0])      # the level hover's flap moment
    rows = []
    for a in angles_deg:
        e = dict(roll=(math.radians(a), 0.0, 0.0), pitch=(0.0, math.radians(a), 0.0))[axis]
        q = f3.quat_from_euler(*e)
        try:
            f, beta, gamma = f3.hover_equilibrium(p, q=q)
        except Exception:                                  # noqa: BLE001 - recorded, not raised
            continue
        s = f3.make_state(p, q=q, beta=beta, gamma=gamma)
        n = f3.rotor_axes(s, p)
        mf, ml = p.K_f * beta, p.K_l * gamma
        for i in range(p.N):
            row = dict(alpha_deg=alpha_deg, axis=axis, angle_deg=a, arm=i + 1,
                       radial_angle_deg=math.degrees(math.acos(max(-1.0, min(1.0, n[i, 2])))),
                       thrust_N=float(f[i]), feasible=bool(mr.F_MIN <= f[i] <= mr.F_MAX),
                       moment_flap_Nm=float(mf[i]), moment_lag_Nm=float(ml[i]))
            for name, kw in PLACEMENTS.items():
                pl = ct.Placement(**kw)
                row[f"v_mV[{name}]"] = 1e3 * float(ct.bridge_voltage(mf[i], ml[i], placement=pl))
                row[f"cross_talk_pct[{name}]"] = ct.cross_talk(mf[i], ml[i], placement=pl,
                                                                reference_moment=m_ref)
            rows.append(row)
    return rows


def coefficients():
    """Cross-talk [%] per unit M_lag / M_flap of each placement, at the hover's flap moment."""
    from flexfmu.flight import flexible3d as f3
    from flexfmu.sensing import cross_talk as ct

    p = f3.Flexible3DParams()
    m_f = float(p.K_f * f3.hover_equilibrium(p)[1][0])
    return {name: ct.cross_talk(m_f, m_f, placement=ct.Placement(**kw)) for name, kw in PLACEMENTS.items()}


def thrust_step(df: float = 1.0, T: float = 0.1, h: float = 1e-3):
    """Hinge moment changes over l_a df after a df step on rotor 1 at hover (module docstring)."""
    from flexfmu.flight import flexible3d as f3
    from flexfmu.flight import multirotor as mr
    from flexfmu.flight.rigid3d import RigidMultirotor

    p = f3.Flexible3DParams()
    f0 = f3.hover_equilibrium(p)[0]
    air = f3.Flexible3DAirframe(p, h=h)
    m0 = np.array([air.outputs(f0)[f"moment{i}"] for i in range(1, 7)])
    f = f0.copy()
    f[0] += df
    n = int(round(T / h))
    m = np.empty((n, 6))
    for k in range(n):
        air.step(f, h, k * h)
        o = air.outputs(f)
        m[k] = [o[f"moment{i}"] for i in range(1, 7)]
    dm = (m - m0) / (p.l_a * df)
    late = slice(n // 2, n)
    rig = RigidMultirotor(mr.FIBERTHEX)
    fr = mr.hover_thrusts(mr.FIBERTHEX)
    r0 = np.array([rig.outputs(fr)[f"moment{i}"] for i in range(1, 7)])
    fr2 = fr.copy()
    fr2[0] += df
    r1 = np.array([rig.outputs(fr2)[f"moment{i}"] for i in range(1, 7)])
    return dict(t=(np.arange(n) + 1) * h, dm=dm, quasi_static=dm[late].mean(axis=0),
                peak=dm[np.argmax(np.abs(dm), axis=0), np.arange(6)],
                rigid_newton_euler=(r1 - r0) / (mr.FIBERTHEX.l_a * df))


def flight_transmission(path: Path, t0: float = 1.0, t1: float = 6.5):
    """Per arm over a recorded manoeuvre (module docstring, the manoeuvre part)."""
    import csv

    from flexfmu.flight import flexible3d as f3

    p = f3.Flexible3DParams()
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["time"]) for r in rows])
    sel = (t > t0) & (t < t1)
    out = []
    for i in range(1, p.N + 1):
        f = np.array([float(r[f"f{i}"]) for r in rows])
        m = np.array([float(r[f"moment{i}"]) for r in rows])
        static = (p.l_a * (f * math.cos(p.alpha) - p.m_a * p.g)
                  - p.spin[i - 1] * p.kappa * f * math.sin(p.alphas[i - 1]))
        df, dm = f[sel] - f[sel].mean(), m[sel] - m[sel].mean()
        out.append(dict(arm=i, thrust_min=float(f.min()), thrust_max=float(f.max()),
                        slope=float(df @ dm / (df @ df) / p.l_a),
                        max_dev=float(np.abs(m - static)[sel].max()),
                        rms_dev=float(np.sqrt(np.mean((m - static)[sel] ** 2)))))
    return out


def _md_table(rows, cols, fmt):
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        out.append("| " + " | ".join(fmt[c].format(r[c]) if c in fmt else str(r[c]) for c in cols) + " |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/hexarotor-sensors"))
    ap.add_argument("--flight", type=Path, help="results.csv of `flexfmu run hexarotor`")
    a = ap.parse_args(argv)
    if a.flight is not None and not a.flight.is_file():
        raise SystemExit(f"hexarotor_sensors: --flight {a.flight}: no such file")
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for al in ALPHAS_DEG:
        rows += hover_table(al, ROLLS_DEG, "roll")
    rows += hover_table(20.0, ROLLS_DEG, "pitch")
    coef = coefficients()
    step = thrust_step()
    res = dict(hovers=rows, cross_talk_per_unit_ratio_pct=coef,
               thrust_step=dict(quasi_static=step["quasi_static"].tolist(), peak=step["peak"].tolist(),
                                rigid_newton_euler=step["rigid_newton_euler"].tolist()))
    if a.flight is not None:
        res["flight"] = flight_transmission(a.flight)
    (a.out / "sensors.json").write_text(json.dumps(res, indent=1))

    # report
    sel = [r for r in rows if r["alpha_deg"] == 20.0 and r["axis"] == "roll" and r["angle_deg"] in (0.0, 5.0, 10.0)]
    cols = ["angle_deg", "arm", "radial_angle_deg", "thrust_N", "moment_flap_Nm", "moment_lag_Nm",
            "v_mV[ideal]", "cross_talk_pct[top vs bottom 0.5 mm]", "cross_talk_pct[pair turned 2 deg]",
            "cross_talk_pct[GF 10 % apart, both 1 mm off]"]
    fmt = {c: "{:.3f}" for c in cols}
    fmt.update({"angle_deg": "{:.0f}", "arm": "{}", "radial_angle_deg": "{:.2f}", "cross_talk_pct[top vs bottom 0.5 mm]": "{:+.2f}",
                "cross_talk_pct[pair turned 2 deg]": "{:+.2f}", "cross_talk_pct[GF 10 % apart, both 1 mm off]": "{:+.2f}"})
    lines = ["# Thesis 7.3.3: the arm sensors of the flexible hexarotor with a tilted thrust", "",
             "Static hovers of the fully actuated craft (rotor tilt 20 deg), rolled about body x:",
             "", _md_table(sel, cols, fmt), ""]
    spans = []
    for al in ALPHAS_DEG:
        for ang in (0.0, 10.0):
            v = [r["v_mV[ideal]"] for r in rows if r["alpha_deg"] == al and r["axis"] == "roll" and r["angle_deg"] == ang]
            ok = all(r["feasible"] for r in rows if r["alpha_deg"] == al and r["axis"] == "roll" and r["angle_deg"] == ang)
            if v:
                spans.append(dict(alpha=al, roll=ang, vmin=min(v), vmax=max(v), feasible=ok))
    lines += ["Arm voltages (ideal gauges) per rotor tilt and roll: the spread over the six arms", "",
              _md_table(spans, ["alpha", "roll", "vmin", "vmax", "feasible"],
                        {"alpha": "{:.0f}", "roll": "{:.0f}", "vmin": "{:.3f}", "vmax": "{:.3f}"}), "",
              "Cross-talk per unit M_lag / M_flap [%] (beam model, flexfmu.sensing.cross_talk):", ""]
    lines += [f"- {k}: {v:+.3f} %" for k, v in coef.items()]
    lines += ["", "(in per cent of the flap reading, per unit lead-lag / flap moment; the hover "
              "tables give it in per cent of the level hover's reading)", "",
              "A 1 N thrust step on rotor 1 at hover (free flexible craft): change of each hinge's flap "
              "moment over l_a * 1 N", "",
              _md_table([dict(arm=i + 1, qs=step["quasi_static"][i], peak=step["peak"][i],
                              ne=step["rigid_newton_euler"][i]) for i in range(6)],
                        ["arm", "qs", "peak", "ne"], {"qs": "{:+.4f}", "peak": "{:+.4f}", "ne": "{:+.4f}"}),
              "", "(qs: mean over 50-100 ms; peak: largest change in 100 ms; ne: the rigid craft's "
              "Newton-Euler moment at the step)"]
    if a.flight is not None:
        lines += ["", f"In the recorded manoeuvre ({a.flight}), 1 to 6.5 s: slope of the flap moment against "
                  "l_a f, and its departure from the resting craft's static load [N m]", "",
                  _md_table(res["flight"], ["arm", "thrust_min", "thrust_max", "slope", "max_dev", "rms_dev"],
                            {"thrust_min": "{:.2f}", "thrust_max": "{:.2f}", "slope": "{:.3f}",
                             "max_dev": "{:.4f}", "rms_dev": "{:.4f}"})]
    (a.out / "report.md").write_text("\n".join(lines) + "\n")

    from flexfmu.plotting import pyplot
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    for i in range(1, 7):
        rr = [r for r in rows if r["alpha_deg"] == 20.0 and r["axis"] == "roll" and r["arm"] == i]
        ax[0].plot([r["angle_deg"] for r in rr], [r["v_mV[ideal]"] for r in rr], "o-", label=f"arm {i}")
        ax[2].plot([r["angle_deg"] for r in rr], [r["cross_talk_pct[top vs bottom 0.5 mm]"] for r in rr], "o-",
                   label=f"arm {i}")
    ax[0].set(xlabel="roll [deg] (rotor tilt 20 deg)", ylabel="bridge voltage [mV]", title="arm voltage, static tilted hover")
    ax[0].legend(fontsize=8)
    for al, mk in zip(ALPHAS_DEG, "s^o"):
        rr = [r for r in rows if r["alpha_deg"] == al and r["axis"] == "roll"]
        ok = [r for r in rr if r["feasible"]]
        bad = [r for r in rr if not r["feasible"]]
        h = ax[1].scatter([r["radial_angle_deg"] for r in ok], [r["v_mV[ideal]"] for r in ok], marker=mk, s=12,
                          label=f"tilt {al:.0f} deg")
        if bad:
            ax[1].scatter([r["radial_angle_deg"] for r in bad], [r["v_mV[ideal]"] for r in bad], marker=mk, s=12,
                          facecolors="none", edgecolors=h.get_facecolor()[0],
                          label=f"tilt {al:.0f} deg, thrust outside 0..14 N")
    ax[1].set(xlabel="rotor axis angle to the vertical [deg]", ylabel="bridge voltage [mV]",
              title="voltage against the thrust's radial angle")
    ax[1].legend(fontsize=8)
    ax[2].set(xlabel="roll [deg] (rotor tilt 20 deg)", ylabel="cross-talk [% of the level hover's reading]",
              title="lead-lag into the bridge (gauges 0.5 mm apart)")
    for x in ax:
        x.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(a.out / "hexarotor_sensors.png", dpi=110)
    print(f"wrote {a.out}/sensors.json, report.md, hexarotor_sensors.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
