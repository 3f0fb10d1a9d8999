"""Thrust observer in flight: estimated vs true thrust on T1-T3 and T3 with rotor faults.

    python orchestration/thrust_observer.py --out out/thrust-observer [--stop 10] [--jobs 2]
    python orchestration/thrust_observer.py --budget --out out/thrust-observer-budget
    python orchestration/thrust_observer.py --budget --flight gust --out out/thrust-observer-budget-gust
    python orchestration/thrust_observer.py --seeds 3 --out out/thrust-observer-seeds

Flies ``traj1_observer``, ``traj2_observer``, ``traj3_observer`` (Imu + ThrustObserver at the
thesis' readout noise and the ICM-42688-P's) and T3 with a 15 % weak left rotor, with motor lag
(0.08 s), with ground effect at a take-off from 5 cm, and with all three at once (RotorsEffects). Per rotor: the rms
thrust error as a percentage of that rotor's thrust change (max - min) for the observer, the
static calibration (v / slope + m_a g) and the thesis' map (Eqs. 6.2-6.6 fitted on nominal T2
with its known thrust, on the joint angles the voltages give, and on the true noise-free ones as
in chapter 6); the observer's latency (cross-correlation peak); and, labelled apart, the
observer's error of the change from the hover before the manoeuvre (field notes). Two more rows,
labelled "validation, not used for tuning", are flights the observer's tuning (q_fdot, the IMM
rates: chosen on T2 and the T3 fault flights) never saw (:data:`flexfmu.analysis.observer.VALIDATION`):
the hover with gusts (``hover_gust_observer``, 6 s, unknown 1-cosine gusts, noise seeds 41-43) and T1
at those other noise seeds; for the gust flight also the error inside and outside the gust windows.
Writes ``thrust_observer.json``, ``report.md`` and ``<case>_thrust.png`` (estimated vs true thrust).

``--budget``: T2's observer error split by source and into bias, slow drift and white noise
(:func:`flexfmu.analysis.observer.error_budget`), for this observer (with its external-load states
d_x, d_z, d_m), the same IMM without them (``disturbance`` off) and the single random-walk
filter of before (:data:`flexfmu.analysis.observer.RANDOM_WALK_FILTER`), with the sensors' noise
densities in thrust units and the band each source's share implies; writes ``budget.json`` and
``budget.md``. With ``--flight gust`` the same for the hover with gusts, plus the error inside and
outside the gust windows and the hinge balance alone on the true signals
(:func:`flexfmu.analysis.observer.hinge_balance_error`).

``--seeds N``: T2 again with N other noise seeds (Imu 10 + k, readouts 20 + k and 30 + k,
k = 1..N): the observer's rms [% of the change] and latency per seed; writes ``seeds.md``.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

CASES = (("T1", 1, "nominal"), ("T2", 2, "nominal"), ("T3", 3, "nominal"),
         ("T3 weak rotor", 3, "weak"), ("T3 motor lag", 3, "lag"), ("T3 ground effect", 3, "ground"),
         ("T3 all three faults", 3, "all"))
#: validation rows (label, flexfmu.analysis.observer.VALIDATION name, None): not used for tuning
VALIDATION_CASES = (("validation, not used for tuning: hover with gusts", "gust", None),
                    ("validation, not used for tuning: T1, other noise seeds", "t1_seeds", None))
GOAL_PERCENT, GOAL_LATENCY = 5.0, 0.020


def system(case, stop):
    from flexfmu.analysis import observer
    _, traj, fault = case
    if isinstance(traj, str):
        return observer.validation_system(traj, stop=stop)
    return observer.flight_system(traj, fault, stop=stop)


def fly(case, stop):
    import flexfmu
    from flexfmu.analysis import flight_metrics as flight
    label = case[0]
    r = flexfmu.simulate(system(case, stop))
    cols = ("f1", "f2", "f1_hat", "f2_hat", "beta1", "beta2")
    data = {k: np.asarray(r[k]) for k in cols}
    data["static1"], data["static2"] = flight.implied_thrust(r, 1), flight.implied_thrust(r, 2)
    return label, np.asarray(r.time), data, r


def score(r, tmaps):
    from flexfmu.analysis import observer
    return observer.thrust_errors(r, tmaps[0], thrust_map_true=tmaps[1])


def fit_map(stop):
    from flexfmu.analysis import flight_metrics as flight
    from flexfmu.analysis import observer
    r = fly(CASES[1], stop)[3]
    return observer.fit_measured_thrust_map(r), flight.fit_thrust_map(r)


def run_case(args):
    case, stop, tmap = args
    from flexfmu.analysis import observer
    label, t, data, r = fly(case, stop)
    errs = score(r, tmap)
    if case[1] == "gust":
        errs["gust_split"] = observer.gust_split(r)
    return label, t, data, errs


def plot(label, t, d, path):
    from flexfmu.plotting import pyplot
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for i, a in zip((1, 2), ax):
        a.plot(t, d[f"f{i}"], "k", lw=1.5, label="true")
        a.plot(t, d[f"f{i}_hat"], "C0", lw=0.8, label="observer")
        a.plot(t, d[f"static{i}"], "C3", lw=0.8, alpha=0.7, label="static calibration")
        a.set_ylabel(f"f{i} [N]")
        a.legend(loc="best", fontsize=8)
    ax[0].set_title(f"{label}: estimated vs true thrust")
    ax[1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def budget(out: Path, stop: float, flight: str = "T2") -> None:
    import flexfmu
    from flexfmu.analysis import observer
    from flexfmu.sensing.thrust_observer import ThrustObserverParams
    s = observer.validation_system("gust", stop=stop) if flight == "gust" else observer.flight_system(2, stop=stop)
    s.record.update(observer.BUDGET_COLUMNS)
    r = flexfmu.simulate(s)
    par = {k: float(v) for k, v in s.components["observer"].parameters.items()}
    dens = observer.noise_densities(ThrustObserverParams(**par))
    rep = {"noise_densities": dens, "filters": {}}
    rows = []
    keys = ("total_rms_N", "total_mean_N", "total_slow_rms_N", "total_fast_rms_N", "deterministic_rms_N",
            "v1_noise_rms_N", "v2_noise_rms_N", "acc_x_noise_rms_N", "acc_z_noise_rms_N", "gyro_noise_rms_N")
    for name, p in (("IMM with external-load states (this observer)", ThrustObserverParams(**par)),
                    ("IMM without external-load states (before)", ThrustObserverParams(**{**par, "disturbance": False})),
                    ("random walk, no load states (before that)",
                     ThrustObserverParams(**{**par, **observer.RANDOM_WALK_FILTER, "disturbance": False}))):
        b = observer.error_budget(r, p)
        b["band_acc_z_Hz"] = [(x / dens["accelerometer_N_per_rtHz"]) ** 2 for x in b["acc_z_noise_rms_N"]]
        b["band_own_gauge_Hz"] = [(b["v1_noise_rms_N"][0] / dens["gauge_N_per_rtHz"]) ** 2,
                                  (b["v2_noise_rms_N"][1] / dens["gauge_N_per_rtHz"]) ** 2]
        rep["filters"][name] = b
        ch = b["thrust_change_N"]
        rows.append(f"| {name} | {100 * b['total_rms_N'][0] / ch[0]:.1f} / {100 * b['total_rms_N'][1] / ch[1]:.1f} | "
                    + " | ".join(f"{b[k][0] * 1e3:.3f} / {b[k][1] * 1e3:.3f}" for k in keys)
                    + f" | {b['band_acc_z_Hz'][0]:.1f} | {b['band_own_gauge_Hz'][0]:.1f} / {b['band_own_gauge_Hz'][1]:.1f} |")
    name = "hover with gusts (validation, not used for tuning)" if flight == "gust" else "T2"
    md = [f"{name}, rotor 1 / 2, all in mN except the first column (% of the thrust change) and the bands [Hz]",
          "", "| filter | rms [% of change] | total rms | mean (bias) | slow (0.5 s mean) | fast | noise-free inputs "
          "| v1 noise | v2 noise | acc_x noise | acc_z noise | gyro noise | band acc_z [Hz] | band own gauge [Hz] |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
          f"noise densities in thrust units: gauge {dens['gauge_N_per_rtHz'] * 1e3:.4f} mN/sqrt(Hz), "
          f"accelerometer on a rotor's mass share {dens['accelerometer_N_per_rtHz'] * 1e3:.4f} mN/sqrt(Hz); "
          "band = (share / density)^2"]
    if flight == "gust":
        split, hb = observer.gust_split(r), observer.hinge_balance_error(r)
        rep["gust_split"], rep["hinge_balance_true_signals_rms_N"] = split, hb
        md += ["", f"inside the gust windows (each gust to its end + 0.35 s, {100 * split['fraction_in_gusts']:.0f} % "
               "of the time) / outside, rms [mN]:", "",
               "| rotor | observer in gusts | observer outside | static in gusts | static outside | "
               "hinge balance alone, true signals | observer latency outside [ms] |", "|---|---|---|---|---|---|---|"]
        for i in (1, 2):
            a = split[f"rotor{i}"]
            md.append(f"| {i} | " + " | ".join(f"{a[k] * 1e3:.2f}" for k in (
                "observer_in_gusts_rms_N", "observer_outside_rms_N", "static_in_gusts_rms_N", "static_outside_rms_N"))
                + f" | {hb[i - 1] * 1e3:.2f} | {a['observer_latency_outside_s'] * 1e3:.0f} |")
    out.mkdir(parents=True, exist_ok=True)
    (out / "budget.json").write_text(json.dumps(rep, indent=2))
    (out / "budget.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


def seeds(out: Path, stop: float, n: int) -> None:
    import flexfmu
    from flexfmu.analysis import observer
    rows = []
    for k in range(1, n + 1):
        s = observer.flight_system(2, stop=stop)
        for comp, seed in (("imu", 10 + k), ("readout1", 20 + k), ("readout2", 30 + k)):
            s.set_parameter(comp, "seed", seed)
        e = observer.thrust_errors(flexfmu.simulate(s))
        rows.append(f"| {k} | " + " | ".join(f"{e[r]['observer_rms_percent']:.2f} | {e[r]['observer_latency_s'] * 1e3:.0f}"
                                            for r in ("rotor1", "rotor2")) + " |")
    md = ["| T2 seed set | rotor 1 rms [%] | latency [ms] | rotor 2 rms [%] | latency [ms] |",
          "|---|---|---|---|---|", *rows]
    out.mkdir(parents=True, exist_ok=True)
    (out / "seeds.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/thrust-observer"))
    ap.add_argument("--stop", type=float, default=10.0, help="flight duration [s]")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--budget", action="store_true", help="T2's error budget only (see above)")
    ap.add_argument("--flight", choices=("T2", "gust"), default="T2",
                    help="with --budget: T2 or the hover with gusts (validation flight)")
    ap.add_argument("--seeds", type=int, default=0, help="T2 with this many other noise seed sets only")
    a = ap.parse_args(argv)
    from flexfmu.fmu.build import build_all
    build_all()                                   # once, before the workers
    if a.budget:
        return budget(a.out, a.stop, a.flight)
    if a.seeds:
        return seeds(a.out, a.stop, a.seeds)
    a.out.mkdir(parents=True, exist_ok=True)
    # the thesis' map is fitted on nominal T2 (as in chapter6.py)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as ex:
        tmap = ex.submit(fit_map, a.stop).result()
    with ProcessPoolExecutor(a.jobs, mp_context=multiprocessing.get_context("spawn")) as ex:
        results = list(ex.map(run_case, [(c, a.stop, tmap) for c in CASES + VALIDATION_CASES]))
    report = {"thesis_map_measured_beta": tmap[0], "thesis_map_true_beta": tmap[1], "goal_rms_percent_of_change": GOAL_PERCENT,
              "goal_latency_s": GOAL_LATENCY, "cases": {}}
    rows = []
    for label, t, data, errs in results:
        report["cases"][label] = errs
        plot(label, t, data, a.out / f"{label.replace(' ', '_')}_thrust.png")
        for rot in ("rotor1", "rotor2"):
            e = errs[rot]
            rows.append(f"| {label} | {rot[-1]} | {e['thrust_change_N']:.3f} | {e['observer_rms_percent']:.2f} "
                        f"| {e['static_rms_percent']:.1f} | {e['thesis_map_rms_percent']:.1f} "
                        f"| {e['thesis_map_true_beta_rms_percent']:.1f} "
                        f"| {e['observer_latency_s'] * 1e3:.0f} "
                        f"| {e.get('observer_change_from_hover_rms_percent', float('nan')):.2f} |")
    def met(labels):
        return all(report["cases"][k][r]["observer_rms_percent"] <= GOAL_PERCENT
                   and report["cases"][k][r]["observer_latency_s"] < GOAL_LATENCY
                   for k in labels for r in ("rotor1", "rotor2"))
    ok, ok_val = met([c[0] for c in CASES]), met([c[0] for c in VALIDATION_CASES])
    report["goal_met"], report["goal_met_validation"] = ok, ok_val
    split = report["cases"][VALIDATION_CASES[0][0]]["gust_split"]
    gust_md = ["", "hover with gusts, rms [mN] inside the gust windows / outside "
               f"({100 * split['fraction_in_gusts']:.0f} % of the time inside): "
               + "; ".join(f"rotor {i}: observer {split[f'rotor{i}']['observer_in_gusts_rms_N'] * 1e3:.2f} / "
                           f"{split[f'rotor{i}']['observer_outside_rms_N'] * 1e3:.2f}, static "
                           f"{split[f'rotor{i}']['static_in_gusts_rms_N'] * 1e3:.2f} / "
                           f"{split[f'rotor{i}']['static_outside_rms_N'] * 1e3:.2f}" for i in (1, 2))]
    (a.out / "thrust_observer.json").write_text(json.dumps(report, indent=2))
    md = ["| flight | rotor | thrust change [N] | observer rms [%] | static calibration rms [%] "
          "| thesis map rms [%] | thesis map, noise-free beta [%] | observer latency [ms] "
          "| observer, change from hover, rms [%] |",
          "|---|---|---|---|---|---|---|---|---|", *rows,
          "", f"goal: observer rms <= {GOAL_PERCENT:g} % of the change, latency < {GOAL_LATENCY * 1e3:g} ms: "
          + ("met" if ok else "NOT met") + " on the tuning flights, "
          + ("met" if ok_val else "NOT met") + " on the validation flights", *gust_md]
    (a.out / "report.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
