"""One throw: :func:`throw_program` builds its integrator from the design, :func:`simulate` runs it.

A :class:`ThrowProgram` holds the throw's release state and closures for one step,
the landed / step-bound test and the outputs; a loop object drives it (``loop=``, as
diffrax's ``adjoint=`` chooses how a solve is differentiated):

* :class:`Scan`: a fixed number of steps (the solver's static bound) with ``lax.cond``
  skipping the rest once landed; reverse-mode differentiable (``jax.grad``) and able
  to record the trajectory;
* :class:`While`: ``lax.while_loop`` stopping at landing; forward-mode differentiable;
  the fast choice for vmapped batches.

Ground contact inside the last step is located by :func:`~discus_jax.contact.hermite_ground_contact`
and the outputs are :func:`~discus_jax.flight.landing_outputs`. With stall hysteresis
the flow state (attached / separated) switches where |AoA| crosses its threshold: a step
that crosses it (at its end, or over and back within it) is redone as two, split at the
crossing (:func:`_threshold_crossing`, a quadratic in time through |AoA| at the last three
step ends), the first with the old coefficients and the second with the new.

:func:`simulate` is a pure single-trajectory function of the design vector in Table 1
units; jit, vmap, grad and sharding are applied by the caller.
"""

import abc
import dataclasses
import functools
from collections.abc import Callable
from typing import ClassVar, NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from . import aero as _aero
from .contact import hermite_ground_contact
from .defaults import MAX_STEPS, T_MAX
from .dynamics import FlightParams, InertialState, flight_params
from .flight import Flight, Trajectory, landing_outputs
from .solvers import DEFAULT_SOLVER, Solver
from .variables import Conditions, to_si

__all__ = [
    "DEFAULT_T_MAX",
    "Loop",
    "Scan",
    "While",
    "Carry",
    "ThrowProgram",
    "default_aero",
    "check_steps",
    "check_t_max",
    "throw_inputs",
    "throw_program",
    "simulate",
]

#: The flight-time bound of a throw [s] (:data:`discus_jax.defaults.T_MAX`).
DEFAULT_T_MAX = T_MAX

#: A solver's state: ``float[13]`` (:class:`~discus_jax.solvers.BodyRK4`) or
#: :class:`~discus_jax.dynamics.InertialState` (:class:`~discus_jax.solvers.InertialLawsonRK4`).
State = Float[Array, " S"] | InertialState


@functools.lru_cache(maxsize=1)
def default_aero() -> _aero.AeroModel:
    """The shipped coefficient model (:func:`discus_jax.aero.default_model`), loaded once."""
    return _aero.default_model()


class Carry(NamedTuple):
    """The loop state of one throw.

    Attributes:
        step: steps taken.
        y, dy: state and its derivative at the current time.
        y_prev, dy_prev: the same at the start of the last step (for the ground contact
            interpolation, done once after the loop).
        comp: Kahan compensation of the state sum.
        separated: hysteresis flow state.
        aoa: angle of attack at ``y`` [deg].
        aoa_prev: the same at ``y_prev``.
        zmin: lowest Z_E so far (Z_E down; the maximum height is ``-zmin``) [m].
        landed: ground reached.
    """

    step: Int[Array, ""]
    y: State
    dy: State
    y_prev: State
    dy_prev: State
    comp: State
    separated: Bool[Array, ""]
    aoa: Float[Array, ""]
    aoa_prev: Float[Array, ""]
    zmin: Float[Array, ""]
    landed: Bool[Array, ""]


class ThrowProgram(NamedTuple):
    """One throw's integrator, built from its design by :func:`throw_program`.

    ``advance``, ``live`` and ``finish`` close over the throw's constants (its
    :class:`~discus_jax.dynamics.FlightParams`, step and step bound), so a loop only
    carries the :class:`Carry`.

    Attributes:
        c0: the loop state at release.
        advance: one step, ``Carry -> Carry``.
        live: ``Carry -> bool``, not yet landed and below the throw's step bound.
        finish: ``(Carry, trajectory=None) -> Flight``: ground contact inside the
            last step (cubic Hermite) and the outputs.
        h: the throw's step [s].
        n_steps: static step bound (the scan length).
        flat: state -> ``float[S]`` (the recorded layout).
    """

    c0: Carry
    advance: Callable[[Carry], Carry]
    live: Callable[[Carry], Bool[Array, ""]]
    finish: Callable[..., Flight]
    h: Float[Array, ""]
    n_steps: int
    flat: Callable[[State], Float[Array, " S"]]


def check_t_max(t_max) -> None:
    """Raise ``ValueError`` unless ``t_max`` is in (0, 120] s."""
    if isinstance(t_max, bool) or not (isinstance(t_max, (int, float)) and 0 < t_max <= 120):
        raise ValueError(f"t_max = {t_max!r} s: valid range is (0, 120] s")


def check_steps(solver: Solver, t_max: float) -> None:
    """Raise ``ValueError`` when the solver's smallest step takes more than
    :data:`~discus_jax.defaults.MAX_STEPS` steps to reach ``t_max``."""
    n = solver.max_steps(t_max)
    if n > MAX_STEPS:
        raise ValueError(
            f"{n:,} steps to t_max = {t_max:g} s: valid are at most {MAX_STEPS:,} "
            f"(a step of at least {t_max / MAX_STEPS:.2g} s)"
        )


def throw_inputs(
    x, conditions: Conditions, aero: _aero.AeroModel, *, without_hysteresis: str | None = None
) -> tuple[Float[Array, "14"], Float[Array, "14"], FlightParams]:
    """``(x, x_si, params)`` of one throw: the design as a float array (its dtype sets the
    precision), in SI, and the per-throw constants (:func:`~discus_jax.dynamics.flight_params`).

    ``without_hysteresis`` names a solver that has no flow-state: it then refuses an
    ``aero`` with hysteresis.
    """
    if without_hysteresis and aero.hysteresis:
        raise ValueError(f"{without_hysteresis} has no hysteresis state; use an AeroModel without it")
    x = jnp.asarray(x)
    if not jnp.issubdtype(x.dtype, jnp.floating):
        x = x.astype(jnp.result_type(float))
    x_si = to_si(x)
    return x, x_si, flight_params(x_si, conditions, aero)


def throw_program(
    x,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
) -> ThrowProgram:
    """The :class:`ThrowProgram` of one throw ``x: float[14]`` (Table 1 units; its dtype
    sets the precision). ``solver`` defaults to :data:`~discus_jax.solvers.DEFAULT_SOLVER`."""
    if aero is None:
        aero = default_aero()
    solver = (DEFAULT_SOLVER if solver is None else solver).check()
    check_t_max(t_max)
    check_steps(solver, t_max)
    x, x_si, params = throw_inputs(x, conditions, aero)
    dtype = x.dtype
    hysteresis = aero.enabled and aero.hysteresis
    stall = params.curve.stall_deg  # set by aero.prepare with hysteresis
    h = solver.step_size(x_si, conditions, aero)
    resolved = solver.resolves(x_si, conditions, aero, h)
    n_steps = solver.max_steps(t_max)
    max_steps = solver.throw_max_steps(h, t_max)

    y0 = solver.initial_state(x_si, conditions)
    sep0 = jnp.asarray(False)
    dy0, alpha0 = solver.derivative(y0, params, sep0)

    def update_flow(sep, alpha):
        if not hysteresis:
            return sep
        assert stall is not None
        a = jnp.abs(alpha)
        return jnp.where(sep, a >= aero.reattach_deg, a > stall)

    sep0 = update_flow(sep0, alpha0)
    if hysteresis:
        dy0, _ = solver.derivative(y0, params, sep0)

    def advance(c: Carry) -> Carry:
        y1, comp = solver.advance(c.y, c.dy, c.comp, h, params, c.separated)
        dy1, alpha1 = solver.derivative(y1, params, c.separated)
        sep1 = update_flow(c.separated, alpha1)
        if hysteresis:
            # The flow state switches inside the step where |AoA| crosses its threshold:
            # the step is redone as two, the first with the old state up to the crossing,
            # the second with the new one. |AoA| over the step is the quadratic through
            # its values at the last three step ends, so a crossing between them (|AoA|
            # grazing the threshold and coming back within the step) is found as well.
            assert stall is not None
            thr = jnp.where(c.separated, aero.reattach_deg, stall)
            frac, graze = _threshold_crossing(jnp.abs(c.aoa_prev), jnp.abs(c.aoa), jnp.abs(alpha1), thr, c.step > 0)
            sep1 = jnp.where(graze, ~c.separated, sep1)
            flip = sep1 != c.separated
            ya, compa = solver.advance(c.y, c.dy, c.comp, frac * h, params, c.separated)
            dya, _ = solver.derivative(ya, params, sep1)
            yb, compb = solver.advance(ya, dya, compa, (1.0 - frac) * h, params, sep1)
            y1, comp = (
                jax.tree_util.tree_map(lambda b, a: jnp.where(flip, b, a), yb, y1),
                jax.tree_util.tree_map(lambda b, a: jnp.where(flip, b, a), compb, comp),
            )
            dy1, alpha1 = solver.derivative(y1, params, sep1)
        z1 = solver.height_coordinate(y1)
        hit = z1 >= 0
        return Carry(
            step=c.step + 1,
            y=y1,
            dy=dy1,
            y_prev=c.y,
            dy_prev=c.dy,
            comp=comp,
            separated=sep1,
            aoa=alpha1,
            aoa_prev=c.aoa,
            zmin=jnp.minimum(c.zmin, jnp.where(hit, 0.0, z1)),
            landed=hit,
        )

    def live(c: Carry):
        return (~c.landed) & (c.step < max_steps)

    def finish(c: Carry, traj: Trajectory | None = None) -> Flight:
        pos = solver.position
        p1 = pos(c.y)
        s, point = hermite_ground_contact(pos(c.y_prev), pos(c.dy_prev), p1, pos(c.dy), h)
        t_end = c.step.astype(dtype) * h
        t_land = jnp.where(c.landed, t_end - (1.0 - s) * h, t_end)
        x_land = jnp.where(c.landed, point[0], p1[0])
        y_land = jnp.where(c.landed, point[1], p1[1])
        ok = resolved & jnp.isfinite(c.zmin)
        return landing_outputs(conditions, c.landed, x_land, y_land, t_land, -c.zmin, alpha0, traj, ok)

    c0 = Carry(
        step=jnp.asarray(0, jnp.int32),
        y=y0,
        dy=dy0,
        y_prev=y0,
        dy_prev=dy0,
        comp=solver.zeros(y0),
        separated=sep0,
        aoa=alpha0,
        aoa_prev=alpha0,
        zmin=jnp.minimum(solver.height_coordinate(y0), 0.0),
        landed=jnp.asarray(False),
    )
    return ThrowProgram(c0, advance, live, finish, h, n_steps, solver.flat)


def _threshold_crossing(ap, a0, a1, thr, quadratic):
    """Where |AoA| first crosses ``thr`` inside a step, from its values at the last three
    step ends: ``ap, a0, a1`` at ``s = -1, 0, 1`` (``s`` the fraction of the step).

    ``q(s) = a0 + B s + C s^2`` with ``B = (a1 - ap)/2``, ``C = (a1 + ap - 2 a0)/2``
    (``C = 0``, the chord, where ``quadratic`` is False: the first step). Returns
    ``(s, graze)``: ``s`` the smallest root of ``q(s) = thr`` in ``[0, 1]`` (clipped; used
    where the state flips), and ``graze``: ``a0`` and ``a1`` on the same side of ``thr``
    while ``q`` crosses it in between (|AoA| goes over the threshold and back within the
    step). The crossing time is then O(h^3) accurate instead of the chord's O(h^2).
    """
    bq = jnp.where(quadratic, 0.5 * (a1 - ap), a1 - a0)
    cq = jnp.where(quadratic, 0.5 * (a1 + ap) - a0, 0.0)
    c0 = a0 - thr
    disc = bq * bq - 4.0 * cq * c0
    root = jnp.sqrt(jnp.maximum(disc, 0.0))
    qq = -0.5 * (bq + jnp.where(bq >= 0, root, -root))  # the roots are qq / cq and c0 / qq
    big = jnp.asarray(2.0, a0.dtype)
    r1 = jnp.where(cq != 0, qq / jnp.where(cq != 0, cq, 1.0), big)
    r2 = jnp.where(qq != 0, c0 / jnp.where(qq != 0, qq, 1.0), big)
    r1 = jnp.where((r1 >= 0) & (r1 <= 1) & (disc >= 0), r1, big)
    r2 = jnp.where((r2 >= 0) & (r2 <= 1) & (disc >= 0), r2, big)
    s = jnp.minimum(r1, r2)
    side0, side1 = a0 > thr, a1 > thr
    graze = (side0 == side1) & (s <= 1)
    chord = jnp.clip(c0 / jnp.where(a0 != a1, a0 - a1, 1.0), 0.0, 1.0)
    return jnp.where(s <= 1, s, chord), graze


class Loop(abc.ABC):
    """How a :class:`ThrowProgram` is driven from release to landing (``simulate(..., loop=)``)."""

    #: Whether the loop can return the sampled :class:`~discus_jax.flight.Trajectory`.
    records: ClassVar[bool] = False

    @abc.abstractmethod
    def run(self, program: ThrowProgram, record: bool = False) -> Flight:
        """The :class:`~discus_jax.flight.Flight` of ``program`` (traceable)."""


@dataclasses.dataclass(frozen=True)
class Scan(Loop):
    """``lax.scan`` over the solver's static step bound, ``lax.cond`` skipping the steps after
    landing: reverse-mode differentiable (``jax.grad``) and able to record the trajectory."""

    records: ClassVar[bool] = True

    def run(self, program: ThrowProgram, record: bool = False) -> Flight:
        pr = program

        def body(c, _):
            live = pr.live(c)
            c = jax.lax.cond(live, pr.advance, lambda c: c, c)
            return c, ((pr.flat(c.y), live & ~c.landed) if record else None)

        c, rec = jax.lax.scan(body, pr.c0, None, length=pr.n_steps)
        traj = None
        if record:
            assert rec is not None
            ys = jnp.concatenate([pr.flat(pr.c0.y)[None], rec[0]], axis=0)
            valid = jnp.concatenate([jnp.array([True]), rec[1]])
            traj = Trajectory(t=jnp.arange(pr.n_steps + 1, dtype=ys.dtype) * pr.h, y=ys, valid=valid)
        return pr.finish(c, traj)


@dataclasses.dataclass(frozen=True)
class While(Loop):
    """``lax.while_loop`` stopping at landing (or the step bound): the fast choice for vmapped
    batches; forward-mode differentiable (``jax.jvp``, ``jax.jacfwd``), not reverse."""

    def run(self, program: ThrowProgram, record: bool = False) -> Flight:
        return program.finish(jax.lax.while_loop(program.live, program.advance, program.c0))


def simulate(
    x,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
    loop: Loop = Scan(),
    record: bool = False,
) -> Flight:
    """Simulate one throw.

    Args:
        x: ``float[14]`` design vector in Table 1 units (deg, rev/s, kg m², kg, mm),
            order :data:`discus_jax.variables.NAMES`. Its dtype sets the precision.
        conditions: fixed conditions (release speed and point, air, wind, sector).
        aero: aerodynamic model; default the shipped table (:func:`default_aero`).
        solver: :class:`~discus_jax.solvers.InertialLawsonRK4` (default, per-throw step)
            or :class:`~discus_jax.solvers.BodyRK4` (static).
        t_max: give up after this flight time [s] (static).
        loop: :class:`Scan` (default: reverse-differentiable, records) or :class:`While`
            (early exit).
        record: return the sampled :class:`~discus_jax.flight.Trajectory` (a loop that records).

    Returns:
        :class:`~discus_jax.flight.Flight`.
    """
    if not isinstance(loop, Loop):
        raise ValueError(f"loop = {loop!r}: expected a loop object, Scan() or While()")
    if record and not loop.records:
        raise ValueError(f"record=True needs a loop that records (Scan()), not {loop!r}")
    return loop.run(throw_program(x, conditions, aero, solver=solver, t_max=t_max), record)
