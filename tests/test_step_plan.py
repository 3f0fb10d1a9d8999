"""The master's precompiled step plan (master.StepPlan) and the sensors' per-step paths give the
same numbers as the reference paths, bit for bit.

* the same system through ``master.simulate(plan=True)`` (the plan) and ``plan=False`` (the
  per-instance :func:`flexfmu.cosim.master.step` loop), every output of every component
  recorded, Gauss-Seidel and Jacobi, with sensors of every variant (creep terms including a
  zero first term and an extra term, hysteresis, a nonlinearity) and readouts with lag, delay,
  drift, slow sampling and no ADC;
* the steppers against the vectorised forms (numpy, unchanged) past the noise blocks the
  steppers draw ahead (Readout 1024, Imu 512 samples).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.cosim import master, scenario
from flexfmu.sensing import bridge, imu, strain_sensor


def _all_outputs(s, fmu_dir):
    """Record every output of every component of ``s``."""
    for name, comp in s.components.items():
        md, _ = master._unzipped(master._component_fmu(comp, fmu_dir, s.base).resolve())
        for v in md.modelVariables:
            if v.causality == "output":
                s.record[f"{name}.{v.name}"] = (name, v.name)
    return s


def _variants(stop, algorithm=None):
    s = scenario.configure("traj3", scenario.Options(stop=stop, algorithm=algorithm))
    s.components["sensor1"].fmu = "StrainSensorHysteresisCreep"
    s.components["sensor1"].parameters.update(creep_amplitude=0.02, creep_amplitude2=0.01,
                                              creep_tau2=0.3, nonlinearity2=0.05)
    s.components["sensor2"].fmu = "StrainSensorCreep"
    s.components["sensor2"].parameters.update(creep_amplitude=0.0, creep_amplitude3=0.02,
                                              creep_tau3=0.05)
    s.components["readout1"].parameters.update(lag=0.003, delay=0.002, drift=1e-4, drift_tau=2.0,
                                               offset=1e-5)
    s.components["readout2"].parameters.update(sample_rate=300.0, adc_bits=0)
    return s


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_plan_equals_the_per_instance_loop_bit_for_bit(fmu_dir, algorithm):
    s = _all_outputs(_variants(0.3, algorithm), fmu_dir)
    ref = master.simulate(s, fmu_dir=fmu_dir, plan=False)
    new = master.simulate(s, fmu_dir=fmu_dir)
    assert list(new.columns) == list(ref.columns) and len(ref.columns) > 50
    for k in ref.columns:
        np.testing.assert_array_equal(new[k], ref[k], err_msg=k)
    # the flight moved and the sensors saw it (the comparison is not of constants)
    assert np.ptp(ref["readout1.v_out"]) > 0 and np.ptp(ref["airframe.omega"]) > 0


def test_plan_uses_views_and_reads_only_used_outputs(fmu_dir):
    s = scenario.configure("traj3", scenario.Options(stop=0.002))
    seq = master.load(s, fmu_dir, {})
    by = {ins.name: ins for ins in seq}
    # the readout's inputs are the sensor's first two outputs, in order: one run of one source
    src, j = by["readout1"].in_from[0]
    assert src is by["sensor1"] and j == 0 and len(by["readout1"].in_from) == 2
    # the airframe: only what a connection or the record uses is read by getReal
    used = {v for _, _, n, v in s.connections if n == "airframe"} | {
        v for n, v in s.record.values() if n == "airframe"}
    assert set(by["airframe"].out_names) == used
    assert len(by["airframe"].out_names) < len([v for v in by["airframe"].md.modelVariables
                                                if v.causality == "output"])
    r = master.simulate(s, fmu_dir=fmu_dir)
    assert r["v1"].size == 3


def test_readout_stepper_equals_record_past_noise_blocks():
    n = 2 * bridge.ReadoutStepper.NOISE_BLOCK + 37
    t = np.arange(n) * 1e-3
    top = -2e-3 * (1 + np.sin(7 * t))
    for p in (bridge.ReadoutParams(sample_rate=None, seed=3),
              bridge.ReadoutParams(sample_rate=300.0, adc_bits=None, seed=4, delay=0.003, offset=1e-4)):
        # (no lag: on a uniform grid record() filters it with scipy.signal.lfilter, equal to
        # rounding only, before and after this work; the co-simulation test above covers the lag)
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
