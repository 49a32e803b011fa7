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
    integrator (:class:`discus_jax.solvers.InertialLawsonRK4`) takes that rotation exactly, by an
    integrating factor about the step's initial H (Lawson RK4), so
    :func:`inertial_rhs` returns ``dn/dt`` split into the part ``(H0 × n)/I_L``
    rotated exactly and the slow remainder ``((H - H0) × n)/I_L``.

Both right-hand sides are pure functions ``rhs(y, params, separated) -> (dy, alpha_deg)``
of one trajectory; batching is applied by the caller. The ``inertial`` one is written
once, on :class:`InertialState` (components as separate scalars, the form the batch
kernel integrates: :mod:`discus_jax.vec3` says why), and :func:`inertial_rhs` is its
``float[12]`` view.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from . import aero as _aero
from .rotations import euler_to_quat, quat_derivative, quat_to_dcm
from .variables import Conditions, index, longitudinal_inertia
from .vec3 import Vec3

__all__ = [
    "FlightParams",
    "InertialState",
    "flight_params",
    "wind_factor",
    "body_initial_state",
    "inertial_initial_state",
    "body_rhs",
    "inertial_derivative",
    "inertial_rhs",
]

_I = {n: index(n) for n in ("gamma", "chi", "yaw", "pitch", "roll", "p", "q", "r", "i_t", "mass", "w")}


class FlightParams(NamedTuple):
    """Per-trajectory constants (SI). All scalars except ``wind`` (float[3]) and ``curve``.

    ``wind_z0`` and ``wind_ln_ref`` are None for a constant wind; for the logarithmic
    profile (:class:`~discus_jax.variables.Conditions`) the roughness length z0 [m] and
    ``ln(H / z0)`` (see :func:`wind_factor`).
    """

    mass: jax.Array
    i_t: jax.Array
    i_l: jax.Array
    w: jax.Array
    rho: jax.Array
    g: jax.Array
    wind: jax.Array
    curve: _aero.Curve
    model: _aero.AeroModel
    wind_z0: jax.Array | None = None
    wind_ln_ref: jax.Array | None = None


def flight_params(x_si, conditions: Conditions, model: _aero.AeroModel) -> FlightParams:
    """Constants of one throw from its SI design vector ``x_si: float[14]``."""
    dt = jnp.result_type(x_si)
    z0 = ln_ref = None
    if conditions.wind_profile == "log":
        z0 = jnp.asarray(conditions.roughness, dt)
        ln_ref = jnp.log(jnp.asarray(conditions.wind_height, dt) / z0)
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
        wind_z0=z0,
        wind_ln_ref=ln_ref,
    )


def wind_factor(p: FlightParams, z_e):
    """The wind at ``Z_E = z_e`` over the given wind, ``u(h) / u(H)`` (1 for a constant wind).

    The logarithmic surface layer (neutral stability)::

        u(h) / u(H) = ln(h / z0) / ln(H / z0),    h = max(-Z_E, z0)

    (Z_E down, so ``-Z_E`` is the height above ground): the wind given at height H,
    zero at and below the roughness length z0, growing as ``ln h`` above it. Its
    derivative in h is ``1 / (h ln(H / z0))`` above z0 and 0 below (the clamp).
    """
    if p.wind_z0 is None or p.wind_ln_ref is None:
        return None
    h = jnp.maximum(-z_e, p.wind_z0)
    return jnp.log(h / p.wind_z0) / p.wind_ln_ref


def _release(x_si: Float[Array, "14"], conditions: Conditions):
    dt = jnp.result_type(x_si)
    gam, chi = x_si[_I["gamma"]], x_si[_I["chi"]]
    speed = jnp.asarray(conditions.speed, dt)
    v_e = speed * jnp.stack([jnp.cos(gam) * jnp.cos(chi), jnp.cos(gam) * jnp.sin(chi), -jnp.sin(gam)])
    q = euler_to_quat(x_si[_I["yaw"]], x_si[_I["pitch"]], x_si[_I["roll"]])
    pos = jnp.asarray(conditions.release, dt)
    omega_b = jnp.stack([x_si[_I["p"]], x_si[_I["q"]], x_si[_I["r"]]])
    return pos, v_e, q, omega_b


def body_initial_state(x_si: Float[Array, "14"], conditions: Conditions) -> Float[Array, "13"]:
    """Release state of the ``body`` formulation. Velocity ``speed (cosγ cosχ, cosγ sinχ, -sinγ)``
    in E (Z down), attitude from (Ψ, Θ, Φ) by eqs (1)-(4), body rates (P, Q, R)."""
    pos, v_e, q, omega_b = _release(x_si, conditions)
    c = quat_to_dcm(q)
    return jnp.concatenate([pos, c.T @ v_e, omega_b, q])


def inertial_initial_state(x_si: Float[Array, "14"], conditions: Conditions) -> Float[Array, "12"]:
    """Release state of the ``inertial`` formulation (layout of the module docstring): the
    release of :func:`body_initial_state` with ``n = C e_z`` and ``H = C (I_L P, I_L Q, I_T R)``."""
    pos, v_e, q, omega_b = _release(x_si, conditions)
    c = quat_to_dcm(q)
    n = c[:, 2]
    i_l = longitudinal_inertia(x_si, conditions)
    h = c @ (jnp.stack([i_l * omega_b[0], i_l * omega_b[1], x_si[_I["i_t"]] * omega_b[2]]))
    return jnp.concatenate([pos, v_e, h, n])


_EZ = (0.0, 0.0, 1.0)


def body_rhs(y, p: FlightParams, separated=False):
    """Eqs (5)-(15). ``y: float[13]`` -> ``(dy/dt float[13], AoA deg)``."""
    vb, om, q = y[3:6], y[6:9], y[9:13]
    c = quat_to_dcm(q)  # body -> inertial, eq (15)
    k = wind_factor(p, y[2])
    v_rel = vb - c.T @ (p.wind if k is None else p.wind * k)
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


class InertialState(NamedTuple):
    """State of the ``inertial`` formulation as :class:`~discus_jax.vec3.Vec3` components:
    position, velocity, angular momentum H and symmetry axis n (inertial frame, SI).

    The batch kernel's form (each component a scalar; ``float[B]`` once vmapped,
    so all operations stay elementwise); :meth:`array` / :meth:`of` convert to and
    from the ``float[12]`` layout of the module docstring.
    """

    pos: Vec3
    vel: Vec3
    h: Vec3
    n: Vec3

    @staticmethod
    def of(y) -> "InertialState":
        return InertialState(Vec3.of(y[0:3]), Vec3.of(y[3:6]), Vec3.of(y[6:9]), Vec3.of(y[9:12]))

    def array(self):
        return jnp.concatenate([v.array() for v in self], axis=-1)


def inertial_derivative(s: InertialState, p: FlightParams, separated=False, h0: Vec3 | None = None):
    """Spin-phase-free form of eqs (5)-(15) (module docstring) on :class:`InertialState`.

    ``d pos = vel``, ``d vel = F/m + g e_z``, ``dH = M``, ``dn = ((H - h0) × n) / I_L``
    (``h0 = None``: the full ``(H × n) / I_L``; with h0, the angular momentum about
    which the integrator rotates n exactly, only the slow remainder).

    Returns ``(derivative InertialState, AoA deg)``.
    """
    k = wind_factor(p, s.pos.z)
    v_rel = s.vel - (Vec3.of(p.wind) if k is None else Vec3.of(p.wind).scale(k))
    if p.model.enabled:
        f_a, m_a, alpha = _aero.forces_moments(p.model, p.curve, v_rel, s.n, p.rho, p.w, separated)
    else:
        wn = v_rel.dot(s.n)
        alpha = jnp.degrees(jnp.arctan2(wn, jnp.sqrt((v_rel - s.n.scale(wn)).norm2() + 1e-18)))
        zero = jnp.zeros_like(wn)
        f_a = m_a = Vec3(zero, zero, zero)
    inv_m = 1.0 / p.mass
    dvel = Vec3(f_a.x * inv_m, f_a.y * inv_m, f_a.z * inv_m + p.g)
    slow = s.h if h0 is None else s.h - h0
    dn = slow.cross(s.n).scale(1.0 / p.i_l)
    return InertialState(s.vel, dvel, m_a, dn), alpha


def inertial_rhs(y, p: FlightParams, separated=False, h0=None):
    """:func:`inertial_derivative` on the ``float[12]`` layout: ``y -> (dy/dt, AoA deg)``.

    With ``h0: float[3]`` the n-part of dy/dt is only the slow remainder
    ``((H - h0) × n) / I_L``; without it, the full ``(H × n) / I_L``.
    """
    d, alpha = inertial_derivative(InertialState.of(y), p, separated, None if h0 is None else Vec3.of(h0))
    return d.array(), alpha
