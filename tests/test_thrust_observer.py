"""ThrustObserver (flexfmu.sensing.thrust_observer): the hinge balance against the equations of
motion, the FMU against the library, bench-only parameters, and the observer on flights with known
thrust (T3 nominal and with rotor faults, short runs, fixed seeds) against the issue's bounds."""
import numpy as np
import pytest
from fmpy import read_model_description

import flexfmu
from flexfmu.analysis import observer as obs_analysis
from flexfmu.flight.flexible import accelerations
from flexfmu.flight.params import FlexibleParams
from flexfmu.sensing.thrust_observer import (
    ThrustObserver,
    ThrustObserverParams,
    hinge_thrust,
    model,
    observe,
)

H = 1e-3
INPUTS = ("v1", "v2", "acc_x", "acc_z", "gyro")
#: quantities of a thrust or rotor model the observer must not be given
THRUST_MODEL = {"c_f", "tau_m", "k1", "k2", "R", "w_max", "z_min_ratio", "u1", "u2", "f1", "f2",
                "hover_thrust", "thrust", "a", "b", "d", "poly"}


def test_hinge_balance_is_the_equations_of_motion():
    """f_i from the hinge balance with the true moment, beta'', omega, omega' and specific force
    equals the thrust the flexible equations of motion were driven with (any pose and rates)."""
    p = FlexibleParams()
    op = ThrustObserverParams()
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = [0.3, 1.2, rng.uniform(-0.5, 0.5), *rng.uniform(-0.05, 0.05, 2)]
        qd = [*rng.uniform(-1, 1, 3), *rng.uniform(-2, 2, 2)]
        f = rng.uniform(1.0, 4.0, 2)
        a = accelerations(q, qd, f, p)
        c, s = np.cos(q[2]), np.sin(q[2])
        acc_x = c * a[0] + s * (a[1] + p.g)              # specific force in body axes (Imu)
        acc_z = -s * a[0] + c * (a[1] + p.g)
        for arm in (1, 2):
            b, bd = q[2 + arm], qd[2 + arm]
            m = p.K * b + p.c * bd
            fh = hinge_thrust(m, b, a[2 + arm], qd[2], a[2], acc_x, acc_z, arm, op)
            assert fh == pytest.approx(f[arm - 1], rel=1e-10)


def test_body_axis_model_is_rotation_and_gravity_free():
    """The observer's model (phi = 0) gives the same specific force and rates as the full
    equations at another pitch: gravity drops out of the relative motion."""
    p = FlexibleParams()
    s = np.array([0.004, -0.002, 0.3, -0.1, 0.2, 2.5, 2.0, 0.3, -0.2])
    ds, y = model(s, ThrustObserverParams())
    phi = 0.4
    a = accelerations([0, 0, phi, s[0], s[1]], [0.1, -0.2, s[4], s[2], s[3]], s[5:], p)
    c, sn = np.cos(phi), np.sin(phi)
    assert y[3] == pytest.approx(c * a[0] + sn * (a[1] + p.g), rel=1e-9)
    assert y[4] == pytest.approx(-sn * a[0] + c * (a[1] + p.g), rel=1e-9)
    assert ds[2:5] == pytest.approx([a[3], a[4], a[2]], rel=1e-9)
    assert ds[5:] == pytest.approx([0.3, -0.2, 0.0, 0.0])          # thrust rates integrate


def test_observer_holds_the_hover_and_tracks_a_thrust_step_without_noise():
    """Noiseless measurements of the hover read back the hover thrust; a step in f1 (simulated
    with the observer's own linear model) is tracked to 1e-4 N within 50 ms."""
    o = ThrustObserver()
    v = o.y0[0] * o.p.sensitivity / o.p.lever
    for _ in range(50):
        f1, f2, _, _ = o.step(v, v, 0.0, o.p.g, 0.0, H)
    assert (f1, f2) == pytest.approx((o.s0[5], o.s0[6]), abs=1e-12)
    o.reset()
    o._discretise(H)
    x = np.zeros(len(o.s0))
    x[5] = 0.2
    for k in range(50):
        y = o.y0 + o.C @ x
        f1, f2, _, _ = o.step(y[0] * o.p.sensitivity / o.p.lever, y[1] * o.p.sensitivity / o.p.lever,
                              y[3], y[4], y[2], H)
        x = o.Ad[0] @ x
    assert f1 == pytest.approx(o.s0[5] + 0.2, abs=1e-4)
    assert f2 == pytest.approx(o.s0[6], abs=1e-4)


def test_parameters_are_bench_quantities_only(fmu_dir):
    md = read_model_description(str(fmu_dir / "ThrustObserver.fmu"))
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert params and not params & THRUST_MODEL, params & THRUST_MODEL
    fields = set(ThrustObserverParams.__dataclass_fields__)
    assert fields == params and not fields & THRUST_MODEL
    assert {v.name for v in md.modelVariables if v.causality == "input"} == set(INPUTS)


def _noisy_hover(rng, n: int) -> list:
    """The observer's inputs (v1, v2, acc_x, acc_z, gyro) at the hover voltage, with noise."""
    o = ThrustObserver()
    v0 = o.y0[0] * o.p.sensitivity / o.p.lever
    return [v0 + 2e-4 * rng.standard_normal(n), v0 + 2e-4 * rng.standard_normal(n),
            0.05 * rng.standard_normal(n), 9.81 + 0.1 * rng.standard_normal(n), 0.01 * rng.standard_normal(n)]


@pytest.mark.parametrize("params", [{"q_f": 0.02, "acc_bias_z": 0.1},
                                    {"disturbance": False, "q_d_force": 9.0, "acc_bias_z": 0.1},
                                    {"m_total": 0.47, "acc_bias_z": 0.1}])
def test_fmu_equals_the_library(runner, params):
    rng = np.random.default_rng(4)
    n = 300
    cols = _noisy_hover(rng, n)
    ref = observe(*cols, H, ThrustObserverParams(**params), with_payload=True)
    r = runner("ThrustObserver", params)
    outs = ("f1_hat", "f2_hat", "beta1_hat", "beta2_hat", "payload_hat", "m_a_hat")
    assert r.get(*outs) == pytest.approx([c[0] for c in ref], abs=1e-13)
    for k in range(n - 1):
        r.set(**{name: c[k] for name, c in zip(INPUTS, cols)})
        r.step(H)
        assert r.get(*outs) == pytest.approx([c[k + 1] for c in ref], rel=1e-12, abs=1e-14), k


def test_stepper_equals_observe_and_m_total_moves_only_the_thrust():
    """The stepper and ``observe`` agree (1e-12) with m_total given; m_total = None is the bench-m_a
    observer bit for bit; with m_total the filter is the same (angles and payload_hat identical)
    and each thrust moves by (m_a_hat - m_a) times the motor mass load, linear in m_total."""
    rng = np.random.default_rng(5)
    n = 200
    cols = _noisy_hover(rng, n)
    p = ThrustObserverParams(m_total=0.47)
    ref = observe(*cols, H, p, with_payload=True)
    st = ThrustObserver(p)
    for k in range(n - 1):
        got = (*st.step(*(c[k] for c in cols), H), st.payload_hat, st.m_a_hat)
        assert got == pytest.approx([c[k + 1] for c in ref], rel=1e-12, abs=1e-14), k
    bench = observe(*cols, H, ThrustObserverParams(), with_payload=True)
    assert np.array_equal(np.array(bench), np.array(observe(*cols, H, ThrustObserverParams(m_total=None),
                                                            with_payload=True)))
    assert np.all(bench[5] == ThrustObserverParams().m_a)
    for j in (2, 3, 4):                                   # angles and payload_hat: the same filter
        assert np.array_equal(bench[j], ref[j])
    assert ref[5] == pytest.approx((0.47 - p.m_b - ref[4]) / 2, rel=1e-15)
    other = observe(*cols, H, ThrustObserverParams(m_total=0.48), with_payload=True)
    for j in (0, 1):                                      # linear in m_total: the shifts scale as 0.47 -> 0.48
        lo, hi = ref[j] - bench[j], other[j] - bench[j]
        m_lo, m_hi = ref[5] - p.m_a, other[5] - p.m_a
        assert lo[1:] / m_lo[1:] == pytest.approx(hi[1:] / m_hi[1:], rel=1e-9)
        assert np.median(lo[1:] / m_lo[1:]) == pytest.approx(p.g, rel=0.05)   # about g cos(beta) near hover


@pytest.mark.parametrize("kw, text", [({"m_total": 0.46, "disturbance": False}, "disturbance = true"),
                                      ({"m_total": 0.15}, "not above the body mass"),
                                      ({"m_total": -0.1}, "m_total")])
def test_m_total_errors_name_the_parameter(kw, text):
    from flexfmu.errors import FlexError
    with pytest.raises(FlexError, match=text):
        ThrustObserver(ThrustObserverParams(**kw))


def test_disturbance_states_are_observable():
    """(Ad, C) of the filter with the external load (12 states) and without it (9) has a full-rank
    observability matrix (states scaled to their typical size) and passes the PBH test at every
    eigenvalue of A; the load states are in the model only when ``disturbance`` is on."""
    for dist, n in ((True, 12), (False, 9)):
        o = ThrustObserver(ThrustObserverParams(disturbance=dist))
        o._discretise(H)
        assert len(o.s0) == n and o.A.shape == (n, n)
        T = np.diag([1e-3, 1e-3, 0.1, 0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 0.1, 0.1, 0.01][:n])
        Ad, C = np.linalg.solve(T, o.Ad[0] @ T), o.C @ T
        O = np.vstack([C @ np.linalg.matrix_power(Ad, k) for k in range(n)])
        assert np.linalg.matrix_rank(O, tol=1e-10 * np.linalg.norm(O)) == n, dist
        for lam in np.linalg.eigvals(o.A):
            assert np.linalg.matrix_rank(np.vstack([o.A - lam * np.eye(n), o.C])) == n, (dist, lam)


def test_external_load_is_not_read_as_thrust():
    """The full nonlinear equations of motion (flexfmu.flight.flexible.accelerations, RK4 here),
    hover thrusts held, an unknown external load switched on at 0.1 s (0.2 N along x, -0.3 N along
    z, 0.01 N m): noise-free measurements. The filter with the load states keeps the thrusts within
    1 mN after 0.4 s (measured 0.1 mN) and estimates the load (in body axes, pitch 0.03 rad);
    without them it reads the push as thrust (measured 41 / 44 mN off)."""
    from flexfmu.flight.flexible import hover_equilibrium
    p = FlexibleParams()
    op = ThrustObserverParams()
    f_h, b_h = hover_equilibrium(p)
    n, ext = 500, (0.2, -0.3, 0.01)
    y = np.array([0.0, 0.0, 0.0, b_h, b_h, 0, 0, 0, 0, 0])

    def der(y, e):
        return np.concatenate([y[5:], accelerations(y[:5], y[5:], (f_h, f_h), p, e)])

    cols = np.empty((n, 5))
    for k in range(n):
        e = ext if k * H >= 0.1 else None
        a = der(y, e)[5:]
        c, sn = np.cos(y[2]), np.sin(y[2])
        cols[k] = [(p.K * y[3] + p.c * y[8]) * op.sensitivity / op.lever,
                   (p.K * y[4] + p.c * y[9]) * op.sensitivity / op.lever,
                   c * a[0] + sn * (a[1] + p.g), -sn * a[0] + c * (a[1] + p.g), y[7]]
        k1 = der(y, e)
        k2 = der(y + H / 2 * k1, e)
        k3 = der(y + H / 2 * k2, e)
        k4 = der(y + H * k3, e)
        y = y + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(y[2]) < 0.05                                     # a small pitch over the record
    for dist, lo, hi in ((True, 0.0, 1e-3), (False, 0.02, np.inf)):
        o = ThrustObserver(ThrustObserverParams(disturbance=dist))
        for k in range(n):
            f1, f2, _, _ = o.step(*cols[k], H)
        err = max(abs(f1 - f_h), abs(f2 - f_h))
        assert lo < err < hi, (dist, f1 - f_h, f2 - f_h)
        if dist:
            d = (o.s0 + o.x)[9:]
            assert d[1] == pytest.approx(-0.3, abs=0.03) and d[0] == pytest.approx(0.2, abs=0.03), d


def test_noise_floor_at_hover_from_independent_noise():
    """Hover measurements with white noise drawn here at the thesis' readout noise and the
    ICM-42688-P densities: the estimate's rms deviation is below 0.6 mN per rotor (5 % of T2's
    11 mN thrust change; the single random-walk filter of before, q_f = 0.01 N2/s, gave 3.1 mN on
    T2), the IMM sits in its cruise mode, and the noise does not bias it."""
    p = ThrustObserverParams()
    o = ThrustObserver(p)
    rng = np.random.default_rng(11)
    n = 4000
    v0 = o.y0[0] * p.sensitivity / p.lever
    k = np.sqrt(p.imu_rate / 2)
    cols = [v0 + p.v_noise_rms * rng.standard_normal(n), v0 + p.v_noise_rms * rng.standard_normal(n),
            p.acc_noise_density * k * rng.standard_normal(n),
            p.g + p.acc_noise_density * k * rng.standard_normal(n),
            p.gyro_noise_density * k * rng.standard_normal(n)]
    f1, f2, _, _ = observe(*cols, H, p)
    for f in (f1[1000:], f2[1000:]):
        assert np.sqrt(np.mean((f - o.s0[5]) ** 2)) < 0.6e-3
        assert abs(np.mean(f - o.s0[5])) < 0.2e-3
    for k in range(n - 1):
        o.step(*(c[k] for c in cols), H)
    assert o.mode_probability < 0.05


def test_observer_on_t2_meets_the_bound(fmu_dir):
    """T2 (11 mN thrust change) for 6 s, the whole manoeuvre: rms <= 5 % of the change
    (orchestration/thrust_observer.py measures 4.21 / 4.02 % on the 10 s flight), latency < 20 ms."""
    e = obs_analysis.thrust_errors(flexfmu.simulate(obs_analysis.flight_system(2, stop=6.0), fmu_dir=fmu_dir))
    for rot in ("rotor1", "rotor2"):
        a = e[rot]
        assert a["observer_rms_percent"] <= 5.0, (rot, a)
        assert a["observer_rms_percent"] < 0.3 * a["static_rms_percent"], (rot, a)
        assert a["observer_latency_s"] < 0.020, (rot, a)


@pytest.fixture(scope="module")
def t3_runs(t3_observer_open_loop):
    """T3 (observer system) for 3.5 s: the hover and the first 2.5 s of the manoeuvre (flown once
    for this file and test_thrust_feedback.py: tests/conftest.py)."""
    return t3_observer_open_loop


@pytest.mark.parametrize("fault", ["nominal", "weak", "lag", "ground", "all"])
def test_observer_on_t3_meets_the_bounds(t3_runs, fault):
    """rms error <= 5 % of each rotor's thrust change (measured 0.5-0.9 % on 10 s with the
    external-load states, 0.3-0.5 % without), below the static calibration's (6-13 %), latency
    < 20 ms (measured <= 6 ms)."""
    e = obs_analysis.thrust_errors(t3_runs[fault])
    for rot in ("rotor1", "rotor2"):
        a = e[rot]
        assert a["observer_rms_percent"] <= 5.0, (rot, a)
        assert a["observer_rms_percent"] < 0.5 * a["static_rms_percent"], (rot, a)
        assert a["observer_latency_s"] < 0.020, (rot, a)


def test_latency_finds_a_known_delay():
    t = np.arange(0, 4, H)
    f = np.sin(2 * np.pi * 0.5 * t) + 0.3 * np.sin(2 * np.pi * 1.3 * t)
    assert obs_analysis.latency(f, f, H) == 0.0
    assert obs_analysis.latency(f[12:], f[:-12], H) == pytest.approx(0.012)


@pytest.mark.parametrize("name", ["traj1_observer", "traj2_observer", "traj3_observer", "traj3_observer_hysteresis",
                                  "hover_gust_observer"])
def test_observer_offsets_are_a_rest_calibration(name):
    """The shipped observers' IMU offsets are what a 2 s level calibration at rest of their Imu
    measures (flexfmu.sensing.imu.rest_calibration), within 4 sigma / sqrt(samples) of the true
    offsets but not equal to them (the calibration record has its own noise)."""
    from flexfmu.cosim import loader
    from flexfmu.sensing.imu import ImuParams, rest_calibration
    s = loader.load(name)
    imu = ImuParams(seed=int(s.components["imu"].parameters["seed"]))
    cal = rest_calibration(imu)
    par = s.components["observer"].parameters
    k = 4 / np.sqrt(2000)
    for key, true, std in (("acc_bias_x", imu.acc_bias_x, imu.noise_std[0]),
                           ("acc_bias_z", imu.acc_bias_z, imu.noise_std[1]),
                           ("gyro_bias", imu.gyro_bias, imu.noise_std[2])):
        assert par[key] == pytest.approx(cal[key], abs=1e-8), key
        assert 0 < abs(par[key] - true) < k * std, key


def test_observer_on_the_gust_validation_flight(fmu_dir):
    """Validation, not used for tuning: hover_gust_observer (hover, two 1-cosine gusts unknown to
    the observer, noise seeds 41-43) through fmpy. orchestration/thrust_observer.py measures
    rms 1.38 / 1.57 % of the change (static calibration 19.3 / 5.9 %), latency 6 / 6 ms: within the
    goal. Inside the gust windows 2.82 / 3.38 mN (static 51.8 / 10.1 mN), outside 1.10 / 0.56 mN
    (static 3.67 / 4.08 mN). The filter without the external-load states (``disturbance`` off,
    re-run offline on the same record) read the gusts as thrust: 4.61 / 6.92 %, 12.4 / 15.8 mN in
    the gusts, latency 25 / 35 ms; the hinge balance alone on the true signals holds to
    0.91 / 0.35 mN."""
    s = flexfmu.load_system("hover_gust_observer")
    assert s.stop == 6.0 and {"gust_x", "imu", "observer"} <= set(s.components)
    s.record.update(obs_analysis.BUDGET_COLUMNS)
    r = flexfmu.simulate(s, fmu_dir=fmu_dir)
    e, split = obs_analysis.thrust_errors(r), obs_analysis.gust_split(r)
    hb = obs_analysis.hinge_balance_error(r)
    par = {k: float(v) for k, v in s.components["observer"].parameters.items()}
    t = np.asarray(r.time)
    sel = t >= t[0] + 0.05
    old = observe(*(np.asarray(r[k]) for k in INPUTS), H, ThrustObserverParams(**par, disturbance=False))
    for i, rot in ((1, "rotor1"), (2, "rotor2")):
        a, g = e[rot], split[rot]
        assert 0.05 < a["thrust_change_N"] < 0.2, (rot, a)          # the gusts move the thrust
        # docs/thrust-observer.md: 1.38 / 1.57 %, 6 / 6 ms (the goal is 5 %, 20 ms)
        assert a["observer_rms_percent"] <= 1.6, (rot, a)
        assert a["observer_latency_s"] <= 0.008, (rot, a)
        assert a["observer_rms_percent"] < 0.5 * a["static_rms_percent"], (rot, a)
        # in the gusts: within the goal's 5 % and 2x better than the static calibration
        assert g["observer_in_gusts_rms_N"] < 0.05 * a["thrust_change_N"], (rot, g)
        assert g["observer_in_gusts_rms_N"] < 0.5 * g["static_in_gusts_rms_N"], (rot, g)
        # away from the gusts: within 1.5 % of the change and 2x better than the static calibration
        assert g["observer_outside_rms_N"] < 0.015 * a["thrust_change_N"], (rot, g)
        assert g["observer_outside_rms_N"] < g["static_outside_rms_N"] / 2, (rot, g)
        assert hb[i - 1] < 1.5e-3, (rot, hb)                          # the balance the filter now rests on
        # the filter without the load states reads the gusts as thrust: over twice the error
        f = np.asarray(r[f"f{i}"])
        old_rms = float(np.sqrt(np.mean((old[i - 1][sel] - f[sel]) ** 2)))
        assert old_rms > 2 * a["observer_rms_N"], (rot, old_rms, a)


def test_t1_validation_flight_has_other_seeds_and_its_own_rest_calibration():
    """validation_system("t1_seeds"): T1 with noise seeds the tuning flights (1, 2, 3) never used,
    and the observer's offsets from that Imu's rest calibration; an unknown name is one error."""
    from flexfmu.errors import FlexError
    from flexfmu.sensing.imu import ImuParams, rest_calibration
    s = obs_analysis.validation_system("t1_seeds", stop=2.0)
    seeds = [int(s.components[c].parameters["seed"]) for c in ("readout1", "readout2", "imu")]
    assert seeds == list(obs_analysis.VALIDATION_SEEDS) and not set(seeds) & {1, 2, 3}
    cal = rest_calibration(ImuParams(seed=seeds[2]))
    assert all(s.components["observer"].parameters[k] == pytest.approx(v, abs=1e-12) for k, v in cal.items())
    assert s.components["trajectory"].parameters["z_end"] == 2.0 and s.stop == 2.0
    assert obs_analysis.validation_system("gust", stop=20.0).stop == 6.0
    with pytest.raises(FlexError, match="validation flight 'x'"):
        obs_analysis.validation_system("x")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["t1", "t1_seeds"])
def test_t1_and_its_validation_flight_meet_the_numbers_docs_state(fmu_dir, name):
    """T1 (traj1_observer, 10 s) and its validation flight at other noise seeds, as
    orchestration/thrust_observer.py flies them: docs/thrust-observer.md states 0.82 / 0.82 % and
    0.83 / 0.86 % of the thrust change, latency 6 / 6 and 7 / 6 ms; asserted <= 0.9 % and <= 8 ms."""
    s = obs_analysis.flight_system(1) if name == "t1" else obs_analysis.validation_system("t1_seeds")
    assert s.stop == 10.0
    e = obs_analysis.thrust_errors(flexfmu.simulate(s, fmu_dir=fmu_dir))
    for rot in ("rotor1", "rotor2"):
        a = e[rot]
        assert a["observer_rms_percent"] <= 0.9, (name, rot, a)
        assert a["observer_latency_s"] <= 0.008, (name, rot, a)
        assert a["observer_rms_percent"] < 0.1 * a["static_rms_percent"], (name, rot, a)


def _one_mode_at_a_time(o: ThrustObserver, meas, h):
    """The IMM step as the observer computed it up to c0dd44b, one mode at a time (the
    reference of the stacked step): mixing, gain, likelihood, Joseph update, prediction."""
    y = o.measurements(*meas) - o.y0
    c = o.Pi.T @ o.mu
    W = o.Pi * o.mu[:, None] / c[None, :]
    xs, Ps, loglik, C, eye = [], [], np.zeros(2), o.C, np.eye(len(o.s0))
    for j in range(2):
        x0 = W[0, j] * o.xs[0] + W[1, j] * o.xs[1]
        P0 = sum(W[i, j] * (o.Ps[i] + np.outer(o.xs[i] - x0, o.xs[i] - x0)) for i in range(2))
        S = C @ P0 @ C.T + o.R
        G = np.linalg.solve(S, C @ P0).T
        nu = y - C @ x0
        loglik[j] = -0.5 * (nu @ np.linalg.solve(S, nu) + np.linalg.slogdet(S)[1])
        IG = eye - G @ C
        Pu = IG @ P0 @ IG.T + G @ o.R @ G.T
        xs.append(o.Ad[j] @ (x0 + G @ nu))
        Pn = o.Ad[j] @ Pu @ o.Ad[j].T + o.Qd[j]
        Ps.append(0.5 * (Pn + Pn.T))
    mu = np.exp(loglik - loglik.max()) * c
    return xs, Ps, mu / mu.sum()


@pytest.mark.parametrize("kw", [{}, {"disturbance": False}])
def test_stacked_step_is_the_one_mode_at_a_time_step_bit_for_bit(kw):
    """The step's two modes computed at once (stacked covariances) give the states, covariances
    and mode probabilities of the step one mode at a time, bit for bit, over 200 noisy steps."""
    o = ThrustObserver(ThrustObserverParams(**kw))
    rng = np.random.default_rng(18)
    o.step(0.0108, 0.0108, 0.0, 9.81, 0.0, H)                      # discretised, covariances set
    for k in range(200):
        meas = (0.0108 + 2e-4 * rng.normal(), 0.0108 + 2e-4 * rng.normal(), 0.2 * rng.normal(),
                9.81 + 0.2 * rng.normal(), 0.02 * rng.normal())
        xs, Ps, mu = _one_mode_at_a_time(o, meas, H)
        o.step(*meas, H)
        for j in range(2):
            assert np.array_equal(o.xs[j], xs[j]) and np.array_equal(o.Ps[j], Ps[j]), (k, j)
        assert np.array_equal(o.mu, mu), k
