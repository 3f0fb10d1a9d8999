"""Each FMU bundles the flexfmu code it needs: it runs in a Python where the
flexfmu package is not importable (only numpy, scipy and fmpy)."""
import subprocess
import sys
import textwrap

import pytest

from flexfmu.build import MODELS

SCRIPT = textwrap.dedent("""
    import sys, importlib.util
    sys.path = [p for p in sys.path if not p.rstrip('/').endswith('/src')]
    assert importlib.util.find_spec('flexfmu') is None, 'flexfmu importable from the host'
    from fmpy import simulate_fmu
    r = simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=0.01, fmi_type='CoSimulation')
    mod = sys.modules['flexfmu']
    print(mod.__file__)
    print(len(r))
""")


@pytest.mark.parametrize("name", ["Trajectory", "FlexibleAirframe"])
def test_fmu_runs_without_host_flexfmu(fmu_dir, name):
    assert name in MODELS
    p = subprocess.run([sys.executable, "-c", SCRIPT, str(fmu_dir / f"{name}.fmu")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    path, rows = p.stdout.split()
    assert "/resources/flexfmu/__init__.py" in path      # loaded from inside the FMU
    assert int(rows) == 6
