"""Components at their own communication step (``step = ...`` on a component): the
multirate master. A slow component steps every k-th macro step over k h on the inputs of
that time; its outputs reach the others and the record at the end of its step."""

import numpy as np
import pytest

from flexfmu.cosim import master, system
from flexfmu.cosim.scenario import Options, configure
from flexfmu.errors import FlexError


def _t3(stop=0.1, **steps):
    """T3 (flexible, with the sensors of arm 1 only), the sensor chain's inputs recorded."""
    s = configure("traj3", Options(stop=stop))
    for n in ("sensor2", "readout2"):
        del s.components[n]
    s.connections = [c for c in s.connections if c[0] not in ("sensor2", "readout2")]
    s.record = {k: v for k, v in s.record.items() if v[0] not in ("sensor2", "readout2")}
    s.record.update(dr_top=("sensor1", "dr_top"), dr_bottom=("sensor1", "dr_bottom"))
    for name, h in steps.items():
        s.components[name].step = h
    system.validate(s)
    return s


def test_own_step_equal_to_the_masters_changes_nothing(fmu_dir):
    """A component step equal to the master's is the single-rate master, bit for bit; and a
    slow readout, which only listens, leaves the flight bit-identical too."""
    base = master.simulate(_t3(), fmu_dir=fmu_dir)
    same = master.simulate(_t3(sensor1=0.001, readout1=0.001), fmu_dir=fmu_dir)
    assert list(same.columns) == list(base.columns)
    for k in base.columns:
        assert np.array_equal(same[k], base[k]), k
    slow = master.simulate(_t3(readout1=0.005), fmu_dir=fmu_dir)
    for k in ("x", "z", "phi", "beta1", "dr_top", "dr_bottom"):
        if k in base.columns:
            assert np.array_equal(slow[k], base[k]), k
    assert not np.array_equal(slow["v1"], base["v1"])          # the readout did change


def test_slow_readout_holds_and_matches_a_standalone_readout(fmu_dir, runner):
    """Readout at 5 ms in a 1 ms system: v1 changes only at t = 5 ms j, and its values are
    those of the same Readout FMU run on its own with 5 ms steps on the sensor outputs the
    master gave it (Gauss-Seidel: the sensor has already stepped to t_n + h when the readout
    steps at t_n, so its inputs are row 5 j + 1)."""
    s = _t3(stop=0.1, readout1=0.005)
    r = master.simulate(s, fmu_dir=fmu_dir)
    v, top, bot = r["v1"], r["dr_top"], r["dr_bottom"]
    assert len(v) == 101
    changes = np.flatnonzero(np.diff(v) != 0) + 1
    assert len(changes) >= 15 and np.all(changes % 5 == 0)      # held between its steps
    params = dict(s.components["readout1"].parameters, dr_top=top[0], dr_bottom=bot[0])
    ref = runner("Readout", params)
    for j in range(20):
        ref.set(dr_top=top[5 * j + 1], dr_bottom=bot[5 * j + 1])
        ref.step(0.005)
        (got,) = ref.get("v_out")
        assert v[5 * j + 5] == got, f"t = {5 * (j + 1)} ms"
        assert np.all(v[5 * j + 5:5 * j + 10] == got)


def test_last_slow_step_ends_at_stop(fmu_dir):
    """A run that is not a whole number of slow steps ends with a shorter one, published at stop."""
    r = master.simulate(_t3(stop=0.013, readout1=0.005), fmu_dir=fmu_dir)
    v = r["v1"]
    assert len(v) == 14 and v[13] != v[12]      # published at t = 13 ms (3 ms step)
    assert np.all(v[10:13] == v[10])


@pytest.mark.parametrize("own,master_step,key,fix", [
    (0.0015, None, "experiment.step", "use 0.001 or 0.002"),
    (0.005, 0.002, "--step", "use 0.004 or 0.006"),
    (0.0005, None, "experiment.step", "use 0.001 or 0.001"),
])
def test_step_not_a_multiple_is_one_line(tmp_path, own, master_step, key, fix):
    text = (f"[experiment]\nstop = 0.1\nstep = 0.001\n[components.a]\nfmu = 'Rotors'\n"
            f"step = {own}\n")
    p = tmp_path / "sys.toml"
    p.write_text(text)
    with pytest.raises(FlexError) as e:
        s = system.load_toml(p)
        configure(s, Options(step=master_step))
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg
    assert f"components.a.step = {own:g} s is not a whole multiple of {key}" in msg
    assert msg.endswith(fix)


def test_component_step_round_trips_the_system_file(tmp_path):
    s = _t3(readout1=0.005)
    back = system.parse(__import__("tomllib").loads(system.to_toml(s)), tmp_path / "x.toml")
    assert back.components["readout1"].step == 0.005
    assert back.components["sensor1"].step is None
    assert back.component_every("readout1") == 5
