"""FMU wrapper bases of the sensor chain and the bench rigs (thin: all physics in the library).

The wrappers in ``fmus/`` (StrainSensor, StrainSensorHysteresis,
StrainSensorCreep, StrainSensorHysteresisCreep, Readout, ClampedArm,
ForceProfile) are a few lines each: they subclass a class of this module.

Timing (the library steppers' rule)
-----------------------------------
``fmi2DoStep(t, h)`` calls the library stepper with the inputs held over
[t, t + h] and publishes its outputs at t + h:

* StrainSensor: ``StrainSensor.step(t, h, beta, moment)``;
* ClampedArm: ``ClampedArm.step(t, h, force)``;
* Readout: ``ReadoutStepper.step(t + h, dr_top, dr_bottom)`` (algebraic
  plus sample-and-hold, evaluated at the end of the step);
* ForceProfile: ``force_profile(name, t + h)``.

Before the first step the outputs are those of the library's first call
(``step(t0, 0, inputs)``: state at rest under the inputs, the first Readout
sample at t0). Until the first ``fmi2DoStep`` the FMU re-initialises (library
``reset()`` then the first call) whenever its inputs are changed, so a
master's initial propagation (set inputs, get outputs, possibly twice) gives
the same start as one direct library call on the final initial inputs. On
the master's Gauss-Seidel grid a chain of these FMUs therefore equals the
library's vectorised ``simulate`` on the same grid.

ForceProfile selects its profile by the Real parameter ``profile_id``:
0 = sine, 1 = sweep, 2 = stair, 3 = impulse (:data:`PROFILE_IDS`); one FMU,
so a system file switches the profile with one parameter.
"""
from __future__ import annotations

import math

import numpy as np

from flexfmu.flight.params import hover_thrust
from flexfmu.flight.rotors import (
    command_to_speed,
    speed_to_command,
    thrust_polynomial,
)
from flexfmu.fmu import codec
from flexfmu.fmu.base import FlexSlave, ReportedError, port_accessors, values_getter
from flexfmu.fmu.flight_slaves import RotorsSlave
from flexfmu.sensing import hysteresis, strain_sensor
from flexfmu.sensing.bridge import ReadoutParams, ReadoutStepper
from flexfmu.sensing.imu import ImuParams, ImuStepper
from flexfmu.sensing.playback import PlaybackParams
from flexfmu.sensing.rig import ClampedArm as ArmModel
from flexfmu.sensing.rig import (
    ClampedArmParams,
    ForceProfileParams,
    PropellerParams,
    force_profile,
    speed_for_thrust,
)
from flexfmu.sensing.strain_sensor import StrainSensor as SensorModel
from flexfmu.sensing.strain_sensor import StrainSensorParams
from flexfmu.sensing.thrust_observer import ThrustObserver, ThrustObserverParams

#: ForceProfile ``profile_id`` -> profile name of :func:`flexfmu.sensing.rig.force_profile`
PROFILE_IDS = codec.parameters(ForceProfileParams)["profile_id"].metadata["choices"]


class StepperSlave(FlexSlave):
    """A library stepper behind an FMU (timing rule in the module docstring).

    Subclasses declare ports, set ``inputs``/``outputs`` (attribute names in
    the order of the library call and its result), and implement
    ``make_model()`` and ``advance(t, dt)`` (one library call).
    """

    feedthrough = True      # lets a changed initial input re-initialise before the first step
    _STATE_KEYS = tuple(getattr(FlexSlave, "_STATE_KEYS", ())) + ("_stepped",)
    inputs: tuple = ()
    outputs: tuple = ()

    def make_model(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def advance(self, t: float, dt: float):  # pragma: no cover - abstract
        raise NotImplementedError

    def _in(self):
        get = type(self).__dict__.get("_inputs_getter")
        if get is None:                     # once per class: its inputs' attributes, read in C
            get = type(self)._inputs_getter = values_getter(self.inputs)
        return get(self)

    #: whether ``outputs`` are all the FMU's output ports (then the check is their sum); once
    _publishes_all = None
    #: publish(self, values) -> whether their sum is finite (port_accessors), set at the first step
    _publisher = None

    def _publish(self, values):
        # the ports are plain attributes (FlexSlave.port): one dict update; where the published
        # outputs are all the FMU's outputs, their finiteness is one sum of the values published
        # (do_step has this inlined)
        vals = tuple(map(float, values))
        self.__dict__.update(zip(self.outputs, vals))
        every = self._publishes_all
        if every is None:
            every = self._publishes_all = sorted(self.outputs) == sorted(self._outputs)
        if not (every and math.isfinite(sum(vals))):
            self.check_outputs(self.time)

    def initialise(self):
        self.model = self.make_model()
        self._stepped = False
        self.compute()

    def compute(self):
        if self._stepped:
            return
        self.model.reset()
        self._publish(self.advance(self.time, 0.0))

    def do_step(self, current_time, step_size):
        self._stepped = True
        self._dirty = False
        try:                                # FlexSlave.guarded, inlined (one call a step less)
            vals = self.advance(current_time, step_size)
        except ReportedError:
            raise
        except Exception as exc:  # noqa: BLE001 - every failure becomes an FMI error
            self.fail(f"{type(self).__name__} step failed at t = {current_time:g} s: {exc}")
        self.time = current_time + step_size
        # _publish(vals), inlined (this runs at every step): one compiled function converts,
        # sets and sums the outputs (port_accessors)
        pub = self._publisher
        if pub is None:
            acc = port_accessors(tuple(self.outputs))
            pub = self._publisher = acc[4] if acc is not None else _publish_generic
            self._publishes_all = sorted(self.outputs) == sorted(self._outputs)
        if not (pub(self, vals) and self._publishes_all):
            self.check_outputs(self.time)
        return True


def _publish_generic(slave, values) -> bool:
    """StepperSlave's publish for output names that are not identifiers: set, and whether the
    sum is finite."""
    vals = tuple(map(float, values))
    slave.__dict__.update(zip(slave.outputs, vals))
    return math.isfinite(sum(vals))


# ------------------------------------------------------------------ StrainSensor

class StrainSensorSlave(StepperSlave):
    """StrainSensor FMUs: ``variant`` is fixed per FMU (class attribute)."""

    variant = "linear"
    inputs = ("beta", "moment")
    outputs = ("dr_top", "dr_bottom", "strain")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        p = StrainSensorParams(variant=self.variant)
        codec.declare(self, p.design, codec.DESIGN_PORTS)
        codec.declare(self, p, codec.strain_sensor_ports(self.variant))
        self.port("beta", "input", "rad", "hinge angle (checked, not used: the strain follows the moment)")
        self.port("moment", "input", "N.m", "bending moment carried by the hinge")
        self.port("dr_top", "output", "1", "relative resistance change of the top gauge")
        self.port("dr_bottom", "output", "1", "relative resistance change of the bottom gauge")
        self.port("strain", "output", "1", "strain the gauges respond to")
        if "creep" in self.variant:          # more Prony terms: after the old ports (no value reference moves)
            codec.declare(self, strain_sensor.ExtraCreepTerms())
        self.model = None

    def sensor_params(self) -> StrainSensorParams:
        names = codec.DESIGN_PORTS + codec.strain_sensor_ports(self.variant)
        if "creep" in self.variant:
            names += tuple(strain_sensor.extra_creep_ports())
        return codec.strain_sensor_params(self.variant, {n: getattr(self, n) for n in names})

    def make_model(self):
        return SensorModel(self.sensor_params())

    def advance(self, t, dt):
        return self.model.step(t, dt, self.beta, self.moment)


# ------------------------------------------------------------------ Readout

class ReadoutSlave(StepperSlave):
    """Readout FMU. FMI has no 'None': ``sample_rate`` 0 = sample every communication
    point, ``adc_bits`` 0 = no quantisation, ``noise_db`` <= -300 = no noise,
    ``pot_setting`` < 0 = balanced potentiometer (decoded by :mod:`flexfmu.fmu.codec`)."""

    inputs = ("dr_top", "dr_bottom")
    outputs = ("v_out", "v_bridge")
    #: parameter ports added after the snapshot of tests/data: declared after the others
    LATER = ("drift_tau", "lag")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        names = tuple(codec.parameters(ReadoutParams))
        codec.declare(self, ReadoutParams(), [n for n in names if n not in self.LATER])
        self.port("dr_top", "input", "1", "relative resistance change of the top gauge")
        self.port("dr_bottom", "input", "1", "relative resistance change of the bottom gauge")
        self.port("v_out", "output", "V", "recorded voltage (gain, noise, sample-and-hold, ADC)")
        self.port("v_bridge", "output", "V", "noiseless bridge output")
        codec.declare(self, ReadoutParams(), list(self.LATER))     # added since: no value reference moves
        self.model = None

    def readout_params(self) -> ReadoutParams:
        return codec.read(self, ReadoutParams)

    def make_model(self):
        return ReadoutStepper(self.readout_params())

    def advance(self, t, dt):
        return self.model.step(t + dt, self.dr_top, self.dr_bottom)


# ------------------------------------------------------------------ HysteresisCompensator

class HysteresisCompensatorSlave(StepperSlave):
    """HysteresisCompensator FMU (flexfmu.sensing.hysteresis.Compensator): the analytic
    Prandtl-Ishlinskii inverse of a gauge's fitted hysteresis applied to the recorded voltage,
    between a Readout and the ThrustObserver (thesis 7.3.2). Parameters: the fitted forward
    model (force -> reading [N], ``n_plays`` plays ``r<i>``, ``p<i>``, as
    ``flexfmu.sensing.hysteresis.to_parameters`` writes them), the output map after the plays
    (``nonlinearity2``, ``nonlinearity3``, ``force_ref``, ``offset``: a saturating centre line;
    defaults the identity) and the two scales. Memory
    operator on the samples: each call takes the input at the step end (the initial call the
    first sample); the default (one play of weight 1) passes the voltage through."""

    inputs = ("v_in",)
    outputs = ("v_out",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, hysteresis.CompensatorParams())
        self.port("v_in", "input", "V", "recorded bridge voltage (readout.v_out)")
        self.port("v_out", "output", "V", "hysteresis-compensated voltage")
        codec.declare(self, hysteresis.OutputMapParams())      # the output map: after the old ports
        self.model = None

    def make_model(self):
        return hysteresis.compensator(codec.read(self, hysteresis.CompensatorParams),
                                      codec.read(self, hysteresis.OutputMapParams))

    def advance(self, t, dt):
        return (self.model.step(self.v_in),)


# ------------------------------------------------------------------ Imu

class ImuSlave(StepperSlave):
    """Imu FMU (flexfmu.sensing.imu): a planar accelerometer and gyro on the body at
    (r_x, r_z), fed by an airframe's ``phi``, ``omega``, ``ax``, ``az``, ``omega_dot``.
    Defaults: TDK ICM-42688-P (DS-000347) at 1 kHz; ``ideal`` drops noise and bias.
    Samples at the step ends (sample-and-hold between), like Readout."""

    inputs = ("phi", "omega", "ax", "az", "omega_dot")
    outputs = ("acc_x", "acc_z", "gyro")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, ImuParams())
        self.port("phi", "input", "rad", "body pitch angle")
        self.port("omega", "input", "rad/s", "body angular velocity")
        self.port("ax", "input", "m/s2", "body centre acceleration x")
        self.port("az", "input", "m/s2", "body centre acceleration z")
        self.port("omega_dot", "input", "rad/s2", "body angular acceleration")
        self.port("acc_x", "output", "m/s2", "specific force along body x at the mounting point")
        self.port("acc_z", "output", "m/s2", "specific force along body z (+g at hover)")
        self.port("gyro", "output", "rad/s", "measured body rate")
        self.model = None

    def imu_params(self) -> ImuParams:
        return codec.read(self, ImuParams)

    def make_model(self):
        return ImuStepper(self.imu_params())

    def advance(self, t, dt):
        return self.model.step(t + dt, *self._in())


# ------------------------------------------------------------------ ThrustObserver

class ThrustObserverSlave(StepperSlave):
    """ThrustObserver FMU (flexfmu.sensing.thrust_observer): f1_hat, f2_hat from the arm
    voltages v1, v2 and the Imu's acc_x, acc_z, gyro, by an augmented Kalman filter on the
    flexible model with the thrust rates, in a cruise and a transient mode (IMM). Takes the
    samples at t and outputs the prediction at t + h."""

    inputs = ("v1", "v2", "acc_x", "acc_z", "gyro")
    outputs = ("f1_hat", "f2_hat", "beta1_hat", "beta2_hat", "payload_hat", "m_a_hat")
    #: parameters added since the first builds, declared last
    ADDED = ("payload_tau", "m_total")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = ThrustObserverParams()
        names = [n for n in codec.parameters(ThrustObserverParams) if n not in self.ADDED]
        codec.declare(self, d, names)       # bench or datasheet values and the filter tuning
        self.port("v1", "input", "V", "recorded bridge voltage of arm 1 (left)")
        self.port("v2", "input", "V", "recorded bridge voltage of arm 2 (right)")
        self.port("acc_x", "input", "m/s2", "Imu specific force along body x")
        self.port("acc_z", "input", "m/s2", "Imu specific force along body z", d.g)
        self.port("gyro", "input", "rad/s", "Imu body rate")
        self.port("f1_hat", "output", "N", "estimated thrust of rotor 1 (left)")
        self.port("f2_hat", "output", "N", "estimated thrust of rotor 2 (right)")
        self.port("beta1_hat", "output", "rad", "estimated hinge angle of arm 1")
        self.port("beta2_hat", "output", "rad", "estimated hinge angle of arm 2")
        self.port("payload_hat", "output", "kg", "mass on the body beyond m_b that the flight shows "
                  "(regression of the external-load states on the specific force; 0 without them)")
        codec.declare(self, d, self.ADDED)  # after the ports of earlier builds: no value reference moves
        self.port("m_a_hat", "output", "kg", "motor-side mass per arm the thrust uses: m_a, or with "
                  "m_total given (m_total - m_b - payload_hat) / 2")
        self.model = None

    def make_model(self):
        return ThrustObserver(codec.read(self, ThrustObserverParams))

    def advance(self, t, dt):
        m = self.model
        return (*m.step(*self._in(), dt), m.payload_hat, m.m_a_hat)


# ------------------------------------------------------------------ bench rigs

class ClampedArmSlave(StepperSlave):
    inputs = ("force",)
    outputs = ("beta", "moment", "tip_deflection")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, ClampedArmParams())
        self.port("force", "input", "N", "force at the motor position")
        self.port("beta", "output", "rad", "hinge angle, positive tip up")
        self.port("moment", "output", "N.m", "bending moment the hinge carries, K beta + c beta'")
        self.port("tip_deflection", "output", "m", "motor point deflection, lever sin(beta)")
        self.model = None

    def make_model(self):
        return ArmModel(codec.read(self, ClampedArmParams))

    def advance(self, t, dt):
        return self.model.step(t, dt, self.force)


class _Profile:
    """A named force profile with fixed keyword arguments (library: force_profile)."""

    def __init__(self, name, **kw):
        self.name, self.kw = name, kw
        force_profile(name, np.zeros(1), **kw)  # validates the arguments

    def reset(self):
        pass

    def __call__(self, t):
        return (float(force_profile(self.name, np.array([t]), **self.kw)[0]),)


class ForceProfileSlave(StepperSlave):
    """ForceProfile FMU: ``profile_id`` 0 sine, 1 sweep, 2 stair, 3 impulse."""

    outputs = ("force",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, ForceProfileParams())
        self.port("force", "output", "N", "force at the motor position")
        self.model = None

    def profile_kwargs(self) -> tuple[str, dict]:
        return codec.read(self, ForceProfileParams).profile()

    def make_model(self):
        name, kw = self.profile_kwargs()
        return _Profile(name, **kw)

    def advance(self, t, dt):
        return self.model(t + dt)


# ------------------------------------------------------------------ playback, propeller bench
# (Playback, PlaybackCommand, PropellerRotors)

class _PlaybackSlave(StepperSlave):
    """A CSV column played back (:class:`flexfmu.sensing.playback.Player`): every output is
    ``scale * value(t + h)`` after ``doStep(t, h)`` (the StepperSlave timing rule).
    An empty ``file`` (the default) plays nothing: the outputs are 0."""

    out_unit = "N"
    out_descriptions: tuple = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, PlaybackParams(column=self.default_column))
        for name, desc in zip(self.outputs, self.out_descriptions):
            self.port(name, "output", self.out_unit, desc)
        self.model = None

    def make_model(self):
        return codec.read(self, PlaybackParams).player()

    def advance(self, t, dt):
        v = self.model(t + dt)
        return (v,) * len(self.outputs)


class PlaybackSlave(_PlaybackSlave):
    """Playback FMU: output ``force`` [N] = scale * column(t)."""

    default_column = "force"
    outputs = ("force",)
    out_descriptions = ("force at the motor position: scale * recorded column",)


class PlaybackCommandSlave(_PlaybackSlave):
    """PlaybackCommand FMU: outputs ``u1`` = ``u2`` [rad2/s2] = scale * column(t), to drive Rotors."""

    default_column = "u"
    out_unit = "rad2/s2"
    outputs = ("u1", "u2")
    out_descriptions = ("rotor 1 command |w| w: scale * recorded column",
                        "rotor 2 command |w| w: scale * recorded column")


class PropellerRotorsSlave(RotorsSlave):
    """Rotors with the bench-measured thrust curve Eq. 5.7 and idle clipping (thesis 5.3).

    The command u = |w| w [rad2/s2] (w [rad/s], the Rotors contract) is turned
    into the motor speed in Hz, |w| / (2 pi) (:func:`flexfmu.flight.rotors.command_to_speed`;
    a negative command runs the motor at idle), and the thrust is
    :func:`flexfmu.flight.rotors.thrust_polynomial` at that speed clipped at
    ``idle_speed`` (16 Hz: F = 0.322 N, the thesis' "0.33 N"). The curve's
    coefficients ``p2, p1, p0`` default to Eq. 5.7; the diagnosis of a
    thrust-stand record sets them to the fitted curve. Algebraic
    (direct feedthrough), like Rotors.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, PropellerParams())
        self.rotor_ports(float(speed_to_command(2 * np.pi * speed_for_thrust(hover_thrust()))), ", Eq. 5.7")

    def initialise(self):
        codec.read(self, PropellerParams)         # the range on each field
        self.compute()

    def thrust(self, u):
        return float(thrust_polynomial(command_to_speed(u) / (2 * np.pi), (self.p2, self.p1, self.p0),
                                       idle_hz=self.idle_speed))
