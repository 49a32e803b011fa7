"""Many throws at once: :func:`make_batch_simulator`, and the backends that run them as objects.

:func:`discus_jax.simulate` is a single-trajectory function; a backend applies batching,
compilation and placement from outside (as ``jax-md`` leaves vmap and jit to the caller):

* :class:`XLA` (``devices``, ``chunk``): ``jit`` + ``vmap`` + ``shard_map`` over a mesh of
  devices (:mod:`discus_jax.sharding`); traceable by ``jax.grad``, the accelerator and
  multi-host path;
* :class:`Native` (``threads``): the C kernel of :mod:`discus_jax.native` through a
  ``pure_callback``, threads over lane blocks; CPU only; differentiable once by the kernel's
  forward-mode tangents (``jax.jvp``, ``jax.jacfwd``, ``jax.grad``; not with stall hysteresis);
* :class:`Auto` (the default): :class:`Native` on a single-process CPU host where the kernel
  builds and integrates the model, else :class:`XLA` (saying once why, when the kernel
  does not build).

Each backend says what it cannot run (:meth:`Backend.why_not`), is resolved for a
configuration (:meth:`Backend.resolve`), runs a traceable batch (:meth:`Backend.flights`)
and compiles a host-level function (:meth:`Backend.compile`). :data:`BACKENDS` maps the
command line's and ``run.json``'s names to the classes.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
from jax.core import Tracer
from jax.sharding import Mesh

from . import aero as _aero
from . import native as _native
from . import sharding
from .defaults import BATCH_DTYPE, CHUNK
from .flight import Flight
from .solvers import DEFAULT_SOLVER, Solver
from .throw import DEFAULT_T_MAX, check_steps, check_t_max, default_aero
from .variables import Conditions

__all__ = [
    "BACKENDS",
    "Auto",
    "Backend",
    "BatchSimulator",
    "Compiled",
    "Native",
    "XLA",
    "backend_from_name",
    "gradient_backend",
    "make_batch_simulator",
]

_warned: set[str] = set()


class Compiled:
    """A host-level callable of a traceable ``fn``: ``jit`` with the backend's compile options,
    and the plain ``jit`` of ``fn`` when called inside another trace (compile options belong
    to the outermost ``jit``), or the multi-host form where one applies."""

    def __init__(self, fn: Callable, outer: Callable):
        self._inner = jax.jit(fn)
        self._outer = outer

    def __call__(self, *args):
        if any(isinstance(a, Tracer) for a in args):
            return self._inner(*args)
        return self._outer(*args)


class Backend(abc.ABC):
    """Where a batch of throws runs (an immutable, comparable object)."""

    name: ClassVar[str]

    @abc.abstractmethod
    def why_not(self, aero: _aero.AeroModel, solver: Solver, dtype, conditions: Conditions | None = None) -> str | None:
        """None if this backend runs the configuration here, else why not (a sentence);
        ``conditions``, when given, are checked too (a wind profile the kernel does not blow)."""

    def resolve(self, aero: _aero.AeroModel, solver: Solver, dtype, conditions: Conditions | None = None) -> Backend:
        """The concrete backend that runs this configuration: ``self``, or ``ValueError`` saying
        why it cannot (:class:`Auto` chooses instead)."""
        why = self.why_not(aero, solver, dtype, conditions)
        if why:
            raise ValueError(f"backend {self!r}: {why}")
        return self

    @abc.abstractmethod
    def flights(self, x, conditions, aero: _aero.AeroModel, *, solver: Solver, t_max: float) -> Flight:
        """Traceable: the flights of ``x: float[B, 14]`` (Table 1 units; its dtype sets the
        precision), :class:`~discus_jax.flight.Flight` of ``float[B]`` fields."""

    @abc.abstractmethod
    def compile(self, fn: Callable) -> Callable:
        """A host-level callable of the traceable ``fn(*arrays) -> pytree`` (:class:`Compiled`)."""

    @property
    @abc.abstractmethod
    def n_devices(self) -> int:
        """Devices the throws are split over (the native kernel splits them over threads: 1)."""


@dataclasses.dataclass(frozen=True)
class XLA(Backend):
    """``jit`` + ``vmap`` + ``shard_map`` over ``devices`` (default: all global devices), in
    vmapped chunks of ``chunk`` throws per device (:func:`discus_jax.sharding.sharded_simulate`).

    Differentiable (``jax.grad`` through a traced call), the accelerator path, and multi-host
    after :func:`~discus_jax.sharding.init_distributed`: every process calls with the same
    inputs and gets the whole result (NumPy arrays)."""

    devices: Sequence | None = None
    chunk: int = CHUNK
    name: ClassVar[str] = "xla"

    def __post_init__(self):
        sharding.check_chunk(self.chunk)
        if self.devices is not None:
            object.__setattr__(self, "devices", tuple(self.devices))

    @functools.cached_property
    def mesh(self) -> Mesh:
        """The 1-D mesh (axis ``"batch"``) the throws are split over."""
        return sharding.batch_mesh(self.devices)

    def why_not(self, aero, solver, dtype, conditions=None) -> str | None:
        return None

    def flights(self, x, conditions, aero, *, solver, t_max) -> Flight:
        return sharding.sharded_simulate(
            x, conditions, aero, mesh=self.mesh, chunk=self.chunk, solver=solver, t_max=t_max
        )

    def compile(self, fn: Callable) -> Callable:
        options = sharding.compiler_options(self.mesh)
        if jax.process_count() > 1:
            return Compiled(fn, sharding.replicated_call(fn, self.mesh, compiler_options=options))
        return Compiled(fn, jax.jit(fn, compiler_options=options))

    @property
    def n_devices(self) -> int:
        return int(self.mesh.devices.size)


@dataclasses.dataclass(frozen=True)
class Native(Backend):
    """The C kernel of :mod:`discus_jax.native` (``threads``: default
    :func:`~discus_jax.native.default_threads`): the inertial formulation with any step rule
    and any aerodynamic model whose prepared curve is a node table over AoA, hysteresis and
    vacuum included; float32 and float64; single-process CPU hosts. Differentiable once
    (:func:`~discus_jax.native.native_flight`: the kernel's forward-mode tangents of the 14
    design variables, ``jax.grad`` by transposing their product with the input's tangent),
    except with stall hysteresis (:func:`~discus_jax.native.gradient_unsupported_reason`)."""

    threads: int | None = None
    name: ClassVar[str] = "native"

    def __post_init__(self):
        t = self.threads
        if t is not None and (isinstance(t, bool) or not isinstance(t, int) or t < 1):
            raise ValueError(f"threads = {t!r}: valid values are integers >= 1, or None (one per core)")

    def why_not(self, aero, solver, dtype, conditions=None) -> str | None:
        why = _native.unsupported_reason(aero, solver=solver, dtype=dtype, conditions=conditions)
        return why or _native.unavailable_reason(dtype)

    def resolve(self, aero, solver, dtype, conditions=None) -> Backend:
        """``self``; ``ValueError`` for a configuration the kernel does not integrate, and
        :class:`~discus_jax.native.NativeUnavailable` (saying why) where it does not build."""
        why = _native.unsupported_reason(aero, solver=solver, dtype=dtype, conditions=conditions)
        if why:
            raise ValueError(f"backend {self!r}: {why}")
        _native.build.load(np.dtype(dtype).name)
        return self

    def flights(self, x, conditions, aero, *, solver, t_max) -> Flight:
        return _native.native_flight(x, conditions, aero, solver=solver, t_max=t_max, threads=self.threads)

    def compile(self, fn: Callable) -> Callable:
        # the JAX side (design in SI, the throws' curves and steps, the statistics) with XLA:CPU's options
        return Compiled(fn, jax.jit(fn, compiler_options=sharding.cpu_compiler_options()))

    @property
    def n_devices(self) -> int:
        return 1


@dataclasses.dataclass(frozen=True)
class Auto(Backend):
    """:class:`Native` on a single-process CPU host where the kernel builds and integrates the
    configuration, else :class:`XLA` (warning once when the kernel cannot be built)."""

    xla: XLA = XLA()
    native: Native = Native()
    name: ClassVar[str] = "auto"

    def why_not(self, aero, solver, dtype, conditions=None) -> str | None:
        return None

    def resolve(self, aero, solver, dtype, conditions=None) -> Backend:
        why = _native.unsupported_reason(aero, solver=solver, dtype=dtype, conditions=conditions)
        if why or jax.default_backend() != "cpu":
            return self.xla
        reason = _native.unavailable_reason(dtype)
        if reason is not None:
            if reason not in _warned:
                _warned.add(reason)
                warnings.warn(
                    f"discus_jax: the native CPU kernel is unavailable ({reason}); using the XLA path", stacklevel=3
                )
            return self.xla
        return self.native

    def flights(self, x, conditions, aero, *, solver, t_max) -> Flight:
        return self.resolve(aero, solver, x.dtype, conditions).flights(x, conditions, aero, solver=solver, t_max=t_max)

    def compile(self, fn: Callable) -> Callable:
        raise TypeError("Auto() is resolved for a configuration first (Auto().resolve(aero, solver, dtype))")

    @property
    def n_devices(self) -> int:
        raise TypeError("Auto() is resolved for a configuration first (Auto().resolve(aero, solver, dtype))")


#: The backends by the names the command line (``--backend``) and ``run.json`` use.
BACKENDS: dict[str, type[Backend]] = {cls.name: cls for cls in (XLA, Native, Auto)}


def gradient_backend(backend: Backend, aero: _aero.AeroModel, solver: Solver, dtype) -> Backend:
    """The concrete backend that differentiates this configuration for ``backend``: :class:`Auto`
    gives :class:`Native` where it would run it and the kernel's tangents cover it
    (:func:`~discus_jax.native.gradient_unsupported_reason`: no stall hysteresis), else
    :class:`XLA` (the reference, the accelerator path and reverse mode); any other backend is
    resolved as :meth:`Backend.resolve` resolves it, and a :class:`Native` whose tangents do not
    cover the configuration (stall hysteresis) is refused with ``ValueError`` saying why."""
    if isinstance(backend, Auto):
        chosen = backend.resolve(aero, solver, dtype)
        if isinstance(chosen, Native) and _native.gradient_unsupported_reason(aero, solver=solver, dtype=dtype):
            return backend.xla
        return chosen
    chosen = backend.resolve(aero, solver, dtype)
    if isinstance(chosen, Native):
        why = _native.gradient_unsupported_reason(aero, solver=solver, dtype=dtype)
        if why:
            raise ValueError(f"backend {chosen!r}: {why}")
    return chosen


def backend_from_name(name: str) -> Backend:
    """The default-constructed backend for a name in :data:`BACKENDS` (``ValueError`` otherwise)."""
    if name not in BACKENDS:
        raise ValueError(f"backend = {name!r}: valid values are {', '.join(map(repr, BACKENDS))}")
    return BACKENDS[name]()


@dataclasses.dataclass(eq=False)
class BatchSimulator:
    """What :func:`make_batch_simulator` returns: ``sim(X: float[B, 14]) -> Flight``.

    Attributes:
        fn: the call itself (host level: NumPy or JAX arrays in).
        backend: the resolved :class:`Backend` that runs it.
        dtype: the precision the designs are cast to.
    """

    fn: Callable[[Any], Flight]
    backend: Backend
    dtype: Any

    @property
    def n_devices(self) -> int:
        return self.backend.n_devices

    def __call__(self, x) -> Flight:
        return self.fn(x)

    def in_chunks(self, x, *, seconds: float = 1.0, progress: Callable[[int, int], None] | None = None) -> Flight:
        """The flights of ``x: float[B, 14]`` as NumPy arrays, in calls of about ``seconds`` each: a
        long batch shows its progress (``progress(done, total)`` after each call) and a Ctrl-C ends
        it after the call in flight. Every call takes 8,192 throws on the native kernel (a call
        costs it a few ms; one compiled shape spares a second trace and compile, about a second
        from outside); on XLA the first call does and the others a power of two sized from its rate
        (at most two compiled shapes). A short last call is padded with copies of its first row."""
        x = np.asarray(x)
        b, rows = len(x), 8192
        if b <= rows:
            out = jax.tree_util.tree_map(np.asarray, self(x)._replace(trajectory=None))
            if progress is not None:
                progress(b, b)
            return out
        parts, s = [], 0
        while s < b:
            t0 = time.perf_counter()
            xs = x[s : s + rows]
            n = len(xs)
            if n < rows:
                xs = np.concatenate([xs, np.repeat(xs[:1], rows - n, axis=0)])
            fl = jax.tree_util.tree_map(np.asarray, self(xs)._replace(trajectory=None))
            parts.append(jax.tree_util.tree_map(lambda a, k=n: a[:k], fl))
            s += n
            if progress is not None:
                progress(s, b)
            if len(parts) == 2 and not isinstance(self.backend, Native):  # the second call's rate sizes the rest
                rate = rows / max(time.perf_counter() - t0, 1e-9)
                rows = int(2 ** np.clip(np.round(np.log2(max(rate * seconds, 1.0))), 13, 20))
        return jax.tree_util.tree_map(lambda *a: np.concatenate(a), *parts)


def make_batch_simulator(
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    *,
    solver: Solver | None = None,
    t_max: float = DEFAULT_T_MAX,
    dtype=BATCH_DTYPE,
    backend: Backend = Auto(),
) -> BatchSimulator:
    """A compiled function ``X: float[B, 14] (Table 1 units) -> Flight`` of ``float[B]`` fields;
    called on a traced ``X`` (inside ``jax.jit``, ``jax.grad``, ``jax.jvp``) it is traced through,
    so user code differentiates it (on :class:`XLA`, and on :class:`Native` by the kernel's tangents).

    ``solver`` defaults to :data:`~discus_jax.solvers.DEFAULT_SOLVER` (the same default as
    :func:`~discus_jax.throw.simulate`); ``dtype`` (default float32,
    :data:`~discus_jax.defaults.BATCH_DTYPE`) sets the precision; ``backend`` (default
    :class:`Auto`) where the throws run: ``XLA(devices=..., chunk=...)``, ``Native(threads=...)``.
    The returned :class:`BatchSimulator` says which backend runs (``.backend``).

    Multi-host (:class:`XLA` after :func:`~discus_jax.sharding.init_distributed` in every
    process): each process calls the simulator with the same ``X``; the throws are split over
    all hosts' devices and every process gets the whole result (NumPy arrays).
    """
    if not isinstance(backend, Backend):
        raise ValueError(f"backend = {backend!r}: expected a backend object (XLA(), Native() or Auto())")
    check_t_max(t_max)
    if aero is None:
        aero = default_aero()
    solver = (DEFAULT_SOLVER if solver is None else solver).check()
    check_steps(solver, t_max)
    dtype = np.dtype(dtype)
    chosen = backend.resolve(aero, solver, dtype, conditions)
    run = chosen.compile(lambda xb: chosen.flights(xb, conditions, aero, solver=solver, t_max=t_max))

    def call(x) -> Flight:
        if isinstance(x, Tracer):  # inside a trace (jax.grad / jvp / vmap of user code): traced through
            return run(x.astype(dtype))
        return run(jnp.asarray(np.asarray(x), dtype=dtype) if jax.process_count() == 1 else np.asarray(x, dtype))

    return BatchSimulator(call, backend=chosen, dtype=dtype)
