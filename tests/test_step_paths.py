"""The per-step paths: the master's macro step (flexfmu.cosim.master.step) and the sensors'
steppers.

* :func:`flexfmu.cosim.master.load` has getReal read only the outputs a connection or the
  record uses;
* a setReal or getReal that fails (status error) inside the step loop stops the run with a
  one-line SimulationError naming the instance, the call and the time (Gauss-Seidel, Jacobi);
* the sensors' steppers equal their vectorised forms (numpy) bit for bit, past the noise
  blocks the steppers draw ahead (Readout 1024, Imu 512 samples);
* the master's one flat list of outputs: each instance's slice in execution order, its inputs
  gathered from its sources' positions; the FMUs' compiled port accessors (set, get, the
  finiteness check, publish).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.cosim import master, scenario
from flexfmu.errors import SimulationError
from flexfmu.sensing import bridge, imu, strain_sensor


def test_load_reads_only_used_outputs(fmu_dir):
    s = scenario.configure("traj3", scenario.Options(stop=0.002))
    seq = master.load(s, fmu_dir, {})
    by = {ins.name: ins for ins in seq}
    # the readout's inputs are the sensor's first two outputs, in order
    assert by["readout1"].in_from == [(by["sensor1"], 0), (by["sensor1"], 1)]
    # the airframe: only what a connection or the record uses is read by getReal
    used = {v for _, _, n, v in s.connections if n == "airframe"} | {
        v for n, v in s.record.values() if n == "airframe"}
    assert set(by["airframe"].out_names) == used
    assert len(by["airframe"].out_names) < len([v for v in by["airframe"].md.modelVariables
                                                if v.causality == "output"])
    r = master.simulate(s, fmu_dir=fmu_dir)
    assert r["v1"].size == 3


@pytest.mark.parametrize("algorithm, call", [("gauss-seidel", "setReal"), ("jacobi", "getReal"),
                                             ("gauss-seidel", "getReal")])
def test_failed_call_in_the_step_loop_is_one_line(fmu_dir, monkeypatch, algorithm, call):
    """readout1's bound setReal (or getReal) returns fmi2Error from its 5th call on: 2 in
    initialisation, then macro steps 0, 1, 2 at t = 0, 1, 2 ms; the 5th is at t = 2 ms."""
    s = scenario.configure("traj3", scenario.Options(stop=0.01, algorithm=algorithm))
    assert s.step == 1e-3
    attr = {"setReal": "_set_c", "getReal": "_get_c"}[call]
    bind = master.Instance.bind

    def failing_bind(self):
        bind(self)
        if self.name == "readout1":
            real, n = getattr(self, attr), [0]

            def call_(*a):              # setReal gets its packed inputs, getReal nothing
                n[0] += 1
                return 3 if n[0] >= 5 else real(*a)
            setattr(self, attr, call_)
    monkeypatch.setattr(master.Instance, "bind", failing_bind)
    with pytest.raises(SimulationError) as e:
        master.simulate(s, fmu_dir=fmu_dir)
    msg = str(e.value)
    assert msg.startswith(f"readout1 (Readout.fmu) {call} failed at t = 0.002 s"), msg
    assert "\n" not in msg and e.value.time == pytest.approx(0.002)


def test_readout_stepper_equals_record_past_noise_blocks():
    n = 2 * bridge.ReadoutStepper.NOISE_BLOCK + 37
    t = np.arange(n) * 1e-3
    top = -2e-3 * (1 + np.sin(7 * t))
    for p in (bridge.ReadoutParams(sample_rate=None, seed=3),
              bridge.ReadoutParams(sample_rate=300.0, adc_bits=None, seed=4, delay=0.003, offset=1e-4)):
        # (no lag: on a uniform grid record() filters it with scipy.signal.lfilter, equal to
        # the stepper's recursion to rounding only, not bit for bit)
        vb, vo = bridge.record(t, top, -top, p)
        st = bridge.ReadoutStepper(p)
        got = np.array([st.step(tk, a, -a) for tk, a in zip(t, top)])
        np.testing.assert_array_equal(got[:, 0], vo)
        np.testing.assert_array_equal(got[:, 1], vb)
        assert np.std(np.diff(vo[vo != 0])) > 0          # noise is there


def test_imu_stepper_equals_record_past_noise_blocks():
    n = imu.HeldSamples.NOISE_BLOCK * 2 + 11
    t = np.arange(n) * 1e-3
    phi, om = 0.2 * np.sin(3 * t), 0.6 * np.cos(3 * t)
    ax, az, od = np.sin(t), np.cos(2 * t), -1.8 * np.sin(3 * t)
    p = imu.ImuParams(r_x=0.02, r_z=-0.01, seed=5)
    ref = imu.record(t, phi, om, ax, az, od, p)
    st = imu.ImuStepper(p)
    got = np.array([st.step(*v) for v in zip(t, phi, om, ax, az, od)])
    for k in range(3):
        np.testing.assert_array_equal(got[:, k], ref[k])


@pytest.mark.parametrize("variant", strain_sensor.VARIANTS)
def test_strain_sensor_step_equals_simulate(variant):
    p = strain_sensor.StrainSensorParams(variant=variant, creep_amplitudes=(0.0, 0.02, 0.01),
                                         creep_taus=(2.0, 0.05, 0.4), nonlinearity2=0.1,
                                         nonlinearity3=-0.05)
    t = np.arange(600) * 1e-3
    m = 0.4 + 0.3 * np.sin(20 * t) * np.exp(-t)
    sens = strain_sensor.StrainSensor(p)
    ref = sens.simulate(t, m)
    sens.reset()
    got = np.array([sens.step(t[max(k - 1, 0)], t[k] - t[max(k - 1, 0)], 0.0, mk)
                    for k, mk in enumerate(m)])
    for k in range(3):
        np.testing.assert_array_equal(got[:, k], ref[k])
    assert np.ptp(ref[2]) > 0


def test_port_accessors_set_get_check_and_publish():
    """The compiled port accessors FlexSlave's setReal/getReal, check_outputs and the sensors'
    publish use (flexfmu.fmu.base.port_accessors): one, several and no ports; a NaN or an
    overflow makes the check False; a name that is no identifier gets None (the generic path)."""
    import math
    from types import SimpleNamespace

    from flexfmu.fmu.base import port_accessors

    o = SimpleNamespace(a=0.0, b=0.0)
    set_, get, plain, finite, publish = port_accessors(("a", "b"))
    set_(o, [1.5, np.float64(2.5)])
    assert (o.a, o.b) == (1.5, 2.5)
    assert get(o) == [1.5, 2.5] and all(type(v) is float for v in get(o))
    assert plain(o) == [1.5, 2.5] and finite(o)
    o.b = math.nan
    assert not finite(o)
    assert publish(o, (np.float64(3.0), 1e308)) and type(o.a) is float and o.b == 1e308
    assert not publish(o, (1e308, 1e308))          # finite values whose sum overflows
    one = port_accessors(("a",))
    one[0](o, [7.0])
    assert o.a == 7.0 and one[1](o) == [7.0] and one[4](o, [math.inf]) is False
    none = port_accessors(())
    assert none[1](o) == [] and none[3](o) and none[4](o, ())
    assert port_accessors(("a", "not an identifier")) is None
    assert port_accessors(("a", "class")) is None


def test_flat_outputs_layout(fmu_dir):
    """master.load lays every instance's read outputs into one flat list in execution order,
    and each instance's inputs are gathered from it at its sources' positions."""
    s = scenario.configure("traj3", scenario.Options(stop=0.002))
    seq = master.load(s, fmu_dir, {})
    flat = seq[0].flat
    assert all(ins.flat is flat for ins in seq)
    assert [ins.lo for ins in seq] == [sum(len(i.out_names) for i in seq[:k]) for k in range(len(seq))]
    assert len(flat) == sum(len(ins.out_names) for ins in seq)
    flat[:] = [float(k) for k in range(len(flat))]
    for ins in seq:
        assert list(ins.inputs()) == [float(src.lo + j) for src, j in ins.in_from]
        assert ins.values == flat[ins.lo:ins.hi]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_sparse_record_reads_only_connected_outputs_between_points(fmu_dir, monkeypatch, algorithm):
    """record_every = 5: between two recorded points getReal reads only the outputs a
    connection reads (the readouts' outputs, only recorded, not at all; the sensor's strain,
    only recorded, not with its two connected outputs), and the recorded rows are those of
    the run that records every point, bit for bit."""
    s = scenario.configure("traj3", scenario.Options(stop=0.05, algorithm=algorithm))
    full = master.simulate(s, fmu_dir=fmu_dir)
    calls: dict = {}
    bind = master.Instance.bind

    def counting_bind(self):
        bind(self)
        for attr in ("_get_c", "_get_conn_c"):
            real = getattr(self, attr)

            def call_(*a, _real=real, _key=(self.name, attr)):
                calls[_key] = calls.get(_key, 0) + 1
                return _real(*a)
            setattr(self, attr, call_)
    monkeypatch.setattr(master.Instance, "bind", counting_bind)
    sparse = master.simulate(s, fmu_dir=fmu_dir, record_every=5)
    seq = master.load(s, fmu_dir, {})
    by = {ins.name: ins for ins in seq}
    assert by["readout1"].n_connected == 0
    assert by["sensor1"].out_names[:by["sensor1"].n_connected] == ["dr_top", "dr_bottom"]
    assert by["sensor1"].out_names[2:] == ["strain"]
    # 2 reads in initialisation, then one at each of the 10 recorded points of 50 steps
    assert calls[("readout1", "_get_c")] == 12 and ("readout1", "_get_conn_c") not in calls
    assert calls[("sensor1", "_get_c")] == 12 and calls[("sensor1", "_get_conn_c")] == 40
    assert calls[("airframe", "_get_c")] == 52 and ("airframe", "_get_conn_c") not in calls
    for k in full.columns:
        np.testing.assert_array_equal(sparse[k], full[k][::5], err_msg=k)
