"""The hysteresis compensator a bench diagnosis identifies (thesis 7.3.2).

When :func:`flexfmu.diagnosis.api.run_diagnosis` names ``hysteresis`` (alone or in a pair),
:func:`write` puts into its output folder

* ``compensator_parameters.json``: the HysteresisCompensator FMU's parameters
  (:func:`flexfmu.sensing.hysteresis.to_parameters` of the forward model force -> reading [N],
  ``scale_in`` [V/N], ``scale_out`` [V/N]) and where they came from;
* ``compensator.toml``: a system snippet with a ``[components.compensator]`` table of those
  parameters and the two connections that insert it after a Readout;

and ``diagnosis.json`` names both under ``"compensator"``.

The forward model (one implementation: :mod:`flexfmu.sensing.hysteresis`)
----------------------------------------------------------------------------
The ``hysteresis`` candidate (:mod:`flexfmu.diagnosis.bench.candidates`) is the StrainSensorHysteresis:
the elastic strain ``eps0 = s_F F`` (``s_F = beam.strain_per_newton``, a static force at the motor)
through the uniform Prandtl-Ishlinskii model ``hysteresis.uniform_model(fraction, span
|strain_ref|, 8, shape)`` (unity branch gain), then the gauges at ``GF x branch_gain``, the bridge
and the readout. In force units the same plays have thresholds ``r_i / s_F`` [N] and the same
weights, and ``scale_in`` is the slope of the chain's static voltage against force with the fitted
gauge factor (bridge and readout of the record, ``BenchChain``; no offset: the fitted ``offset``
is the loop's unknown start, which the compensator's relaxed start takes up).

* ``fraction < 1``: ``p_0 = 1 - fraction > 0`` and every partial sum of the weights is > 0 (the
  diagnosis bounds the fraction to 0..1: negative play weights would run the loop clockwise), so
  the diagnosis' own model is inverted analytically
  (:func:`flexfmu.sensing.hysteresis.inverse`, ``source = "diagnosis"``).
* otherwise (``fraction = 1``: no linear share, no inverse): the PI model is fitted by NNLS
  (:func:`flexfmu.sensing.hysteresis.fit`, ``FALLBACK_PLAYS`` plays) on the record's fitting part
  (the samples the diagnosis fitted on), force -> voltage / ``scale_in`` (``source = "pi_fit"``).

``scale_out`` is the bench's linear calibration (:func:`calibration_scale`: the chain's zero-load
slope with the baseline's gauge factor): the compensated voltage reads as the bench's calibration,
and an uncompensated reading read with the same scale is what the compensation is measured
against; set it to the observer's ``sensitivity`` in a flight system.

The whole law is inverted: a saturating-centre-line ``hysteresis`` (the plays with the output map
``nonlinearity2/3`` after them) carries the map (``nonlinearity2``, ``nonlinearity3``,
``force_ref``) and the loop's ``offset`` (the fitted readout offset over ``scale_in``, in N) in the
file, and the compensator takes the reading through the map's inverse
(:meth:`flexfmu.sensing.hysteresis.OutputMap.inverse`) before the plays' inverse
(:class:`flexfmu.sensing.hysteresis.HysteresisLaw`). A straight one has the identity map (and its
offset).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flexfmu._toml import inline_table
from flexfmu.diagnosis.bench.candidates import Config
from flexfmu.errors import FlexError
from flexfmu.sensing import beam, hysteresis, strain_sensor

PARAMETERS_FILE = "compensator_parameters.json"
SNIPPET_FILE = "compensator.toml"
FALLBACK_PLAYS = 10


def names_hysteresis(cause: str) -> bool:
    """True if the diagnosed cause is ``hysteresis`` or a pair containing it."""
    return "hysteresis" in str(cause).split("+")


def static_scale(d, cfg=None) -> float:
    """Slope [V/N] at zero load of the record's chain (fitted gauge factor, the record's bridge
    and readout, no hysteresis, no offset) against a static force at the motor: the linearised
    sensitivity, as the observer's ``sensitivity`` is defined (the bridge's own slight
    curvature is the ``nonlinearity`` cause's, not the compensator's)."""
    from flexfmu.diagnosis.bench.candidates import BenchChain
    m = d.measurement
    fields = {**d.readout.chain_fields(), "sample_rate": None}     # static: every point sampled
    F = np.linspace(0.0, 1e-3 * max(float(np.max(np.abs(m.u))), 1e-6), 9)   # the slope at zero load
    chain = BenchChain(np.arange(F.size) * 1e-3, F, m.design, m.excitation, m.gain,
                       bridge_fields=m.readout, **fields)
    cfg = d.config if cfg is None else cfg
    cfg = Config(sensor={"GF": cfg.sensor["GF"]} if "GF" in cfg.sensor else {})
    sens = strain_sensor.StrainSensor(chain.sensor_params(cfg))
    top, bot, _ = sens.simulate(chain.t, F * chain.lever)
    from flexfmu.sensing import bridge
    _, v = bridge.record(chain.t, top, bot, chain.replay_readout(False))
    return float(np.polyfit(F, v, 1)[0])


def calibration_scale(d) -> float:
    """Slope [V/N] at zero load of the record's chain with the baseline's gauge factor (the rig's,
    times the record's calibration note inside its tolerance): the bench's linear calibration,
    what an uncompensated reading is read with, and ``scale_out``."""
    base = getattr(d, "baseline_config", None)
    return static_scale(d, base if base is not None else Config())


def forward_model(d) -> tuple[hysteresis.HysteresisLaw, float, str]:
    """(the whole fitted law force -> reading [N], ``scale_in`` [V/N], source) of a diagnosis that
    names hysteresis (module docstring): the plays, then the output map (``nonlinearity2/3`` of
    a saturating centre line; identity for a straight one) and the loop's offset."""
    from flexfmu.diagnosis.bench.candidates import BenchChain
    scale_in = static_scale(d)
    m = d.measurement
    s = d.config.sensor
    chain = BenchChain(m.t[:2], m.u[:2], m.design, m.excitation, m.gain)
    params = chain.sensor_params(Config(sensor_variant="hysteresis", sensor={
        k: s[k] for k in ("hysteresis_fraction", "hysteresis_span", "hysteresis_shape", "GF",
                          "nonlinearity2", "nonlinearity3") if k in s}))
    pi_eps = strain_sensor.StrainSensor(params).pi
    s_F = abs(float(beam.strain_per_newton(params.design, params.strain_model)))   # [1/N]
    offset = float(d.config.readout.get("offset", 0.0)) * m.gain / scale_in      # [N]
    out_map = hysteresis.OutputMap(float(params.nonlinearity2), float(params.nonlinearity3),
                                   float(params.force_ref), offset)
    if params.hysteresis_fraction < 1.0:
        model = hysteresis.PrandtlIshlinskii(tuple(pi_eps.r / s_F), tuple(pi_eps.p))
        try:
            hysteresis.inverse(model)
            return hysteresis.HysteresisLaw(model, out_map), scale_in, "diagnosis"
        except FlexError:
            pass
    train = ~np.asarray(d.heldout_mask, bool)
    model = hysteresis.fit(m.u[train], m.y[train] / scale_in, n=FALLBACK_PLAYS)
    return hysteresis.HysteresisLaw(model), scale_in, "pi_fit"


def parameters(d) -> dict | None:
    """The compensator file's content, or None if the diagnosis does not name hysteresis."""
    if d.measurement.setup != "bench" or not names_hysteresis(d.cause):
        return None
    law, scale_in, source = forward_model(d)
    return {**hysteresis.law_to_parameters(law), "scale_in": scale_in, "scale_out": calibration_scale(d),
            "relaxed": True, "source": source, "cause": d.cause,
            "measurement": str(d.measurement.csv_path)}


def fmu_parameters(values: dict) -> dict:
    """The HysteresisCompensator FMU parameters of a compensator file's content."""
    keys = ["n_plays", "scale_in", "scale_out", "relaxed"] + [
        f"{k}{i}" for i in range(int(values["n_plays"])) for k in "rp"] + [
        k for k in hysteresis.MAP_PORTS if k in values]
    return {k: values[k] for k in keys}


def snippet(values: dict) -> str:
    """``compensator.toml``: the component table and how to connect it."""
    par = {k: v if isinstance(v, bool) else float(v) for k, v in fmu_parameters(values).items()}
    return (f"# HysteresisCompensator identified by flexfmu diagnose from {values['measurement']}\n"
            f"# (cause {values['cause']}, forward model from: {values['source']}; docs/hysteresis-compensator.md).\n"
            "# Insert it between a Readout and what reads its voltage, e.g. in a flight system:\n"
            '#   "compensator.v_in" = "readout1.v_out"\n'
            '#   "observer.v1" = "compensator.v_out"\n'
            "# and set scale_out to the reader's sensitivity [V/N] (here: the bench's scale_in).\n\n"
            "[components.compensator]\n"
            'fmu = "HysteresisCompensator"\n'
            f"parameters = {inline_table(par)}\n")


def write(d, out: Path) -> dict | None:
    """Write the compensator files into ``out`` if the diagnosis names hysteresis; returns the
    ``diagnosis.json`` entry (or None)."""
    values = parameters(d)
    if values is None:
        return None
    out = Path(out)
    (out / PARAMETERS_FILE).write_text(json.dumps(values, indent=2) + "\n")
    (out / SNIPPET_FILE).write_text(snippet(values))
    return {"file": PARAMETERS_FILE, "system_snippet": SNIPPET_FILE, "source": values["source"],
            "n_plays": int(values["n_plays"]), "scale_in": values["scale_in"]}
