"""Analysis of flight results (thesis chapter 6).

* :func:`summary`: the numbers of 6.2 for one run and its rigid reference;
* :func:`converged`: did the flight settle at the target?
* :func:`fit_thrust_map` / :func:`score_thrust_map`: the empirical
  thrust-from-joint-angle map of Eqs. 6.2-6.6;
* :func:`sensor_calibration` / :func:`implied_thrust` / :func:`sensor_summary`:
  the bridge voltages of a flight with a StrainSensor and a Readout per arm
  (record columns ``v1``/``v2``, ``v_bridge1``/``v_bridge2``).

What the arm sensors measure in flight
--------------------------------------
The gauges read the moment the hinge carries. For the part of the arm beyond
the hinge (motor mass ``m_a`` at ``l_a``, inertia ``J_a``), Newton-Euler gives
(:mod:`flexfmu.flight.rigid`) ``moment_i = l_a (f_i - m_a a_n,i) +- J_a alpha``, with
``a_n,i`` the specific force along the thrust axis at the motor. In hover
``a_n = g``, so a sensor balanced at zero moment reads the thrust *minus the
motor's weight*, ``f - m_a g`` (0.981 N of the 2.256 N hover thrust), times
the sensitivity. :func:`implied_thrust` adds ``m_a g`` back (a static, hover
calibration). In a manoeuvre the arm's inertial load also changes: a
collective thrust change accelerates the craft (``a_n`` grows with f1 + f2,
only ``1 - 2 m_a/m`` = 43 % of it reaches the hinges) and a thrust
difference spins it (the motor masses resist, about 4 % reaches them), so
the static calibration under-reads thrust changes by those factors.
"""
from __future__ import annotations

import numpy as np

from flexfmu.flight.params import FlexibleParams
from flexfmu.sensing import beam
from flexfmu.sensing.bridge import ReadoutParams, bridge_output
from flexfmu.sensing.gauge import gauge_resistance_change

#: StrainSensor FMU parameters that are SensorDesign fields (flexfmu.fmu.sensing_slaves)
_DESIGN_FIELDS = ("Ls", "Lc", "b", "d", "e", "E", "GF")


def _end(result):
    s = result.system
    p = s.components["trajectory"].parameters
    return p.get("x_end", 1.0), p.get("z_end", 1.0)


def converged(result, tol: float = 0.01, window: float = 1.0) -> bool:
    """True if, over the last ``window`` seconds, x and z stay within ``tol``
    [m] of the trajectory end and the attitude is quiet (|phi| < 0.05 rad)."""
    if result is None:
        return False
    t = result.time
    sel = t >= t[-1] - window
    xe, ze = _end(result)
    ex = np.abs(result["x"][sel] - xe).max()
    ez = np.abs(result["z"][sel] - ze).max()
    return bool(ex < tol and ez < tol and np.abs(result["phi"][sel]).max() < 0.05)


def convergence_reason(result, tol: float = 0.01, window: float = 1.0) -> str:
    """Why :func:`converged` is False, in one line: the worst errors over the last window,
    and what they mean (a steady offset or a swing; for the flexible airframe, the thrust its
    static hover needs against what the rigid-model controller commands)."""
    t = result.time
    sel = t >= t[-1] - window
    xe, ze = _end(result)
    ex = float(np.abs(result["x"][sel] - xe).max())
    ez = float(np.abs(result["z"][sel] - ze).max())
    ph = float(np.abs(result["phi"][sel]).max())
    text = (f"over the last {window:g} s of {t[-1]:g} s, |x - x_end| reaches {ex:.3g} m, "
            f"|z - z_end| {ez:.3g} m and |phi| {ph:.3g} rad (limits {tol:g} m, {tol:g} m, 0.05 rad)")
    why = _why(result, sel, xe, ze, tol)
    return f"{text}: {why}" if why else text


def _flexible_params(result) -> FlexibleParams | None:
    comp = result.system.components.get("airframe")
    if comp is None or "Flexible" not in str(comp.fmu):
        return None
    fields = FlexibleParams.__dataclass_fields__
    return FlexibleParams(**{k: float(v) for k, v in comp.parameters.items() if k in fields})


def _why(result, sel, xe, ze, tol) -> str:
    from flexfmu.errors import FlexError
    from flexfmu.flight.flexible import hover_equilibrium

    errs = {"x": result["x"][sel] - xe, "z": result["z"][sel] - ze}
    name, e = max(errs.items(), key=lambda kv: float(np.abs(kv[1]).max()))
    mean, swing = float(np.mean(e)), float(np.ptp(e))
    if not np.all(np.isfinite(e)):
        return "the flight diverged"
    if abs(mean) <= tol or swing > abs(mean):
        return f"{name} still swings by {swing:.3g} m over the window (an oscillation or a divergence)"
    why = f"{name} settles {mean:+.3g} m from its goal (a steady offset, not a swing)"
    p = _flexible_params(result)
    if p is None or name != "z":
        return why
    try:
        f, beta = hover_equilibrium(p)
    except FlexError:
        return why + f"; no static hover exists at K = {p.K:g} N m/rad"
    cmd = float(result["f1"][0] + result["f2"][0])
    return (why + f": at K = {p.K:g} N m/rad the static hover needs f1 + f2 = {2 * f:.4g} N with the "
            f"arms at {beta:.3g} rad, the controller (rigid model, PD without integral action) "
            f"commands {cmd:.4g} N at hover, and the {2 * f - cmd:.3g} N it lacks holds the craft low")


def rel_percent(a, ref):
    """Relative error of the thesis' plots: 100 (a - ref) / ref (ref != 0 here, 6.1)."""
    return 100.0 * (np.asarray(a) - np.asarray(ref)) / np.asarray(ref)


def summary(result, reference=None) -> dict:
    """Numbers of one flight and, if given, of it against a reference run."""
    r = result
    out = {
        "airframe": r.system.components["airframe"].fmu,
        "step": r.system.step,
        "stop": r.system.stop,
        "wall_time_s": round(r.wall_time, 3),
        "hover_thrust_sum_N": float(r["f1"][0] + r["f2"][0]),
        "max_abs_error_x_m": float(np.abs(r["x"] - r["x_ref"]).max()),
        "max_abs_error_z_m": float(np.abs(r["z"] - r["z_ref"]).max()),
        "final_error_x_m": float(r["x"][-1] - r["x_ref"][-1]),
        "final_error_z_m": float(r["z"][-1] - r["z_ref"][-1]),
        "max_abs_beta_rad": float(max(np.abs(r["beta1"]).max(), np.abs(r["beta2"]).max())),
        "converged": converged(r),
    }
    if not out["converged"]:
        out["not_converged_reason"] = convergence_reason(r)
    sensors = sensor_summary(r)
    if sensors:
        out["sensors"] = sensors
    if reference is not None:
        g = reference
        n = min(len(r.time), len(g.time))
        dx, dz = r["x"][:n] - g["x"][:n], r["z"][:n] - g["z"][:n]
        df1, df2 = r["f1"][:n] - g["f1"][:n], r["f2"][:n] - g["f2"][:n]
        out["reference_airframe"] = g.system.components["airframe"].fmu
        out["max_abs_position_diff_m"] = {"x": float(np.abs(dx).max()), "z": float(np.abs(dz).max())}
        out["max_abs_position_diff_percent"] = {
            "x": float(np.abs(rel_percent(r["x"][:n], g["x"][:n])).max()),
            "z": float(np.abs(rel_percent(r["z"][:n], g["z"][:n])).max())}
        out["max_abs_thrust_diff_N"] = {"f1": float(np.abs(df1).max()), "f2": float(np.abs(df2).max())}
        out["max_abs_thrust_diff_percent"] = {
            "f1": float(np.abs(rel_percent(r["f1"][:n], g["f1"][:n])).max()),
            "f2": float(np.abs(rel_percent(r["f2"][:n], g["f2"][:n])).max())}
    return out


def fit_thrust_map(result) -> dict:
    """Fit Eqs. 6.2-6.3 by least squares: F1 + F2 = a (b1 + b2) + b,
    F1 - F2 = c (b1 - b2) + d; returns {a, b, c, d}."""
    b1, b2, f1, f2 = (np.asarray(result[k]) for k in ("beta1", "beta2", "f1", "f2"))
    a, b = np.polyfit(b1 + b2, f1 + f2, 1)
    c, d = np.polyfit(b1 - b2, f1 - f2, 1)
    return {"a": float(a), "b": float(b), "c": float(c), "d": float(d)}


def apply_thrust_map(m: dict, beta1, beta2):
    """Eq. 6.5: thrusts from the two joint angles."""
    a, b, c, d = m["a"], m["b"], m["c"], m["d"]
    f1 = (a + c) / 2 * beta1 + (a - c) / 2 * beta2 + (b + d) / 2
    f2 = (a - c) / 2 * beta1 + (a + c) / 2 * beta2 + (b - d) / 2
    return f1, f2


def score_thrust_map(m: dict, result) -> dict:
    """Largest relative error [%] of Eq. 6.5 against the applied thrusts."""
    f1, f2 = apply_thrust_map(m, np.asarray(result["beta1"]), np.asarray(result["beta2"]))
    e1 = np.abs(rel_percent(f1, result["f1"])).max()
    e2 = np.abs(rel_percent(f2, result["f2"])).max()
    return {"max_error_percent_f1": float(e1), "max_error_percent_f2": float(e2),
            "max_error_percent": float(max(e1, e2))}


# ---------------------------------------------------------------- arm sensors

def _sensor_chain(system, arm: int):
    """(sensor instance, readout instance) of arm 1 or 2: the readout whose
    ``v_out`` is recorded as ``v<arm>`` and the sensor feeding its ``dr_top``."""
    src = system.record.get(f"v{arm}")
    if src is None:
        return None, None
    readout = src[0]
    sensor = next((s for d, dv, s, _ in system.connections if d == readout and dv == "dr_top"), None)
    return sensor, readout


def has_sensors(result) -> bool:
    """True if the flight recorded both arms' voltages (``v1``, ``v2``)."""
    return all(k in result.columns for k in ("v1", "v2", "v_bridge1", "v_bridge2"))


def sensor_calibration(system, arm: int = 1) -> dict:
    """Static calibration of one arm's sensor chain, from the system's parameters.

    ``sensitivity_V_per_N``: Eqs. 5.3/5.4 (linearised bridge, equal gauges),
    :func:`flexfmu.sensing.beam.sensitivity` at the readout's excitation, times its gain
    (design 2 at 5 V: 2.104 mV/N). ``bridge_slope_V_per_N``: the slope at zero
    load of the readout's own exact bridge (Table 4.5 base resistances, so
    4 R_t R_b/(R_t + R_b)^2 = 0.985 of the sensitivity), times the gain: what a
    bench calibration of this chain gives. Both per newton at the motor
    position (moment / lever arm). ``m_a``, ``g``: the motor mass and gravity
    of the airframe (for :func:`implied_thrust`).
    """
    sensor, readout = _sensor_chain(system, arm)
    if sensor is None:
        raise KeyError(f"{system.label}: no recorded v{arm} with a sensor feeding its readout")
    sp = system.components[sensor].parameters
    rp = system.components[readout].parameters
    design = beam.design("design2", **{k: float(sp[k]) for k in _DESIGN_FIELDS if k in sp})
    pot = float(rp.get("pot_setting", -1.0))
    ro = ReadoutParams(excitation=float(rp.get("excitation", 5.0)), gain=float(rp.get("gain", 1.0)),
                 r_top=float(rp.get("r_top", ReadoutParams.r_top)),
                 r_bottom=float(rp.get("r_bottom", ReadoutParams.r_bottom)),
                 pot_setting=pot if pot >= 0 else None, linearised=bool(rp.get("linearised", False)))
    spn = beam.strain_per_newton(design)
    dF = 1e-3                                           # [N] small signal: bridge nonlinearity ~1e-7
    top, bottom = gauge_resistance_change(np.array([0.0, spn * dF]), design.GF)
    v = bridge_output(top, bottom, ro)
    fp = FlexibleParams()
    ap = system.components["airframe"].parameters if "airframe" in system.components else {}
    return {"sensor": sensor, "readout": readout,
            "sensitivity_V_per_N": ro.gain * beam.sensitivity(design, ro.excitation),
            "bridge_slope_V_per_N": ro.gain * float(v[1] - v[0]) / dF,
            "lever_m": beam.lever_arm(design),
            "m_a": float(ap.get("m_a", fp.m_a)), "g": float(ap.get("g", fp.g))}


def implied_thrust(result, arm: int = 1, column: str = "v") -> np.ndarray:
    """Thrust [N] of one rotor as the arm's voltage implies it with the static
    calibration: ``v / bridge_slope + m_a g`` (module docstring: exact in hover,
    an under-read of thrust changes in a manoeuvre). ``column`` ``"v"`` uses
    the recorded ``v_out``, ``"v_bridge"`` the noiseless bridge output."""
    cal = sensor_calibration(result.system, arm)
    return np.asarray(result[f"{column}{arm}"]) / cal["bridge_slope_V_per_N"] + cal["m_a"] * cal["g"]


def hover_mask(result) -> np.ndarray:
    """Time points before the trajectory starts (the hover phase; at least the first one)."""
    t = np.asarray(result.time)
    p = result.system.components["trajectory"].parameters if "trajectory" in result.system.components else {}
    sel = t < float(p.get("t_start", 0.0))
    if not sel.any():
        sel[0] = True
    return sel


def sensor_summary(result) -> dict:
    """Per-arm voltage numbers of a flight with sensors (``{}`` without).

    Per arm: the hover values (means over the hover phase) of the recorded
    voltage, the bridge output, the rotor thrust and the thrust the voltage
    implies (:func:`implied_thrust`); max/min of both voltages over the flight;
    the recorded noise (rms of v_out - gain v_bridge).
    """
    if not has_sensors(result):
        return {}
    h = hover_mask(result)
    cal = sensor_calibration(result.system, 1)
    out = {"sensitivity_V_per_N": cal["sensitivity_V_per_N"],
           "bridge_slope_V_per_N": cal["bridge_slope_V_per_N"],
           "hover_until_s": float(result.time[h][-1])}
    for arm in (1, 2):
        c = sensor_calibration(result.system, arm)
        gain = float(result.system.components[c["readout"]].parameters.get("gain", 1.0))
        v, vb = np.asarray(result[f"v{arm}"]), np.asarray(result[f"v_bridge{arm}"])
        a = {"hover_v_out_V": float(v[h].mean()), "hover_v_bridge_V": float(vb[h].mean()),
             "max_v_out_V": float(v.max()), "min_v_out_V": float(v.min()),
             "max_v_bridge_V": float(vb.max()), "min_v_bridge_V": float(vb.min()),
             "noise_rms_V": float(np.std(v - gain * vb))}
        if f"f{arm}" in result.columns:
            a["hover_thrust_N"] = float(np.asarray(result[f"f{arm}"])[h].mean())
            a["hover_thrust_from_voltage_N"] = float(implied_thrust(result, arm)[h].mean())
        out[f"arm{arm}"] = a
    return out
