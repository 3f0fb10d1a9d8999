"""Hysteresis compensation: the compensator ``flexfmu diagnose`` identifies from one
bench record, co-simulated (the HysteresisCompensator FMU) on records not used for the fit.

    python orchestration/hysteresis_compensation.py --out out/hysteresis-compensation

Bench (``flexfmu bench``: ForceProfile -> ClampedArm -> StrainSensorHysteresis -> Readout, 50 Hz
Keithley readout with its noise). The path:

1. ``flexfmu bench --profile sine --sensor hysteresis --seed 0`` writes the fit record
   (``OUT/records/fit_sine.csv`` + ``.toml``);
2. ``flexfmu diagnose`` on it names ``hysteresis`` and writes ``OUT/diagnosis/`` with
   ``compensator_parameters.json`` and ``compensator.toml`` (:mod:`flexfmu.diagnosis.compensator`:
   the analytic inverse of the diagnosis' own Prandtl-Ishlinskii fit);
3. the bench system with a HysteresisCompensator FMU on ``readout.v_out``, set from that file, is
   co-simulated for the sine (fit, seed 0) and the held-out period sweep (seed 1) and stair (seed 2,
   minor loops; scored on the levels settled 2 s after each step), at the readout's 50 Hz samples.

Without compensation the force is the linear least-squares calibration (through the origin) of
the fit record; with it, the compensator's output over its ``scale_out``. Reports the loop width
(:func:`flexfmu.sensing.characterise.loop_width`) and the rms force error, and writes
``hysteresis_compensation.json``, ``report.md`` and ``<record>_loop.png``. Then co-simulates T3
with hysteretic gauges on both arms (``systems/traj3_observer_hysteresis.toml``) with the
HysteresisCompensator FMUs set to the diagnosed plays between the Readouts and the ThrustObserver,
and without them (the observer on the Readouts).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

RECORDS = (("sine", 0, "fit"), ("sweep", 1, "held out"), ("stair", 2, "held out"))


SETTLE = 2.0   # [s] left out after each stair step: the arm rings down (21.3 Hz, zeta 0.017: tau 0.43 s)


def diagnose_compensator(out: Path) -> dict:
    """Steps 1-2 of the module docstring through the library: the compensator file's content."""
    import flexfmu
    from flexfmu.analysis.recorded_bench import record_bench
    diag = out / "diagnosis"
    csv, _, _ = record_bench(out / "records", "fit_sine", "sine", "hysteresis", seed=0)
    flexfmu.diagnose(csv, out=diag)
    result = json.loads((diag / "diagnosis.json").read_text())
    if "compensator" not in result:
        raise SystemExit(f"flexfmu diagnose named {result['cause']!r}, not hysteresis: no compensator")
    return {**json.loads((diag / result["compensator"]["file"]).read_text()),
            "diagnosed_cause": result["cause"], "diagnosed_parameters": result["parameters"]}


def bench_record(profile: str, seed: int, values: dict | None = None):
    """(time, force, voltage, compensated voltage) of a co-simulated bench record at the readout's
    50 Hz samples, a HysteresisCompensator FMU with the compensator file's ``values`` on the
    Readout (compensated voltage None without ``values``)."""
    from flexfmu.cosim import builders, master
    from flexfmu.diagnosis import compensator
    s = builders.bench(profile, "hysteresis", seed=seed)
    if values is not None:
        s = builders.build(s, components={"compensator": ("HysteresisCompensator",
                                                          compensator.fmu_parameters(values))},
                           connections=[("compensator", "v_in", "readout", "v_out")],
                           record={"compensated": ("compensator", "v_out")})
    r = master.simulate(s, record_every=20)
    t, F, v = (np.asarray(x) for x in (r.time, r["force"], r["voltage"]))
    return t, F, v, (np.asarray(r["compensated"]) if values is not None else None)


def settled(t, F, profile: str):
    """Samples at least SETTLE after the last change of the stair (all samples otherwise)."""
    if profile != "stair":
        return np.ones(t.size, bool)
    change = np.concatenate([[True], np.diff(F) != 0])
    t_last = np.maximum.accumulate(np.where(change, t, -np.inf))
    return t - t_last >= SETTLE


def flight_case(pi, k_lin):
    """T3 with hysteretic gauges on both arms, co-simulated with the HysteresisCompensator FMUs
    between the Readouts and the ThrustObserver and without them: the observer's rms thrust
    error [N] and [% of the change] per rotor (:func:`flexfmu.analysis.observer.thrust_errors`)."""
    import flexfmu
    from flexfmu.analysis import observer
    out = {}
    for name, comp in (("without", False), ("with", True)):
        e = observer.thrust_errors(flexfmu.simulate(observer.hysteresis_flight_system(comp, pi, k_lin)))
        for arm in (1, 2):
            a = e[f"rotor{arm}"]
            out[f"rotor{arm}_rms_N_{name}"] = a["observer_rms_N"]
            out[f"rotor{arm}_rms_percent_{name}"] = a["observer_rms_percent"]
            out[f"rotor{arm}_latency_s_{name}"] = a["observer_latency_s"]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/hysteresis-compensation"))
    a = ap.parse_args(argv)
    from flexfmu.sensing import characterise, hysteresis
    a.out.mkdir(parents=True, exist_ok=True)
    values = diagnose_compensator(a.out)
    pi = hysteresis.from_parameters(values)
    recs = {p: bench_record(p, s, values) for p, s, _ in RECORDS}
    _, F, v, _ = recs["sine"]
    k_lin = float(np.dot(F, v) / np.dot(F, F))                 # linear calibration [V/N]
    report = {"linear_calibration_V_per_N": k_lin, "compensator": values, "records": {}}
    from flexfmu.plotting import pyplot
    plt = pyplot()
    rows = []
    for prof, seed, role in RECORDS:
        t, F, v, vc = recs[prof]
        lin = v / k_lin
        comp = vc / values["scale_out"]
        keep = settled(t, F, prof)
        d = {"role": role, "samples": int(keep.sum())}
        for name, est in (("without", lin), ("with", comp)):
            d[f"loop_width_{name}_N"] = characterise.loop_width(F, est, keep=keep)
            d[f"rms_error_{name}_N"] = float(np.sqrt(np.mean((est - F)[keep] ** 2)))
        report["records"][prof] = d
        rows.append(f"| {prof} ({role}) | {d['loop_width_without_N']:.3f} | {d['loop_width_with_N']:.3f} "
                    f"| {d['rms_error_without_N']:.3f} | {d['rms_error_with_N']:.3f} |")
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.plot(F[keep], (lin - F)[keep], "C3.", ms=2, label="linear calibration")
        ax.plot(F[keep], (comp - F)[keep], "C0.", ms=2, label="PI inverse")
        ax.set_xlabel("applied force [N]"), ax.set_ylabel("force error [N]"), ax.set_title(f"{prof} ({role})")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(a.out / f"{prof}_loop.png", dpi=120)
        plt.close(fig)
    fl = flight_case(pi, values["scale_in"])
    report["flight_T3_hysteretic_gauges"] = fl
    (a.out / "hysteresis_compensation.json").write_text(json.dumps(report, indent=2))
    md = ["| bench record | loop width without [N] | with [N] | rms force error without [N] | with [N] |",
          "|---|---|---|---|---|", *rows, "",
          "T3 with hysteretic gauges on both arms (co-simulated, HysteresisCompensator FMUs between the "
          "Readouts and the ThrustObserver), observer rms thrust error [% of the change], rotor 1 / 2: "
          f"without compensation {fl['rotor1_rms_percent_without']:.2f} / {fl['rotor2_rms_percent_without']:.2f}, "
          f"with {fl['rotor1_rms_percent_with']:.2f} / {fl['rotor2_rms_percent_with']:.2f}"]
    (a.out / "report.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
