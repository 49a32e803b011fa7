"""Out-of-sample estimates of refined designs and polished fronts, on the one evaluation path.

The designs fly on fresh perturbations from a key independent of the SAA key
(:func:`~discus_jax.refinement.loop.refine_keys`), at the package's default step, with the
hard sector indicator ``1[g1 > 0]`` (:func:`discus_jax.robustness.fly`, common perturbations
for every design); the statistics are :func:`discus_jax.robustness.robustness_stats` with
:class:`~discus_jax.robustness.Bootstrap` standard errors, and the gains over the first design
are paired (the same resamples of the same throws).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import pareto
from ..objectives import HV_REF
from ..objectives import f2 as _f2
from ..robustness import Bootstrap, Throws, fly, robustness_stats
from ..variables import N_VARS
from .objectives import Objective

__all__ = ["Estimate", "FreshEvaluation", "FrontEvaluation", "fresh_evaluation", "fresh_front_evaluation"]


class Estimate(NamedTuple):
    """An out-of-sample estimate with its bootstrap standard error (``se``)."""

    value: float
    se: float


class FreshEvaluation(NamedTuple):
    """Fresh-sample estimates for k designs on the same n perturbed throws.

    Attributes:
        n: perturbed throws per design.
        objective: ``Estimate`` per design (the objective, hard sector indicator).
        gain: ``Estimate`` per design of ``objective[0] - objective[j]`` (paired; > 0 is better).
        stats: per design, ``{name: Estimate}`` of ``distance`` (nominal), ``in_sector`` (nominal,
            0/1), ``mean_distance``, ``f2`` (eq 18), ``expected_legal``, ``foul_fraction``.
        trajectories: k (1 + n).
    """

    n: int
    objective: list
    gain: list
    stats: list
    trajectories: int


def _throws(X, simulator, key, n):
    return jax.tree_util.tree_map(jnp.asarray, fly(X, simulator, key, n, crn=True))


def fresh_evaluation(
    objective: Objective,
    xs,
    simulator: Callable,
    key,
    n: int = 2000,
    *,
    n_boot: int = 1000,
    boot_seed: int = 0,
) -> FreshEvaluation:
    """Estimate ``objective`` at the designs ``xs: float[k, 14]`` on n fresh perturbed throws each.

    ``simulator``: ``X float[B, 14] -> Flight`` (e.g. :func:`discus_jax.batch.make_batch_simulator`
    at the package's default step). The same δ (from ``key``) for every design, so the gain over
    ``xs[0]`` is a paired estimate; standard errors by bootstrap over the n throws
    (``n_boot`` resamples, :class:`~discus_jax.robustness.Bootstrap`).
    """
    t = _throws(xs, simulator, key, n)
    k = t.distance.shape[0]
    boot = Bootstrap(n_boot=int(n_boot), seed=int(boot_seed))
    rob = jax.tree_util.tree_map(np.asarray, robustness_stats(t, boot))
    value = np.asarray(objective.value(t))
    reps = np.broadcast_to(np.asarray(boot.replicates(objective.value, t)), (boot.n_boot, k))
    out_obj = [Estimate(float(value[j]), float(np.std(reps[:, j], ddof=1))) for j in range(k)]
    gain = [Estimate(float(value[0] - value[j]), float(np.std(reps[:, 0] - reps[:, j], ddof=1))) for j in range(k)]
    dc, lc = np.asarray(t.distance[:, 0]), np.asarray(t.legal[:, 0])
    stats = [
        {
            "distance": Estimate(float(dc[j]), 0.0),
            "in_sector": Estimate(float(lc[j] > 0), 0.0),
            "mean_distance": Estimate(float(rob.mean_distance[j]), float(rob.mean_distance_se[j])),
            "f2": Estimate(float(rob.f2[j]), float(rob.f2_se[j])),
            "expected_legal": Estimate(float(rob.expected_legal[j]), float(rob.expected_legal_se[j])),
            "foul_fraction": Estimate(float(rob.foul_fraction[j]), float(rob.foul_fraction_se[j])),
        }
        for j in range(k)
    ]
    return FreshEvaluation(n=int(n), objective=out_obj, gain=gain, stats=stats, trajectories=k * (1 + int(n)))


class FrontEvaluation(NamedTuple):
    """Fresh-sample estimates for fronts of k members each, on the same n perturbed throws.

    Attributes:
        n: perturbed throws per design.
        distance: ``float[m, k]`` nominal distance [m] (0 if not landed) per front (m fronts).
        f2: ``float[m, k]`` F2 (eq 18) on the fresh throws [m].
        feasible: ``bool[m, k]`` nominal throw landed in the sector (g1 > 0).
        hypervolume: ``Estimate`` per front, of ``(-distance, F2)`` of its feasible members,
            reference :data:`~discus_jax.objectives.HV_REF`; bootstrap SE over the throws.
        gain: ``Estimate`` per front of ``hypervolume[j] - hypervolume[0]`` (paired).
        union: ``Estimate`` of the hypervolume of all fronts together.
        trajectories: m k (1 + n).
    """

    n: int
    distance: np.ndarray
    f2: np.ndarray
    feasible: np.ndarray
    hypervolume: list
    gain: list
    union: Estimate
    trajectories: int


def _hypervolumes(t: Throws, m: int, k: int):
    """``(per front float[m], of the union)`` of the fronts' feasible members' ``(-distance, F2)``."""
    dc = t.distance[:, 0].reshape(m, k)
    f2 = _f2(t.distance[:, 0], t.distance[:, 1:]).reshape(m, k)
    ok = (t.landed[:, 0] & (t.g1[:, 0] > 0)).reshape(m, k)
    F = jnp.where(ok[..., None], jnp.stack([-dc, f2], -1), jnp.nan)
    ref = jnp.asarray(HV_REF, F.dtype)
    return jax.vmap(lambda Fj: pareto.hypervolume_2d(Fj, ref))(F), pareto.hypervolume_2d(F.reshape(-1, 2), ref)


def fresh_front_evaluation(
    fronts, simulator: Callable, key, n: int = 2000, *, n_boot: int = 200, boot_seed: int = 0
) -> FrontEvaluation:
    """Hypervolumes of fronts ``fronts: float[m, k, 14]`` on n fresh perturbed throws (the same δ for all).

    ``key`` must be independent of any key the fronts were selected or refined on
    (:func:`~discus_jax.refinement.loop.refine_keys`' second key). Standard errors by bootstrap
    over the n throws.
    """
    fronts = np.asarray(fronts, dtype=float)
    m, k = fronts.shape[:2]
    t = _throws(fronts.reshape(m * k, N_VARS), simulator, key, n)
    boot = Bootstrap(n_boot=int(n_boot), seed=int(boot_seed))
    hvs, hv_all = (np.asarray(v) for v in _hypervolumes(t, m, k))
    b_hv, b_all = (np.asarray(v) for v in boot.replicates(lambda tt: _hypervolumes(tt, m, k), t))
    dc = np.asarray(t.distance[:, 0]).reshape(m, k)
    return FrontEvaluation(
        n=int(n),
        distance=dc,
        f2=np.asarray(_f2(t.distance[:, 0], t.distance[:, 1:])).reshape(m, k),
        feasible=np.asarray(t.landed[:, 0] & (t.g1[:, 0] > 0)).reshape(m, k),
        hypervolume=[Estimate(float(hvs[j]), float(np.std(b_hv[:, j], ddof=1))) for j in range(m)],
        gain=[Estimate(float(hvs[j] - hvs[0]), float(np.std(b_hv[:, j] - b_hv[:, 0], ddof=1))) for j in range(m)],
        union=Estimate(float(hv_all), float(np.std(b_all, ddof=1))),
        trajectories=m * k * (1 + int(n)),
    )
