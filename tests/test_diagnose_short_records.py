"""Short bench records: name only what is there (issue 17 items 1, 2 and 4).

The generator is written here, apart from the project's chain and its candidates (and from
``tests/test_diagnose_precision.py``'s and ``tests/independent_bench.py``'s effect forms): the force
drives a second-order mode of the thesis' clamped arm (21.3 Hz, decrement 0.1094) integrated by
scipy's ``lsim`` on a 1 kHz grid and sampled at the record's rate; the strain is Eq. 3.12's per
newton, the bridge Eq. 5.2's, the acquisition the thesis rig's at gain 1 (5 V, 21 bits, +-0.1 V)
with 5.75 uV rms of bridge noise (Fig. 5.11) or three times that. Records are 8-15 s at 100 or
200 Hz, on a stair of 1 s dwells (each step a 60 ms raised-cosine ramp, as an actuator moves a
load) or a 0.5 Hz sine, each with one hidden effect in a form no candidate has:

* hysteresis: a Bouc-Wen loop (n = 1, saturating branches) and a Preisach model of relays on a
  truncated triangle, each with its straight trend removed (no gain change), counter-clockwise;
* offset drift: an exponential warm-up (thermal, tau 4-8 s, not the candidates' linear or
  ``drift_tau`` form of the Readout: the generator adds it to the bridge ratio);
* no effect at all.

Asserted (``docs/diagnosis.md``, "Short records"):

* no more than 1 wrong name over the set, counting every name of a pair that is not there
  (``MAX_WRONG``); the hidden effect named on every record that has one but the Bouc-Wen stair
  (``KNOWN_MISS``, named ``creep``: asserted to be exactly that); ``none`` or ``unexplained``
  where there is no effect;
* the pure-delay and lag-plus-delay records of ``tests/test_diagnose_precision.py``: the delay
  candidate's chosen form is ``pure`` (its 1.3 ms lag removes 0.016 of the pure delay's error
  beyond noise) and ``lag_delay`` (8.0 ms: 0.475) (``candidates.form_unresolved``);
* the noise estimate on a 200 Hz stair whose residual rings at the arm's mode is within 25 % of
  the noise added (it was 7.6 times it: ``statistics.noise_rms``);
* the lead's 12 s, 200 Hz stair of the project's own hysteresis (a regression guard only: the
  record is made by the project's own equations): the fitted resonance is not the mode the
  record shows (``candidates.resonance_unseen``).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.diagnosis.api import fit as diagnose
from flexfmu.sensing.measurement import read

# ------------------------------------------------------------------ the generator (written apart)

E, GF = 2.3e9, -4.6741                   # the thesis' modulus [Pa] and design-2 gauge factor
LS, LC, B, D, ECC = 0.019, 0.1445, 0.013, 0.013, 0.0065   # design 2 [m]
STRAIN_PER_N = ECC * (3 * LS + 8 * LC) / (8 * E * B * D ** 3 / 12.0)   # Eq. 3.12 [1/N]
F_D, LOG_DEC = 21.3, 0.1094              # the clamped arm's measured mode (thesis 5.3)
EXC, BITS, RANGE, NOISE = 5.0, 21, 0.1, 5.75e-6
FINE = 1000.0                            # the generator's own grid [Hz]
MAX_WRONG = 1                            # wrong names over the whole set


def force(kind, t):
    """[N] on ``t``: a stair 2-12-2 N with 1 s dwells and 60 ms raised-cosine ramps, or 0-12 N at 0.5 Hz."""
    if kind == "sine":
        return 6.0 * (1.0 - np.cos(2 * np.pi * 0.5 * t))
    levels = [2, 4, 6, 8, 10, 12, 10, 8, 6, 4, 2, 4, 6, 8, 10]
    f = np.full(t.shape, 2.0)
    for k in range(1, len(levels)):
        s = np.clip((t - k * 1.0) / 0.06, 0.0, 1.0)
        f += (levels[k] - levels[k - 1]) * 0.5 * (1 - np.cos(np.pi * s))
    return f


def arm(t, f):
    from scipy.signal import lsim
    zeta = LOG_DEC / math.sqrt(4 * math.pi ** 2 + LOG_DEC ** 2)
    wn = 2 * math.pi * F_D / math.sqrt(1 - zeta ** 2)
    return lsim(([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2]), f - f[0], t)[1] + f[0]


def bouc_wen(u, rho=8.0):
    """Bouc-Wen (n = 1, A = 1, beta = gamma = rho / 2): dz = du (1 - (beta sgn(du z) + gamma) |z|)."""
    z = np.zeros_like(u)
    for k in range(1, u.size):
        du = (u[k] - u[k - 1]) / 4
        zk = z[k - 1]
        for _ in range(4):
            zk += du * (1 - 0.5 * rho * (np.sign(du * zk) + 1) * abs(zk))
        z[k] = zk
    return z


def preisach(u, n=40):
    """Relays (alpha > beta) on the triangle over 0..1 with alpha - beta <= 0.5, +1 above alpha, -1 below beta."""
    a, b = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    keep = (a > b + 1e-9) & (a - b <= 0.5)
    a, b = a[keep], b[keep]
    s = np.where(u[0] >= 0.5 * (a + b), 1.0, -1.0)
    out = np.empty_like(u)
    for k, v in enumerate(u):
        s = np.where(v >= a, 1.0, np.where(v <= b, -1.0, s))
        out[k] = s.mean()
    return out


def apply(effect, t, x, rng):
    """The bridge ratio ``x`` with ``effect`` (name) applied; ``t`` from 0 [s]."""
    xs = float(np.ptp(x))
    if effect in ("bouc_wen", "preisach"):
        u = (x - x.min()) / xs
        z = bouc_wen(u) if effect == "bouc_wen" else preisach(u)
        z = z - np.polyval(np.polyfit(u, z, 1), u)
        area = 0.5 * float(np.sum(u[:-1] * z[1:] - u[1:] * z[:-1]))
        return x + np.sign(area or 1.0) * float(rng.uniform(0.04, 0.07)) * xs * z / float(np.ptp(z))
    if effect == "exp_drift":
        tau = float(rng.uniform(4.0, 8.0))
        return x + float(rng.choice([-1, 1]) * rng.uniform(0.02, 0.04)) * xs * (1 - np.exp(-t / tau))
    return x


#: (name, effect, cause it is, profile, seconds, rate [Hz], noise factor)
RECORDS = [
    ("bw_sine", "bouc_wen", "hysteresis", "sine", 10.0, 200.0, 1),
    ("bw_stair", "bouc_wen", "hysteresis", "stair", 14.0, 100.0, 3),
    ("preisach_sine", "preisach", "hysteresis", "sine", 10.0, 100.0, 3),
    ("drift_stair", "exp_drift", "offset_drift", "stair", 14.0, 200.0, 1),
    ("drift_sine", "exp_drift", "offset_drift", "sine", 10.0, 100.0, 3),
    ("none_stair", "none", None, "stair", 14.0, 200.0, 3),
    ("none_sine", "none", None, "sine", 8.0, 100.0, 1),
]


def make(tmp, spec, seed=0):
    name, effect, _, prof, seconds, rate, k = spec
    rng = np.random.default_rng([seed, len(name), sum(map(ord, name))])
    tf = np.arange(int(round(seconds * FINE)) + 1) / FINE
    ff = force(prof, tf)
    every = int(round(FINE / rate))
    t, f = tf[::every], ff[::every]
    x = apply(effect, t, -GF * STRAIN_PER_N * arm(tf, ff)[::every] / 2.0, rng)
    v = EXC * x + k * NOISE * rng.standard_normal(t.size)
    lsb = 2 * RANGE / 2 ** BITS
    v = np.round(np.clip(v, -RANGE, RANGE) / lsb) * lsb
    f_rec = f + 2e-3 * rng.standard_normal(t.size)          # a load cell's own noise
    csv = tmp / f"{name}.csv"
    np.savetxt(csv, np.column_stack([t, f_rec, v]), delimiter=",", header="time,force,voltage",
               comments="", fmt=("%.6f", "%.6f", "%.10g"))
    (tmp / f"{name}.toml").write_text(
        'setup = "bench"\nsensor = "design2"\n\n[columns]\ntime = "time"\nforce = "force"\n'
        f'voltage = "voltage"\n\n[readout]\nexcitation = {EXC}\ngain = 1.0\n')
    return csv


def wrong_names(truth, cause):
    named = set() if cause in ("none", "unexplained") else set(cause.split("+"))
    return sorted(named - ({truth} if truth else set()))


@pytest.fixture(scope="module")
def verdicts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("short")
    out = {}
    for spec in RECORDS:
        m = read(make(tmp, spec))
        d = diagnose(m)
        j = d.as_json()
        out[spec[0]] = (spec[2], j, m, d)
        print(spec[0], spec[2], "->", j["cause"], f"gain {j['gain']:.3f}, noise {j['noise_rms']:.3g}")
    return out


#: the record whose hidden effect is missed (docs/diagnosis.md, "Short records"): a Bouc-Wen loop on
#: the 1 s stair, named ``creep`` by the held-out fit (the holds test finds no plateau of 1 s). The
#: loop loses its memory to the arm's ringing after each 60 ms ramp (its minor loops do not close),
#: so the output settles during each hold as the ringing dies out; two creep time constants (74 ms,
#: 0.39 s) fit that better than any play model (held-out gain 0.78 against 0.22), and the creep's
#: slowest time constant is the ringing's decay time: ``candidates.creep_within_ringing`` says so
KNOWN_MISS = {"bw_stair": "creep"}


@pytest.mark.slow
def test_short_records_name_the_hidden_cause_and_nothing_else(verdicts):
    wrong = {k: wrong_names(tr, j["cause"]) for k, (tr, j, *_) in verdicts.items() if wrong_names(tr, j["cause"])}
    assert sum(len(v) for v in wrong.values()) <= MAX_WRONG, wrong
    missed = {k: j["cause"] for k, (tr, j, *_) in verdicts.items() if tr and tr not in j["cause"].split("+")}
    assert missed == KNOWN_MISS, missed
    # no record without an effect gets a cause: both are `none` (with the ranking on the pooled 5-fold
    # and its effective-sample threshold; the sine was `unexplained` on the tail)
    for k, (tr, j, *_) in verdicts.items():
        if tr is None:
            assert j["cause"] == "none", (k, j["cause"])
    # the miss is flagged as ambiguous: the creep settles no slower than the record's ringing dies out
    from flexfmu.diagnosis.bench.candidates import creep_within_ringing
    _, _, m, d = verdicts["bw_stair"]
    note = creep_within_ringing(d.fits["creep"], m.t, m.u, m.y, d.noise)
    assert note and "ends with the ringing" in note, note
    # and the diagnosis says so, and searches no second effect on that creep's residual (before:
    # creep+nonlinearity, the misattributed loop's shape taken for a second effect)
    j = verdicts["bw_stair"][1]
    assert j["cause"] == "creep" and j["ambiguous"]["creep"] == note, (j["cause"], j.get("ambiguous"))
    assert "pair_search" not in j


# ------------------------------------------------------------------ why: the Bouc-Wen loop on the ringing

def test_the_generators_bouc_wen_loop_settles_on_the_ringing_and_forgets_its_branch():
    """The generator's Bouc-Wen on the bw_stair input (noise-free, in units of the record's noise):
    on the force the arm rings with, the effect changes by more than 20 noise rms during every
    hold and its branch (the hold-end difference between the falling and the rising visits of
    4-8 N) is under 0.2 of what the same loop keeps on the force without ringing (more than 40
    noise rms), where it moves by less than 0.5 noise rms during a hold. Each is scaled by the
    generator to the same peak-to-peak. Measured (this draw): 24.8-25.5 noise rms per hold, a
    branch of 6.1-6.3 against 61-66 (0.10 of it), 0.0 without ringing."""
    spec = next(s for s in RECORDS if s[0] == "bw_stair")
    tf = np.arange(int(round(spec[4] * FINE)) + 1) / FINE
    ff = force("stair", tf)
    t = tf[::10]
    noise = spec[6] * NOISE / EXC
    x_ring = -GF * STRAIN_PER_N * arm(tf, ff)[::10] / 2.0
    x_still = -GF * STRAIN_PER_N * ff[::10] / 2.0
    out = {}
    for key, x in (("ring", x_ring), ("still", x_still)):
        e = apply("bouc_wen", t, x, np.random.default_rng(0)) - x
        hold = [(e[(t >= k + 0.06) & (t < k + 0.11)].mean() - e[(t > k + 0.85) & (t < k + 1.0)].mean()) / noise
                for k in range(1, 14)]
        end = {k: e[(t > k + 0.85) & (t < k + 1.0)].mean() / noise for k in range(1, 14)}
        out[key] = (np.abs(hold), {lv: end[b] - end[a] for lv, a, b in ((4, 1, 9), (6, 2, 8), (8, 3, 7))})
    assert out["ring"][0].min() > 20 and out["still"][0].max() < 0.5, (out["ring"][0], out["still"][0])
    for lv, branch in out["still"][1].items():
        assert abs(branch) > 40 and abs(out["ring"][1][lv]) < 0.2 * abs(branch), (lv, out)


# ------------------------------------------------------------------ a lag the record cannot resolve

def _delay_fit(tmp, name):
    """The delay candidate alone (both forms, the choice of ``candidates.choose_form``) on the record
    ``name`` of tests/test_diagnose_precision.py, fitted on its first 70 % as the diagnosis does."""
    import test_diagnose_precision as precision

    from flexfmu.diagnosis.bench import candidates, replay
    from flexfmu.diagnosis.selection import FIT_FRACTION, SENSITIVITY_TOLERANCE
    csv, _ = precision.make(tmp, next(s for s in precision.SINGLES if s[0] == name))
    m = read(csv)
    grid = replay.bench_grid(m)
    acq = replay.bench_readout(m, grid)
    chain = candidates.BenchChain(grid.t, grid.from_record(m.u), m.design, m.excitation, m.gain,
                                  every=grid.every, bridge_fields=m.readout, **acq.chain_fields())
    train = m.t <= m.t[0] + FIT_FRACTION * (m.t[-1] - m.t[0])
    f = candidates.fit(chain, m.y, train, "delay", to_record=grid.to_record,
                       hints={"sensitivity_tolerance": SENSITIVITY_TOLERANCE})
    pure, lag = candidates.form_fit(f, "delay"), candidates.form_fit(f, "delay:lag")
    return f, candidates.lag_excess_gain(lag, pure, m.y, train, grid.to_record)


def test_a_lag_is_named_only_where_the_record_resolves_it(tmp_path):
    """The precision test's pure FFT delay (22.26 ms, 100 Hz sweep): the lag form passes the F test
    on model error (p 7e-9) but removes 0.016 of the pure delay's error beyond noise: ``pure``. The
    8.0 ms lag before 34.4 ms (200 Hz): ``lag_delay``, removing 0.2 or more."""
    from flexfmu.diagnosis.bench.candidates import LAG_MIN_EXCESS_GAIN
    f, g = _delay_fit(tmp_path, "delay_pure")
    assert f.parameters["form"] == "pure" and g < 0.1, (f.parameters, g)
    assert "not resolvable" in f.message
    assert f.parameters["delay"] == pytest.approx(0.02226, abs=1e-3)
    f, g = _delay_fit(tmp_path, "delay_lag")
    assert f.parameters["form"] == "lag_delay" and g >= LAG_MIN_EXCESS_GAIN, (f.parameters, g)
    assert f.parameters["delay"] + f.parameters["lag"] == pytest.approx(0.0424, abs=3e-3)


# ------------------------------------------------------------------ the noise estimate

def test_the_noise_estimate_ignores_ringing_near_the_sample_rate():
    """White noise reads the same at every order; a residual that rings at a tenth of the sample
    rate (the arm's 21.3 Hz on 200 Hz) inflates the second differences, not the sixth."""
    from flexfmu.diagnosis.statistics import noise_d2, noise_rms
    rng = np.random.default_rng(4)
    t = np.arange(2401) / 200.0
    n = 5.75e-6 * rng.standard_normal(t.size)
    assert noise_rms(n) == pytest.approx(5.75e-6, rel=0.06)
    ring = sum(1e-3 * np.exp(-(t - a) / 0.4) * np.sin(2 * np.pi * 21.3 * (t - a)) * (t >= a)
               for a in np.arange(0.0, 12.0, 1.09))
    assert noise_d2(n + ring)[1] > 3 * 5.75e-6          # what the estimator read before
    assert noise_rms(n + ring) == pytest.approx(5.75e-6, rel=0.25)


# ------------------------------------------------------------------ the lead's case: a regression guard

def _own_hysteresis_record(tmp):
    """12 s at 200 Hz, a stair of 1.09 s dwells with jumps, the project's own hysteresis (fraction
    0.15, span 0.3) through the project's chain on the record's grid, 5.75 uV of noise. Made by the
    project's own equations: a regression guard, not evidence."""
    from flexfmu.diagnosis.bench.candidates import BenchChain, Config
    from flexfmu.sensing import beam
    from flexfmu.sensing import rig as bench
    from flexfmu.sensing.measurement import write_bench
    t = np.arange(2401) / 200.0
    f = bench.stair(t, dwell=12.0 / 11)
    truth = Config(sensor_variant="hysteresis", sensor={"hysteresis_fraction": 0.15, "hysteresis_span": 0.3})
    y = BenchChain(t, f, beam.PRESETS["design2"]).voltage(truth)
    return read(write_bench(tmp, "own", t, f, y + np.random.default_rng(0).standard_normal(t.size) * NOISE))


@pytest.fixture(scope="module")
def own(tmp_path_factory):
    m = _own_hysteresis_record(tmp_path_factory.mktemp("own"))
    return m, diagnose(m)


def test_own_hysteresis_stair_noise_and_resonance(own):
    """The noise estimate is the noise added (it was 4.36e-5 V, 7.6x); the resonance the fit finds
    (21.42 Hz, decrement 0.125: the timing of the record's 5 ms ramps against the replay's held
    jumps) is not the mode the record rings at after its steps (21.30 Hz, 0.111: the rig's)."""
    from flexfmu.diagnosis.bench.candidates import resonance_unseen
    m, d = own
    assert d.noise == pytest.approx(NOISE, rel=0.25)
    why = resonance_unseen(d.fits["resonance"], m.t, m.u, m.y, d.noise)
    assert why and "rig's own mode" in why, why
    assert d.fits["hysteresis"].parameters["fraction"] == pytest.approx(0.15, abs=0.03)


def test_own_hysteresis_stair_is_named_hysteresis(own):
    m, d = own
    assert d.cause == "hysteresis", d.ranking[:3]
    assert "resonance" in d.extras["not_physical"]


def test_a_resonance_the_record_rings_at_is_seen():
    """A record whose arm rings at 9 Hz, decrement 0.2 (not the rig's): the fitted mode is what it shows."""
    from flexfmu.diagnosis.bench.candidates import BenchChain, Config, Fit, resonance_unseen
    from flexfmu.sensing import beam
    from flexfmu.sensing import rig as bench
    t = np.arange(2401) / 200.0
    f = bench.stair(t, dwell=12.0 / 11)
    y = BenchChain(t, f, beam.PRESETS["design2"]).voltage(Config(arm={"f_d": 9.0, "log_decrement": 0.2}))
    y = y + np.random.default_rng(1).standard_normal(t.size) * NOISE
    seen = Fit("resonance", 2, {"f_d": 9.02, "log_decrement": 0.21}, Config(), None)
    assert resonance_unseen(seen, t, f, y, NOISE) is None
    near_rig = Fit("resonance", 2, {"f_d": 21.0, "log_decrement": 0.1}, Config(), None)
    assert "not the mode the record shows" in resonance_unseen(near_rig, t, f, y, NOISE)
    # a sine shows no free ringing: the check cannot tell, the fit stands
    ts = np.arange(2001) / 200.0
    fs = 6.0 * (1 - np.cos(2 * np.pi * 0.5 * ts))
    ys = BenchChain(ts, fs, beam.PRESETS["design2"]).voltage(Config())
    assert resonance_unseen(seen, ts, fs, ys, NOISE) is None


def test_a_creep_that_ends_with_the_ringing_is_flagged():
    """``candidates.creep_within_ringing`` on a stair through the project's chain (the rig's mode:
    21.3 Hz, decrement 0.1094, decay time 0.429 s): a creep of 0.39 s and 74 ms is flagged, one of
    2 s is not, nor a power-law creep, another cause, or any creep on a sine (no free ringing)."""
    from flexfmu.diagnosis.bench.candidates import RINGING_SETTLE, BenchChain, Config, Fit, creep_within_ringing
    from flexfmu.sensing import beam
    from flexfmu.sensing import rig as bench
    t = np.arange(2401) / 200.0
    f = bench.stair(t, dwell=12.0 / 11)
    y = BenchChain(t, f, beam.PRESETS["design2"]).voltage(Config())
    y = y + np.random.default_rng(2).standard_normal(t.size) * NOISE
    assert RINGING_SETTLE == 1.2

    def creep(**p):
        return Fit("creep", 3, p, Config(), None)
    note = creep_within_ringing(creep(tau=0.39, tau2=0.074, form="two_time_constants"), t, f, y, NOISE)
    assert note and "ends with the ringing" in note, note
    assert creep_within_ringing(creep(tau=2.0, form="one_time_constant"), t, f, y, NOISE) is None
    assert creep_within_ringing(creep(tau=0.07, tau2=1.5, form="two_time_constants"), t, f, y, NOISE) is None
    assert creep_within_ringing(creep(exponent=0.3, form="power_law"), t, f, y, NOISE) is None
    assert creep_within_ringing(Fit("resonance", 2, {"tau": 0.3}, Config(), None), t, f, y, NOISE) is None
    ts = np.arange(2001) / 200.0
    fs = 6.0 * (1 - np.cos(2 * np.pi * 0.5 * ts))
    ys = BenchChain(ts, fs, beam.PRESETS["design2"]).voltage(Config())
    assert creep_within_ringing(creep(tau=0.39, form="one_time_constant"), ts, fs, ys, NOISE) is None
