"""The one place that builds systems: a shipped system (or a :class:`~flexfmu.cosim.system.System`)
plus swaps, parameters, extra components and connections, checked once.

Every builder in the project goes through :func:`build`:

* :func:`bench`: the simulated bench of thesis 5.2 (``bench.toml``: ForceProfile -> ClampedArm ->
  StrainSensor -> Readout) for one profile and sensor variant (``flexfmu bench``);
* :func:`observer_flight`, :func:`observer_validation`, :func:`observer_hysteresis_flight`: the
  ``traj<n>_observer`` flights with a rotor fault (:data:`FAULTS`), thrust feedback, the
  validation flights (:data:`VALIDATION`) and the hysteresis-compensated T3;
* :func:`recorded_flight`: a flight with RotorsEffects, an Imu and a hidden effect
  (:data:`EFFECTS`), the test data of the flight diagnosis;
* :func:`from_parts`: a system from components, connections and record columns written out
  (the diagnosis' replay systems).

A builder returns a :class:`~flexfmu.cosim.system.System`; run it with
:func:`flexfmu.cosim.master.simulate` (or ``flexfmu.simulate``), write it with
:func:`flexfmu.cosim.system.write`.
"""
from __future__ import annotations

import math
from pathlib import Path

from flexfmu import thesis
from flexfmu.cosim import loader, system
from flexfmu.cosim.system import Component, System
from flexfmu.errors import FlexError
from flexfmu.flight.rotor_effects import R_THESIS, TAU_M_THESIS


def build(base: str | Path | System, *, fmus: dict | None = None, parameters: dict | None = None,
          components: dict | None = None, connections=(), record: dict | None = None,
          stop: float | None = None, step: float | None = None, start: float | None = None,
          keys: dict | None = None) -> System:
    """``base`` (a scenario name, a ``.toml``/``.ssp`` file or a System, copied) with

    * ``fmus`` {instance: model name}: a component's FMU swapped (the one-line swap);
    * ``parameters`` {"instance.name": value}: parameters set;
    * ``components`` {instance: (model name, {parameter: value})}: components added;
    * ``connections`` [(dst, dst_var, src, src_var)] or {"dst.var": "src.var"}: connections added;
    * ``record`` {column: (instance, var) or "instance.var"}: record columns added;
    * ``start``, ``stop``, ``step`` [s]: the run's times.

    The result is validated (:func:`flexfmu.cosim.system.validate`; ``keys`` names the options
    the user gave for ``stop``/``step`` in its messages)."""
    s = loader.load(base)
    for inst, (fmu, params) in (components or {}).items():
        s.components[inst] = Component(inst, fmu, dict(params))
    for inst, fmu in (fmus or {}).items():
        s.set_fmu(inst, fmu)
    for ref, value in (parameters or {}).items():
        inst, dot, name = ref.partition(".")
        if not dot:
            raise FlexError(f"parameter {ref!r}: write INSTANCE.PARAMETER")
        s.set_parameter(inst, name, value)
    pairs = connections.items() if isinstance(connections, dict) else connections
    for c in pairs:
        s.connections.append(tuple(c) if len(c) == 4 else (*c[0].split(".", 1), *c[1].split(".", 1)))
    for col, ref in (record or {}).items():
        s.record[col] = tuple(ref.split(".", 1)) if isinstance(ref, str) else tuple(ref)
    if start is not None:
        s.start = float(start)
    if stop is not None:
        s.stop = float(stop)
    if step is not None:
        s.step = float(step)
    system.validate(s, keys=keys)
    return s


def from_parts(components: dict, connections: dict, record: dict, start: float, stop: float,
               step: float) -> System:
    """A system written out: ``components`` {instance: (model name, parameters)},
    ``connections`` {"dst.var": "src.var"}, ``record`` {column: "instance.var"}."""
    empty = System(path=None, components={}, connections=[], record={})
    return build(empty, components=components, connections=connections, record=record,
                 start=start, stop=stop, step=step)


# ------------------------------------------------------------------------------ the bench

#: ``flexfmu bench --sensor`` -> strain-sensor model
SENSOR_FMUS = {"linear": "StrainSensor", "hysteresis": "StrainSensorHysteresis",
               "creep": "StrainSensorCreep", "hysteresis_creep": "StrainSensorHysteresisCreep"}


def _default_stop() -> dict:
    from flexfmu.sensing import rig
    # two sine periods, the whole sweep, the whole stair, 1 s of impulse [s]
    return {"sine": 10.0, "sweep": round(rig.sweep_duration(), 3) + 2.0, "stair": 55.0 + 5.0,
            "impulse": 1.0}


#: default run length per profile [s]
DEFAULT_STOP = _default_stop()


def bench(profile: str, sensor: str, seed: int = 0, stop: float | None = None, step: float = 1e-3,
          sample_rate: float = 50.0, excitation: float = 5.0, gain: float = 1.0) -> System:
    """``bench.toml`` for one measurement: ``profile`` (sine, sweep, stair, impulse), ``sensor``
    (:data:`SENSOR_FMUS`), the readout's noise ``seed``, ``sample_rate`` [Hz], ``excitation`` [V]
    and amplifier ``gain``; ``stop`` [s] defaults to the whole profile (:data:`DEFAULT_STOP`)."""
    from flexfmu.fmu.sensing_slaves import PROFILE_IDS
    if sensor not in SENSOR_FMUS:
        raise FlexError(f"sensor {sensor!r}: use one of {', '.join(SENSOR_FMUS)}")
    if profile not in PROFILE_IDS:
        raise FlexError(f"profile {profile!r}: use one of {', '.join(PROFILE_IDS)}")
    return build("bench", fmus={"sensor": SENSOR_FMUS[sensor]},
                 parameters={"profile.profile_id": PROFILE_IDS.index(profile), "readout.seed": seed,
                             "readout.sample_rate": sample_rate, "readout.excitation": excitation,
                             "readout.gain": gain},
                 stop=DEFAULT_STOP[profile] if stop is None else stop, step=step,
                 keys={"stop": "--stop", "step": "--step"})


# ------------------------------------------------------------------------------ observer flights

#: fault name -> (RotorsEffects parameters, take-off start height [m] or None)
FAULTS = {
    "nominal": ({}, None),
    "weak": ({"k1": 0.85}, None),                        # left propeller 15 % weak
    "lag": ({"tau_m": TAU_M_THESIS}, None),              # motor lag 0.08 s (thesis 5.3)
    "ground": ({"R": R_THESIS}, 0.05),                   # ground effect, take-off from z = 5 cm
    # all three at once: motor lag, a 15 % weak rotor and ground effect at take-off
    "all": ({"k1": 0.85, "tau_m": TAU_M_THESIS, "R": R_THESIS}, 0.05),
}


def observer_flight(traj: int = 3, fault: str = "nominal", feedback: bool = False,
                    stop: float | None = None, gains: dict | None = None) -> System:
    """``traj<traj>_observer`` with ``fault`` (RotorsEffects; "nominal" keeps Rotors) and,
    with ``feedback``, the ControllerThrustFeedback fed by the observer (``gains``: its
    ``k_p``, ``k_i``, ``i_max``). "ground" starts the craft and the trajectory at 5 cm."""
    if fault not in FAULTS:
        raise FlexError(f"fault {fault!r}: use one of {', '.join(FAULTS)}")
    params, z_ground = FAULTS[fault]
    fmus, par, conn = {}, {}, []
    if fault != "nominal":
        fmus["rotors"] = "RotorsEffects"
        par.update({f"rotors.{k}": v for k, v in params.items()})
    if z_ground is not None:
        par.update({"trajectory.z_start": z_ground, "airframe.z0": z_ground})
    if feedback:
        fmus["controller"] = "ControllerThrustFeedback"
        conn = [("controller", "f1_hat", "observer", "f1_hat"), ("controller", "f2_hat", "observer", "f2_hat")]
        par.update({f"controller.{k}": v for k, v in (gains or {}).items()})
    return build(f"traj{traj}_observer", fmus=fmus, parameters=par, connections=conn, stop=stop)


#: flights not used for the observer's tuning (q_fdot and the IMM rates were chosen on T2 and the
#: T3 fault flights, seeds 1-3): name -> what it is
VALIDATION = {
    "gust": "hover with gusts (hover_gust_observer: 1-cosine gusts unknown to the observer, seeds 41-43)",
    "t1_seeds": "T1 at other noise seeds (readouts 41, 42, Imu 43, offsets from its own rest calibration)",
}
#: the noise seeds of the validation flights (readout1, readout2, imu)
VALIDATION_SEEDS = (41, 42, 43)


def observer_validation(name: str, stop: float | None = None) -> System:
    """A validation flight (:data:`VALIDATION`): ``"gust"`` is the shipped ``hover_gust_observer``
    (its own 6 s unless ``stop`` is shorter), ``"t1_seeds"`` ``traj1_observer`` with the readout
    and Imu seeds :data:`VALIDATION_SEEDS` and the observer's IMU offsets from that Imu's rest
    calibration (:func:`flexfmu.sensing.imu.rest_calibration`)."""
    from flexfmu.sensing.imu import ImuParams, rest_calibration
    if name == "gust":
        s = loader.load("hover_gust_observer")
        return build(s, stop=None if stop is None else min(float(stop), s.stop))
    if name != "t1_seeds":
        raise FlexError(f"validation flight {name!r}: not one of {', '.join(VALIDATION)}")
    par = {f"{c}.seed": seed for c, seed in zip(("readout1", "readout2", "imu"), VALIDATION_SEEDS)}
    par.update({f"observer.{k}": v for k, v in rest_calibration(ImuParams(seed=VALIDATION_SEEDS[2])).items()})
    return build(observer_flight(1, stop=stop), parameters=par)


def observer_hysteresis_flight(compensate: bool = True, pi=None, k_lin: float | None = None,
                               stop: float | None = None) -> System:
    """``traj3_observer_hysteresis``: T3 with hysteretic gauges on both arms and a
    HysteresisCompensator FMU between each Readout and the ThrustObserver. ``pi``
    (a :class:`flexfmu.sensing.hysteresis.PrandtlIshlinskii` fit, force -> reading [N]) and
    ``k_lin`` [V/N] replace the shipped fit; without ``compensate`` the observer reads the
    Readouts directly (the compensators stay in, unconnected to the observer)."""
    from flexfmu.sensing import hysteresis
    s = loader.load("traj3_observer_hysteresis")
    if pi is not None or k_lin is not None:
        for c in ("compensator1", "compensator2"):
            par = s.components[c].parameters
            keep = {"scale_in": k_lin if k_lin is not None else par["scale_in"], "scale_out": par["scale_out"]}
            fit = pi if pi is not None else hysteresis.from_parameters(par)
            par.clear()
            par.update({**hysteresis.to_parameters(fit), **keep})
    if not compensate:
        s.connections = [(d, dv, f"readout{src[-1]}", "v_out") if d == "observer" and src.startswith("compensator")
                         else (d, dv, src, sv) for d, dv, src, sv in s.connections]
    return build(s, stop=stop)


# ------------------------------------------------------------------------------ recorded flights

#: hidden effect -> how it enters the co-simulation (component, parameter)
EFFECTS = {"k1": ("rotors", "k1"), "k2": ("rotors", "k2"), "tau_m": ("rotors", "tau_m"),
           "R": ("rotors", "R"), "m_b": ("airframe", "m_b"), "K": ("airframe", "K"),
           "readout_gain": ("readout", "gain")}


def recorded_flight(scenario: str = "traj3", effects: dict | None = None, noise_scale: float = 1.0,
                    seed: int = 0, stop: float | None = None, airframe: str = "flexible",
                    heights: tuple | None = None) -> System:
    """The flight system with RotorsEffects, an Imu and the ``effects`` (:data:`EFFECTS`) set;
    ``noise_scale`` scales the Imu's and the readouts' noise, ``heights`` (z_start, z_end) [m]
    moves the trajectory's start and end heights (e.g. a take-off from near the ground, where
    the ground effect shows)."""
    from flexfmu.cosim.scenario import Options, configure
    from flexfmu.sensing.imu import ImuParams
    s = configure(scenario, Options(airframe=airframe, stop=stop))
    par = {}
    if heights is not None:
        par.update({"trajectory.z_start": float(heights[0]), "trajectory.z_end": float(heights[1]),
                    "airframe.z0": float(heights[0])})
    d = ImuParams()
    imu = {"seed": float(seed + 11), "acc_noise_density": d.acc_noise_density * noise_scale,
           "gyro_noise_density": d.gyro_noise_density * noise_scale}
    for r in ("readout1", "readout2"):
        if r in s.components:
            p = s.components[r].parameters
            par[f"{r}.noise_db"] = float(p.get("noise_db", thesis.NOISE_DB)) + 20 * math.log10(noise_scale)
            par[f"{r}.seed"] = float(p.get("seed", 0)) + 100 * seed
    for k, v in (effects or {}).items():
        if k not in EFFECTS:
            raise FlexError(f"hidden effect {k!r}: use one of {', '.join(EFFECTS)}")
        inst, name = EFFECTS[k]
        for i in (("readout1", "readout2") if inst == "readout" else (inst,)):
            par[f"{i}.{name}"] = v
    return build(s, fmus={"rotors": "RotorsEffects"}, components={"imu": ("Imu", imu)},
                 connections=[("imu", v, "airframe", v) for v in ("phi", "omega", "ax", "az", "omega_dot")],
                 record={k: ("imu", k) for k in ("acc_x", "acc_z", "gyro")}, parameters=par)
