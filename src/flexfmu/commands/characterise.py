"""``flexfmu characterise DATA.csv [--rig DATA.toml] --out DIR``: the thesis' sensor characterisation (ch. 5).

Reads a bench measurement (``shared/spec/measured-data.md``, reader
:func:`flexfmu.sensing.measurement.read`), decides what kind of record it is from
the force signal, and computes with :mod:`flexfmu.sensing.characterise`:

* ``gauge_factor`` (Eqs. 5.5, 5.6, least squares of voltage on force) for a
  sine/sweep or a stair. Eq. 5.2 assumes equal gauge resistances; if the rig
  file's ``[readout]`` gives the base resistances ``r_top`` and ``r_bottom``
  [ohm] (Table 4.5), the fit is divided by the bridge's relative sensitivity
  ``bridge_ratio = 4 R_t R_b / (R_t + R_b)^2`` (0.9845 for 108.5 and 84.5 kOhm);
  ``gauge_factor_eq52`` is the plain Eq. 5.2 value;
* ``sinad_db`` and ``snr_db`` (MATLAB ``sinad()``/``snr()``, Fig. 5.10) for a
  sine;
* ``noise_power_db`` (Fig. 5.11 convention, 10 log10 of the mean square in
  V^2): of the whole record if the force is constant (a quiet record), of
  the part before the pulse for an impulse, of the second half of every
  level (level mean removed) for a stair, of the residual of the
  fundamental sine fit (noise + distortion) for a sine;
* ``natural_frequency_hz``, ``log_decrement`` and ``zeta`` (Eq. 3.25) of an
  impulse response (:func:`~flexfmu.sensing.characterise.impulse_metrics` on the
  voltage after a zero-phase low-pass at 5x the ringing frequency, so noise
  makes no false peaks; zero phase leaves frequency and decrement alone);
* ``stiffness`` (Sec. 5.2.2, :func:`~flexfmu.sensing.characterise.stiffness_from_deflection`)
  when the rig file names a ``deflection`` column [m] (tip deflection at the
  motor position): the least-squares deflection per newton at the largest force.

It writes ``DIR/characterisation.json`` and the plots: ``force_vs_measured.png``
(Figs. 5.6/5.8, measured force from the fitted calibration, else the design
sensitivity), ``spectrum.png`` (Fig. 5.10) and, for a stair, ``stair.png``
(Fig. 5.14). Bad input: one line naming the file/column/row, exit status 2,
nothing written.
"""
from __future__ import annotations

import json
from pathlib import Path

from flexfmu.errors import FlexError
from flexfmu.outdir import output_dir
from flexfmu.sensing import characterise as ch

KINDS = ("auto", *ch.RECORD_KINDS)


def register(sub):
    p = sub.add_parser(
        "characterise", help="characterise a sensor from a bench measurement (gauge factor, SINAD, "
                             "noise, impulse response, thesis plots)",
        description=(
            "Characterise a strain sensor from a bench measurement (NAME.csv + NAME.toml, "
            "shared/spec/measured-data.md) like thesis chapter 5. The record's kind is found from "
            "the force: constant = quiet record (noise power only), a short pulse = impulse "
            "(natural frequency, log decrement, zeta), a few held levels = stair (gauge factor, "
            "creep plot), anything else = sine or sweep (gauge factor, SINAD, SNR). Writes "
            "DIR/characterisation.json (gauge_factor, sinad_db, snr_db, noise_power_db, "
            "natural_frequency_hz, log_decrement, zeta, stiffness; null where not applicable) "
            "and force_vs_measured.png (Figs. 5.6/5.8), spectrum.png (Fig. 5.10) and, for a stair, "
            "stair.png (Fig. 5.14). A file it cannot use gives one error line, exit status 2, and "
            "nothing is written."),
        epilog="Example: flexfmu bench --profile sine --out out/b && "
               "flexfmu characterise out/b/bench_sine_linear.csv --out out/char")
    p.add_argument("csv", type=Path, metavar="DATA.csv", help="the measurement's samples")
    p.add_argument("--rig", type=Path, metavar="DATA.toml",
                   help="its rig file (default: DATA.toml beside the CSV)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--kind", choices=KINDS, default="auto",
                   help="what the record is (default auto: from the force signal)")
    p.set_defaults(func=run)


def run(args):
    from flexfmu.analysis import plots
    from flexfmu.sensing.measurement import check_signals, read

    m = read(args.csv, args.rig)
    if m.setup != "bench":
        raise FlexError(f"{m.rig_path}: setup = {m.setup!r}: characterise needs a bench "
                        f"measurement (force and voltage)")
    check_signals(m, excitation=False)       # a quiet record (constant force) gives the noise power
    try:
        res, arr = ch.characterise_record(m, args.kind, ch.deflection_column(m))
    except FlexError as exc:
        msg = str(exc)
        raise FlexError(msg if msg.startswith(str(m.csv_path)) else f"{m.csv_path}: {msg}") from None
    out = Path(args.out)
    with output_dir(out, "characterise") as tmp:
        label = f"{m.name} ({res['kind']})"
        written = [plots.force_vs_measured(arr["t"], arr["force"], arr["measured"],
                                           tmp / "force_vs_measured.png",
                                           title=f"Actuated vs measured force: {label}")]
        title = (f"SINAD: {res['sinad_db']:.2f} dB" if res["sinad_db"] is not None
                 else f"Spectrum: {label}")
        written.append(plots.spectrum(arr["voltage_uniform"], arr["fs"], tmp / "spectrum.png", title))
        if res["kind"] == "stair":
            written.append(plots.stair(arr["t"], arr["force"], arr["measured"], tmp / "stair.png",
                                       title=f"Stair with creep: {m.name}"))
        res["plots"] = [p.name for p in written]
        (tmp / "characterisation.json").write_text(json.dumps(res, indent=2) + "\n")
    parts = [f"kind {res['kind']}"]
    if res["gauge_factor"] is not None:
        parts.append(f"GF {res['gauge_factor']:.4f}")
    if res["sinad_db"] is not None:
        parts.append(f"SINAD {res['sinad_db']:.2f} dB")
    if res["noise_power_db"] is not None:
        parts.append(f"noise {res['noise_power_db']:.1f} dB")
    if res["natural_frequency_hz"] is not None:
        parts.append(f"f {res['natural_frequency_hz']:.2f} Hz, decrement {res['log_decrement']:.4f}")
    print(f"wrote {out / 'characterisation.json'}: " + ", ".join(parts))
    return 0

