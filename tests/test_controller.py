import math

import numpy as np
import pytest

from flexfmu.flight.controller import control
from flexfmu.flight.params import EQUIVALENT_RIGID, ControllerParams


def test_hover_command_at_zero_error():
    p = ControllerParams()
    u1, u2, f1, f2 = control((1, 1, 0, 0, 0, 0), (1, 1, 0, 0, 0, 0), p)
    assert f1 == pytest.approx(p.m * p.g / 2) and f2 == pytest.approx(p.m * p.g / 2)
    assert u1 == pytest.approx(p.m * p.g / 2 / p.c_f)
    assert f1 + f2 == pytest.approx(4.5126)          # thesis 6.3.1: 0.46 * 9.81


def test_directions():
    p = ControllerParams()
    # target to the right: tilt negative (thrust axis (-sin phi, cos phi) toward +x) -> f1 > f2
    u1, u2, f1, f2 = control((1.5, 1, 0, 0, 0, 0), (1, 1, 0, 0, 0, 0), p)
    assert f1 > f2
    # target above: more collective thrust, no torque
    _, _, f1, f2 = control((1, 1.5, 0, 0, 0, 0), (1, 1, 0, 0, 0, 0), p)
    assert f1 == pytest.approx(f2) and f1 + f2 > p.m * p.g
    # attitude error is corrected: phi > 0 at hover -> torque negative -> f1 > f2
    _, _, f1, f2 = control((1, 1, 0, 0, 0, 0), (1, 1, 0.1, 0, 0, 0), p)
    assert f1 > f2


def test_clipping():
    p = ControllerParams(u_min=0.0, u_max=2000.0)
    u1, u2, f1, f2 = control((1, 5, 0, 0, 0, 0), (1, 1, 0, 0, 0, 0), p)
    assert u1 == u2 == 2000.0 and f1 == pytest.approx(2000 * p.c_f)


def test_fmu_equals_library(runner):
    r = runner("Controller")
    p = ControllerParams()
    rng = np.random.default_rng(3)
    refs = ("x_ref", "z_ref", "vx_ref", "vz_ref", "ax_ref", "az_ref")
    sts = ("x", "z", "phi", "vx", "vz", "omega")
    for _ in range(50):
        ref = rng.normal(1, 0.3, 6)
        st = rng.normal(1, 0.3, 6)
        st[2] = rng.normal(0, 0.2)
        r.set(**dict(zip(refs, ref)), **dict(zip(sts, st)))
        r.step(0.001)
        assert r.get("u1", "u2", "f1_cmd", "f2_cmd") == pytest.approx(control(ref, st, p), rel=1e-12)
    # at zero error before any step the FMU outputs the hover command
    r2 = runner("Controller", instance="second")
    assert r2.get("f1_cmd", "f2_cmd") == pytest.approx([EQUIVALENT_RIGID.m * 9.81 / 2] * 2)
    assert not math.isnan(r2.get("u1")[0])


def _control_as_written(ref, state, p):
    """Steps 1-6 of flexfmu.flight.controller's docstring as first written (attribute reads,
    a wrap function, min/max clipping): the reference the per-step code must equal to the bit."""
    xr, zr, vxr, vzr, axr, azr = ref
    x, z, phi, vx, vz, om = state
    k = p.gains
    Fx = p.m * (axr + k.kp * (xr - x) + k.kd * (vxr - vx))
    Fz = p.m * (azr + k.kp * (zr - z) + k.kd * (vzr - vz) + p.g)
    phi_d = math.atan2(-Fx, Fz)
    T = -Fx * math.sin(phi) + Fz * math.cos(phi)
    tau = p.J * (k.kr * ((phi_d - phi + math.pi) % (2 * math.pi) - math.pi) - k.kw * om)
    f1, f2 = 0.5 * (T - tau / p.L), 0.5 * (T + tau / p.L)
    u1 = min(max(f1 / p.c_f, p.u_min), p.u_max)
    u2 = min(max(f2 / p.c_f, p.u_min), p.u_max)
    return u1, u2, u1 * p.c_f, u2 * p.c_f


def test_control_equals_the_written_steps_to_the_bit():
    """The per-step code (constants read as one tuple, clipping by comparisons) gives the same
    floats as the steps written out, for gains and limits changed with dataclasses.replace
    too (the tuple is formed again), in and out of the clipping range, and a NaN passes."""
    import dataclasses

    from flexfmu.flight.params import ControllerGains

    rng = np.random.default_rng(8)
    ps = [ControllerParams(), ControllerParams(u_min=-50.0, u_max=1500.0),
          dataclasses.replace(ControllerParams(), m=0.7, gains=ControllerGains(kp=9.0, kr=200.0))]
    n_clipped = 0
    for p in ps:
        for _ in range(300):
            ref = tuple(rng.normal(1.0, 2.0, 6).tolist())
            st = tuple(rng.normal(1.0, 2.0, 6).tolist())
            got, want = control(ref, st, p), _control_as_written(ref, st, p)
            assert got == want
            n_clipped += got[0] in (p.u_min, p.u_max) or got[1] in (p.u_min, p.u_max)
    assert 50 < n_clipped < 800                           # both branches were exercised
    got = control((math.nan, 1, 0, 0, 0, 0), (1, 1, 0, 0, 0, 0), ControllerParams())
    assert all(math.isnan(v) for v in got)
