"""Native CPU batch kernel: :class:`~discus_jax.solvers.InertialLawsonRK4` in C, threads over lanes.

The same step as the XLA kernel (:func:`discus_jax.throw.throw_program` with the
default solver): air-relative velocity, AoA ``atan2(W, h)``, the throw's own node curve
of (CD, CL, CM) over |AoA| (linear, or the natural cubic spline), drag, lift and moment,
the wobble rotation taken exactly by Rodrigues' formula, classical RK4 on the slow part
with the end derivative reused, Kahan-compensated sums, wind, stall hysteresis (a step
where the flow state switches, at its end or by a graze within it, is redone as two split
at the |AoA| crossing), and ground contact by cubic Hermite interpolation inside the last
step (source: ``discus_jax/native/kernel.c``).

Split of the work:

* JAX (traced, so this composes with ``jit``): the design in SI, the per-throw constants
  (:func:`~discus_jax.dynamics.flight_params`), the coefficient curve blended for the
  throw's geometry (:func:`~discus_jax.aero.prepare`, whatever interpolant it uses across
  geometries), the step ``h`` of the step rule (:func:`~discus_jax.step_rule.step_for`)
  and its step bound ``ceil(t_max / h - 1e-4)``, the release state and the release AoA;
* C, through :func:`jax.pure_callback` (``vmap_method="broadcast_all"``): the
  integration of all throws, in blocks of lanes over ``threads`` POSIX threads; a lane
  whose throw has landed takes the next one;
* JAX again: :func:`~discus_jax.flight.landing_outputs` (distance eq 17, g1 eqs 19-20).

float32 runs a float32 kernel (the XLA kernel's precision, its Kahan sums included);
float64 a float64 one (libm ``atan2``/``sin``). The kernel is compiled at first use
(:mod:`discus_jax.native.build`); where that fails, :func:`native_available` is False and
:class:`discus_jax.batch.Auto` runs XLA (saying so once). This module is the kernel's bridge
only; the backend objects that choose it are :class:`discus_jax.batch.Native` and ``Auto``.
"""

from __future__ import annotations

import functools
import os
from typing import Literal, NamedTuple, overload

import jax
import jax.numpy as jnp
import numpy as np

from .. import aero as _aero
from ..dynamics import InertialState, inertial_derivative, inertial_initial_state
from ..flight import Flight, landing_outputs
from ..solvers import DEFAULT_SOLVER, InertialLawsonRK4, Solver
from ..step_rule import vacuum_flight_time
from ..throw import DEFAULT_T_MAX, check_steps, check_t_max, default_aero, throw_inputs
from ..variables import Conditions
from . import build
from .build import NativeUnavailable

#: Rows the JAX side of a call is padded to a multiple of (a whole number of vectors at any width).
_ROWS = 32

__all__ = [
    "NativeUnavailable",
    "native_available",
    "unavailable_reason",
    "unsupported_reason",
    "native_flight",
    "default_threads",
    "gradient_unsupported_reason",
]


def default_threads() -> int:
    """Threads the kernel uses by default: ``$DISCUS_JAX_NATIVE_THREADS``, else the cores
    this process may run on."""
    env = os.environ.get("DISCUS_JAX_NATIVE_THREADS")
    if env:
        return max(1, int(env))
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def _precision(dtype) -> str:
    return np.dtype(dtype).name


def unavailable_reason(dtype=jnp.float32) -> str | None:
    """None if the kernel for ``dtype`` builds and loads here, else why not."""
    try:
        build.load(_precision(dtype))
        return None
    except NativeUnavailable as e:
        return str(e)


def native_available(dtype=jnp.float32) -> bool:
    """The native kernel for ``dtype`` (float32 or float64) builds and loads on this machine."""
    return unavailable_reason(dtype) is None


def unsupported_reason(
    aero: _aero.AeroModel, *, solver: Solver | None = None, dtype=jnp.float32, conditions: Conditions | None = None
):
    """None if the native kernel integrates this configuration, else why not (a string).

    It integrates :class:`~discus_jax.solvers.InertialLawsonRK4` with any fixed step or
    step rule, and any aerodynamic model whose prepared curve is a node table over AoA
    (linear, or with the spline's second derivatives), with or without stall hysteresis,
    or vacuum, from a symmetric table (AoA 0..90), under a constant wind (``conditions``,
    when given: not the log profile).
    """
    if conditions is not None and conditions.wind_profile != "constant":
        return f"wind profile {conditions.wind_profile!r}: the native kernel blows a constant wind"
    solver = DEFAULT_SOLVER if solver is None else solver
    if not isinstance(solver, InertialLawsonRK4):
        return f"solver {solver!r}: the native kernel integrates InertialLawsonRK4 only"
    if _precision(dtype) not in ("float32", "float64"):
        return f"dtype {np.dtype(dtype).name}: the native kernel has float32 and float64"
    if jax.process_count() != 1:
        return "multi-process runs use the XLA path"
    if aero.enabled and aero.table.signed:
        return "a signed table (AoA -90..90): the native kernel reads |AoA| with the odd extension"
    if aero.enabled:
        x = jax.ShapeDtypeStruct((14,), np.dtype(dtype))
        curve = jax.eval_shape(lambda xs: _aero.prepare(aero, xs), x)
        if curve.geo_d2 is not None or curve.rising.ndim != 2 or curve.rising.shape[-1] != 3:
            return "this aerodynamic model is not a per-throw node curve over AoA"
    return None


def _throw_arrays(xi, conditions: Conditions, aero: _aero.AeroModel, solver: InertialLawsonRK4, t_max: float):
    """Per-throw inputs of the kernel for one design ``xi: float[14]`` (Table 1 units):
    ``(y0 float[12], prm float[6], max_steps int32, curves float[TS], cost, alpha0, resolved)``
    with ``cost`` the estimated step count (vacuum flight time over the step), for ordering,
    and ``resolved`` the solver's check that its step resolves the throw."""
    x, x_si, params = throw_inputs(xi, conditions, aero)
    dtype = x.dtype
    h = solver.step_size(x_si, conditions, aero)
    max_steps = jnp.asarray(solver.throw_max_steps(h, t_max), jnp.int32)
    resolved = solver.resolves(x_si, conditions, aero, h)
    y0 = inertial_initial_state(x_si, conditions)
    _, alpha0 = inertial_derivative(InertialState.of(y0), params, False)
    c = params.curve
    if aero.enabled:
        branches = [c.rising] + ([c.falling] if aero.hysteresis else [])
        d2 = [c.rising_d2] + ([c.falling_d2] if aero.hysteresis else [])
        parts = []
        for v, z in zip(branches, d2):
            assert v is not None  # falling is set with hysteresis
            if c.rising_d2 is not None:
                assert z is not None  # a spline curve has both branches' second derivatives
                parts.append(jnp.stack([v, z]))
            else:
                parts.append(v[None])
        curves = jnp.stack(parts).reshape(-1).astype(dtype)
        stall = c.stall_deg if c.stall_deg is not None else jnp.asarray(90.0, dtype)
    else:
        curves = jnp.zeros((3 * len(aero.table.aoa_deg),), dtype)  # unread
        stall = jnp.asarray(90.0, dtype)
    prm = jnp.stack(
        [
            params.mass,
            params.i_l,
            params.w,
            h,
            jnp.asarray(stall, dtype),
            jnp.asarray(aero.reattach_deg, dtype),
        ]
    ).astype(dtype)
    cost = jnp.minimum(vacuum_flight_time(x_si, conditions) / h, max_steps.astype(dtype))
    return y0.astype(dtype), prm, max_steps, curves, cost.astype(dtype), alpha0, resolved


def _to_bits(a):
    """Floats as their ``uint32`` bit patterns (float64: a trailing axis of 2) for the callback:
    JAX converts callback operands and results on its own worker threads, where a
    thread-local ``jax.enable_x64`` does not hold, and would cut float64 to float32."""
    return jax.lax.bitcast_convert_type(a, jnp.uint32)


def _from_bits(a, dtype):
    """Inverse of :func:`_to_bits` on the host: ``uint32`` bits -> ``dtype`` (NumPy)."""
    v = np.ascontiguousarray(a).view(dtype)
    return v[..., 0] if np.dtype(dtype).itemsize == 8 else v


def _sorted_inputs(y0, prm, maxs, curves, cost, grid, dtype):
    """The callback's inputs as contiguous NumPy arrays of ``n`` rows, costliest first (``cost``):
    ``(lead, n, order, y0, prm, maxs, curves, grid)``, ``lead`` the (vmapped) leading shape."""
    y0, prm, curves, cost, grid = (_from_bits(a, dtype) for a in (y0, prm, curves, cost, grid))
    maxs = np.asarray(maxs)
    lead = maxs.shape
    n = int(np.prod(lead, dtype=np.int64))
    order = np.argsort(-cost.reshape(n), kind="stable")
    y0 = np.ascontiguousarray(y0.reshape(n, 12)[order])
    prm = np.ascontiguousarray(prm.reshape(n, prm.shape[-1])[order])
    maxs = np.ascontiguousarray(maxs.reshape(n)[order], dtype=np.int32)
    curves = np.ascontiguousarray(curves.reshape(n, curves.shape[-1])[order])
    grid = np.ascontiguousarray(grid.reshape(-1, grid.shape[-1])[0], dtype=dtype)
    return lead, n, order, y0, prm, maxs, curves, grid


def _model_args(grid, flags):
    aero_on, uniform, hyst, spline = flags[:4]
    rho, g, wx, wy, wz = flags[4:]
    return (grid.ctypes.data, len(grid), uniform, aero_on, hyst, spline, rho, g, wx, wy, wz)


def _unsorted_bits(a, order, lead, dtype):
    """Rows of ``a`` back in the caller's order, as the bits of :func:`_to_bits`."""
    back = np.empty_like(order)
    back[order] = np.arange(len(order))
    bits = np.ascontiguousarray(a[back]).view(np.uint32)
    return bits.reshape(*lead, *a.shape[1:], *(() if dtype.itemsize == 4 else (2,)))


def _host_run(y0, prm, maxs, curves, cost, grid, *, flags, threads, dtype):
    """The pure_callback body: NumPy in, NumPy out; any leading (vmapped) axes flattened.
    Floats travel as bits (:func:`_to_bits`); the result's floats go back as bits too.

    The throws are handed to the lanes costliest first (``cost``), so that the last ones
    taken, which set how long the last lanes run alone, are short."""
    dtype = np.dtype(dtype)
    lead, n, order, y0, prm, maxs, curves, grid = _sorted_inputs(y0, prm, maxs, curves, cost, grid, dtype)
    lib, _ = build.load(_precision(dtype))
    suffix = "_f64" if dtype == np.float64 else "_f32"
    out = np.empty((n, 5), dtype)
    steps = np.empty((n,), np.int32)
    if n:
        rc = getattr(lib, "discus_simulate" + suffix)(
            n, threads, y0.ctypes.data, prm.ctypes.data, maxs.ctypes.data, curves.ctypes.data,
            *_model_args(grid, flags), out.ctypes.data, steps.ctypes.data,
        )  # fmt: skip
        if rc != 0:
            raise RuntimeError(f"discus_jax native kernel failed (status {rc})")
    back = np.empty_like(order)
    back[order] = np.arange(n)
    return _unsorted_bits(out, order, lead, dtype), steps[back].reshape(lead)


def _host_tangents(y0, prm, maxs, curves, cost, grid, dy0, dprm, dcurves, *, flags, threads, dtype):
    """:func:`_host_run` with the tangents: ``dy0 [..., 12, K]``, ``dprm [..., 6, K]``, ``dcurves
    [..., TS, K]`` the inputs' tangents in K directions (as bits) -> ``(out, steps, dout [..., 4, K])``,
    ``dout`` the tangents of the landing x, y, time and the maximum height. The kernel carries
    ``discus_tangent_dirs()`` directions per pass; more are taken in several passes."""
    dtype = np.dtype(dtype)
    lead, n, order, y0, prm, maxs, curves, grid = _sorted_inputs(y0, prm, maxs, curves, cost, grid, dtype)
    k = _from_bits(dy0, dtype).shape[-1]
    dy0, dprm, dcurves = (_from_bits(a, dtype) for a in (dy0, dprm, dcurves))
    dy0, dprm, dcurves = (a.reshape(n, *a.shape[-2:])[order] for a in (dy0, dprm, dcurves))
    lib, _ = build.load(_precision(dtype))
    suffix = "_f64" if dtype == np.float64 else "_f32"
    run = getattr(lib, "discus_tangents" + suffix, None)
    if run is None:
        raise RuntimeError("discus_jax native kernel: this build has no tangents (rebuild the kernel)")
    per = int(getattr(lib, "discus_tangent_dirs" + suffix)())
    out = np.empty((n, 5), dtype)
    steps = np.empty((n,), np.int32)
    dout = np.empty((n, 4, k), dtype)
    for c0 in range(0, k if n else 0, per):
        sl = slice(c0, min(k, c0 + per))
        seeds = [np.ascontiguousarray(a[..., sl]) for a in (dy0, dprm, dcurves)]
        part = np.empty((n, 4, sl.stop - sl.start), dtype)
        rc = run(
            n, threads, y0.ctypes.data, prm.ctypes.data, maxs.ctypes.data, curves.ctypes.data,
            *_model_args(grid, flags), sl.stop - sl.start, *(a.ctypes.data for a in seeds),
            out.ctypes.data, steps.ctypes.data, part.ctypes.data,
        )  # fmt: skip
        if rc != 0:
            raise RuntimeError(f"discus_jax native kernel (tangents) failed (status {rc})")
        dout[..., sl] = part
    back = np.empty_like(order)
    back[order] = np.arange(n)
    return (
        _unsorted_bits(out, order, lead, dtype),
        steps[back].reshape(lead),
        _unsorted_bits(dout, order, lead, dtype),
    )


def gradient_unsupported_reason(aero: _aero.AeroModel, *, solver: Solver | None = None, dtype=jnp.float32):
    """None if the native kernel differentiates this configuration (its tangents), else why not:
    what :func:`unsupported_reason` refuses, and stall hysteresis (the tangent of the step split
    at the flow switch is not carried)."""
    why = unsupported_reason(aero, solver=solver, dtype=dtype)
    if why:
        return why
    if aero.enabled and aero.hysteresis:
        return "the native kernel's derivatives do not cover stall hysteresis"
    return None


class _Setup(NamedTuple):
    """What one :func:`native_flight` call fixes: the model, the kernel's flags and threads."""

    conditions: Conditions
    aero: _aero.AeroModel
    solver: InertialLawsonRK4
    t_max: float
    flags: tuple
    threads: int
    dtype: np.dtype


def _inputs(setup: _Setup, x_all, b: int):
    """The kernel's per-throw inputs of the padded rows ``x_all`` (:func:`_throw_arrays`), first ``b``."""
    f = functools.partial(
        _throw_arrays, conditions=setup.conditions, aero=setup.aero, solver=setup.solver, t_max=setup.t_max
    )
    return jax.tree_util.tree_map(lambda a: a[:b], jax.vmap(f)(x_all))


def _seeds(setup: _Setup, x_all, b: int):
    """The Jacobians of the differentiable per-throw inputs in the 14 design variables:
    ``(dy0 [b, 12, 14], dprm [b, 6, 14], dcurves [b, TS, 14], dalpha0 [b, 14])`` (JAX's forward
    mode through the release state, the constants and the blended curve)."""

    def f(xi):
        y0, prm, _, curves, _, alpha0, _ = _throw_arrays(xi, setup.conditions, setup.aero, setup.solver, setup.t_max)
        return y0, prm, curves, alpha0

    return jax.tree_util.tree_map(lambda a: a[:b], jax.vmap(jax.jacfwd(f))(x_all))


def _callback_args(setup: _Setup, y0, prm, curves, cost):
    grid = jnp.asarray(setup.aero.table.aoa_deg, setup.dtype)
    return [_to_bits(a) for a in (y0, prm, curves, cost, grid)]


def _kernel(setup: _Setup, x_all, b: int):
    """``(out [b, 5], steps [b], alpha0 [b], resolved [b])`` of the kernel (no tangents)."""
    y0, prm, maxs, curves, cost, alpha0, resolved = _inputs(setup, x_all, b)
    pair = () if setup.dtype.itemsize == 4 else (2,)
    shapes = (jax.ShapeDtypeStruct((b, 5, *pair), jnp.uint32), jax.ShapeDtypeStruct((b,), jnp.int32))
    run = functools.partial(_host_run, flags=setup.flags, threads=setup.threads, dtype=setup.dtype)
    y0b, prmb, curvesb, costb, gridb = _callback_args(setup, y0, prm, curves, cost)
    out_bits, steps = jax.pure_callback(
        run, shapes, y0b, prmb, maxs, curvesb, costb, gridb, vmap_method="broadcast_all"
    )
    return jax.lax.bitcast_convert_type(out_bits, setup.dtype), steps, alpha0, resolved


def _kernel_jacobian(setup: _Setup, x_all, b: int):
    """:func:`_kernel`'s outputs and ``(dout [b, 4, 14], dalpha0 [b, 14])``, the Jacobians of the
    landing x, y, time, maximum height and the release AoA in the design variables (the kernel's
    tangents seeded with :func:`_seeds`)."""
    y0, prm, maxs, curves, cost, alpha0, resolved = _inputs(setup, x_all, b)
    dy0, dprm, dcurves, dalpha0 = _seeds(setup, x_all, b)
    k = dy0.shape[-1]
    pair = () if setup.dtype.itemsize == 4 else (2,)
    shapes = (
        jax.ShapeDtypeStruct((b, 5, *pair), jnp.uint32),
        jax.ShapeDtypeStruct((b,), jnp.int32),
        jax.ShapeDtypeStruct((b, 4, k, *pair), jnp.uint32),
    )
    run = functools.partial(_host_tangents, flags=setup.flags, threads=setup.threads, dtype=setup.dtype)
    y0b, prmb, curvesb, costb, gridb = _callback_args(setup, y0, prm, curves, cost)
    seeds = [_to_bits(a.astype(setup.dtype)) for a in (dy0, dprm, dcurves)]
    out_bits, steps, dout_bits = jax.pure_callback(
        run, shapes, y0b, prmb, maxs, curvesb, costb, gridb, *seeds, vmap_method="broadcast_all"
    )
    out = jax.lax.bitcast_convert_type(out_bits, setup.dtype)
    dout = jax.lax.bitcast_convert_type(dout_bits, setup.dtype)
    return (out, steps, alpha0, resolved), (dout, dalpha0)


def _differentiable_kernel(setup: _Setup, x, b: int):
    """:func:`_kernel` of ``x [b, 14]`` as a :func:`jax.custom_jvp`: its JVP runs the kernel with
    the tangents of the 14 design variables (:func:`_kernel_jacobian`) and contracts the Jacobian
    with the input's tangent in JAX, ``J @ dx``, so the tangent is linear in ``dx`` and
    ``jax.grad`` (which transposes that product) works as well as ``jax.jvp`` and ``jax.jacfwd``."""
    pad = (-b) % _ROWS

    def padded(x):
        # The JAX side runs on whole vectors of rows (copies of row 0 appended): without AVX-512's masked
        # remainder, XLA rounds the last rows of a batch differently (FMA contraction), so the same design
        # at two batch positions would get other bits (seen on AVX2: an identical candidate's F2 moved).
        return jnp.concatenate([x, jnp.broadcast_to(x[:1], (pad, x.shape[1]))]) if pad else x

    @jax.custom_jvp
    def kernel(x):
        return _kernel(setup, padded(x), b)

    @kernel.defjvp
    def kernel_jvp(primals, tangents):
        (x,), (dx,) = primals, tangents
        if setup.aero.enabled and setup.aero.hysteresis:
            raise NotImplementedError(
                "the native kernel's derivatives do not cover stall hysteresis: differentiate on backend XLA()"
            )
        (out, steps, alpha0, resolved), (dout, dalpha0) = _kernel_jacobian(setup, padded(x), b)
        dx = dx.astype(setup.dtype)
        d_out = jnp.einsum("bkd,bd->bk", dout, dx)
        d_out = jnp.concatenate([jnp.zeros((b, 1), setup.dtype), d_out], axis=1)  # landed: none
        d_alpha0 = jnp.einsum("bd,bd->b", dalpha0.astype(setup.dtype), dx)
        zero = functools.partial(np.zeros, dtype=jax.dtypes.float0)
        return (out, steps, alpha0, resolved), (d_out, zero(steps.shape), d_alpha0, zero(resolved.shape))

    return kernel(x)


@overload
def native_flight(
    x,
    conditions: Conditions = ...,
    aero: _aero.AeroModel | None = ...,
    *,
    solver: Solver | None = ...,
    t_max: float = ...,
    threads: int | None = ...,
    with_steps: Literal[False] = ...,
) -> Flight: ...


@overload
def native_flight(
    x,
    conditions: Conditions = ...,
    aero: _aero.AeroModel | None = ...,
    *,
    solver: Solver | None = ...,
    t_max: float = ...,
    threads: int | None = ...,
    with_steps: Literal[True],
) -> tuple[Flight, jax.Array]: ...


def native_flight(
    x,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
    threads: int | None = None,
    with_steps: bool = False,
) -> Flight | tuple[Flight, jax.Array]:
    """Traceable: simulate ``x: float[B, 14]`` (Table 1 units; its dtype sets the precision)
    with the native kernel. Composes with ``jit`` and ``vmap``, and is differentiable once
    (``jax.jvp``, ``jax.jacfwd``, ``jax.grad``; a :func:`jax.custom_jvp` whose rule runs the
    kernel's forward-mode tangents of the 14 design variables, :func:`_differentiable_kernel`):
    the derivative of the flight at each throw's own step (a fixed step, or the step rule's,
    which is piecewise constant in x), as the XLA path's. Not with stall hysteresis
    (:func:`gradient_unsupported_reason`).

    ``solver``: an :class:`~discus_jax.solvers.InertialLawsonRK4` (default
    :data:`~discus_jax.solvers.DEFAULT_SOLVER`). Returns :class:`~discus_jax.flight.Flight`
    of ``float[B]`` fields (and, with ``with_steps``, the ``int32[B]`` steps taken).
    """
    if aero is None:
        aero = default_aero()
    solver = (DEFAULT_SOLVER if solver is None else solver).check()
    x = jnp.asarray(x)
    if not jnp.issubdtype(x.dtype, jnp.floating):
        x = x.astype(jnp.result_type(float))
    why = unsupported_reason(aero, solver=solver, dtype=x.dtype, conditions=conditions)
    if why:
        raise ValueError(f"native kernel: {why}")
    assert isinstance(solver, InertialLawsonRK4)  # unsupported_reason refuses any other
    build.load(_precision(x.dtype))  # fail here, outside the callback, if it cannot be built
    check_t_max(t_max)
    check_steps(solver, t_max)
    dtype = np.dtype(x.dtype)
    spline = bool(aero.enabled and _aero.prepare(aero, jnp.zeros(14, dtype)).rising_d2 is not None)
    flags = (
        int(aero.enabled),
        int(bool(aero.table.uniform)),
        int(bool(aero.enabled and aero.hysteresis)),
        int(spline),
        float(conditions.rho),
        float(conditions.g),
        *(float(w) for w in conditions.wind),
    )
    setup = _Setup(conditions, aero, solver, t_max, flags, int(threads or default_threads()), dtype)
    b = x.shape[0]
    out, steps, alpha0, resolved = _differentiable_kernel(setup, x, b)
    pad = (-b) % _ROWS
    if pad:  # the outputs' arithmetic on whole vectors too
        out = jnp.concatenate([out, jnp.broadcast_to(out[:1], (pad, *out.shape[1:]))])
        alpha0, resolved = (jnp.concatenate([a, jnp.broadcast_to(a[:1], (pad,))]) for a in (alpha0, resolved))
    landed = out[:, 0] > 0.5
    ok = resolved & jnp.isfinite(out[:, 4])
    fl = landing_outputs(conditions, landed, out[:, 1], out[:, 2], out[:, 3], out[:, 4], alpha0, None, ok)
    fl = jax.tree_util.tree_map(lambda a: a[:b], fl)
    return (fl, steps) if with_steps else fl
