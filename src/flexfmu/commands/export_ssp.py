"""``flexfmu export-ssp``: pack a system as an SSP 1.0 archive for other FMI tools."""
from __future__ import annotations

from pathlib import Path

from flexfmu.errors import FlexError

AIRFRAMES = {"rigid": "RigidAirframe", "flexible": "FlexibleAirframe"}


def register(sub):
    p = sub.add_parser(
        "export-ssp", help="pack a system and its FMUs as an SSP 1.0 archive (.ssp)",
        description=(
            "Write SYSTEM as an SSP 1.0 archive: SystemStructure.ssd (components, connectors "
            "with units, connections, parameter values, default experiment with the step, "
            "also as the annotation libcosim reads) and the FMUs under resources/. The archive "
            "runs in libcosim (cosim run FILE.ssp), fmpy.ssp.simulate_ssp and 'flexfmu run "
            "FILE.ssp'."))
    p.add_argument("system", metavar="SYSTEM",
                   help="a scenario name (traj1, traj2, traj3) or a system .toml file")
    p.add_argument("--airframe", choices=sorted(AIRFRAMES),
                   help="use the rigid or the flexible airframe FMU for the 'airframe' component")
    p.add_argument("--out", "-o", required=True, type=Path, metavar="FILE.ssp",
                   help="archive to write")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="where FMUs named by model are built (default: the FMU cache, ~/.cache/flexfmu/fmus/<code hash>)")
    p.set_defaults(func=run)


def run(args) -> int:
    from flexfmu.cosim.loader import load
    from flexfmu.cosim.ssp import export_ssp

    if args.out.suffix != ".ssp":
        raise FlexError(f"--out {args.out}: the archive name must end in .ssp")
    system = load(args.system)
    if args.airframe:
        system.set_fmu("airframe", AIRFRAMES[args.airframe])
    out = export_ssp(system, args.out, fmu_dir=args.fmu_dir)
    n = len(system.components)
    print(f"wrote {out} ({n} components, {len(system.connections)} connections, "
          f"step {system.step:g} s, stop {system.stop:g} s)")
    return 0
