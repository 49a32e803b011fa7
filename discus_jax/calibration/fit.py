"""The fit: residuals through the simulator, Levenberg-Marquardt, the Gauss-Newton / Laplace posterior.

Predictions
-----------
Each throw is flown by :func:`~discus_jax.throw.simulate` through the corrected model
(:mod:`.correction`) with :class:`~discus_jax.solvers.InertialLawsonRK4` at one fixed
step ``h`` and the ``"scan"`` loop recording the trajectory (XLA, differentiable). A
tracked time ``t`` is interpolated in its step ``[t_i, t_i + h]`` by the cubic Hermite
polynomial of the positions and velocities at both ends (``s = (t - t_i) / h``; the basis
of :mod:`discus_jax.contact`, O(h^4)); a time after the model's landing gives the landing
point. The landing point is the flight's own (ground contact inside the last step).

Residuals and unknowns
----------------------
With ``u = θ / σ_θ`` (the correction's whitened parameters) and ``v_i = ν_i / σ_ν`` (each
throw's nuisance offsets of named design variables, e.g. an unmeasured spin), the fit
minimises ::

    ½ Σ_i w_i (|L_i(u, v_i) - L_i^obs|² / σ_L² + Σ_j |P_i(t_ij; u, v_i) - P_ij^obs|² / σ_T²) + ½|u|² + ½ Σ_i |v_i|²

over observed coordinates only (``w_i`` is 1 for a calibrating throw, 0 for a held-out
one): the negative log-posterior under Gaussian observation noise and the Gaussian priors.
Levenberg-Marquardt (:class:`optimistix.LevenbergMarquardt`) solves it; its Jacobian
comes from :func:`jax.jacfwd` of each throw's residuals with respect to ``(u, v_i)``
(forward mode: a throw has ``P + Q`` inputs and hundreds of outputs), in one compiled
program (:func:`jacobian`) that the LM solve calls through :func:`jax.pure_callback` in a
:func:`jax.custom_jvp` (so the flight program is compiled once for every LM step, the
posterior and every fold, rather than once per copy in the solver's loop).

Posterior (Gauss-Newton / Laplace)
----------------------------------
At the solution, ``J`` the whitened Jacobian of ``[r; u; v]`` and ``A = JᵀJ`` the
posterior precision (the identity is the prior's share), ``Cov(u, v) = A⁻¹``; θ's is
``diag(σ_θ) Cov(u) diag(σ_θ)``. The eigenvalues ``λ`` of the precision of ``u`` alone (the
inverse of its marginal covariance) measure what the data add to the prior along each
eigenvector: ``λ = 1`` nothing, ``λ - 1`` the data's information in prior units. The
directions with ``λ < 2`` (the data add less than the prior; the posterior sd is above
``1 / sqrt 2`` of the prior's) are reported as not constrained by the data.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .. import aero as _aero
from ..dynamics import flight_params, wind_factor
from ..solvers import InertialLawsonRK4
from ..throw import Scan, simulate
from ..variables import Conditions, to_si
from .correction import Correction, corrected_model

__all__ = [
    "Problem",
    "Observations",
    "predict",
    "predictor",
    "aoa_range",
    "jacobian",
    "fit",
    "posterior",
    "Fit",
    "Posterior",
]


class Problem(NamedTuple):
    """What stays fixed in a calibration (static: hashable).

    Attributes:
        base: the base aerodynamic model (a :class:`~discus_jax.aero.Blended` interpolant).
        fine: its table on the fine AoA grid (:func:`~discus_jax.calibration.correction.fine_table`).
        corr: the correction's structure.
        nuisance: ``((design index, prior sd in Table 1 units), ...)`` per-throw offsets.
        conditions: the shared conditions (air, gravity, I_L, wind profile, sector); speed,
            release and wind come from each throw.
        h: the fixed step [s]; t_max: the scan's flight-time bound [s].
        sigma_landing, sigma_track: observation noise sd [m].
    """

    base: _aero.AeroModel
    fine: _aero.AeroTable
    corr: Correction
    nuisance: tuple[tuple[int, float], ...]
    conditions: Conditions
    h: float
    t_max: float
    sigma_landing: float
    sigma_track: float

    @property
    def n_nuisance(self) -> int:
        return len(self.nuisance)


class Observations(NamedTuple):
    """Per-throw arrays (N throws, M tracked points each, NaN where not observed)."""

    x: jax.Array  # [N, 14] Table 1 units
    speed: jax.Array  # [N]
    release: jax.Array  # [N, 3]
    wind: jax.Array  # [N, 3]
    landing: jax.Array  # [N, 2]
    t: jax.Array  # [N, M]
    pos: jax.Array  # [N, M, 3]


def _one(pb: Problem, support, theta, nu, x, speed, release, wind, t_obs):
    """One throw: ``(landing float[2], tracked positions float[M, 3], landed, flight time,
    AoA along the recorded flight float[S] [deg], valid bool[S])``; ``support``: the correction's
    ``(lo, hi)``, an argument so that one compiled program serves every support."""
    model = corrected_model(pb.base, pb.fine, pb.corr, theta, support)
    for j, (i, _) in enumerate(pb.nuisance):
        x = x.at[i].add(nu[j])
    cond = dataclasses.replace(
        pb.conditions, speed=speed, release=(release[0], release[1], release[2]), wind=(wind[0], wind[1], wind[2])
    )
    fl = simulate(x, cond, model, solver=InertialLawsonRK4(step=pb.h), t_max=pb.t_max, loop=Scan(), record=True)
    traj = fl.trajectory
    assert traj is not None
    y, h = traj.y, pb.h
    n = y.shape[0] - 1
    ok = jnp.isfinite(t_obs)
    s = jnp.where(ok, t_obs, 0.0) / h
    i = jnp.clip(jnp.floor(s), 0, n - 1).astype(jnp.int32)
    f = (s - i)[:, None]
    p0, p1 = y[i, 0:3], y[i + 1, 0:3]
    v0, v1 = y[i, 3:6] * h, y[i + 1, 3:6] * h
    f2, f3 = f * f, f * f * f
    herm = (2 * f3 - 3 * f2 + 1) * p0 + (f3 - 2 * f2 + f) * v0 + (-2 * f3 + 3 * f2) * p1 + (f3 - f2) * v1
    land = jnp.stack([fl.x, fl.y])
    ground = jnp.stack([fl.x, fl.y, jnp.zeros_like(fl.x)])
    track = jnp.where((jnp.where(ok, t_obs, 0.0) < fl.flight_time)[:, None], herm, ground[None, :])
    # the AoA along the flight (the correction's support is where the flights go)
    prm = flight_params(to_si(x), cond, model)
    k = wind_factor(prm, y[:, 2])
    v = y[:, 3:6] - prm.wind[None, :] * (1.0 if k is None else k[:, None])
    nn = y[:, 9:12]
    wn = jnp.sum(v * nn, axis=-1)
    hp = jnp.sqrt(jnp.sum((v - wn[:, None] * nn) ** 2, axis=-1) + 1e-18)
    return land, track, fl.landed, fl.flight_time, jnp.degrees(jnp.arctan2(wn, hp)), traj.valid


def predict(pb: Problem, theta, nu, obs: Observations, support=None):
    """All throws at ``theta: float[P]`` and ``nu: float[N, Q]`` (Table 1 units): ``(landing float[N, 2],
    track float[N, M, 3], landed bool[N], flight time float[N], AoA float[N, S], valid bool[N, S])``."""
    sup = jnp.asarray([pb.corr.lo, pb.corr.hi]) if support is None else support
    return jax.lax.map(lambda a: _one(pb, sup, theta, *a), (nu, obs.x, obs.speed, obs.release, obs.wind, obs.t))


def _static(pb: Problem) -> Problem:
    """``pb`` without its correction's support (an argument of the compiled programs): the cache key."""
    return pb._replace(corr=dataclasses.replace(pb.corr, lo=0.0, hi=0.0))


def _support(pb: Problem):
    return jnp.asarray([pb.corr.lo, pb.corr.hi], jnp.float64)


#: Compiler options of the calibration's programs: LLVM's expensive passes cost about a
#: third of the compile time and nothing measurable at run time here.
COMPILER_OPTIONS = {"xla_llvm_disable_expensive_passes": True}

_PREDICT: dict = {}


def predictor(pb: Problem):
    """:func:`predict` compiled (cached per problem, whatever its support): ``(theta, nu, obs) -> numpy arrays``."""
    key = _static(pb)
    if key not in _PREDICT:
        f = jax.jit(lambda theta, nu, obs, sup: predict(key, theta, nu, obs, sup), compiler_options=COMPILER_OPTIONS)
        _PREDICT[key] = f
    f = _PREDICT[key]
    sup = _support(pb)
    return lambda theta, nu, obs: tuple(np.asarray(a) for a in f(jnp.asarray(theta), jnp.asarray(nu), obs, sup))


def aoa_range(pb: Problem, obs: Observations, out=None) -> tuple[float, float]:
    """``(min, max)`` of the AoA [deg] the base flights visit (|AoA| for a symmetric table); ``out``:
    their :func:`predictor` output, if already flown."""
    if out is None:
        out = predictor(pb)(np.zeros(pb.corr.size), np.zeros((obs.x.shape[0], pb.n_nuisance)), obs)
    a = out[4][out[5]]
    if not pb.fine.signed:
        a = np.abs(a)
    return float(a.min()), float(a.max())


def _scales(pb: Problem):
    sd_t = jnp.asarray(pb.corr.sd())
    sd_n = jnp.asarray([s for _, s in pb.nuisance], dtype=sd_t.dtype)
    return sd_t, sd_n


def _resid_one(pb: Problem, support, u, v, w, x, speed, release, wind, land_obs, t_obs, pos_obs):
    """Whitened residuals of one throw, ``float[2 + 3M]`` (0 where not observed or ``w = 0``)."""
    sd_t, sd_n = _scales(pb)
    land, track = _one(pb, support, u * sd_t, v * sd_n, x, speed, release, wind, t_obs)[:2]
    rl = jnp.where(jnp.isfinite(land_obs), land - jnp.where(jnp.isfinite(land_obs), land_obs, 0.0), 0.0)
    rt = jnp.where(jnp.isfinite(pos_obs), track - jnp.where(jnp.isfinite(pos_obs), pos_obs, 0.0), 0.0)
    return w * jnp.concatenate([rl / pb.sigma_landing, jnp.ravel(rt) / pb.sigma_track])


_JACS: dict = {}


def jacobian(pb: Problem):
    """The compiled (cached per problem) ``(u, v, w, obs) -> (r float[N, R], J_u float[N, R, P],
    J_v float[N, R, Q])`` (numpy): :func:`jax.jacfwd` of each throw's whitened residuals with respect
    to ``(u, v_i)``, mapped over the throws. The one heavy program of a calibration: every LM step,
    the posterior and every fold run it."""
    key = _static(pb)
    if key not in _JACS:

        @functools.partial(jax.jit, compiler_options=COMPILER_OPTIONS)
        def jac_all(u, v, w, obs: Observations, sup):
            def one(u, v, *rest):
                r = _resid_one(key, sup, u, v, *rest)
                return r, r

            # lax.map, not vmap: XLA compiles the one-throw program (the vmapped one took over
            # ten times as long to compile), and each throw's tangents are batched anyway
            def throw(args):
                v_i, w_i, *rest = args

                def live(_):
                    return jax.jacfwd(one, argnums=(0, 1), has_aux=True)(u, v_i, w_i, *rest)

                def held_out(_):  # w = 0: its residuals and Jacobian are zero; skip the flight
                    return jax.tree_util.tree_map(jnp.zeros_like, jax.eval_shape(live, None))

                return jax.lax.cond(w_i != 0, live, held_out, None)

            return jax.lax.map(throw, (v, w, obs.x, obs.speed, obs.release, obs.wind, obs.landing, obs.t, obs.pos))

        _JACS[key] = jac_all
    jac_all, sup = _JACS[key], _support(pb)

    def call(u, v, w, obs):
        (ju, jv), r = jac_all(jnp.asarray(u), jnp.asarray(v), jnp.asarray(w, obs.x.dtype), obs, sup)
        return np.asarray(r), np.asarray(ju), np.asarray(jv)

    return call


def _residual_fn(pb: Problem, obs: Observations):
    """``fn((u, v), w) -> float[K]``: ``[data residuals; u; v]``. The data part and its Jacobian come
    from :func:`jacobian` through :func:`jax.pure_callback` inside a :func:`jax.custom_jvp`, so that the
    LM solve compiles only its own linear algebra and the flight program is compiled once."""
    jac = jacobian(pb)
    n, p, q = obs.x.shape[0], pb.corr.size, pb.n_nuisance
    rows, dt = 2 + 3 * obs.t.shape[1], obs.x.dtype
    shapes = (
        jax.ShapeDtypeStruct((n, rows), dt),
        jax.ShapeDtypeStruct((n, rows, p), dt),
        jax.ShapeDtypeStruct((n, rows, q), dt),
    )

    def host(u, v, w):
        return jac(u, v, w, obs)

    @jax.custom_jvp
    def data(u, v, w):
        return jax.pure_callback(host, shapes, u, v, w)[0]

    @data.defjvp
    def _data_jvp(primals, tangents):
        u, v, w = primals
        du, dv = tangents[0], tangents[1]
        r, ju, jv = jax.pure_callback(host, shapes, u, v, w)
        return r, jnp.einsum("nrp,p->nr", ju, du) + jnp.einsum("nrq,nq->nr", jv, dv)

    def fn(y, w):
        u, v = y
        return jnp.concatenate([jnp.ravel(data(u, v, w)), u, jnp.ravel(v)])

    return fn


class Fit(NamedTuple):
    """The LM solution (whitened ``u``, ``v``), its cost ``½|[r; u; v]|²`` and steps."""

    u: np.ndarray
    v: np.ndarray
    cost: float
    steps: int
    converged: bool


def fit(pb: Problem, obs: Observations, weights, *, max_steps: int = 60, rtol: float = 1e-3, atol: float = 1e-3) -> Fit:
    """Levenberg-Marquardt (:class:`optimistix.LevenbergMarquardt`) from the base (``u = v = 0``)
    on the throws with ``weights = 1``; ``rtol``, ``atol`` on the whitened unknowns (a change of
    1e-3 prior sd is far below the posterior's)."""
    n = obs.x.shape[0]
    # compile (and run) the flight Jacobian here, once: not first inside a callback, where the
    # solver's concurrent callbacks would each compile it
    jacobian(pb)(np.zeros(pb.corr.size), np.zeros((n, pb.n_nuisance)), weights, obs)
    fn = _residual_fn(pb, obs)
    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol)

    @jax.jit
    def run(w):
        y0 = (jnp.zeros(pb.corr.size, obs.x.dtype), jnp.zeros((n, pb.n_nuisance), obs.x.dtype))
        sol = optx.least_squares(fn, solver, y0, args=w, options={"jac": "fwd"}, max_steps=max_steps, throw=False)
        return sol.value, sol.stats["num_steps"], sol.result == optx.RESULTS.successful

    (u, v), steps, ok = run(jnp.asarray(weights, obs.x.dtype))
    u, v = np.asarray(u), np.asarray(v)
    r, _, _ = jacobian(pb)(u, v, weights, obs)
    cost = 0.5 * (float(np.sum(r * r)) + float(np.sum(u * u)) + float(np.sum(v * v)))
    return Fit(u, v, cost, int(steps), bool(ok))


class Posterior(NamedTuple):
    """Gauss-Newton / Laplace posterior at a fit (module docstring).

    Attributes:
        theta, theta_cov: θ and its covariance (coefficient units).
        nu, nu_sd: the nuisance offsets (Table 1 units, ``float[N, Q]``) and their sd.
        eigenvalues, eigenvectors: of the precision of u (whitened θ), ascending.
    """

    theta: np.ndarray
    theta_cov: np.ndarray
    nu: np.ndarray
    nu_sd: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray


def posterior(pb: Problem, obs: Observations, weights, f: Fit) -> Posterior:
    """The Laplace approximation at ``f`` (module docstring)."""
    _, ju, jv = jacobian(pb)(f.u, f.v, weights, obs)
    n, _, p = ju.shape
    q = jv.shape[2]
    a = np.eye(p + n * q)
    a[:p, :p] += np.einsum("nrp,nrs->ps", ju, ju)
    for i in range(n):
        sl = slice(p + i * q, p + (i + 1) * q)
        a[:p, sl] += ju[i].T @ jv[i]
        a[sl, :p] += jv[i].T @ ju[i]
        a[sl, sl] += jv[i].T @ jv[i]
    cov = np.linalg.inv(a)
    cov = 0.5 * (cov + cov.T)
    sd_t = pb.corr.sd()
    sd_n = np.array([s for _, s in pb.nuisance])
    cu = cov[:p, :p]
    lam, vec = np.linalg.eigh(np.linalg.inv(cu))
    return Posterior(
        theta=f.u * sd_t,
        theta_cov=sd_t[:, None] * cu * sd_t[None, :],
        nu=f.v * sd_n if q else np.zeros((n, 0)),
        nu_sd=np.sqrt(np.diag(cov)[p:]).reshape(n, q) * sd_n if q else np.zeros((n, 0)),
        eigenvalues=lam,
        eigenvectors=vec,
    )
