"""Equations of motion of the discus: two equivalent formulations.

``body`` (paper-faithful, eqs 5-15)
    State ``y = (X_E, Y_E, Z_E, U, V, W, P, Q, R, q0, q1, q2, q3)`` (13): inertial
    position, body-frame velocity and angular velocity, attitude quaternion.
    The body frame spins with the discus (R ≈ 40 rad/s), so the body-frame
    velocity rotates at that rate and the step must be small.

``inertial`` (spin-phase free, same physics)
    State ``y = (X_E, Y_E, Z_E, Ẋ_E, Ẏ_E, Ż_E, H_x, H_y, H_z, n_x, n_y, n_z)`` (12):
    inertial position and velocity, angular momentum ``H`` and symmetry axis
    ``n = z_b``, all in the inertial frame. The aerodynamic moment has no
    component along n (only CM, about n × v̂), so eq (10) keeps the spin R
    constant (``H·n = I_T R``) and nothing depends on the spin phase. With
    ``H = I_L ω⊥ + I_T R n`` (eqs 8-10 written in a frame that does not spin)::

        dH/dt = M
        dn/dt = ω × n = (H × n) / I_L

    The fast body-frame rotation of the velocity (at R ≈ 40 rad/s) is gone. What
    is left fast is the wobble: n cones about H at |H|/I_L ≈ (I_T/I_L) R. The
    integrator (:mod:`discus_jax.integrate`) takes that rotation exactly, by an
    integrating factor about the step's initial H (Lawson RK4), so
    :func:`inertial_rhs` returns ``dn/dt`` split into the part ``(H0 × n)/I_L``
    rotated exactly and the slow remainder ``((H - H0) × n)/I_L``.

Both right-hand sides are pure functions ``rhs(y, params, separated) -> (dy, alpha_deg)``
of one trajectory; batching is applied by the caller.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import aero as _aero
from .rotations import euler_to_quat, quat_derivative, quat_to_dcm
from .variables import Conditions, index, longitudinal_inertia

__all__ = ["FlightParams", "flight_params", "initial_state", "body_rhs", "inertial_rhs", "RHS"]

_I = {n: index(n) for n in ("gamma", "chi", "yaw", "pitch", "roll", "p", "q", "r", "i_t", "mass", "w")}


class FlightParams(NamedTuple):
    """Per-trajectory constants (SI). All scalars except ``wind`` (float[3]) and ``curve``."""

    mass: jax.Array
    i_t: jax.Array
    i_l: jax.Array
    w: jax.Array
    rho: jax.Array
    g: jax.Array
    wind: jax.Array
    curve: _aero.Curve
    model: _aero.AeroModel


def flight_params(x_si, conditions: Conditions, model: _aero.AeroModel) -> FlightParams:
    """Constants of one throw from its SI design vector ``x_si: float[14]``."""
    dt = jnp.result_type(x_si)
    return FlightParams(
        mass=x_si[_I["mass"]],
        i_t=x_si[_I["i_t"]],
        i_l=longitudinal_inertia(x_si, conditions),
        w=x_si[_I["w"]],
        rho=jnp.asarray(conditions.rho, dt),
        g=jnp.asarray(conditions.g, dt),
        wind=jnp.asarray(conditions.wind, dt),
        curve=_aero.prepare(model, x_si),
        model=model,
    )


def initial_state(x_si, conditions: Conditions, formulation: str = "body"):
    """Release state. Velocity ``speed (cosγ cosχ, cosγ sinχ, -sinγ)`` in E (Z down),
    attitude from (Ψ, Θ, Φ) by eqs (1)-(4), body rates (P, Q, R)."""
    dt = jnp.result_type(x_si)
    gam, chi = x_si[_I["gamma"]], x_si[_I["chi"]]
    speed = jnp.asarray(conditions.speed, dt)
    v_e = speed * jnp.stack([jnp.cos(gam) * jnp.cos(chi), jnp.cos(gam) * jnp.sin(chi), -jnp.sin(gam)])
    q = euler_to_quat(x_si[_I["yaw"]], x_si[_I["pitch"]], x_si[_I["roll"]])
    c = quat_to_dcm(q)
    pos = jnp.asarray(conditions.release, dt)
    omega_b = jnp.stack([x_si[_I["p"]], x_si[_I["q"]], x_si[_I["r"]]])
    if formulation == "body":
        return jnp.concatenate([pos, c.T @ v_e, omega_b, q])
    if formulation == "inertial":
        n = c[:, 2]
        i_l = longitudinal_inertia(x_si, conditions)
        h = c @ (jnp.stack([i_l * omega_b[0], i_l * omega_b[1], x_si[_I["i_t"]] * omega_b[2]]))
        return jnp.concatenate([pos, v_e, h, n])
    raise ValueError(f"formulation = {formulation!r}: valid values are 'body', 'inertial'")


_EZ = (0.0, 0.0, 1.0)


def body_rhs(y, p: FlightParams, separated=False):
    """Eqs (5)-(15). ``y: float[13]`` -> ``(dy/dt float[13], AoA deg)``."""
    vb, om, q = y[3:6], y[6:9], y[9:13]
    c = quat_to_dcm(q)  # body -> inertial, eq (15)
    v_rel = vb - c.T @ p.wind
    ez = jnp.asarray(_EZ, y.dtype)
    if p.model.enabled:
        f_a, m_a, alpha = _aero.aero_forces_moments(p.model, p.curve, v_rel, ez, p.rho, p.w, separated)
    else:
        f_a, m_a = jnp.zeros(3, y.dtype), jnp.zeros(3, y.dtype)
        alpha = jnp.degrees(jnp.arctan2(v_rel[2], jnp.sqrt(v_rel[0] ** 2 + v_rel[1] ** 2 + 1e-18)))
    uu, vv, ww = vb[0], vb[1], vb[2]
    pp, qq, rr = om[0], om[1], om[2]
    grav = p.g * c[2]  # (2(q1q3-q0q2), 2(q2q3+q0q1), q0²-q1²-q2²+q3²) g
    du = f_a[0] / p.mass + grav[0] - qq * ww + rr * vv  # (5)
    dv = f_a[1] / p.mass + grav[1] - rr * uu + pp * ww  # (6)
    dw = f_a[2] / p.mass + grav[2] - pp * vv + qq * uu  # (7)
    ratio = p.i_t / p.i_l
    dp = m_a[0] / p.i_l - qq * rr * (ratio - 1.0)  # (8)
    dq = m_a[1] / p.i_l - rr * pp * (1.0 - ratio)  # (9)
    dr = m_a[2] / p.i_t  # (10)
    dquat = quat_derivative(q, om)  # (11)-(14)
    dpos = c @ vb  # (15)
    return jnp.concatenate([dpos, jnp.stack([du, dv, dw, dp, dq, dr]), dquat]), alpha


def inertial_rhs(y, p: FlightParams, separated=False, h0=None):
    """Spin-phase-free form of eqs (5)-(15) (module docstring). ``y: float[12]``.

    Returns ``(dy/dt, AoA deg)``. With ``h0`` (the angular momentum about which the
    integrator rotates n exactly) the n-part of dy/dt is only the slow remainder
    ``((H - h0) × n) / I_L``; without it, the full ``(H × n) / I_L``.
    """
    vel, hvec, n = y[3:6], y[6:9], y[9:12]
    v_rel = vel - p.wind
    if p.model.enabled:
        f_a, m_a, alpha = _aero.aero_forces_moments(p.model, p.curve, v_rel, n, p.rho, p.w, separated)
    else:
        f_a, m_a = jnp.zeros(3, y.dtype), jnp.zeros(3, y.dtype)
        wn = jnp.dot(v_rel, n)
        alpha = jnp.degrees(jnp.arctan2(wn, jnp.sqrt(jnp.sum((v_rel - wn * n) ** 2) + 1e-18)))
    gvec = jnp.stack([jnp.zeros_like(p.g), jnp.zeros_like(p.g), p.g])
    dvel = f_a / p.mass + gvec
    slow = hvec if h0 is None else hvec - h0
    dn = jnp.cross(slow, n) / p.i_l
    return jnp.concatenate([vel, dvel, m_a, dn]), alpha


RHS = {"body": body_rhs, "inertial": inertial_rhs}
