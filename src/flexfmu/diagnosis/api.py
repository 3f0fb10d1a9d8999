"""``flexfmu.diagnose``: a measurement in, the diagnosis out (the Python entry point
of ``flexfmu diagnose``)."""
from __future__ import annotations

from pathlib import Path

from flexfmu.diagnosis.diagnose import diagnose as _diagnose
from flexfmu.diagnosis.diagnose import run_diagnosis
from flexfmu.sensing.records import read


def diagnose(measurement, out: str | Path | None = None, rig: str | Path | None = None,
             plots: bool = True, progress=None) -> dict:
    """Diagnose ``measurement`` (a :class:`Measurement` or a CSV path, ``rig`` its rig file).

    With ``out``, the baseline and extended systems are run through the FMUs and
    every output (``diagnosis.json``, CSVs, system files, report, plots) is written
    there; the returned dict is ``diagnosis.json``. Without ``out``, only the fits
    run (no FMUs, nothing written) and the dict has the cause, gains and parameters."""
    m = measurement if not isinstance(measurement, (str, Path)) else read(measurement, rig)
    if m.setup == "flight":
        from flexfmu.diagnosis.flight import diagnose_flight, run_flight_diagnosis
        if out is None:
            return diagnose_flight(m, progress=progress).as_json()
        return run_flight_diagnosis(m, Path(out), plots=plots, progress=progress)
    if out is None:
        return _diagnose(m, progress=progress).as_json()
    _, result = run_diagnosis(m, Path(out), plots=plots, progress=progress)
    return result
