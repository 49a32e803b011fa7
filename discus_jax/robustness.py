r"""Evaluation under a thrower's errors: perturb, fly, take statistics (eq 18 and its companions).

For a candidate design ``x_c`` with distance ``FD_c`` and ``n`` perturbed designs
``x_i = x_c + δ_i ⊙ h`` (``h`` = Table 1 "Ranges for MC" half-widths, ``δ_i`` in
[-1, 1]^14)::

    F2 = sqrt( Σ_i (FD_i - FD_c)^2 / (n - 1) )                        (18)

the root-mean-square deviation of the perturbed distances from the candidate's *own*
distance (:func:`discus_jax.objectives.f2`). Beside it: the mean perturbed distance, the
foul fraction (perturbed throws outside the sector or not landed) and the **expected legal
distance** ``E[FD_i 1{g1_i > 0}]`` (a foul scores 0 m), each with a standard error.

The one path, in three composable pieces that every caller uses (the optimizer's jitted
evaluator, the fresh re-estimations, refine, sensitivity and the studies):

1. :func:`~discus_jax.samplers.perturbations` — ``δ: float[pop, n, 14]`` from a sampler object
   (:mod:`discus_jax.samplers`: ``MonteCarlo``, the seed's; ``SobolShift``, randomized QMC;
   ``LatinHypercube``), optionally common to all candidates (``crn``);
2. :func:`~discus_jax.samplers.perturbed_designs` and a batch of flights, read as :class:`Throws`
   (``[..., 1 + n]``: index 0 the nominal throw);
3. :func:`robustness_stats` — :class:`Robustness`, with standard errors by a method object:
   :class:`DeltaMethod` (analytic, the default) or :class:`Bootstrap` (resampling the n
   throws; also gives replicates of any statistic, for paired comparisons).

:func:`evaluate` composes them at host level around a batch simulator;
:func:`make_robust_evaluator` compiles them for a backend (the optimizer's call).

Delta-method standard errors, for ``n`` i.i.d. perturbations (conservative for Sobol' and
LHS): with ``s_i = (FD_i - FD_c)^2`` and ``S = Σ s_i / (n - 1) = F2^2``,
``Var S ≈ n Var(s) / (n - 1)^2``, so ``SE(F2) = sqrt(n Var(s)) / (2 (n - 1) F2)``; the mean
perturbed distance and the expected legal distance ``sd / √n``; the foul fraction
``sqrt(p (1 - p) / n)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float

from . import aero as _aero
from .batch import Auto, Backend
from .defaults import BATCH_DTYPE, MC_SAMPLES
from .objectives import f2 as _f2
from .samplers import (
    SAMPLERS,
    LatinHypercube,
    MonteCarlo,
    Sampler,
    SobolShift,
    check_samples,
    perturbations,
    perturbed_designs,
    sampler_from_name,
    sobol_base,
)
from .solvers import DEFAULT_SOLVER
from .throw import DEFAULT_T_MAX, default_aero
from .variables import N_VARS, Conditions

__all__ = [
    "SAMPLERS",
    "Bootstrap",
    "DeltaMethod",
    "LatinHypercube",
    "MonteCarlo",
    "RobustEvaluator",
    "Robustness",
    "Sampler",
    "SobolShift",
    "Throws",
    "check_samples",
    "evaluate",
    "evaluate_batched",
    "f2_control_variate",
    "fly",
    "fly_designs",
    "make_robust_evaluator",
    "perturbations",
    "perturbed_designs",
    "pool_robustness",
    "robustness_stats",
    "sampler_from_name",
    "sobol_base",
]

# ----------------------------------------------------------------------------- throws and statistics


class Throws(NamedTuple):
    """The scores of candidates' throws, ``[..., 1 + n]``: index 0 the nominal throw, 1..n perturbed.

    Attributes:
        distance: ``D``, the distance [m] (eq 17), 0 for a throw that does not land.
        legal: ``L = D 1{g1 > 0}`` (eq 19): a foul scores 0 m; with ``tau`` its smoothing
            ``D S(g1 / τ)`` (S the logistic function), for gradients.
        landed: the throw landed.
        g1: the sector margin (eqs 19-20) [m].
    """

    distance: Array
    legal: Array
    landed: Array
    g1: Array

    @classmethod
    def of(cls, flight, tau: float | None = None, xp=jnp) -> Throws:
        """From a :class:`~discus_jax.flight.Flight` (any leading shape)."""
        d = xp.where(flight.landed, flight.distance, 0.0)
        if tau is None:
            legal = xp.where(flight.g1 > 0, d, 0.0)
        else:
            legal = d * jax.nn.sigmoid(flight.g1 / tau)
        return cls(d, legal, flight.landed, flight.g1)

    @property
    def n(self) -> int:
        return self.distance.shape[-1] - 1


class Robustness(NamedTuple):
    """Per-candidate robustness results (``float[pop]`` each).

    Attributes:
        distance: nominal distance FD_c [m] (NaN if it does not land).
        f2: eq (18) [m].
        mean_distance: mean of the n perturbed distances [m] (0 for one not landed).
        foul_fraction: share of perturbed throws outside the sector or not landed.
        g1: nominal sector margin (eqs 19-20) [m]; > 0 inside.
        landed: nominal throw landed (``bool[pop]``).
        f2_se, mean_distance_se, foul_fraction_se: standard errors of the three statistics.
        n: perturbed throws behind the statistics.
        expected_legal: mean legal distance of the perturbed throws [m] (a foul scores 0 m).
        expected_legal_se: its standard error.
    """

    distance: Float[Array, " pop"]
    f2: Float[Array, " pop"]
    mean_distance: Float[Array, " pop"]
    foul_fraction: Float[Array, " pop"]
    g1: Float[Array, " pop"]
    landed: Bool[Array, " pop"]
    f2_se: Float[Array, " pop"]
    mean_distance_se: Float[Array, " pop"]
    foul_fraction_se: Float[Array, " pop"]
    n: Float[Array, " pop"]
    expected_legal: Float[Array, " pop"]
    expected_legal_se: Float[Array, " pop"]


#: The statistics with a standard error, and the name of that error's field.
ESTIMATES = {"f2": "f2_se", "mean_distance": "mean_distance_se", "foul_fraction": "foul_fraction_se"} | {
    "expected_legal": "expected_legal_se"
}


def _point(t: Throws) -> dict:
    """The point estimates of :class:`Robustness` from :class:`Throws` (traceable)."""
    fd, fc = t.distance[..., 1:], t.distance[..., 0]
    foul = jnp.mean((~((t.g1[..., 1:] > 0) & t.landed[..., 1:])).astype(fd.dtype), axis=-1)
    return {
        "f2": _f2(fc, fd),
        "mean_distance": jnp.mean(fd, axis=-1),
        "foul_fraction": foul,
        "expected_legal": jnp.mean(t.legal[..., 1:], axis=-1),
    }


@dataclasses.dataclass(frozen=True)
class DeltaMethod:
    """Analytic standard errors for i.i.d. perturbations (module docstring)."""

    def standard_errors(self, t: Throws, point: dict) -> dict:
        n = t.n
        fd, fc = t.distance[..., 1:], t.distance[..., 0]
        s = (fd - fc[..., None]) ** 2
        f2, foul = point["f2"], point["foul_fraction"]
        var_s = jnp.var(s, axis=-1, ddof=1)
        return {
            "f2_se": jnp.where(f2 > 0, jnp.sqrt(n * var_s) / (2.0 * (n - 1) * jnp.where(f2 > 0, f2, 1.0)), 0.0),
            "mean_distance_se": jnp.std(fd, axis=-1, ddof=1) / jnp.sqrt(n),
            "foul_fraction_se": jnp.sqrt(foul * (1.0 - foul) / n),
            "expected_legal_se": jnp.std(t.legal[..., 1:], axis=-1, ddof=1) / jnp.sqrt(n),
        }


@dataclasses.dataclass(frozen=True)
class Bootstrap:
    """Standard errors as the spread of ``n_boot`` resamples (with replacement) of the n perturbed
    throws; the same resamples for every candidate (``seed``), so differences between candidates
    evaluated on common perturbations are paired (:meth:`replicates`)."""

    n_boot: int = 1000
    seed: int = 0

    def indices(self, n: int) -> np.ndarray:
        """``int[n_boot, n]``: the resampled perturbed throws (1-based positions in :class:`Throws`)."""
        return 1 + np.random.default_rng(self.seed).integers(0, n, size=(self.n_boot, n))

    def replicates(self, statistic: Callable[[Throws], Any], t: Throws, batch_size: int = 16):
        """``statistic`` of every resample of ``t`` (the nominal throw kept at index 0): a pytree with
        a leading ``n_boot`` axis, computed ``batch_size`` resamples at a time."""
        idx = jnp.asarray(self.indices(t.n))
        full = jnp.concatenate([jnp.zeros((self.n_boot, 1), idx.dtype), idx], axis=1)

        def one(ix):
            return statistic(jax.tree_util.tree_map(lambda a: jnp.take(a, ix, axis=-1), t))

        return jax.lax.map(one, full, batch_size=batch_size)

    def standard_errors(self, t: Throws, point: dict) -> dict:
        reps = self.replicates(_point, t)
        return {ESTIMATES[k]: jnp.std(v, axis=0, ddof=1) for k, v in reps.items()}


StandardErrors = DeltaMethod | Bootstrap


def robustness_stats(t: Throws, se: StandardErrors = DeltaMethod(), *, nominal_distance=None) -> Robustness:
    """Eq (18), its companions and their standard errors (``se``) from :class:`Throws` ``[pop, 1 + n]``.

    A perturbed throw that does not land counts as distance 0 in eq (18) and as a foul.
    ``nominal_distance`` (default: the flights' own, NaN where not landed) is reported as
    :attr:`Robustness.distance`."""
    point = _point(t)
    errors = se.standard_errors(t, point)
    nominal = jnp.where(t.landed[..., 0], t.distance[..., 0], jnp.nan) if nominal_distance is None else nominal_distance
    return Robustness(
        distance=nominal,
        g1=t.g1[..., 0],
        landed=t.landed[..., 0],
        n=jnp.full(point["f2"].shape, t.n, point["f2"].dtype),
        **point,
        **errors,
    )


def pool_robustness(a: Robustness, b: Robustness) -> Robustness:
    """The statistics of the union of the perturbation sets behind ``a`` and ``b`` (same candidates).

    With sample counts ``n_a, n_b`` and ``n = n_a + n_b``: ``F2^2 = ((n_a - 1) F2_a^2 + (n_b - 1) F2_b^2) / (n - 1)``
    (eq 18 over the union); the means and the foul fraction are count-weighted. The standard errors
    are combined as for independent estimates of one quantity weighted by their counts,
    ``SE = sqrt(w_a^2 SE_a^2 + w_b^2 SE_b^2)`` with ``w = n_x / n``. The nominal fields come from ``b``.
    """
    n = a.n + b.n
    wa, wb = a.n / n, b.n / n
    f2 = jnp.sqrt(((a.n - 1) * a.f2**2 + (b.n - 1) * b.f2**2) / (n - 1))

    def comb(sa, sb):
        return jnp.sqrt((wa * sa) ** 2 + (wb * sb) ** 2)

    return b._replace(
        f2=f2,
        mean_distance=wa * a.mean_distance + wb * b.mean_distance,
        foul_fraction=wa * a.foul_fraction + wb * b.foul_fraction,
        expected_legal=wa * a.expected_legal + wb * b.expected_legal,
        f2_se=comb(a.f2_se, b.f2_se),
        mean_distance_se=comb(a.mean_distance_se, b.mean_distance_se),
        foul_fraction_se=comb(a.foul_fraction_se, b.foul_fraction_se),
        expected_legal_se=comb(a.expected_legal_se, b.expected_legal_se),
        n=n,
    )


def f2_control_variate(t: Throws, delta, gradient, half_width=None):
    r"""Eq (18)'s F2 with a first-order control variate, and its standard error (``float[pop]`` each).

    With the perturbations ``Δ_i = δ_i ⊙ h`` (``delta: float[pop, n, 14]``, δ in [-1, 1]; any
    sampler whose every point is uniform on the box: :class:`MonteCarlo`, :class:`SobolShift`,
    :class:`LatinHypercube`) and ``gradient: float[pop, 14]`` the candidate's ``∂D/∂x`` (Table 1
    units, e.g. :func:`discus_jax.sensitivities.distance_gradient`), the linearized loss
    ``c_i = (g · Δ_i)^2`` has the known mean ``E[c] = Σ_k g_k^2 h_k^2 / 3`` (independent uniform
    components: ``E[Δ_k^2] = h_k^2 / 3``, ``E[Δ_j Δ_k] = 0``), so with ``s_i = (FD_i - FD_c)^2``::

        S_cv = (Σ_i (s_i - c_i) + n E[c]) / (n - 1)

    has the expectation of eq (18)'s ``S = Σ_i s_i / (n - 1)`` whatever ``g`` is (unbiased; an
    inexact gradient only costs variance), and ``F2 = sqrt(max(S_cv, 0))``. Standard error:
    ``SE(S_cv) = sqrt(n Var(s - c)) / (n - 1)``, ``SE(F2) = SE(S_cv) / (2 F2)``.

    It pays only where the distance is close to linear over Table 1's MC box; at Table 2's
    design the distance is strongly nonlinear in the five release angles over ±5° and it
    removes a fraction of the variance only (``experiments/f2_estimators.py``, its table in
    ``experiments/results/f2_estimators/summary.md``).
    """
    from .variables import MC_HALF_WIDTH

    h = jnp.asarray(MC_HALF_WIDTH if half_width is None else half_width, jnp.result_type(float))
    fd, fc = jnp.asarray(t.distance[..., 1:]), jnp.asarray(t.distance[..., 0])
    n = fd.shape[-1]
    g = jnp.asarray(gradient)
    s = (fd - fc[..., None]) ** 2
    c = jnp.einsum("...ik,...k->...i", jnp.asarray(delta) * h, g) ** 2
    ec = jnp.sum(g**2 * h**2, axis=-1) / 3.0
    sc = (jnp.sum(s - c, axis=-1) + n * ec) / (n - 1)
    f2 = jnp.sqrt(jnp.maximum(sc, 0.0))
    se_s = jnp.sqrt(n * jnp.var(s - c, axis=-1, ddof=1)) / (n - 1)
    return f2, jnp.where(f2 > 0, se_s / (2.0 * jnp.where(f2 > 0, f2, 1.0)), 0.0)


# ----------------------------------------------------------------------------- host level


def fly_designs(X, simulator: Callable, key, n: int, *, sampler: Sampler = MonteCarlo(), crn: bool = False):
    """The designs :func:`fly` flies: ``float[pop (1 + n), 14]`` (NumPy), each candidate of ``X: float[pop, 14]``
    followed by its ``n`` perturbed designs, δ drawn in the simulator's precision."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    dtype = getattr(simulator, "dtype", np.dtype(BATCH_DTYPE))
    delta = np.asarray(perturbations(key, X.shape[0], int(n), sampler, crn=crn, dtype=dtype), float)
    return perturbed_designs(X, delta, np).reshape(-1, N_VARS)


def fly(X, simulator: Callable, key, n: int, *, sampler: Sampler = MonteCarlo(), crn: bool = False, tau=None):
    """:class:`Throws` ``[pop, 1 + n]`` (NumPy) of designs ``X: float[pop, 14]`` and ``n`` perturbations
    of each, flown by ``simulator`` (``X float[B, 14] -> Flight``, e.g.
    :func:`~discus_jax.batch.make_batch_simulator`), δ drawn in the simulator's precision."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    pop = X.shape[0]
    n = check_samples(n)
    allx = fly_designs(X, simulator, key, n, sampler=sampler, crn=crn)
    fl = simulator(allx)
    fl = jax.tree_util.tree_map(lambda a: np.asarray(a).reshape(pop, 1 + n), fl._replace(trajectory=None))
    return Throws.of(fl._replace(distance=fl.distance.astype(float), g1=fl.g1.astype(float)), tau, np)


def evaluate(
    X,
    simulator: Callable,
    key,
    n: int,
    *,
    sampler: Sampler = MonteCarlo(),
    crn: bool = False,
    se: StandardErrors = DeltaMethod(),
) -> Robustness:
    """:class:`Robustness` (NumPy) of designs ``X: float[pop, 14]`` (Table 1 units) on ``n`` perturbed
    throws each: :func:`fly`, then :func:`robustness_stats` with ``se``."""
    t = fly(X, simulator, key, n, sampler=sampler, crn=crn)
    rob = robustness_stats(jax.tree_util.tree_map(jnp.asarray, t), se)
    return jax.tree_util.tree_map(np.asarray, rob)


# ----------------------------------------------------------------------------- compiled (the optimizer's)


@dataclasses.dataclass(eq=False)
class RobustEvaluator:
    """What :func:`make_robust_evaluator` returns: ``evaluate(X: float[pop, 14], key) -> Robustness``.

    Attributes:
        fn: the compiled call (:meth:`discus_jax.batch.Backend.compile`).
        backend: the resolved backend it runs on.
        n: perturbed throws per candidate.
    """

    fn: Callable[[Any, Any], Robustness]
    backend: Backend
    n: int

    @property
    def n_devices(self) -> int:
        return self.backend.n_devices

    def __call__(self, x, key) -> Robustness:
        return self.fn(x, key)


def evaluate_batched(evaluate: Callable, X, key, batch: int) -> Robustness:
    """A robust evaluator (``(X, key) -> Robustness``, e.g. :func:`make_robust_evaluator`'s) on the rows
    of ``X: float[m, 14]`` in calls of ``batch`` rows (one compiled shape; the last padded), call
    ``b`` with key ``fold_in(key, b)``; NumPy arrays of the ``m`` rows."""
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


def make_robust_evaluator(
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    n: int = MC_SAMPLES,
    sampler: Sampler = MonteCarlo(),
    crn: bool = False,
    solver=None,
    t_max: float = DEFAULT_T_MAX,
    dtype=BATCH_DTYPE,
    backend: Backend = Auto(),
) -> RobustEvaluator:
    """A compiled ``(X: float[pop, 14], key) -> Robustness``: the population and its ``pop × n``
    perturbed designs in one call, ``pop × (1 + n)`` trajectories on ``backend`` (default
    :class:`~discus_jax.batch.Auto`; ``XLA()`` is the accelerator and multi-host path and the one
    ``jax.grad`` differentiates), statistics by :func:`robustness_stats` (delta method).

    Multi-host (after ``jax.distributed.initialize``, :class:`~discus_jax.batch.XLA`): every
    process calls it with the same ``X`` and key and gets the whole, identical result as NumPy
    arrays, so the optimizer's other (local) steps stay in lockstep across processes.
    """
    n = check_samples(n)
    if aero is None:
        aero = default_aero()
    solver = (DEFAULT_SOLVER if solver is None else solver).check()
    dtype = np.dtype(dtype)
    chosen = backend.resolve(aero, solver, dtype, conditions)

    def evaluate_fn(x, key) -> Robustness:
        x = jnp.asarray(x, dtype)
        pop = x.shape[0]
        delta = perturbations(key, pop, n, sampler, crn=crn, dtype=dtype)
        allx = perturbed_designs(x, delta).reshape(pop * (1 + n), N_VARS)
        fl = chosen.flights(allx, conditions, aero, solver=solver, t_max=t_max)
        fl = jax.tree_util.tree_map(lambda a: a.reshape(pop, 1 + n), fl)
        return robustness_stats(Throws.of(fl), nominal_distance=fl.distance[:, 0])

    return RobustEvaluator(chosen.compile(evaluate_fn), backend=chosen, n=n)
