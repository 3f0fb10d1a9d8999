"""``flexfmu diagnose``: what the simulation gets wrong about a measurement, and the fix.

Reads ``NAME.csv`` with its rig file (``shared/spec/measured-data.md``),
replays the measured input through the baseline co-simulation, fits the
candidate extensions on the first 70 % of the record (rotor: two rows in
three), scores them on the rest, picks the cause with parsimony, runs the
extended system through the FMUs and writes ``diagnosis.json``,
``baseline.csv``, ``extended.csv``, the two system files, the plots and
``report.md`` into DIR (:mod:`flexfmu.diagnosis.api`, bench: :mod:`flexfmu.diagnosis.bench.rule`).
"""
from __future__ import annotations

import sys
from pathlib import Path

from flexfmu.diagnosis.api import diagnose
from flexfmu.sensing.records import read

#: records longer than this (samples) report their progress on stderr even when it is not a terminal
LONG_RECORD = 100_000


def register(sub):
    p = sub.add_parser(
        "diagnose", help="diagnose a measurement: the cause of the misfit, the extended model, the gain",
        description=(
            "Replay a measurement's input through the baseline co-simulation, find what the "
            "simulation gets wrong (bench: gain, offset_drift, delay, nonlinearity, hysteresis, "
            "creep, resonance; rotor: thrust_curve; flight: thrust_coefficient, rotor_lag, ground_effect, "
            "mass, cog_offset, drag, sensor_gain; two joined by '+', unexplained or none), extend the model with the matching "
            "FMU variant or parameter, and measure the improvement on held-out data. Writes "
            "diagnosis.json, baseline.csv, extended.csv, baseline.toml/extended.toml (system files "
            "that re-run the replay), PNG plots and report.md into DIR (bench, cause naming hysteresis: "
            "also compensator_parameters.json and compensator.toml, the HysteresisCompensator). Nothing is written if the "
            "measurement cannot be used."),
        epilog=("Example: flexfmu bench --profile sine --sensor hysteresis --out out/rec && "
                "flexfmu diagnose out/rec/bench_sine_hysteresis.csv --out out/diagnosis"))
    p.add_argument("csv", type=Path, metavar="NAME.csv", help="the measurement (CSV)")
    p.add_argument("--rig", type=Path, metavar="NAME.toml",
                   help="rig file (default: NAME.toml beside the CSV)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs and report.md")
    p.set_defaults(func=run)


def run(args):
    m = read(args.csv, args.rig)
    try:
        from tqdm import tqdm
        bar = tqdm(total=100, desc=f"diagnose {m.name}", unit="%", leave=False, file=sys.stderr,
                   disable=not sys.stderr.isatty())
    except ImportError:  # pragma: no cover
        bar = None

    # on a terminal a bar; otherwise, for a long record, a line per stage and every 25 %
    lines = not sys.stderr.isatty() and m.t.size > LONG_RECORD
    said = {}

    def progress(stage, frac):
        if bar is not None:
            bar.set_postfix_str(stage)
            bar.n = int(100 * frac)
            bar.refresh()
        if lines and said.get(stage, -1) < int(4 * frac):
            said[stage] = int(4 * frac)
            print(f"flexfmu: diagnose {m.name}: {stage} {frac:.0%}", file=sys.stderr, flush=True)

    result = diagnose(m, args.out, plots=not args.no_plots, progress=progress)
    if bar is not None:
        bar.close()
    if m.setup == "flight":
        print(f"{m.name}: cause {result['cause']} (confidence {result['confidence']:.2f}), held-out "
              f"rms residual {result['baseline']['rmse']:.4g} -> {result['extended']['rmse']:.4g} noise "
              f"levels (gain {result['gain']:.3f}); wrote {args.out}/diagnosis.json, report.md")
        return 0
    print(f"{m.name}: cause {result['cause']} (confidence {result['confidence']:.2f}), held-out rmse "
          f"{result['baseline']['rmse']:.4g} -> {result['extended']['rmse']:.4g} "
          f"(gain {result['gain']:.3f}); wrote {args.out}/diagnosis.json, report.md"
          + (f", {result['compensator']['file']}, {result['compensator']['system_snippet']}"
             if "compensator" in result else ""))
    return 0
