r"""The seed's adaptive-range GA (ARGA), real-coded, on the search base's survival (maths: docs/search.md).

The genes are not the design variables themselves but cumulative probabilities in a
per-variable normal distribution ``N(μ_j, σ_j²)`` re-estimated from the best survivors every
``adapt_every`` generations (uniform over the GA box before the first adaptation): the
search concentrates where the good designs are while the GA box stays the hard limit.
Variation: binary tournaments (as NSGA-II's), BLX-α crossover on the genes, mutation as a
resample of a gene from the range distribution, decoding back to designs; survival and
ranking are NSGA-II's (:class:`~discus_jax.search.base.Search`). Every default below is this
module's choice (the seed gives the population and generations only): docs/search.md lists
them and why. Arakawa & Hagiwara (1998); Oyama, Obayashi & Nakahashi (2000); Sasaki &
Obayashi (2005).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax.scipy.special import ndtr, ndtri

from .base import Population, Search, SearchState
from .nsga2 import binary_tournament

__all__ = [
    "ARGA",
    "Range",
    "blx_alpha_crossover",
    "decode",
    "encode",
    "estimate_range",
    "resample_mutation",
]


class Range(NamedTuple):
    """ARGA's own state: ``mean``, ``std`` (``float[d]``; σ estimated before its floor and cap,
    the population's statistics until the first adaptation) and ``adapted`` (bool scalar:
    decoding through the normal distribution, else uniform over the box)."""

    mean: jax.Array
    std: jax.Array
    adapted: jax.Array


@dataclasses.dataclass(frozen=True)
class ARGA(Search):
    """The adaptive-range GA. **Fields** (defaults are this module's choices, docs/search.md):

    - `pop_size`: μ, parents / survivors (the seed: 500); `n_offspring`: λ (`None` → μ).
    - `blx_alpha`: α of BLX-α crossover on the genes (0.5); `crossover_prob` (1.0; otherwise
      the children copy their parents' genes).
    - `mutation_prob`: per-gene probability of a resample from the range distribution (`None` → 1/d).
    - `adapt_every`: M, generations between range adaptations (5; the first after generation M).
    - `top_frac`: share of the survivors (best first) whose statistics give the range (0.5).
    - `sigma_min`: floor of σ as a fraction of the GA width (0.01).
    - `tail_prob`: ε; genes live in [ε, 1 − ε] once adapted, the range is μ ± z_ε σ (1e-4 → z_ε = 3.72).
    """

    n_offspring: int | None = None
    blx_alpha: float = 0.5
    crossover_prob: float = 1.0
    mutation_prob: float | None = None
    adapt_every: int = 5
    top_frac: float = 0.5
    sigma_min: float = 0.01
    tail_prob: float = 1.0e-4
    name = "arga"

    def __post_init__(self):
        super().__post_init__()
        checks = (
            ("n_offspring", self.n_offspring is None or int(self.n_offspring) >= 1, "[1, inf) or None"),
            ("blx_alpha", 0.0 <= self.blx_alpha <= 10.0, "[0, 10]"),
            ("crossover_prob", 0.0 <= self.crossover_prob <= 1.0, "[0, 1]"),
            ("mutation_prob", self.mutation_prob is None or 0.0 <= self.mutation_prob <= 1.0, "[0, 1] or None"),
            ("adapt_every", int(self.adapt_every) >= 1, "[1, inf)"),
            ("top_frac", 0.0 < self.top_frac <= 1.0, "(0, 1]"),
            ("sigma_min", 0.0 <= self.sigma_min <= 1.0, "[0, 1]"),
            ("tail_prob", 1.0e-6 <= self.tail_prob < 0.5, "[1e-6, 0.5)"),
        )
        for name, ok, valid in checks:
            if not ok:
                raise ValueError(f"ARGA.{name} = {getattr(self, name)}: valid range is {valid}")

    @property
    def num_offspring(self) -> int:
        """λ with the default resolved."""
        return int(self.pop_size if self.n_offspring is None else self.n_offspring)

    @property
    def num_top(self) -> int:
        """n_t = max(2, ceil(top_frac · pop_size)) survivors that set the range."""
        return max(2, min(int(self.pop_size), math.ceil(self.top_frac * int(self.pop_size))))

    def mutation_rate(self, n_var: int) -> float:
        """Per-gene mutation probability with the default (`1/n_var`) resolved."""
        return float(1.0 / n_var if self.mutation_prob is None else self.mutation_prob)

    def search_range(self, rng: Range, low, high):
        """The decoding distribution in use, ``(mu, sigma)`` (``float[d]`` each):
        ``μ = clip(mean, x_l, x_u)``, ``σ = clip(std, s_min (x_u - x_l), x_u - x_l)``."""
        width = high - low
        mu = jnp.clip(rng.mean.astype(low.dtype), low, high)
        sigma = jnp.clip(rng.std.astype(low.dtype), self.sigma_min * width, width)
        return mu, sigma

    def _initial_extra(self, key, pop: Population):
        _, k1 = jax.random.split(key)
        X0 = pop.X
        mean, std = estimate_range(X0) if X0.shape[0] >= 2 else (X0[0], jnp.zeros_like(X0[0]))
        return Range(mean=mean, std=std, adapted=jnp.asarray(False)), k1

    def _variation(self, key, state: SearchState, low, high):
        """Tournament → encode → BLX-α → resample mutation → decode."""
        pop, rng = state.population, state.extra
        dtype = pop.X.dtype
        lam = self.num_offspring
        n_mat = -(-lam // 2)
        d = pop.X.shape[1]
        mu, sigma = self.search_range(rng, low, high)
        lo, hi = _gene_interval(rng.adapted, self.tail_prob, dtype)
        k_sel, k_cx, k_mut = jax.random.split(key, 3)
        sel = binary_tournament(k_sel, pop.rank, pop.crowd, 2 * n_mat).reshape(n_mat, 2)
        U = encode(pop.X, mu, sigma, low, high, rng.adapted, self.tail_prob)
        c1, c2 = blx_alpha_crossover(k_cx, U[sel[:, 0]], U[sel[:, 1]], self.blx_alpha, self.crossover_prob, lo, hi)
        U_off = jnp.concatenate([c1, c2], axis=0)[:lam]
        U_off = resample_mutation(k_mut, U_off, self.mutation_rate(d), lo, hi)
        return decode(U_off, mu, sigma, low, high, rng.adapted)

    def _updated_extra(self, state: SearchState, X, F, cv, pop: Population):
        """The range adaptation when ``(generation + 1) % adapt_every == 0``, from the best survivors."""
        rng = state.extra
        adapt_now = ((state.generation + 1) % self.adapt_every) == 0
        mean_new, std_new = estimate_range(pop.X[: self.num_top])
        return Range(
            mean=jnp.where(adapt_now, mean_new, rng.mean),
            std=jnp.where(adapt_now, std_new, rng.std),
            adapted=rng.adapted | adapt_now,
        )


# ----------------------------------------------------------------------------- range and genes


def _gene_interval(adapted, tail_prob: float, dtype):
    """`(lo, hi)` of the genes: [0, 1] for the uniform decoding, [ε, 1 − ε] once adapted."""
    eps = jnp.asarray(tail_prob, dtype)
    lo = jnp.where(adapted, eps, jnp.zeros((), dtype))
    hi = jnp.where(adapted, 1 - eps, jnp.ones((), dtype))
    return lo, hi


def estimate_range(X_best):
    """Mean and sample standard deviation of the designs that set the range.

    **Arguments:** `X_best`: `float[n_t, d]`, `n_t >= 2`.

    **Returns:** `(mean, std)`, each `float[d]`.
    """
    n = X_best.shape[0]
    mean = jnp.mean(X_best, axis=0)
    std = jnp.sqrt(jnp.sum((X_best - mean) ** 2, axis=0) / (n - 1))
    return mean, std


def encode(X, mu, sigma, low, high, adapted, tail_prob: float):
    """Genes of designs: `u = (x - x_l)/(x_u - x_l)` (uniform) or `Φ((x - μ)/σ)` (adapted).

    **Arguments:** `X`: `float[n, d]`; `mu`, `sigma`, `low`, `high`: `float[d]`;
    `adapted`: `bool` scalar; `tail_prob`: ε (static float).

    **Returns:** `float[n, d]` genes in the gene interval. A degenerate bound (`low == high`)
    or `sigma == 0` gives the gene 1/2 (uniform: 0).
    """
    dtype = X.dtype
    width = high - low
    u_uni = jnp.where(width > 0, (X - low) / jnp.where(width > 0, width, 1), 0)
    z = jnp.where(sigma > 0, (X - mu) / jnp.where(sigma > 0, sigma, 1), 0)
    u = jnp.where(adapted, ndtr(z).astype(dtype), u_uni)
    lo, hi = _gene_interval(adapted, tail_prob, dtype)
    return jnp.clip(u, lo, hi)


def decode(U, mu, sigma, low, high, adapted):
    """Designs of genes: `x_l + u (x_u - x_l)` (uniform) or `μ + σ Φ⁻¹(u)` (adapted), clipped
    to the GA box.

    **Arguments:** `U`: `float[n, d]` genes (in the gene interval); `mu`, `sigma`, `low`,
    `high`: `float[d]`; `adapted`: `bool` scalar.

    **Returns:** `float[n, d]` within `[low, high]`.
    """
    x_uni = low + U * (high - low)
    u_safe = jnp.clip(U, jnp.finfo(U.dtype).tiny, 1 - jnp.finfo(U.dtype).epsneg)  # finite Φ⁻¹ in both modes
    x_nrm = mu + sigma * ndtri(u_safe).astype(U.dtype)
    return jnp.clip(jnp.where(adapted, x_nrm, x_uni), low, high)


# ----------------------------------------------------------------------------- operators


def blx_alpha_crossover(key, u1, u2, alpha: float, prob: float, lo, hi):
    """BLX-α crossover (Eshelman & Schaffer 1993), two children per mating, per gene.

    **Arguments:** `key`; `u1`, `u2`: `float[n, d]` parent genes; `alpha` (static float);
    `prob`: per-mating crossover probability; `lo`, `hi`: gene interval (scalars or `float[d]`).

    **Returns:** `(c1, c2)`, each `float[n, d]`, in `[lo, hi]`; an uncrossed mating copies
    its parents.
    """
    n, d = u1.shape
    dtype = u1.dtype
    k_mate, k1, k2 = jax.random.split(key, 3)
    mate = jax.random.uniform(k_mate, (n, 1), dtype) < prob
    cmin = jnp.minimum(u1, u2)
    cmax = jnp.maximum(u1, u2)
    span = cmax - cmin
    a = cmin - alpha * span
    b = cmax + alpha * span
    c1 = a + jax.random.uniform(k1, (n, d), dtype) * (b - a)
    c2 = a + jax.random.uniform(k2, (n, d), dtype) * (b - a)
    c1 = jnp.where(mate, c1, u1)
    c2 = jnp.where(mate, c2, u2)
    return jnp.clip(c1, lo, hi), jnp.clip(c2, lo, hi)


def resample_mutation(key, U, prob: float, lo, hi):
    """Each gene, with probability `prob`, replaced by a fresh `U[lo, hi]` draw (a resample of the
    variable from the range distribution).

    **Arguments:** `key`; `U`: `float[n, d]`; `prob`; `lo`, `hi`: gene interval.

    **Returns:** `float[n, d]`.
    """
    k_mut, k_u = jax.random.split(key)
    mut = jax.random.uniform(k_mut, U.shape, U.dtype) < prob
    fresh = lo + jax.random.uniform(k_u, U.shape, U.dtype) * (hi - lo)
    return jnp.where(mut, fresh, U)
