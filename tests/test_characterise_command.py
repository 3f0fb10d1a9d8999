"""``flexfmu characterise`` (issue 3): gauge factor, SINAD, noise, impulse metrics and the plots from
simulated bench measurements (``flexfmu bench``), record kinds, and clean failures."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from closed_forms import half_bridge_slope

from flexfmu.cli import main
from flexfmu.sensing import beam, bridge
from flexfmu.sensing import rig as bench
from flexfmu.sensing.characterise import record_kind
from flexfmu.sensing.strain_sensor import StrainSensor, StrainSensorParams

GF = -4.6741
#: relative sensitivity of the half bridge with Table 4.5's gauges against Eq. 5.2
RATIO = 4 * 108.5e3 * 84.5e3 / (108.5e3 + 84.5e3) ** 2
PNG = b"\x89PNG\r\n\x1a\n"
D2 = beam.PRESETS["design2"]
SPN = beam.strain_per_newton(D2)
#: the exact half bridge's slope at the sine's mid-force 6 N over its slope at zero load (Table 4.5
#: resistances): 1.001257. A least-squares line through a symmetric sine has the slope at the mid
#: point (the curvature term is uncorrelated with F), so the fitted gauge factor is this much high
CURVATURE = half_bridge_slope(6 * SPN, GF, 5.0, 108.5e3, 84.5e3) / half_bridge_slope(0.0, GF, 5.0, 108.5e3, 84.5e3)
#: the clamped arm's in-phase gain at 0.2 Hz, 1 + (f/f_n)^2 (f_n = 21.3 Hz)
ARM_GAIN = 1 + (0.2 / 21.3) ** 2
#: the 12 N sine's fundamental at the bridge: 6 N at 2.0739 mV/N (the slope at 6 N), -41.11 dB re 1 V^2
SIGNAL_DB = 10 * math.log10((6 * half_bridge_slope(6 * SPN, GF, 5.0, 108.5e3, 84.5e3) * SPN) ** 2 / 2)
#: the bridge's second harmonic: V = B'(e_m) [(e - e_m) + (B''/2B')(e - e_m)^2], B''/B' = 2 |GF| (R_t -
#: R_b)/(R_t + R_b), on e - e_m = -6 N * SPN cos: 3.14e-4 of the fundamental, -70.0 dBc
HARMONIC_DBC = 20 * math.log10(abs(GF) * (108.5 - 84.5) / (108.5 + 84.5) * 6 * SPN / 2)


def _char(csv, out, *extra):
    assert main(["characterise", str(csv), "--out", str(out), *extra]) == 0
    return json.loads((out / "characterisation.json").read_text())


@pytest.fixture(scope="module")
def sine_meas(fmu_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("sine")
    assert main(["bench", "--profile", "sine", "--sensor", "linear", "--stop", "5", "--out", str(d)]) == 0
    return d / "bench_sine_linear.csv"


def test_sine_gauge_factor_sinad_noise_plots(sine_meas, tmp_path, capsys):
    res = _char(sine_meas, tmp_path / "c")
    assert res["kind"] == "sine"
    # flexfmu bench writes the gauges' base resistances into [readout]: the exact bridge's slope is
    # divided out and the gauge factor comes back within 0.5 %; the plain Eq. 5.2 fit is biased by RATIO
    assert res["bridge_ratio"] == pytest.approx(RATIO, rel=1e-12)
    # measured GF / -4.6741 = 1.001348; derived CURVATURE * ARM_GAIN = 1.001345; the noise on the slope
    # of 251 samples is 5.75 uV / (std(F) sqrt(251) slope) = 4.2e-5: 4 sigma = 1.7e-4
    assert res["gauge_factor"] == pytest.approx(GF * CURVATURE * ARM_GAIN, rel=1.7e-4)
    assert res["gauge_factor_eq52"] == pytest.approx(GF * RATIO * CURVATURE * ARM_GAIN, rel=1.7e-4)
    # SNR (harmonics excluded): -41.11 dB signal over -104.8 dB noise = 63.69 dB (measured 63.78); a
    # power estimated from 251 samples has a relative standard error sqrt(2/251) = 9 %, 0.37 dB:
    # 3 sigma = 1.2 dB (the thesis' "potential" SINAD is 63.1 dB)
    snr_noise = SIGNAL_DB - (-104.8)
    assert res["snr_db"] == pytest.approx(snr_noise, abs=1.2)
    # SINAD adds the exact bridge's -70.0 dBc second harmonic to the noise: at most 0.91 dB below
    # the SNR (less when the free-frequency fit of a one-period record absorbs part of it: measured
    # 63.47 dB, 0.31 dB below)
    most = 10 * math.log10(1 + 10 ** ((snr_noise + HARMONIC_DBC) / 10))
    assert most == pytest.approx(0.91, abs=0.01)
    assert 0 <= res["snr_db"] - res["sinad_db"] <= most
    # r2: 1 - r2 is that residual over the signal, 10^(-6.35) = 4.5e-7 (measured 5.1e-7)
    assert 1 - res["gauge_fit"]["r2"] < 10 ** (-(snr_noise - most - 1.2) / 10)
    # the noise power is the fundamental fit's residual: the noise (-104.8 +- 1.2 dB) and up to the
    # whole harmonic (+0.91 dB); measured -104.58 dB
    assert -104.8 - 1.2 < res["noise_power_db"] < -104.8 + most + 1.2
    assert res["natural_frequency_hz"] is None and res["log_decrement"] is None
    assert sorted(res["plots"]) == ["force_vs_measured.png", "spectrum.png"]
    for p in res["plots"]:
        assert (tmp_path / "c" / p).read_bytes()[:8] == PNG
    assert "GF -4.6" in capsys.readouterr().out


def test_gauge_factor_without_the_bridge_resistances(sine_meas, tmp_path):
    rig = sine_meas.with_suffix(".toml").read_text()
    rig = "\n".join(ln for ln in rig.splitlines() if not ln.startswith(("r_top", "r_bottom"))) + "\n"
    (tmp_path / "r.toml").write_text(rig)
    res = _char(sine_meas, tmp_path / "c", "--rig", str(tmp_path / "r.toml"))
    assert res["bridge_ratio"] is None
    # Eq. 5.2's bias RATIO, the bridge's curvature and the arm's gain as above: 4 sigma = 1.7e-4
    assert res["gauge_factor"] == res["gauge_factor_eq52"] == pytest.approx(GF * RATIO * CURVATURE * ARM_GAIN,
                                                                           rel=1.7e-4)


def test_impulse_frequency_and_decrement(fmu_dir, tmp_path):
    assert main(["bench", "--profile", "impulse", "--out", str(tmp_path)]) == 0
    res = _char(tmp_path / "bench_impulse_linear.csv", tmp_path / "c")
    assert res["kind"] == "impulse"
    # the arm is set to f_d = 21.3 Hz and decrement 0.1094, zeta = 0.1094 / sqrt(4 pi^2 + 0.1094^2)
    # = 0.017409. Measured (seed 0) 21.2975 Hz, 0.10948, 0.017422; over seeds 0-7 the estimates
    # scatter by 0.0036 Hz, 3.0e-4 and 4.8e-5 (standard deviations, noise on the peaks): ~4 sigma
    assert res["natural_frequency_hz"] == pytest.approx(21.3, abs=0.015)
    assert res["log_decrement"] == pytest.approx(0.1094, abs=0.0013)
    assert res["zeta"] == pytest.approx(0.1094 / math.sqrt(4 * math.pi**2 + 0.1094**2), abs=2e-4)
    assert res["gauge_factor"] is None and res["sinad_db"] is None
    assert res["noise_power_db"] == pytest.approx(-104.8, abs=1.5)   # 50 samples before the pulse


def _write(tmp_path, name, t, F, v, rig_extra=""):
    csv = tmp_path / f"{name}.csv"
    np.savetxt(csv, np.column_stack([t, F, v]), delimiter=",", header="time,force,voltage",
               comments="", fmt="%.10g")
    (tmp_path / f"{name}.toml").write_text(
        'setup = "bench"\nsensor = "design2"\n[columns]\ntime = "time"\nforce = "force"\n'
        f'voltage = "voltage"\n{rig_extra}[readout]\nexcitation = 5.0\ngain = 1.0\n')
    return csv


def test_stair_with_creep_and_stiffness_from_a_deflection_column(tmp_path):
    t = np.arange(0, 20, 1e-3)
    F = bench.stair(t, dwell=2.0)
    arm = bench.ClampedArm().simulate(t, F)
    top, bot, _ = StrainSensor(StrainSensorParams(variant="creep")).simulate(t, arm["moment"])
    ro = bridge.ReadoutParams(r_top=1e5, r_bottom=1e5, seed=3)
    v = bridge.record(t, top, bot, ro)[1]
    k = slice(0, None, 20)
    csv = _write(tmp_path, "stair", t[k], F[k], v[k])
    # the tip deflection as a fourth column, named in the rig file
    data = np.column_stack([t[k], F[k], v[k], arm["tip_deflection"][k]])
    np.savetxt(csv, data, delimiter=",", header="time,force,voltage,tip", comments="", fmt="%.10g")
    rig = csv.with_suffix(".toml")
    rig.write_text(rig.read_text().replace('voltage = "voltage"\n', 'voltage = "voltage"\ndeflection = "tip"\n'))
    res = _char(csv, tmp_path / "c")
    assert res["kind"] == "stair"
    assert "stair.png" in res["plots"] and (tmp_path / "c" / "stair.png").read_bytes()[:8] == PNG
    assert res["gauge_factor"] == pytest.approx(GF, rel=0.02)          # creep: a few % only
    assert res["stiffness"]["K_nm_per_rad"] == pytest.approx(83.9, rel=0.01)
    assert res["sinad_db"] is None


def test_quiet_record_noise_power(tmp_path):
    t = np.arange(0, 20, 0.02)
    v = bridge.record(t, np.zeros_like(t), np.zeros_like(t), bridge.ReadoutParams(seed=1))[1]
    res = _char(_write(tmp_path, "quiet", t, np.full_like(t, 3.0), v), tmp_path / "c")
    assert res["kind"] == "quiet" and res["gauge_factor"] is None
    assert res["noise_power_db"] == pytest.approx(-104.8, abs=0.5)


def test_record_kind():
    t = np.arange(0, 10, 0.01)
    assert record_kind(bench.sine(t)) == "sine"
    assert record_kind(bench.sweep(t)) == "sine"
    assert record_kind(bench.stair(t, dwell=1.0)) == "stair"
    assert record_kind(bench.impulse(t, width=0.02)) == "impulse"
    assert record_kind(np.ones_like(t)) == "quiet"


def _cell(line, i, text):
    cells = line.split(",")
    cells[i] = text
    return ",".join(cells)


@pytest.mark.parametrize("edit,msg", [
    (lambda lines: lines[:5] + [_cell(lines[5], 1, "nan")] + lines[6:], r"row 5, column 'force'.*is not finite"),
    (lambda lines: [lines[0].replace("voltage", "volts")] + lines[1:], r"column 'voltage'.*not found"),
    (lambda lines: lines[:3] + [lines[2]] + lines[3:], r"row 3, column 'time'.*does not increase"),
])
def test_bad_csv_one_line_exit_2_nothing_written(tmp_path, capsys, edit, msg):
    t = np.arange(0, 2, 0.02)
    csv = _write(tmp_path, "m", t, bench.sine(t, 1.0), 2e-3 * bench.sine(t, 1.0))
    csv.write_text("\n".join(edit(csv.read_text().splitlines())) + "\n")
    out = tmp_path / "out"
    assert main(["characterise", str(csv), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(csv) in err
    assert __import__("re").search(msg, err), err
    assert not out.exists()
    assert not list(tmp_path.glob(".flexfmu_characterise_*"))


def test_rotor_setup_and_missing_rig_refused(tmp_path, capsys):
    t = np.arange(0, 2, 0.02)
    csv = _write(tmp_path, "m", t, bench.sine(t, 1.0), 2e-3 * bench.sine(t, 1.0))
    csv.with_suffix(".toml").unlink()
    assert main(["characterise", str(csv), "--out", str(tmp_path / "o")]) == 2
    assert "rig file not found" in capsys.readouterr().err
    (tmp_path / "r.toml").write_text('setup = "rotor"\n[columns]\nspeed = "force"\nthrust = "voltage"\n')
    assert main(["characterise", str(csv), "--rig", str(tmp_path / "r.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "characterise needs a bench measurement" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["characterise", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "gauge_factor" in out and "Fig. 5.10" in out and "--rig" in out
