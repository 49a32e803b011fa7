"""The experimental per-throw adaptive integrator against the diffrax reference."""

import jax
import jax.numpy as jnp
import numpy as np

from discus_jax.adaptive import simulate_adaptive
from discus_jax.reference import reference_flight
from discus_jax.variables import MC_HALF_WIDTH, SWEET_SPOT


def test_adaptive_near_sweet_spot_within_1cm():
    rng = np.random.default_rng(0)
    X = SWEET_SPOT + MC_HALF_WIDTH * (2 * rng.random((12, 14)) - 1)
    ref_fn = jax.jit(lambda x: reference_flight(x).distance)
    ref = np.array([float(ref_fn(jnp.asarray(x, jnp.float64))) for x in X])
    run = jax.jit(jax.vmap(simulate_adaptive))
    for dtype in (jnp.float64, jnp.float32):
        fl = run(jnp.asarray(X, dtype))
        assert np.all(np.asarray(fl.landed))
        err = np.abs(np.asarray(fl.distance, float) - ref)
        assert err.max() < 0.01, (dtype, err)
    # pinned to the default fixed step (h = 2.5 ms throughout) it agrees too
    fixed = jax.jit(jax.vmap(lambda x: simulate_adaptive(x, h0=0.0025, h_max=0.0025, h_min=0.0025)))
    fl2 = fixed(jnp.asarray(X[:3], jnp.float64))
    assert np.max(np.abs(np.asarray(fl2.distance) - ref[:3])) < 0.01
