"""``flexfmu build``: write every FMU of the project."""
from __future__ import annotations

from pathlib import Path

from flexfmu.fmu.build import MODELS, build_all


def register(sub):
    p = sub.add_parser(
        "build", help="build every FMU into a folder",
        description="Build DIR/<ModelName>.fmu for every FMU of the project with pythonfmu. "
                    "Each FMU bundles the flexfmu code it needs (numpy and scipy must be "
                    f"importable by the host Python). Models: {', '.join(MODELS)}.")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default: the FMU cache, $FLEXFMU_CACHE or "
                        "~/.cache/flexfmu, /fmus/<code hash>/)")
    p.add_argument("--only", nargs="+", metavar="MODEL", help="build only these models")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.set_defaults(func=run)


def run(args):
    for path in build_all(args.out, force=args.force, names=args.only):
        print(path)
    return 0
