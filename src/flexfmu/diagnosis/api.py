"""``flexfmu.diagnose``: a record in, the diagnosis out; the one entry point of the
command line and of Python scripts, which picks the diagnosis by the record's kind:
a recorded flight (:mod:`flexfmu.diagnosis.flight`), a rotor step response
(:mod:`flexfmu.diagnosis.rotor_series`), or a bench or thrust-stand record
(:mod:`flexfmu.diagnosis.diagnose`)."""
from __future__ import annotations

from pathlib import Path

from flexfmu.diagnosis import rotor_series
from flexfmu.diagnosis.diagnose import diagnose as _diagnose
from flexfmu.diagnosis.diagnose import run_diagnosis
from flexfmu.sensing.records import read


def _fits(m, progress):
    if m.setup == "rotor" and rotor_series.is_time_series(m):
        return rotor_series.diagnose_rotor_series(m, progress=progress)
    return _diagnose(m, progress=progress)


def diagnose(measurement, out: str | Path | None = None, rig: str | Path | None = None,
             plots: bool = True, progress=None, fmu_dir: Path | None = None) -> dict:
    """Diagnose ``measurement`` (a record, or a CSV path with ``rig`` its rig file).

    With ``out``, the baseline and extended models are run (bench and rotor: through the
    FMUs) and every output (``diagnosis.json``, CSVs, system files, report, plots) is
    written there; the returned dict is ``diagnosis.json``. Without ``out``, only the
    fits run (nothing written) and the dict has the cause, gains and parameters."""
    m = measurement if not isinstance(measurement, (str, Path)) else read(measurement, rig)
    if m.setup == "flight":
        from flexfmu.diagnosis.flight import diagnose_flight, run_flight_diagnosis
        if out is None:
            return diagnose_flight(m, progress=progress).as_json()
        return run_flight_diagnosis(m, Path(out), plots=plots, progress=progress)
    if out is None:
        return _fits(m, progress).as_json()
    from flexfmu.outdir import check_target
    check_target(Path(out))
    _, result = run_diagnosis(m, Path(out), fmu_dir=fmu_dir, plots=plots, progress=progress,
                              diagnosis=_fits(m, progress))
    return result
