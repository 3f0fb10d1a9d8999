"""Sensor and readout FMU options (issues 3 and 4): strain model, gauge nonlinearity, hysteresis
shape, readout offset/drift/delay. Each is run through fmpy and compared with the library."""
from __future__ import annotations

import numpy as np
import pytest
from test_sensor_fmus import TE, T, run_fmu

from flexfmu.sensing import beam, bridge, strain_sensor

MOMENT = 1.2 * np.sin(2 * np.pi * 3 * T) + 0.6       # [N m]


@pytest.mark.parametrize("fmu, variant, params, lib", [
    ("StrainSensor", "linear", {"strain_model": 1}, {"strain_model": "beam"}),
    ("StrainSensor", "linear", {"strain_model": 2}, {"strain_model": "slope"}),
    ("StrainSensor", "linear", {"nonlinearity2": 0.05, "nonlinearity3": -0.02},
     {"nonlinearity2": 0.05, "nonlinearity3": -0.02}),
    ("StrainSensorHysteresis", "hysteresis", {"hysteresis_shape": -1.5, "hysteresis_fraction": -0.2},
     {"hysteresis_shape": -1.5, "hysteresis_fraction": -0.2}),
])
def test_sensor_options_through_fmpy(fmu_dir, tmp_path, fmu, variant, params, lib):
    got = run_fmu(fmu_dir / f"{fmu}.fmu", tmp_path, params, {"beta": 0 * T, "moment": MOMENT})
    ref = strain_sensor.StrainSensor(strain_sensor.StrainSensorParams(variant=variant, **lib))
    top, bot, eps = ref.simulate(T, MOMENT)
    np.testing.assert_allclose(got["strain"], eps, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got["dr_top"], top, rtol=1e-12, atol=0)
    base = strain_sensor.StrainSensor().simulate(T, MOMENT)[2]
    assert np.max(np.abs(eps - base)) > 1e-3 * np.ptp(base)          # the option changes the reading


def test_strain_model_out_of_range_is_an_fmu_error(fmu_dir, tmp_path):
    from fmpy.fmi1 import FMICallException
    with pytest.raises(FMICallException):
        run_fmu(fmu_dir / "StrainSensor.fmu", tmp_path, {"strain_model": 3}, {"beta": 0 * T, "moment": MOMENT})


def test_readout_offset_drift_delay_through_fmpy(fmu_dir, tmp_path):
    dr = 1e-4 * np.sin(2 * np.pi * 2 * T)
    params = {"offset": 2e-4, "drift": 3e-5, "delay": 0.0123, "sample_rate": 0.0, "adc_bits": 0.0,
              "noise_db": -400.0}
    got = run_fmu(fmu_dir / "Readout.fmu", tmp_path, params, {"dr_top": dr, "dr_bottom": -dr})
    ro = bridge.ReadoutParams(offset=2e-4, drift=3e-5, delay=0.0123, sample_rate=None, adc_bits=None, noise_db=None)
    v_bridge, v_out = bridge.record(TE, dr, -dr, ro)
    np.testing.assert_allclose(got["v_out"], v_out, rtol=0, atol=1e-15)
    # the delay: the output at t is the bridge at t - 12.3 ms (linear interpolation), plus offset + drift
    k = 200
    expect = np.interp(TE[k] - 0.0123, TE, v_bridge) + 2e-4 + 3e-5 * (TE[k] - TE[0])
    assert v_out[k] == pytest.approx(expect, rel=1e-12)


def test_nonlinearity_is_relative_to_full_scale():
    p = strain_sensor.StrainSensorParams(nonlinearity2=0.05)
    eps_fs = p.strain_ref
    assert strain_sensor.static_nonlinearity(eps_fs, eps_fs, 0.05, 0.0) == pytest.approx(1.05 * eps_fs)
    assert beam.STRAIN_MODELS[1] == "beam"
