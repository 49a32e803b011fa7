# ruff: noqa: F722  (jaxtyping shape strings are not Python expressions)
r"""The objectives of the robust design problem (seed section 4) and the rules built on them.

Over the 14 variables of Table 1's GA box:

    minimize F1 = -FD_c                                               (17)
    minimize F2 = sqrt( Σ_i (FD_i - FD_c)^2 / (n - 1) )               (18)
    subject to g1 > 0 (the nominal throw lands inside the sector)     (19-20)

``FD_c`` is the candidate's nominal distance, ``FD_i`` the distances of its ``n``
perturbed designs (a perturbed throw that does not land counts as distance 0 in
(18) and as a foul). Constraints enter as a violation ``cv = max(0, -g1)`` [m]
(:data:`NOT_LANDED_VIOLATION` when the nominal throw does not land) and constrained
domination (feasible beats infeasible; among infeasible the smaller violation wins).

The statistics themselves (:class:`~discus_jax.robustness.Robustness`, with standard errors)
are taken by :mod:`discus_jax.robustness`; eq (18)'s formula is :func:`f2`, the one
definition every estimate uses.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Bool, Float

from . import pareto

__all__ = [
    "CHEB_IDEAL",
    "CHEB_SCALE",
    "HV_REF",
    "NOT_LANDED_VIOLATION",
    "chebyshev",
    "constraint_violation",
    "distance_objective",
    "f2",
    "flight_objectives",
    "objectives",
    "sweet_spot_index",
]

#: Violation assigned to a nominal throw that does not land [m].
NOT_LANDED_VIOLATION = 1000.0
#: Hypervolume reference point (F1 = -distance [m], F2 [m]): distance 0 m, F2 5 m.
HV_REF = (0.0, 5.0)
#: Fixed normalization of the Chebyshev scalarization: ideal (F1, F2) and ranges [m].
CHEB_IDEAL = (-100.0, 0.0)
CHEB_SCALE = (100.0, 3.0)


def f2(nominal: Float[Array, ...], perturbed: Float[Array, "... n"]) -> Float[Array, ...]:
    """Eq (18): ``sqrt(Σ_i (FD_i - FD_c)^2 / (n - 1))``, the RMS deviation of the ``n`` perturbed
    distances ``perturbed[..., i]`` from the candidate's own distance ``nominal`` [m] (a throw that
    does not land enters as distance 0)."""
    n = perturbed.shape[-1]
    return jnp.sqrt(jnp.sum((perturbed - nominal[..., None]) ** 2, axis=-1) / (n - 1))


def distance_objective(distance: Float[Array, ...], landed: Bool[Array, ...]) -> Float[Array, ...]:
    """F1 = -FD_c (eq 17) [m]; a throw that does not land scores distance 0."""
    return -jnp.where(landed, distance, 0.0)


def constraint_violation(g1: Float[Array, ...], landed: Bool[Array, ...]) -> Float[Array, ...]:
    """``max(0, -g1)`` [m] (eq 19); :data:`NOT_LANDED_VIOLATION` for a throw that does not land."""
    return jnp.where(landed, jnp.maximum(0.0, -g1), NOT_LANDED_VIOLATION)


def flight_objectives(flight):
    """``(F1, cv)`` of a :class:`~discus_jax.flight.Flight` (any object with ``distance``, ``g1``,
    ``landed``): eq (17) and the violation of eq (19)."""
    return distance_objective(flight.distance, flight.landed), constraint_violation(flight.g1, flight.landed)


def objectives(rob):
    """``(F float[pop, 2], cv float[pop], aux)`` from a :class:`~discus_jax.robustness.Robustness`.

    ``F = (F1, F2)``; ``aux`` is the :class:`Robustness` itself with the distance of a
    throw that does not land set to 0 (it follows its individual through survival).
    """
    F = jnp.stack([distance_objective(rob.distance, rob.landed), rob.f2], axis=-1)
    cv = constraint_violation(rob.g1, rob.landed)
    aux = rob._replace(distance=jnp.where(rob.landed, rob.distance, 0.0))
    return F, cv, aux


def chebyshev(F: Float[Array, "... 2"], cv: Float[Array, ...], w1) -> Float[Array, ...]:
    """Augmented weighted Chebyshev scalarization (minimize), with a constraint penalty.

    ``s = max(w1 f1, (1 - w1) f2) + 0.01 (f1 + f2) + 10 cv`` on
    ``f = (F - CHEB_IDEAL) / CHEB_SCALE``; ``w1`` broadcastable against ``cv``.
    """
    f1 = (F[..., 0] - CHEB_IDEAL[0]) / CHEB_SCALE[0]
    f2 = (F[..., 1] - CHEB_IDEAL[1]) / CHEB_SCALE[1]
    return jnp.maximum(w1 * f1, (1.0 - w1) * f2) + 0.01 * (f1 + f2) + 10.0 * cv


def sweet_spot_index(F: Float[Array, "pop 2"], cv: Float[Array, " pop"]) -> int:
    """The sweet spot: on the feasible non-dominated front of ``F``, after normalizing each
    objective to [0, 1] over the front, the point nearest the ideal point (0, 0)
    (:func:`discus_jax.pareto.knee_point`)."""
    F = jnp.asarray(F)
    mask = pareto.pareto_mask(F, jnp.asarray(cv))
    return int(pareto.knee_point(F, mask=mask))
