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
import re
import sys

from flexfmu import __version__, commands, interrupt
from flexfmu.errors import FlexError


class _Parser(argparse.ArgumentParser):
    """argparse with the project's one-line errors (``flexfmu COMMAND: error: ...``, exit 2):
    no usage block in front of the line that says what is wrong."""

    def error(self, message):
        m = re.match(r"argument (--?[\w-]+)(?:/\S+)?: (must .*)", message)
        if m:                             # "argument --E: must be > 0" -> "--E must be > 0"
            message = f"{m.group(1)} {m.group(2)}"
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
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


def _run(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:     # a bad option: one line printed; --help/--version exit 0
        if not exc.code:
            raise
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = args.func(args)
    except FlexError as exc:
        interrupt.check()            # a failure caused by a Ctrl-C is the Ctrl-C
        print(f"flexfmu: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    interrupt.check()
    return int(rc or 0)


def main(argv: list[str] | None = None) -> int:
    try:
        with interrupt.handling():
            try:
                return _run(argv)
            except Exception:
                # a Ctrl-C raised inside a C extension's import or call can come out as another
                # error (scipy's HiGHS module init: "ImportError: initialization failed"): it is
                # the Ctrl-C
                interrupt.check()
                raise
    except KeyboardInterrupt:
        print("flexfmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
