"""flexfmu.fmu.codec: parameter dataclass fields <-> FMI parameter ports, the FMI stand-ins of
None decoded in one place, and the one "StrainSensor ports -> StrainSensorParams"."""
from __future__ import annotations

import math

import pytest

from flexfmu.errors import FlexError
from flexfmu.flight.controller3d import PoseControllerParams, PoseGains
from flexfmu.flight.flexible3d import Hinges3D
from flexfmu.flight.multirotor import MultirotorParams
from flexfmu.flight.params import (
    AirframeStart,
    ControllerGains,
    ControllerParams,
    FlexibleOptions,
    FlexibleParams,
    HingeStart,
    Pose3DStart,
    RigidParams,
)
from flexfmu.flight.rigid import RigidExtras
from flexfmu.flight.rotor_effects import RotorEffectsParams
from flexfmu.flight.thrust_feedback import ThrustFeedbackGains
from flexfmu.flight.trajectory import Trajectory
from flexfmu.flight.trajectory3d import PoseTrajectory
from flexfmu.fmu import codec
from flexfmu.fmu.base import UNITS
from flexfmu.sensing import beam
from flexfmu.sensing.bridge import READOUT_PRESETS, ReadoutParams
from flexfmu.sensing.hysteresis import CompensatorParams, OutputMapParams
from flexfmu.sensing.imu import ImuParams
from flexfmu.sensing.imu3d import Imu3DParams
from flexfmu.sensing.playback import PlaybackParams
from flexfmu.sensing.rig import ClampedArmParams, ForceProfileParams, PropellerParams
from flexfmu.sensing.strain_sensor import ExtraCreepTerms, StrainSensorParams
from flexfmu.sensing.thrust_observer import ThrustObserverParams

CLASSES = (ReadoutParams, ImuParams, ThrustObserverParams, ClampedArmParams, StrainSensorParams,
           beam.SensorDesign, FlexibleParams, RigidParams, ControllerParams, ControllerGains,
           ThrustFeedbackGains, RotorEffectsParams, HingeStart, RigidExtras, Trajectory, PropellerParams,
           ForceProfileParams, PlaybackParams, CompensatorParams, AirframeStart, OutputMapParams,
           ExtraCreepTerms, MultirotorParams, Pose3DStart, Hinges3D, PoseGains, PoseControllerParams, PoseTrajectory,
           Imu3DParams, FlexibleOptions)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_parameter_field_has_a_known_unit_and_a_description(cls):
    ps = codec.parameters(cls)
    assert len(ps) >= (1 if cls in (PoseControllerParams, FlexibleOptions) else 3)
    for name, f in ps.items():
        assert f.metadata["unit"] in UNITS, f"{cls.__name__}.{name}"
        assert len(f.metadata["doc"]) > 5, f"{cls.__name__}.{name}"


def test_fmi_stand_ins_of_none_are_decoded():
    read = {n: codec.decode_value(codec.parameters(ReadoutParams)[n], v) for n, v in
            (("sample_rate", 0.0), ("adc_bits", 0.0), ("noise_db", -300.0), ("pot_setting", -1e-9))}
    assert read == {"sample_rate": None, "adc_bits": None, "noise_db": None, "pot_setting": None}
    kept = {n: codec.decode_value(codec.parameters(ReadoutParams)[n], v) for n, v in
            (("sample_rate", 1e-3), ("adc_bits", 12.0), ("noise_db", -299.0), ("pot_setting", 0.0))}
    assert kept == {"sample_rate": 1e-3, "adc_bits": 12, "noise_db": -299.0, "pot_setting": 0.0}
    assert isinstance(kept["adc_bits"], int)
    w_max = codec.parameters(RotorEffectsParams)["w_max"]
    assert codec.decode_value(w_max, 0.0) == math.inf and codec.decode_value(w_max, 700.0) == 700.0
    assert codec.encode(RotorEffectsParams())["w_max"] == 0.0


def test_encode_writes_the_stand_ins_and_decode_inverts_it():
    p = ReadoutParams(sample_rate=None, adc_bits=None, noise_db=None, pot_setting=None, seed=3)
    e = codec.encode(p)
    assert (e["sample_rate"], e["adc_bits"], e["noise_db"], e["pot_setting"], e["seed"]) == \
        (0.0, 0.0, -300.0, -1.0, 3.0)
    assert e["linearised"] is False
    for q in (p, *READOUT_PRESETS.values(), ReadoutParams(pot_setting=0.4, linearised=True)):
        assert codec.decode(ReadoutParams, codec.encode(q)) == q
    for q in (ImuParams(seed=7, ideal=True), ThrustObserverParams(disturbance=False, K=50.0),
              RotorEffectsParams(w_max=800.0, tau_m=0.05), RotorEffectsParams()):
        assert codec.decode(type(q), codec.encode(q)) == q


def test_bad_port_values_are_one_line_errors_naming_the_port():
    with pytest.raises(FlexError, match=r"^adc_bits must be an integer, got 12.5$"):
        codec.decode(ReadoutParams, {"adc_bits": 12.5})
    with pytest.raises(FlexError, match=r"^strain_model must be one of 0..2 \(thesis, beam, slope\), got 3"):
        codec.strain_sensor_params("linear", {"strain_model": 3.0})
    with pytest.raises(FlexError, match=r"ReadoutParams has no parameter 'gian'; known: excitation, gain"):
        codec.decode(ReadoutParams, {"gian": 2.0})
    with pytest.raises(FlexError, match=r"^seed must be a non-negative integer, got -1"):
        codec.decode(ImuParams, {"seed": -1.0})


def test_strain_sensor_ports_to_params():
    """The one mapping (the FMUs and the diagnosis' bench chain use it) against a direct
    construction: design ports replace the design's fields, the one Prony term, the index."""
    got = codec.strain_sensor_params("hysteresis_creep", {
        "GF": -4.0, "Ls": 0.02, "strain_model": 1.0, "creep_amplitude": 0.05, "creep_tau": 3.0,
        "hysteresis_thresholds": 5.0, "hysteresis_fraction": 0.2, "force_ref": 10.0})
    want = StrainSensorParams(variant="hysteresis_creep", design=beam.design("design2", GF=-4.0, Ls=0.02),
                              strain_model="beam", creep_amplitudes=(0.05,), creep_taus=(3.0,),
                              hysteresis_thresholds=5, hysteresis_fraction=0.2, force_ref=10.0)
    assert got == want
    own = beam.PRESETS["design2"].replace(b=0.02)
    assert codec.strain_sensor_params("linear", {"strain_model": "slope"}, design=own) == \
        StrainSensorParams(design=own, strain_model="slope")
    ports = codec.DESIGN_PORTS + codec.strain_sensor_ports("hysteresis_creep")
    assert len(ports) == len(set(ports)) == 17


def test_declare_takes_unit_description_and_start_from_the_field():
    class Recorder:
        def __init__(self):
            self.ports, self.flags = [], []

        def port(self, *a):
            self.ports.append(a)

        def flag(self, *a):
            self.flags.append(a)

    r = Recorder()
    codec.declare(r, ReadoutParams(noise_db=None, gain=50.0), ("gain", "noise_db", "linearised"))
    f = codec.parameters(ReadoutParams)
    assert r.ports == [("gain", "parameter", "1", f["gain"].metadata["doc"], 50.0),
                       ("noise_db", "parameter", "dB", f["noise_db"].metadata["doc"], -300.0)]
    assert r.flags == [("linearised", f["linearised"].metadata["doc"], False)]


def test_the_parameters_page_is_the_fields():
    """docs/parameters.md is what the fields say (regenerate: python -m flexfmu.fmu.codec)."""
    from pathlib import Path

    page = (Path(__file__).parents[1] / "docs" / "parameters.md").read_text()
    assert page == codec.markdown()
    assert "| `adc_bits` | 1 | 21 | integer 1 .. 32 | <= 0 |" in page
    assert set(codec.documented()) == set(CLASSES)


def test_ranges_on_the_fields_are_what_the_dataclasses_enforce():
    """check_params reads the field: a value just outside each documented bound is refused with
    a one-line error naming the field, one just inside is accepted."""
    for cls in CLASSES:
        for name, f in codec.parameters(cls).items():
            md = f.metadata
            bounds = [("positive", 0.0, 1e-6)] if md["positive"] else []
            bounds += [("nonneg", -1e-6, 0.0)] if md["nonneg"] else []
            bounds += [("lo", md["lo"] - (1 if md["integer"] else 1e-6), md["lo"])] if md["lo"] is not None else []
            bounds += [("hi", md["hi"] + (1 if md["integer"] else 1e-6), md["hi"])] if md["hi"] is not None else []
            for _, bad, good in bounds:
                with pytest.raises(FlexError, match=rf"^{name} must be"):
                    cls(**{name: bad})
                cls(**{name: good})


def test_a_choice_sent_as_text_is_a_string_port_checked_against_its_choices():
    """FlexibleAirframe's ``integrator`` travels as its text (a String port) and an unknown
    one is a one-line error naming the port; its choices are the flexible airframe's integrators."""
    from flexfmu.flight import flexible, params

    assert params.INTEGRATORS == flexible.INTEGRATORS
    assert codec.encode(FlexibleOptions("rk4")) == {"integrator": "rk4"}
    assert codec.decode(FlexibleOptions, {"integrator": "rk4"}) == FlexibleOptions("rk4")
    with pytest.raises(FlexError, match=r"^integrator must be one of etdrk4, rk4, got 'rk5'$"):
        codec.decode(FlexibleOptions, {"integrator": "rk5"})


def test_read_keeps_the_other_fields_of_a_base_instance():
    """A 3D FMU declares only some craft fields (the rotors: c_f); reading them back keeps the
    craft's other fields, not the dataclass defaults."""
    from flexfmu.flight import multirotor as mr

    class Ports:
        c_f = 2e-3

    p = codec.read(Ports(), MultirotorParams, ("c_f",), base=mr.QUADROTOR)
    assert p == mr.QUADROTOR.with_(c_f=2e-3) and p.n == 4 and p.m != MultirotorParams().m
