"""XLA's multi-device drivers: a batch of throws split over a ``jax.sharding.Mesh``.

* the batch axis is split over a 1-D mesh (axis ``"batch"``) with ``jax.shard_map``:
  each device runs its own slice;
* within a device, ``lax.map(..., batch_size=chunk)`` runs cache-sized vmapped chunks
  one after another, each a ``while_loop`` that stops when the chunk's last throw has
  landed; the device's throws are first sorted by expected step count
  (:func:`~discus_jax.step_rule.expected_steps`), so that a chunk holds throws of
  similar length.

On a CPU host force several devices (:func:`use_cpu_devices`, i.e. ``jax_num_cpu_devices``,
or ``XLA_FLAGS=--xla_force_host_platform_device_count=N``, before JAX starts) so that each
core runs its own loop. Across hosts, call :func:`init_distributed`
(``jax.distributed.initialize``) first; the mesh then spans the global device list and the
same code runs unchanged (:func:`replicated_call`). The backend objects of
:mod:`discus_jax.batch` use these drivers (:class:`~discus_jax.batch.XLA`).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

from . import aero as _aero
from .defaults import CHUNK, T_MAX
from .flight import Flight
from .solvers import DEFAULT_SOLVER, Solver
from .step_rule import vacuum_flight_time
from .throw import While, simulate
from .variables import Conditions, to_si

__all__ = [
    "XLA_CPU_OPTIONS",
    "batch_mesh",
    "check_chunk",
    "compiler_options",
    "cpu_compiler_options",
    "init_distributed",
    "map_sharded",
    "replicated_call",
    "sharded_simulate",
    "use_cpu_devices",
]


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


def cpu_compiler_options() -> dict | None:
    """:data:`XLA_CPU_OPTIONS` when JAX's default backend is the CPU, else None."""
    return dict(XLA_CPU_OPTIONS) if jax.default_backend() == "cpu" else None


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
    chunk: int = CHUNK,
    solver: Solver | None = None,
    t_max: float = T_MAX,
) -> Flight:
    """Traceable: simulate ``x: float[B, 14]`` (Table 1 units) sharded over ``mesh``.

    Use inside ``jax.jit``. Pads B to a multiple of the device count with copies
    of row 0 and trims the result. Returns :class:`~discus_jax.flight.Flight` with
    ``float[B]`` fields. Each device sorts its throws by their estimated step count
    (vacuum flight time over the throw's step) before chunking, so that a chunk's
    while loop, which runs until its last throw lands, is not held up by one long or
    small-step throw among short ones.
    """
    check_chunk(chunk)
    solver = (DEFAULT_SOLVER if solver is None else solver).check()

    def key(xi):
        x_si = to_si(xi)
        return vacuum_flight_time(x_si, conditions) / solver.step_size(x_si, conditions, aero)

    def one(xi):
        return simulate(xi, conditions, aero, solver=solver, t_max=t_max, loop=While())

    return map_sharded(one, x, mesh=mesh, chunk=chunk, sort_key=key)


def check_chunk(chunk: int) -> None:
    """Raise ``ValueError`` unless ``chunk`` is an integer >= 1."""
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


def map_sharded(one: Callable, x, *, mesh: Mesh, chunk: int = CHUNK, sort_key: Callable | None = None) -> Flight:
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


def replicated_call(fn: Callable, mesh: Mesh, *, compiler_options: dict | None = None) -> Callable:
    """Multi-host form of a traceable ``fn(*arrays) -> pytree``: every process calls the result
    with the same host arrays; they enter as replicated global arrays over ``mesh`` (valid since
    identical everywhere), the ``shard_map`` inside ``fn`` splits the work over all hosts'
    devices, and the replicated outputs come back to every process as NumPy arrays.

    PRNG keys travel as key data (``jax.random.key_data``) and are wrapped again inside."""
    from jax.sharding import NamedSharding

    replicated = NamedSharding(mesh, PartitionSpec())

    def unwrapped(keyed, *a):
        a = [jax.random.wrap_key_data(v) if k else v for k, v in zip(keyed, a)]
        return fn(*a)

    compiled: dict[tuple, Callable] = {}

    def call(*args):
        keyed = tuple(jnp.issubdtype(jnp.asarray(a).dtype, jax.dtypes.prng_key) for a in args)
        if keyed not in compiled:
            compiled[keyed] = jax.jit(
                functools.partial(unwrapped, keyed),
                in_shardings=tuple(replicated for _ in args),
                out_shardings=replicated,
                compiler_options=compiler_options,
            )
        host = [np.asarray(jax.random.key_data(a) if k else a) for k, a in zip(keyed, args)]
        out = compiled[keyed](*host)
        return jax.tree_util.tree_map(lambda v: np.asarray(v.addressable_data(0)), out)

    return call
