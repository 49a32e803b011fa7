r"""K Chebyshev-scalarized evosax CMA-ES instances with a non-dominated archive (maths: docs/search.md).

$K$ evosax ``CMA_ES`` instances, vmapped, search the unit cube mapped to the GA box; instance
$k$ minimizes the augmented weighted Chebyshev function of the normalized objectives with
weight $w_k$ (evenly spaced in $[0.02, 0.98]$, :func:`discus_jax.objectives.chebyshev`) plus
the squared distance outside the cube. Every evaluated point also enters an archive of the
``pop_size`` best by the search base's NSGA-II survival: the reported population. The
instances' states are the base's ``extra``; ``tell`` re-draws the samples ``ask`` drew from
the state's key (a deterministic function of it), so the pair needs no state between them.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from ..objectives import chebyshev
from .base import Population, Search, SearchState, bounds

__all__ = ["ScalarizedCMAES"]


@functools.cache
def _strategy(lam: int, n_var: int, std_init: float, dtype):
    from evosax.algorithms import CMA_ES

    with jax.ensure_compile_time_eval():  # constants, also when first called inside a jit trace
        strategy = CMA_ES(population_size=lam, solution=jnp.zeros(n_var, dtype))
        params = strategy.default_params.replace(std_init=jnp.asarray(std_init, dtype))
    return strategy, params


def _to_x(u, low, high):
    return low + jnp.clip(u, 0.0, 1.0) * (high - low)


@dataclasses.dataclass(frozen=True)
class ScalarizedCMAES(Search):
    """``k`` Chebyshev-scalarized CMA-ES instances (weight vectors), each sampling
    ``lam = pop_size // k`` points per generation, and an archive of ``pop_size`` (the reported
    population). ``n_var``: the dimension d; ``std_init``: initial step size in the unit cube."""

    k: int = 10
    n_var: int = 14
    std_init: float = 0.25
    name = "cmaes-scalarized"

    def __post_init__(self):
        super().__post_init__()
        if int(self.k) < 1 or int(self.pop_size) // int(self.k) < 1:
            raise ValueError(f"ScalarizedCMAES.k = {self.k}: valid range is [1, pop_size]")

    @property
    def lam(self) -> int:
        return int(self.pop_size) // int(self.k)

    @property
    def num_offspring(self) -> int:
        return int(self.k) * self.lam

    def weights(self, dtype=jnp.float32):
        return jnp.linspace(0.02, 0.98, int(self.k), dtype=dtype)

    def _strategy(self, dtype):
        return _strategy(self.lam, int(self.n_var), float(self.std_init), jnp.dtype(dtype))

    def _means(self, key, dtype):
        return jax.random.uniform(key, (int(self.k), int(self.n_var)), dtype, 0.25, 0.75)

    @functools.partial(jax.jit, static_argnums=0)
    def init(self, key, low, high):
        """The K initial means (uniform in the middle half of the box), then uniform points."""
        low, high = bounds(low, high)
        k0, _, k2 = jax.random.split(key, 3)
        means = self._means(k0, low.dtype)
        u = jax.random.uniform(k2, (int(self.pop_size), low.shape[0]), low.dtype)
        fill = jnp.clip(low + u * (high - low), low, high)[: int(self.pop_size) - int(self.k)]
        return jnp.concatenate([_to_x(means, low, high), fill])

    def _initial_extra(self, key, pop: Population):
        dtype = pop.X.dtype
        strategy, params = self._strategy(dtype)
        k0, k1, k2 = jax.random.split(key, 3)
        means = self._means(k0, dtype)
        es = jax.vmap(lambda kk, m: strategy.init(kk, m, params))(jax.random.split(k1, int(self.k)), means)
        es = jax.tree_util.tree_map(lambda a: jnp.asarray(a, a.dtype), es)  # strong types, as a checkpoint restores
        return es, k2

    def _split(self, key):
        key_next, ka, _ = jax.random.split(key, 3)
        return key_next, ka

    def _asked(self, state: SearchState, dtype):
        strategy, params = self._strategy(dtype)
        _, ka, kt = jax.random.split(state.key, 3)
        U, es = jax.vmap(strategy.ask, in_axes=(0, 0, None))(jax.random.split(ka, int(self.k)), state.extra, params)
        return U, es, kt

    def _variation(self, key, state: SearchState, low, high):
        """Each instance's ``lam`` samples mapped to the box: ``float[k lam, d]``."""
        U, _, _ = self._asked(state, low.dtype)
        return _to_x(U, low, high).reshape(self.num_offspring, -1)

    def _updated_extra(self, state: SearchState, X, F, cv, pop: Population):
        """Each instance told its scalarized fitness (the archive's survival is the base's)."""
        dtype = state.population.X.dtype
        strategy, params = self._strategy(dtype)
        U, es, kt = self._asked(state, dtype)
        Fk = F.reshape(int(self.k), self.lam, 2)
        cvk = cv.reshape(int(self.k), self.lam)
        box = jnp.sum(jnp.square(U - jnp.clip(U, 0.0, 1.0)), axis=-1)
        fit = chebyshev(Fk, cvk, self.weights(dtype)[:, None]) + box
        fit = jnp.where(jnp.isfinite(fit), fit, 1e6)
        es, _ = jax.vmap(strategy.tell, in_axes=(0, 0, 0, 0, None))(
            jax.random.split(kt, int(self.k)), U, fit, es, params
        )
        # Keep the state's dtypes (with jax_enable_x64, tell promotes mean and std to float64 via the float64
        # default params; a checkpoint restores float32 and a resumed run would diverge from an uninterrupted one).
        return jax.tree_util.tree_map(lambda new, old: jnp.asarray(new, old.dtype), es, state.extra)
