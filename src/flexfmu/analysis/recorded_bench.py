"""Bench records made by the co-simulation (thesis 5.2): the simulated measurement that
``flexfmu bench`` writes, in the measured-data format (``shared/spec/measured-data.md``).

:func:`record_bench` builds the bench (:func:`flexfmu.cosim.builders.bench`), sets any known
effect (``sets``: {"instance.parameter": value}, e.g. ``readout.delay``, ``arm.f_d``), runs it on
the fmpy master at the readout's sample instants and writes ``DIR/NAME.csv`` (time, force,
voltage) and ``DIR/NAME.toml`` (setup "bench" plus a ``[simulation]`` table saying how it was
made).
"""
from __future__ import annotations

from pathlib import Path

from flexfmu.cosim import builders, master
from flexfmu.errors import FlexError
from flexfmu.sensing import bridge, measurement


def default_sample_rate(profile: str) -> float:
    """The readout's rate [Hz]: 50 (the Keithley), 1000 for an impulse (the 21.3 Hz ring-down)."""
    return 1000.0 if profile == "impulse" else 50.0


def simulate_bench(profile: str, sensor: str, seed: int = 0, stop: float | None = None, step: float = 1e-3,
                   sample_rate: float | None = None, excitation: float = 5.0, gain: float = 1.0,
                   sets: dict | None = None):
    """(system, result) of one bench run, recorded at the readout's sample instants."""
    rate = default_sample_rate(profile) if sample_rate is None else float(sample_rate)
    if rate * step > 1 + 1e-9:
        raise FlexError(f"--sample-rate {rate:g} Hz is above the communication rate "
                        f"1/--step = {1 / step:g} Hz; lower it or give a smaller --step")
    s = builders.bench(profile, sensor, seed, stop, step, rate, excitation, gain)
    for ref, value in (sets or {}).items():
        inst, dot, var = ref.partition(".")
        if not dot or inst not in s.components:
            raise FlexError(f"--set {ref!r}: use INSTANCE.PARAMETER=VALUE with an instance of "
                            f"{', '.join(s.components)}")
        s.set_parameter(inst, var, value)
    ratio = 1.0 / (rate * step)
    every = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-9 and ratio >= 1 else 1
    return s, master.simulate(s, record_every=every)


def record_bench(out_dir, name: str, profile: str = "sine", sensor: str = "linear", seed: int = 0,
                 stop: float | None = None, step: float = 1e-3, sample_rate: float | None = None,
                 excitation: float = 5.0, gain: float = 1.0, sets: dict | None = None):
    """Fly the bench and write ``out_dir/name.csv`` + ``.toml``; returns (CSV path, system, result)."""
    rate = default_sample_rate(profile) if sample_rate is None else float(sample_rate)
    s, r = simulate_bench(profile, sensor, seed, stop, step, rate, excitation, gain, sets)
    sim = {"system": "orchestration/systems/bench.toml", "profile": profile, "sensor": sensor,
           "sensor_fmu": builders.SENSOR_FMUS[sensor], "seed": seed, "step": step, "stop": s.stop,
           "sample_rate": rate, **{f"set_{k}": v for k, v in (sets or {}).items()}}
    ro = bridge.ReadoutParams()
    path = measurement.write_bench(Path(out_dir), name, r.time, r["force"], r["voltage"], excitation, gain,
                                   simulation=sim, readout={"r_top": ro.r_top, "r_bottom": ro.r_bottom})
    return path, s, r
