"""The refinement loop: optax steps on the free coordinates' latent, for one design or a whole front.

One jitted step (:func:`_make_step`) takes the value and gradient of an SAA objective
(:mod:`discus_jax.refinement.objectives`) with respect to the latent of the free coordinates
(:class:`~discus_jax.refinement.box.Free`), and an optax update wrapped in
``optax.apply_if_finite`` (a step whose gradient is not finite is skipped, the optimizer's
state kept). :func:`refine` runs it for one design; :func:`polish_front` runs the same step
``vmap``-ped over a front's members, each for its own :class:`Chebyshev` weight. The loop over
steps (:func:`_iterate`) is the same Python loop for both: it records every iterate, and one
more evaluation values the last.

The refinement flies at a fixed step (inertial formulation; the distance is smooth in x, while
the per-throw step rule is piecewise constant, hence discontinuous where it switches), on the
backend :func:`discus_jax.batch.gradient_backend` picks for ``RefineConfig.backend`` (default
:class:`~discus_jax.batch.Auto`): on a CPU the native kernel, differentiated by its forward-mode
tangents of the 14 design variables (one kernel pass per SAA set and step), else XLA's scan loop
in reverse mode (the reference). The result is then estimated out of sample
(:mod:`discus_jax.refinement.evaluation`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .. import aero as _aero
from .. import defaults
from ..batch import Auto, Backend, gradient_backend
from ..objectives import f2 as _f2
from ..robustness import MonteCarlo, perturbations
from ..solvers import InertialLawsonRK4
from ..variables import N_VARS, Conditions, InputError
from .box import GA_BOX, Box, Free
from .objectives import Chebyshev, ExpectedLegal, Objective, Robust, chebyshev_weight, make_saa_objective, saa_throws

__all__ = [
    "LBFGS",
    "Adam",
    "PolishResult",
    "RefineConfig",
    "RefineHistory",
    "RefineResult",
    "polish_front",
    "refine",
    "refine_keys",
    "saa_perturbations",
]


@dataclasses.dataclass(frozen=True)
class Adam:
    """optax Adam on the latent after clipping the global gradient norm (sector-edge spikes)."""

    learning_rate: float = 0.05
    clip_norm: float = 1.0
    name: str = "adam"

    def transform(self) -> optax.GradientTransformation:
        return optax.chain(optax.clip_by_global_norm(self.clip_norm), optax.adam(self.learning_rate))

    def evaluations(self, state) -> int:
        """Objective (value and gradient) evaluations spent by one step."""
        return 1


@dataclasses.dataclass(frozen=True)
class LBFGS:
    """optax L-BFGS with its zoom line search (each line-search step is one more evaluation)."""

    memory_size: int = 10
    name: str = "lbfgs"

    def transform(self) -> optax.GradientTransformation:
        return optax.lbfgs(memory_size=self.memory_size)

    def evaluations(self, state) -> int:
        return 1 + int(optax.tree_utils.tree_get(state, "num_linesearch_steps"))


class RefineConfig(NamedTuple):
    """Settings of one refinement (defaults: :mod:`discus_jax.defaults`).

    Attributes:
        objective: :class:`Distance`, :class:`ExpectedLegal` or :class:`Robust`.
        optimizer: :class:`Adam` or :class:`LBFGS`.
        steps: optimizer steps.
        mc_samples: n of the SAA set (unused by :class:`Distance`).
        seed: root of :func:`refine_keys`.
        tau: smoothing width of the sector indicator [m].
        dt: fixed integration step during refinement [s].
        t_max: flight-time bound during refinement [s] (a throw not landed counts 0 m).
        backend: where the SAA throws fly and are differentiated (:func:`~discus_jax.batch.gradient_backend`:
            ``Auto()`` the native kernel's tangents on a CPU where they cover the model, else XLA).
    """

    objective: Objective = ExpectedLegal()
    optimizer: Adam | LBFGS = Adam()
    steps: int = defaults.REFINE_STEPS
    mc_samples: int = defaults.REFINE_MC_SAMPLES
    seed: int = 0
    tau: float = defaults.SECTOR_TAU
    dt: float = defaults.REFINE_DT
    t_max: float = defaults.REFINE_T_MAX
    backend: Backend = Auto()

    def gradient_backend(self, aero: _aero.AeroModel, dtype) -> Backend:
        """The resolved backend the SAA throws fly on (:func:`~discus_jax.batch.gradient_backend`)."""
        return gradient_backend(self.backend, aero, InertialLawsonRK4(step=self.dt), dtype)

    def validate(self) -> RefineConfig:
        if int(self.steps) < 1:
            raise InputError(f"--steps = {self.steps}: valid range is [1, inf)")
        if int(self.mc_samples) < 2:
            raise InputError(f"--mc-samples = {self.mc_samples}: valid range is [2, inf) (eq 18 divides by n - 1)")
        if not (math.isfinite(self.tau) and self.tau > 0):
            raise InputError(f"--sector-tau = {self.tau:g} m: valid range is (0, inf) m")
        if not (math.isfinite(self.dt) and 0 < self.dt <= 0.1):
            raise InputError(f"--refine-dt = {self.dt:g} s: valid range is (0, 0.1] s")
        if not (math.isfinite(self.t_max) and 0 < self.t_max <= 120):
            raise InputError(f"--refine-t-max = {self.t_max:g} s: valid range is (0, 120] s")
        if isinstance(self.objective, Robust) and not (math.isfinite(self.objective.lam) and self.objective.lam >= 0):
            raise InputError(f"--lambda = {self.objective.lam:g}: valid range is [0, inf)")
        opt = self.optimizer
        if isinstance(opt, Adam):
            if not (math.isfinite(opt.learning_rate) and opt.learning_rate > 0):
                raise InputError(f"--lr = {opt.learning_rate:g}: valid range is (0, inf)")
            if not (math.isfinite(opt.clip_norm) and opt.clip_norm > 0):
                raise InputError(f"--clip = {opt.clip_norm:g}: valid range is (0, inf)")
        return self

    def transform(self) -> optax.GradientTransformation:
        """The optimizer's transformation, skipping non-finite steps (``optax.apply_if_finite``:
        it tests the gradient; a non-finite value comes with a non-finite gradient here)."""
        return optax.apply_if_finite(self.optimizer.transform(), max_consecutive_errors=int(self.steps) + 1)


def refine_keys(seed: int):
    """``(saa_key, fresh_key)``: two independent keys split from ``jax.random.key(seed)``.

    The SAA set is drawn from the first, the out-of-sample re-estimation from the second.
    """
    saa, fresh = jax.random.split(jax.random.key(int(seed)))
    return saa, fresh


def saa_perturbations(key, n: int, dtype=jnp.float64):
    """``δ: float[n, 14]`` in [-1, 1] (independent uniforms, as :func:`~discus_jax.robustness.perturbations`)."""
    return perturbations(key, 1, int(n), MonteCarlo(), dtype=dtype)[0]


def _make_step(J: Callable, tx, free: Free):
    """One step on the latent ``zf`` of the free coordinates: ``(zf, state, x0, *params) ->
    (zf_new, state_new, value, aux, |grad|, finite)`` for ``J(x, *params) -> (value, aux)``."""

    def Jz(zf, x0, *params):
        return J(free.design(zf, x0), *params)

    value_and_grad = jax.value_and_grad(Jz, has_aux=True)

    def step(zf, state, x0, *params):
        (v, aux), g = value_and_grad(zf, x0, *params)
        updates, new_state = tx.update(g, state, zf, value=v, grad=g, value_fn=lambda zz: Jz(zz, x0, *params)[0])
        return zf + updates, new_state, v, aux, jnp.sqrt(jnp.sum(g * g)), jnp.all(jnp.isfinite(g))

    return step


def _iterate(step, zf, state, args, steps: int, on_step=None):
    """``steps`` calls of the jitted ``step`` from ``(zf, state)``, then one more that values the last
    iterate (its update discarded). Returns ``(latents [S+1, ...], outputs per call [S+1], states
    [S+1] (after each call), compile_s)``; ``on_step(k, outputs, state)`` after each step."""
    zs, outs, states = [zf], [], []
    t0 = time.perf_counter()
    compile_s = 0.0
    for k in range(int(steps) + 1):
        zf_new, state_new, *out = step(zf, state, *args)
        if k == 0:
            jax.block_until_ready(zf_new)
            compile_s = time.perf_counter() - t0
        outs.append(out)
        states.append(state_new)
        if k == int(steps):
            break
        zf, state = zf_new, state_new
        zs.append(zf)
        if on_step is not None:
            on_step(k, out, state_new)
    return zs, outs, states, compile_s


def _nonfinite(state) -> np.ndarray:
    """Steps ``optax.apply_if_finite`` skipped (its ``total_notfinite``)."""
    return np.asarray(state.total_notfinite)


class RefineHistory(NamedTuple):
    """Per step 0..S (0 = start): ``value float[S+1]`` (SAA objective), ``distance float[S+1]``
    (nominal, fixed step), ``g1 float[S+1]``, ``grad_norm float[S+1]`` (in z), ``u float[S+1, 14]``
    (box-normalized design), ``evaluations int[S+1]`` (cumulative objective evaluations)."""

    value: np.ndarray
    distance: np.ndarray
    g1: np.ndarray
    grad_norm: np.ndarray
    u: np.ndarray
    evaluations: np.ndarray


class RefineResult(NamedTuple):
    """Result of :func:`refine` (designs in Table 1 units, ``float[14]``).

    Attributes:
        x_start: the start as given.
        x_end: the iterate with the lowest SAA objective (the start if none is lower).
        x_last: the last iterate.
        best_step: step of ``x_end``.
        history: :class:`RefineHistory`.
        trajectories: trajectories flown (each evaluation: 1 + n, or 1 for :class:`Distance`).
        nonfinite_steps: steps whose gradient was not finite (update skipped).
        compile_s, wall_s: first step's compilation, and the whole refinement [s].
        delta: the SAA set ``float[n, 14]``.
    """

    x_start: np.ndarray
    x_end: np.ndarray
    x_last: np.ndarray
    best_step: int
    history: RefineHistory
    trajectories: int
    nonfinite_steps: int
    compile_s: float
    wall_s: float
    delta: np.ndarray


def _prepare(x0, aero, config: RefineConfig, fixed, box: Box):
    config = config.validate()
    if aero is None:
        aero = _aero.default_model()
    fixed = np.zeros(N_VARS, bool) if fixed is None else np.asarray(fixed, bool)
    X0 = np.atleast_2d(np.asarray(x0, dtype=float))
    for x in X0:
        box.check(x, fixed)
    dtype = jnp.result_type(float)
    delta = saa_perturbations(refine_keys(config.seed)[0], config.mc_samples, dtype)
    return config, aero, fixed, dtype, delta


def refine(
    x0,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    config: RefineConfig = RefineConfig(),
    *,
    fixed=None,
    box: Box = GA_BOX,
    progress: Callable[[int, float, dict], None] | None = None,
) -> RefineResult:
    """Minimize ``config.objective``'s SAA from ``x0: float[14]`` (Table 1 units) with optax.

    ``fixed: bool[14]`` (default none) keeps variables at their start value; only the others
    are optimized. The start's free variables must lie in ``box``. ``progress(step, value, aux)``
    is called after every step. Runs in the dtype of the SAA set: float64 when
    ``jax_enable_x64`` is on.
    """
    config, aero, fixed, dtype, delta = _prepare(x0, aero, config, fixed, box)
    x0 = np.asarray(x0, dtype=float)
    J = make_saa_objective(
        config.objective,
        delta,
        conditions,
        aero,
        tau=config.tau,
        dt=config.dt,
        t_max=config.t_max,
        backend=config.gradient_backend(aero, dtype),
    )
    free = Free.of(fixed, box)
    tx = config.transform()
    step = jax.jit(_make_step(lambda x: J(x), tx, free))
    x0j = jnp.asarray(x0, dtype)
    zf = free.latent(x0j)
    t0 = time.perf_counter()

    def on_step(k, out, state):
        if progress is not None:
            v, aux, gn, _ = out
            progress(k, float(v), {key: float(a) for key, a in aux.items()} | {"grad_norm": float(gn)})

    zs, outs, states, compile_s = _iterate(step, zf, tx.init(zf), (x0j,), config.steps, on_step)
    wall = time.perf_counter() - t0
    xs = np.array(jax.vmap(lambda z: free.design(z, x0j))(jnp.stack(zs)))
    xs[:, fixed] = x0[fixed]
    inner = [s.inner_state for s in states[:-1]]
    evals = np.cumsum([config.optimizer.evaluations(s) for s in inner] + [1])
    vals = np.asarray([float(o[0]) for o in outs])
    lo, span = np.asarray(box.low), np.asarray(box.high) - np.asarray(box.low)
    best = int(np.nanargmin(np.where(np.isfinite(vals), vals, np.inf)))
    per_eval = (1 + int(config.mc_samples)) if config.objective.uses_samples else 1
    hist = RefineHistory(
        value=vals,
        distance=np.asarray([float(o[1]["distance"]) for o in outs]),
        g1=np.asarray([float(o[1]["g1"]) for o in outs]),
        grad_norm=np.asarray([float(o[2]) for o in outs]),
        u=(xs - lo) / span,
        evaluations=evals,
    )
    return RefineResult(
        x_start=x0,
        x_end=xs[best],
        x_last=xs[-1],
        best_step=best,
        history=hist,
        trajectories=int(evals[-1]) * per_eval,
        nonfinite_steps=int(_nonfinite(states[-2])) if len(states) > 1 else 0,
        compile_s=compile_s,
        wall_s=wall,
        delta=np.asarray(delta),
    )


class PolishResult(NamedTuple):
    """Result of :func:`polish_front` for k members (Table 1 units).

    Attributes:
        x_start, x_end: ``float[k, 14]``; ``x_end`` is each member's iterate with the lowest SAA objective
            among those whose nominal throw lands in the sector (if the start's does).
        weights: ``float[k]`` Chebyshev weights (:func:`chebyshev_weight` of the start on the SAA set).
        value: ``float[S+1, k]`` SAA objective per step (0 = start).
        best_step: ``int[k]``.
        trajectories: flown while polishing, ``(1 + S + 1) k (1 + n)`` (weights, S steps, last value).
        nonfinite_steps: member-steps with a non-finite gradient (update skipped).
        compile_s, wall_s: first step's compilation, and the whole polish [s].
    """

    x_start: np.ndarray
    x_end: np.ndarray
    weights: np.ndarray
    value: np.ndarray
    best_step: np.ndarray
    trajectories: int
    nonfinite_steps: int
    compile_s: float
    wall_s: float


def polish_front(
    X0,
    conditions: Conditions = Conditions(),
    aero: _aero.AeroModel | None = None,
    config: RefineConfig = RefineConfig(),
    *,
    fixed=None,
    box: Box = GA_BOX,
    progress: Callable[[int, np.ndarray], None] | None = None,
) -> PolishResult:
    """Refine every member of a front ``X0: float[k, 14]`` for its own :class:`Chebyshev` objective.

    Member j's weight ``w_j`` is :func:`chebyshev_weight` of its SAA distance and F2 at the start;
    then ``config.steps`` Adam steps (``config.optimizer`` must be :class:`Adam`; clipping per
    member) on the SAA set of ``refine_keys(config.seed)``: :func:`refine`'s step ``vmap``-ped over
    the members in one compiled call. ``config.objective`` is not used. ``progress(step, values
    float[k])`` after every step.
    """
    if not isinstance(config.optimizer, Adam):
        raise InputError(f"--optimizer {config.optimizer.name}: the front polish runs Adam (one step for all members)")
    config, aero, fixed, dtype, delta = _prepare(X0, aero, config, fixed, box)
    X0 = np.atleast_2d(np.asarray(X0, dtype=float))
    k = X0.shape[0]
    backend = config.gradient_backend(aero, dtype)

    def throws(x):
        return saa_throws(x, delta, conditions, aero, tau=config.tau, dt=config.dt, t_max=config.t_max, backend=backend)

    def J(x, w):
        t = throws(x)
        return Chebyshev(w=w).value(t), t.landed[0] & (t.g1[0] > 0)

    free = Free.of(fixed, box)
    tx = config.transform()
    step = jax.jit(jax.vmap(_make_step(J, tx, free)))
    t0 = time.perf_counter()
    X0j = jnp.asarray(X0, dtype)
    start = jax.jit(jax.vmap(throws))(X0j)
    dc, lc = np.asarray(start.distance[:, 0]), np.asarray(start.legal[:, 0])
    f2 = np.asarray(_f2(start.distance[:, 0], start.distance[:, 1:]))
    W = jnp.asarray(chebyshev_weight(np.minimum(dc, 2 * lc), f2), dtype)
    Zf = free.latent(X0j)

    def on_step(s, out, state):
        if progress is not None:
            progress(s, np.asarray(out[0]))

    zs, outs, states, compile_s = _iterate(step, Zf, jax.vmap(tx.init)(Zf), (X0j, W), config.steps, on_step)
    value = np.asarray([np.asarray(o[0]) for o in outs])  # [S+1, k]
    legal = np.asarray([np.asarray(o[1]) for o in outs])
    # the best iterate; one whose nominal throw lands in the sector (at the fixed step) where the start's does
    ok = np.isfinite(value) & (legal | ~legal[:1])
    best = np.argmin(np.where(ok, value, np.inf), axis=0)
    X_path = np.array(jax.vmap(jax.vmap(free.design))(jnp.stack(zs), jnp.broadcast_to(X0j, (len(zs), k, N_VARS))))
    X_path[0] = X0  # the start itself, not its round trip through z
    X_path[:, :, fixed] = X0[:, fixed]
    per = k * (1 + int(config.mc_samples))
    return PolishResult(
        x_start=X0,
        x_end=X_path[best, np.arange(k)],
        weights=np.asarray(W),
        value=value,
        best_step=best,
        trajectories=(int(config.steps) + 2) * per,
        nonfinite_steps=int(np.sum(_nonfinite(states[-2]))) if len(states) > 1 else 0,
        compile_s=compile_s,
        wall_s=time.perf_counter() - t0,
    )
