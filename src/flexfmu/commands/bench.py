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
from flexfmu.cosim import loader, master, system
from flexfmu.errors import FlexError
from flexfmu.fmu.sensing import PROFILE_IDS
from flexfmu.outdir import output_dir
from flexfmu.sensing import bridge, measurement
from flexfmu.sensing import rig as bench_lib

SENSOR_FMUS = {"linear": "StrainSensor", "hysteresis": "StrainSensorHysteresis",
               "creep": "StrainSensorCreep", "hysteresis_creep": "StrainSensorHysteresisCreep"}
#: default run length per profile [s]: two sine periods, the whole sweep, the whole stair, 1 s impulse
DEFAULT_STOP = {"sine": 10.0, "sweep": round(bench_lib.sweep_duration(), 3) + 2.0,
                "stair": 55.0 + 5.0, "impulse": 1.0}


def register(sub):
    p = sub.add_parser(
        "bench", help="simulate a bench measurement (profile -> clamped arm -> sensor -> readout)",
        description=(
            "Co-simulate the bench of thesis 5.2 (orchestration/systems/bench.toml) and write a "
            "measurement in the measured-data format: DIR/NAME.csv (time, force, voltage at the "
            "readout's sample instants) and DIR/NAME.toml."),
        epilog="Example: flexfmu bench --profile stair --sensor creep --out out/bench")
    p.add_argument("--profile", choices=PROFILE_IDS, default="sine", help="force profile (default sine)")
    p.add_argument("--sensor", choices=list(SENSOR_FMUS), default="linear",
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


def make_system(profile: str, sensor: str, seed: int = 0, stop: float | None = None,
                step: float = 1e-3, sample_rate: float = 50.0, excitation: float = 5.0,
                gain: float = 1.0) -> system.System:
    """The bench system configured for one measurement."""
    s = loader.load("bench")
    s.set_fmu("sensor", SENSOR_FMUS[sensor])
    s.set_parameter("profile", "profile_id", PROFILE_IDS.index(profile))
    s.set_parameter("readout", "seed", seed)
    s.set_parameter("readout", "sample_rate", sample_rate)
    s.set_parameter("readout", "excitation", excitation)
    s.set_parameter("readout", "gain", gain)
    s.stop = DEFAULT_STOP[profile] if stop is None else stop
    s.step = step
    system.validate(s, keys={"stop": "--stop", "step": "--step"})
    return s


def run(args):
    name = args.name or f"bench_{args.profile}_{args.sensor}"
    if args.sample_rate is None:
        args.sample_rate = 1000.0 if args.profile == "impulse" else 50.0
    if args.sample_rate * args.step > 1 + 1e-9:
        raise FlexError(f"--sample-rate {args.sample_rate:g} Hz is above the communication rate "
                        f"1/--step = {1 / args.step:g} Hz; lower it or give a smaller --step")
    s = make_system(args.profile, args.sensor, args.seed, args.stop, args.step, args.sample_rate,
                    args.excitation, args.gain)
    for item in args.set:
        ref, eq, value = item.partition("=")
        inst, dot, var = ref.partition(".")
        if not eq or not dot or inst not in s.components:
            raise FlexError(f"--set {item!r}: use INSTANCE.PARAMETER=VALUE with an instance of "
                            f"{', '.join(s.components)}")
        s.set_parameter(inst, var, parse_number(value, f"--set {ref}"))
    ratio = 1.0 / (args.sample_rate * args.step)
    every = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-9 and ratio >= 1 else 1
    r = master.simulate(s, record_every=every)
    out = Path(args.out)
    with output_dir(out, "bench") as tmp:
        sim = {"system": "orchestration/systems/bench.toml", "profile": args.profile,
               "sensor": args.sensor, "sensor_fmu": SENSOR_FMUS[args.sensor], "seed": args.seed,
               "step": args.step, "stop": s.stop, "sample_rate": args.sample_rate,
               **{f"set_{k}": v for k, v in (i.partition("=")[::2] for i in args.set)}}
        ro = bridge.ReadoutParams()
        measurement.write_bench(tmp, name, r.time, r["force"], r["voltage"], args.excitation, args.gain,
                                simulation=sim, readout={"r_top": ro.r_top, "r_bottom": ro.r_bottom})
    print(f"wrote {out / name}.csv and .toml ({len(r.time)} samples, {s.stop:g} s, "
          f"max |voltage| {np.max(np.abs(r['voltage'])) * 1e3:.3f} mV)")
    return 0
