"""The play operators' scan (hysteresis.play_scan) equals the sample-by-sample recursion bit for bit.

The reference below is the recursion of ``hysteresis.play_update`` written out in Python floats
(``hi if hi < w else w``, then ``lo if lo > w else w``), the loop ``play_outputs`` ran before the
scan; it lives here only, as the test's reference. Equality is asserted on the bytes, so a
signed zero or a tie resolved to another float fails."""
import numpy as np
import pytest

from flexfmu.sensing import hysteresis as hy


def reference(u, r, w0=None):
    u = [float(x) for x in u]
    r = [float(x) for x in r]
    w = [0.0] * len(r) if w0 is None else [float(x) for x in w0]
    out = np.empty((len(u), len(r)))
    for i, ri in enumerate(r):
        wi = w[i]
        for k, uk in enumerate(u):
            lo = uk - ri
            hi = uk + ri
            wi = hi if hi < wi else wi
            wi = lo if lo > wi else wi
            out[k, i] = wi
    return out


def same_bits(a, b):
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _inputs():
    rng = np.random.default_rng(7)
    r8 = hy.threshold_grid(8, 0.4)
    yield "random walk", np.cumsum(rng.standard_normal(1000)) * 0.1, r8, None
    yield "random, w0 given", rng.uniform(-1, 1, 777), r8, rng.uniform(-0.5, 0.5, 8)
    # every block length around SCAN_BLOCK, and shorter than one block
    for n in (1, 2, 3, hy.SCAN_BLOCK - 1, hy.SCAN_BLOCK, hy.SCAN_BLOCK + 1, 2 * hy.SCAN_BLOCK + 5):
        yield f"n={n}", rng.uniform(-1, 1, n), r8, rng.uniform(-1, 1, 8)
    # ties: the input on a coarse lattice, so u_k +- r lands exactly on earlier states
    q = rng.integers(-4, 5, 600) * 0.25
    yield "lattice ties", q, np.array([0.0, 0.25, 0.5, 1.0]), None
    # u at the band edge: every reversal exactly 2 r (the state touches both band edges)
    edge = np.tile([0.0, 0.5, 0.0, -0.5], 150)
    yield "band edge", edge, np.array([0.0, 0.25, 0.5]), np.array([0.0, 0.25, -0.25])
    # signed zeros in the input and in w0, r = 0 (u - 0 = -0.0 for u = -0.0, u + 0 = +0.0)
    z = np.array([0.0, -0.0, 0.0, -0.0, -0.0, 1.0, -0.0, 0.0, -1.0, -0.0] * 40)
    yield "signed zeros", z, np.array([0.0, 0.5, 1.0]), np.array([-0.0, -0.0, 0.0])
    yield "signed zeros, w0 +0", z, np.array([0.0, 1.0]), np.array([0.0, -0.0])
    # constant input, and an input held then stepping (the stair of a bench record)
    yield "constant", np.full(300, 0.3), r8, None
    yield "stair", np.repeat(rng.uniform(-1, 1, 12), 50), r8, np.full(8, 0.1)
    # large and tiny magnitudes (rounding of u +- r)
    yield "magnitudes", rng.standard_normal(500) * 1e-4, hy.threshold_grid(8, 3e-5), None
    yield "big", rng.standard_normal(500) * 1e6 + 1e8, hy.threshold_grid(5, 7.3e5), None


@pytest.mark.parametrize("name,u,r,w0", list(_inputs()), ids=[x[0] for x in _inputs()])
def test_scan_equals_recursion_bit_for_bit(name, u, r, w0):
    got = hy.play_outputs(u, r, w0)
    assert same_bits(got, reference(u, r, w0)), name


def test_scan_equals_stepper_and_simulate():
    """play_outputs (through simulate) and PIStepper (play_update's recursion per sample) agree to the bit."""
    rng = np.random.default_rng(3)
    u = np.sin(np.linspace(0, 25, 900)) * np.linspace(0.2, 1.0, 900) + 0.01 * rng.standard_normal(900)
    model = hy.uniform_model(0.3, 0.5, 8, -1.0)
    w0 = np.full(model.r.shape, u[0])
    s = hy.PIStepper(model, w0)
    stepped = np.array([s.step(x) for x in u])
    assert same_bits(hy.simulate(model, u, w0), stepped)


def test_fuzz_small_blocks(monkeypatch):
    """Many short records on a lattice with signed zeros, r = 0 and w0 at +-0 or on the lattice,
    with blocks of 1..7 samples so every path through the block pass is taken."""
    rng = np.random.default_rng(11)
    for case in range(300):
        monkeypatch.setattr(hy, "SCAN_BLOCK", int(rng.integers(1, 8)))
        n = int(rng.integers(1, 40))
        u = rng.integers(-3, 4, n) * 0.5
        u[rng.random(n) < 0.3] = -0.0
        r = np.unique(np.concatenate([[0.0], rng.integers(0, 4, 2) * 0.5]))
        w0 = rng.choice([-0.0, 0.0, 0.5, -1.0, 1.5], r.size)
        assert same_bits(hy.play_outputs(u, r, w0), reference(u, r, w0)), (case, u, r, w0)


def naive_scan(u, r, w0):
    """A scan that composes clamps by value only (clip of the endpoints): right as numbers,
    wrong in the sign of a zero."""
    lo, hi = np.subtract.outer(u, r), np.add.outer(u, r)
    a, b = np.full(r.shape, -np.inf), np.full(r.shape, np.inf)
    out = np.empty(lo.shape)
    for k in range(u.size):
        a, b = np.clip(a, lo[k], hi[k]), np.clip(b, lo[k], hi[k])
        out[k] = np.clip(w0, a, b)
    return out


def test_the_comparison_can_fail():
    """The byte comparison sees what a value comparison does not: the value-only composition
    equals the recursion as numbers but not as bits on signed zeros; the scan equals it as bits."""
    z = np.array([0.0, -0.0, 1.0, -0.0, 0.0, -1.0, -0.0] * 3)
    r, w0 = np.array([0.0, 0.5]), np.array([-0.0, 0.0])
    ref = reference(z, r, w0)
    naive = naive_scan(z, r, w0)
    assert np.array_equal(naive, ref) and not same_bits(naive, ref)
    assert same_bits(hy.play_outputs(z, r, w0), ref)


def test_cache_returns_copies_of_the_same_bits():
    """A repeated input is served from the cache: the same bits, and a caller's write to its copy
    does not reach the next caller."""
    rng = np.random.default_rng(5)
    u, r = rng.standard_normal(300), hy.threshold_grid(4, 0.5)
    first = hy.play_outputs(u, r)
    first[:] = 7.0
    again = hy.play_outputs(u, r)
    assert same_bits(again, reference(u, r))
    assert same_bits(hy.play_outputs(u, r, np.zeros(4) + 0.1), reference(u, r, np.zeros(4) + 0.1))
