"""Validate every FMU in a folder with fmpy and run each in a Python where the installed
flexfmu is refused (only the copy bundled inside the FMU may load)."""
import subprocess
import sys
from pathlib import Path

from fmpy.validation import validate_fmu

CHILD = """
import importlib.machinery, sys
class Refuse:
    def find_spec(self, name, path=None, target=None):
        if name == 'flexfmu' or name.startswith('flexfmu.'):
            spec = importlib.machinery.PathFinder.find_spec(name, path)
            if spec is None or '/resources/' not in (spec.origin or ''):
                raise ModuleNotFoundError('host flexfmu refused: ' + name)
            return spec
sys.meta_path.insert(0, Refuse())
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=0.01, fmi_type='CoSimulation')
assert '/resources/' in sys.modules['flexfmu'].__file__
print(len(r))
"""

fmus = sorted(Path(sys.argv[1]).glob("*.fmu"))
assert len(fmus) >= 15, fmus
for f in fmus:
    problems = validate_fmu(str(f))
    assert not problems, f"{f.name}: {problems}"
for name in ("Trajectory", "FlexibleAirframe", "StrainSensorHysteresis", "Readout"):
    p = subprocess.run([sys.executable, "-c", CHILD, str(Path(sys.argv[1]) / f"{name}.fmu")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "6", (name, p.stderr[-1500:])
print(f"{len(fmus)} FMUs validate; 4 run with the bundled flexfmu only")
