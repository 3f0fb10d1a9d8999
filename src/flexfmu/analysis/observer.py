"""Thrust observer and thrust feedback in flight.

* :func:`flight_system`: a shipped ``traj<n>_observer`` system with a rotor fault
  (:data:`FAULTS`) and, optionally, the ControllerThrustFeedback closing the loop on the
  observer's ``f1_hat``, ``f2_hat``;
* :func:`thrust_errors`: per rotor, the rms error of an estimate as a percentage of that
  rotor's thrust change (max - min) in the manoeuvre, for the observer, the static
  calibration (:func:`flexfmu.analysis.flight_metrics.implied_thrust`) and the thesis' empirical map
  (Eqs. 6.2-6.6 fitted on a flight with known thrust, :func:`fit_measured_thrust_map`), and the observer's
  latency (:func:`latency`);
* :func:`position_error`: peak and rms distance to the reference;
* :func:`validation_system`: flights NOT used for the observer's tuning (:data:`VALIDATION`: the
  hover with gusts, T1 at other noise seeds), and :func:`gust_split`, :func:`hinge_balance_error`
  to say what the gust flight's error is made of.
"""
from __future__ import annotations

import numpy as np

from flexfmu.analysis.flight_metrics import (
    apply_thrust_map,
    fit_thrust_map,
    hover_mask,
    implied_thrust,
    sensor_calibration,
)
from flexfmu.cosim import builders
from flexfmu.cosim.builders import FAULTS, VALIDATION, VALIDATION_SEEDS  # noqa: F401 (their home)
from flexfmu.flight.params import K_MEASURED


def flight_system(traj: int = 3, fault: str = "nominal", feedback: bool = False, stop: float | None = None,
                  gains: dict | None = None):
    """:func:`flexfmu.cosim.builders.observer_flight`."""
    return builders.observer_flight(traj, fault, feedback, stop, gains)


def validation_system(name: str, stop: float | None = None):
    """:func:`flexfmu.cosim.builders.observer_validation`."""
    return builders.observer_validation(name, stop)


def gust_split(result, gusts=None, after: float = 0.35, settle: float = 0.05) -> dict:
    """Per rotor: rms error [N] of the observer and of the static calibration inside the gust
    windows (each gust's ``t0`` to its end + ``after`` [s], the controller's response) and
    outside them, the observer's latency [s] on the samples outside (joined), and the fraction of
    the time inside. ``gusts``: default
    :data:`flexfmu.flight.gust.HOVER_GUSTS`."""
    from flexfmu.flight.gust import HOVER_GUSTS
    t = np.asarray(result.time)
    sel = t >= t[0] + settle
    win = np.zeros_like(sel)
    for g in gusts or HOVER_GUSTS:
        win |= (t >= g.t0) & (t <= g.t0 + g.duration + after)
    out = {"fraction_in_gusts": float(win[sel].mean())}
    for arm in (1, 2):
        f = np.asarray(result[f"f{arm}"])
        a = {}
        for k, v in (("observer", np.asarray(result[f"f{arm}_hat"])), ("static", implied_thrust(result, arm))):
            for where, m in (("in_gusts", win & sel), ("outside", ~win & sel)):
                a[f"{k}_{where}_rms_N"] = float(np.sqrt(np.mean((v[m] - f[m]) ** 2)))
        m = ~win & sel
        a["observer_latency_outside_s"] = latency(f[m], np.asarray(result[f"f{arm}_hat"])[m], float(t[1] - t[0]))
        out[f"rotor{arm}"] = a
    return out


def hinge_balance_error(result, settle: float = 0.05) -> list:
    """Per rotor: rms error [N] of the hinge balance alone
    (:func:`flexfmu.sensing.thrust_observer.hinge_thrust`) on the true, noise-free signals of a
    flight recorded with :data:`BUDGET_COLUMNS` (moment, beta and its second difference, omega,
    omega', the exact specific force at the body centre). The balance holds whatever pushes the
    body (a gust included): what it misses is the best an observer built on it could do."""
    from flexfmu.sensing.imu import specific_force
    from flexfmu.sensing.thrust_observer import ThrustObserverParams, hinge_thrust
    p = ThrustObserverParams()
    t = np.asarray(result.time)
    h = float(t[1] - t[0])
    sel = t >= t[0] + settle
    acc_x, acc_z = specific_force(result["phi"], result["omega"], result["ax_body"], result["az_body"],
                                  result["omega_dot_body"], 0.0, 0.0, p.g)
    out = []
    for arm in (1, 2):
        b = np.asarray(result[f"beta{arm}"])
        f = hinge_thrust(np.asarray(result[f"moment{arm}"]), b, np.gradient(np.gradient(b, h), h),
                         np.asarray(result["omega"]), np.asarray(result["omega_dot_body"]), acc_x, acc_z, arm, p)
        out.append(float(np.sqrt(np.mean((f - np.asarray(result[f"f{arm}"]))[sel] ** 2))))
    return out


def hysteresis_flight_system(compensate: bool = True, pi=None, k_lin: float | None = None,
                             stop: float | None = None):
    """:func:`flexfmu.cosim.builders.observer_hysteresis_flight`."""
    return builders.observer_hysteresis_flight(compensate, pi, k_lin, stop)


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
    case) the thesis' map; the observer's latency [s]; and the observer's rms error of the change
    from the hover before the manoeuvre (``observer_change_from_hover_rms_percent``, both means
    over the hover removed). The first ``settle`` seconds (the filter's start) are left out."""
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
        # scored as changes from the hover before the manoeuvre (field notes: the absolute
        # value carries the sensitivity convention's offset; this does not)
        hov = hover_mask(result) & sel
        if hov.any():
            ob = est["observer"]
            d = (ob[sel] - ob[hov].mean()) - (f[sel] - f[hov].mean())
            a["observer_change_from_hover_rms_percent"] = float(100.0 * np.sqrt(np.mean(d ** 2)) / change)
        out[f"rotor{arm}"] = a
    return out


def position_error(result) -> dict:
    """Peak and rms distance [m] of the body centre to the reference."""
    e = np.hypot(np.asarray(result["x"]) - np.asarray(result["x_ref"]),
                 np.asarray(result["z"]) - np.asarray(result["z_ref"]))
    return {"peak_m": float(e.max()), "rms_m": float(np.sqrt(np.mean(e ** 2)))}


#: the observer of before (one random-walk thrust model, q_f = 0.01 N2/s, q_model = 1e-4): the
#: IMM with both modes set to it and no thrust rate (reproduces its T2 rms 27.9 / 26.7 %)
RANDOM_WALK_FILTER = {"q_f": 0.01, "q_f_fast": 0.01, "q_fdot": 1e-12, "q_fdot_fast": 1e-12,
                      "sigma_f0": 0.0, "sigma_fdot0": 0.0, "q_model": 1e-4}


def noise_densities(p=None) -> dict:
    """One-sided noise densities [N/sqrt(Hz)] of the thrust as each sensor reads it alone: a
    gauge (``v_noise_rms`` per sample at ``imu_rate``, through the sensitivity at the lever and
    the hinge balance's 1 / l_a) and the accelerometer on a rotor's share of the mass,
    (m_b + 2 m_a) / 2. rms through a band B [Hz]: density sqrt(B)."""
    from flexfmu.sensing.thrust_observer import ThrustObserverParams
    p = p or ThrustObserverParams()
    gauge = p.v_noise_rms / np.sqrt(p.imu_rate / 2) / p.sensitivity * p.lever / p.l_a
    return {"gauge_N_per_rtHz": float(gauge),
            "accelerometer_N_per_rtHz": float(p.acc_noise_density * (p.m_b + 2 * p.m_a) / 2)}


#: the airframe outputs :func:`error_budget` needs besides a flight system's record
BUDGET_COLUMNS = {"ax_body": ("airframe", "ax"), "az_body": ("airframe", "az"),
                  "omega_dot_body": ("airframe", "omega_dot")}


def error_budget(result, p=None, settle: float = 0.05, window: float = 0.5) -> dict:
    """What the observer's thrust error is made of, on a flight recorded with
    :data:`BUDGET_COLUMNS` (the observer is linear in its inputs about the hover, so the error
    splits exactly by re-running it offline, :func:`flexfmu.sensing.thrust_observer.observe`):

    * ``deterministic``: on noise-free inputs (the ideal bridge ``v_bridge``, the Imu's exact
      kinematics plus its offsets as the observer subtracts them): model, linearisation and
      bridge-convention error and lag;
    * one entry per noisy input (``v1``, ``v2``, ``acc_x``, ``acc_z``, ``gyro``): that input's
      noise alone through the filter;
    * ``total``, split into its mean (a bias), a slow part (``window`` [s] moving mean) and the
      fast rest (white noise through the filter's band).

    Per rotor: rms [N] (and mean [N] for ``total``). ``p``: the observer's parameters (default:
    the system's)."""
    from flexfmu.sensing.imu import ImuParams, specific_force
    from flexfmu.sensing.thrust_observer import ThrustObserverParams, observe
    s = result.system
    if p is None:
        p = ThrustObserverParams(**{k: float(v) for k, v in s.components["observer"].parameters.items()})
    ip = s.components["imu"].parameters
    imu = ImuParams(**{k: float(v) for k, v in ip.items() if k not in ("seed", "ideal")})
    t = np.asarray(result.time)
    h = float(t[1] - t[0])
    sel = t >= t[0] + settle
    acc_x, acc_z = specific_force(result["phi"], result["omega"], result["ax_body"], result["az_body"],
                                  result["omega_dot_body"], imu.r_x, imu.r_z, imu.g)
    clean = {"v1": np.asarray(result["v_bridge1"]), "v2": np.asarray(result["v_bridge2"]),
             "acc_x": acc_x + imu.acc_bias_x, "acc_z": acc_z + imu.acc_bias_z,
             "gyro": np.asarray(result["omega"]) + imu.gyro_bias}
    noisy = {k: np.asarray(result[k]) for k in clean}
    F = np.array([result["f1"], result["f2"]])

    def run(inp):
        return np.array(observe(*(inp[k] for k in ("v1", "v2", "acc_x", "acc_z", "gyro")), h, p)[:2])

    def rms(e):
        return [float(np.sqrt(np.mean(x[sel] ** 2))) for x in e]

    base = run(clean)
    out = {"deterministic_rms_N": rms(base - F)}
    for k in clean:
        out[f"{k}_noise_rms_N"] = rms(run({**clean, k: noisy[k]}) - base)
    e = run(noisy) - F
    n = max(1, int(round(window / h)))
    mean = [float(x[sel].mean()) for x in e]
    slow = [np.convolve(x[sel] - m, np.ones(n) / n, mode="same") for x, m in zip(e, mean)]
    out["total_rms_N"] = rms(e)
    out["total_mean_N"] = mean
    out["total_slow_rms_N"] = [float(np.sqrt(np.mean(x ** 2))) for x in slow]
    out["total_fast_rms_N"] = [float(np.sqrt(np.mean((x[sel] - m - sl) ** 2)))
                               for x, m, sl in zip(e, mean, slow)]
    out["thrust_change_N"] = [float(np.ptp(x[sel])) for x in F]
    return out
