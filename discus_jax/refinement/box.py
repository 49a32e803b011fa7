"""The refinement's box and its free coordinates: an unconstrained latent for the optimizer.

Bounds (the GA box of Table 1, ``lo <= x <= hi``) are kept by a bijective
reparametrization of the box-normalized variables::

    u = (x - lo) / (hi - lo),   z = logit(u) = log u - log(1 - u),   x = lo + (hi - lo) σ(z)

so the optimizer (optax) works on an unconstrained latent. Only the free variables have a
latent (:class:`Free`); the fixed ones keep the start value itself (bit-identical). A start
on a bound (u = 0 or 1) is moved inside by :data:`EDGE` of the span.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..variables import GA_HIGH, GA_LOW, N_VARS, NAMES, VARIABLES, InputError

__all__ = ["EDGE", "GA_BOX", "Box", "Free", "fixed_mask", "from_latent", "to_latent"]

#: A start on a bound is moved this fraction of the span inside, so that z is finite.
EDGE = 1e-9


class Box(NamedTuple):
    """Refinement box ``low <= x <= high`` (Table 1 units, ``float[14]`` each)."""

    low: np.ndarray
    high: np.ndarray

    def check(self, x, fixed=None) -> None:
        """Raise :class:`InputError` for a free variable of ``x`` outside the box."""
        x = np.asarray(x, dtype=float)
        fixed = np.zeros(N_VARS, bool) if fixed is None else np.asarray(fixed, bool)
        for i, var in enumerate(VARIABLES):
            if not fixed[i] and not (self.low[i] <= x[i] <= self.high[i]):
                raise InputError(
                    f"{var.flag} = {x[i]:g} {var.unit}: refine keeps the design in the GA range "
                    f"[{self.low[i]:g}, {self.high[i]:g}] {var.unit} (or keep the variable fixed with --fix {var.name})"
                )


GA_BOX = Box(np.asarray(GA_LOW, float), np.asarray(GA_HIGH, float))


def to_latent(x, box: Box = GA_BOX):
    """``z = logit((x - lo) / (hi - lo))``: ``float[..., 14]`` -> ``float[..., 14]`` (u clipped to [EDGE, 1 - EDGE])."""
    lo, hi = jnp.asarray(box.low), jnp.asarray(box.high)
    u = jnp.clip((jnp.asarray(x) - lo) / (hi - lo), EDGE, 1.0 - EDGE)
    return jnp.log(u) - jnp.log1p(-u)


def from_latent(z, box: Box = GA_BOX):
    """``x = lo + (hi - lo) σ(z)`` (inverse of :func:`to_latent` inside the box)."""
    lo, hi = jnp.asarray(box.low), jnp.asarray(box.high)
    return lo + (hi - lo) * jax.nn.sigmoid(z)


def fixed_mask(names=()) -> np.ndarray:
    """``bool[14]``, True for the variables named (Table 1 names)."""
    m = np.zeros(N_VARS, bool)
    for n in names:
        if n not in NAMES:
            raise InputError(f"--fix {n}: unknown variable; valid names are {', '.join(NAMES)}")
        m[NAMES.index(n)] = True
    return m


class Free(NamedTuple):
    """The free coordinates of a refinement: ``index`` (``int[k]``, Table 1 order) and the box.

    ``latent(x)`` is ``float[..., k]``; ``design(zf, x0)`` puts ``x0``'s fixed values and the free
    coordinates' ``lo + (hi - lo) σ(zf)`` together (``float[..., 14]``)."""

    index: np.ndarray
    box: Box

    @classmethod
    def of(cls, fixed, box: Box = GA_BOX) -> Free:
        fixed = np.zeros(N_VARS, bool) if fixed is None else np.asarray(fixed, bool)
        return cls(np.flatnonzero(~fixed), box)

    def latent(self, x):
        return to_latent(x, self.box)[..., self.index]

    def design(self, zf, x0):
        lo, hi = jnp.asarray(self.box.low)[self.index], jnp.asarray(self.box.high)[self.index]
        return jnp.asarray(x0).at[..., self.index].set(lo + (hi - lo) * jax.nn.sigmoid(zf))
