"""Each FMU bundles the flexfmu code it needs: it runs in a Python where the
host's flexfmu package cannot be imported (only numpy, scipy and fmpy), and
gives the same values as the host's library.

In-process FMUs reuse the host's already-imported flexfmu, so only a separate
process that refuses the host's copy really tests the bundled one."""
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import simulate_fmu

from flexfmu.fmu.build import MODELS

SCRIPT = textwrap.dedent("""
    import importlib.machinery, json, sys

    class RefuseHostFlexfmu:
        '''Only a flexfmu inside an unpacked FMU's resources/ may be imported.'''
        def find_spec(self, name, path=None, target=None):
            if name != 'flexfmu' and not name.startswith('flexfmu.'):
                return None
            spec = importlib.machinery.PathFinder.find_spec(name, path)
            if spec is None or '/resources/' not in (spec.origin or ''):
                raise ModuleNotFoundError(f'host flexfmu refused: {name}')
            return spec

    sys.meta_path.insert(0, RefuseHostFlexfmu())
    try:
        import flexfmu
        raise SystemExit('flexfmu importable from the host')
    except ModuleNotFoundError:
        pass
    from fmpy import simulate_fmu
    r = simulate_fmu(sys.argv[1], stop_time=2.0, output_interval=0.01, fmi_type='CoSimulation',
                     output=sys.argv[2].split(','), start_values=json.loads(sys.argv[3]))
    print(json.dumps({'file': sys.modules['flexfmu'].__file__,
                      'columns': {n: r[n].tolist() for n in r.dtype.names}}))
""")

OUTPUTS = {"Trajectory": ["x_ref", "z_ref", "vx_ref", "az_ref"],
           "FlexibleAirframe": ["x", "z", "phi", "beta1", "beta2", "moment1"]}
#: a move for the trajectory, an unbalanced thrust for the airframe: every output moves
STARTS = {"Trajectory": {"x_end": 2.0, "z_end": 2.0},
          "FlexibleAirframe": {"f1": 2.6, "f2": 2.2}}


def _bundled(path, name, outputs):
    p = subprocess.run([sys.executable, "-c", SCRIPT, str(path), ",".join(outputs),
                        json.dumps(STARTS[name])], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout)


@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_fmu_runs_without_host_flexfmu(fmu_dir, name):
    assert name in MODELS
    path = fmu_dir / f"{name}.fmu"
    bundled = _bundled(path, name, OUTPUTS[name])
    assert "/resources/flexfmu/__init__.py" in bundled["file"]      # loaded from inside the FMU
    host = simulate_fmu(str(path), stop_time=2.0, output_interval=0.01, fmi_type="CoSimulation",
                        output=OUTPUTS[name], start_values=STARTS[name])
    assert len(host) == 201
    for col in OUTPUTS[name]:
        # the bundled copy computes exactly what the host's library computes
        np.testing.assert_array_equal(np.array(bundled["columns"][col]), host[col], err_msg=col)
        assert np.ptp(host[col]) > 0, col     # a signal that moves


def test_bundled_trajectory_equals_the_library(fmu_dir):
    """The bundled Trajectory's reference equals the library's Eq. 3.46 at every output time."""
    from flexfmu.flight.trajectory import Trajectory

    cols = _bundled(fmu_dir / "Trajectory.fmu", "Trajectory", ["x_ref", "z_ref"])["columns"]
    t = np.array(cols["time"])
    ref = Trajectory(**STARTS["Trajectory"])
    lib = np.array(ref.evaluate(t)).T
    np.testing.assert_allclose(cols["x_ref"], lib[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(cols["z_ref"], lib[:, 1], rtol=0, atol=1e-12)
    assert np.ptp(cols["x_ref"]) > 0.01      # the move starts at t = 1 s: 19.6 mm by t = 2 s
