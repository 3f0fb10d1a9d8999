"""``flexfmu.diagnose``: a record in, the diagnosis out; the one entry point of the command
line and of Python scripts, and the one place that picks the diagnosis by the record's kind
(:func:`kind_of`):

* ``bench`` - :mod:`flexfmu.diagnosis.bench` (clamped-arm bench records, thesis 5.2);
* ``rotor`` - :mod:`flexfmu.diagnosis.rotor.table` (static thrust-stand tables, 5.3);
* ``rotor_series`` - :mod:`flexfmu.diagnosis.rotor.series` (rotor step responses);
* ``flight`` - :mod:`flexfmu.diagnosis.flights.rule` (recorded flights).

All of them choose the cause with the shared rule of :mod:`flexfmu.diagnosis.selection` and
write their report through :mod:`flexfmu.diagnosis.report`. :func:`run_diagnosis` is the
output pipeline of the bench and rotor kinds: their baseline and extended system files, run
through the FMUs on the fmpy master, ``baseline.csv``, ``extended.csv``, ``diagnosis.json``,
the plots and ``report.md`` (and, bench, the hysteresis compensator).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flexfmu.diagnosis.result import Diagnosis, jsonable
from flexfmu.errors import FlexError
from flexfmu.outdir import check_target, output_dir
from flexfmu.sensing.measurement import check_signals
from flexfmu.sensing.records import read

KINDS = ("bench", "rotor", "rotor_series", "flight")


def kind_of(m) -> str:
    """The record's kind (one of :data:`KINDS`) from its setup (and, rotor, its time stamps)."""
    if m.setup == "flight":
        return "flight"
    if m.setup == "rotor":
        from flexfmu.diagnosis.rotor import series
        return "rotor_series" if series.is_time_series(m) else "rotor"
    if m.setup == "bench":
        return "bench"
    raise FlexError(f"{m.rig_path}: setup {m.setup!r} cannot be diagnosed (bench, rotor or flight)")


def _module(kind: str):
    if kind == "bench":
        from flexfmu.diagnosis.bench import rule
        return rule
    if kind == "rotor":
        from flexfmu.diagnosis.rotor import table
        return table
    if kind == "rotor_series":
        from flexfmu.diagnosis.rotor import series
        return series
    from flexfmu.diagnosis.flights import rule as flight
    return flight


def fit(m, progress=None):
    """The diagnosis of record ``m`` by its kind, vectorised models only (nothing written)."""
    kind = kind_of(m)
    if kind == "flight":
        return _module(kind).diagnose_flight(m, progress=progress)
    check_signals(m)                         # a dead sensor, no excitation, a unit mistake: one line
    if kind == "bench":
        return _module(kind).diagnose(m, progress=progress)
    if kind == "rotor":
        return _module(kind).diagnose_rotor(m, progress=progress)
    return _module(kind).diagnose_rotor_series(m, progress=progress)


def diagnose(measurement, out: str | Path | None = None, rig: str | Path | None = None,
             plots: bool = True, progress=None, fmu_dir: Path | None = None):
    """Diagnose ``measurement`` (a record, or a CSV path with ``rig`` its rig file).

    With ``out``, the baseline and extended models are run (bench and rotor: through the
    FMUs) and every output (``diagnosis.json``, CSVs, system files, report, plots) is
    written there; the returned dict is ``diagnosis.json``. Without ``out``, only the
    fits run (nothing written) and the dict has the cause, gains and parameters."""
    m = measurement if not isinstance(measurement, (str, Path)) else read(measurement, rig)
    if kind_of(m) == "flight":
        from flexfmu.diagnosis.flights.rule import diagnose_flight, run_flight_diagnosis
        if out is None:
            return diagnose_flight(m, progress=progress).as_json()
        return run_flight_diagnosis(m, Path(out), plots=plots, progress=progress)
    if out is None:
        return fit(m, progress).as_json()
    check_target(Path(out))
    _, result = run_diagnosis(m, Path(out), fmu_dir=fmu_dir, plots=plots, progress=progress,
                              diagnosis=fit(m, progress))
    return result


def run_diagnosis(m, out: Path, fmu_dir: Path | None = None, plots: bool = True,
                  progress=None, diagnosis: Diagnosis | None = None) -> tuple[Diagnosis, dict]:
    """Diagnose (bench or rotor), run baseline and extended system through the FMUs, write
    everything into ``out``.

    Nothing is written to ``out`` if anything fails (the files are made in a
    temporary folder beside it and moved at the end).
    """
    from flexfmu.diagnosis import replay

    check_target(Path(out))                  # refuse a bad --out before the long work
    d = diagnosis if diagnosis is not None else fit(m, progress=progress)
    m = d.measurement                        # decimated if the record was long and fast
    kind = kind_of(m)
    if kind == "flight":
        raise FlexError(f"{m.csv_path}: a recorded flight is written by flexfmu.diagnose(record, out)")
    with output_dir(out, "diagnose") as tmp:
        name = m.output_name
        # both rotor kinds replay through the rotor system files
        sb, se = _module("bench" if kind == "bench" else "rotor").write_systems(d, tmp)

        def stage(label):
            return (lambda f: progress(label, f)) if progress else None

        fb = replay.run(sb, d.grid, name, fmu_dir, progress=stage("co-simulating the baseline"))
        fe = replay.run(se, d.grid, name, fmu_dir, progress=stage("co-simulating the extension"))
        for fn, v in (("baseline.csv", fb), ("extended.csv", fe)):
            np.savetxt(tmp / fn, np.column_stack([m.t, v]), delimiter=",", header=f"time,{name}",
                       comments="", fmt="%.12g")
        # the co-simulation is the result; the vectorised fit must agree with it
        scale = max(float(np.ptp(m.y)), 1e-300)
        dev = max(float(np.max(np.abs(fb - d.baseline_pred))), float(np.max(np.abs(fe - d.extended_pred))))
        d.baseline_pred, d.extended_pred = fb, fe
        result = d.as_json()
        result["fmu_vs_vectorised_max_relative"] = dev / scale
        if plots:
            from flexfmu.diagnosis import report
            from flexfmu.diagnosis.residuals import diagnostics
            diag = diagnostics(m.t, m.u, m.y, fb, noise_rms=d.noise, y_ext=fe)
            result["diagnostics"] = jsonable(diag)
            units = {"force": "N", "voltage": "V", "speed": "rad/s", "thrust": "N"}
            pngs = report.plot_residuals(m.t, m.u, m.y, fb, fe, tmp, f"{m.input_name} [{units[m.input_name]}]",
                                         f"{name} [{units[name]}]", diag)
            if m.setup == "rotor":
                pngs.insert(0, report.plot_rotor_curve(m.u, m.y, fb, fe, d.heldout_mask, tmp, d.cause,
                                                       excluded=d.excluded))
            report.write_report(tmp / "report.md", result, diag, pngs, m.name)
        if kind == "bench":                  # the hysteresis compensator, if named
            from flexfmu.diagnosis import compensator
            comp = compensator.write(d, tmp)
            if comp:
                result["compensator"] = comp
        (tmp / "diagnosis.json").write_text(json.dumps(jsonable(result), indent=2) + "\n")
    return d, result
