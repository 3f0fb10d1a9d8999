"""The FMU wrappers: one thin pythonfmu slave per FMU (ports, units, descriptions).

Each ``<name>.py`` declares one :class:`flexfmu.fmu.base.FlexSlave` subclass that
delegates to the physics in ``flexfmu``. The folder is installed as the
package ``flexfmu.fmu.wrappers`` (see ``pyproject.toml``), so ``flexfmu build``
works from a wheel as well as from a source checkout.
"""
