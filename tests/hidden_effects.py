"""Bench records with a known effect hidden in them, made by the bench co-simulation (issue 4 tests).

``record(tmp, cause, seed, profile, noise)`` runs ``orchestration/systems/bench.toml``
(ForceProfile -> ClampedArm -> StrainSensor* -> Readout FMUs, the fmpy master) with the variant
FMU or the parameter that carries the effect, at parameters drawn from a realistic range, and
writes the measurement (CSV + TOML, the measured-data format). It returns the path and the truth.
"""
from __future__ import annotations

import numpy as np

from flexfmu.cosim import master
from flexfmu.cosim.builders import bench as make_system
from flexfmu.sensing import measurement

NOISE_DB = -104.8          # thesis Fig. 5.11; "10x" is -84.8 dB
GF = -4.6741


def _pm(rng, lo, hi):
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))


def truth(cause: str, rng) -> tuple[str, dict, dict]:
    """(sensor variant, {instance.parameter: value}, the parameters diagnose should report)."""
    if cause == "none":
        return "linear", {}, {}
    if cause == "gain":
        g = 1.0 + _pm(rng, 0.03, 0.10)
        return "linear", {"sensor.GF": GF * g}, {"gain": g}
    if cause == "offset_drift":
        off, drift = _pm(rng, 1e-4, 1e-3), _pm(rng, 5e-6, 3e-5)
        return "linear", {"readout.offset": off, "readout.drift": drift}, {"offset": off, "drift": drift}
    if cause == "delay":
        d = float(rng.uniform(0.005, 0.05))
        return "linear", {"readout.delay": d}, {"delay": d}
    if cause == "nonlinearity":
        n2, n3 = _pm(rng, 0.03, 0.08), float(rng.uniform(-0.02, 0.02))
        return "linear", {"sensor.nonlinearity2": n2, "sensor.nonlinearity3": n3}, {"n2": n2}
    if cause == "hysteresis":
        f, s = float(rng.uniform(0.06, 0.2)), float(rng.uniform(0.1, 0.4))
        return "hysteresis", {"sensor.hysteresis_fraction": f, "sensor.hysteresis_span": s}, \
            {"fraction": f, "span": s}
    if cause == "creep":
        a, tau = float(rng.uniform(0.02, 0.08)), float(rng.uniform(1.0, 4.0))
        return "creep", {"sensor.creep_amplitude": a, "sensor.creep_tau": tau}, {"amplitude": a, "tau": tau}
    if cause == "resonance":
        f, dec = float(rng.uniform(4.0, 12.0)), float(rng.uniform(0.1, 0.4))
        return "linear", {"arm.f_d": f, "arm.log_decrement": dec}, {"f_d": f, "log_decrement": dec}
    raise ValueError(cause)


#: (length [s], generator step [s], sample rate [Hz]) per profile; the stair needs the 1 ms step
#: of flexfmu bench (a jump is timed to one generator step), smooth inputs do not (first-order hold)
#: the sweep plays one period of each length (10, 8, ..., 0.4 s: 32.57 s) instead of four
PROFILES = {"sine": (20.0, 5e-3, 200.0), "stair": (55.0, 1e-3, 200.0), "sweep": (32.6, 5e-3, 100.0)}


def record(tmp, cause: str, seed: int, profile: str = "sine", noise: float = 1.0, fmu_dir=None,
           sample_rate: float | None = None, stop: float | None = None):
    rng = np.random.default_rng(seed)
    variant, params, expected = truth(cause, rng)
    length, step, fs = PROFILES[profile]
    fs = sample_rate or fs
    s = make_system(profile, variant, seed=seed, stop=stop or length, step=min(step, 1.0 / fs),
                    sample_rate=fs)
    s.set_parameter("readout", "noise_db", NOISE_DB + 20.0 * np.log10(noise))
    if profile == "sweep":
        s.set_parameter("profile", "cycles", 1)
    for k, v in params.items():
        inst, var = k.split(".")
        s.set_parameter(inst, var, v)
    every = int(round(1.0 / (fs * s.step)))
    r = master.simulate(s, fmu_dir=fmu_dir, record_every=every)
    name = f"{cause}_{profile}_{seed}"
    path = measurement.write_bench(tmp, name, r.time, r["force"], r["voltage"],
                                   simulation={"cause": cause, "seed": seed, "noise_x": noise})
    return path, expected
