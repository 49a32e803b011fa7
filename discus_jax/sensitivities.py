"""Per-variable sensitivity of the distance: gradient, one-at-a-time losses, variance shares.

For a design ``x`` (Table 1 units) with distance ``D(x)`` (eq 17; 0 if not landed) and
Table 1's MC half-widths ``h``:

* the gradient ``g_i = ∂D/∂x_i`` (on a CPU the native kernel's forward-mode tangents, else
  reverse mode through XLA's scan-loop flight; :func:`discus_jax.batch.gradient_backend`), reported
  in Table 1 units per variable, except mass per gram: m/deg, m/(rev/s), m/(kg m²),
  m/g, m/mm;
* the distance lost for an error of ``±h_i`` in variable i alone, simulated (not
  linearized): ``D(x) - D(x ± h_i e_i)``;
* each variable's first-order share of the variance of D under the MC perturbation
  (independent uniforms on ±h_i, variance σ_i² = h_i²/3)::

      Var D ≈ Σ_i g_i² σ_i²,   share_i = g_i² σ_i² / Σ_j g_j² σ_j²

  checked by sampling: the variance with variable i perturbed alone (m throws per
  variable) against ``g_i² σ_i²``, and the variance with all 14 perturbed at once
  (n throws) against the sum.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import aero as _aero
from . import defaults
from .batch import XLA, Auto, Backend, gradient_backend
from .robustness import fly, fly_designs
from .solvers import DEFAULT_SOLVER, Solver
from .throw import DEFAULT_T_MAX, Scan, default_aero, simulate
from .variables import MC_HALF_WIDTH, N_VARS, VARIABLES, Conditions

__all__ = [
    "DISPLAY_SCALE",
    "DISPLAY_UNITS",
    "Sensitivity",
    "distance_gradient",
    "linear_variance",
    "one_at_a_time_losses",
    "sampled_variance",
    "one_at_a_time_variance",
    "sensitivity",
]

#: Display unit of each gradient (distance per Table 1 unit; mass per gram).
DISPLAY_UNITS: tuple[str, ...] = tuple("m/g" if v.name == "mass" else f"m/({v.unit})" for v in VARIABLES)
#: Multiply a gradient in m per Table 1 unit by this for :data:`DISPLAY_UNITS`.
DISPLAY_SCALE = np.array([1e-3 if v.name == "mass" else 1.0 for v in VARIABLES])


class Sensitivity(NamedTuple):
    """Sensitivity of one design's distance (``float[14]`` per variable, Table 1 order).

    Attributes:
        distance: D(x) [m].
        gradient: ∂D/∂x_i [m per Table 1 unit] (× :data:`DISPLAY_SCALE` for :data:`DISPLAY_UNITS`).
        loss_minus, loss_plus: D(x) - D(x ∓ h_i e_i) [m], simulated.
        var_linear: g_i² h_i² / 3 [m²].
        var_oat, var_oat_se: sampled variance with variable i alone perturbed, and its standard error [m²].
        var_total, var_total_se: sampled variance with all 14 perturbed at once [m²].
        order: variables by ``var_linear``, largest first (``int[14]``).
        samples_oat, samples_total: throws per variable, and for the total.
    """

    distance: float
    gradient: np.ndarray
    loss_minus: np.ndarray
    loss_plus: np.ndarray
    var_linear: np.ndarray
    var_oat: np.ndarray
    var_oat_se: np.ndarray
    var_total: float
    var_total_se: float
    order: np.ndarray
    samples_oat: int
    samples_total: int

    @property
    def share_linear(self) -> np.ndarray:
        """``g_i² σ_i² / Σ_j g_j² σ_j²``."""
        return self.var_linear / np.sum(self.var_linear)

    @property
    def share_oat(self) -> np.ndarray:
        """Sampled one-at-a-time variances over the sampled total variance."""
        return self.var_oat / self.var_total


def distance_gradient(
    x,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
    backend: Backend = Auto(),
):
    """``(D, ∂D/∂x)`` at ``x: float[14]`` (Table 1 units; its dtype sets the precision).

    With a per-throw step rule (the default solver) the step is piecewise constant in
    x: the gradient is that of the flight at this throw's step. ``backend``
    (:func:`~discus_jax.batch.gradient_backend`): ``Auto()`` takes the native kernel's tangents
    where they cover the configuration, ``XLA()`` reverse mode through the scan loop.
    """
    x = jnp.asarray(x)
    aero = default_aero() if aero is None else aero
    chosen = gradient_backend(backend, aero, DEFAULT_SOLVER if solver is None else solver, x.dtype)

    def dist(v):
        if isinstance(chosen, XLA):
            fl = simulate(v, conditions, aero, solver=solver, t_max=t_max, loop=Scan())
        else:
            fl = jax.tree_util.tree_map(
                lambda a: a[0], chosen.flights(v[None], conditions, aero, solver=solver or DEFAULT_SOLVER, t_max=t_max)
            )
        return jnp.where(fl.landed, fl.distance, 0.0)

    v, g = jax.jit(jax.value_and_grad(dist))(x)
    return float(v), np.asarray(g)


def linear_variance(gradient, half_width=MC_HALF_WIDTH) -> np.ndarray:
    """``g_i² σ_i²`` with σ_i = h_i / √3 (uniform on ±h_i): ``float[14]`` [m²]."""
    return np.asarray(gradient) ** 2 * np.asarray(half_width) ** 2 / 3.0


def _distances(simulator: Callable, X) -> np.ndarray:
    fl = simulator(np.asarray(X))
    return np.where(np.asarray(fl.landed), np.asarray(fl.distance, float), 0.0)


def _var_se(d):
    """Sample variance along the last axis and its standard error ``sqrt((m4 - s⁴) / n)``."""
    n = d.shape[-1]
    c = d - d.mean(-1, keepdims=True)
    s2 = (c**2).sum(-1) / (n - 1)
    m4 = (c**4).mean(-1)
    return s2, np.sqrt(np.maximum(m4 - s2**2, 0.0) / n)


def _loss_designs(x, half_width=MC_HALF_WIDTH) -> np.ndarray:
    """``float[29, 14]``: x, then x - h_i e_i and x + h_i e_i for each variable."""
    x = np.asarray(x, float)
    eye = np.eye(N_VARS) * np.asarray(half_width)
    return np.concatenate([x[None], x - eye, x + eye])


def _losses(d):
    return float(d[0]), d[0] - d[1 : 1 + N_VARS], d[0] - d[1 + N_VARS :]


def one_at_a_time_losses(x, simulator: Callable, half_width=MC_HALF_WIDTH):
    """``(D(x), loss_minus, loss_plus)``: ``D(x) - D(x ∓ h_i e_i)`` for each variable alone.

    ``simulator``: ``X float[B, 14] -> Flight`` (:func:`discus_jax.batch.make_batch_simulator`).
    """
    return _losses(_distances(simulator, _loss_designs(x, half_width)))


def sampled_variance(x, simulator: Callable, key, n: int):
    """``(Var D, its standard error)`` over n throws with all 14 variables perturbed (uniform on
    Table 1's MC ranges; :func:`discus_jax.robustness.fly`)."""
    d = fly(np.asarray(x, float)[None], simulator, key, int(n)).distance[0, 1:]
    v, se = _var_se(d)
    return float(v), float(se)


def _oat_designs(x, key, m: int, half_width=MC_HALF_WIDTH) -> np.ndarray:
    """``float[14 m, 14]``: for each variable i, m designs with i alone uniform on ±h_i."""
    x = np.asarray(x, float)
    u = np.asarray(jax.random.uniform(key, (N_VARS, int(m)), jnp.float64, -1.0, 1.0))
    X = np.repeat(x[None, None], N_VARS, 0).repeat(int(m), 1)  # [14, m, 14]
    idx = np.arange(N_VARS)
    X[idx, :, idx] += u * np.asarray(half_width)[:, None]
    return X.reshape(-1, N_VARS)


def one_at_a_time_variance(x, simulator: Callable, key, m: int, half_width=MC_HALF_WIDTH):
    """``(var float[14], se float[14])``: variance of D with variable i alone uniform on ±h_i (m throws each)."""
    return _var_se(_distances(simulator, _oat_designs(x, key, m, half_width)).reshape(N_VARS, int(m)))


def sensitivity(
    x,
    simulator: Callable,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    key,
    n: int = defaults.FRESH_SAMPLES,
    m: int = defaults.OAT_SAMPLES,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
    backend: Backend = Auto(),
) -> Sensitivity:
    """All of :class:`Sensitivity` for ``x: float[14]`` (Table 1 units).

    The gradient flies with ``(solver, t_max)``; the sampled quantities with
    ``simulator`` (the same integrator, batched), the gradient on ``backend``
    (:func:`distance_gradient`). Throws: 1 + 28 + 14 m + n.
    """
    d0, g = distance_gradient(
        jnp.asarray(x, jnp.float64), conditions, aero, solver=solver, t_max=t_max, backend=backend
    )
    k_oat, k_tot = jax.random.split(key)
    # the throws of one_at_a_time_losses, one_at_a_time_variance and sampled_variance (the latter
    # through fly's own draws) in one call of the simulator: one compiled shape instead of three
    x = np.asarray(x, float)
    parts = [_loss_designs(x), _oat_designs(x, k_oat, m), fly_designs(x, simulator, k_tot, int(n))]
    d = np.split(_distances(simulator, np.concatenate(parts)), np.cumsum([len(p) for p in parts])[:-1])
    _, lm, lp = _losses(d[0])
    var_oat, var_oat_se = _var_se(d[1].reshape(N_VARS, int(m)))
    var_tot, var_tot_se = (float(v) for v in _var_se(d[2][1:]))
    vl = linear_variance(g)
    return Sensitivity(
        distance=d0,
        gradient=g,
        loss_minus=lm,
        loss_plus=lp,
        var_linear=vl,
        var_oat=var_oat,
        var_oat_se=var_oat_se,
        var_total=var_tot,
        var_total_se=var_tot_se,
        order=np.argsort(-vl),
        samples_oat=int(m),
        samples_total=int(n),
    )
