"""Analysis of flight results (thesis chapter 6).

* :func:`summary`: the numbers of 6.2 for one run and its rigid reference;
* :func:`converged`: did the flight settle at the target?
* :func:`fit_thrust_map` / :func:`score_thrust_map`: the empirical
  thrust-from-joint-angle map of Eqs. 6.2-6.6.
"""
from __future__ import annotations

import numpy as np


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
