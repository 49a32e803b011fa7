"""Independent accuracy reference: adaptive diffrax solve of the same equations.

An 8th-order Dormand-Prince solver (``diffrax.Dopri8``) with a PID step-size
controller at tight tolerances integrates the paper-faithful body-frame
equations (eqs 5-15) of :mod:`discus_jax.dynamics`, and a ``diffrax.Event``
with a Newton root finder stops it at ground contact (Z_E = 0). It shares the
right-hand side with the RK4 simulator, not the integrator, the step control or
the ground-contact search, so it checks those. Use float64
(``jax.config.update("jax_enable_x64", True)``) for reference figures.
"""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp
import optimistix as optx

from .dynamics import body_initial_state, body_rhs
from .flight import Flight, Trajectory, landing_outputs
from .throw import DEFAULT_T_MAX, default_aero, throw_inputs
from .variables import Conditions

__all__ = ["reference_flight"]


def reference_flight(
    x,
    conditions: Conditions = Conditions(),
    aero=None,
    *,
    rtol: float = 1e-11,
    atol: float = 1e-11,
    t_max: float = DEFAULT_T_MAX,
    max_steps: int = 200_000,
    ts=None,
) -> Flight:
    """Adaptive reference of :func:`discus_jax.simulate` (no hysteresis).

    Args:
        x: ``float[14]`` design vector in Table 1 units.
        rtol, atol: diffrax PID controller tolerances.
        ts: optional ``float[K]`` ascending times [s] at which to save the state (diffrax's
            dense output of the same solve); a time after ground contact gives ``inf``.

    Returns:
        :class:`~discus_jax.flight.Flight` (max height not computed: NaN). With ``ts`` its
        ``trajectory`` holds the body-formulation states (``float[K, 13]``, position first)
        at those times, ``valid`` where the discus has not yet landed; else None.
    """
    if aero is None:
        aero = default_aero()
    x, x_si, params = throw_inputs(x, conditions, aero, without_hysteresis="the diffrax reference")
    dtype = x.dtype
    rhs = body_rhs
    y0 = body_initial_state(x_si, conditions)

    term = diffrax.ODETerm(lambda t, y, args: rhs(y, params)[0])
    event = diffrax.Event(
        cond_fn=lambda t, y, args, **kw: y[2],
        root_finder=optx.Newton(rtol=1e-13, atol=1e-13),
        direction=True,
    )
    sol = diffrax.diffeqsolve(
        term,
        diffrax.Dopri8(),
        t0=0.0,
        t1=t_max,
        dt0=1e-3,
        y0=y0,
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        event=event,
        saveat=diffrax.SaveAt(t1=True, dense=ts is not None),
        max_steps=max_steps,
    )
    assert sol.ys is not None and sol.ts is not None  # SaveAt(t1=True)
    y1 = sol.ys[-1]
    t1 = sol.ts[-1]
    landed = sol.result == diffrax.RESULTS.event_occurred
    _, alpha0 = rhs(y0, params)
    traj = None
    if ts is not None:
        tq = jnp.asarray(ts, dtype)
        valid = tq <= t1
        ys = jax.vmap(lambda t: sol.evaluate(jnp.minimum(t, t1)))(tq)
        traj = Trajectory(t=tq, y=jnp.where(valid[:, None], ys, jnp.inf), valid=valid)
    return landing_outputs(conditions, landed, y1[0], y1[1], t1, jnp.asarray(jnp.nan, dtype), alpha0, traj)
