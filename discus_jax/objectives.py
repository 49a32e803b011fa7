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

import dataclasses
from typing import ClassVar

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Bool, Float

from . import pareto

__all__ = [
    "CHEB_IDEAL",
    "F1_OBJECTIVES",
    "SWEET_SPOT_RULES",
    "ExpectedLegalKnee",
    "Knee",
    "LegalKnee",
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


#: The first objectives a search can minimize, by the names of ``--objective`` and ``run.json``:
#: ``distance``, F1 = -FD_c (eq 17, the seed's); ``expected-legal``, F1 = minus the expected legal
#: distance of the perturbed throws (a foul scores 0 m), which charges a release for its fouls.
F1_OBJECTIVES = ("distance", "expected-legal")


def objectives(rob, f1: str = "distance"):
    """``(F float[pop, 2], cv float[pop], aux)`` from a :class:`~discus_jax.robustness.Robustness`.

    ``F = (F1, F2)`` with F1 of :data:`F1_OBJECTIVES`; ``aux`` is the :class:`Robustness` itself
    with the distance of a throw that does not land set to 0 (it follows its individual through
    survival).
    """
    if f1 not in F1_OBJECTIVES:
        raise ValueError(f"objective = {f1!r}: valid values are {', '.join(F1_OBJECTIVES)}")
    first = distance_objective(rob.distance, rob.landed) if f1 == "distance" else -rob.expected_legal
    F = jnp.stack([first, rob.f2], axis=-1)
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


@dataclasses.dataclass(frozen=True)
class Knee:
    """The seed-style sweet spot: on the non-dominated front of (distance, F2), each objective
    normalized to [0, 1] over it, the member nearest the ideal point (0, 0). Ignores fouls."""

    name: ClassVar[str] = "knee"

    def pick(self, distance, f2, fouls, expected_legal) -> int:
        F = np.stack([-np.asarray(distance, float), np.asarray(f2, float)], axis=1)
        return sweet_spot_index(F, np.zeros(len(F)))

    def describe(self) -> str:
        return (
            "the knee of (distance, F2): on their non-dominated front, normalized to [0, 1], the member "
            "nearest the ideal point (the seed's rule; fouls not counted)"
        )


@dataclasses.dataclass(frozen=True)
class LegalKnee:
    """The default: :class:`Knee` among the members whose fresh foul fraction is at most
    ``max_fouls`` (a coach would not pick a release that fouls one throw in eight); when none is
    that clean, the member that fouls least."""

    max_fouls: float = 0.02
    name: ClassVar[str] = "legal"

    def pick(self, distance, f2, fouls, expected_legal) -> int:
        fouls = np.asarray(fouls, float)
        ok = np.flatnonzero(fouls <= self.max_fouls)
        if not len(ok):
            return int(np.argmin(fouls))
        return int(ok[Knee().pick(np.asarray(distance)[ok], np.asarray(f2)[ok], fouls[ok], None)])

    def describe(self) -> str:
        return (
            f"the knee of (distance, F2) among the members that foul at most {100 * self.max_fouls:g} % of fresh "
            "throws (none that clean: the member that fouls least)"
        )


@dataclasses.dataclass(frozen=True)
class ExpectedLegalKnee:
    """The knee of (expected legal distance, F2): a foul scores 0 m in the first objective."""

    name: ClassVar[str] = "expected-legal"

    def pick(self, distance, f2, fouls, expected_legal) -> int:
        return Knee().pick(expected_legal, f2, fouls, None)

    def describe(self) -> str:
        return "the knee of (expected legal distance, F2) on their non-dominated front (a foul scores 0 m)"


SweetSpotRule = Knee | LegalKnee | ExpectedLegalKnee
#: The sweet-spot rules by the names of ``--sweet-spot`` and ``run.json``; ``legal`` is the default.
SWEET_SPOT_RULES: dict[str, type] = {r.name: r for r in (LegalKnee, Knee, ExpectedLegalKnee)}


def sweet_spot_index(F: Float[ArrayLike, "pop 2"], cv: Float[ArrayLike, " pop"]) -> int:
    """The sweet spot: on the feasible non-dominated front of ``F``, after normalizing each
    objective to [0, 1] over the front, the point nearest the ideal point (0, 0)
    (:func:`discus_jax.pareto.knee_point`)."""
    F = jnp.asarray(F)
    mask = pareto.pareto_mask(F, jnp.asarray(cv))
    return int(pareto.knee_point(F, mask=mask))
