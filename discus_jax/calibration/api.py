"""``calibrate(...)``: read, check, fit, hold out, and the result object.

Held-out error, always: ``holdout=K`` keeps K throws (drawn with ``seed``) out of the fit
and predicts them with it; ``folds=K`` fits on all throws and, for the held-out figure,
K more times, each without one fold, predicting that fold (K-fold cross-validation;
``folds = N`` is leave-one-throw-out). A held-out throw's nuisance offsets stay at their
prior mean (its release as given): they cannot be fitted without its observations.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import aero as _aero
from .. import variables as V
from ..step_rule import AUTO_STEP, step_for
from ..throw import DEFAULT_T_MAX
from ..variables import Conditions, InputError
from .correction import COEFFICIENTS, Correction, corrected_table, fine_table
from .data import Throws, Track, read_throws, read_track
from .fit import Fit, Observations, Posterior, Problem, aoa_range, fit, posterior, predictor

__all__ = ["Settings", "Calibration", "calibrate", "split"]


@dataclasses.dataclass(frozen=True)
class Settings:
    """The choices of a calibration (defaults in parentheses).

    Attributes:
        n_basis: B-splines per coefficient (5).
        coefficients: the corrected coefficients (``cd, cl, cm``).
        prior_sd: σ of CD, CL, CM corrections (0.05, 0.1, 0.03), in the order of ``coefficients``.
        nuisance: ``((variable name, prior sd in Table 1 units), ...)`` per-throw unknowns (none).
        sigma_landing, sigma_track: observation noise sd [m] (0.05, 0.05).
        holdout: K throws held out (None), or folds: K-fold cross-validation (None: min(5, N)).
        seed: for the held-out draw (0).
        dt: the fixed step [s], or None: the smallest of the throws' step-rule steps.
        aoa_support: the correction's AoA range [deg], or None: the visited range ± max(5°, 10 %).
        max_steps: LM steps (60).
    """

    n_basis: int = 5
    coefficients: tuple[str, ...] = COEFFICIENTS
    prior_sd: tuple[float, ...] = (0.05, 0.1, 0.03)
    nuisance: tuple[tuple[str, float], ...] = ()
    sigma_landing: float = 0.05
    sigma_track: float = 0.05
    holdout: int | None = None
    folds: int | None = None
    seed: int = 0
    dt: float | None = None
    aoa_support: tuple[float, float] | None = None
    max_steps: int = 60

    def check(self, n: int) -> Settings:
        if not (isinstance(self.n_basis, int) and 1 <= self.n_basis <= 30):
            raise InputError(f"--basis = {self.n_basis}: valid range is [1, 30]")
        if (
            not self.coefficients
            or any(c not in COEFFICIENTS for c in self.coefficients)
            or len(set(self.coefficients)) != len(self.coefficients)
        ):
            raise InputError(f"--coefficients = {','.join(self.coefficients)}: a subset of cd, cl, cm")
        if len(self.prior_sd) != len(self.coefficients) or not all(np.isfinite(s) and s > 0 for s in self.prior_sd):
            raise InputError(
                f"--prior-sd = {self.prior_sd}: one sd > 0 per corrected coefficient ({', '.join(self.coefficients)})"
            )
        for name, sd in self.nuisance:
            try:
                V.index(name)
            except KeyError:
                raise InputError(
                    f"--nuisance {name}={sd:g}: unknown design variable; known: {', '.join(V.NAMES)}"
                ) from None
            if not (np.isfinite(sd) and sd > 0):
                raise InputError(
                    f"--nuisance {name}={sd:g}: the prior sd must be > 0 ({V.VARIABLES[V.index(name)].unit})"
                )
        for flag, s in (("--sigma-landing", self.sigma_landing), ("--sigma-track", self.sigma_track)):
            if not (np.isfinite(s) and s > 0):
                raise InputError(f"{flag} = {s:g} m: valid range is (0, inf) m")
        if self.holdout is not None and self.folds is not None:
            raise InputError("--holdout and --folds: give one of them")
        if n < 2:
            raise InputError(f"the throws file has {n} throw(s): a held-out error needs at least 2")
        if self.holdout is not None and not (1 <= self.holdout <= n - 1):
            raise InputError(f"--holdout = {self.holdout}: valid range is [1, {n - 1}] ({n} throws)")
        if self.folds is not None and not (2 <= self.folds <= n):
            raise InputError(f"--folds = {self.folds}: valid range is [2, {n}] ({n} throws)")
        if self.dt is not None and not (np.isfinite(self.dt) and 0 < self.dt <= 0.02):
            raise InputError(f"--dt = {self.dt:g} s: valid range is (0, 0.02] s")
        if self.aoa_support is not None:
            lo, hi = self.aoa_support
            if not (-90 <= lo < hi <= 90):
                raise InputError(f"--aoa-support = {lo:g} {hi:g} deg: need -90 <= LO < HI <= 90")
        if not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise InputError(f"--max-steps = {self.max_steps}: valid range is [1, inf)")
        return self


def split(n: int, s: Settings) -> tuple[np.ndarray, list[np.ndarray]]:
    """``(calibrating mask bool[N], held-out index sets)``: with ``holdout`` one set (the final fit
    leaves it out), with ``folds`` K sets (the final fit takes all throws)."""
    perm = np.random.default_rng(s.seed).permutation(n)
    if s.holdout is not None:
        test = np.sort(perm[: s.holdout])
        mask = np.ones(n, bool)
        mask[test] = False
        return mask, [test]
    k = s.folds if s.folds is not None else min(5, n)
    return np.ones(n, bool), [np.sort(f) for f in np.array_split(perm, k)]


class Calibration(NamedTuple):
    """Everything a calibration found (:mod:`discus_jax.calibration.report` writes it).

    ``before`` / ``after`` / ``held_out`` are ``(landing float[N, 2], track float[N, M, 3])``
    predictions of the base model, the final fit (in sample for calibrating throws) and the
    fits that did not see each throw (NaN for throws never held out).
    """

    throws: Throws
    track: Track
    problem: Problem
    settings: Settings
    calibrating: np.ndarray
    held_out_sets: list[np.ndarray]
    fit: Fit
    posterior: Posterior
    table: _aero.AeroTable
    before: tuple[np.ndarray, np.ndarray]
    after: tuple[np.ndarray, np.ndarray]
    held_out: tuple[np.ndarray, np.ndarray]
    visited_aoa: tuple[float, float]
    cv_fits: list[Fit]
    wall_s: float


def _observations(th: Throws, tr: Track) -> Observations:
    f = lambda a: jnp.asarray(a, jnp.float64)  # noqa: E731
    return Observations(f(th.x), f(th.speed), f(th.release), f(th.wind), f(th.landing), f(tr.t), f(tr.pos))


def _steps(th: Throws, cond: Conditions, base: _aero.AeroModel) -> np.ndarray:
    """Each throw's step-rule step under the base model [s]."""

    def one(x, speed, release, wind):
        c = dataclasses.replace(
            cond, speed=speed, release=tuple(release[i] for i in range(3)), wind=tuple(wind[i] for i in range(3))
        )
        return step_for(V.to_si(x), c, AUTO_STEP, base)

    return np.asarray(
        jax.jit(jax.vmap(one))(*(jnp.asarray(a, jnp.float64) for a in (th.x, th.speed, th.release, th.wind)))
    )


def calibrate(
    throws: str | Path | Throws,
    track: str | Path | Track | None = None,
    base: _aero.AeroModel | None = None,
    settings: Settings = Settings(),
    conditions: Conditions = Conditions(),
    progress=None,
) -> Calibration:
    """Calibrate ``base`` (default: the shipped model) to observed throws (module docstrings of
    :mod:`discus_jax.calibration`). ``conditions`` gives the air, gravity, I_L, the wind profile and the
    wind of throws whose file has none; each throw's speed, release and wind come from ``throws``."""
    t0 = time.perf_counter()
    say = progress or (lambda *a: None)
    base = _aero.default_model() if base is None else base
    if not isinstance(base.interp, _aero.Blended) or base.hysteresis or not base.enabled:
        raise InputError("calibrate needs a blended interpolant (--interp rbf, spline or shepard), without hysteresis")
    th = throws if isinstance(throws, Throws) else read_throws(throws, wind=conditions.wind)
    tr = Track.empty(len(th)) if track is None else (track if isinstance(track, Track) else read_track(track, th))
    s = settings.check(len(th))
    if np.all(np.isnan(th.landing)) and tr.count() == 0:
        raise InputError(f"throws file {th.path}: no observation (no landing_x_m/landing_y_m and no track file)")
    steps = _steps(th, conditions, base)
    h = float(np.min(steps)) if s.dt is None else float(s.dt)
    last = float(np.nanmax(np.where(np.isfinite(tr.t), tr.t, 0.0))) if tr.t.size else 0.0
    t_max = float(min(120.0, max(DEFAULT_T_MAX, last + 1.0)))  # the scan skips the steps after landing
    fine = fine_table(base.table)
    fine_base = dataclasses.replace(base, table=fine)
    nuis = tuple((V.index(n), float(sd)) for n, sd in s.nuisance)
    pb0 = Problem(
        fine_base,
        fine,
        Correction(0.0, 90.0, s.n_basis, s.coefficients, s.prior_sd),
        nuis,
        conditions,
        h,
        t_max,
        s.sigma_landing,
        s.sigma_track,
    )
    obs = _observations(th, tr)
    base_pred = predictor(pb0)(np.zeros(pb0.corr.size), np.zeros((len(th), len(nuis))), obs)
    for k in np.nonzero(~base_pred[2])[0]:
        raise InputError(
            f"throws file {th.path}, line {th.lines[k]}, column 'throw': throw {th.ids[k]!r} does not land within "
            f"{t_max:g} s under the base model (its release cannot be flown); check its design and speed"
        )
    visited = aoa_range(pb0, obs, base_pred)
    if s.aoa_support is None:
        lo, hi = visited
        m = max(5.0, 0.1 * (hi - lo))
        lo, hi = max(fine.aoa_low, lo - m), min(90.0, hi + m)
    else:
        lo, hi = s.aoa_support
    if not fine.signed and lo < 0:
        raise InputError(f"--aoa-support {lo:g} {hi:g}: a symmetric table's correction is over |AoA| in [0, 90]")
    pb = pb0._replace(corr=Correction(float(lo), float(hi), s.n_basis, s.coefficients, s.prior_sd))
    say(
        f"{len(th)} throws, {int(np.sum(np.isfinite(th.landing[:, 0])))} landing points, {tr.count()} tracked coordinates; "
        f"step {h * 1e3:g} ms, t_max {t_max:.2f} s; AoA visited {visited[0]:.1f}..{visited[1]:.1f} deg, "
        f"correction on {lo:.1f}..{hi:.1f} deg, {pb.corr.size} coefficients"
        + (f" + {len(nuis)} per throw" if nuis else "")
    )
    mask, sets = split(len(th), s)
    n = len(th)
    zero_nu = np.zeros((n, len(nuis)))
    pred = predictor(pb)  # the same compiled program as pb0's (the support is an argument)
    before = base_pred
    t_fit = time.perf_counter()
    say(f"[{t_fit - t0:.0f} s] base flights done; fitting {int(mask.sum())} throws")
    f_final = fit(pb, obs, mask.astype(float), max_steps=s.max_steps)
    say(
        f"[{time.perf_counter() - t0:.0f} s] fit: {f_final.steps} LM steps, cost {f_final.cost:.2f}"
        + ("" if f_final.converged else " (not converged)")
    )
    post = posterior(pb, obs, mask.astype(float), f_final)
    after = pred(post.theta, post.nu, obs)
    held = (np.full((n, 2), np.nan), np.full(tr.pos.shape, np.nan))
    cv_fits = []
    for j, test in enumerate(sets):
        if s.holdout is not None:
            theta = post.theta
        else:
            w = np.ones(n)
            w[test] = 0.0
            fj = fit(pb, obs, w, max_steps=s.max_steps)
            cv_fits.append(fj)
            theta = fj.u * pb.corr.sd()
            say(f"[{time.perf_counter() - t0:.0f} s] fold {j + 1}/{len(sets)}: {fj.steps} LM steps")
        lp, tp = pred(theta, zero_nu, obs)[:2]
        held[0][test], held[1][test] = lp[test], tp[test]
    table = corrected_table(fine, pb.corr, post.theta, np)
    cd = table.coeffs[..., 0]
    if cd.min() < 0:  # a drag coefficient below zero would make an invalid table
        table = _aero.table_from_curves(
            table.geometry,
            table.aoa_deg,
            np.concatenate([np.maximum(table.coeffs[..., :1], 0.0), table.coeffs[..., 1:]], -1),
            signed=table.signed,
            source="calibrated",
        )
    return Calibration(
        throws=th, track=tr, problem=pb, settings=s, calibrating=mask, held_out_sets=sets, fit=f_final,
        posterior=post, table=table,
        before=(np.asarray(before[0]), np.asarray(before[1])),
        after=(np.asarray(after[0]), np.asarray(after[1])),
        held_out=held, visited_aoa=visited, cv_fits=cv_fits, wall_s=time.perf_counter() - t0,
    )  # fmt: skip
