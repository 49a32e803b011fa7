r"""Pareto utilities in pure `jax.numpy`: domination, non-dominated sorting, crowding,
survival, 2-D hypervolume and knee-point selection.

All functions work on fixed shapes, contain no Python loop over individuals and can be
used under `jax.jit`, `jax.vmap` and `jax.lax.scan`. Every objective is **minimised**.
They work in float32 (the default) and in float64 (under `jax.enable_x64`).

Notation: a population of `N` points with `M` objectives `F: float[N, M]` and an aggregated
constraint violation `cv: float[N]` (`cv <= 0` means feasible, larger is worse).

**Constrained domination** (Deb, 2000). Point $a$ dominates point $b$, written
$a \prec b$, iff one of

1. both are feasible and $a$ Pareto-dominates $b$:
   $\forall m: F_{am} \le F_{bm}$ and $\exists m: F_{am} < F_{bm}$;
2. $a$ is feasible and $b$ is not;
3. both are infeasible and $cv_a < cv_b$.

**Non-dominated sorting.** Front 0 is the set of points no point dominates; front $k$ is
the set of points dominated only by points of fronts $< k$. It is computed by peeling on
the $N \times N$ domination matrix with a `lax.while_loop` (one iteration per front,
$O(N^2)$ work each). Because of rules 2–3 the infeasible points are totally ordered by
`cv`, so their fronts are obtained in closed form (dense rank of `cv` among the
infeasible points, placed after the last feasible front) — this is exactly what peeling
would give, without one loop iteration per distinct violation value.

**Crowding distance** (Deb et al., 2002; pymoo's `calc_crowding_distance`). For a front
$\mathcal{F}$ with $|\mathcal{F}| \ge 3$, sort the front by objective $m$
(stable, ties broken by index) and let $i^-$, $i^+$ be the neighbours of $i$. Then

$$
    \mathrm{cd}_i = \frac{1}{M}\sum_{m=1}^{M}
        \frac{F_{i^+ m} - F_{i^- m}}{\max_{\mathcal F} F_{\cdot m} - \min_{\mathcal F} F_{\cdot m}},
$$

where a missing neighbour (the first/last point of the sorted front) contributes $+\infty$,
and an objective that is constant over the front contributes $0$ for every point (including
its boundary points). Fronts with one or two points get $+\infty$ everywhere. This is
pymoo 0.6's definition, including the $1/M$ factor and the degenerate-front rules.

**Hypervolume (2-D).** For a reference point $r$, the Lebesgue measure of
$\bigcup_i [F_{i1}, r_1] \times [F_{i2}, r_2]$ over the points strictly dominating $r$,
obtained by sorting on $f_1$ and a running minimum of $f_2$:
$\mathrm{HV} = \sum_k (f_{1,(k+1)} - f_{1,(k)}) (r_2 - \min_{j \le k} f_{2,(j)})$
with $f_{1,(n+1)} = r_1$.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

__all__ = [
    "constrained_domination",
    "nondominated_rank",
    "crowding_distance",
    "rank_and_crowding",
    "select_survivors",
    "survival",
    "hypervolume_2d",
    "pareto_mask",
    "knee_point",
    "sanitize",
]


def _float_dtype(x):
    """Floating dtype of `x` (integers are promoted to the default float dtype)."""
    dt = jnp.result_type(x)
    return dt if jnp.issubdtype(dt, jnp.floating) else jnp.result_type(float)


def constrained_domination(F, cv):
    """Constrained-domination matrix (Deb's rules, minimisation).

    **Arguments:**

    - `F`: `float[N, M]` objective values.
    - `cv`: `float[N]` constraint violation, `cv <= 0` is feasible.

    **Returns:**

    `bool[N, N]` matrix `D` with `D[a, b]` true iff `a` dominates `b`. The diagonal is false.
    NaN objectives never dominate and are never dominated in objective space (use
    [`sanitize`][] first if they can occur).
    """
    F = jnp.asarray(F)
    cv = jnp.asarray(cv)
    Fa = F[:, None, :]
    Fb = F[None, :, :]
    pareto = jnp.all(Fa <= Fb, axis=-1) & jnp.any(Fa < Fb, axis=-1)
    feas = cv <= 0
    fa, fb = feas[:, None], feas[None, :]
    cv_less = cv[:, None] < cv[None, :]
    return jnp.where(fa & fb, pareto, (fa & ~fb) | (~fa & ~fb & cv_less))


def nondominated_rank(F, cv, n_stop: int | None = None):
    """Front index of every point under constrained domination.

    **Arguments:**

    - `F`: `float[N, M]` objectives.
    - `cv`: `float[N]` constraint violation (`<= 0` feasible).
    - `n_stop`: optional static int. Stop peeling once at least `n_stop` points are
      ranked (as pymoo's `n_stop_if_ranked`); the points left unranked get rank `N`.
      `None` ranks everything.

    **Returns:**

    `int32[N]` ranks `0, 1, 2, ...` (0 = non-dominated). Feasible points always rank
    before infeasible ones; infeasible points with equal `cv` share a front.
    """
    F = jnp.asarray(F)
    cv = jnp.asarray(cv)
    n = F.shape[0]
    stop = n if n_stop is None else int(n_stop)
    feas = cv <= 0
    D = constrained_domination(F, cv)

    def cond(carry):
        _, remaining, k, n_ranked = carry
        return jnp.any(remaining) & (n_ranked < stop) & (k < n)

    def body(carry):
        rank, remaining, k, n_ranked = carry
        dominated = jnp.any(D & remaining[:, None], axis=0)
        front = remaining & ~dominated
        rank = jnp.where(front, k, rank)
        return rank, remaining & ~front, k + 1, n_ranked + jnp.sum(front, dtype=jnp.int32)

    init = (jnp.full((n,), n, jnp.int32), feas, jnp.int32(0), jnp.int32(0))
    rank, remaining, k, n_ranked = lax.while_loop(cond, body, init)

    # Infeasible points: totally ordered by cv -> front = k + dense rank of cv.
    cv_inf = jnp.where(feas, jnp.inf, cv).astype(_float_dtype(cv))
    s = jnp.sort(cv_inf)
    is_new = jnp.concatenate([jnp.ones((1,), bool), s[1:] > s[:-1]])
    dense_sorted = jnp.cumsum(is_new, dtype=jnp.int32) - 1
    dense = dense_sorted[jnp.searchsorted(s, cv_inf, side="left")]
    all_feasible_ranked = ~jnp.any(remaining)
    infeas_rank = jnp.where(all_feasible_ranked, k + dense, n)
    return jnp.where(feas, rank, infeas_rank).astype(jnp.int32)


def crowding_distance(F, rank):
    """NSGA-II crowding distance within each front, as in pymoo 0.6.

    **Arguments:**

    - `F`: `float[N, M]` objectives.
    - `rank`: `int[N]` front index of every point, values in `[0, N]` (e.g. from
      [`nondominated_rank`][]).

    **Returns:**

    `float[N]` crowding distance (dtype of `F`). Boundary points of a front are `inf`;
    fronts with at most two points are all `inf`; an objective that is constant over a
    front (of at least three points) contributes 0. Sum over objectives divided by `M`.
    Ties in an objective are ordered by index, as pymoo's stable `mergesort`.
    """
    F = jnp.asarray(F)
    F = F.astype(_float_dtype(F))
    rank = jnp.asarray(rank, jnp.int32)
    n, m = F.shape
    n_seg = n + 1
    idx = jnp.arange(n, dtype=jnp.int32)
    inf = jnp.asarray(jnp.inf, F.dtype)

    def per_objective(f):
        fmin = jax.ops.segment_min(f, rank, num_segments=n_seg)
        fmax = jax.ops.segment_max(f, rank, num_segments=n_seg)
        r_s, f_s, i_s = lax.sort((rank, f, idx), num_keys=3)
        same_prev = jnp.concatenate([jnp.zeros((1,), bool), r_s[1:] == r_s[:-1]])
        same_next = jnp.concatenate([r_s[1:] == r_s[:-1], jnp.zeros((1,), bool)])
        norm = (fmax - fmin)[r_s]
        ok = norm > 0
        safe = jnp.where(ok, norm, 1)
        d_last = jnp.where(same_prev, (f_s - jnp.roll(f_s, 1)) / safe, inf)
        d_next = jnp.where(same_next, (jnp.roll(f_s, -1) - f_s) / safe, inf)
        c = jnp.where(ok, d_last + d_next, 0)
        return jnp.zeros((n,), F.dtype).at[i_s].set(c)

    cd = jnp.sum(jax.vmap(per_objective, in_axes=1, out_axes=1)(F), axis=1) / m
    size = jax.ops.segment_sum(jnp.ones((n,), jnp.int32), rank, num_segments=n_seg)
    return jnp.where(size[rank] <= 2, inf, cd)


def rank_and_crowding(F, cv, n_stop: int | None = None):
    """`(nondominated_rank(F, cv, n_stop), crowding_distance(F, rank))`.

    **Returns:** `(int32[N], float[N])`.
    """
    rank = nondominated_rank(F, cv, n_stop)
    return rank, crowding_distance(F, rank)


def select_survivors(rank, crowd, mu: int):
    """Indices of the `mu` best points by (rank ascending, crowding descending, index).

    **Arguments:**

    - `rank`: `int[N]`; `crowd`: `float[N]`; `mu`: static int, `mu <= N`.

    **Returns:** `int32[mu]`, ordered best first.
    """
    n = rank.shape[0]
    if mu > n:
        raise ValueError(f"mu={mu} > N={n}")
    idx = jnp.arange(n, dtype=jnp.int32)
    _, _, order = lax.sort((jnp.asarray(rank, jnp.int32), -crowd, idx), num_keys=3)
    return order[:mu]


def survival(F, cv, mu: int):
    """NSGA-II (μ+λ) survival: whole fronts in rank order, the last (split) front
    truncated by descending crowding distance (computed once over the whole front, as
    in pymoo), ties broken by smallest index.

    **Arguments:**

    - `F`: `float[N, M]`; `cv`: `float[N]`; `mu`: static int `<= N`.

    **Returns:** `int32[mu]` survivor indices, best first.
    """
    rank, crowd = rank_and_crowding(F, cv, n_stop=mu)
    return select_survivors(rank, crowd, mu)


def hypervolume_2d(F, ref):
    """Hypervolume dominated by a 2-objective point set (minimisation).

    **Arguments:**

    - `F`: `float[N, 2]` objectives (any order, duplicates and dominated points allowed).
    - `ref`: `float[2]` reference point. Points that do not strictly dominate `ref`
      (including NaN rows) are ignored.

    **Returns:** scalar hypervolume (dtype of `F`); 0 if no point dominates `ref`.
    """
    F = jnp.asarray(F)
    F = F.astype(_float_dtype(F))
    ref = jnp.asarray(ref, F.dtype)
    if F.ndim != 2 or F.shape[1] != 2:
        raise ValueError(f"hypervolume_2d needs F of shape [N, 2], got {F.shape}")
    valid = jnp.all(F < ref, axis=1)
    G = jnp.where(valid[:, None], F, ref)
    f1, f2 = lax.sort((G[:, 0], G[:, 1]), num_keys=2)
    height = ref[1] - lax.cummin(f2)
    width = jnp.concatenate([f1[1:], ref[:1]]) - f1
    return jnp.sum(width * height)


def pareto_mask(F, cv):
    """Non-dominated *feasible* points.

    **Arguments:** `F`: `float[N, M]`; `cv`: `float[N]`.

    **Returns:** `bool[N]`, true for feasible points not dominated by any feasible point
    (duplicates of a non-dominated point are all kept). All false if nothing is feasible.
    """
    D = constrained_domination(F, cv)
    return (jnp.asarray(cv) <= 0) & ~jnp.any(D, axis=0)


def knee_point(F_front, mask=None):
    """ "Sweet spot" of a front: closest point to the ideal point after normalisation.

    Rule: each objective is rescaled to `[0, 1]` over the (masked) front,
    $z_{im} = (F_{im} - \\min_j F_{jm}) / (\\max_j F_{jm} - \\min_j F_{jm})$
    (an objective constant over the front is set to 0), and the point minimising the
    Euclidean distance $\\lVert z_i \\rVert_2$ to the normalised ideal point
    $(0, \\dots, 0)$ is returned. Ties go to the smallest index.

    **Arguments:**

    - `F_front`: `float[N, M]` objectives of the front (normally non-dominated points).
    - `mask`: optional `bool[N]`; only points with `mask` true are considered (fixed-shape
      use under jit, e.g. `mask=pareto_mask(F, cv)`). At least one must be true.

    **Returns:** `int32` scalar index into `F_front`.
    """
    F = jnp.asarray(F_front)
    F = F.astype(_float_dtype(F))
    if mask is None:
        mask = jnp.ones(F.shape[:1], bool)
    m = jnp.asarray(mask, bool)[:, None]
    lo = jnp.min(jnp.where(m, F, jnp.inf), axis=0)
    hi = jnp.max(jnp.where(m, F, -jnp.inf), axis=0)
    span = hi - lo
    ok = span > 0
    z = jnp.where(ok, (F - lo) / jnp.where(ok, span, 1), 0)
    d2 = jnp.where(mask, jnp.sum(z * z, axis=1), jnp.inf)
    return jnp.argmin(d2).astype(jnp.int32)


def sanitize(F, cv):
    """Make failed evaluations harmless for ranking.

    Rows with any non-finite objective or a NaN `cv` become maximally infeasible:
    `cv = inf` and `F = finfo(dtype).max` (finite, so crowding stays well defined). Negative
    `cv` is clipped to 0.

    **Arguments:** `F`: `float[N, M]`; `cv`: `float[N]`.

    **Returns:** `(F, cv)` with the same shapes and dtypes.
    """
    F = jnp.asarray(F)
    F = F.astype(_float_dtype(F))
    cv = jnp.asarray(cv)
    cv = cv.astype(_float_dtype(cv))
    bad = ~jnp.all(jnp.isfinite(F), axis=1) | jnp.isnan(cv)
    F = jnp.where(bad[:, None], jnp.finfo(F.dtype).max, F)
    cv = jnp.where(bad, jnp.inf, jnp.maximum(cv, 0))
    return F, cv
