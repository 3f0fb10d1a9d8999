"""Thrust observer and thrust feedback in flight (issue 12 items 3 and 5).

* :func:`flight_system`: a shipped ``traj<n>_observer`` system with a rotor fault
  (:data:`FAULTS`) and, optionally, the ControllerThrustFeedback closing the loop on the
  observer's ``f1_hat``, ``f2_hat``;
* :func:`thrust_errors`: per rotor, the rms error of an estimate as a percentage of that
  rotor's thrust change (max - min) in the manoeuvre, for the observer, the static
  calibration (:func:`flexfmu.analysis.flight.implied_thrust`) and the thesis' empirical map
  (Eqs. 6.2-6.6 fitted on a flight with known thrust, :func:`fit_measured_thrust_map`), and the observer's
  latency (:func:`latency`);
* :func:`position_error`: peak and rms distance to the reference.
"""
from __future__ import annotations

import numpy as np

from flexfmu.analysis.flight import (
    apply_thrust_map,
    fit_thrust_map,
    implied_thrust,
    sensor_calibration,
)
from flexfmu.cosim import loader
from flexfmu.flight.params import K_MEASURED
from flexfmu.flight.rotor_effects import R_THESIS, TAU_M_THESIS

#: fault name -> (RotorsEffects parameters, take-off start height [m] or None)
FAULTS = {
    "nominal": ({}, None),
    "weak": ({"k1": 0.85}, None),                        # left propeller 15 % weak
    "lag": ({"tau_m": TAU_M_THESIS}, None),              # motor lag 0.08 s (thesis 5.3)
    "ground": ({"R": R_THESIS}, 0.05),                   # ground effect, take-off from z = 5 cm
    # all three at once (issue 12.3: "motor lag, a 15 % weak rotor and ground effect at take-off")
    "all": ({"k1": 0.85, "tau_m": TAU_M_THESIS, "R": R_THESIS}, 0.05),
}


def flight_system(traj: int = 3, fault: str = "nominal", feedback: bool = False, stop: float | None = None,
                  gains: dict | None = None):
    """``traj<traj>_observer`` with ``fault`` (RotorsEffects; "nominal" keeps Rotors) and,
    with ``feedback``, the ControllerThrustFeedback fed by the observer (``gains``: its
    ``k_p``, ``k_i``, ``i_max``). "ground" starts the craft and the trajectory at 5 cm."""
    params, z_ground = FAULTS[fault]
    s = loader.load(f"traj{traj}_observer")
    if stop is not None:
        s.stop = float(stop)
    if fault != "nominal":
        s.set_fmu("rotors", "RotorsEffects")
        for k, v in params.items():
            s.set_parameter("rotors", k, v)
    if z_ground is not None:
        s.set_parameter("trajectory", "z_start", z_ground)
        s.set_parameter("airframe", "z0", z_ground)
    if feedback:
        s.set_fmu("controller", "ControllerThrustFeedback")
        s.connections.append(("controller", "f1_hat", "observer", "f1_hat"))
        s.connections.append(("controller", "f2_hat", "observer", "f2_hat"))
        for k, v in (gains or {}).items():
            s.set_parameter("controller", k, v)
    return s


def hysteresis_flight_system(compensate: bool = True, pi=None, k_lin: float | None = None,
                             stop: float | None = None):
    """``traj3_observer_hysteresis``: T3 with hysteretic gauges on both arms and a
    HysteresisCompensator FMU between each Readout and the ThrustObserver (issue 12.4). ``pi``
    (a :class:`flexfmu.sensing.hysteresis.PrandtlIshlinskii` fit, force -> reading [N]) and
    ``k_lin`` [V/N] replace the shipped fit; without ``compensate`` the observer reads the
    Readouts directly (the compensators stay in, unconnected to the observer)."""
    from flexfmu.sensing import hysteresis
    s = loader.load("traj3_observer_hysteresis")
    if stop is not None:
        s.stop = float(stop)
    if pi is not None or k_lin is not None:
        for c in ("compensator1", "compensator2"):
            par = s.components[c].parameters
            keep = {"scale_in": k_lin if k_lin is not None else par["scale_in"], "scale_out": par["scale_out"]}
            fit = pi if pi is not None else hysteresis.from_parameters(par)
            par.clear()
            for k, v in {**hysteresis.to_parameters(fit), **keep}.items():
                s.set_parameter(c, k, v)
    if not compensate:
        s.connections = [(d, dv, f"readout{src[-1]}", "v_out") if d == "observer" and src.startswith("compensator")
                         else (d, dv, src, sv) for d, dv, src, sv in s.connections]
    return s


def measured_beta(result, arm: int) -> np.ndarray:
    """Joint angle [rad] as the arm's voltage gives it in flight: moment / K with the moment
    from the static calibration (``v / slope * lever``); the input of the thesis' map here."""
    cal = sensor_calibration(result.system, arm)
    K = float(result.system.components["airframe"].parameters.get("K", K_MEASURED))
    return np.asarray(result[f"v{arm}"]) / cal["bridge_slope_V_per_N"] * cal["lever_m"] / K


def fit_measured_thrust_map(result) -> dict:
    """Eqs. 6.2-6.3 fitted on a flight with known thrust, from the measured joint angles."""
    return fit_thrust_map({"beta1": measured_beta(result, 1), "beta2": measured_beta(result, 2),
                           "f1": result["f1"], "f2": result["f2"]})


def latency(truth, estimate, h: float, max_lag: float = 0.1) -> float:
    """Lag [s] of ``estimate`` behind ``truth``: the peak over 0..max_lag (grid of step ``h``)
    of their normalised cross-correlation, each overlap's means removed (Pearson's r), which
    stays sharp for the slow, smooth thrusts of a manoeuvre."""
    a, b = np.asarray(truth, float), np.asarray(estimate, float)
    n = len(a)
    best, best_k = -np.inf, 0
    for k in range(min(int(round(max_lag / h)), n - 3) + 1):
        r = np.corrcoef(a[:n - k], b[k:])[0, 1]
        if r > best:
            best, best_k = r, k
    return best_k * h


def thrust_errors(result, thrust_map: dict | None = None, settle: float = 0.05,
                  thrust_map_true: dict | None = None) -> dict:
    """Per rotor: thrust change (max - min) [N]; rms errors [N] and [% of the change] of the
    observer, the static calibration and (given ``thrust_map``, Eq. 6.5 on the measured joint
    angles, :func:`measured_beta`; ``thrust_map_true`` on the true ones, chapter 6's noise-free
    case) the thesis' map; the observer's latency [s]. The first ``settle`` seconds (the filter's
    start) are left out."""
    t = np.asarray(result.time)
    sel = t >= t[0] + settle
    h = float(t[1] - t[0])
    out = {}
    fmap = (apply_thrust_map(thrust_map, measured_beta(result, 1), measured_beta(result, 2))
            if thrust_map else None)
    ftrue = (apply_thrust_map(thrust_map_true, np.asarray(result["beta1"]), np.asarray(result["beta2"]))
             if thrust_map_true else None)
    for arm in (1, 2):
        f = np.asarray(result[f"f{arm}"])
        change = float(f[sel].max() - f[sel].min())
        est = {"observer": np.asarray(result[f"f{arm}_hat"]), "static": implied_thrust(result, arm)}
        if fmap is not None:
            est["thesis_map"] = fmap[arm - 1]
        if ftrue is not None:
            est["thesis_map_true_beta"] = ftrue[arm - 1]
        a = {"thrust_change_N": change}
        for k, v in est.items():
            rms = float(np.sqrt(np.mean((v[sel] - f[sel]) ** 2)))
            a[f"{k}_rms_N"] = rms
            a[f"{k}_rms_percent"] = 100.0 * rms / change
        a["observer_latency_s"] = latency(f[sel], est["observer"][sel], h)
        out[f"rotor{arm}"] = a
    return out


def position_error(result) -> dict:
    """Peak and rms distance [m] of the body centre to the reference."""
    e = np.hypot(np.asarray(result["x"]) - np.asarray(result["x_ref"]),
                 np.asarray(result["z"]) - np.asarray(result["z_ref"]))
    return {"peak_m": float(e.max()), "rms_m": float(np.sqrt(np.mean(e ** 2)))}
