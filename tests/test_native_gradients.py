"""Derivatives on the native kernel (issue 23): its forward-mode tangents against XLA's derivatives.

* float64, fixed step (refine's 0.01 s, 8 s bound): the Jacobian of the landing x, y, flight
  time, maximum height and distance in the 14 design variables, native (``jax.jacfwd`` through
  the kernel's ``custom_jvp``) against XLA (``jax.jacfwd`` of :func:`discus_jax.simulate`, scan
  loop), relative agreement <= 1e-6 (per row, scaled by the row's largest entry); float32 (both
  kernels float32) <= 1e-3 (benchmarks/gradients.py checks 1,000 releases);
* the tangent kernel's forward results are the forward kernel's, bit for bit;
* ``jax.jvp``, ``jax.jacfwd`` and ``jax.grad`` of user code through ``make_batch_simulator`` and
  ``make_robust_evaluator`` on ``Native()`` agree with each other and with central differences;
* sensitivity's gradient (``backend=Auto()`` picks the native tangents) equals XLA's;
* stall hysteresis: refused when differentiated on ``Native()`` (a message naming it and the
  XLA backend), and ``gradient_backend(Auto())`` falls back to XLA.

Skipped where this machine has no C compiler.
"""

import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import aero, sensitivities
from discus_jax import native as N
from discus_jax.batch import XLA, Auto, Native, gradient_backend, make_batch_simulator
from discus_jax.native import build, gradient_unsupported_reason
from discus_jax.robustness import make_robust_evaluator
from discus_jax.solvers import InertialLawsonRK4
from discus_jax.throw import Scan, default_aero, simulate
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, SWEET_SPOT, Conditions

pytestmark = pytest.mark.skipif(
    shutil.which(build.COMPILER) is None, reason=f"no C compiler ({build.COMPILER!r} not found)"
)

SOLVER = InertialLawsonRK4(step=0.01)  # refine's fixed step
T_MAX = 8.0
COND = Conditions()


def releases(n: int, seed: int = 0) -> np.ndarray:
    """Half near the sweet spot (Table 1's MC ranges), half in the GA box."""
    rng = np.random.default_rng(seed)
    near = SWEET_SPOT + rng.uniform(-1, 1, (n - n // 2, 14)) * MC_HALF_WIDTH
    return np.concatenate([near, rng.uniform(GA_LOW, GA_HIGH, (n // 2, 14))])


def outputs(fl):
    return jnp.stack([fl.x, fl.y, fl.flight_time, fl.max_height, jnp.where(fl.landed, fl.distance, 0.0)], -1)


def native_jacobian(X):
    f = jax.vmap(
        jax.jacfwd(lambda x: outputs(Native().flights(x[None], COND, default_aero(), solver=SOLVER, t_max=T_MAX))[0])
    )
    return np.asarray(jax.jit(f)(X))


_REFERENCES: dict = {}


def xla_jacobian(dtype):
    """``(X [24, 14], J [24, 5, 14])``: XLA's Jacobians (forward mode through the scan loop) in ``dtype``."""
    key = np.dtype(dtype).name
    if key not in _REFERENCES:
        X = releases(24)
        one = jax.jacfwd(lambda x: outputs(simulate(x, COND, default_aero(), solver=SOLVER, t_max=T_MAX, loop=Scan())))
        J = jax.jit(lambda X: jax.lax.map(one, X))(jnp.asarray(X, dtype))
        _REFERENCES[key] = (X, np.asarray(J, np.float64))
    return _REFERENCES[key]


@pytest.fixture(scope="module")
def reference():
    return xla_jacobian(jnp.float64)


def row_relative(J, ref):
    return np.abs(J - ref) / (np.max(np.abs(ref), axis=-1, keepdims=True) + 1e-30)


@pytest.mark.parametrize("dtype, tol", [(jnp.float64, 1e-6), (jnp.float32, 1e-3)])
def test_native_jacobian_matches_xla(dtype, tol):
    X, ref = xla_jacobian(dtype)
    J = native_jacobian(jnp.asarray(X, dtype))
    assert np.all(np.isfinite(J))
    rel = row_relative(J.astype(np.float64), ref)
    assert rel.max() <= tol, (
        f"{np.dtype(dtype).name}: largest relative gap {rel.max():.2e} at {np.unravel_index(rel.argmax(), rel.shape)}"
    )


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_tangent_kernel_forward_bits(dtype):
    """The tangent kernel's primal results are the forward kernel's bit for bit (the C entry points on
    identical inputs: landed, x, y, time, max height, steps)."""
    X = jnp.asarray(releases(64, seed=3), dtype)
    model = default_aero()
    spline = int(aero.prepare(model, jnp.zeros(14, dtype)).rising_d2 is not None)
    flags = (1, int(bool(model.table.uniform)), 0, spline, float(COND.rho), float(COND.g), *map(float, COND.wind))
    setup = N._Setup(COND, model, SOLVER, T_MAX, flags, 2, np.dtype(dtype))
    y0, prm, maxs, curves, cost, _, _ = N._inputs(setup, X, len(X))
    seeds = [np.asarray(N._to_bits(a.astype(dtype))) for a in N._seeds(setup, X, len(X))[:3]]
    floats = [np.asarray(a) for a in N._callback_args(setup, y0, prm, curves, cost)]
    args = (floats[0], floats[1], np.asarray(maxs), *floats[2:])
    kw = dict(flags=flags, threads=2, dtype=np.dtype(dtype))
    out, steps = N._host_run(*args, **kw)
    out_t, steps_t, dout = N._host_tangents(*args, *seeds, **kw)
    assert np.array_equal(out, out_t) and np.array_equal(steps, steps_t)
    assert np.all(np.isfinite(N._from_bits(dout, dtype)))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_tangent_directions_are_independent(dtype):
    """Each direction is its own dual number (the kernel's tangent pass loops over the nd directions given):
    a call with some of the 14 directions gives those columns of the call with all 14, bit for bit, the
    first three and the four the curve depends on (d_fca, r_mr, thk, w: the curve's gathers); 40 releases
    on one thread, so a block ends with parked lanes."""
    X = jnp.asarray(releases(40, seed=4), dtype)
    model = default_aero()
    spline = int(aero.prepare(model, jnp.zeros(14, dtype)).rising_d2 is not None)
    flags = (1, int(bool(model.table.uniform)), 0, spline, float(COND.rho), float(COND.g), *map(float, COND.wind))
    setup = N._Setup(COND, model, SOLVER, T_MAX, flags, 1, np.dtype(dtype))
    y0, prm, maxs, curves, cost, _, _ = N._inputs(setup, X, len(X))
    seeds = [np.asarray(a.astype(dtype)) for a in N._seeds(setup, X, len(X))[:3]]
    floats = [np.asarray(a) for a in N._callback_args(setup, y0, prm, curves, cost)]
    args = (floats[0], floats[1], np.asarray(maxs), *floats[2:])
    kw = dict(flags=flags, threads=1, dtype=np.dtype(dtype))

    def dout(cols):
        bits = [np.asarray(N._to_bits(jnp.asarray(np.ascontiguousarray(a[..., cols])))) for a in seeds]
        return N._from_bits(N._host_tangents(*args, *bits, **kw)[2], dtype)

    full = dout(slice(0, 14))
    assert np.all(np.isfinite(full)) and np.any(full[..., 10:] != 0)
    for cols in (slice(0, 3), slice(10, 14)):
        assert np.array_equal(dout(cols), full[..., cols]), cols


def test_transforms_through_public_api():
    """jax.jvp, jax.jacfwd and jax.grad of user code through make_batch_simulator on Native(), and
    central differences (float64, fixed step)."""
    sim = make_batch_simulator(solver=SOLVER, t_max=T_MAX, dtype=jnp.float64, backend=Native())
    X = jnp.asarray(releases(4, seed=5)[:2], jnp.float64)

    def user(X):  # some user objective of the flights
        fl = sim(X)
        return jnp.sum(fl.distance * jnp.tanh(fl.g1)) + 0.5 * jnp.sum(fl.max_height)

    g = np.asarray(jax.jit(jax.grad(user))(X))
    jf = np.asarray(jax.jit(jax.jacfwd(user))(X))
    v = jnp.asarray(np.random.default_rng(1).normal(size=X.shape))
    _, jv = jax.jit(lambda X, v: jax.jvp(user, (X,), (v,)))(X, v)
    np.testing.assert_allclose(g, jf, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(float(jv), float(np.sum(g * np.asarray(v))), rtol=1e-10)
    # central differences, each variable of the first design in its own scale (1e-5 of its MC range)
    f = jax.jit(user)
    fd = np.empty(14)
    for i in range(14):
        e = np.zeros_like(np.asarray(X))
        e[0, i] = 1e-5 * MC_HALF_WIDTH[i]
        fd[i] = (float(f(X + e)) - float(f(X - e))) / (2 * e[0, i])
    np.testing.assert_allclose(g[0], fd, rtol=2e-5, atol=1e-6 * np.max(np.abs(fd)))


def test_grad_through_robust_evaluator():
    """jax.grad of user code through make_robust_evaluator on Native() (the default step rule), against
    jax.jacfwd and central differences of the mean perturbed distance."""
    ev = make_robust_evaluator(n=16, dtype=jnp.float64, backend=Native())
    key = jax.random.key(7)
    x = jnp.asarray(SWEET_SPOT[None], jnp.float64)

    def user(x):
        return jnp.sum(ev.fn(x, key).mean_distance)

    g = np.asarray(jax.jit(jax.grad(user))(x))[0]
    jf = np.asarray(jax.jit(jax.jacfwd(user))(x))[0]
    np.testing.assert_allclose(g, jf, rtol=1e-12, atol=1e-12)
    f = jax.jit(user)
    for i in (0, 3, 7):  # gamma, pitch, spin r
        e = np.zeros((1, 14))
        e[0, i] = 1e-5 * MC_HALF_WIDTH[i]
        fd = (float(f(x + e)) - float(f(x - e))) / (2 * e[0, i])
        assert abs(g[i] - fd) <= 2e-5 * max(abs(fd), 1e-3), (i, g[i], fd)


def test_sensitivity_gradient_native_equals_xla(reference):
    """distance_gradient with backend=Auto() runs the native tangents on this CPU and gives XLA's gradient."""
    X, ref = reference
    assert gradient_backend(Auto(), default_aero(), SOLVER, jnp.float64) == Native()
    d, g = sensitivities.distance_gradient(X[0], solver=SOLVER, t_max=T_MAX, backend=Auto())
    np.testing.assert_allclose(g, ref[0, 4], rtol=1e-6, atol=1e-6 * np.max(np.abs(ref[0, 4])))


def test_hysteresis_refused():
    model = aero.default_model(hysteresis=True)
    why = gradient_unsupported_reason(model)
    assert why is not None and "hysteresis" in why
    assert gradient_backend(Auto(), model, SOLVER, jnp.float64) == Auto().xla
    assert isinstance(gradient_backend(XLA(), model, SOLVER, jnp.float64), XLA)
    with pytest.raises(ValueError, match="do not cover stall hysteresis"):
        gradient_backend(Native(), model, SOLVER, jnp.float64)
    sim = make_batch_simulator(aero=model, solver=SOLVER, t_max=T_MAX, dtype=jnp.float64, backend=Native())
    X = jnp.asarray(SWEET_SPOT[None], jnp.float64)
    sim(X)  # the forward kernel runs it
    with pytest.raises(NotImplementedError, match=r"do not cover stall hysteresis.*XLA\(\)"):
        jax.grad(lambda X: jnp.sum(sim(X).distance))(X)
