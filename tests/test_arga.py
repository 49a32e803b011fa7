"""Tests for `discus_jax.search.arga` (real-coded adaptive-range GA).

Convergence on ZDT1/ZDT2 (Zitzler, Deb & Thiele 2000) and Deb's constrained CONSTR problem
against their analytic fronts (hypervolumes cross-checked with moocore); the range adaptation
(estimated from the right individuals, moving to the optimal region, confining the offspring);
determinism, shapes, dtypes, bounds, validation (the ask/tell protocol and `run` are the search
base's, tested in test_nsga2.py).
"""

import math

import jax
import jax.numpy as jnp
import moocore
import numpy as np
import pytest
from jax.scipy.special import ndtri

from discus_jax import pareto
from discus_jax.search import ARGA, arga

F32 = jnp.float32


def _zdt1(X):
    f1 = X[:, 0]
    g = 1 + 9 * jnp.mean(X[:, 1:], axis=1)
    return jnp.stack([f1, g * (1 - jnp.sqrt(f1 / g))], axis=1), None


def _zdt2(X):
    f1 = X[:, 0]
    g = 1 + 9 * jnp.mean(X[:, 1:], axis=1)
    return jnp.stack([f1, g * (1 - (f1 / g) ** 2)], axis=1), None


_SHIFT = 0.7


def _zdt1_shifted(X):
    """ZDT1 with the optimal x_{2..d} moved from the bound 0 to 0.7 (inside the box)."""
    f1 = X[:, 0]
    g = 1 + 9 * jnp.mean((X[:, 1:] - _SHIFT) ** 2, axis=1)
    return jnp.stack([f1, g * (1 - jnp.sqrt(f1 / g))], axis=1), None


def _constr(X):
    """Deb's CONSTR: min (x1, (1 + x2)/x1), x1 in [0.1, 1], x2 in [0, 5],
    s.t. x2 + 9 x1 >= 6 and -x2 + 9 x1 >= 1."""
    x1, x2 = X[:, 0], X[:, 1]
    F = jnp.stack([x1, (1 + x2) / x1], axis=1)
    g1 = x2 + 9 * x1 - 6
    g2 = -x2 + 9 * x1 - 1
    return F, jnp.maximum(0, -g1) + jnp.maximum(0, -g2)


_REF = jnp.array([1.1, 1.1], F32)
_HV_ZDT1 = (1.1 - 1.0 + 2.0 / 3.0) + 0.1 * 1.1  # ∫(r2 - 1 + sqrt f1) + (r1 - 1) r2
_HV_ZDT2 = (1.1 - 1.0 + 1.0 / 3.0) + 0.1 * 1.1
_REF_CONSTR = jnp.array([1.1, 10.0], F32)
# Front: x2 = 6 - 9 x1 (f2 = (7 - 9 f1)/f1) for f1 in [7/18, 2/3], x2 = 0 (f2 = 1/f1) for f1 in [2/3, 1].
_HV_CONSTR = 10.0 * (1 - 7 / 18) - (7 * math.log(12 / 7) - 2.5 + math.log(1.5)) + 0.1 * (10.0 - 1.0)


def _leaves_np(tree):
    def conv(x):
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            x = jax.random.key_data(x)
        return np.asarray(x)

    return [conv(x) for x in jax.tree.leaves(tree)]


def test_constr_true_hypervolume_formula():
    """The closed form of the CONSTR front's hypervolume against moocore on a dense front."""
    a = np.linspace(7 / 18, 2 / 3, 20001)
    b = np.linspace(2 / 3, 1.0, 20001)
    front = np.concatenate([np.stack([a, (7 - 9 * a) / a], 1), np.stack([b, 1 / b], 1)])
    # the staircase of 40,002 points lies below the front by at most sum(Δf1 Δf2) < 1e-4
    gap = _HV_CONSTR - moocore.hypervolume(front, ref=[1.1, 10.0])
    assert 0 <= gap < 1e-4


# --------------------------------------------------------------------------- convergence


@pytest.mark.parametrize("problem,hv_true", [(_zdt1, _HV_ZDT1), (_zdt2, _HV_ZDT2)], ids=["zdt1", "zdt2"])
def test_zdt_hypervolume(problem, hv_true):
    """d = 30, pop 100, 250 generations: within 2 % of the true front's hypervolume (100 points
    cannot exceed about 99.3 % of it), far from it at the start."""
    n_var = 30
    state, hv = ARGA(pop_size=100).run(
        jax.random.key(0), problem, jnp.zeros(n_var, F32), jnp.ones(n_var, F32), 250, _REF
    )
    hv = np.asarray(hv)
    assert hv.shape == (251,)
    ratio = hv[-1] / hv_true
    print(f"{problem.__name__} HV ratio {ratio:.5f}")
    assert 0.98 <= ratio <= 1.0
    assert hv[0] < 0.7 * hv_true
    F = np.asarray(state.population.F, float)
    np.testing.assert_allclose(hv[-1], moocore.hypervolume(F, ref=[1.1, 1.1]), rtol=1e-5)
    assert int(state.generation) == 250 and bool(state.extra.adapted)
    X = np.asarray(state.population.X)
    assert X.dtype == np.float32 and X.min() >= 0.0 and X.max() <= 1.0
    # on the Pareto set: x_{2..30} at (or very near) 0
    assert np.median(X[:, 1:]) < 1e-3


@pytest.fixture(scope="module")
def constr_run():
    low, high = jnp.array([0.1, 0.0], F32), jnp.array([1.0, 5.0], F32)
    return ARGA(pop_size=80).run(jax.random.key(3), _constr, low, high, 100, _REF_CONSTR)


def test_constrained_hypervolume(constr_run):
    state, hv = constr_run
    ratio = float(hv[-1]) / _HV_CONSTR
    print(f"CONSTR HV ratio {ratio:.5f}")
    assert 0.98 <= ratio <= 1.0
    pop = state.population
    cv = np.asarray(pop.cv)
    assert (cv == 0).all()
    X = np.asarray(pop.X)
    assert (X[:, 1] + 9 * X[:, 0] >= 6 - 1e-5).all() and (-X[:, 1] + 9 * X[:, 0] >= 1 - 1e-5).all()
    ok = cv <= 0
    np.testing.assert_allclose(
        float(hv[-1]), moocore.hypervolume(np.asarray(pop.F, float)[ok], ref=[1.1, 10.0]), rtol=1e-5
    )


# --------------------------------------------------------------------------- range adaptation


def test_range_adaptation_moves_to_the_optimal_region():
    """Shifted ZDT1: the Pareto set is x_{2..d} = 0.7, x_1 in [0, 1]. The adapted range must
    centre on 0.7 with a spread far below the initial one (σ ≈ 0.29 of a uniform [0, 1]) for
    x_{2..d}, and stay wide along x_1 (the front spans it)."""
    n_var = 8
    alg = ARGA(pop_size=60, adapt_every=5)
    low, high = jnp.zeros(n_var, F32), jnp.ones(n_var, F32)
    state, _ = alg.run(jax.random.key(7), _zdt1_shifted, low, high, 100)
    mu, sigma = map(np.asarray, alg.search_range(state.extra, low, high))
    print("mu", mu.round(4), "sigma", sigma.round(4))
    assert bool(state.extra.adapted)
    assert np.abs(mu[1:] - _SHIFT).max() < 0.03
    assert sigma[1:].max() < 0.05
    assert 0.3 < mu[0] < 0.7 and sigma[0] > 0.2


def test_range_is_estimated_from_the_best_survivors():
    """With adapt_every = 1 a single `tell` sets mean/std to the statistics of the n_t best of
    parents ∪ offspring (by `pareto.survival`), not of the whole population."""
    rng = np.random.default_rng(0)
    alg = ARGA(pop_size=20, adapt_every=1, top_frac=0.25)
    X0 = rng.random((20, 3)).astype(np.float32)
    Xo = rng.random((20, 3)).astype(np.float32)
    F0, Fo = _zdt1(jnp.asarray(X0))[0], _zdt1(jnp.asarray(Xo))[0]
    s0 = alg.initial_state(jax.random.key(0), X0, F0)
    assert not bool(s0.extra.adapted)
    s1 = alg.tell(s0, Xo, Fo, None)
    assert bool(s1.extra.adapted) and alg.num_top == 5
    Xall = np.concatenate([X0, Xo])
    idx = np.asarray(pareto.survival(jnp.concatenate([F0, Fo]), jnp.zeros(40, F32), 20))
    best = Xall[idx[:5]]
    np.testing.assert_allclose(np.asarray(s1.extra.mean), best.mean(0), rtol=1e-5)
    np.testing.assert_allclose(np.asarray(s1.extra.std), best.std(0, ddof=1), rtol=1e-5)
    np.testing.assert_array_equal(np.asarray(s1.population.X), Xall[idx])
    # and not the population's statistics
    assert np.abs(np.asarray(s1.extra.mean) - Xall[idx].mean(0)).max() > 1e-3


def test_adapt_every_schedule():
    alg = ARGA(pop_size=10, adapt_every=3)
    low, high = jnp.zeros(2, F32), jnp.ones(2, F32)
    X = alg.init(jax.random.key(0), low, high)
    state = alg.initial_state(jax.random.key(0), X, _zdt1(X)[0])
    means = [np.asarray(state.extra.mean)]
    flags = []
    for _ in range(7):
        Xo = alg.ask(state, low, high)
        state = alg.tell(state, Xo, _zdt1(Xo)[0], None)
        means.append(np.asarray(state.extra.mean))
        flags.append(bool(state.extra.adapted))
    assert flags == [False, False, True, True, True, True, True]
    changed = [not np.array_equal(means[i], means[i - 1]) for i in range(1, 8)]
    assert changed == [False, False, True, False, False, True, False]


def test_offspring_confined_to_the_adapted_range():
    """Once adapted, every offspring lies in μ ± z_ε σ (or on a GA bound it was clipped to);
    before, offspring cover the box."""
    alg = ARGA(pop_size=200, tail_prob=1e-3)
    low, high = -jnp.ones(4, F32), jnp.ones(4, F32)
    X = alg.init(jax.random.key(0), low, high)
    state = alg.initial_state(jax.random.key(0), X, _zdt1(X)[0])
    Xo = alg.ask(state, low, high)
    assert float(jnp.min(Xo)) < -0.9 and float(jnp.max(Xo)) > 0.9
    mean = jnp.array([0.5, -0.2, 0.0, 0.9], F32)
    std = jnp.array([0.05, 0.1, 1e-6, 0.3], F32)
    state = state._replace(extra=arga.Range(mean=mean, std=std, adapted=jnp.asarray(True)))
    mu, sigma = map(np.asarray, alg.search_range(state.extra, low, high))
    np.testing.assert_allclose(sigma, [0.05, 0.1, 0.02, 0.3], rtol=1e-6)  # floor 0.01 × width 2
    Xo = np.asarray(alg.ask(state, low, high))
    z = float(-ndtri(jnp.asarray(1e-3, F32)))
    lo = np.maximum(mu - z * sigma, -1.0) - 1e-5
    hi = np.minimum(mu + z * sigma, 1.0) + 1e-5
    assert ((Xo >= lo) & (Xo <= hi)).all()
    assert Xo.min() >= -1.0 and Xo.max() <= 1.0
    # the spread follows σ: sample std within a factor of the range σ (the parents, from a wide
    # uniform population, are encoded at the tails, so BLX children spread over the whole range)
    s = Xo[:, :2].std(0)
    assert (s > 0.3 * sigma[:2]).all() and (s < 3.0 * sigma[:2]).all()


def test_encode_decode_round_trip():
    low, high = jnp.array([0.0, -3.0, 2.0], F32), jnp.array([1.0, 3.0, 2.0], F32)  # last bound degenerate
    mu, sigma = jnp.array([0.3, 0.5, 2.0], F32), jnp.array([0.1, 1.0, 0.0], F32)
    X = jnp.array([[0.25, -1.0, 2.0], [0.4, 2.5, 2.0], [0.0, -3.0, 2.0]], F32)
    for adapted in (False, True):
        U = arga.encode(X, mu, sigma, low, high, jnp.asarray(adapted), 1e-4)
        assert U.dtype == jnp.float32 and bool(jnp.all(jnp.isfinite(U)))
        Y = arga.decode(U, mu, sigma, low, high, jnp.asarray(adapted))
        np.testing.assert_allclose(np.asarray(Y)[:2], np.asarray(X)[:2], atol=2e-5)
        np.testing.assert_array_equal(np.asarray(Y)[:, 2], 2.0)
    # gene 1/2 decodes to the mean, genes at the tails to μ ± 3.719 σ, clipped to the box
    U = jnp.array([[0.5, 0.5, 0.5], [1e-4, 1 - 1e-4, 0.5]], F32)
    sig = jnp.array([0.05, 0.5, 0.0], F32)
    Y = np.asarray(arga.decode(U, mu, sig, low, high, jnp.asarray(True)))
    np.testing.assert_allclose(Y[0], [0.3, 0.5, 2.0], atol=1e-6)
    np.testing.assert_allclose(Y[1, :2], [0.3 - 0.05 * 3.719, 0.5 + 0.5 * 3.719], atol=1e-3)
    Y = np.asarray(arga.decode(U, mu, sigma * 10, low, high, jnp.asarray(True)))
    assert Y[1, 0] == 0.0 and Y[1, 1] == 3.0  # 0.3 - 3.7 and 0.5 + 37 clipped


def test_blx_alpha_interval():
    """Children of BLX-0.5 are uniform on [min - I/2, max + I/2] (mean at the midpoint, the
    extremes reached); crossover_prob = 0 copies the parents."""
    n = 20000
    u1 = jnp.full((n, 1), 0.4, F32)
    u2 = jnp.full((n, 1), 0.6, F32)
    c1, c2 = arga.blx_alpha_crossover(jax.random.key(0), u1, u2, 0.5, 1.0, 0.0, 1.0)
    c = np.concatenate([np.asarray(c1), np.asarray(c2)]).ravel()
    assert c.min() >= 0.3 and c.max() <= 0.7
    assert c.min() < 0.301 and c.max() > 0.699
    assert abs(c.mean() - 0.5) < 0.003 and abs(c.std() - 0.4 / math.sqrt(12)) < 0.003
    d1, d2 = arga.blx_alpha_crossover(jax.random.key(0), u1, u2, 0.5, 0.0, 0.0, 1.0)
    np.testing.assert_array_equal(np.asarray(d1), np.asarray(u1))
    np.testing.assert_array_equal(np.asarray(d2), np.asarray(u2))


# --------------------------------------------------------------------------- protocol


def test_determinism(constr_run):
    low, high = jnp.array([0.1, 0.0], F32), jnp.array([1.0, 5.0], F32)
    s1, hv1 = constr_run
    s2, hv2 = ARGA(pop_size=80).run(jax.random.key(3), _constr, low, high, 100, _REF_CONSTR)
    for a, b in zip(_leaves_np((s1, hv1)), _leaves_np((s2, hv2))):
        np.testing.assert_array_equal(a, b)
    s3, _ = ARGA(pop_size=80).run(jax.random.key(4), _constr, low, high, 100, _REF_CONSTR)
    assert not np.array_equal(np.asarray(s1.population.X), np.asarray(s3.population.X))


def test_shapes_dtypes_aux_and_failed_evaluations():
    """Odd λ, float32 and float64, aux carried through survival, NaN objectives and a degenerate
    bound (x1 fixed)."""
    alg = ARGA(pop_size=12, n_offspring=7, adapt_every=2)
    for dtype in (jnp.float32, jnp.float64):
        low = jnp.array([0.0, 0.3, 0.0], dtype)
        high = jnp.array([1.0, 0.3, 1.0], dtype)
        X0 = alg.init(jax.random.key(0), low, high)
        assert X0.shape == (12, 3) and X0.dtype == dtype

        def evaluate(X):
            F = jnp.stack([X[:, 0], 1 - X[:, 0] + X[:, 2]], 1)
            return jnp.where(X[:, 2:3] > 0.8, jnp.nan, F), X[:, 2] * 0

        state = alg.initial_state(jax.random.key(0), X0, *evaluate(X0), {"tag": X0[:, 0] * 10})
        for _ in range(6):
            X = alg.ask(state, low, high)
            assert X.shape == (7, 3) and X.dtype == dtype
            Xn = np.asarray(X)
            assert Xn.min() >= 0.0 and Xn.max() <= 1.0
            np.testing.assert_array_equal(Xn[:, 1], np.asarray(0.3, dtype))
            state = alg.tell(state, X, *evaluate(X), {"tag": X[:, 0] * 10})
        pop, rng = state.population, state.extra
        assert pop.X.shape == (12, 3) and pop.F.shape == (12, 2) and pop.cv.shape == (12,)
        assert pop.rank.dtype == jnp.int32 and rng.mean.shape == (3,) and rng.mean.dtype == dtype
        assert np.isfinite(np.asarray(pop.F)).all()
        np.testing.assert_allclose(np.asarray(pop.aux["tag"]), np.asarray(pop.X[:, 0]) * 10, rtol=1e-6)
        assert bool(rng.adapted)


def test_algorithm_is_static_and_validated():
    a = ARGA(pop_size=10)
    assert hash(a) == hash(ARGA(pop_size=10)) and a.num_offspring == 10 and a.num_top == 5
    assert a.mutation_rate(14) == pytest.approx(1 / 14)
    assert ARGA(pop_size=3, top_frac=0.1).num_top == 2
    for kw, field in [
        (dict(pop_size=1), "pop_size"),
        (dict(pop_size=10, n_offspring=0), "n_offspring"),
        (dict(pop_size=10, blx_alpha=-0.1), "blx_alpha"),
        (dict(pop_size=10, crossover_prob=1.5), "crossover_prob"),
        (dict(pop_size=10, mutation_prob=-1.0), "mutation_prob"),
        (dict(pop_size=10, adapt_every=0), "adapt_every"),
        (dict(pop_size=10, top_frac=0.0), "top_frac"),
        (dict(pop_size=10, sigma_min=2.0), "sigma_min"),
        (dict(pop_size=10, tail_prob=0.5), "tail_prob"),
    ]:
        with pytest.raises(ValueError, match=field):
            ARGA(**kw)
