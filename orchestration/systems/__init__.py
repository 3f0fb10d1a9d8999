"""The shipped system files (traj1-3, bench, propeller bench) and their data.

Installed as the package ``flexfmu.cosim.systems`` (see ``pyproject.toml``), so
``flexfmu run traj3`` finds them from any folder. The format is documented in
``orchestration/README.md``.
"""
