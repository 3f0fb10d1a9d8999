"""``flexfmu bench``: a simulated bench measurement (thesis 5.2) in the measured-data format.

Runs ``orchestration/systems/bench.toml`` (ForceProfile -> ClampedArm ->
StrainSensor -> Readout) on the fmpy master with the chosen profile and
sensor variant and writes ``DIR/<name>.csv`` (time, force, voltage, one row
per readout sample) and ``DIR/<name>.toml`` (shared/spec/measured-data.md,
setup "bench", plus a ``[simulation]`` table saying how it was made).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from flexfmu._checks import option, parse_number
from flexfmu.analysis.recorded_bench import record_bench
from flexfmu.cosim import builders
from flexfmu.errors import FlexError
from flexfmu.fmu.sensing_slaves import PROFILE_IDS
from flexfmu.outdir import output_dir


def register(sub):
    p = sub.add_parser(
        "bench", help="simulate a bench measurement (profile -> clamped arm -> sensor -> readout)",
        description=(
            "Co-simulate the bench of thesis 5.2 (orchestration/systems/bench.toml) and write a "
            "measurement in the measured-data format: DIR/NAME.csv (time, force, voltage at the "
            "readout's sample instants) and DIR/NAME.toml."),
        epilog="Example: flexfmu bench --profile stair --sensor creep --out out/bench")
    p.add_argument("--profile", choices=PROFILE_IDS, default="sine", help="force profile (default sine)")
    p.add_argument("--sensor", choices=list(builders.SENSOR_FMUS), default="linear",
                   help="strain-sensor variant (default linear)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--name", help="measurement name (default bench_<profile>_<sensor>)")
    p.add_argument("--seed", type=option(integer=True, lo=0, hi=2**32 - 1), default=0, help="readout noise seed (default 0)")
    p.add_argument("--stop", type=option(positive=True), help="length [s] (default: the whole profile)")
    p.add_argument("--step", type=option(positive=True, hi=1.0), default=1e-3, help="communication step [s] (default 1e-3)")
    p.add_argument("--sample-rate", type=option(positive=True, hi=1e6),
                   help="readout sample rate [Hz] (default 50, the Keithley; impulse: 1000, "
                        "so the 21.3 Hz ring-down is resolved)")
    p.add_argument("--excitation", type=option(positive=True, hi=1000.0), default=5.0, help="bridge excitation [V] (default 5)")
    p.add_argument("--gain", type=option(positive=True, hi=1e6), default=1.0, help="amplifier gain (default 1)")
    p.add_argument("--set", action="append", default=[], metavar="INST.PARAM=VALUE",
                   help="set a parameter of the bench system, e.g. sensor.creep_tau=3 or "
                        "readout.delay=0.02 or arm.f_d=8 (repeatable): a record with a known effect")
    p.set_defaults(func=run)


def run(args):
    name = args.name or f"bench_{args.profile}_{args.sensor}"
    sets = {}
    for item in args.set:
        ref, eq, value = item.partition("=")
        if not eq or "." not in ref:
            raise FlexError(f"--set {item!r}: use INSTANCE.PARAMETER=VALUE")
        sets[ref] = parse_number(value, f"--set {ref}")
    out = Path(args.out)
    with output_dir(out, "bench") as tmp:
        _, s, r = record_bench(tmp, name, args.profile, args.sensor, args.seed, args.stop, args.step,
                            args.sample_rate, args.excitation, args.gain, sets)
    print(f"wrote {out / name}.csv and .toml ({len(r.time)} samples, {s.stop:g} s, "
          f"max |voltage| {np.max(np.abs(r['voltage'])) * 1e3:.3f} mV)")
    return 0
