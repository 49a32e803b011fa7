"""Solver objects, one per file. Each owns its state layout, release state, step and step bound.

* :class:`BodyRK4` (``body_rk4.py``): classical RK4 on the body formulation (eqs 5-15), fixed step.
* :class:`InertialLawsonRK4` (``inertial_lawson_rk4.py``): Lawson RK4 on the spin-phase-free
  inertial formulation, with the per-throw :class:`~discus_jax.step_rule.StepRule` by default.

:data:`DEFAULT_SOLVER` (``InertialLawsonRK4()``) is the package's one default: used by
:func:`discus_jax.simulate`, :func:`discus_jax.batch.make_batch_simulator` and the robust
evaluator when no solver is given. Solvers are frozen dataclasses: hashable, so a solver
can be a static argument of ``jax.jit``.
"""

from typing import Any, Protocol

from .body_rk4 import BodyRK4
from .inertial_lawson_rk4 import InertialLawsonRK4

__all__ = ["BodyRK4", "InertialLawsonRK4", "Solver", "DEFAULT_SOLVER", "FORMULATIONS", "solver_from_spec"]


class Solver(Protocol):
    """What :func:`discus_jax.throw.throw_program` needs from a solver (both classes implement it)."""

    def check(self) -> "Solver": ...
    def step_size(self, x_si, conditions, aero) -> Any: ...
    def resolves(self, x_si, conditions, aero, h) -> Any: ...
    def max_steps(self, t_max: float) -> int: ...
    def throw_max_steps(self, h, t_max: float) -> Any: ...
    def initial_state(self, x_si, conditions) -> Any: ...
    def derivative(self, y, params, separated) -> Any: ...
    def advance(self, y, k1, comp, h, params, separated) -> Any: ...
    def zeros(self, y) -> Any: ...
    def position(self, y) -> Any: ...
    def height_coordinate(self, y) -> Any: ...
    def flat(self, y) -> Any: ...


#: The package's one default solver: the inertial formulation, Lawson RK4, the per-throw step.
DEFAULT_SOLVER: Solver = InertialLawsonRK4()

#: Names of the solvers in configs (``run.json``) and on the command line (``--formulation``).
FORMULATIONS = ("inertial", "body")


def solver_from_spec(formulation: str, dt=None) -> Solver:
    """The one mapping from a stored or typed spec to a solver object: ``("body", dt)`` ->
    :class:`BodyRK4` (fixed step, default 2 ms), ``("inertial", dt)`` ->
    :class:`InertialLawsonRK4` (``dt`` None or ``"auto"``: the per-throw step rule).
    Raises ``ValueError`` naming the value for anything else."""
    if formulation == "body":
        if dt == "auto":
            raise ValueError(
                "dt = 'auto' (the per-throw step rule) is valid only with formulation 'inertial', not 'body'"
            )
        return (BodyRK4() if dt is None else BodyRK4(dt=float(dt))).check()
    if formulation == "inertial":
        return (InertialLawsonRK4() if dt in (None, "auto") else InertialLawsonRK4(step=float(dt))).check()
    raise ValueError(f"formulation = {formulation!r}: valid values are {', '.join(FORMULATIONS)}")
