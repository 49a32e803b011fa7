"""Robustness F2 (eq 18) by Monte-Carlo perturbation of all 14 design variables.

For a candidate design ``x_c`` with distance ``FD_c`` and ``n`` perturbed designs
``x_i = x_c + δ_i ⊙ h`` (``h`` = Table 1 "Ranges for MC" half-widths, ``δ_i``
in [-1, 1]^14)::

    F2 = sqrt( Σ_i (FD_i - FD_c)^2 / (n - 1) )                        (18)

the root-mean-square deviation of the perturbed distances from the candidate's
*own* distance (not the sample standard deviation about their mean). We also
report the mean perturbed distance and the foul fraction: the share of
perturbed throws that land outside the sector (or do not land).

Samplers for ``δ`` (``float[pop, n, 14]``):

* ``mc``: independent uniform draws (the seed, section 4.4);
* ``sobol``: a scrambled Sobol' set of n points (scipy.stats.qmc) with an
  independent Cranley-Patterson random shift per candidate (randomized QMC);
* ``lhs``: Latin hypercube per candidate (a random permutation of the n strata
  per variable, jittered).

With common random numbers (``crn=True``) every candidate of a generation gets the
same δ set, so differences in F2 between candidates are not sampling noise.
Everything after the Sobol' base set is generated inside ``jit``. The samplers are
objects (:data:`SAMPLERS` maps their names to them); :func:`check_sampler` is the one
validation of a sampler name and n. The statistics and their standard errors are
:func:`discus_jax.objectives.robustness_stats`.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.core import Tracer

from . import aero as _aero
from .batch import DEFAULT_CHUNK, batch_mesh, chosen_backend, compiler_options, sharded_simulate
from .objectives import Robustness, robustness_stats
from .throw import DEFAULT_T_MAX, default_aero
from .variables import MC_HALF_WIDTH, N_VARS, Conditions, InputError

__all__ = [
    "SAMPLERS",
    "LatinHypercube",
    "Sampler",
    "MonteCarlo",
    "Robustness",
    "RobustEvaluator",
    "SobolShift",
    "check_sampler",
    "get_sampler",
    "make_robust_evaluator",
    "perturbations",
    "robustness_stats",
    "sobol_base",
]


def sobol_base(n: int, seed: int) -> np.ndarray:
    """Scrambled Sobol' points ``float[n, 14]`` in [0, 1) (numpy, outside jit)."""
    from scipy.stats import qmc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # n not a power of 2: balance warning
        return qmc.Sobol(d=N_VARS, scramble=True, rng=np.random.default_rng(seed)).random(n)


@dataclasses.dataclass(frozen=True)
class MonteCarlo:
    """Independent uniform draws (the seed, section 4.4)."""

    name: str = "mc"
    needs_base: bool = False

    def unit(self, key, m: int, n: int, base, dtype):
        """``float[m, n, 14]`` in [0, 1)."""
        return jax.random.uniform(key, (m, n, N_VARS), dtype)


@dataclasses.dataclass(frozen=True)
class SobolShift:
    """The scrambled Sobol' set ``base`` (:func:`sobol_base`) with an independent
    Cranley-Patterson random shift per row ``u = (base + s) mod 1`` (randomized QMC)."""

    name: str = "sobol"
    needs_base: bool = True

    def unit(self, key, m: int, n: int, base, dtype):
        if base is None:
            raise ValueError("sampler 'sobol' needs base=sobol_base(n, seed)")
        shift = jax.random.uniform(key, (m, 1, N_VARS), dtype)
        return jnp.mod(jnp.asarray(base, dtype)[None] + shift, 1.0)


@dataclasses.dataclass(frozen=True)
class LatinHypercube:
    """A Latin hypercube per row: a random permutation of the n strata per variable, jittered."""

    name: str = "lhs"
    needs_base: bool = False

    def unit(self, key, m: int, n: int, base, dtype):
        kp, ku = jax.random.split(key)
        perm_keys = jax.random.split(kp, m * N_VARS)
        strata = jax.vmap(lambda k: jax.random.permutation(k, n))(perm_keys)  # [m*14, n]
        strata = strata.reshape(m, N_VARS, n).transpose(0, 2, 1).astype(dtype)
        return (strata + jax.random.uniform(ku, (m, n, N_VARS), dtype)) / n


Sampler = MonteCarlo | SobolShift | LatinHypercube
#: The perturbation samplers by name (the one mapping from a name to a sampler object).
SAMPLERS: dict[str, Sampler] = {s.name: s for s in (MonteCarlo(), SobolShift(), LatinHypercube())}


def get_sampler(sampler: str | Sampler) -> Sampler:
    """The sampler object for a name in :data:`SAMPLERS` (or the object itself); InputError otherwise."""
    if not isinstance(sampler, str):
        return sampler
    try:
        return SAMPLERS[sampler]
    except KeyError:
        raise InputError(f"--sampler = {sampler!r}: valid values are {', '.join(SAMPLERS)}") from None


def check_sampler(sampler: str | Sampler, n: int) -> Sampler:
    """The one validation of a sampler name and sample count n (InputError naming the flag)."""
    s = get_sampler(sampler)
    if int(n) < 2:
        raise InputError(f"--mc-samples = {n}: valid range is [2, inf) (eq 18 divides by n - 1)")
    return s


def perturbations(
    key, pop: int, n: int, sampler: str | Sampler = "mc", *, crn: bool = False, base=None, dtype=jnp.float32
):
    """δ in [-1, 1]: ``float[pop, n, 14]`` (traceable). ``base`` is :func:`sobol_base` for ``sobol``.

    With ``crn`` all ``pop`` rows share one δ set."""
    s = get_sampler(sampler)
    u = s.unit(key, 1 if crn else pop, n, base, dtype)
    d = 2.0 * u - 1.0
    return jnp.broadcast_to(d, (pop, n, N_VARS))


@dataclasses.dataclass(eq=False)
class RobustEvaluator:
    """What :func:`make_robust_evaluator` returns: ``evaluate(X: float[pop, 14], key) -> Robustness``.

    Attributes:
        fn: the call itself (jitted, with the mesh's compile options).
        n_devices: devices of the mesh the trajectories are split over (1 on the native
            kernel, which splits them over threads).
        backend: ``"xla"`` or ``"native"``, what the call runs.
        traced: the same computation for a call inside another ``jax.jit`` trace (compile
            options belong to the outermost jit only), or None to use ``fn`` there too.
    """

    fn: Callable[[Any, Any], Robustness]
    n_devices: int
    traced: Callable[[Any, Any], Robustness] | None = None
    backend: str = "xla"

    def __call__(self, x, key) -> Robustness:
        if self.traced is not None and any(isinstance(a, Tracer) for a in (x, key)):
            return self.traced(x, key)
        return self.fn(x, key)


def make_robust_evaluator(
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    n: int = 50,
    sampler: str = "mc",
    crn: bool = False,
    sobol_seed: int = 0,
    solver=None,
    t_max: float = DEFAULT_T_MAX,
    devices=None,
    chunk: int = DEFAULT_CHUNK,
    dtype=jnp.float32,
    backend: str = "auto",
) -> RobustEvaluator:
    """A jitted ``(X: float[pop, 14], key) -> Robustness`` (a :class:`RobustEvaluator`, attribute ``n_devices``).

    The population and its ``pop × n`` perturbed designs go through one jitted
    call: ``pop × (1 + n)`` trajectories, through the native CPU kernel (``backend``
    ``"native"``, or the default ``"auto"`` on a single-process CPU host where it builds
    and supports the model and no ``devices`` are named;
    :func:`discus_jax.native.resolve_backend`) or sharded over the devices' mesh
    (``"xla"``: the accelerator and multi-host path, and the one ``jax.grad`` can
    differentiate; the native kernel is a callback without derivatives).

    Multi-host (after ``jax.distributed.initialize``): every process calls it with
    the same ``X`` and key; the trajectories are split over all hosts' devices and
    each process gets the whole, identical result as NumPy arrays, so the
    optimizer's other (local) steps stay in lockstep across processes.
    """
    smp = check_sampler(sampler, n)
    if aero is None:
        aero = default_aero()
    backend = chosen_backend(backend, aero, solver, dtype, devices, conditions)
    mesh = batch_mesh(devices)
    base = sobol_base(n, sobol_seed) if smp.needs_base else None
    half = jnp.asarray(MC_HALF_WIDTH, dtype)

    def evaluate_fn(x, key) -> Robustness:
        x = jnp.asarray(x, dtype)
        pop = x.shape[0]
        delta = perturbations(key, pop, n, smp, crn=crn, base=base, dtype=dtype)
        xp = x[:, None, :] + delta * half
        allx = jnp.concatenate([x[:, None, :], xp], axis=1).reshape(pop * (1 + n), N_VARS)
        fl = sharded_simulate(
            allx, conditions, aero, mesh=mesh, chunk=chunk, solver=solver, t_max=t_max, backend=backend
        )
        fl = jax.tree_util.tree_map(lambda a: a.reshape(pop, 1 + n), fl)
        return robustness_stats(
            fl.distance[:, 0], fl.landed[:, 0], fl.g1[:, 0], fl.distance[:, 1:], fl.landed[:, 1:], fl.in_sector[:, 1:]
        )

    if jax.process_count() == 1:
        return RobustEvaluator(
            jax.jit(evaluate_fn, compiler_options=compiler_options(mesh)),
            n_devices=1 if backend == "native" else mesh.devices.size,
            traced=jax.jit(evaluate_fn),
            backend=backend,
        )

    from jax.sharding import NamedSharding, PartitionSpec

    replicated = NamedSharding(mesh, PartitionSpec())
    global_eval = jax.jit(
        lambda x, kd: evaluate_fn(x, jax.random.wrap_key_data(kd)),
        in_shardings=(replicated, replicated),
        out_shardings=replicated,
        compiler_options=compiler_options(mesh),
    )

    def evaluate_multiprocess(x, key) -> Robustness:
        # Host inputs are identical on every process, hence valid as replicated global inputs.
        out = global_eval(np.asarray(x, dtype), np.asarray(jax.random.key_data(key)))
        return jax.tree_util.tree_map(lambda a: jnp.asarray(np.asarray(a.addressable_data(0))), out)

    return RobustEvaluator(evaluate_multiprocess, n_devices=mesh.devices.size)


def evaluate_batched(evaluate, X, key, batch: int) -> Robustness:
    """``evaluate`` (a :func:`make_robust_evaluator` result) on the rows of ``X`` (``float[m, 14]``) in
    batches of ``batch`` rows (one compiled shape; the last batch padded), batch ``b`` with key
    ``fold_in(key, b)``. Returns the :class:`Robustness` of the ``m`` rows as NumPy arrays."""
    X = np.asarray(X)
    m = len(X)
    if m == 0:
        raise ValueError("evaluate_batched: no rows")
    pad = (-m) % batch
    Xp = np.concatenate([X, np.repeat(X[:1], pad, axis=0)]) if pad else X
    parts = [
        jax.tree_util.tree_map(np.asarray, evaluate(Xp[b * batch : (b + 1) * batch], jax.random.fold_in(key, b)))
        for b in range(len(Xp) // batch)
    ]
    return jax.tree_util.tree_map(lambda *a: np.concatenate(a)[:m], *parts)
