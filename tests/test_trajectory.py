import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.flight.trajectory import Trajectory, shape


def test_shape_is_rest_to_rest():
    s, ds, dds = shape(np.array([0.0, 1.0]))
    assert s.tolist() == [0.0, 1.0]
    assert np.allclose(ds, 0) and np.allclose(dds, 0)
    # Eq. 3.46 written in t and T, evaluated directly
    T, t = 5.0, 1.7
    direct = t**5 * (126 * T**4 - 420 * T**3 * t + 540 * T**2 * t**2 - 315 * T * t**3 + 70 * t**4) / T**9
    assert shape(t / T)[0] == pytest.approx(direct, rel=1e-12)


def test_ends_at_rest_at_target():
    tr = Trajectory(x_start=1, z_start=1, x_end=2, z_end=3, t_start=1.0, duration=4.0)
    x, z, vx, vz, ax, az = tr.evaluate(5.0)
    assert (x, z) == pytest.approx((2.0, 3.0), abs=1e-12)
    assert (vx, vz, ax, az) == pytest.approx((0, 0, 0, 0), abs=1e-12)
    x, z, vx, vz, *_ = tr.evaluate(3.0)        # mid-way: half way, moving
    assert (x, z) == pytest.approx((1.5, 2.0))
    assert vz > 0
    # velocity is the derivative of position
    t = np.linspace(0, 6, 6001)
    x, z, vx, vz, ax, az = tr.evaluate(t)
    assert np.allclose(np.gradient(z, t), vz, atol=2e-4)
    assert np.allclose(np.gradient(vz, t), az, atol=2e-3)


def test_bad_duration():
    with pytest.raises(FlexError, match="duration"):
        Trajectory(duration=0.0)


def test_fmu_equals_library(runner):
    params = dict(x_end=2.0, z_end=2.0, t_start=0.5, duration=3.0)
    r = runner("Trajectory", params)
    lib = Trajectory(**params)
    names = ("x_ref", "z_ref", "vx_ref", "vz_ref", "ax_ref", "az_ref")
    assert r.get(*names) == pytest.approx([float(v) for v in lib.evaluate(0.0)])
    for _ in range(400):
        r.step(0.01)
        assert r.get(*names) == pytest.approx([float(v) for v in lib.evaluate(r.t)], abs=1e-12)
    assert r.get("x_ref", "z_ref", "vz_ref") == pytest.approx([2.0, 2.0, 0.0], abs=1e-12)


def _float_as_written(tr, t):
    """The one-time path as first written (the clipped tau through the polynomials, powers by
    pow, sums left to right): what the per-step code must equal to the bit."""
    from flexfmu.flight.trajectory import _CD, _CDD, _CS
    T = tr.duration
    tau = (t - tr.t_start) / T
    tc = min(max(tau, 0.0), 1.0)
    s = sum(c * tc ** (5 + k) for k, c in enumerate(_CS))
    if 0.0 < tau < 1.0:
        ds = sum(c * tc ** (4 + k) for k, c in enumerate(_CD))
        dds = sum(c * tc ** (3 + k) for k, c in enumerate(_CDD))
    else:
        ds = dds = 0.0
    dx, dz = tr.x_end - tr.x_start, tr.z_end - tr.z_start
    return (tr.x_start + dx * s, tr.z_start + dz * s,
            dx * ds / T, dz * ds / T, dx * dds / T**2, dz * dds / T**2)


def test_float_path_to_the_bit():
    """One time as a float (the FMU's per-step path: constants and the values before and
    after the move formed once) gives the floats of the path as first written to the bit,
    before, at the ends of, during and after the move, also for negative displacements; and
    the array path's values to round-off (numpy's power and C's pow differ in the last bit)."""
    for tr in (Trajectory(x_end=2.0, z_end=2.0), Trajectory(x_start=0.3, z_start=2.5, x_end=-1.2,
                                                             z_end=0.25, t_start=0.5, duration=2.5)):
        ts = np.concatenate([[0.0, tr.t_start, tr.t_start + tr.duration],
                             np.linspace(-1.0, tr.t_start + tr.duration + 2.0, 997)])
        arr = np.array([np.asarray(v, dtype=float) for v in tr.evaluate(ts)])
        for i, t in enumerate(ts.tolist()):
            got = tr.evaluate(t)
            assert all(type(v) is float for v in got)
            assert got == _float_as_written(tr, t)
            assert np.allclose(got, arr[:, i], rtol=1e-12, atol=1e-12)
