"""The search base class: it owns jit, keys, the generation count and survival; an algorithm brings its variation.

In the style of evosax's ``EvolutionaryAlgorithm``: an algorithm is a frozen, hashable
dataclass of its settings (so ``self`` is a static argument of the jitted methods), and

    X0 = alg.init(key, low, high)                       # float[pop_size, d]
    state = alg.initial_state(key, X0, F0, cv0, aux0)   # the same key
    X = alg.ask(state, low, high)                       # float[alg.num_offspring, d]
    state = alg.tell(state, X, F, cv, aux)
    state, hv = alg.run(key, evaluate, low, high, n_generations, ref)   # all under one jit

with every objective minimized and ``cv`` the aggregated constraint violation (0 feasible).
The base implements the bookkeeping once: the PRNG stream (``ask`` and ``tell`` split the
state's key the same way, so a Python-driven loop and :meth:`Search.run` give identical
populations), :func:`~discus_jax.search.pareto.sanitize` of failed evaluations, the
generation counter and NSGA-II's (μ+λ) survival by constrained non-dominated rank and
crowding (:func:`survive`) of the reported :class:`Population` (the parents of NSGA-II and
ARGA, the archive of the scalarized CMA-ES). A subclass implements :meth:`Search._variation`
(its offspring) and, where it keeps state of its own (ARGA's range, CMA-ES's instances),
:meth:`Search._initial_extra` and :meth:`Search._updated_extra`. The maths of each algorithm
is in ``docs/search.md``.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
from collections.abc import Callable
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
from jax import lax

from .. import pareto

__all__ = ["Population", "Search", "SearchState", "bounds", "survive"]


class Population(NamedTuple):
    """The reported population (a pytree with leading axis ``pop``).

    - ``X``: ``float[pop, d]`` designs; ``F``: ``float[pop, M]`` objectives (sanitized);
      ``cv``: ``float[pop]`` constraint violation (0 = feasible).
    - ``rank``: ``int32[pop]`` constrained non-dominated rank within parents ∪ offspring of the
      last survival; ``crowd``: ``float[pop]`` crowding distance within its front then.
    - ``aux``: optional per-individual pytree that follows its individual through survival
      (the robustness statistics), or None.
    """

    X: jax.Array
    F: jax.Array
    cv: jax.Array
    rank: jax.Array
    crowd: jax.Array
    aux: Any = None


class SearchState(NamedTuple):
    """A search's state (a pytree; checkpointed whole).

    - ``population``: :class:`Population`; ``key``: PRNG key of the next ``ask``;
      ``generation``: ``int32``, ``tell`` calls so far; ``extra``: the algorithm's own state.
    """

    population: Population
    key: jax.Array
    generation: jax.Array
    extra: Any = None


def bounds(low, high):
    """``(low, high)`` as float arrays of one dtype (at least float32), broadcast to ``float[d]``."""
    dtype = jnp.result_type(jnp.asarray(low), jnp.asarray(high), jnp.float32)
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.result_type(float)
    low, high = jnp.asarray(low, dtype), jnp.asarray(high, dtype)
    return jnp.broadcast_arrays(jnp.atleast_1d(low), jnp.atleast_1d(high))


def _as_cv(cv, n, dtype):
    return jnp.zeros((n,), dtype) if cv is None else jnp.reshape(jnp.asarray(cv), (n,))


def evaluated(X, F, cv, aux=None) -> Population:
    """A :class:`Population` of evaluated designs (sanitized; ranks and crowding computed on it)."""
    F, cv = pareto.sanitize(F, _as_cv(cv, X.shape[0], jnp.asarray(F).dtype))
    rank, crowd = pareto.rank_and_crowding(F, cv)
    return Population(X=jnp.asarray(X), F=F, cv=cv, rank=rank, crowd=crowd, aux=aux)


def survive(pop: Population, X, F, cv, aux, mu: int) -> Population:
    """NSGA-II's (μ+λ) survival of ``pop`` ∪ the evaluated ``X`` (``F``, ``cv``; ``aux`` when the
    population carries it): whole fronts by constrained rank, the split front by descending
    crowding (:func:`~discus_jax.search.pareto.select_survivors`), best first."""
    lam = X.shape[0]
    F, cv = pareto.sanitize(F, _as_cv(cv, lam, pop.cv.dtype))
    Xa = jnp.concatenate([pop.X, X.astype(pop.X.dtype)], axis=0)
    Fa = jnp.concatenate([pop.F, F.astype(pop.F.dtype)], axis=0)
    cva = jnp.concatenate([pop.cv, cv.astype(pop.cv.dtype)], axis=0)
    rank, crowd = pareto.rank_and_crowding(Fa, cva, n_stop=mu)
    idx = pareto.select_survivors(rank, crowd, mu)
    new_aux = None
    if pop.aux is not None:
        new_aux = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b], axis=0)[idx], pop.aux, aux)
    return Population(X=Xa[idx], F=Fa[idx], cv=cva[idx], rank=rank[idx], crowd=crowd[idx], aux=new_aux)


def _feasible_hv(pop: Population, ref):
    F = jnp.where((pop.cv <= 0)[:, None], pop.F, jnp.inf)
    return pareto.hypervolume_2d(F, ref)


@dataclasses.dataclass(frozen=True)
class Search(abc.ABC):
    """Base of the searches (module docstring). ``pop_size``: the reported population's size μ."""

    pop_size: int
    name: ClassVar[str]

    def __post_init__(self):
        if isinstance(self.pop_size, bool) or int(self.pop_size) < 2:
            raise ValueError(f"{type(self).__name__}.pop_size = {self.pop_size}: valid range is [2, inf)")

    @property
    def num_offspring(self) -> int:
        """λ, designs per :meth:`ask` (default μ)."""
        return int(self.pop_size)

    # -- the protocol (jitted here, once per algorithm object) ---------------------------

    @functools.partial(jax.jit, static_argnums=0)
    def init(self, key, low, high):
        """``float[pop_size, d]``: the initial designs (default: uniform over the box; dtype of the
        bounds, at least float32)."""
        k0, _ = jax.random.split(key)
        low, high = bounds(low, high)
        u = jax.random.uniform(k0, (int(self.pop_size), low.shape[0]), low.dtype)
        return jnp.clip(low + u * (high - low), low, high)

    @functools.partial(jax.jit, static_argnums=0)
    def initial_state(self, key, X0, F0, cv0=None, aux0=None) -> SearchState:
        """The state of the evaluated ``X0 = init(key, ...)`` (the same ``key``)."""
        pop = evaluated(X0, F0, cv0, aux0)
        extra, key = self._initial_extra(key, pop)
        return SearchState(population=pop, key=key, generation=jnp.asarray(0, jnp.int32), extra=extra)

    @functools.partial(jax.jit, static_argnums=0)
    def ask(self, state: SearchState, low, high):
        """``float[num_offspring, d]``: the next designs to evaluate, within the bounds."""
        low, high = (b.astype(state.population.X.dtype) for b in bounds(low, high))
        _, key_work = self._split(state.key)
        return self._variation(key_work, state, low, high)

    @functools.partial(jax.jit, static_argnums=0)
    def tell(self, state: SearchState, X, F, cv=None, aux=None) -> SearchState:
        """Survival of the population ∪ the evaluated ``X`` (``F``, ``cv``, ``aux``), the algorithm's
        own update, the key advanced to the one :meth:`ask` split off, the generation counted."""
        pop = survive(state.population, X, F, cv, aux, int(self.pop_size))
        extra = self._updated_extra(state, X, F, cv, pop)
        key_next, _ = self._split(state.key)
        return SearchState(population=pop, key=key_next, generation=state.generation + 1, extra=extra)

    @functools.partial(jax.jit, static_argnames=("self", "evaluate", "n_generations"))
    def run(self, key, evaluate: Callable, low, high, n_generations: int, ref=None):
        """A whole search under one ``jit`` (``lax.scan`` over generations).

        ``evaluate``: a static, hashable function ``X[n, d] -> (F[n, M], cv[n])`` (``cv`` may be
        None); ``ref``: optional ``float[2]`` hypervolume reference point (``M == 2``). Returns
        ``(state, hv)``: the final :class:`SearchState` and, with ``ref``, the hypervolume of the
        feasible population after each generation (``float[n_generations + 1]``, index 0 the
        initial population), else None. The result is a deterministic function of ``key``.
        """
        low, high = bounds(low, high)
        X0 = self.init(key, low, high)
        F0, cv0 = evaluate(X0)
        state = self.initial_state(key, X0, F0, cv0)
        if ref is not None and state.population.F.shape[1] != 2:
            raise ValueError("hypervolume history needs exactly 2 objectives")

        def step(state, _):
            X = self.ask(state, low, high)
            F, cv = evaluate(X)
            state = self.tell(state, X, F, cv)
            return state, (None if ref is None else _feasible_hv(state.population, ref))

        final, hv = lax.scan(step, state, None, length=n_generations)
        if ref is None:
            return final, None
        assert hv is not None
        return final, jnp.concatenate([_feasible_hv(state.population, ref)[None], hv])

    # -- what an algorithm brings ---------------------------------------------------------

    def _split(self, key):
        """``(key_next, key_work)``: ``ask`` varies with ``key_work``, ``tell`` stores ``key_next``."""
        key_next, key_work = jax.random.split(key)
        return key_next, key_work

    def _initial_extra(self, key, pop: Population):
        """``(extra, key)``: the algorithm's own initial state and the state's key (default: None,
        the second half of the key ``init`` split)."""
        _, k1 = jax.random.split(key)
        return None, k1

    @abc.abstractmethod
    def _variation(self, key, state: SearchState, low, high):
        """``float[num_offspring, d]`` offspring of ``state`` within ``[low, high]``."""

    def _updated_extra(self, state: SearchState, X, F, cv, pop: Population):
        """The algorithm's own state after a ``tell`` (``pop``: the survivors). Default: unchanged."""
        return state.extra
