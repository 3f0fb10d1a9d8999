"""The ``flexfmu`` command line.

Each subcommand lives in ``flexfmu/commands/<name>.py`` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called
with the parsed arguments, returns an exit status or None). Modules are
discovered automatically, so adding a command is adding a file.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from flexfmu import __version__, commands
from flexfmu.errors import FlexError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexfmu",
        description=(
            "FMI co-simulation of a 2D multirotor whose arms carry 3D-printed strain "
            "gauges (rigid and flexible airframes, sensors, readout, bench rigs). "
            "Run 'flexfmu COMMAND --help' for each command."
        ),
    )
    parser.add_argument("--version", action="version", version=f"flexfmu {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{commands.__name__}.{info.name}")
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = args.func(args)
    except FlexError as exc:
        print(f"flexfmu: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("flexfmu: interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
