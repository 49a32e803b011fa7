"""Batched, jit-compiled and device-sharded evaluation of many throws.

:func:`discus_jax.simulate` is a single-trajectory function; this module applies
batching, compilation and sharding from outside:

* the batch axis is split over a 1-D ``jax.sharding.Mesh`` (axis ``"batch"``)
  with ``jax.shard_map``: each device runs its own slice;
* within a device, ``lax.map(..., batch_size=chunk)`` runs cache-sized vmapped
  chunks one after another, each a ``while_loop`` that stops when the chunk's last
  throw has landed; the device's throws are first sorted by expected step count
  (:func:`~discus_jax.step_rule.expected_steps`), so that a chunk holds throws of
  similar length.

On a CPU host force several devices (:func:`use_cpu_devices`, i.e.
``jax_num_cpu_devices``, or ``XLA_FLAGS=--xla_force_host_platform_device_count=N``,
before JAX starts) so that each core runs its own loop. Across hosts, call
:func:`init_distributed` (``jax.distributed.initialize``) first; the mesh then
spans the global device list and the same code runs unchanged.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

from . import aero as _aero
from .flight import Flight
from .solvers import DEFAULT_SOLVER, Solver
from .step_rule import vacuum_flight_time
from .throw import DEFAULT_T_MAX, check_t_max, default_aero, simulate
from .variables import Conditions, to_si

__all__ = [
    "DEFAULT_CHUNK",
    "BatchSimulator",
    "batch_mesh",
    "init_distributed",
    "make_batch_simulator",
    "map_sharded",
    "sharded_simulate",
    "use_cpu_devices",
]

#: Throws per vmapped chunk on one device (fits the CPU caches; larger on GPUs).
DEFAULT_CHUNK = 256


@dataclasses.dataclass(eq=False)
class BatchSimulator:
    """What :func:`make_batch_simulator` returns: ``sim(X: float[B, 14]) -> Flight``.

    Attributes:
        fn: the call itself.
        n_devices: devices the throws are split over (1 on the native kernel).
        mesh: the ``jax.sharding.Mesh`` of the XLA path (None on the native kernel).
        backend: ``"xla"`` or ``"native"``.
    """

    fn: Callable[[Any], Flight]
    n_devices: int
    mesh: Mesh | None
    backend: str

    def __call__(self, x) -> Flight:
        return self.fn(x)


def use_cpu_devices(n: int | None = None, *, query: bool = True) -> int | None:
    """Ask XLA for ``n`` host CPU devices (default: one per core) before JAX initializes.

    Returns the number of devices JAX then has (unchanged if the backend was already
    up). ``query=False`` returns None without starting the backend, so that
    :func:`init_distributed` can still be called afterwards.
    """
    n = int(n or os.cpu_count() or 1)
    try:
        jax.config.update("jax_num_cpu_devices", n)
    except RuntimeError:
        pass
    return len(jax.devices()) if query else None


def init_distributed(**kwargs) -> None:
    """Multi-host start: ``jax.distributed.initialize(**kwargs)`` (coordinator, process id...)."""
    jax.distributed.initialize(**kwargs)


def batch_mesh(devices=None) -> Mesh:
    """A 1-D mesh with axis ``"batch"`` over ``devices`` (default: all global devices)."""
    devs = np.asarray(jax.devices() if devices is None else devices)
    return Mesh(devs.reshape(-1), ("batch",))


#: XLA:CPU compile options of the batch paths: 512-bit vectors (results bit-identical to
#: XLA's default; faster, see docs/performance.md). Not fast math (``xla_cpu_enable_fast_math``):
#: it reassociates the Kahan-compensated state sums, which float32 throws at the smallest step
#: (tens of thousands of steps) need.
XLA_CPU_OPTIONS = {"xla_cpu_prefer_vector_width": 512}


def compiler_options(mesh: Mesh) -> dict | None:
    """:data:`XLA_CPU_OPTIONS` when every device of ``mesh`` is a CPU, else None (XLA's defaults)."""
    return dict(XLA_CPU_OPTIONS) if all(d.platform == "cpu" for d in mesh.devices.flat) else None


def _pad_rows(x, multiple: int, xp=jnp):
    """``x`` with copies of row 0 appended up to a multiple of ``multiple`` rows."""
    pad = (-x.shape[0]) % multiple
    return xp.concatenate([x, xp.broadcast_to(x[:1], (pad, x.shape[1]))], axis=0) if pad else x


def _strip(fl: Flight) -> Flight:
    return fl._replace(trajectory=None)


def sharded_simulate(
    x,
    conditions: Conditions,
    aero: _aero.AeroModel,
    *,
    mesh: Mesh,
    chunk: int = DEFAULT_CHUNK,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
    backend: str = "xla",
) -> Flight:
    """Traceable: simulate ``x: float[B, 14]`` (Table 1 units) sharded over ``mesh``.

    Use inside ``jax.jit``. Pads B to a multiple of the device count with copies
    of row 0 and trims the result. Returns :class:`~discus_jax.flight.Flight` with
    ``float[B]`` fields. Each device sorts its throws by their estimated step count
    (vacuum flight time over the throw's step) before chunking, so that a chunk's
    while loop, which runs until its last throw lands, is not held up by one long or
    small-step throw among short ones.

    ``backend`` (:func:`discus_jax.native.resolve_backend`): ``"native"`` or ``"auto"`` may
    run the native CPU kernel instead (then ``mesh`` and ``chunk`` are not used).
    """
    _check_chunk(chunk)
    solver = (DEFAULT_SOLVER if solver is None else solver).check()
    if chosen_backend(backend, aero, solver, x.dtype, conditions=conditions) == "native":
        from .native import sharded_simulate as native_sharded

        return native_sharded(x, conditions, aero, solver=solver, t_max=t_max)

    def key(xi):
        x_si = to_si(xi)
        return vacuum_flight_time(x_si, conditions) / solver.step_size(x_si, conditions, aero)

    def one(xi):
        return simulate(xi, conditions, aero, solver=solver, t_max=t_max, loop="while")

    return map_sharded(one, x, mesh=mesh, chunk=chunk, sort_key=key)


def _check_chunk(chunk: int) -> None:
    if isinstance(chunk, bool) or not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk = {chunk!r}: valid values are integers >= 1")


def _sharded_sorted(local: Callable, x, mesh: Mesh, sort_key: Callable | None) -> Flight:
    """``local(xl) -> Flight`` on each device's rows of ``x: float[B, 14]`` (``shard_map``
    over ``mesh``), the rows first ordered by ``sort_key`` (ascending)
    and the results put back in the input order. Pads B to a multiple of the device
    count with copies of row 0 and trims the result."""
    b = x.shape[0]
    x = _pad_rows(x, mesh.devices.size)

    def on_device(xl):
        if sort_key is None:
            return local(xl)
        key = jax.vmap(sort_key)(xl)
        perm = jnp.argsort(key, stable=True)
        out = local(xl[perm])
        # back to the input order: row perm[j] of the input is row j here
        return jax.tree_util.tree_map(lambda a: jnp.zeros_like(a).at[perm].set(a), out)

    out = jax.shard_map(
        on_device, mesh=mesh, in_specs=PartitionSpec("batch"), out_specs=PartitionSpec("batch"), check_vma=False
    )(x)
    if x.shape[0] != b:
        out = jax.tree_util.tree_map(lambda a: a[:b], out)
    return out


def map_sharded(
    one: Callable, x, *, mesh: Mesh, chunk: int = DEFAULT_CHUNK, sort_key: Callable | None = None
) -> Flight:
    """Traceable: apply a single-throw function ``one(x[14]) -> Flight`` to ``x: float[B, 14]``,
    sharded over ``mesh`` (``shard_map``) and in vmapped chunks on each device (``lax.map``).

    Pads B to a multiple of the device count with copies of row 0 and trims the result.
    ``sort_key(x[14]) -> scalar``, if given, orders each device's throws (ascending)
    before chunking, e.g. by expected cost; results come back in the input order.
    """

    def local(xl):
        n = xl.shape[0]
        # Whole chunks only: lax.map would compile a second copy of the kernel for a
        # remainder. (The padding copies of a row land in the last chunk, which holds
        # the costliest throws after sorting anyway.)
        size = min(chunk, n)
        xl = _pad_rows(xl, size)
        out = jax.lax.map(lambda xi: _strip(one(xi)), xl, batch_size=size)
        if xl.shape[0] != n:
            out = jax.tree_util.tree_map(lambda a: a[:n], out)
        return out

    return _sharded_sorted(local, x, mesh, sort_key)


def _call_multiprocess(run, x: np.ndarray, mesh: Mesh) -> Flight:
    """Multi-host call: every process passes the same ``x``; each feeds its devices' rows.

    The batch is padded on the host to a multiple of the global device count, laid
    out as one global array sharded over the mesh (``jax.make_array_from_callback``),
    and the result gathered back to every process (``process_allgather``), so each
    host returns the whole :class:`Flight` as NumPy arrays.
    """
    from jax.experimental import multihost_utils
    from jax.sharding import NamedSharding

    b = x.shape[0]
    x = _pad_rows(x, mesh.devices.size, np)
    xg = jax.make_array_from_callback(x.shape, NamedSharding(mesh, PartitionSpec("batch")), lambda idx: x[idx])
    out = multihost_utils.process_allgather(run(xg), tiled=True)
    return jax.tree_util.tree_map(lambda a: np.asarray(a)[:b], out)


def make_batch_simulator(
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
    dtype=jnp.float32,
    devices=None,
    chunk: int = DEFAULT_CHUNK,
    backend: str = "auto",
) -> BatchSimulator:
    """A jitted function ``X: float[B, 14] (Table 1 units) -> Flight`` of ``float[B]`` fields.

    ``solver`` defaults to :data:`~discus_jax.solvers.DEFAULT_SOLVER` (the same default
    as :func:`~discus_jax.throw.simulate`). ``dtype`` (float32 default) sets the
    precision; ``devices`` the mesh (default all global devices). The returned
    :class:`BatchSimulator` has attributes ``n_devices``, ``mesh`` and ``backend``.

    Multi-host: after :func:`init_distributed` in every process, each process calls
    the simulator with the same ``X``; the throws are split over all hosts' devices
    and every process gets the whole result (NumPy arrays).

    ``backend``: ``"auto"`` (default: the native kernel on a single-process CPU host
    where it builds and supports the configuration and no ``devices`` are named, else
    XLA), ``"xla"`` (this module's drivers: sharded over ``devices``, traceable by
    ``jax.grad``, the accelerator path) or ``"native"`` (the C kernel of
    :mod:`discus_jax.native`, threads over lane blocks; ``devices``, ``chunk`` and the
    driver are then not used). The callable's ``backend`` attribute says which.
    """
    _check_chunk(chunk)  # before anything is traced or run
    check_t_max(t_max)
    if aero is None:
        aero = default_aero()
    solver = (DEFAULT_SOLVER if solver is None else solver).check()
    if chosen_backend(backend, aero, solver, dtype, devices, conditions) == "native":
        from .native import make_native_simulator

        return make_native_simulator(conditions, aero, solver=solver, t_max=t_max, dtype=dtype)
    mesh = batch_mesh(devices)

    def run_(xb):
        return sharded_simulate(xb, conditions, aero, mesh=mesh, chunk=chunk, solver=solver, t_max=t_max)

    run = jax.jit(run_, compiler_options=compiler_options(mesh))

    def call(x) -> Flight:
        if jax.process_count() == 1:
            return run(jnp.asarray(np.asarray(x), dtype=dtype))
        return _call_multiprocess(run, np.asarray(x, dtype=dtype), mesh)

    return BatchSimulator(call, n_devices=mesh.devices.size, mesh=mesh, backend="xla")


# ---------------------------------------------------------------- native backend hook


def chosen_backend(backend: str, aero, solver: Solver | None, dtype, devices=None, conditions=None) -> str:
    """``"xla"`` or ``"native"``: what ``backend`` (``"auto"`` | ``"xla"`` | ``"native"``)
    runs for this configuration. ``"auto"`` with named ``devices`` is ``"xla"`` (the caller
    asked for a mesh, which only the XLA path uses); otherwise
    :func:`discus_jax.native.resolve_backend` decides (``conditions``: a wind profile the
    kernel does not blow runs XLA)."""
    if backend == "xla" or (backend == "auto" and devices is not None):
        return "xla"
    from .native import resolve_backend

    return resolve_backend(backend, aero, solver=solver, dtype=dtype, conditions=conditions)
