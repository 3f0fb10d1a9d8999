import numpy as np
import pytest

from flexfmu.flight.rotors import (
    C_F,
    command_for_thrust,
    command_to_speed,
    speed_to_command,
    thrust_polynomial,
    thrust_quadratic,
)


def test_quadratic_eq_3_26():
    w = np.array([-30.0, 0.0, 42.5])
    u = speed_to_command(w)
    assert u.tolist() == [-900.0, 0.0, 42.5**2]
    assert thrust_quadratic(u) == pytest.approx(C_F * np.abs(w) * w)
    assert command_to_speed(u) == pytest.approx(w)
    assert command_for_thrust(thrust_quadratic(u)) == pytest.approx(u)


def test_polynomial_eq_5_7_idle():
    # thesis 5.3: the 16 Hz idle clips the thrust at about 0.33 N
    assert thrust_polynomial(0.0) == pytest.approx(0.3216)
    assert thrust_polynomial(16.0) == thrust_polynomial(5.0)
    assert thrust_polynomial(90.0) > 11.0


def test_fmu_equals_library(runner):
    r = runner("Rotors", {"c_f": 2e-3})
    for u1, u2 in [(100.0, 2000.0), (-50.0, 0.0)]:
        r.set(u1=u1, u2=u2)
        r.step(0.01)
        assert r.get("f1", "f2") == pytest.approx([2e-3 * u1, 2e-3 * u2])
