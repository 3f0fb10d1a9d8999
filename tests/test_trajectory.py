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
