"""The ``flexfmu`` console script: Ctrl-C while the command line is still being imported is
"interrupted" (exit 130) too, not a traceback. The module imports nothing heavy itself;
:func:`flexfmu.cli.main` handles Ctrl-C from then on (:mod:`flexfmu.interrupt`)."""
import sys


def main() -> int:
    try:
        from flexfmu.cli import main as cli_main
    except KeyboardInterrupt:
        print("flexfmu: interrupted", file=sys.stderr)
        return 130
    return cli_main()
