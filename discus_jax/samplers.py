"""Perturbation samplers: where a thrower's errors δ in [-1, 1]^14 come from (seed section 4.4).

The errors of a candidate ``x_c`` are ``x_i = x_c + δ_i ⊙ h`` with ``h`` Table 1's "Ranges for MC"
half-widths (:func:`perturbed_designs`). The samplers are objects (``unit(key, m, n, dtype) ->
float[m, n, 14]`` in [0, 1)):

* :class:`MonteCarlo`: independent uniform draws (the seed);
* :class:`SobolShift`: a scrambled Sobol' set of n points (scipy.stats.qmc) with an independent
  Cranley-Patterson random shift per candidate (randomized QMC);
* :class:`LatinHypercube`: a Latin hypercube per candidate (a random permutation of the n strata
  per variable, jittered).

With common random numbers (``crn=True``) every candidate gets the same δ set, so differences
between candidates are not sampling noise. Everything after the Sobol' base set is generated
inside ``jit``. :data:`SAMPLERS` maps the command line's names to the classes.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .variables import MC_HALF_WIDTH, N_VARS, InputError

__all__ = [
    "SAMPLERS",
    "LatinHypercube",
    "MonteCarlo",
    "Sampler",
    "SobolShift",
    "check_samples",
    "perturbations",
    "perturbed_designs",
    "sampler_from_name",
    "sobol_base",
]


@functools.lru_cache(maxsize=16)
def sobol_base(n: int, seed: int) -> np.ndarray:
    """Scrambled Sobol' points ``float[n, 14]`` in [0, 1) (NumPy; computed once per (n, seed))."""
    from scipy.stats import qmc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # n not a power of 2: balance warning
        pts = qmc.Sobol(d=N_VARS, scramble=True, rng=np.random.default_rng(seed)).random(n)
    pts.setflags(write=False)
    return pts


@dataclasses.dataclass(frozen=True)
class MonteCarlo:
    """Independent uniform draws (the seed, section 4.4)."""

    name: ClassVar[str] = "mc"

    def unit(self, key, m: int, n: int, dtype):
        """``float[m, n, 14]`` in [0, 1)."""
        return jax.random.uniform(key, (m, n, N_VARS), dtype)


@dataclasses.dataclass(frozen=True)
class SobolShift:
    """The scrambled Sobol' set of n points (:func:`sobol_base` with scramble ``seed``) with an
    independent Cranley-Patterson random shift per row, ``u = (base + s) mod 1`` (randomized QMC)."""

    seed: int = 0
    name: ClassVar[str] = "sobol"

    def unit(self, key, m: int, n: int, dtype):
        shift = jax.random.uniform(key, (m, 1, N_VARS), dtype)
        return jnp.mod(jnp.asarray(sobol_base(int(n), int(self.seed)), dtype)[None] + shift, 1.0)


@dataclasses.dataclass(frozen=True)
class LatinHypercube:
    """A Latin hypercube per row: a random permutation of the n strata per variable, jittered."""

    name: ClassVar[str] = "lhs"

    def unit(self, key, m: int, n: int, dtype):
        kp, ku = jax.random.split(key)
        perm_keys = jax.random.split(kp, m * N_VARS)
        strata = jax.vmap(lambda k: jax.random.permutation(k, n))(perm_keys)  # [m*14, n]
        strata = strata.reshape(m, N_VARS, n).transpose(0, 2, 1).astype(dtype)
        return (strata + jax.random.uniform(ku, (m, n, N_VARS), dtype)) / n


Sampler = MonteCarlo | SobolShift | LatinHypercube
#: The perturbation samplers by the names the command line and ``run.json`` use.
SAMPLERS: dict[str, type[Sampler]] = {s.name: s for s in (MonteCarlo, SobolShift, LatinHypercube)}


def sampler_from_name(name: str, seed: int = 0) -> Sampler:
    """The sampler for a name in :data:`SAMPLERS` (``seed``: the Sobol' scramble); InputError otherwise."""
    if name not in SAMPLERS:
        raise InputError(f"--sampler = {name!r}: valid values are {', '.join(SAMPLERS)}")
    return SobolShift(seed=int(seed)) if name == SobolShift.name else SAMPLERS[name]()


def check_samples(n) -> int:
    """The one validation of a sample count n of eq (18) (InputError naming the flag)."""
    if isinstance(n, bool) or int(n) != n or int(n) < 2:
        raise InputError(f"--mc-samples = {n}: valid range is [2, inf) (eq 18 divides by n - 1)")
    return int(n)


def perturbations(key, pop: int, n: int, sampler: Sampler = MonteCarlo(), *, crn: bool = False, dtype=jnp.float32):
    """δ in [-1, 1]: ``float[pop, n, 14]`` (traceable). With ``crn`` all ``pop`` rows share one δ set."""
    u = sampler.unit(key, 1 if crn else pop, n, dtype)
    d = 2.0 * u - 1.0
    return jnp.broadcast_to(d, (pop, n, N_VARS))


def perturbed_designs(x, delta, xp=jnp):
    """``float[pop, 1 + n, 14]``: each candidate of ``x: float[pop, 14]`` (row 0) followed by its
    perturbed designs ``x + δ ⊙ h`` (``delta: float[pop, n, 14]``). ``xp``: jax.numpy (traceable)
    or numpy (host arrays)."""
    half = xp.asarray(MC_HALF_WIDTH, delta.dtype)
    return xp.concatenate([x[:, None, :], x[:, None, :] + delta * half], axis=1)
