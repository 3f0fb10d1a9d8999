"""Hysteresis compensation (issue 12.4): a Prandtl-Ishlinskii model fitted on one bench record,
its analytic inverse applied to the voltage of records not used for the fit.

    python orchestration/hysteresis_compensation.py --out out/hysteresis-compensation

Bench (``flexfmu bench``: ForceProfile -> ClampedArm -> StrainSensorHysteresis -> Readout, 50 Hz
Keithley readout with its noise): the fit record is the sine (seed 0); the held-out records are
the period sweep (seed 1) and the stair (seed 2, minor loops; scored on the levels settled 2 s after each step). The records are
taken at the readout's 50 Hz samples. Without compensation the force is
the linear least-squares calibration of the fit record; with it, the inverse PI model
(:func:`flexfmu.sensing.hysteresis.inverse`) of the PI fit (force -> voltage, NNLS). Reports the
loop width (:func:`flexfmu.sensing.characterise.loop_width`) and the rms force error, and writes
``hysteresis_compensation.json``, ``compensator_parameters.json`` (the fit as HysteresisCompensator
parameters), ``report.md`` and ``<record>_loop.png``. Then co-simulates T3 with hysteretic gauges on
both arms (``systems/traj3_observer_hysteresis.toml``) with the HysteresisCompensator FMUs set to this
fit between the Readouts and the ThrustObserver, and without them (the observer on the Readouts).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

RECORDS = (("sine", 0, "fit"), ("sweep", 1, "held out"), ("stair", 2, "held out"))


SETTLE = 2.0   # [s] left out after each stair step: the arm rings down (21.3 Hz, zeta 0.017: tau 0.43 s)


def bench_record(profile: str, seed: int):
    """(time, force, voltage) of a simulated bench record at the readout's 50 Hz samples."""
    from flexfmu.commands.bench import make_system
    from flexfmu.cosim import master
    r = master.simulate(make_system(profile, "hysteresis", seed=seed))
    t, F, v = (np.asarray(x) for x in (r.time, r["force"], r["voltage"]))
    take = np.floor(t * 50.0 + 1e-9) != np.floor(np.concatenate([[-1.0], t[:-1]]) * 50.0 + 1e-9)
    return t[take], F[take], v[take]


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
    ap.add_argument("--thresholds", type=int, default=10, help="number of plays of the fit")
    a = ap.parse_args(argv)
    from flexfmu.sensing import characterise, hysteresis
    a.out.mkdir(parents=True, exist_ok=True)
    recs = {p: bench_record(p, s) for p, s, _ in RECORDS}
    _, F, v = recs["sine"]
    k_lin = float(np.dot(F, v) / np.dot(F, F))                 # linear calibration [V/N]
    pi = hysteresis.fit(F, v / k_lin, n=a.thresholds)         # force -> reading [N], NNLS
    inv = hysteresis.inverse(pi)
    report = {"linear_calibration_V_per_N": k_lin, "pi_thresholds_N": list(pi.thresholds),
              "pi_weights": list(pi.weights), "records": {}}
    # the fit as HysteresisCompensator FMU parameters (systems/traj3_observer_hysteresis.toml)
    (a.out / "compensator_parameters.json").write_text(json.dumps(
        {**hysteresis.to_parameters(pi), "scale_in": k_lin}, indent=2))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = []
    for prof, seed, role in RECORDS:
        t, F, v = recs[prof]
        lin = v / k_lin
        comp = hysteresis.simulate(inv, lin)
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
    fl = flight_case(pi, k_lin)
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
