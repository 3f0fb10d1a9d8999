"""Read any measured record: bench and rotor (:mod:`flexfmu.sensing.measurement`) or a
recorded flight (:mod:`flexfmu.sensing.flight_record`), by the rig file's ``setup``."""
from __future__ import annotations

from pathlib import Path

from flexfmu.sensing import flight_record, measurement


def read(csv_path, rig_path=None):
    """A :class:`~flexfmu.sensing.measurement.Measurement` or a
    :class:`~flexfmu.sensing.flight_record.FlightRecord`; one-line errors as the readers give."""
    csv_path = Path(csv_path)
    rig_path = Path(rig_path) if rig_path is not None else csv_path.with_suffix(".toml")
    if csv_path.is_file() and rig_path.is_file():
        rig = measurement.read_rig_toml(rig_path)
        if rig.get("setup") == "flight":
            return flight_record.read_flight(csv_path, rig_path, rig)
    return measurement.read(csv_path, rig_path)
