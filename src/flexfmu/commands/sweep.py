"""``flexfmu sweep``: run a system over a grid of parameter values (flexfmu.sweep.runner)."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

from flexfmu._checks import option
from flexfmu.cosim.scenario import AIRFRAMES
from flexfmu.errors import FlexError

DESCRIPTION = """\
Co-simulate a system (a scenario name such as traj3, or a system .toml/.ssp file)
once per point of a grid of parameter values, on local cores or on a Dask
distributed cluster.

Axes (--param, repeat it; the grid is their Cartesian product, last one fastest):
  INSTANCE.PARAMETER=START:STOP:N       N values evenly spaced, START and STOP included
  INSTANCE.PARAMETER=START:STOP:N:log   N values evenly spaced in log10 (START, STOP > 0)
  INSTANCE.PARAMETER=V1,V2,V3           an explicit list (one value: a list of one)
INSTANCE is a component of the system file ([components.INSTANCE]), PARAMETER
a Real parameter of its FMU.

Each point is judged like the thesis' stability statements: "converged" if the
craft stays within 1 cm of the end of the trajectory with |phi| < 0.05 rad over
the last second, "not converged" if it flew but did not settle (shorten a run
with --stop only to test the set-up: T3 ends at 6 s), "diverged" if the run
stopped (an FMU failed, e.g. no hover equilibrium, or an output went
non-finite; the message is kept). Systems that are not flights (the bench)
report "ok".

Output in DIR:
  points.csv         one row per point, appended as each finishes: index, the
                     axis values, status, converged, final_error_m (distance to
                     the reference at the end), max_abs_beta_rad, wall_time_s, error
  sweep.csv          every point sorted by index (written at the end)
  stability_map.png  heatmap of the first two axes; for airframe.K x airframe.c
                     the thesis' two points (K = 0.4 at c = 0.606; c = 0.18 at
                     K = 83.9) and this project's limits (K = 1.71, c = 0.0017)
  sweep.json         the sweep's definition
Resuming: run the same command again; the points already in points.csv are
skipped (a sweep killed at any moment loses at most the points that were
running). A different sweep into the same DIR is refused.

Where: --workers N local processes (default: all cores), or --scheduler
tcp://HOST:8786 a Dask distributed scheduler whose workers have flexfmu
installed (start them with --nthreads 1; docs/other-tools.md)."""

EPILOG = """\
Examples:
  flexfmu sweep traj3 --param airframe.K=0.5:100:20:log --param airframe.c=0.001:1:20:log --out out/sweep
  flexfmu sweep traj3 --param airframe.K=1,2,5,83.9 --param controller.kp=2,4 --workers 2 --out out/kp
  flexfmu sweep bench --param arm.K=50,83.9,120 --stop 2 --out out/bench_sweep
  flexfmu sweep traj3 --param airframe.K=0.5:100:20:log --param airframe.c=0.001:1:20:log \\
      --scheduler tcp://10.0.0.5:8786 --out out/sweep"""


def register(sub):
    p = sub.add_parser(
        "sweep", help="run a system over a grid of parameters (local cores or a Dask cluster)",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("system", help="scenario name (traj1, traj2, traj3, bench) or a system .toml/.ssp file")
    p.add_argument("--param", action="append", required=True, metavar="INST.NAME=SPEC",
                   help="a swept parameter: START:STOP:N[:lin|log] or V1,V2,... (repeatable)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--stop", type=option(positive=True), help="stop time of each run [s] (default from the file)")
    p.add_argument("--step", type=option(positive=True, hi=1.0), help="communication step [s] (default from the file)")
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"],
                   help="master algorithm (default from the file)")
    p.add_argument("--airframe", choices=sorted(AIRFRAMES),
                   help="swap the airframe FMU of a flight system (default: as in the file)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=option(integer=True, lo=0, hi=1024), metavar="N",
                       help=f"local worker processes (default: all cores, {os.cpu_count()} here; "
                            f"0 runs the points in this process, for debugging)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="Dask distributed scheduler address, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--fmu-dir", type=Path, metavar="DIR",
                   help="where FMUs are built and read (default: the FMU cache, ~/.cache/flexfmu/fmus/<code hash>)")
    p.add_argument("--no-plot", action="store_true", help="skip stability_map.png")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    p.set_defaults(func=run)


def run(args):
    from flexfmu.sweep.axes import parse_axis
    from flexfmu.sweep.runner import run_sweep

    axes = [parse_axis(t) for t in args.param]
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 0:
        raise FlexError(f"--workers {workers}: give a whole number >= 1 (0: in this process)")
    res = run_sweep(args.system, axes, args.out, stop=args.stop, step=args.step,
                    algorithm=args.algorithm, airframe=args.airframe, workers=workers,
                    scheduler=args.scheduler, fmu_dir=args.fmu_dir, progress=args.progress,
                    plot=not args.no_plot)
    counts = ", ".join(f"{n} {k}" for k, n in res.counts().items())
    where = (f"scheduler {args.scheduler}" if args.scheduler
             else f"{workers} worker(s)" if workers else "this process")
    print(f"{len(res.rows)} points ({res.computed} computed now on {where}, {res.skipped} "
          f"already in points.csv) in {res.wall_time:.1f} s: {counts}")
    print(f"wrote {res.csv}" + (f" and {res.map}" if res.map else ""))
    return 0
