"""Batched, sharded evaluation equals single-trajectory runs; sweeps."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import simulate
from discus_jax.batch import XLA, make_batch_simulator
from discus_jax.solvers import DEFAULT_SOLVER, BodyRK4, InertialLawsonRK4
from discus_jax.step_rule import StepRule
from discus_jax.sweep import grid_designs, parse_grid, random_designs
from discus_jax.throw import While
from discus_jax.variables import GA_HIGH, GA_LOW, SWEET_SPOT, InputError


@pytest.mark.parametrize("solver", [InertialLawsonRK4(), BodyRK4()])
def test_sharded_equals_single_device_and_loop(solver):
    X = random_designs(37, seed=3)  # not a multiple of the device count or the chunk
    one = make_batch_simulator(solver=solver, backend=XLA(devices=jax.devices()[:1], chunk=8), dtype=jnp.float64)
    two = make_batch_simulator(solver=solver, dtype=jnp.float64, backend=XLA(chunk=8))
    assert one.n_devices == 1 and two.n_devices == 2 and two.backend.name == "xla"
    a, b = one(X), two(X)
    for f in ("distance", "x", "y", "flight_time", "g1", "max_height", "release_aoa_deg"):
        np.testing.assert_allclose(
            np.asarray(a[f] if isinstance(a, dict) else getattr(a, f)),
            np.asarray(getattr(b, f)),
            rtol=0,
            atol=1e-12,
            err_msg=f,
        )
    np.testing.assert_array_equal(np.asarray(a.in_sector), np.asarray(b.in_sector))
    # and each row equals the un-batched single-trajectory function
    for i in (0, 17, 36):
        s = simulate(jnp.asarray(X[i]), solver=solver, loop=While())
        assert abs(float(s.distance) - float(b.distance[i])) < 1e-9


def test_batch_bad_values():
    with pytest.raises(ValueError, match="chunk = 0: valid values are integers >= 1"):
        XLA(chunk=0)
    with pytest.raises(ValueError, match="backend = 'xla': expected a backend object"):
        make_batch_simulator(backend="xla")  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="t_max = 0"):
        make_batch_simulator(t_max=0)
    with pytest.raises(ValueError, match="power of 2"):
        make_batch_simulator(solver=InertialLawsonRK4(step=StepRule(0.003, 0.02)))


def test_one_default_solver():
    """simulate and the batch simulator default to the same solver (InertialLawsonRK4, per-throw step)."""
    assert DEFAULT_SOLVER == InertialLawsonRK4() and hash(DEFAULT_SOLVER) == hash(InertialLawsonRK4())
    X = random_designs(6, seed=4)
    b = make_batch_simulator(dtype=jnp.float64)(X)
    for i in range(len(X)):
        assert float(simulate(jnp.asarray(X[i]), loop=While()).distance) == pytest.approx(
            float(b.distance[i]), abs=1e-9
        )


def test_sharded_output_is_sharded():
    sim = make_batch_simulator(backend=XLA(chunk=4))
    fl = sim(random_designs(8, seed=0))
    assert len(fl.distance.sharding.device_set) == 2


def test_parse_grid_and_product():
    name, vals = parse_grid("gamma=30:40:3")
    assert name == "gamma" and np.allclose(vals, [30, 35, 40])
    X = grid_designs(SWEET_SPOT, [parse_grid("gamma=30:40:3"), parse_grid("r=5:7:2")])
    assert X.shape == (6, 14)
    assert np.allclose(X[:, 0], [30, 30, 35, 35, 40, 40]) and np.allclose(X[:, 7], [5, 7] * 3)
    assert np.allclose(X[:, 1], SWEET_SPOT[1])
    for bad in ("gamma", "gamma=1:2", "foo=1:2:3", "gamma=1:2:0", "gamma=a:2:3"):
        with pytest.raises(InputError, match="--grid"):
            parse_grid(bad)


def test_random_designs_in_box():
    X = random_designs(1000, seed=1)
    assert np.all(X >= GA_LOW) and np.all(X <= GA_HIGH)
    assert np.array_equal(X, random_designs(1000, seed=1))
