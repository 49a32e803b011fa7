"""Tests for `discus_jax.robustness`: eq (18), the perturbation samplers, the jitted evaluator.

Fast (tiny n and pop, float32, the ``inertial`` formulation).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import discus_jax
from discus_jax.batch import make_batch_simulator
from discus_jax.robustness import (
    SAMPLERS,
    Bootstrap,
    LatinHypercube,
    MonteCarlo,
    SobolShift,
    Throws,
    evaluate,
    evaluate_batched,
    f2_control_variate,
    make_robust_evaluator,
    perturbations,
    pool_robustness,
    robustness_stats,
    sampler_from_name,
    sobol_base,
)
from discus_jax.throw import While
from discus_jax.variables import MC_HALF_WIDTH, N_VARS, SWEET_SPOT, Conditions, InputError, design

F32 = jnp.float32


# ----------------------------------------------------------------------------- eq (18) and companions


def _throws(nom, nom_landed, pert, pert_landed, pert_in, dtype=F32) -> Throws:
    """:class:`Throws` ``[pop, 1 + n]`` of nominal and perturbed flights given as arrays (g1 = +1 inside the
    sector, -1 outside), through ``Throws.of`` of a flight-like object."""
    from types import SimpleNamespace

    nom, pert = np.asarray(nom, float), np.asarray(pert, float)
    landed = np.concatenate([np.asarray(nom_landed)[:, None], np.asarray(pert_landed)], 1)
    inside = np.concatenate([np.ones((len(nom), 1), bool), np.asarray(pert_in)], 1)
    d = np.concatenate([nom[:, None], pert], 1)
    fl = SimpleNamespace(
        distance=jnp.asarray(np.where(landed, d, np.nan), dtype),
        landed=jnp.asarray(landed),
        g1=jnp.asarray(np.where(inside, 1.0, -1.0), dtype),
    )
    return Throws.of(fl)


def _stats(nom, nom_landed, pert, pert_landed, pert_in, dtype=F32):
    return robustness_stats(_throws(nom, nom_landed, pert, pert_landed, pert_in, dtype))


def test_f2_is_rms_about_the_candidate_not_the_sample_std():
    # All perturbed throws 2 m longer than the candidate: sample std 0, F2 = sqrt(4 * 2^2 / 3).
    pert = [[12.0, 12.0, 12.0, 12.0]]
    r = _stats([10.0], [True], pert, [[True] * 4], [[True] * 4])
    f2 = np.sqrt(4 * 2.0**2 / 3)
    assert float(r.f2[0]) == pytest.approx(f2, rel=1e-6)
    assert np.std(pert[0], ddof=1) == 0.0  # the sample std about the mean is different
    assert float(r.mean_distance[0]) == pytest.approx(12.0)
    assert float(r.foul_fraction[0]) == 0.0
    assert float(r.distance[0]) == pytest.approx(10.0)


def test_f2_hand_computed_two_candidates():
    nom = [50.0, 70.0]
    pert = [[49.0, 52.0, 50.5], [69.0, 71.0, 75.0]]
    r = _stats(nom, [True, True], pert, [[True] * 3] * 2, [[True, False, True], [True] * 3])
    for i in range(2):
        d = np.asarray(pert[i]) - nom[i]
        assert float(r.f2[i]) == pytest.approx(np.sqrt(np.sum(d**2) / 2), rel=1e-6)
        assert float(r.mean_distance[i]) == pytest.approx(np.mean(pert[i]), rel=1e-6)
        # differs from the sample std about the mean
        assert abs(float(r.f2[i]) - np.std(pert[i], ddof=1)) > 0.1
    assert float(r.foul_fraction[0]) == pytest.approx(1 / 3)
    assert float(r.foul_fraction[1]) == 0.0
    # the expected legal distance: a foul scores 0 m
    assert float(r.expected_legal[0]) == pytest.approx((49.0 + 0.0 + 50.5) / 3, rel=1e-6)
    assert float(r.expected_legal[1]) == pytest.approx(np.mean(pert[1]), rel=1e-6)


def test_not_landed_counts_as_distance_zero_and_foul():
    # The second perturbed throw did not land: its (NaN) distance counts as 0 and as a foul.
    nom = [60.0]
    pert = [[61.0, np.nan, 59.0, 60.0]]
    landed = [[True, False, True, True]]
    in_sector = [[True, False, True, True]]
    r = _stats(nom, [True], pert, landed, in_sector)
    fd = np.array([61.0, 0.0, 59.0, 60.0])
    assert float(r.f2[0]) == pytest.approx(np.sqrt(np.sum((fd - 60.0) ** 2) / 3), rel=1e-6)
    assert float(r.mean_distance[0]) == pytest.approx(fd.mean(), rel=1e-6)
    assert float(r.foul_fraction[0]) == pytest.approx(0.25)
    assert float(r.expected_legal[0]) == pytest.approx(fd.mean(), rel=1e-6)
    assert np.all(np.isfinite(np.asarray(r.f2)))


# ----------------------------------------------------------------------------- samplers


def _delta(sampler, key=0, pop=3, n=16, crn=False, seed=0):
    s = sampler_from_name(sampler, seed)
    return np.asarray(perturbations(jax.random.key(key), pop, n, s, crn=crn, dtype=F32))


@pytest.mark.parametrize("sampler", SAMPLERS)
def test_sampler_shape_range_and_determinism(sampler):
    d = _delta(sampler, pop=3, n=16)
    assert d.shape == (3, 16, N_VARS)
    assert d.dtype == np.float32
    assert np.all(d >= -1.0) and np.all(d <= 1.0)
    np.testing.assert_array_equal(d, _delta(sampler, pop=3, n=16))  # same key, same δ
    assert not np.array_equal(d, _delta(sampler, key=1, pop=3, n=16))  # another key, other δ
    # candidates get their own δ unless crn
    assert not np.array_equal(d[0], d[1])


@pytest.mark.parametrize("sampler", SAMPLERS)
def test_crn_identical_for_all_candidates(sampler):
    d = _delta(sampler, pop=4, n=16, crn=True)
    assert d.shape == (4, 16, N_VARS)
    for i in range(1, 4):
        np.testing.assert_array_equal(d[i], d[0])
    assert np.all(np.abs(d) <= 1.0)


@pytest.mark.parametrize("n", [16, 37])
def test_lhs_one_point_per_stratum(n):
    pop = 3
    d = _delta("lhs", key=3, pop=pop, n=n)
    strata = np.floor((d.astype(np.float64) + 1.0) / 2.0 * n).astype(int)  # [pop, n, 14]
    for c in range(pop):
        for v in range(N_VARS):
            np.testing.assert_array_equal(np.sort(strata[c, :, v]), np.arange(n))
    # the permutations differ between candidates (not one Latin square for all)
    assert not np.array_equal(strata[0], strata[1])


def test_sobol_is_a_shifted_base_per_candidate():
    n, pop = 32, 3
    base = sobol_base(n, 7)
    d = np.asarray(perturbations(jax.random.key(5), pop, n, SobolShift(seed=7), dtype=F32), dtype=np.float64)
    u = (d + 1.0) / 2.0
    shifts = []
    for c in range(pop):
        s = np.mod(u[c] - base, 1.0)  # one Cranley-Patterson shift per variable
        s = np.where(s > 0.999, s - 1.0, s)  # wrap-around of values next to 0
        np.testing.assert_allclose(s, np.broadcast_to(s[0], s.shape), atol=2e-6)
        shifts.append(s[0])
    assert not np.allclose(shifts[0], shifts[1])
    # base itself: n points in [0, 1), deterministic per seed
    assert base.shape == (n, N_VARS) and np.all((base >= 0) & (base < 1))
    np.testing.assert_array_equal(base, sobol_base(n, 7))


def test_sampler_names_and_objects():
    assert sampler_from_name("mc") == MonteCarlo() and sampler_from_name("lhs") == LatinHypercube()
    assert sampler_from_name("sobol", 3) == SobolShift(seed=3) != SobolShift(seed=4)
    with pytest.raises(InputError, match="--sampler = 'halton'"):
        sampler_from_name("halton")


def test_mc_is_roughly_uniform():
    d = _delta("mc", key=11, pop=4, n=20000).reshape(-1, N_VARS)  # 80,000 points per variable
    m = d.mean(axis=0)
    v = d.var(axis=0)
    # U(-1, 1): mean 0 (sd of the estimate 0.002), variance 1/3 (sd ~0.0011)
    assert np.all(np.abs(m) < 0.015)
    assert np.all(np.abs(v - 1 / 3) < 0.01)
    assert d.min() >= -1.0 and d.max() <= 1.0
    # roughly flat histogram
    h, _ = np.histogram(d[:, 0], bins=10, range=(-1, 1))
    assert np.all(np.abs(h / len(d) - 0.1) < 0.01)


# ----------------------------------------------------------------------------- evaluator


def test_evaluator_matches_one_by_one_simulation():
    pop, n = 2, 3
    X = np.stack([SWEET_SPOT, design(gamma=33.0, r=5.0, pitch=30.0)]).astype(np.float32)
    cond = Conditions()
    ev = make_robust_evaluator(cond, n=n, dtype=F32)
    key = jax.random.key(42)
    rob = ev(jnp.asarray(X), key)

    delta = np.asarray(perturbations(key, pop, n, MonteCarlo(), crn=False, dtype=F32))
    half = np.asarray(MC_HALF_WIDTH, np.float32)
    sim = jax.jit(lambda x: discus_jax.simulate(x, cond, loop=While()))
    for i in range(pop):
        fc = sim(jnp.asarray(X[i]))
        assert bool(fc.landed)
        np.testing.assert_allclose(float(rob.distance[i]), float(fc.distance), atol=1e-3)
        np.testing.assert_allclose(float(rob.g1[i]), float(fc.g1), atol=1e-3)
        fd, fouls = [], []
        for j in range(n):
            xp = (X[i] + delta[i, j] * half).astype(np.float32)
            fl = sim(jnp.asarray(xp))
            fd.append(float(fl.distance) if bool(fl.landed) else 0.0)
            fouls.append(not bool(fl.in_sector))
        fd = np.asarray(fd)
        f2 = np.sqrt(np.sum((fd - float(fc.distance)) ** 2) / (n - 1))
        np.testing.assert_allclose(float(rob.f2[i]), f2, atol=1e-3)
        np.testing.assert_allclose(float(rob.mean_distance[i]), fd.mean(), atol=1e-3)
        assert float(rob.foul_fraction[i]) == pytest.approx(np.mean(fouls))
        legal = np.where(fouls, 0.0, fd)
        np.testing.assert_allclose(float(rob.expected_legal[i]), legal.mean(), atol=1e-3)
    assert rob.f2.shape == (pop,) and rob.landed.dtype == jnp.bool_
    # deterministic for a key
    rob2 = ev(jnp.asarray(X), key)
    np.testing.assert_array_equal(np.asarray(rob.f2), np.asarray(rob2.f2))


def test_evaluator_crn_gives_same_f2_for_identical_candidates():
    X = jnp.asarray(np.tile(SWEET_SPOT, (3, 1)), F32)
    key = jax.random.key(1)
    crn = make_robust_evaluator(n=4, sampler=LatinHypercube(), crn=True, dtype=F32)(X, key)
    f = np.asarray(crn.f2)
    assert f[0] == f[1] == f[2] and f[0] > 0


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("n", [1, 0, -3])
def test_n_below_two_is_an_input_error(n):
    with pytest.raises(InputError, match="--mc-samples"):
        make_robust_evaluator(n=n)


def test_unknown_sampler_is_an_input_error():
    with pytest.raises(InputError, match="--sampler") as e:
        sampler_from_name("halton")
    for s in SAMPLERS:
        assert s in str(e.value)


def test_host_evaluate_is_the_compiled_evaluator_on_a_batch_simulator():
    """The host-level path (fly the perturbed designs with any batch simulator, take the statistics)
    gives the compiled evaluator's numbers for the same key: one path, two ways to run it."""
    X = np.stack([SWEET_SPOT, design(gamma=33.0, r=5.0, pitch=30.0)]).astype(np.float32)
    key = jax.random.key(7)
    compiled = make_robust_evaluator(n=6, dtype=F32)(jnp.asarray(X), key)
    host = evaluate(X, make_batch_simulator(dtype=F32), key, 6)
    for f in ("distance", "f2", "mean_distance", "foul_fraction", "expected_legal", "f2_se", "expected_legal_se"):
        np.testing.assert_allclose(np.asarray(getattr(host, f)), np.asarray(getattr(compiled, f)), rtol=0, atol=2e-4)


# ----------------------------------------------------------------------------- standard errors, pooling


def test_standard_errors_match_the_scatter_of_repeated_estimates():
    """The delta-method SE of F2, the SE of the mean distance and of the foul fraction agree (within
    10 %) with the standard deviation of 4000 independent n = 50 estimates."""
    reps, n = 4000, 50
    rng = np.random.default_rng(3)
    fc = np.full(reps, 70.0)
    pert = 70.3 + 0.8 * rng.standard_normal((reps, n))  # offset from the candidate and a spread
    in_sector = rng.random((reps, n)) > 0.2
    yes = np.ones((reps, n), bool)
    r = _stats(fc, np.ones(reps, bool), pert, yes, in_sector, dtype=jnp.float64)
    pairs = (
        (r.f2, r.f2_se),
        (r.mean_distance, r.mean_distance_se),
        (r.foul_fraction, r.foul_fraction_se),
        (r.expected_legal, r.expected_legal_se),
    )
    for est, se in pairs:
        sd = float(np.std(np.asarray(est), ddof=1))
        assert float(np.mean(np.asarray(se))) == pytest.approx(sd, rel=0.1)
    assert np.all(np.asarray(r.n) == n)


def test_pooling_two_sample_sets_equals_the_statistics_of_their_union():
    rng = np.random.default_rng(4)
    fc = jnp.asarray([60.0, 75.0])
    a = 60.5 + rng.standard_normal((2, 7)) * np.array([[0.5], [2.0]])
    b = 60.5 + rng.standard_normal((2, 11)) * np.array([[0.5], [2.0]])
    sec_a, sec_b = rng.random((2, 7)) > 0.3, rng.random((2, 11)) > 0.3

    def st(p, s):
        return _stats(fc, np.ones(2, bool), p, np.ones(p.shape, bool), s, dtype=jnp.float64)

    pooled = pool_robustness(st(a, sec_a), st(b, sec_b))
    union = st(np.concatenate([a, b], 1), np.concatenate([sec_a, sec_b], 1))
    for f in ("f2", "mean_distance", "foul_fraction", "expected_legal", "n", "distance"):
        np.testing.assert_allclose(np.asarray(getattr(pooled, f)), np.asarray(getattr(union, f)), rtol=1e-5)


def test_bootstrap_standard_errors_match_the_scatter_and_the_delta_method():
    """Bootstrap SEs of one n = 200 sample agree with the spread of 400 independent estimates (and so
    with the delta method) within 20 %; its replicates pair candidates evaluated on common throws."""
    reps, n = 400, 200
    rng = np.random.default_rng(5)
    pert = 70.3 + 0.8 * rng.standard_normal((reps, n))
    in_sector = rng.random((reps, n)) > 0.2
    t = _throws(np.full(reps, 70.0), np.ones(reps, bool), pert, np.ones((reps, n), bool), in_sector, jnp.float64)
    delta = robustness_stats(t)
    one = jax.tree_util.tree_map(lambda a: a[:1], t)
    boot = robustness_stats(one, Bootstrap(n_boot=500, seed=1))
    for est, se in (("f2", "f2_se"), ("expected_legal", "expected_legal_se"), ("foul_fraction", "foul_fraction_se")):
        sd = float(np.std(np.asarray(getattr(delta, est)), ddof=1))
        assert float(getattr(boot, se)[0]) == pytest.approx(sd, rel=0.2), est
    # paired: the difference of a candidate with itself shifted by 1 m has no spread
    shifted = one._replace(distance=one.distance + 1.0, legal=one.legal + 1.0)
    pair = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b]), one, shifted)
    r = np.asarray(Bootstrap(n_boot=50).replicates(lambda tt: jnp.mean(tt.distance[:, 1:], -1), pair))
    assert r.shape == (50, 2) and np.std(r[:, 1] - r[:, 0]) < 1e-9 and np.std(r[:, 0]) > 0.01


def test_batched_evaluation_pads_and_keys_per_batch():
    calls = []

    def fn(X, key):
        calls.append((X.shape, np.asarray(jax.random.key_data(key)).tobytes()))
        n = np.asarray(X)[:, 0]
        return _stats(
            n,
            np.ones(len(n), bool),
            np.tile(n[:, None], (1, 3)),
            np.ones((len(n), 3), bool),
            np.ones((len(n), 3), bool),
        )

    X = np.arange(10 * N_VARS, dtype=np.float32).reshape(10, N_VARS)
    r = evaluate_batched(fn, X, jax.random.key(0), 4)
    assert [c[0] for c in calls] == [(4, N_VARS)] * 3 and len({c[1] for c in calls}) == 3
    np.testing.assert_array_equal(r.distance, X[:, 0])


def test_flight_objectives_eq17_and_the_sector_violation():
    from types import SimpleNamespace

    from discus_jax.objectives import NOT_LANDED_VIOLATION, flight_objectives

    fl = SimpleNamespace(
        distance=jnp.asarray([70.0, 65.0, jnp.nan]),
        g1=jnp.asarray([2.0, -1.5, 0.0]),
        landed=jnp.asarray([True, True, False]),
    )
    f1, cv = flight_objectives(fl)
    np.testing.assert_array_equal(np.asarray(f1), [-70.0, -65.0, 0.0])
    np.testing.assert_array_equal(np.asarray(cv), [0.0, 1.5, NOT_LANDED_VIOLATION])


def _linear_throws(g, delta, extra=None):
    """Throws [pop, 1 + n] whose distance is 70 m + g·Δ (+ ``extra(δ)``): index 0 the nominal."""
    h = np.asarray(MC_HALF_WIDTH)
    e = np.einsum("pnk,pk->pn", delta * h, g) + (0.0 if extra is None else extra(delta))
    d = 70.0 + np.concatenate([np.zeros((len(g), 1)), e], axis=1)
    return Throws(d, d, np.ones(d.shape, bool), np.ones(d.shape))


def test_control_variate_is_exact_for_a_linear_distance():
    """s = c exactly: every sample set gives sqrt(n E[c] / (n - 1)), E[c] = Σ g² h² / 3, with SE 0."""
    rng = np.random.default_rng(3)
    g = rng.normal(size=(4, N_VARS)) / np.asarray(MC_HALF_WIDTH)
    delta = np.asarray(perturbations(jax.random.PRNGKey(0), 4, 50, dtype=jnp.float64))
    f2, se = f2_control_variate(_linear_throws(g, delta), delta, g)
    ec = np.sum(g**2 * np.asarray(MC_HALF_WIDTH) ** 2, axis=1) / 3
    np.testing.assert_allclose(np.asarray(f2), np.sqrt(50 * ec / 49), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(se), 0.0, atol=1e-9)
    # eq (18) on the same throws scatters about it
    plain = np.asarray(robustness_stats(_linear_throws(g, delta)).f2)
    assert np.all(np.abs(plain / np.sqrt(50 * ec / 49) - 1) > 1e-3)


@pytest.mark.parametrize("sampler", [MonteCarlo(), LatinHypercube(), SobolShift(seed=2)])
def test_control_variate_is_unbiased_with_a_wrong_gradient_and_its_se_is_right(sampler):
    """A nonlinear distance and a gradient 30 % off: the mean of S_cv over 2,000 sample sets is
    eq (18)'s expectation n/(n - 1) E[s] (known in closed form), and the delta-method SE matches the
    scatter (conservative for Sobol' and LHS); a control variate with its mean off by 10 % would be found out."""
    rng = np.random.default_rng(4)
    h = np.asarray(MC_HALF_WIDTH)
    g = rng.normal(size=N_VARS) / h
    m, n = 2000, 50
    delta = np.asarray(perturbations(jax.random.PRNGKey(1), m, n, sampler, dtype=jnp.float64))
    t = _linear_throws(np.broadcast_to(g, (m, N_VARS)), delta, lambda d: 1.5 * d[..., 0] ** 2)
    f2, se = (np.asarray(a) for a in f2_control_variate(t, delta, np.broadcast_to(1.3 * g, (m, N_VARS))))
    es = np.sum(g**2 * h**2) / 3 + 1.5**2 / 5  # E[(g·Δ)^2] + E[(1.5 δ_0^2)^2]; the cross term is odd
    s_cv = f2**2
    assert abs(s_cv.mean() - n * es / (n - 1)) < 4 * s_cv.std() / np.sqrt(m)
    assert abs(s_cv.mean() - 1.1 * n * es / (n - 1)) > 4 * s_cv.std() / np.sqrt(m)
    if isinstance(sampler, MonteCarlo):
        np.testing.assert_allclose(np.median(se), f2.std(), rtol=0.25)
    else:  # i.i.d. formula: conservative for the stratified samplers
        assert np.median(se) > 0.8 * f2.std()
