"""Diagnosis of recorded flights (issue 13): flight records read with one-line errors; effects
hidden in open-loop multisine flights of FlexibleAirframe and in flights from a rigid-body
simulator written in this file (its own PD controller, drag and a centre-of-mass offset the
project's FMUs do not have) and from the independent flexible simulator must be named and
measured. The closed-loop co-simulated flights are in ``test_flight_diagnosis_cosim.py`` (the two
files run side by side under ``--dist loadgroup``)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import independent_flight

from flexfmu.analysis.recorded_flight import record_flight
from flexfmu.diagnosis.flights.rule import diagnose_flight
from flexfmu.errors import FlexError
from flexfmu.sensing.flight_record import write_flight
from flexfmu.sensing.records import read
from test_flight_diagnosis_cosim import _summary_affected


@pytest.fixture(scope="module")
def dithered(tmp_path_factory, fmu_dir):
    """System-identification flights: T3's closed-loop commands plus a collective 5-30 Hz
    multisine (2.7 % of the hover command rms), flown open loop by FlexibleAirframe with a
    softer hinge (K = 55, truth), the measured one, or a 40 ms rotor lag."""
    from flexfmu.analysis.recorded_flight import multisine, record_open_loop
    d = tmp_path_factory.mktemp("dither")
    r = read(record_flight(d, "base", "traj3", stop=3.0, seed=1))
    dither = multisine(r.t, 5.0, 30.0, 50.0, seed=1)
    out = {}
    for name, K, rot in (("soft", 55.0, None), ("measured", None, None), ("lag", None, {"tau_m": 0.04})):
        p = record_open_loop(d, name, r.t, r.inputs["u1"] + dither, r.inputs["u2"] + dither, K=K, seed=7,
                             rotors=rot)
        out[name] = diagnose_flight(read(p)).as_json()
    print({n: (j["cause"], j["parameters"], {k: round(g, 3) for k, g in j["gain_per_output"].items()})
           for n, j in out.items()})
    _print_room("dithered", {n: (j, c, None) for (n, j), c in zip(out.items(), ("arm_stiffness", "none", "rotor_lag"))})
    return out


def _print_room(label, results):
    """Per flight the outputs missed by > 3 noise levels (their gain / the largest the noise
    allows) and, per cause, the median gain over them (for the README)."""
    print(label, {n: {k: f"{j['gain_per_output'][k]:.3f}/{r['max_gain']:.3f}"
                      for k, r in j["gain_room_per_output"].items() if r["miss_beyond_noise"] > 3}
                  for n, (j, _, _) in results.items()},
          "median over them per cause:", _summary_affected(results))


def test_arm_stiffness_found_where_the_flight_excites_the_hinges(dithered):
    j = dithered["soft"]
    assert j["cause"] == "arm_stiffness", (j["cause"], j["ranking"][:3])
    assert j["parameters"]["K"] == pytest.approx(55.0, rel=0.03)
    ev = {k: e["carries_evidence"] for k, e in j["evidence"].items()}
    assert ev["v1"] and ev["v2"] and not ev["x"] and not ev["z"]
    # a sensor gain scales the static voltage too: it does not take the stiffness's place
    sg = next(r for r in j["ranking"] if r["cause"] == "sensor_gain")
    ak = next(r for r in j["ranking"] if r["cause"] == "arm_stiffness")
    assert ak["heldout_mse"] < sg["heldout_mse"]
    # with the measured hinge the replay explains the flight: nothing to blame
    assert dithered["measured"]["cause"] == "none"
    assert 0.8 < dithered["measured"]["baseline"]["rmse"] < 1.2


def test_rotor_lag_on_an_excited_flight(dithered):
    """Smooth T3 commands excite a lag little (held-out gains 0.1-0.3); a multisine does."""
    j = dithered["lag"]
    assert j["cause"] == "rotor_lag", (j["cause"], j["ranking"][:3])
    assert j["parameters"]["tau_m"] == pytest.approx(0.04, rel=0.1)      # 0.0384: 4 % low (docs/diagnosis.md)
    carried = [k for k, e in j["evidence"].items() if e["carries_evidence"]]
    assert carried and np.median([j["gain_per_output"][k] for k in carried]) >= 0.5, j["gain_per_output"]


# ----------------------------------------------------------- an independent generator
M, J, L, G = 0.46, 0.0268, 0.308, 9.81        # a rigid craft (the flexible preset's equivalent)
CF = 12.5e-4


def _independent_flight(tmp_path, name, drag=0.0, cog=0.0, k1=1.0, seed=0, T=6.0, dt=1e-3, sub=10,
                        disturbance=0.0, m_true=M, gust=0.0, clean=None):
    """A move-and-hold flight from a rigid-body simulator written here: PD position and
    attitude control at 1 kHz (commands held between samples), RK4 with 10 substeps, an
    accelerometer and gyro from the specific force written out in world axes, white noise.
    ``clean``: a dict that receives the noise-free outputs (the truth the record's noise hides)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T + dt / 2, dt)
    x_ref = 1.0 + 0.5 * (1 - np.cos(np.pi * np.clip((t - 0.5) / 5.0, 0, 1)))    # moving until 5.5 s
    s = (1.0, 1.0, 0.0, 0.0, 0.0, 0.0)          # the state as floats (the RK4 below in scalars)
    rows = []

    def rhs(y, f1, f2, d):
        p_, vx_, vz_, om_ = y[2], y[3], y[4], y[5]
        T_ = f1 + f2
        return (vx_, vz_, om_, (-math.sin(p_) * T_ - drag * vx_ + d) / m_true,
                (math.cos(p_) * T_ - drag * vz_) / m_true - G, (L * (f2 - f1) - cog * T_ + 0.1 * d) / J)

    def gust_force(tt):
        """A sideways gust [N] (peak ``gust``) of 0.2 s at 1.5 s and, reversed, at 4.8 s, and the
        pitching moment it puts on the frame (0.1 m above the centre)."""
        out = 0.0
        for t0, sgn in ((1.5, 1.0), (4.8, -1.0)):
            if t0 <= tt <= t0 + 0.2:
                out += sgn * gust * math.sin(math.pi * (tt - t0) / 0.2) ** 2
        return out

    for i, tt in enumerate(t):
        x, z, phi, vx, vz, om = s
        ax_d = 4.0 * (x_ref[i] - x) - 4.0 * vx
        az_d = 4.0 * (1.0 - z) - 4.0 * vz + G
        phi_d = math.atan2(-ax_d, az_d)
        Td = M * math.hypot(ax_d, az_d)
        tau = J * (144.0 * (phi_d - phi) - 24.0 * om)
        u1, u2 = (Td / 2 - tau / (2 * L)) / CF, (Td / 2 + tau / (2 * L)) / CF
        f1, f2 = k1 * CF * u1, CF * u2
        d = gust_force(tt + dt / 2)                               # held over the step
        sf_x = (-math.sin(phi) * (f1 + f2) - drag * vx + d) / m_true  # specific force, world axes
        sf_z = (math.cos(phi) * (f1 + f2) - drag * vz) / m_true
        acc_x = math.cos(phi) * sf_x + math.sin(phi) * sf_z      # ... in body axes
        acc_z = -math.sin(phi) * sf_x + math.cos(phi) * sf_z
        # a gyro artefact no cause explains (37 Hz, e.g. a motor vibration the gyro picks up)
        rows.append([tt, u1, u2, x, z, phi, om + disturbance * math.sin(2 * math.pi * 37.0 * tt),
                     acc_x, acc_z])
        h = dt / sub
        hh, h6 = 0.5 * h, h / 6
        for _ in range(sub):                 # the same operations, in the same order, per element
            k_1 = rhs(s, f1, f2, d)
            k_2 = rhs([a + hh * b for a, b in zip(s, k_1)], f1, f2, d)
            k_3 = rhs([a + hh * b for a, b in zip(s, k_2)], f1, f2, d)
            k_4 = rhs([a + h * b for a, b in zip(s, k_3)], f1, f2, d)
            s = [a + h6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k_1, k_2, k_3, k_4)]
    a = np.array(rows)
    noise = {"x": 2e-4, "z": 2e-4, "phi": 1e-3, "gyro": 2e-3, "acc_x": 0.02, "acc_z": 0.02}
    outs = {k: a[:, j] + rng.normal(0, noise[k], len(t))
            for j, k in zip(range(3, 9), ("x", "z", "phi", "gyro", "acc_x", "acc_z"))}
    if clean is not None:
        clean.update({k: a[:, j] for j, k in zip(range(3, 9), ("x", "z", "phi", "gyro", "acc_x", "acc_z"))})
    return write_flight(tmp_path, name, a[:, 0], {"u1": a[:, 1], "u2": a[:, 2]}, outs,
                        airframe="rigid", airframe_params={"m": M, "J": J, "L": L})


@pytest.mark.parametrize("name, kw, cause, key, truth", [
    ("drag", {"drag": 0.4}, "drag", "drag", 0.4),
    ("cog", {"cog": 0.01}, "cog_offset", "cog", 0.01),
    ("weak1", {"k1": 0.9}, "thrust_coefficient", "k1", 0.9),
    ("none", {}, "none", None, None),
    ("vibration", {"disturbance": 0.02}, "unexplained", None, None),
    ("pair", {"drag": 0.4, "m_true": 0.5}, "drag+mass", None, None),
])
def test_independent_rigid_flights(tmp_path, name, kw, cause, key, truth):
    clean = {}
    dg = diagnose_flight(read(_independent_flight(tmp_path, name, **kw, seed=len(name), clean=clean)))
    j = dg.as_json()
    assert j["cause"] == cause, (j["cause"], j["ranking"][:3])
    if cause not in ("none", "unexplained"):
        # scored against the simulator's noise-free outputs: the diagnosed model's pooled held-out
        # prediction removes more than half of the baseline's error against the truth
        h = dg.heldout_mask
        err = {kind: float(np.sqrt(np.mean([np.mean(((pred[k] - clean[k])[h] / dg.noise[k]) ** 2) for k in clean])))
               for kind, pred in (("baseline", dg.baseline_cv), ("extended", dg.extended_cv))}
        print(name, "held-out error against the noise-free truth (noise levels):", err)
        assert err["extended"] < 0.5 * err["baseline"], err
    if "+" in cause:
        first, second = cause.split("+")
        assert set(j["contributions"]) == {first, second}
        assert j["contributions"][first] >= j["contributions"][second]      # the larger first
        assert j["parameters"]["mass"] == pytest.approx(0.5, rel=0.02)
        assert j["parameters"]["drag"] == pytest.approx(0.4, rel=0.1)
    if key:
        assert j["parameters"][key] == pytest.approx(truth, rel=0.05)
        assert j["gain"] > 0.5


def test_one_gauss_newton_step_per_fold_is_the_converged_refit(tmp_path, monkeypatch):
    """The folds are refitted by one Gauss-Newton step from the whole-record fit (FOLD_STEPS);
    three steps (converged to 0.1 %) give the same cause, fold gains within 0.005 and fold
    parameters within 1 %, on the drag+mass flight of the independent rigid simulator (a pair,
    two calibration-free parameters)."""
    from flexfmu.diagnosis.flights import rule
    rec = read(_independent_flight(tmp_path, "pair", drag=0.4, m_true=0.5, seed=4))
    one = diagnose_flight(rec).as_json()
    monkeypatch.setattr(rule, "FOLD_STEPS", 3)
    three = diagnose_flight(rec).as_json()
    assert one["cause"] == three["cause"] == "drag+mass", (one["cause"], three["cause"])
    for a, b in zip(one["folds"], three["folds"]):
        assert a["gain"] == pytest.approx(b["gain"], abs=0.005), (a, b)
        for k, v in b["parameters"].items():
            assert a["parameters"][k] == pytest.approx(v, rel=0.01), (k, a["parameters"], b["parameters"])


def test_independent_gust_flight_is_not_blamed_on_a_physical_cause(tmp_path):
    """A sideways gust (0.5 N) in a flight of the independent simulator: the replay does not
    know it, and no physical cause explains it: the diagnosis says ``unexplained``."""
    j = diagnose_flight(read(_independent_flight(tmp_path, "gust", gust=0.5, seed=3))).as_json()
    print("independent gust:", j["cause"], round(j["confidence"], 3), round(j["baseline"]["rmse"], 2))
    assert j["cause"] == "unexplained", (j["cause"], j["confidence"], j["ranking"][:3])


# ----------------------------------------------------------- an independent flexible generator
# (tests/independent_flight.py: Newton-Euler, its own controller; shared with the observer tests)
_flex_accelerations = independent_flight.flex_accelerations
_gauge_sensitivity = independent_flight.gauge_sensitivity
_flex_flight = independent_flight.flex_flight


FLEX_OUT = ("x", "z", "phi", "gyro", "acc_x", "acc_z", "v1", "v2")


def _flex_noise(dt=1e-3):
    """The noise levels record_open_loop adds: motion capture, the IMU datasheet, the readout."""
    from flexfmu.analysis.recorded_flight import MOCAP_NOISE
    from flexfmu.sensing.bridge import ReadoutParams
    from flexfmu.sensing.imu import ImuParams
    imu = ImuParams(sample_rate=1.0 / dt).noise_std
    v = ReadoutParams().noise_rms
    return {**MOCAP_NOISE, "gyro": imu[2], "acc_x": imu[0], "acc_z": imu[1], "v1": v, "v2": v}


@pytest.fixture(scope="module")
def flex_flights(tmp_path_factory):
    """Flights of the independent flexible simulator: the measured hinge (K = 83.9) and one
    0.6 times as stiff, with the recorder's noise; diagnosed."""
    d = tmp_path_factory.mktemp("flex_indep")
    noise = _flex_noise()
    out = {}
    for i, (name, K) in enumerate((("true", 83.9), ("soft", 0.6 * 83.9))):
        fl = _flex_flight(K, seed=11 + i)
        rng = np.random.default_rng(21 + i)
        outs = {k: fl[k] + rng.normal(0.0, noise[k], fl["t"].shape) for k in FLEX_OUT}
        p = write_flight(d, name, fl["t"], {"u1": fl["u1"], "u2": fl["u2"]}, outs, airframe="flexible")
        out[name] = (fl, K, diagnose_flight(read(p)).as_json())
    print({n: (j["cause"], j["parameters"], round(j["baseline"]["rmse"], 3)) for n, (_, _, j) in out.items()})
    j = out["soft"][2]
    print("independent flexible, soft hinge: gain / largest gain the noise allows (miss beyond noise):",
          {k: f"{j['gain_per_output'][k]:.3f}/{r['max_gain']:.3f} ({r['miss_beyond_noise']:.2f})"
           for k, r in j["gain_room_per_output"].items()})
    return out


def test_independent_flexible_simulator_agrees_with_flexible_airframe(flex_flights):
    """The independent simulator (Newton-Euler) and the project's FlexibleAirframe (sympy
    Lagrangian, Eq. 3.45) flown with the same thrusts from the same start: every output within
    1e-4 of its noise level over 2 s (measured: 1e-6 at most, on acc_z and the voltages). The
    independent simulator integrates with RK4 at 0.2 ms, FlexibleAirframe with its exponential
    integrator at 1 ms (docs/flight-integrator.md), both with errors far below that, so a
    difference in the equations (a sign, a missing Coriolis term, a wrong lever) would show
    orders of magnitude above it; 1e-4 noise levels is also far below what the diagnosis sees."""
    from flexfmu.flight.flexible import FlexibleAirframe
    from flexfmu.flight.params import FlexibleParams
    from flexfmu.sensing.imu import specific_force
    fl = flex_flights["true"][0]
    n = 2000                                                     # the first 2 s
    af = FlexibleAirframe(FlexibleParams(), x0=1.0, z0=1.0, beta1_0=fl["beta0"], beta2_0=fl["beta0"], h=1e-3)
    rows = []
    for i in range(n):
        o = af.outputs(*((fl["f1"][i - 1], fl["f2"][i - 1]) if i else (fl["f1"][0], fl["f2"][0])))
        ax, az = specific_force(o["phi"], o["omega"], o["ax"], o["az"], o["omega_dot"])
        rows.append([o["x"], o["z"], o["phi"], o["omega"], float(ax), float(az), o["moment1"], o["moment2"]])
        af.step(fl["f1"][i], fl["f2"][i], 1e-3)
    a = np.array(rows)
    sens = _gauge_sensitivity()
    theirs = dict(zip(FLEX_OUT, (*a[:, :6].T, sens * a[:, 6], sens * a[:, 7])))
    noise = _flex_noise()
    rel = {k: float(np.max(np.abs(theirs[k] - fl[k][:n])) / noise[k]) for k in FLEX_OUT}
    print("independent flexible vs FlexibleAirframe, max |diff| / noise:", {k: f"{v:.2g}" for k, v in rel.items()},
          "hinge states max |diff|:", f"{np.max(np.abs(a[:, 6:8] - np.column_stack([fl['moment1'], fl['moment2']])[:n])):.2g} N m")
    assert max(rel.values()) < 1e-4, rel
    assert np.ptp(fl["v1"]) > 20 * noise["v1"]                  # the dither moves the hinges


def test_arm_stiffness_on_an_independent_flexible_flight(flex_flights):
    fl, K, j = flex_flights["soft"]
    assert j["cause"] == "arm_stiffness", (j["cause"], j["ranking"][:3])
    # the noise alone spreads K by 0.5 % rms (6 noise seeds on this flight: mean 0.2 % low): 4 sigma
    assert j["parameters"]["K"] == pytest.approx(K, rel=0.02), j["parameters"]
    assert j["evidence"]["v1"]["carries_evidence"] and j["evidence"]["v2"]["carries_evidence"]
    _, _, j0 = flex_flights["true"]
    assert j0["cause"] == "none", (j0["cause"], j0["ranking"][:3])
    assert 0.8 < j0["baseline"]["rmse"] < 1.2


# ----------------------------------------------------------- bad flight files
GOOD = "time,u1,u2,x,z,phi\n" + "".join(f"{i * 1e-3},1805,1805,1,1,0\n" for i in range(20))
RIG = 'setup = "flight"\nairframe = "flexible"\n'


@pytest.mark.parametrize("csv, rig, words", [
    (GOOD.replace("u1,u2", "a,b"), RIG, ["no input columns", "u1 and u2"]),
    (GOOD.replace(",x,z,phi", ",p,q,r"), RIG, ["no output columns"]),
    (GOOD.replace("0.005,1805", "0.004,1805"), RIG, ["row 6", "does not increase"]),
    (GOOD.replace("0.003,1805,1805,1", "0.003,nan,1805,1"), RIG, ["row 4", "'u1'", "is not finite"]),
    (GOOD, RIG.replace("flexible", "wobbly"), ["airframe = 'wobbly' unknown"]),
    (GOOD, RIG + "airframe_parameters = { mass = 2.0 }\n", ["mass is not an airframe parameter"]),
    (GOOD, RIG + "airframe_parameters = { m_b = -1.0 }\n", ["m_b = -1.0 must be > 0"]),
    ("time,u1,u2,x,z,phi,v1\n0,1,1,1,1,0,0.002\n" * 1, RIG, ["at least 10 data rows"]),
])
def test_bad_flight_files_are_one_line_errors(tmp_path, csv, rig, words):
    p = tmp_path / "f.csv"
    p.write_text(csv)
    p.with_suffix(".toml").write_text(rig)
    with pytest.raises(FlexError) as e:
        read(p)
    msg = str(e.value)
    assert "\n" not in msg and str(p.with_suffix(".toml").name)[:1] in msg
    for w in words:
        assert w in msg, msg


def test_flight_without_motion_capture_is_refused(tmp_path):
    t = np.arange(0, 1, 1e-3)
    p = write_flight(tmp_path, "imu_only", t, {"u1": np.full(t.size, 1805.0), "u2": np.full(t.size, 1805.0)},
                     {"gyro": np.zeros(t.size)})
    with pytest.raises(FlexError, match="needs x, z and phi"):
        diagnose_flight(read(p))


def test_cli_writes_every_output_column(tmp_path, fmu_dir):
    from flexfmu.cli import main
    p = record_flight(tmp_path / "rec", "w", effects={"k2": 0.85}, stop=3.0, seed=5)
    assert main(["diagnose", str(p), "--out", str(tmp_path / "o")]) == 0
    header = (tmp_path / "o" / "extended.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", "x", "z", "phi", "acc_x", "acc_z", "gyro", "v1", "v2"]
    assert {"report.md", "outputs.png", "residuals.png", "diagnosis.json", "baseline.toml",
            "extended.toml"} <= {q.name for q in (tmp_path / "o").iterdir()}
    j = json.loads((tmp_path / "o" / "diagnosis.json").read_text())
    # the CSVs come from the system files on the fmpy master; the scores from the vectorised replay
    assert j["fmu_vs_vectorised_max"] < 0.5
    # and the written system file runs again to the same outputs
    import flexfmu
    r = flexfmu.simulate(flexfmu.load_system(tmp_path / "o" / "extended.toml"))
    ext = np.loadtxt(tmp_path / "o" / "extended.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(r["gyro"], ext[:, header.index("gyro")], rtol=0, atol=1e-9)
    assert "k2" in j["parameters"] and "RotorsEffects" in (tmp_path / "o" / "extended.toml").read_text()
