"""The aerodynamic model: :class:`AeroModel`, :func:`prepare`, :func:`coefficients` and the forces.

Per trajectory, :func:`prepare` asks the model's interpolant for a
:class:`~discus_jax.aero.Curve` at the discus's normalized sizes; per RK4 stage,
:func:`coefficients` looks up (CD, CL, CM) at the AoA, with CD even and CL, CM odd
in the AoA for a symmetric table (AoA >= 0), at the signed AoA for a signed one
(AoA -90..90, :attr:`~discus_jax.aero.AeroTable.signed`).

Forces (reference area S = π (w/2)^2, reference length w, q = ½ ρ |v|^2)
----------------------------------------------------------------------
For the air-relative velocity ``v`` and the symmetry axis ``n`` (unit), with
``W = n·v``, in-plane part ``v_p = v - W n``, ``h = |v_p|``::

    AoA α = atan2(W, h)
    drag   F_D = -q S CD v̂
    lift   F_L =  q S CL (sin α ê - cos α n),    ê = v_p / h
    moment M   =  q S w CM (n × ê)                 (about n × v̂, + = nose-up)

Norms are regularised (``sqrt(x² + ε²)``) so that a velocity along the axis or
zero speed gives finite values and gradients.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ..variables import InputError
from ..vec3 import Vec3
from .curve import Curve
from .protocols import Interpolant
from .registry import DEFAULT_INTERPOLANT, interpolant, interpolant_name
from .sizes import design_sizes_mm, normalized_sizes
from .table import DEFAULT_FALLING_TABLE, DEFAULT_TABLE, AeroTable, load_table

__all__ = [
    "AeroModel",
    "Curve",
    "default_model",
    "prepare",
    "coefficients",
    "aero_forces_moments",
    "forces_moments",
]

_NORM_EPS = 1e-9  # m/s, regularises |v| and |v_p|


@dataclasses.dataclass(frozen=True)
class AeroModel:
    """How the flight model obtains its coefficients. Immutable and hashable (a valid
    static ``jax.jit`` argument); also a pytree whose leaves are the tables' arrays.

    Attributes:
        table: the (rising-AoA / CFD-like) table.
        falling: the falling-AoA branch for ``hysteresis`` (same geometries), or None.
        interp: the interpolant object (static): ``Blended(RBF(), LinearAoA())`` by
            default; :data:`~discus_jax.aero.INTERPOLANTS` lists the named ones.
        hysteresis: EFD-style stall hysteresis (static). The flow state starts
            attached; it separates when |AoA| rises above ``stall_deg`` and
            reattaches when it falls below ``reattach_deg``; while separated the
            ``falling`` table is used. Off by default, as in the seed's CFD.
        enabled: False gives vacuum flight (no aerodynamic force or moment), static.
        stall_deg: separation threshold [deg]; None (default) uses each geometry's own
            stall (the interpolant's ``stall_deg``: the AoA of the maximum CL of the
            blended rising curve on the grid).
        reattach_deg: reattachment threshold [deg] (Seo et al. PIV: 25°).
    """

    table: AeroTable
    falling: AeroTable | None = None
    interp: Interpolant = DEFAULT_INTERPOLANT
    hysteresis: bool = False
    enabled: bool = True
    stall_deg: float | None = None
    reattach_deg: float = 25.0

    @property
    def method(self) -> str:
        """The interpolant's name in :data:`~discus_jax.aero.INTERPOLANTS` (for display)."""
        return interpolant_name(self.interp)

    def check(self) -> AeroModel:
        """Validate the configuration (outside jit); raise :class:`InputError`; return self."""
        if not isinstance(self.interp, Interpolant):
            raise InputError(
                f"interp = {self.interp!r}: expected an interpolant object (aero.INTERPOLANTS lists the named ones)"
            )
        if self.hysteresis and self.table.signed:
            raise InputError(
                f"hysteresis with the signed table {self.table.source} (AoA -90..90): the stall hysteresis is "
                "defined on |AoA| of a symmetric table (AoA 0..90)"
            )
        if self.hysteresis:
            if self.falling is None:
                raise InputError("hysteresis needs a falling-AoA branch table (falling=...)")
            if self.falling.geometry.shape != self.table.geometry.shape or not np.allclose(
                self.falling.geometry, self.table.geometry
            ):
                raise InputError(
                    f"falling-branch table {self.falling.source} must hold the same geometries as {self.table.source}"
                )
            stall = 90.0 if self.stall_deg is None else float(self.stall_deg)
            if not (0 <= float(self.reattach_deg) <= stall <= 90):
                raise InputError(
                    f"hysteresis angles reattach={self.reattach_deg} deg, stall={self.stall_deg} deg: "
                    "need 0 <= reattach <= stall <= 90"
                )
        return self


jax.tree_util.register_dataclass(
    AeroModel,
    data_fields=["table", "falling", "stall_deg", "reattach_deg"],
    meta_fields=["interp", "hysteresis", "enabled"],
)


@functools.lru_cache(maxsize=1)
def _shipped_model() -> AeroModel:
    return AeroModel(table=load_table(DEFAULT_TABLE)).check()


def default_model(
    method=None,
    hysteresis: bool = False,
    enabled: bool = True,
    table: str | Path | None = None,
    falling: str | Path | None = None,
    strict: bool = False,
) -> AeroModel:
    """The shipped model table (``aero_data/seo2014_model.csv``) or a user table.

    ``method``: an interpolant object, a name of :data:`~discus_jax.aero.INTERPOLANTS`
    or None (the default, RBF across geometries, linear in the AoA). ``strict`` is
    passed to :func:`load_table`. The call without arguments returns one cached model.
    """
    if method is None and not hysteresis and enabled and table is None and falling is None:
        return _shipped_model()
    interp = interpolant(method)
    tab = load_table(table if table is not None else DEFAULT_TABLE, strict=strict)
    fall = None
    if hysteresis:
        if falling is None:
            if table is not None:
                raise InputError("hysteresis with a user table needs its falling-AoA branch table too")
            falling = DEFAULT_FALLING_TABLE
        fall = load_table(falling, strict=strict)
    return AeroModel(table=tab, falling=fall, interp=interp, hysteresis=hysteresis, enabled=enabled).check()


def prepare(model: AeroModel, x_si) -> Curve:
    """The :class:`Curve` of the discus sizes of design ``x_si`` (SI, ``float[14]``)."""
    dtype = jnp.result_type(x_si)
    z = normalized_sizes(design_sizes_mm(x_si), jnp, dtype)
    falling = model.falling if model.hysteresis else None
    curve = model.interp.prepare(model.table, falling, z, dtype)
    if not model.hysteresis:
        return curve
    if model.stall_deg is None:
        stall = model.interp.stall_deg(curve, model.table, z, dtype)
    else:
        stall = jnp.asarray(model.stall_deg, dtype)
    return curve._replace(stall_deg=stall)


def coefficients(model: AeroModel, curve: Curve, alpha_deg, separated=False):
    """(CD, CL, CM) at AoA ``alpha_deg`` (any sign, [-90, 90]) for a prepared curve
    (symmetric table: CD even, CL and CM odd in the AoA; signed table: as tabulated).

    ``separated`` selects the falling branch when hysteresis is on.
    Returns ``float[3]``.
    """
    return jnp.stack(_coefficients3(model, curve, alpha_deg, separated))


def _coefficients3(model: AeroModel, curve: Curve, alpha_deg, separated=False):
    """:func:`coefficients` as three scalars ``(cd, cl, cm)``. A symmetric table (AoA >= 0)
    gives CD even in the AoA and CL, CM odd; a signed table (``table.signed``, AoA -90..90)
    is looked up at the signed AoA."""
    uniform = model.table.uniform
    if model.table.signed:
        c = model.interp.lookup(curve, curve.rising, curve.rising_d2, alpha_deg, uniform)
        return c[0], c[1], c[2]  # no hysteresis on a signed table (AeroModel.check)
    a = jnp.abs(alpha_deg)
    sgn = jnp.where(alpha_deg < 0, -1.0, 1.0).astype(jnp.result_type(alpha_deg))
    c = model.interp.lookup(curve, curve.rising, curve.rising_d2, a, uniform)
    if model.hysteresis:
        c = jnp.where(separated, model.interp.lookup(curve, curve.falling, curve.falling_d2, a, uniform), c)
    return c[0], c[1] * sgn, c[2] * sgn


def aero_forces_moments(model: AeroModel, curve: Curve, v_rel, n, rho, w, separated=False):
    """Aerodynamic force and moment in the frame of ``v_rel`` and ``n``.

    Args:
        v_rel: ``float[3]`` air-relative velocity of the discus [m/s].
        n: ``float[3]`` unit symmetry axis z_b in the same frame.
        rho: air density [kg/m^3]; w: width (diameter) [m].
        separated: hysteresis flow state.

    Returns:
        ``(force float[3] [N], moment float[3] [N m], alpha_deg)``.
    """
    f, m, alpha = forces_moments(model, curve, Vec3.of(v_rel), Vec3.of(n), rho, w, separated)
    return f.array(), m.array(), alpha


def forces_moments(model: AeroModel, curve: Curve, v_rel: Vec3, n: Vec3, rho, w, separated=False):
    """:func:`aero_forces_moments` on :class:`~discus_jax.vec3.Vec3` components (the batch
    kernel's form; formulas in the module docstring).

    Returns ``(force Vec3 [N], moment Vec3 [N m], alpha_deg)``.
    """
    wn = v_rel.dot(n)
    vp = v_rel - n.scale(wn)
    h = jnp.sqrt(vp.norm2() + _NORM_EPS**2)
    speed = jnp.sqrt(v_rel.norm2() + _NORM_EPS**2)
    alpha_deg = jnp.degrees(jnp.arctan2(wn, h))
    cd, cl, cm = _coefficients3(model, curve, alpha_deg, separated)
    qs = 0.5 * rho * (jnp.pi * (0.5 * w) ** 2)  # times |v|^2 below
    e = vp.scale(1.0 / h)
    sin_a, cos_a = wn / speed, h / speed
    q_v2 = qs * speed * speed
    drag = v_rel.scale(-qs * cd * speed)
    lift = e.scale(sin_a).axpy(-cos_a, n).scale(q_v2 * cl)
    moment = n.cross(e).scale(q_v2 * w * cm)
    return drag + lift, moment, alpha_deg
