"""Tests for `discus_jax.pareto`, `discus_jax.search.nsga2` and the search base (`discus_jax.search.base`).

References: pymoo 0.6.2 (non-dominated sorting, crowding distance, constrained
domination matrix) and moocore (hypervolume, non-dominance).
"""

import jax
import jax.numpy as jnp
import moocore
import numpy as np
import pytest
from pymoo.operators.survival.rank_and_crowding.metrics import (
    calc_crowding_distance,
    get_crowding_function,
)
from pymoo.util.dominator import Dominator
from pymoo.util.nds.fast_non_dominated_sort import fast_non_dominated_sort
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from discus_jax import pareto
from discus_jax.search import NSGA2, ScalarizedCMAES, nsga2

rank_jit = jax.jit(pareto.nondominated_rank, static_argnums=2)
crowd_jit = jax.jit(pareto.crowding_distance)
hv_jit = jax.jit(pareto.hypervolume_2d)
survival_jit = jax.jit(pareto.survival, static_argnums=2)
rc_jit = jax.jit(pareto.rank_and_crowding, static_argnums=2)
dom_jit = jax.jit(pareto.constrained_domination)
mask_jit = jax.jit(pareto.pareto_mask)
knee_jit = jax.jit(pareto.knee_point)


def pymoo_ranks(F):
    _, rank = NonDominatedSorting().do(np.asarray(F, float), return_rank=True)
    return rank


def pymoo_crowding_per_front(F, rank):
    """Crowding computed front by front exactly as pymoo's RankAndCrowding does."""
    cd_fun = get_crowding_function("cd")
    out = np.empty(len(F))
    for r in np.unique(rank):
        front = np.where(rank == r)[0]
        out[front] = cd_fun.do(np.asarray(F, float)[front])
    return out


# --------------------------------------------------------------------------- domination


def test_constrained_domination_hand_cases():
    F = np.array(
        [
            [0.0, 0.0],  # 0 feasible, dominates 1, 2(weakly better), 3
            [1.0, 1.0],  # 1 feasible
            [0.0, 1.0],  # 2 feasible, dominates 1
            [1.0, 0.0],  # 3 feasible, dominates 1; incomparable with 2
            [-5.0, -5.0],  # 4 infeasible cv=1 (great objectives, but infeasible)
            [9.0, 9.0],  # 5 infeasible cv=0.5 -> dominates 4 despite worse F
            [-9.0, -9.0],  # 6 infeasible cv=0.5 -> same cv as 5: incomparable with 5
            [0.0, 0.0],  # 7 feasible duplicate of 0: neither dominates the other
        ]
    )
    cv = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.5, 0.0])
    D = np.asarray(dom_jit(F, cv))
    E = np.zeros((8, 8), bool)
    feas = [0, 1, 2, 3, 7]
    for a in feas:  # feasible beats every infeasible
        E[a, [4, 5, 6]] = True
    for a in (0, 7):
        E[a, [1, 2, 3]] = True
    E[2, 1] = E[3, 1] = True
    E[5, 4] = E[6, 4] = True
    np.testing.assert_array_equal(D, E)
    assert not D.diagonal().any()

    # nondominated ranks for this set, by hand
    np.testing.assert_array_equal(np.asarray(rank_jit(F, cv, None)), [0, 2, 1, 1, 4, 3, 3, 0])
    np.testing.assert_array_equal(np.asarray(mask_jit(F, cv)), [1, 0, 0, 0, 0, 0, 0, 1])


# --------------------------------------------------------------------------- ranking


@pytest.mark.parametrize("n,m,levels", [(60, 2, 5), (200, 2, None), (300, 3, 6), (150, 4, None)])
def test_rank_matches_pymoo(n, m, levels):
    rng = np.random.default_rng(n + m)
    if levels is None:
        F = rng.random((n, m))
        F[n // 2 :] = F[: n - n // 2]  # exact duplicates
    else:
        F = rng.integers(0, levels, (n, m)).astype(float)  # many ties
    F = F.astype(np.float32)
    r = np.asarray(rank_jit(F, np.zeros(n, np.float32), None))
    np.testing.assert_array_equal(r, pymoo_ranks(F))
    assert r.max() > 2  # non-trivial


def test_rank_n_stop():
    rng = np.random.default_rng(3)
    F = rng.random((200, 2)).astype(np.float32)
    full = pymoo_ranks(F)
    r = np.asarray(rank_jit(F, np.zeros(200, np.float32), 50))
    ranked = r < 200
    assert ranked.sum() >= 50 and ranked.sum() < 200
    np.testing.assert_array_equal(r[ranked], full[ranked])
    # exactly the fronts needed to reach 50 points are ranked
    k = r[ranked].max()
    assert (full <= k).sum() == ranked.sum() and (full < k).sum() < 50


class _CVDominator(Dominator):
    """pymoo's loop-based constrained domination matrix (CV given as 1 constraint)."""

    def __init__(self, cv):
        self.cv = cv

    def calc_domination_matrix(self, F):
        return Dominator.calc_domination_matrix_loop(F, self.cv[:, None])


def test_constrained_rank_matches_pymoo():
    rng = np.random.default_rng(7)
    n = 120
    F = rng.integers(0, 6, (n, 2)).astype(float)
    cv = np.where(rng.random(n) < 0.4, rng.permutation(n) + 1.0, 0.0)  # distinct cv > 0
    fronts = fast_non_dominated_sort(F, dominator=_CVDominator(cv))
    expected = np.empty(n, int)
    for k, fr in enumerate(fronts):
        expected[fr] = k
    r = np.asarray(rank_jit(F.astype(np.float32), cv.astype(np.float32), None))
    np.testing.assert_array_equal(r, expected)

    # ties in cv among infeasible points share a front (Deb's rule)
    cv2 = np.where(cv > 0, np.ceil(cv / 20), 0.0)
    r2 = np.asarray(rank_jit(F, cv2, None))
    kf = r2[cv2 == 0].max() + 1
    levels = np.unique(cv2[cv2 > 0])
    np.testing.assert_array_equal(r2[cv2 > 0], kf + np.searchsorted(levels, cv2[cv2 > 0]))


def test_pareto_mask_matches_moocore():
    rng = np.random.default_rng(11)
    F = rng.integers(0, 8, (200, 3)).astype(np.float32)
    cv = np.where(rng.random(200) < 0.3, rng.random(200), 0).astype(np.float32)
    mask = np.asarray(mask_jit(F, cv))
    feas = np.where(cv <= 0)[0]
    expected = np.zeros(200, bool)
    expected[feas] = moocore.is_nondominated(F[feas], keep_weakly=True)
    np.testing.assert_array_equal(mask, expected)
    assert not np.asarray(mask_jit(F, np.ones(200, np.float32))).any()


# --------------------------------------------------------------------------- crowding


def test_crowding_matches_pymoo_single_front():
    rng = np.random.default_rng(0)
    for m, n in [(2, 40), (3, 60), (2, 3)]:
        # random points on the simplex-like surface sum(f) = 1: mutually non-dominated
        W = rng.dirichlet(np.ones(m), n)
        got = np.asarray(crowd_jit(W.astype(np.float32), np.zeros(n, np.int32)))
        want = calc_crowding_distance(W)
        np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-6)
        assert np.isinf(got).sum() >= 2 and np.isfinite(got).sum() >= n - 2 * m


@pytest.mark.parametrize("levels", [None, 4])
def test_crowding_matches_pymoo_all_fronts(levels):
    """Every front of a random set; with `levels` many ties and degenerate fronts."""
    rng = np.random.default_rng(5)
    n = 300
    F = rng.random((n, 3)) if levels is None else rng.integers(0, levels, (n, 3)) * 1.0
    F = F.astype(np.float32)
    rank = pymoo_ranks(F)
    got = np.asarray(crowd_jit(F, rank.astype(np.int32)))
    want = pymoo_crowding_per_front(F, rank)
    np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-6)


def test_float64():
    with jax.enable_x64(True):
        rng = np.random.default_rng(1)
        F = rng.random((150, 2))
        rank = rank_jit(F, np.zeros(150), None)
        np.testing.assert_array_equal(np.asarray(rank), pymoo_ranks(F))
        cd = crowd_jit(F, rank)
        assert cd.dtype == jnp.float64
        np.testing.assert_allclose(cd, pymoo_crowding_per_front(F, np.asarray(rank)), rtol=1e-12)
        hv = hv_jit(F, np.array([1.0, 1.2]))
        assert hv.dtype == jnp.float64
        np.testing.assert_allclose(float(hv), moocore.hypervolume(F, ref=[1.0, 1.2]), rtol=1e-12)
        # float64 bounds -> float64 run; also an odd number of offspring
        alg = NSGA2(pop_size=20, n_offspring=7)
        st, h = alg.run(jax.random.key(0), _quad, -2 * jnp.ones(3), 2 * jnp.ones(3), 2, jnp.ones(2) * 5)
        pop = st.population
        assert pop.X.dtype == jnp.float64 and pop.F.dtype == jnp.float64 and h.dtype == jnp.float64
        assert pop.X.shape == (20, 3) and h.shape == (3,) and int(st.generation) == 2


# --------------------------------------------------------------------------- hypervolume


def test_hypervolume_matches_moocore():
    rng = np.random.default_rng(2)
    for n in (1, 5, 50, 500):
        F = rng.random((n, 2)).astype(np.float32) * 1.2  # some points beyond ref
        F[n // 2 :] = F[: n - n // 2]  # duplicates
        ref = np.array([1.0, 1.1], np.float32)
        want = moocore.hypervolume(F.astype(float), ref=ref.astype(float)) if n > 0 else 0.0
        np.testing.assert_allclose(float(hv_jit(F, ref)), want, rtol=1e-5, atol=1e-7)
    # analytic: single box; point on the reference boundary contributes nothing
    assert float(hv_jit(jnp.array([[0.5, 0.25], [0.2, 1.0]]), jnp.array([1.0, 1.0]))) == pytest.approx(0.375)
    assert float(hv_jit(jnp.array([[2.0, 0.0], [jnp.nan, 0.0]]), jnp.array([1.0, 1.0]))) == 0.0


# --------------------------------------------------------------------------- survival, knee


def test_survival_hand_case():
    F = np.array(
        [
            [0, 4],
            [1, 2],
            [2, 1],
            [4, 0],  # front 0
            [3, 3],
            [2, 4],
            [4, 2],  # front 1; sorted by f1: 5, 4, 6 -> 5, 6 boundary (inf)
            [5, 5],  # front 2
            [0, 0],  # infeasible
        ],
        np.float32,
    )
    cv = np.array([0, 0, 0, 0, 0, 0, 0, 0, 1.0], np.float32)
    # survival(mu) is best-first, and the n_stop used inside does not change the order
    order = np.asarray(survival_jit(F, cv, 9)).tolist()
    assert np.asarray(survival_jit(F, cv, 6)).tolist() == order[:6]
    sel = lambda mu: sorted(order[:mu])
    assert sel(4) == [0, 1, 2, 3]
    assert sel(6) == [0, 1, 2, 3, 5, 6]  # middle point 4 has finite crowding -> dropped
    assert sel(5) == [0, 1, 2, 3, 5]  # 5 and 6 tie at inf -> smallest index
    assert sel(8) == [0, 1, 2, 3, 4, 5, 6, 7]  # infeasible (0, 0) is last
    assert sorted(order) == list(range(9))
    assert order[:2] == [0, 3] and order[-1] == 8  # front-0 boundary points first
    # crowding of front 0 (pymoo): boundary inf, interior ((2-0)/4 + (4-1)/4) / 2
    rank, cd = rc_jit(F, cv, None)
    np.testing.assert_allclose(np.asarray(cd[:4]), [np.inf, 0.625, 0.625, np.inf])


def test_knee_point():
    F = np.array([[0.0, 1.0], [0.2, 0.3], [0.5, 0.1], [1.0, 0.0]])
    assert int(knee_jit(F)) == 1
    G = F * np.array([1.0, 100.0])  # scale invariant (raw distance would pick index 3)
    assert int(knee_jit(G)) == 1
    assert int(knee_jit(G + np.array([5.0, -3.0]))) == 1  # shift invariant
    assert int(knee_jit(G, mask=np.array([True, False, True, True]))) == 2
    # masked-out points do not influence the normalisation
    H = np.vstack([F, [[-10.0, 50.0]]])
    assert int(knee_jit(H, mask=np.array([1, 1, 1, 1, 0], bool))) == 1


# --------------------------------------------------------------------------- NSGA-II


def _zdt1(X):
    f1 = X[:, 0]
    g = 1.0 + 9.0 * jnp.mean(X[:, 1:], axis=1)
    return jnp.stack([f1, g * (1.0 - jnp.sqrt(f1 / g))], axis=1), jnp.zeros(X.shape[0], X.dtype)


_A = np.array([1.0, 0.5, -0.5])
_AA = float(_A @ _A)


def _quad(X):
    a = jnp.asarray(_A, X.dtype)
    F = jnp.stack([jnp.sum(X**2, axis=1), jnp.sum((X - a) ** 2, axis=1)], axis=1)
    return F, jnp.zeros(X.shape[0], X.dtype)


def _quad_constrained(X):
    F, _ = _quad(X)
    return F, jnp.maximum(0.5 - X[:, 0], 0.0)  # x0 >= 0.5


def test_zdt1_hypervolume():
    """ZDT1, n_var=30: true front f2 = 1 - sqrt(f1); with ref r = (1.1, 1.1)
    HV* = (r2 - 1 + 2/3) + (r1 - 1) r2."""
    n_var = 30
    ref = jnp.array([1.1, 1.1])
    hv_true = (1.1 - 1.0 + 2.0 / 3.0) + 0.1 * 1.1
    state, hv = NSGA2(pop_size=100).run(jax.random.key(0), _zdt1, jnp.zeros(n_var), jnp.ones(n_var), 250, ref)
    hv = np.asarray(hv)
    assert hv.shape == (251,)
    ratio = hv[-1] / hv_true
    print(f"ZDT1 HV ratio {ratio:.5f}")
    assert 0.99 <= ratio <= 1.0
    assert hv[0] < 0.7 * hv_true  # the random start is far from it
    pop = state.population
    np.testing.assert_allclose(hv[-1], moocore.hypervolume(np.asarray(pop.F, float), ref=[1.1, 1.1]), rtol=1e-5)
    assert int(state.generation) == 250
    X = np.asarray(pop.X)
    assert X.min() >= 0.0 and X.max() <= 1.0
    assert (np.asarray(pop.rank) == 0).all()


def _leaves_np(tree):
    def conv(x):
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            x = jax.random.key_data(x)
        return np.asarray(x)

    return [conv(x) for x in jax.tree.leaves(tree)]


_QUAD_LOW, _QUAD_HIGH = -2.0 * jnp.ones(3), 2.0 * jnp.ones(3)
_QUAD_ALG = NSGA2(pop_size=100)
_QUAD_REF = jnp.array([1.1 * _AA, 1.1 * _AA])
_QUAD_GENS = 100


@pytest.fixture(scope="module")
def quad_run():
    return _QUAD_ALG.run(jax.random.key(42), _quad, _QUAD_LOW, _QUAD_HIGH, _QUAD_GENS, _QUAD_REF)


def test_quadratic_hypervolume(quad_run):
    """f1 = |x|^2, f2 = |x - a|^2: Pareto set {t a, t in [0, 1]}, front
    sqrt(f1) + sqrt(f2) = |a|, HV* = r1 r2 - |a|^4 / 6 for r >= |a|^2."""
    s1, hv1 = quad_run
    hv_true = (1.1 * _AA) ** 2 - _AA**2 / 6.0
    ratio = float(hv1[-1]) / hv_true
    print(f"quadratic HV ratio {ratio:.5f}")
    assert 0.99 <= ratio <= 1.0
    X = np.asarray(s1.population.X)
    assert X.min() >= -2.0 and X.max() <= 2.0
    # converged onto the segment {t a}
    t = np.clip(X @ _A / _AA, 0, 1)
    dist = np.linalg.norm(X - t[:, None] * _A, axis=1)
    assert np.median(dist) < 0.05 and dist.max() < 0.2


def test_determinism(quad_run):
    s1, hv1 = quad_run
    s2, hv2 = _QUAD_ALG.run(jax.random.key(42), _quad, _QUAD_LOW, _QUAD_HIGH, _QUAD_GENS, _QUAD_REF)
    for a, b in zip(_leaves_np((s1, hv1)), _leaves_np((s2, hv2))):
        np.testing.assert_array_equal(a, b)
    s3, _ = _QUAD_ALG.run(jax.random.key(43), _quad, _QUAD_LOW, _QUAD_HIGH, _QUAD_GENS, _QUAD_REF)
    assert not np.array_equal(np.asarray(s1.population.X), np.asarray(s3.population.X))


def test_ask_tell_loop_matches_run(quad_run):
    """A Python loop over the jitted ask/tell reproduces the fused `run` (same key
    schedule). Compared after 100 generations; exact on XLA:CPU."""
    alg, low, high = _QUAD_ALG, _QUAD_LOW, _QUAD_HIGH
    key = jax.random.key(42)
    X0 = alg.init(key, low, high)
    assert X0.shape == (100, 3)
    state = alg.initial_state(key, X0, *_quad(X0))
    for _ in range(_QUAD_GENS):
        X = alg.ask(state, low, high)
        assert X.shape == (100, 3)
        before = state.key
        state = alg.tell(state, X, *_quad(X))
        # tell stores the half of the key that ask did not vary with
        np.testing.assert_array_equal(jax.random.key_data(state.key), jax.random.key_data(jax.random.split(before)[0]))
    ref_state, _ = quad_run
    assert int(state.generation) == int(ref_state.generation) == _QUAD_GENS
    np.testing.assert_array_equal(np.asarray(state.population.X), np.asarray(ref_state.population.X))


def test_constraints_bounds_and_failed_evaluations():
    """Constraint x0 >= 0.5, a degenerate bound (x1 fixed to 0.3) and NaN objectives for
    x2 > 1.5 (failed evaluations). Min f1 on the feasible set: x = (0.5, 0.3, 0), f1 = 0.34.
    Driven from Python with the jitted ask/tell (reuses their compilation for pop 100)."""
    low = jnp.array([-2.0, 0.3, -2.0])
    high = jnp.array([2.0, 0.3, 2.0])

    @jax.jit
    def evaluate(X):
        F, cv = _quad_constrained(X)
        return jnp.where(X[:, 2:3] > 1.5, jnp.nan, F), cv

    alg = _QUAD_ALG
    X0 = alg.init(jax.random.key(1), low, high)
    F0, cv0 = map(np.asarray, evaluate(X0))
    assert (cv0 > 0).mean() > 0.3 and np.isnan(F0).any()  # constraint active, failures present
    state = alg.initial_state(jax.random.key(1), X0, *evaluate(X0))
    assert np.isfinite(np.asarray(state.population.F)).all()  # sanitized
    for _ in range(60):
        X = alg.ask(state, low, high)
        state = alg.tell(state, X, *evaluate(X))
    X, F, cv = map(np.asarray, (state.population.X, state.population.F, state.population.cv))
    assert np.isfinite(F).all()
    assert (cv == 0).all() and (X[:, 0] >= 0.5).all()
    np.testing.assert_array_equal(X[:, 1], np.asarray(0.3, X.dtype))
    assert (X[:, 2] <= 1.5).all()
    assert F[:, 0].min() == pytest.approx(0.34, abs=5e-3)


def test_binary_tournament():
    tour = jax.jit(nsga2.binary_tournament, static_argnums=3)
    key = jax.random.key(0)
    # two individuals: every tournament is (0, 1) or (1, 0)
    w = np.asarray(tour(key, jnp.array([1, 0]), jnp.array([9.0, 0.0]), 64))
    assert (w == 1).all()  # lower rank wins regardless of crowding
    w = np.asarray(tour(key, jnp.array([0, 0]), jnp.array([1.0, jnp.inf]), 64))
    assert (w == 1).all()  # same rank: larger crowding wins
    w = np.asarray(tour(key, jnp.array([0, 0]), jnp.array([2.0, 2.0]), 64))
    assert 10 < (w == 1).sum() < 54  # full tie: fair coin
    # every individual enters tournaments (permutation-based pairing)
    w = np.asarray(tour(key, jnp.array([0, 1]), jnp.array([0.0, 0.0]), 64))
    assert (w == 0).all()


def _ks(a, b):
    """Two-sample Kolmogorov-Smirnov statistic."""
    a, b = np.sort(a), np.sort(b)
    grid = np.concatenate([a, b])
    return np.max(np.abs(np.searchsorted(a, grid, "right") / len(a) - np.searchsorted(b, grid, "right") / len(b)))


def test_sbx_and_pm_distributions_match_pymoo():
    from pymoo.operators.crossover.sbx import cross_sbx
    from pymoo.operators.mutation.pm import mut_pm

    n = 20000
    xl, xu = np.array([0.0, -1.0, 2.0]), np.array([1.0, 3.0, 2.0])  # last variable fixed
    P1 = np.tile([0.3, 2.5, 2.0], (n, 1))
    P2 = np.tile([0.6, -0.5, 2.0], (n, 1))
    rng = np.random.default_rng(0)
    Q = cross_sbx(
        np.stack([P1, P2]), xl, xu, np.full((n, 1), 15.0), np.full((n, 1), 1.0), np.full((n, 1), 0.5), random_state=rng
    )
    f32 = lambda a: jnp.asarray(a, jnp.float32)
    sbx = jax.jit(nsga2.sbx_crossover)
    c1, c2 = map(np.asarray, sbx(jax.random.key(0), f32(P1), f32(P2), f32(xl), f32(xu), 15.0, 1.0, 1.0))
    for ours, theirs in ((c1, Q[0]), (c2, Q[1])):
        for j in range(2):
            assert _ks(ours[:, j], theirs[:, j]) < 0.025
        assert (ours >= np.float32(xl)).all() and (ours <= np.float32(xu)).all()
        np.testing.assert_array_equal(ours[:, 2], 2.0)
    np.testing.assert_allclose(c1[:, :2] + c2[:, :2], P1[:, :2] + P2[:, :2], atol=1e-5)  # mean-preserving
    # crossover_prob and per-variable probability
    d1, _ = map(np.asarray, sbx(jax.random.key(1), f32(P1), f32(P2), f32(xl), f32(xu), 15.0, 0.9, 0.5))
    assert abs((d1[:, 0] != np.float32(0.3)).mean() - 0.45) < 0.02

    Xm = np.tile([0.05, 2.9, 2.0], (n, 1))
    Y = mut_pm(Xm, xl, xu, np.full(n, 20.0), np.full(n, 1.0), at_least_once=False, random_state=rng)
    pm = jax.jit(nsga2.polynomial_mutation)
    Z = np.asarray(pm(jax.random.key(2), f32(Xm), f32(xl), f32(xu), 20.0, 1.0))
    for j in range(2):
        assert _ks(Z[:, j], Y[:, j]) < 0.025
    np.testing.assert_array_equal(Z[:, 2], 2.0)
    Z = np.asarray(pm(jax.random.key(3), f32(Xm), f32(xl), f32(xu), 20.0, 0.1))
    assert abs((Z[:, 0] != np.float32(0.05)).mean() - 0.1) < 0.01


def test_algorithm_is_static_and_validated():
    c = NSGA2(pop_size=10)
    assert hash(c) == hash(NSGA2(pop_size=10)) and c == NSGA2(pop_size=10) and c.num_offspring == 10
    assert c.mutation_rate(4) == 0.25
    with pytest.raises(Exception):
        c.pop_size = 3  # pyright: ignore[reportAttributeAccessIssue]
    with pytest.raises(ValueError, match=r"NSGA2.crossover_prob = 1.5: valid range is \[0, 1\]"):
        NSGA2(pop_size=10, crossover_prob=1.5)
    with pytest.raises(ValueError, match=r"NSGA2.pop_size = 1: valid range is \[2, inf\)"):
        NSGA2(pop_size=1)


# ----------------------------------------------------------------------------- scalarized CMA-ES (same protocol)


def test_cmaes_protocol_on_zdt1():
    """The scalarized CMA-ES on the same base: the archive keeps the asked points' best (elitist
    hypervolume), approaches ZDT1's front, and the run is a function of the key."""
    d = 6
    low, high = jnp.zeros(d), jnp.ones(d)

    def zdt1(X):
        f1 = X[:, 0]
        g = 1.0 + 9.0 * jnp.mean(X[:, 1:], axis=1)
        return jnp.stack([f1, g * (1.0 - jnp.sqrt(f1 / g))], axis=1)

    alg = ScalarizedCMAES(pop_size=40, k=4, n_var=d)
    ref = jnp.asarray([1.1, 10.0])

    def run(key, gens):
        X0 = alg.init(key, low, high)
        assert X0.shape == (40, d)
        state = alg.initial_state(key, X0, zdt1(X0), jnp.zeros(40), None)
        hv = [float(pareto.hypervolume_2d(state.population.F, ref))]
        for _ in range(gens):
            X = alg.ask(state, low, high)
            assert X.shape == (alg.num_offspring, d)
            assert bool(jnp.all((X >= low) & (X <= high)))
            state = alg.tell(state, X, zdt1(X), jnp.zeros(len(X)))
            hv.append(float(pareto.hypervolume_2d(state.population.F, ref)))
        return state, np.asarray(hv)

    state, hv = run(jax.random.key(0), 40)
    assert np.all(np.diff(hv) >= -1e-6)  # elitist archive
    assert hv[-1] > hv[0] + 0.5
    state2, hv2 = run(jax.random.key(0), 40)
    np.testing.assert_array_equal(np.asarray(state.population.X), np.asarray(state2.population.X))
