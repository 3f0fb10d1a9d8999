"""FMU base classes of the 3D multirotor blocks: airframe, rotors, full-pose
controller and trajectory, for a craft of N rotors fixed by the wrapper (``craft``: a
:class:`flexfmu.flight.multirotor.MultirotorParams`, whose values are the parameter start
values). Ports follow ``docs/multirotor-3d.md``; the physics is in ``flexfmu.flight``."""
from __future__ import annotations

from flexfmu.flight import multirotor as mr
from flexfmu.flight.controller3d import PoseController, PoseControllerParams, PoseGains
from flexfmu.flight.params import Pose3DStart
from flexfmu.flight.rigid3d import RigidMultirotor, output_names
from flexfmu.flight.rotors import thrust_quadratic
from flexfmu.flight.trajectory3d import OUTPUTS as TRAJ_OUTPUTS
from flexfmu.flight.trajectory3d import PoseTrajectory
from flexfmu.fmu import codec
from flexfmu.fmu.base import FlexSlave
from flexfmu.fmu.sensing_slaves import StepperSlave
from flexfmu.sensing.imu3d import Imu3DParams, Imu3DStepper

#: the craft's parameter ports (MultirotorParams fields; unit and description on the field), in
#: port order (the value references of earlier builds)
CRAFT_PORTS = ("m", "Jxx", "Jyy", "Jzz", "L", "alpha", "psi0", "h_r", "kappa", "c_f", "g", "m_a", "J_a",
               "l_a", "f_min", "f_max")
#: the trajectory's parameter ports (PoseTrajectory fields), in port order
TRAJ_PORTS = ("x_start", "x_end", "y_start", "y_end", "z_start", "z_end", "roll_start", "roll_end",
              "pitch_start", "pitch_end", "yaw_start", "yaw_end", "t_start", "duration")


class CraftSlave(FlexSlave):
    """An FMU that knows the craft: declares :data:`CRAFT_PORTS` (start values from ``craft``)."""

    craft: mr.MultirotorParams = mr.FIBERTHEX
    #: which of CRAFT_PORTS this FMU declares (all by default)
    craft_ports: tuple = CRAFT_PORTS

    def declare_craft(self, note: str = ""):
        codec.declare(self, self.craft, self.craft_ports, note=note)

    def craft_params(self) -> mr.MultirotorParams:
        return codec.read(self, mr.MultirotorParams, self.craft_ports, base=self.craft)

    @property
    def n(self) -> int:
        return self.craft.n


_STATE_UNITS = (("x", "m", "position x (world)"), ("y", "m", "position y (world)"),
                ("z", "m", "position z (world, up)"), ("vx", "m/s", "velocity x (world)"),
                ("vy", "m/s", "velocity y (world)"), ("vz", "m/s", "velocity z (world)"),
                ("qw", "1", "attitude quaternion, scalar (Hamilton, body to world)"),
                ("qx", "1", "attitude quaternion x"), ("qy", "1", "attitude quaternion y"),
                ("qz", "1", "attitude quaternion z"),
                ("wx", "rad/s", "angular velocity about body x"),
                ("wy", "rad/s", "angular velocity about body y"),
                ("wz", "rad/s", "angular velocity about body z"))


def airframe_output_ports(n: int) -> list:
    """(name, unit, description) of the 3D airframe outputs, in :func:`output_names` order."""
    out = list(_STATE_UNITS) + [("roll", "rad", "roll angle (ZYX Euler, display)"),
                                ("pitch", "rad", "pitch angle (ZYX Euler, display)"),
                                ("yaw", "rad", "yaw angle (ZYX Euler, display)")]
    for i in range(1, n + 1):
        out += [(f"beta{i}", "rad", f"flap hinge angle arm {i} (tip toward +z_B)"),
                (f"beta{i}_dot", "rad/s", f"flap hinge rate arm {i}"),
                (f"moment{i}", "N.m", f"flap bending moment at hinge {i} (what the strain sensor reads)"),
                (f"gamma{i}", "rad", f"lead-lag hinge angle arm {i} (tip toward +e_t)"),
                (f"gamma{i}_dot", "rad/s", f"lead-lag hinge rate arm {i}"),
                (f"moment_lag{i}", "N.m", f"lead-lag bending moment at hinge {i}")]
    out += [("ax", "m/s2", "body centre acceleration x (world; equations of motion, thrusts held)"),
            ("ay", "m/s2", "body centre acceleration y (world)"),
            ("az", "m/s2", "body centre acceleration z (world)"),
            ("wx_dot", "rad/s2", "angular acceleration about body x"),
            ("wy_dot", "rad/s2", "angular acceleration about body y"),
            ("wz_dot", "rad/s2", "angular acceleration about body z")]
    assert tuple(o[0] for o in out) == output_names(n)
    return out


class Airframe3DSlave(CraftSlave):
    """Ports shared by the 3D airframes (rigid here, flexible in another module): initial pose
    parameters, thrust and external wrench inputs, the outputs of :func:`airframe_output_ports`.
    Subclasses declare their own parameters, call :meth:`airframe_ports` and implement
    ``make_model()`` returning a model with ``step(f, h, t)``, ``outputs(f)`` and ``ext``."""

    def airframe_ports(self):
        self.declare_craft()
        codec.declare(self, Pose3DStart())
        f_h = mr.hover_thrusts(self.craft)
        for i in range(self.n):
            self.port(f"f{i + 1}", "input", "N", f"thrust of rotor {i + 1} along its axis n_{i + 1}",
                      float(f_h[i]))
        for k, u, d in (("fx_ext", "N", "external force on the centre of mass, world x (0: none)"),
                        ("fy_ext", "N", "external force on the centre of mass, world y"),
                        ("fz_ext", "N", "external force on the centre of mass, world z"),
                        ("mx_ext", "N.m", "external moment, world x axis (0: none)"),
                        ("my_ext", "N.m", "external moment, world y axis"),
                        ("mz_ext", "N.m", "external moment, world z axis")):
            self.port(k, "input", u, d, 0.0)
        for k, u, d in airframe_output_ports(self.n):
            self.port(k, "output", u, d)
        self._f_names = [f"f{i + 1}" for i in range(self.n)]
        self._ext_names = ("fx_ext", "fy_ext", "fz_ext", "mx_ext", "my_ext", "mz_ext")
        self.model = None

    def make_model(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def initial_pose(self) -> dict:
        s = codec.read(self, Pose3DStart)
        return dict(position=(s.x0, s.y0, s.z0), q=mr.euler_to_quat(s.roll0, s.pitch0, s.yaw0),
                    velocity=(s.vx0, s.vy0, s.vz0), omega=(s.wx0, s.wy0, s.wz0))

    def _thrusts(self):
        return [getattr(self, k) for k in self._f_names]

    def initialise(self):
        self.model = self.make_model()
        self._publish()

    def _publish(self):
        self.model.ext = tuple(getattr(self, k) for k in self._ext_names)
        for k, v in self.model.outputs(self._thrusts()).items():
            setattr(self, k, v)

    def do_step(self, current_time, step_size):
        t = current_time
        self.model.ext = tuple(getattr(self, k) for k in self._ext_names)
        self.guarded(self.model.step, self._thrusts(), step_size, t, what="airframe step", t=t)
        self.time = current_time + step_size
        self._publish()
        self.check_outputs(self.time)
        return True


class RigidMultirotorSlave(Airframe3DSlave):
    """The rigid 6-DOF airframe (flexfmu.flight.rigid3d)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.airframe_ports()

    def make_model(self):
        return RigidMultirotor(self.craft_params(), **self.initial_pose())


class MultirotorRotorsSlave(CraftSlave):
    """N rotors with the thrust of Eq. 3.26, f_i = c_f u_i (the planar Rotors' law, the same
    library function): ``u1..uN`` [rad2/s2] in, ``f1..fN`` [N] out."""

    feedthrough = True
    craft_ports = ("c_f",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_craft()
        f_h = mr.hover_thrusts(self.craft)
        for i in range(1, self.n + 1):
            self.port(f"u{i}", "input", "rad2/s2", f"rotor {i} command |w{i}| w{i}",
                      float(f_h[i - 1]) / self.craft.c_f)
        for i in range(1, self.n + 1):
            self.port(f"f{i}", "output", "N", f"thrust of rotor {i}, Eq. 3.26")
        self._pairs = [(f"u{i}", f"f{i}") for i in range(1, self.n + 1)]

    def initialise(self):
        self.compute()

    def compute(self):
        for u, f in self._pairs:
            setattr(self, f, float(thrust_quadratic(getattr(self, u), self.c_f)))
        self.check_outputs(self.time)


class PoseControllerSlave(CraftSlave):
    """The full-pose controller (flexfmu.flight.controller3d): the 19 reference values and the
    13 measured states in, ``u1..uN`` [rad2/s2] and ``f1_cmd..fN_cmd`` [N] out."""

    feedthrough = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_craft(" (the controller's rigid model)")
        codec.declare(self, PoseGains())
        codec.declare(self, PoseControllerParams(self.craft), ("r_xy",))
        traj_units = ("m",) * 3 + ("m/s",) * 3 + ("m/s2",) * 3 + ("1",) * 4 + ("rad/s",) * 3 + ("rad/s2",) * 3
        start = dict(z_ref=1.0, qw_ref=1.0, z=1.0, qw=1.0)
        for k, u in zip(TRAJ_OUTPUTS, traj_units):
            self.port(k, "input", u, f"reference {k[:-4]}", start.get(k, 0.0))
        for k, u, d in _STATE_UNITS:
            self.port(k, "input", u, "measured " + d, start.get(k, 0.0))
        for i in range(1, self.n + 1):
            self.port(f"u{i}", "output", "rad2/s2", f"rotor {i} command |w{i}| w{i}")
        for i in range(1, self.n + 1):
            self.port(f"f{i}_cmd", "output", "N", f"thrust rotor {i} stands for, c_f u{i}")
        self._u = [f"u{i}" for i in range(1, self.n + 1)]
        self._fc = [f"f{i}_cmd" for i in range(1, self.n + 1)]
        self.model = None

    def initialise(self):
        cp = codec.read(self, PoseControllerParams, ("r_xy",), craft=self.craft_params(),
                        gains=codec.read(self, PoseGains))
        self.model = PoseController(cp)
        self.compute()

    def compute(self):
        v = [getattr(self, k) for k in TRAJ_OUTPUTS]
        ref = (v[0:3], v[3:6], v[6:9], v[9:13], v[13:16], v[16:19])
        s = [getattr(self, k[0]) for k in _STATE_UNITS]
        u, f = self.model.control(ref, (s[0:3], s[3:6], s[6:10], s[10:13]))
        for k, x in zip(self._u, u):
            setattr(self, k, float(x))
        for k, x in zip(self._fc, f):
            setattr(self, k, float(x))
        self.check_outputs(self.time)


class PoseTrajectorySlave(FlexSlave):
    """The rest-to-rest full-pose reference (flexfmu.flight.trajectory3d)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, PoseTrajectory(), TRAJ_PORTS)
        units = ("m",) * 3 + ("m/s",) * 3 + ("m/s2",) * 3 + ("1",) * 4 + ("rad/s",) * 3 + ("rad/s2",) * 3
        descs = ("position",) * 3 + ("velocity",) * 3 + ("acceleration",) * 3 + (
            "attitude quaternion",) * 4 + ("body angular velocity",) * 3 + ("body angular acceleration",) * 3
        for k, u, ds in zip(TRAJ_OUTPUTS, units, descs):
            self.port(k, "output", u, f"reference {ds} ({k})")
        self.model = None

    def initialise(self):
        self.model = codec.read(self, PoseTrajectory, TRAJ_PORTS)
        self._update(self.time)

    def _update(self, t):
        for k, v in zip(TRAJ_OUTPUTS, self.model.evaluate(t)):
            setattr(self, k, v)

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        self._update(self.time)
        return True



class Imu3DSlave(StepperSlave):
    """The 3D IMU (flexfmu.sensing.imu3d): accelerometer and gyro on the body at (r_x, r_y, r_z),
    fed by a 3D airframe's attitude, rates and accelerations. Defaults: ICM-42688-P typical
    values at 200 Hz; ``ideal`` drops noise and bias. Samples at the step ends, held between."""

    inputs = ("qw", "qx", "qy", "qz", "wx", "wy", "wz", "ax", "ay", "az", "wx_dot", "wy_dot", "wz_dot")
    outputs = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, Imu3DParams())
        units = ("1",) * 4 + ("rad/s",) * 3 + ("m/s2",) * 3 + ("rad/s2",) * 3
        descs = ("attitude quaternion qw (body to world)", "attitude quaternion qx",
                 "attitude quaternion qy", "attitude quaternion qz",
                 "angular velocity about body x", "angular velocity about body y",
                 "angular velocity about body z", "body centre acceleration x (world)",
                 "body centre acceleration y (world)", "body centre acceleration z (world)",
                 "angular acceleration about body x", "angular acceleration about body y",
                 "angular acceleration about body z")
        for k, u, ds in zip(self.inputs, units, descs):
            self.port(k, "input", u, ds, 1.0 if k == "qw" else 0.0)
        for k in ("x", "y", "z"):
            self.port(f"acc_{k}", "output", "m/s2", f"specific force along body {k} at the mounting point")
        for k in ("x", "y", "z"):
            self.port(f"gyro_{k}", "output", "rad/s", f"measured body rate about {k}")
        self.model = None

    def imu_params(self) -> Imu3DParams:
        return codec.read(self, Imu3DParams)

    def make_model(self):
        return Imu3DStepper(self.imu_params())

    def advance(self, t, dt):
        v = self._in()
        return self.model.step(t + dt, v[0:4], v[4:7], v[7:10], v[10:13])
