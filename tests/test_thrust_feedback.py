"""ControllerThrustFeedback (flexfmu.flight.thrust_feedback): the PI loop, the FMU against the
library, and the directions on T3 (short runs): the fault's peak position error falls with the
loop closed on the observer's thrust, the nominal one does not grow. The numbers themselves:
``orchestration/thrust_feedback.py``."""
import numpy as np
import pytest

import flexfmu
from flexfmu.analysis import observer as obs_analysis
from flexfmu.flight.controller import control
from flexfmu.flight.params import ControllerParams
from flexfmu.flight.thrust_feedback import (
    ThrustFeedback,
    ThrustFeedbackGains,
    control_with_feedback,
)

H = 1e-3
REF = (1.2, 1.1, 0.1, 0.0, 0.2, -0.1)
STATE = (1.0, 1.0, 0.02, 0.0, 0.1, -0.05)


def test_zero_gains_are_the_controller():
    loop = ThrustFeedback(ThrustFeedbackGains(k_p=0.0, k_i=0.0))
    out = control_with_feedback(REF, STATE, (3.0, 1.0), loop, ControllerParams())
    assert out[:4] == control(REF, STATE, ControllerParams())


def test_integral_removes_a_weak_rotor():
    """A rotor delivering 0.85 of its command, observed one step late: the integral drives the
    delivered thrust to the allocation."""
    loop, p = ThrustFeedback(ThrustFeedbackGains(k_p=0.0, k_i=20.0)), ControllerParams()
    delivered = (2.26, 2.26)
    for _ in range(3000):
        u1, u2, _, _, fa1, fa2 = control_with_feedback(REF, STATE, delivered, loop, p)
        loop.step((fa1, fa2), delivered, H)
        delivered = (0.85 * p.c_f * u1, p.c_f * u2)
    assert delivered == pytest.approx((fa1, fa2), rel=1e-9)
    assert loop.integral[0] == pytest.approx(fa1 / 0.85 - fa1, rel=1e-9) and abs(loop.integral[1]) < 1e-9


def test_fmu_equals_the_library(runner):
    rng = np.random.default_rng(2)
    gains = {"k_p": 1.5, "k_i": 12.0, "i_max": 0.3}
    r = runner("ControllerThrustFeedback", gains)
    loop, p = ThrustFeedback(ThrustFeedbackGains(**gains)), ControllerParams()
    names = ("x_ref", "z_ref", "vx_ref", "vz_ref", "ax_ref", "az_ref", "x", "z", "phi", "vx", "vz", "omega")
    for k in range(200):
        ref = np.array(REF) + 0.01 * rng.standard_normal(6)
        st = np.array(STATE) + 0.01 * rng.standard_normal(6)
        fh = 2.26 + 0.2 * rng.standard_normal(2)
        r.set(**dict(zip(names, [*ref, *st])), f1_hat=fh[0], f2_hat=fh[1])
        lib = control_with_feedback(tuple(ref), tuple(st), tuple(fh), loop, p)
        got = r.get("u1", "u2", "f1_cmd", "f2_cmd", "f1_alloc", "f2_alloc")
        assert got == pytest.approx(list(lib), rel=1e-12, abs=1e-12), k
        r.step(H)
        loop.step(lib[4:], tuple(fh), H)


def _peak(result, stop=3.0):
    """Peak position error [m] over the first ``stop`` seconds of ``result``."""
    keep = np.asarray(result.time) <= stop + 1e-9
    return obs_analysis.position_error({k: np.asarray(result[k])[keep] for k in ("x", "z", "x_ref", "z_ref")})["peak_m"]


@pytest.fixture(scope="module")
def runs(fmu_dir, t3_observer_open_loop):
    """Peak position error on T3's first 3.0 s per (fault, feedback): open loop, the 3.5 s flights
    test_thrust_observer.py also uses (tests/conftest.py, sample for sample the 3.0 s flights up to
    3.0 s); with the feedback, flown here for 3.0 s."""
    out = {}
    for f, r in t3_observer_open_loop.items():
        out[f, False] = _peak(r)
        out[f, True] = _peak(flexfmu.simulate(obs_analysis.flight_system(3, f, True, stop=3.0), fmu_dir=fmu_dir))
    return out


def test_feedback_directions_on_t3(runs):
    """Weak rotor, ground effect and all three faults at once: >= 3x less peak error (full T3:
    12.9x, 6.9x, 10.5x); motor lag: less; nominal: within 10 % of the open loop."""
    assert runs["nominal", True] <= 1.1 * runs["nominal", False]
    assert runs["weak", True] * 3 <= runs["weak", False]
    assert runs["ground", True] * 3 <= runs["ground", False]
    assert runs["lag", True] < runs["lag", False]
    assert runs["all", True] * 3 <= runs["all", False]
