"""Subcommands of ``flexfmu``: one module per command, each with ``register(subparsers)``."""
