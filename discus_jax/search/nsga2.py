r"""Problem-agnostic, fully jitted NSGA-II (Deb et al., 2002) for box-bounded real variables.

One generation maps a population of $\mu$ = `pop_size` parents to $\mu$ survivors:

1. **Selection** – $2\lceil\lambda/2\rceil$ binary tournaments; competitors are drawn
   from concatenated random permutations of the population (as pymoo). The winner has
   the lower constrained-domination rank, then the larger crowding distance, then a
   fair coin. Because infeasible points are ranked by violation after all feasible
   fronts, comparing ranks also implements Deb's feasibility rules.
2. **SBX crossover** (pymoo-style, bounded; Deb & Agrawal 1995). Each mating is crossed
   with probability `crossover_prob`; each variable with probability `sbx_prob_var`
   (if the parents differ by more than `1e-14` and the bounds are not degenerate).
   With $y_1 \le y_2$ the parent values, $\delta = y_2 - y_1$, $u \sim U(0,1)$:

   $$\beta = 1 + \frac{2 (y_1 - x_l)}{\delta},\quad \alpha = 2 - \beta^{-(\eta_c+1)},\quad
   \beta_q = \begin{cases} (u\alpha)^{1/(\eta_c+1)} & u \le 1/\alpha \\
   (2 - u\alpha)^{-1/(\eta_c+1)} & \text{otherwise}\end{cases}$$

   giving $c_1 = \tfrac12[(y_1+y_2) - \beta_q\delta]$, and likewise $c_2$ with
   $\beta = 1 + 2(x_u - y_2)/\delta$ and $c_2 = \tfrac12[(y_1+y_2) + \beta_q\delta]$.
   The two children are swapped per variable with probability 1/2, then clipped.
3. **Polynomial mutation** (bounded; Deb & Deb 2014, pymoo's `PM`). Each variable is
   mutated with probability `mutation_prob` (default $1/d$):
   with $\delta_1 = (x - x_l)/(x_u - x_l)$, $\delta_2 = (x_u - x)/(x_u - x_l)$,
   $u \sim U(0,1)$, $p = 1/(\eta_m + 1)$,

   $$\delta_q = \begin{cases}
   [2u + (1-2u)(1-\delta_1)^{\eta_m+1}]^{p} - 1 & u \le 1/2 \\
   1 - [2(1-u) + 2(u - 1/2)(1-\delta_2)^{\eta_m+1}]^{p} & u > 1/2
   \end{cases},\qquad x' = \mathrm{clip}(x + \delta_q (x_u - x_l)).$$
4. **Survival** – $(\mu+\lambda)$: parents ∪ offspring are sorted by constrained
   non-dominated rank; whole fronts are kept, the split front is truncated by
   descending crowding distance (see `discus_jax.pareto`).

Usage (the protocol of :class:`~discus_jax.search.base.Search`, which owns jit, keys and
survival): ``NSGA2(pop_size=100).run(key, evaluate, low, high, n_generations=200, ref=...)``
under one ``jit``, or ``init`` / ``initial_state`` / ``ask`` / ``tell`` driven from Python
(to checkpoint the state between generations); both follow the same random stream and give
identical populations (bit-for-bit on XLA:CPU; another backend could round the fused and
unfused programs differently).

Known differences from pymoo 0.6's `NSGA2`:

- the tournament compares constrained ranks (pymoo's default compares Pareto
  domination, `comp_by_dom_and_crowding`); a full tie is decided by a coin as in pymoo;
- survival ties in crowding distance are broken by index instead of at random;
- infeasible points with *equal* violation share a front and are then ordered by
  crowding distance (pymoo orders infeasible survivors by violation only);
- duplicates are not eliminated (pymoo's `eliminate_duplicates=True`);
- `mutation_prob=None` means `1/n_var` (pymoo: `min(0.5, 1/n_var)`; differs for `n_var=1`);
- non-finite objectives are tolerated (see `pareto.sanitize`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from .base import Search, SearchState

__all__ = ["NSGA2", "binary_tournament", "sbx_crossover", "polynomial_mutation"]


@dataclasses.dataclass(frozen=True)
class NSGA2(Search):
    """NSGA-II's variation (tournament, SBX, polynomial mutation) on the search base's (μ+λ) survival.

    **Fields:**

    - `pop_size`: μ, number of parents / survivors.
    - `n_offspring`: λ offspring per generation; `None` → `pop_size`.
    - `crossover_prob`: probability that a mating undergoes SBX (pymoo `prob=0.9`).
    - `eta_c`: SBX distribution index.
    - `mutation_prob`: per-variable polynomial-mutation probability; `None` → `1/n_var`.
    - `eta_m`: polynomial-mutation distribution index.
    - `sbx_prob_var`: per-variable SBX probability inside a crossed mating (pymoo's
      `prob_var=0.5`).
    """

    n_offspring: int | None = None
    crossover_prob: float = 0.9
    eta_c: float = 15.0
    mutation_prob: float | None = None
    eta_m: float = 20.0
    sbx_prob_var: float = 0.5
    name = "nsga2"

    def __post_init__(self):
        super().__post_init__()
        if self.n_offspring is not None and int(self.n_offspring) < 1:
            raise ValueError(f"NSGA2.n_offspring = {self.n_offspring}: valid range is [1, inf) or None")
        for name in ("crossover_prob", "sbx_prob_var"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"NSGA2.{name} = {getattr(self, name)}: valid range is [0, 1]")
        if self.mutation_prob is not None and not 0.0 <= self.mutation_prob <= 1.0:
            raise ValueError(f"NSGA2.mutation_prob = {self.mutation_prob}: valid range is [0, 1] or None")
        if self.eta_c < 0 or self.eta_m < 0:
            raise ValueError(f"NSGA2.eta_c = {self.eta_c}, eta_m = {self.eta_m}: valid range is [0, inf)")

    @property
    def num_offspring(self) -> int:
        """λ with the default resolved."""
        return int(self.pop_size if self.n_offspring is None else self.n_offspring)

    def mutation_rate(self, n_var: int) -> float:
        """Per-variable mutation probability with the default (`1/n_var`) resolved."""
        return float(1.0 / n_var if self.mutation_prob is None else self.mutation_prob)

    def _variation(self, key, state: SearchState, low, high):
        """Tournament → SBX → polynomial mutation → clip."""
        pop = state.population
        lam = self.num_offspring
        n_mat = -(-lam // 2)
        d = pop.X.shape[1]
        k_sel, k_cx, k_mut = jax.random.split(key, 3)
        sel = binary_tournament(k_sel, pop.rank, pop.crowd, 2 * n_mat).reshape(n_mat, 2)
        p1, p2 = pop.X[sel[:, 0]], pop.X[sel[:, 1]]
        c1, c2 = sbx_crossover(k_cx, p1, p2, low, high, self.eta_c, self.crossover_prob, self.sbx_prob_var)
        X_off = jnp.concatenate([c1, c2], axis=0)[:lam]
        return polynomial_mutation(k_mut, X_off, low, high, self.eta_m, self.mutation_rate(d))


# ----------------------------------------------------------------------------- operators


def binary_tournament(key, rank, crowd, n_select: int):
    """Binary tournament by (rank ascending, crowding descending, coin).

    **Arguments:** `key`; `rank`: `int[pop]`; `crowd`: `float[pop]`; `n_select`: static int.

    **Returns:** `int32[n_select]` indices of the winners.
    """
    pop = rank.shape[0]
    n_comp = 2 * n_select
    n_perm = -(-n_comp // pop)
    k_perm, k_coin = jax.random.split(key)
    perms = jax.vmap(lambda k: jax.random.permutation(k, pop))(jax.random.split(k_perm, n_perm))
    comp = perms.reshape(-1)[:n_comp].reshape(n_select, 2).astype(jnp.int32)
    a, b = comp[:, 0], comp[:, 1]
    ra, rb, ca, cb = rank[a], rank[b], crowd[a], crowd[b]
    coin = jax.random.bernoulli(k_coin, 0.5, (n_select,))
    a_wins = (ra < rb) | ((ra == rb) & ((ca > cb) | ((ca == cb) & coin)))
    return jnp.where(a_wins, a, b)


def sbx_crossover(key, p1, p2, low, high, eta: float, prob: float, prob_var: float = 0.5):
    """Bounded simulated binary crossover, pymoo 0.6 `cross_sbx` semantics.

    **Arguments:**

    - `key`; `p1`, `p2`: `float[n, d]` parents (clipped to the bounds first).
    - `low`, `high`: `float[d]` bounds.
    - `eta`: distribution index; `prob`: per-mating crossover probability;
      `prob_var`: per-variable probability within a crossed mating.

    **Returns:** `(c1, c2)`, each `float[n, d]`, within bounds.
    """
    n, d = p1.shape
    dtype = p1.dtype
    p1 = jnp.clip(p1, low, high)
    p2 = jnp.clip(p2, low, high)
    k_mate, k_var, k_u, k_swap = jax.random.split(key, 4)
    mate = jax.random.uniform(k_mate, (n, 1), dtype) < prob
    cross = (
        mate
        & (jax.random.uniform(k_var, (n, d), dtype) < prob_var)
        & (jnp.abs(p1 - p2) > 1.0e-14)
        & (low != high)[None, :]
    )
    y1 = jnp.minimum(p1, p2)
    y2 = jnp.maximum(p1, p2)
    delta = jnp.where(cross, y2 - y1, 1)
    u = jax.random.uniform(k_u, (n, d), dtype)
    e1 = 1.0 / (eta + 1.0)

    def betaq(beta):
        alpha = 2.0 - beta ** (-(eta + 1.0))
        return jnp.where(u <= 1.0 / alpha, (u * alpha) ** e1, (1.0 / (2.0 - u * alpha)) ** e1)

    c_lo = 0.5 * ((y1 + y2) - betaq(1.0 + 2.0 * (y1 - low) / delta) * delta)
    c_hi = 0.5 * ((y1 + y2) + betaq(1.0 + 2.0 * (high - y2) / delta) * delta)
    sm = p1 < p2
    ch1 = jnp.where(sm, c_lo, c_hi)
    ch2 = jnp.where(sm, c_hi, c_lo)
    swap = (jax.random.uniform(k_swap, (n, d), dtype) < 0.5) ^ (p1 > p2)
    ch1, ch2 = jnp.where(swap, ch2, ch1), jnp.where(swap, ch1, ch2)
    c1 = jnp.clip(jnp.where(cross, ch1, p1), low, high)
    c2 = jnp.clip(jnp.where(cross, ch2, p2), low, high)
    return c1, c2


def polynomial_mutation(key, X, low, high, eta: float, prob: float):
    """Bounded polynomial mutation, pymoo 0.6 `mut_pm` semantics.

    **Arguments:** `key`; `X`: `float[n, d]`; `low`, `high`: `float[d]`; `eta`:
    distribution index; `prob`: per-variable mutation probability.

    **Returns:** `float[n, d]` within bounds.
    """
    n, d = X.shape
    dtype = X.dtype
    k_mut, k_u = jax.random.split(key)
    mut = (jax.random.uniform(k_mut, (n, d), dtype) < prob) & (low != high)[None, :]
    span = jnp.where(low != high, high - low, 1)
    Xc = jnp.clip(X, low, high)
    d1 = (Xc - low) / span
    d2 = (high - Xc) / span
    p = 1.0 / (eta + 1.0)
    u = jax.random.uniform(k_u, (n, d), dtype)
    lower = (2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1) ** (eta + 1.0)) ** p - 1.0
    upper = 1.0 - (2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2) ** (eta + 1.0)) ** p
    dq = jnp.where(u <= 0.5, lower, upper)
    Y = jnp.clip(Xc + dq * span, low, high)
    return jnp.where(mut, Y, X)
