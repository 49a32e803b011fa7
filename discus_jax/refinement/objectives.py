"""What a refinement minimizes: sample-average approximations (SAA) of robust objectives.

Each objective is deterministic on one fixed set of perturbations ``δ_1..δ_n`` in [-1, 1]^14
(common random numbers, drawn as :func:`discus_jax.robustness.perturbations` draws them),
``x_i = x + δ_i ⊙ h`` with ``h`` Table 1's MC half-widths, ``D`` the distance (eq 17; 0 if not
landed) and the *legal distance* ``L = D · 1[g1 > 0]`` (eq 19), smoothed for the gradient to
``L_τ = D · S(g1 / τ)`` (S the logistic function; :class:`~discus_jax.robustness.Throws`):

* :class:`Distance`: ``J = -L_τ(x)`` (the nominal throw inside the sector);
* :class:`ExpectedLegal`: ``J = -(1/n) Σ_i L_τ(x_i)``, the mean legal distance of the
  thrower's imperfect throws;
* :class:`Robust`: ``J = -(1/n) Σ_i D(x_i) + λ F2 + (D(x) - L_τ(x))``, with F2 eq (18) about the
  candidate's own distance; the last term is the nominal sector constraint (g1 > 0) as the
  distance it would lose;
* :class:`Chebyshev`: ``J = max(w f1, (1 - w) f2) + 0.01 (f1 + f2)`` with
  ``f1 = (-L⁺(x) - I1) / S1``, ``f2 = (F2 - I2) / S2`` (the optimizer's normalization,
  :func:`discus_jax.objectives.chebyshev`) and the one-sided legal distance
  ``L⁺ = min(D, 2 L_τ) = D min(1, 2 S(g1 / τ))``, equal to D inside the sector (a front member
  on the sector line, where the GA puts the longest ones, is not pushed inward) and smoothly
  falling to 0 outside: one front member's own trade-off, used by the front polish.

Each takes :class:`~discus_jax.robustness.Throws` ``[..., 1 + n]`` (index 0 the nominal throw):
the same objects value an SAA while refining and fresh throws out of sample (hard indicator).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from .. import aero as _aero
from ..batch import XLA, Backend
from ..objectives import CHEB_IDEAL, CHEB_SCALE, chebyshev
from ..objectives import f2 as _f2
from ..robustness import Throws, perturbed_designs
from ..solvers import InertialLawsonRK4
from ..throw import Scan, simulate
from ..variables import Conditions

__all__ = [
    "Chebyshev",
    "Distance",
    "ExpectedLegal",
    "Objective",
    "Robust",
    "chebyshev_weight",
    "make_saa_objective",
    "saa_throws",
]


@dataclasses.dataclass(frozen=True)
class Distance:
    """``J = -L(x)``: the nominal distance, inside the sector. Uses no perturbed throws."""

    name: str = "distance"
    uses_samples: bool = False

    def value(self, t: Throws):
        return -t.legal[..., 0]


@dataclasses.dataclass(frozen=True)
class ExpectedLegal:
    """``J = -(1/n) Σ_i L(x_i)``: minus the expected legal distance of the perturbed throws."""

    name: str = "expected-legal"
    uses_samples: bool = True

    def value(self, t: Throws):
        return -jnp.mean(t.legal[..., 1:], axis=-1)


@dataclasses.dataclass(frozen=True)
class Robust:
    """``J = -(1/n) Σ_i D(x_i) + λ F2 + (D(x) - L(x))``, F2 eq (18) about the candidate."""

    lam: float = 1.0
    name: str = "robust"
    uses_samples: bool = True

    def value(self, t: Throws):
        dc, lc, di = t.distance[..., 0], t.legal[..., 0], t.distance[..., 1:]
        return -jnp.mean(di, axis=-1) + self.lam * _f2(dc, di) + (dc - lc)


@dataclasses.dataclass(frozen=True)
class Chebyshev:
    """``J = max(w f1, (1 - w) f2) + 0.01 (f1 + f2)`` on the normalized ``(-L⁺(x), F2)``.

    ``w`` (0 < w < 1) weighs distance against robustness; the sector constraint is in
    ``L⁺ = min(D, 2 L)``, the one-sided nominal legal distance (``L`` smoothed while refining,
    hard out of sample). ``w`` may be an array broadcasting against the designs.
    """

    w: float = 0.5
    name: str = "chebyshev"
    uses_samples: bool = True

    def value(self, t: Throws):
        dc, lc, di = t.distance[..., 0], t.legal[..., 0], t.distance[..., 1:]
        F = jnp.stack(jnp.broadcast_arrays(-jnp.minimum(dc, 2.0 * lc), _f2(dc, di)), axis=-1)
        return chebyshev(F, jnp.zeros(F.shape[:-1], F.dtype), self.w)


Objective = Distance | ExpectedLegal | Robust | Chebyshev


def chebyshev_weight(distance, f2):
    """The Chebyshev weight that puts a point ``(distance, F2)`` [m] on its kink ``w f1 = (1 - w) f2``:

    ``w = f2 / (f1 + f2)`` with ``f1 = (-distance - I1) / S1``, ``f2 = (F2 - I2) / S2``
    (:class:`Chebyshev`'s normalization), clipped to [0.02, 0.98]. Minimizing that member's
    :class:`Chebyshev` moves it toward the ideal point along its own ray, which is what the
    hypervolume rewards.
    """
    f1 = (-np.asarray(distance, float) - CHEB_IDEAL[0]) / CHEB_SCALE[0]
    f2n = (np.asarray(f2, float) - CHEB_IDEAL[1]) / CHEB_SCALE[1]
    w = np.where(f1 + f2n > 0, f2n / np.where(f1 + f2n > 0, f1 + f2n, 1.0), 0.5)
    return np.clip(w, 0.02, 0.98)


def saa_throws(
    x,
    delta,
    conditions: Conditions,
    aero: _aero.AeroModel,
    *,
    tau: float,
    dt: float,
    t_max: float,
    samples: bool = True,
    backend: Backend | None = None,
) -> Throws:
    """Traceable and differentiable (``jax.grad``): the :class:`~discus_jax.robustness.Throws` ``[1 + n]``
    of ``x: float[14]`` and its SAA set ``delta: float[n, 14]`` (``[1]``, the nominal throw only, without
    ``samples``), flown at the fixed step ``dt`` (inertial formulation) with the sector indicator smoothed
    over ``tau`` [m]. ``backend``: None or :class:`~discus_jax.batch.XLA` flies the throws in XLA
    (``vmap`` of :func:`~discus_jax.throw.simulate`, :class:`~discus_jax.throw.Scan` loop: the reference,
    reverse mode through the steps); a resolved :class:`~discus_jax.batch.Native` in the native kernel,
    differentiated by its forward-mode tangents (:func:`discus_jax.batch.gradient_backend` picks it)."""
    x = jnp.asarray(x, delta.dtype)
    xs = perturbed_designs(x[None], delta[None])[0] if samples else x[None]
    solver = InertialLawsonRK4(step=dt)
    if backend is None or isinstance(backend, XLA):
        fl = jax.vmap(lambda xi: simulate(xi, conditions, aero, solver=solver, t_max=t_max, loop=Scan()))(xs)
    else:
        fl = backend.flights(xs, conditions, aero, solver=solver, t_max=t_max)
    return Throws.of(fl, tau)


def make_saa_objective(
    objective: Objective,
    delta,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    tau: float,
    dt: float,
    t_max: float,
    backend: Backend | None = None,
) -> Callable:
    """``J(x: float[14]) -> (J, aux)``: ``objective``'s SAA on the fixed set ``delta: float[n, 14]``
    (:func:`saa_throws`, flown on ``backend``). ``aux``: nominal distance and g1 [m], and counts of the perturbed throws
    outside the sector and of the throws not landed."""
    if aero is None:
        aero = _aero.default_model()
    delta = jnp.asarray(delta)

    def J(x):
        t = saa_throws(
            x, delta, conditions, aero, tau=tau, dt=dt, t_max=t_max, samples=objective.uses_samples, backend=backend
        )
        aux = {
            "distance": t.distance[0],
            "g1": t.g1[0],
            "fouls": jnp.sum(~(t.landed[1:] & (t.g1[1:] > 0))),
            "not_landed": jnp.sum(~t.landed),
        }
        return objective.value(t), aux

    return J
