"""``flexfmu build``: write every FMU of the project (FMI 2.0, or the FMI 3.0 twins)."""
from __future__ import annotations

from pathlib import Path

from flexfmu.fmu.build import FMI_VERSIONS, MODELS, build_all


def register(sub):
    p = sub.add_parser(
        "build", help="build every FMU into a folder",
        description="Build DIR/<ModelName>.fmu for every FMU of the project with pythonfmu "
                    "(FMI 2.0) or, with --fmi 3, pythonfmu3 (FMI 3.0 co-simulation, the same "
                    "model classes and variable names). Each FMU bundles the flexfmu code it "
                    "needs (numpy and scipy must be importable by the host Python). "
                    f"Models: {', '.join(MODELS)}.")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default: the FMU cache, $FLEXFMU_CACHE or "
                        "~/.cache/flexfmu, /fmus/<code hash>/, FMI 3 in its fmi3/ subfolder)")
    p.add_argument("--fmi", type=int, default=2, choices=FMI_VERSIONS,
                   help="FMI version (default 2)")
    p.add_argument("--only", nargs="+", metavar="MODEL", help="build only these models")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.set_defaults(func=run)


def run(args):
    for path in build_all(args.out, force=args.force, names=args.only, fmi=args.fmi):
        print(path)
    return 0
