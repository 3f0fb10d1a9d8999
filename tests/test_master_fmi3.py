"""FMI 3.0 in the project's master: components with ``fmi = 3`` run their FMI 3.0 twin
(``flexfmu build --fmi 3``, fmpy's FMU3Slave) next to FMI 2.0 ones in one system."""

import numpy as np
import pytest

from flexfmu.cosim import master, ssp, system
from flexfmu.cosim.scenario import Options, configure
from flexfmu.errors import FlexError

TWINS = ("rotors", "airframe", "sensor1", "readout1")


def _t3(fmi3=()):
    s = configure("traj3", Options(stop=0.1))
    for n in fmi3:
        s.components[n].fmi = 3
    return s


def test_mixed_fmi2_fmi3_system_flies_as_the_fmi2_one(fmu_dir):
    """T3 with the rotors, the flexible airframe and arm 1's sensor chain as FMI 3 twins:
    every recorded column equals the all-FMI 2 run (the twins forward to the same Python
    classes; measured: bit for bit)."""
    mixed = _t3(TWINS)
    seq = master.load(mixed, fmu_dir, {})
    versions = {i.name: (i.fmi, i.md.fmiVersion) for i in seq}
    assert all(versions[n] == (3, "3.0") for n in TWINS)
    assert all(versions[n] == (2, "2.0") for n in versions if n not in TWINS)
    ref = master.simulate(_t3(), fmu_dir=fmu_dir)
    got = master.simulate(mixed, fmu_dir=fmu_dir)
    assert np.ptp(ref["beta1"]) > 0 and np.ptp(ref["v1"]) > 0      # something moves
    worst = max(float(np.max(np.abs(got[k] - ref[k]))) for k in ref.columns)
    assert worst <= 1e-12


def test_fmi3_twin_errors_name_instance_and_time(fmu_dir):
    s = _t3(("trajectory",))
    s.set_parameter("trajectory", "duration", -1.0)
    with pytest.raises(Exception, match=r"trajectory \(Trajectory.fmu\).*at t = 0 s") as e:
        master.simulate(s, fmu_dir=fmu_dir)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("value,msg", [(4, "fmi = 4: use 2 or 3"), ("3", "fmi = '3': use 2 or 3")])
def test_bad_fmi_key_is_one_line(tmp_path, value, msg):
    p = tmp_path / "s.toml"
    p.write_text(f"[components.a]\nfmu = 'Rotors'\nfmi = {value!r}\n".replace("'3'", '"3"'))
    with pytest.raises(FlexError, match=msg):
        system.load_toml(p)


def test_fmi_key_round_trips_and_is_refused_by_ssp_export(tmp_path):
    s = _t3(("rotors",))
    back = system.parse(__import__("tomllib").loads(system.to_toml(s)), tmp_path / "x.toml")
    assert back.components["rotors"].fmi == 3 and back.components["airframe"].fmi == 2
    with pytest.raises(FlexError, match=r"components.rotors.fmi = 3: an SSP export holds FMI 2.0"):
        ssp.export_ssp(s, tmp_path / "x.ssp")
