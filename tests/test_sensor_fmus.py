"""Sensor-chain and bench-rig FMUs (issue 3): each FMU through fmpy equals the library
stepper on the same inputs; the bench system on the master; reproducible noise."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from flexfmu.cosim import loader, master
from flexfmu.fmu.build import build_one, default_out
from flexfmu.sensing import beam, bridge
from flexfmu.sensing import rig as bench
from flexfmu.sensing.strain_sensor import StrainSensor, StrainSensorParams

SENSORS = {"StrainSensor": "linear", "StrainSensorHysteresis": "hysteresis",
           "StrainSensorCreep": "creep", "StrainSensorHysteresisCreep": "hysteresis_creep"}
NAMES = list(SENSORS) + ["Readout", "ClampedArm", "ForceProfile"]
H = 1e-3
N = 400
T = np.arange(N + 1) * H
#: the time an FMU evaluates at the end of doStep(T[k-1], H): T[k-1] + H (may differ from T[k] in the last bit)
TE = np.concatenate((T[:1], T[:-1] + H))


@pytest.fixture(scope="module")
def fmus():
    return {n: build_one(n, default_out()) for n in NAMES}


_RUNS = iter(range(10**6))


def run_fmu(path, tmp_path, params: dict, inputs: dict, flags: dict | None = None):
    """Outputs on T: parameters and the inputs at T[0] set in initialisation mode,
    then for each step k the inputs at T[k] set and doStep(T[k-1], H)."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    unzip = extract(str(path), unzipdir=str(tmp_path / path.stem))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, instanceName=f"{path.stem}_{next(_RUNS)}",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    s.setupExperiment(startTime=T[0])
    s.enterInitializationMode()
    if params:
        s.setReal([vr[k] for k in params], [float(v) for v in params.values()])
    if flags:
        s.setBoolean([vr[k] for k in flags], list(flags.values()))
    names = list(inputs)

    def put(k):
        if names:
            s.setReal([vr[n] for n in names], [float(inputs[n][k]) for n in names])

    put(0)
    s.exitInitializationMode()
    rows = [s.getReal([vr[n] for n in outs])]
    for k in range(1, N + 1):
        put(k)
        s.doStep(currentCommunicationPoint=T[k - 1], communicationStepSize=H)
        rows.append(s.getReal([vr[n] for n in outs]))
    s.terminate()
    s.freeInstance()
    rows = np.array(rows)
    return {n: rows[:, i] for i, n in enumerate(outs)}


def _moment():
    return 1.5 + 1.2 * np.sin(2 * np.pi * 3.0 * T) + 0.3 * np.sin(2 * np.pi * 17.0 * T)


@pytest.mark.parametrize("name", list(SENSORS))
def test_strain_sensor_fmu_equals_library(fmus, name, tmp_path):
    variant = SENSORS[name]
    m = _moment()
    beta = m / 83.9
    params = {"GF": -4.2, "b": 0.014}
    kw = {}
    if "hysteresis" in variant:
        params.update(hysteresis_fraction=0.2, hysteresis_thresholds=6)
        kw.update(hysteresis_fraction=0.2, hysteresis_thresholds=6)
    if "creep" in variant:
        params.update(creep_amplitude=0.05, creep_tau=0.05)   # fast, visible on 0.4 s
        kw.update(creep_amplitudes=(0.05,), creep_taus=(0.05,))
    got = run_fmu(fmus[name], tmp_path, params, {"beta": beta, "moment": m})
    lib = StrainSensor(StrainSensorParams(variant=variant, design=beam.design("design2", GF=-4.2, b=0.014),
                                          **kw))
    ref = [lib.step(T[0], 0.0, beta[0], m[0])]
    ref += [lib.step(T[k - 1], H, beta[k], m[k]) for k in range(1, N + 1)]
    ref = np.array(ref)
    for i, n in enumerate(("dr_top", "dr_bottom", "strain")):
        np.testing.assert_array_equal(got[n], ref[:, i])
    # and the stepper equals the library's vectorised run
    np.testing.assert_allclose(got["strain"], lib.simulate(T, m, beta)[2], rtol=1e-12, atol=0)
    if variant != "linear":     # the variant does something
        lin = StrainSensor(StrainSensorParams(design=beam.design("design2", GF=-4.2, b=0.014)))
        assert np.max(np.abs(got["strain"] - lin.simulate(T, m)[2])) > 1e-3 * np.max(np.abs(got["strain"]))


def _dr():
    eps = StrainSensor().simulate(T, _moment())[2]
    return -4.6741 * eps, 4.6741 * eps


@pytest.mark.parametrize("case", ["scope", "ideal"])
def test_readout_fmu_equals_library(fmus, tmp_path, case):
    top, bot = _dr()
    if case == "scope":
        params = dict(excitation=2.0, gain=50.0, sample_rate=200.0, adc_bits=16, adc_range=0.8,
                      noise_db=-90.0, seed=7, r_top=100e3, r_bottom=90e3)
        lib = bridge.ReadoutParams(**params)
        flags = None
    else:       # FMI encodings of the library's None: every point, no ADC, no noise; Eq. 5.2
        params = dict(sample_rate=0.0, adc_bits=0.0, noise_db=-400.0)
        lib = bridge.ReadoutParams(sample_rate=None, adc_bits=None, noise_db=None, linearised=True)
        flags = {"linearised": True}
    got = run_fmu(fmus["Readout"], tmp_path, params, {"dr_top": top, "dr_bottom": bot}, flags)
    st = bridge.ReadoutStepper(lib)
    ref = np.array([st.step(TE[k], top[k], bot[k]) for k in range(N + 1)])
    np.testing.assert_array_equal(got["v_out"], ref[:, 0])
    np.testing.assert_array_equal(got["v_bridge"], ref[:, 1])
    v_bridge, v_out = bridge.record(TE, top, bot, lib)
    np.testing.assert_array_equal(got["v_out"], v_out)
    if case == "ideal":
        np.testing.assert_array_equal(got["v_out"], got["v_bridge"])
        np.testing.assert_allclose(got["v_bridge"], bridge.linearised_output(top, bot, 5.0), rtol=1e-12)
    else:
        # 200 Hz sample-and-hold on 1 kHz: the output changes only at the sampling instants, every
        # 5th point, and (noise 31.6 uV rms against a 0.5 uV ADC step at the bridge) at all but
        # rare ones of the 80 after t = 0 whose two samples quantise alike (measured 79)
        changes = np.flatnonzero(np.diff(got["v_out"])) + 1
        assert np.all(changes % 5 == 0)
        assert 76 <= changes.size <= N // 5


def test_clamped_arm_fmu_equals_library(fmus, tmp_path):
    force = bench.force_profile("impulse", T, amplitude=8.0, width=5e-3, t0=0.02, baseline=3.0)
    force = force + 2.0 * np.sin(2 * np.pi * 5 * T)
    params = dict(K=90.0, f_d=20.0, log_decrement=0.12)
    got = run_fmu(fmus["ClampedArm"], tmp_path, params, {"force": force})
    lib = bench.ClampedArm(bench.ClampedArmParams(**params))
    ref = [lib.step(T[0], 0.0, force[0])]
    ref += [lib.step(T[k - 1], H, force[k]) for k in range(1, N + 1)]
    ref = np.array(ref)
    for i, n in enumerate(("beta", "moment", "tip_deflection")):
        np.testing.assert_array_equal(got[n], ref[:, i])
    vec = bench.ClampedArm(bench.ClampedArmParams(**params)).simulate(T, force)
    # the vectorised form filters on a uniform grid (lfilter): equal to rounding
    np.testing.assert_allclose(got["moment"], vec["moment"], rtol=0, atol=1e-10 * np.ptp(vec["moment"]))


@pytest.mark.parametrize("pid, name, params, kw", [
    (0, "sine", dict(frequency=2.0, f_min=1.0, f_max=9.0, t0=0.05),
     dict(frequency=2.0, f_min=1.0, f_max=9.0, t0=0.05)),
    (1, "sweep", dict(cycles=1, f_min=0.0, f_max=12.0), dict(cycles=1, f_min=0.0, f_max=12.0)),
    (2, "stair", dict(low=2.0, high=6.0, stair_step=2.0, dwell=0.05),
     dict(low=2.0, high=6.0, step=2.0, dwell=0.05)),
    (3, "impulse", dict(amplitude=4.0, width=0.01, impulse_time=0.1, baseline=1.0),
     dict(amplitude=4.0, width=0.01, t0=0.1, baseline=1.0)),
])
def test_force_profile_fmu_equals_library(fmus, tmp_path, pid, name, params, kw):
    got = run_fmu(fmus["ForceProfile"], tmp_path, dict(profile_id=pid, **params), {})
    np.testing.assert_array_equal(got["force"], bench.force_profile(name, TE, **kw))
    assert np.ptp(got["force"]) > 0


# ------------------------------------------------------------------ bench system

NOISE_RMS = 10 ** (-104.8 / 20)      # the readout's default noise [V rms]


def _exact_bridge(force, r_top=108.5e3, r_bottom=84.5e3, excitation=5.0):
    """Bridge output [V] for a static force [N] at the motor, written from the docstrings: strain
    (Eq. 3.12), dr_top = GF eps = -dr_bottom (Eq. 5.1), V_ex (R_b/(R_t + R_b) - k), k balanced."""
    d2 = beam.PRESETS["design2"]
    e = beam.strain_per_newton(d2) * force
    rt, rb = r_top * (1 + d2.GF * e), r_bottom * (1 - d2.GF * e)
    return excitation * (rb / (rt + rb) - r_bottom / (r_top + r_bottom))


@pytest.fixture(scope="module")
def bench_run(fmus):
    s = loader.load("bench")
    s.stop = 2.6                       # the 0.2 Hz sine peaks (12 N) at 2.5 s
    return s, master.simulate(s)


def test_bench_system_linear_voltage_at_12N(bench_run):
    s, r = bench_run
    assert s.components["sensor"].fmu == "StrainSensor"
    assert s.step == 1e-3
    k = int(np.argmax(r["force"]))
    assert r["force"][k] == pytest.approx(12.0)
    sens = beam.sensitivity(beam.PRESETS["design2"], 5.0)
    assert sens == pytest.approx(2.104e-3, abs=0.5e-6)                   # the thesis' 2.104 mV/N, rounded
    factor = 108.5e3 * 84.5e3 / (108.5e3 + 84.5e3) ** 2 * 4    # Table 4.5 resistances
    assert factor == pytest.approx(0.9845, abs=1e-4)
    # the exact half bridge at the moment's peak: the arm's in-phase gain at 0.2 Hz, 1 + (f/f_n)^2,
    # makes it 6 + 6 * 1.000088 = 12.00053 N at the motor. Measured 7e-8 off (the start-up ringing
    # left at 2.5 s, exp(-2.3/s 2.5 s) of it): 1e-6
    assert r["v_bridge"][k] == pytest.approx(_exact_bridge(6 + 6 * (1 + (0.2 / 21.3) ** 2)), rel=1e-6)
    # the bridge's curvature: V(12 N) = 12 N times its slope at 6 N, 1.001257 of the linearised
    # 12 * sens * factor (quadratic to 1e-6)
    assert _exact_bridge(12.0) / (12 * sens * factor) == pytest.approx(1.001257, rel=1e-5)
    assert r["v_bridge"][k] == pytest.approx(25e-3, abs=0.5e-3)
    # 2.5 s is a 50 Hz sampling instant, so the held value is this point's: the noise (5.75 uV rms)
    # and the 21-bit ADC's 0.1 uV step; measured -4.4 uV: 4 sigma
    assert r["voltage"][k] == pytest.approx(r["v_bridge"][k], abs=4 * NOISE_RMS + 1e-7)


def test_bench_system_equals_library_chain(bench_run):
    """The master's Gauss-Seidel chain equals the libraries' vectorised runs on its grid."""
    _, r = bench_run
    t = r.time
    te = np.concatenate((t[:1], t[:-1] + 1e-3))          # the FMUs' end-of-step times
    f = bench.force_profile("sine", te)
    np.testing.assert_array_equal(r["force"], f)
    arm = bench.ClampedArm().simulate(t, f)
    np.testing.assert_allclose(r["moment"], arm["moment"], rtol=1e-12, atol=1e-15)
    top, bot, eps = StrainSensor().simulate(t, r["moment"], r["beta"])
    np.testing.assert_array_equal(r["strain"], eps)
    v_bridge, v_out = bridge.record(te, top, bot, bridge.ReadoutParams())
    np.testing.assert_array_equal(r["voltage"], v_out)


def test_bench_same_seed_identical(fmus):
    s = loader.load("bench")
    s.stop = 0.5
    s.set_parameter("readout", "sample_rate", 0.0)      # every point: many noise draws
    a, b = master.simulate(s), master.simulate(s)
    for col in a.columns:
        np.testing.assert_array_equal(a[col], b[col])
    s.set_parameter("readout", "seed", 1)
    c = master.simulate(s)
    assert not np.array_equal(a["voltage"], c["voltage"])
    np.testing.assert_array_equal(a["v_bridge"], c["v_bridge"])


def test_bench_sensor_variant_by_fmu_line(fmus):
    s = loader.load("bench")
    s.stop = 0.5
    s.set_fmu("sensor", "StrainSensorHysteresisCreep")
    r = master.simulate(s)
    _, _, eps = StrainSensor(variant="hysteresis_creep").simulate(r.time, r["moment"])
    np.testing.assert_array_equal(r["strain"], eps)


# ------------------------------------------------------------------ flexfmu bench

def _bench_cli(out, *extra):
    from flexfmu.cli import main
    assert main(["bench", "--profile", "stair", "--sensor", "creep", "--stop", "1.0",
                 "--out", str(out), *extra]) == 0


def test_bench_command_writes_a_measurement(fmus, tmp_path):
    import tomllib

    _bench_cli(tmp_path / "a")
    _bench_cli(tmp_path / "b")
    _bench_cli(tmp_path / "c", "--seed", "3")
    csv = tmp_path / "a" / "bench_stair_creep.csv"
    rig = tomllib.loads((tmp_path / "a" / "bench_stair_creep.toml").read_text())
    assert rig["setup"] == "bench" and rig["sensor"] == "design2"
    assert rig["columns"] == {"time": "time", "force": "force", "voltage": "voltage"}
    assert rig["readout"] == {"excitation": 5.0, "gain": 1.0, "r_top": 108.5e3, "r_bottom": 84.5e3}
    assert rig["simulation"]["sensor"] == "creep" and rig["simulation"]["seed"] == 0
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert data.dtype.names == ("time", "force", "voltage")
    np.testing.assert_allclose(np.diff(data["time"]), 0.02, rtol=1e-9)    # 50 Hz samples
    assert np.all(data["force"] == 2.0)
    # the creep sensor starts relaxed at its first input and the arm at its static equilibrium, so
    # at a constant 2 N the bridge holds the exact 4.1434 mV; the mean of the 51 samples carries the
    # noise 5.75 uV / sqrt(51) = 0.81 uV (measured +0.77 uV): 4 sigma
    n = data["voltage"].size
    assert n == 51
    assert np.mean(data["voltage"]) == pytest.approx(_exact_bridge(2.0), abs=4 * NOISE_RMS / np.sqrt(n))
    assert _exact_bridge(2.0) == pytest.approx(2 * 2.104e-3 * 0.9845, rel=1e-3)   # Eq. 5.2, linearised
    assert csv.read_bytes() == (tmp_path / "b" / "bench_stair_creep.csv").read_bytes()
    assert csv.read_bytes() != (tmp_path / "c" / "bench_stair_creep.csv").read_bytes()
