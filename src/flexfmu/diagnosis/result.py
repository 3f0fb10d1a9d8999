"""The result of a bench or rotor diagnosis (:class:`Diagnosis`, whose ``as_json()`` is the
``diagnosis.json`` of ``shared/spec/measured-data.md``) and the helpers every record kind's
outputs use (:func:`metrics`, :func:`jsonable`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexfmu.diagnosis.replay import Grid
from flexfmu.sensing.measurement import Measurement


def metrics(y, p, span) -> dict:
    rmse = float(np.sqrt(np.mean((np.asarray(y) - np.asarray(p)) ** 2)))
    return {"rmse": rmse, "nrmse": rmse / span if span > 0 else math.nan}


@dataclass
class Diagnosis:
    """Result of :func:`diagnose` (``as_json()`` is the spec's diagnosis.json)."""

    measurement: Measurement
    cause: str
    confidence: float
    parameters: dict
    baseline_pred: np.ndarray          # vectorised baseline on the record times
    extended_pred: np.ndarray          # vectorised extended model on the record times
    heldout_mask: np.ndarray           # on the record
    ranking: list
    noise: float
    fits: dict = field(default_factory=dict)       # cause -> Fit / rotor fit
    config: object = None              # Config (bench) or RotorConfig (rotor) of the extension
    baseline_config: object = None
    grid: Grid | None = None
    extras: dict = field(default_factory=dict)
    readout: object = None                            # bench: the replay's acquisition
    excluded: np.ndarray | None = None  # rotor: rows left out by the data-quality checks

    def metrics(self, pred) -> dict:
        y = self.measurement.y[self.heldout_mask]
        if not y.size:
            return {"rmse": math.nan, "nrmse": math.nan}
        span = float(np.ptp(y)) if y.size else 0.0
        return metrics(y, np.asarray(pred)[self.heldout_mask], span)

    def heldout_span(self) -> list:
        t = self.measurement.t[self.heldout_mask]
        return [float(t[0]), float(t[-1])] if t.size else []

    def as_json(self) -> dict:
        b = self.metrics(self.baseline_pred)
        e = self.metrics(self.extended_pred)
        gain = 1.0 - e["rmse"] / b["rmse"] if b["rmse"] > 0 else 0.0
        out = {"cause": self.cause, "confidence": round(float(self.confidence), 4),
               "parameters": {k: v if isinstance(v, str) else float(v) for k, v in self.parameters.items()},
               "baseline": b, "extended": e, "gain": float(gain), "heldout": self.heldout_span(),
               "ranking": self.ranking, "noise_rms": float(self.noise),
               "setup": self.measurement.setup, "measurement": str(self.measurement.csv_path)}
        if self.config is not None:
            out["system_parameters"] = self.config.system_parameters()
            if hasattr(self.config, "sensor_fmu"):
                out["sensor_fmu"] = self.config.sensor_fmu
            else:
                out["rotor_fmu"] = self.config.fmu
        if self.measurement.setup == "rotor":
            out["heldout_rows"] = [int(i) + 1 for i in np.flatnonzero(self.heldout_mask)]
        out.update(self.extras)
        return out


def jsonable(x):
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    return x
