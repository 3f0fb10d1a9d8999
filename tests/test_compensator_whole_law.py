"""Issue 17 item 4: the compensator a diagnosis writes inverts the whole fitted hysteresis law.

The generator is written here, apart from the project's chain, its candidates,
``tests/independent_bench.py`` and ``tests/test_diagnose_precision.py``: the force at the motor
reaches the hinge through the thesis' clamped-arm mode (21.3 Hz, logarithmic decrement 0.1094,
scipy ``lsim``), one strain per newton (Eq. 3.12 with the thesis' design-2 numbers), Eq. 5.2's
linearised bridge, with a **Duhem (Coleman-Hodgdon) loop** on the strain: on the
centred, normalised ratio ``u``

    dy = c f'(u) du + alpha |du| (f(u) - y),    f(u) = tanh(k u) / tanh(k)

a rate-independent loop around the saturating backbone ``f`` (its centre line), running
counter-clockwise in force-vs-output (the output lags: ``c < 1``), its width about
``2 (1 - c) f'(u) / alpha``: 4-10 % of full scale. Neither play operators nor a polynomial:
not the candidates' form. Noise and acquisition are the thesis rig's (gain 1: 5 V, 21 bits,
+-0.1 V; gain 50: 2 V, 16 bits, +-0.8 V; bridge noise 5.75 uV rms).

Asserted, per record (two sines, two sweeps, both rig gains): the record is diagnosed
``hysteresis`` and, on the held-out last 30 % of the record, the rms error of the compensated
force against the force that reaches the hinge is at most half that of the uncompensated
reading, both read with the same linear calibration (the diagnosis' ``scale_in``, V/N). The
compensated force is the HysteresisCompensator's law (:func:`flexfmu.sensing.hysteresis.
compensate_voltage` with the whole fitted law) and, on one record, the FMU through fmpy.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

E, GF = 2.3e9, -4.6741                   # the thesis' modulus [Pa] and design-2 gauge factor (5.2.2)
LS, LC, B, D, ECC = 0.019, 0.1445, 0.013, 0.013, 0.0065   # design 2 [m]
STRAIN_PER_N = ECC * (3 * LS + 8 * LC) / (8 * E * B * D ** 3 / 12.0)   # Eq. 3.12 [1/N]
RIGS = {1: dict(excitation=5.0, gain=1.0, bits=21, rng=0.1, fs=100.0),
        50: dict(excitation=2.0, gain=50.0, bits=16, rng=0.8, fs=200.0)}
NOISE = 5.75e-6                           # bridge noise rms [V] (-104.8 dB, thesis Fig. 5.11)
F_D, LOG_DEC = 21.3, 0.1094


def hinge_force(t, f):
    """The force that reaches the hinge: a unit-gain second-order mode at the arm's f_d, decrement."""
    from scipy.signal import lsim
    zeta = LOG_DEC / math.sqrt(4 * math.pi ** 2 + LOG_DEC ** 2)
    wn = 2 * math.pi * F_D / math.sqrt(1 - zeta ** 2)
    return lsim(([wn * wn], [1.0, 2 * zeta * wn, wn * wn]), f, t)[1]


def profile(kind, fs):
    if kind == "sine":                    # 0-12 N at 0.25 Hz, 24 s
        t = np.arange(int(24 * fs) + 1) / fs
        return t, 6.0 * (1.0 - np.cos(2 * np.pi * 0.25 * t))
    periods = [5.0, 4.0, 3.0, 2.5, 2.0, 1.6, 1.3, 5.0, 3.0, 2.0]     # a sweep, down and again
    edges = np.concatenate(([0.0], np.cumsum(periods)))
    t = np.arange(int(edges[-1] * fs) + 1) / fs
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(periods) - 1)
    ph = (t - edges[k]) / np.asarray(periods)[k]
    return t, 6.0 * (1.0 - np.cos(2 * np.pi * ph))


def duhem(x, k=0.9, c=0.55, alpha=9.0, sub=8):
    """The Duhem loop (module docstring) on the ratio ``x``, centred on its mid-span, normalised
    by the half span; integrated on a ``sub``-times finer grid (explicit, linear in between)."""
    mid, half = 0.5 * (x.max() + x.min()), 0.5 * float(np.ptp(x))
    u = (x - mid) / half
    tk = math.tanh(k)
    f = lambda v: math.tanh(k * v) / tk                         # noqa: E731
    df = lambda v: k * (1.0 - math.tanh(k * v) ** 2) / tk       # noqa: E731
    y = np.empty_like(u)
    yk = f(u[0])
    y[0] = yk
    for i in range(1, u.size):
        du = (u[i] - u[i - 1]) / sub
        for j in range(sub):
            v = u[i - 1] + (j + 0.5) * du
            yk += c * df(v) * du + alpha * abs(du) * (f(v) - yk)
        y[i] = yk
    return mid + half * y


def make(spec, seed):
    """(t, force at the motor, force at the hinge, voltage, rig) of ``(profile, rig gain)``."""
    prof, g = spec
    rig = RIGS[g]
    rng = np.random.default_rng(seed)
    t, f = profile(prof, rig["fs"])
    fh = hinge_force(t, f)
    eps = duhem(STRAIN_PER_N * fh)                              # the material's loop, on the strain
    ratio = -GF * eps / 2.0            # Eq. 5.2, positive for a positive force (GF < 0: top gauge compressed)
    v = rig["gain"] * (rig["excitation"] * ratio + NOISE * rng.standard_normal(t.size))
    lsb = 2 * rig["rng"] / 2 ** rig["bits"]
    v = np.clip(np.round(np.clip(v, -rig["rng"], rig["rng"]) / lsb), -2 ** (rig["bits"] - 1),
                2 ** (rig["bits"] - 1) - 1) * lsb
    return t, f + 2e-3 * rng.standard_normal(t.size), fh, v, rig


def signed_area(x, y):
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_the_generator_runs_counter_clockwise_and_saturates():
    """The loop runs counter-clockwise in force-vs-output (the output lags), its width is 4-10 %
    of full scale, and its centre line saturates (the mid-span slope above the chord's)."""
    t = np.linspace(0, 8, 4001)
    x = 0.5 * (1 - np.cos(2 * np.pi * 0.25 * t))
    y = duhem(x)
    sel = t >= 4
    assert signed_area(x[sel], y[sel]) > 0
    up, down = sel & (np.gradient(x) > 0), sel & (np.gradient(x) < 0)
    at = lambda m, x0: float(np.interp(x0, *zip(*sorted(zip(x[m], y[m])))))   # noqa: E731
    width = at(down, 0.5) - at(up, 0.5)
    assert 0.04 < width < 0.10, width
    centre = lambda x0: 0.5 * (at(up, x0) + at(down, x0))                    # noqa: E731
    assert (centre(0.55) - centre(0.45)) / 0.1 > 1.1                          # steeper than the chord


RECORDS = [("sine", 1), ("sweep", 50), ("sine", 50), ("sweep", 1)]


def _write(tmp, name, t, f, v, rig):
    csv = tmp / f"{name}.csv"
    np.savetxt(csv, np.column_stack([t, f, v]), delimiter=",", header="time,force,voltage",
               comments="", fmt=("%.6f", "%.6f", "%.10g"))
    (tmp / f"{name}.toml").write_text(
        'setup = "bench"\nsensor = "design2"\n\n[columns]\ntime = "time"\nforce = "force"\n'
        f'voltage = "voltage"\n\n[readout]\nexcitation = {rig["excitation"]}\ngain = {rig["gain"]}\n')
    return csv


def _rms(e):
    return float(np.sqrt(np.mean(np.asarray(e) ** 2)))


@pytest.fixture(scope="module")
def diagnosed(tmp_path_factory):
    """Each record diagnosed once: (t, force at the hinge, voltage, diagnosis, compensator file)."""
    from flexfmu.diagnosis import compensator
    from flexfmu.diagnosis.api import fit
    from flexfmu.sensing.measurement import read
    tmp = tmp_path_factory.mktemp("whole_law")
    out = {}
    for i, spec in enumerate(RECORDS):
        t, f, fh, v, rig = make(spec, seed=i + 3)
        d = fit(read(_write(tmp, f"r{i}", t, f, v, rig)))
        out[spec] = (t, fh, v, d, compensator.parameters(d))
    return out


def _errors(values, t, fh, v, sel):
    """(uncompensated, compensated) rms force error [N] on ``sel``, both read with the bench's
    linear calibration ``scale_out`` [V/N] (the compensator's output is at that scale)."""
    from flexfmu.sensing import hysteresis
    law = hysteresis.law_from_parameters(values)
    comp = hysteresis.compensate_voltage(law, v, values["scale_in"], values["scale_out"])
    cal = values["scale_out"]
    return _rms(v[sel] / cal - fh[sel]), _rms(comp[sel] / cal - fh[sel])


@pytest.mark.slow
@pytest.mark.parametrize("spec", RECORDS, ids=[f"{p}-gain{g}" for p, g in RECORDS])
def test_the_compensator_halves_the_held_out_force_error(diagnosed, spec):
    """Named ``hysteresis`` with the saturating centre line, and on the held-out last 30 % the
    whole law's inverse at least halves the rms force error (measured 0.38 -> 0.025 N on each)."""
    t, fh, v, d, values = diagnosed[spec]
    assert d.cause == "hysteresis", (d.cause, d.ranking[:3])
    assert "saturating" in d.extras["hysteresis_form"]
    assert values["nonlinearity2"] != 0.0 and values["nonlinearity3"] != 0.0     # the map is in the file
    held = t > t[0] + 0.7 * (t[-1] - t[0])
    e_raw, e_comp = _errors(values, t, fh, v, held)
    assert 2.0 * e_comp <= e_raw, (e_raw, e_comp, d.parameters)


@pytest.mark.slow
def test_the_compensator_holds_on_another_record_of_the_gauge(diagnosed):
    """The compensator of the gain-1 sine, on the whole gain-1 sweep (a record it never saw,
    another profile, other rates): the error at least halved in every third of the record."""
    _, _, _, _, values = diagnosed[("sine", 1)]
    t, fh, v, _, _ = diagnosed[("sweep", 1)]
    for k in range(3):
        sel = (t >= t[-1] * k / 3) & (t <= t[-1] * (k + 1) / 3)
        e_raw, e_comp = _errors(values, t, fh, v, sel)
        assert 2.0 * e_comp <= e_raw, (k, e_raw, e_comp)


@pytest.mark.slow
def test_the_fmu_inverts_the_whole_law(diagnosed, fmu_dir, runner):
    """The HysteresisCompensator FMU (through fmpy) with the file's parameters, the output map
    among them, equals the library's whole-law compensation sample by sample."""
    from flexfmu.diagnosis import compensator
    from flexfmu.sensing import hysteresis
    t, fh, v, d, values = diagnosed[("sine", 1)]
    v = v[:400]
    r = runner("HysteresisCompensator", compensator.fmu_parameters(values))
    r.set(v_in=v[0])
    got = [r.get("v_out")[0]]
    for x in v[1:]:
        r.set(v_in=x)
        r.step(0.01)
        got.append(r.get("v_out")[0])
    ref = hysteresis.compensate_voltage(hysteresis.law_from_parameters(values), v, values["scale_in"],
                                        values["scale_out"])
    assert np.array(got) == pytest.approx(ref, rel=1e-9, abs=1e-12)
    plays_only = hysteresis.compensate_voltage(hysteresis.from_parameters(values), v, values["scale_in"],
                                               values["scale_out"])
    assert np.max(np.abs(plays_only - ref)) > 10 * np.max(np.abs(ref)) * 1e-3    # the map does something


def test_the_output_map_inverse_is_exact_on_its_rising_branch():
    """OutputMap.inverse undoes OutputMap.forward on the branch where the map rises, and a
    reading beyond the branch's reach saturates at its end (no NaN)."""
    from flexfmu.sensing.hysteresis import OutputMap
    m = OutputMap(2.8, -1.87, 12.0, 0.3)
    lo, hi = m.monotone_interval()
    x = np.linspace(max(lo, -30.0), 0.999 * hi, 201)       # (at the end the slope is 0)
    assert np.all(np.diff(m.forward(x)) > 0)
    assert m.inverse(m.forward(x)) == pytest.approx(x, abs=1e-9)
    assert float(m.inverse(1e6)) == pytest.approx(hi, rel=1e-9)
