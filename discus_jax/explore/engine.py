"""The explorer's one door into discus-jax: every call from the page's server into the library.

Only these public names are used (so that a restructuring of the package re-points
this one file): :func:`discus_jax.simulate` (one throw; ``loop=While()`` for its
outputs, ``record=True`` for the trajectory), :func:`discus_jax.make_batch_simulator`,
:func:`discus_jax.make_robust_evaluator`, :func:`discus_jax.sensitivity`,
:func:`discus_jax.refine` with :class:`discus_jax.RefineConfig`, and
:mod:`discus_jax.variables` (``VARIABLES``, ``NAMES``, ``SWEET_SPOT``, ``GA_LOW``,
``GA_HIGH``, ``validate_design``, ``Conditions.validate``, ``InputError``, ``as_dict``).

What each answer is (all in float64, the command line's precision, so the page shows
what ``discus-jax simulate`` / ``robustness`` / ``sensitivity`` print):

* :meth:`Engine.throw`: the outputs of one throw (eqs 17, 19-20) and its trajectory.
  The outputs come from the recorded flight, the same scan loop ``discus-jax simulate``
  flies; its length is ``t_max`` over the smallest step, so the trajectory is recorded
  with the shortest ``t_max`` of :data:`RECORD_T_MAX` that the throw's flight time (from
  a ``while`` flight, a few ms) fits in: the same steps, a shorter tail of dead steps.
* :meth:`Engine.robustness`: F2 (eq 18), mean distance, the expected legal distance (a foul
  scores 0 m) and the foul fraction with their standard errors from the robust evaluator on
  ``n`` fresh perturbed throws (a new seed per call, returned, so ``discus-jax robustness
  --seed S`` repeats it).
* :meth:`Engine.sensitivity`, :meth:`Engine.refine`: the library's, with a fresh seed.

Conditions are an argument of the compiled single-throw functions (a pytree), so a
change of wind or speed does not recompile them; the batch simulator and the robust
evaluator are built per conditions and kept (:class:`_Cache`).
"""

from __future__ import annotations

import math
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import jax
import jax.numpy as jnp
import numpy as np

import discus_jax
from discus_jax import variables as V

from .labels import unit_text, variable_label

__all__ = ["RECORD_T_MAX", "Engine", "InputError", "NOT_RESOLVED", "new_seed", "variables"]

#: :mod:`discus_jax.variables`, for the explorer's other modules (which import nothing else of the package).
variables = V
InputError = V.InputError

#: ``t_max`` [s] of the recorded flights, shortest first; a throw longer than the last
#: (or not landed) is recorded with :func:`discus_jax.simulate`'s own ``t_max``.
RECORD_T_MAX = (3.0, 4.5, 6.0)
#: A throw is recorded with a ``t_max`` at least this much [s] beyond its flight time.
_MARGIN = 0.1
#: At most this many trajectory samples go to the page.
_MAX_POINTS = 400

#: ``discus-jax simulate``'s message for a throw the integrator's step does not resolve.
NOT_RESOLVED = (
    "is not resolved: the integrator's step cannot follow it, so it has no distance "
    "(spin or wobble rates --r/--p/--q, --speed or --rho far outside a human throw?)"
)


def new_seed() -> int:
    """A fresh random seed (31 bits) for a new set of perturbed throws."""
    return secrets.randbits(31)


def _num(v, digits: int | None = None):
    v = float(v)
    if not math.isfinite(v):
        return None
    return round(v, digits) if digits is not None else v


def _cond_key(c: V.Conditions) -> tuple:
    il = float(c.i_l)
    return (
        float(c.speed),
        tuple(map(float, c.release)),
        float(c.rho),
        float(c.g),
        tuple(map(float, c.wind)),
        float(c.sector_deg),
        None if math.isnan(il) else il,
    )


class _Cache:
    """A few objects built per conditions (batch simulators, evaluators), least recently used dropped."""

    def __init__(self, make: Callable, size: int = 4):
        self._make, self._size = make, size
        self._items: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, cond: V.Conditions):
        k = _cond_key(cond)
        with self._lock:  # building is quick: the objects compile at their first call
            if k in self._items:
                self._items.move_to_end(k)
                return self._items[k]
            obj = self._items[k] = self._make(cond)
            while len(self._items) > self._size:
                self._items.popitem(last=False)
            return obj


def _record(x, c, t_max: float | None):
    fl = (
        discus_jax.simulate(x, c, record=True) if t_max is None else discus_jax.simulate(x, c, record=True, t_max=t_max)
    )
    tr = fl.trajectory
    assert tr is not None
    return fl._replace(trajectory=None), tr.y[:, 0:3], tr.valid


class Engine:
    """The computations behind the page, compiled once per shape and kept warm.

    Args:
        conditions: the conditions the page starts from (a run's, or the seed's).
        n_robust: perturbed throws behind F2 and the expected legal distance.
        sens_n, sens_m: :func:`discus_jax.sensitivity`'s ``n`` and ``m``
            (``discus-jax sensitivity``'s defaults).
        refine_steps, refine_samples: the refine button's optimizer steps and SAA set.
    """

    def __init__(
        self,
        conditions: V.Conditions | None = None,
        *,
        n_robust: int = 1000,
        sens_n: int = 2000,
        sens_m: int = 200,
        refine_steps: int = 10,
        refine_samples: int = 16,
    ):
        self.conditions = (conditions or V.Conditions()).validate()
        self.n_robust, self.sens_n, self.sens_m = int(n_robust), int(sens_n), int(sens_m)
        self.refine_steps, self.refine_samples = int(refine_steps), int(refine_samples)
        self._fly = jax.jit(lambda x, c: discus_jax.simulate(x, c, loop=discus_jax.While()))
        self._rec = {t: jax.jit(lambda x, c, t=t: _record(x, c, t)) for t in (*RECORD_T_MAX, None)}
        self._batch = _Cache(lambda c: discus_jax.make_batch_simulator(c, dtype=jnp.float64))
        self._robust = _Cache(lambda c: discus_jax.make_robust_evaluator(c, n=self.n_robust, dtype=jnp.float64))

    # ------------------------------------------------------------------ inputs

    @staticmethod
    def variables() -> list[dict]:
        """The 14 variables for the page: name (= element id), label, unit, GA range, MC half-width, default."""
        return [
            {
                "name": v.name,
                "label": variable_label(v),
                "symbol": v.symbol,
                "unit": v.unit,
                "flag": v.flag,
                "description": v.description,
                "ga_low": float(lo),
                "ga_high": float(hi),
                "mc_half_width": v.mc_half_width,
                "default": float(d),
            }
            for v, lo, hi, d in zip(V.VARIABLES, V.GA_LOW, V.GA_HIGH, V.SWEET_SPOT)
        ]

    @staticmethod
    def design(values) -> np.ndarray:
        """``{name: value}`` (all 14, Table 1 units) -> ``float[14]``, checked as the command line checks it."""
        x = np.array([float(values[n]) for n in V.NAMES])
        return V.validate_design(x, flags=True)

    def conditions_from(self, speed, release, wind, rho, base: V.Conditions | None = None) -> V.Conditions:
        """The page's conditions on top of ``base`` (gravity, sector, I_L), checked as the command line checks them."""
        b = base or self.conditions
        c = V.Conditions(
            speed=float(speed),
            release=tuple(float(v) for v in release),  # pyright: ignore[reportArgumentType]
            rho=float(rho),
            g=b.g,
            wind=tuple(float(v) for v in wind),  # pyright: ignore[reportArgumentType]
            sector_deg=b.sector_deg,
            i_l=b.i_l,
        )
        return c.validate(flags=True)

    @staticmethod
    def as_dict(x) -> dict[str, float]:
        return V.as_dict(x)

    # ------------------------------------------------------------------ one throw

    def _record_t_max(self, fl) -> float | None:
        ft = float(fl.flight_time)
        if not bool(fl.landed):
            return None
        return next((t for t in RECORD_T_MAX if ft + _MARGIN <= t), None)

    def throw(self, x, cond: V.Conditions) -> dict:
        """Outputs and trajectory of one throw ``x: float[14]`` (Table 1 units) under ``cond``."""
        t0 = time.perf_counter()
        xj = jnp.asarray(x, jnp.float64)
        t_rec = self._record_t_max(self._fly(xj, cond))
        fl, pos, valid = self._rec[t_rec](xj, cond)
        pos, valid = np.asarray(pos), np.asarray(valid)
        p = pos[valid]
        landed, resolved = bool(fl.landed), bool(fl.resolved)
        if landed:
            p = np.concatenate([p, [[float(fl.x), float(fl.y), 0.0]]])
        if len(p) > _MAX_POINTS:
            keep = np.unique(np.r_[np.linspace(0, len(p) - 1, _MAX_POINTS).round().astype(int), len(p) - 1])
            p = p[keep]
        out = {
            "distance_m": _num(fl.distance) if landed else None,
            "x_m": _num(fl.x),
            "y_m": _num(fl.y),
            "g1_m": _num(fl.g1),
            "flight_time_s": _num(fl.flight_time),
            "in_sector": bool(fl.in_sector),
            "landed": landed,
            "resolved": resolved,
            "max_height_m": _num(fl.max_height),
            "release_aoa_deg": _num(fl.release_aoa_deg),
            "trajectory": {
                "x": np.round(p[:, 0], 3).tolist(),
                "y": np.round(p[:, 1], 3).tolist(),
                "height": np.round(-p[:, 2], 3).tolist(),
            },
            "recorded_t_max_s": t_rec,
            "message": None,
        }
        if not resolved:
            out["message"] = "the throw " + NOT_RESOLVED
        elif not landed:
            out["message"] = "not landed within the flight-time bound (no distance)"
        out["server_ms"] = (time.perf_counter() - t0) * 1e3
        return out

    # ------------------------------------------------------------------ robustness

    def robustness(self, x, cond: V.Conditions, seed: int | None = None) -> dict:
        """F2 (eq 18), mean and expected legal distance, foul fraction, with standard errors,
        on ``n_robust`` fresh perturbed throws (seed ``seed``, default a new one)."""
        t0 = time.perf_counter()
        seed = new_seed() if seed is None else int(seed)
        key = jax.random.key(seed)
        n = self.n_robust
        x = np.asarray(x, float)
        r = self._robust.get(cond)(jnp.asarray(x[None], jnp.float64), key)
        f2 = float(r.f2[0])
        out = {
            "seed": seed,
            "n": n,
            "sampler": "mc",
            "distance_m": _num(r.distance[0]) if bool(r.landed[0]) else None,
            "f2_m": {"value": _num(f2), "se": _num(r.f2_se[0])},
            "mean_distance_m": {"value": _num(r.mean_distance[0]), "se": _num(r.mean_distance_se[0])},
            "foul_fraction": {"value": _num(r.foul_fraction[0]), "se": _num(r.foul_fraction_se[0])},
            "expected_legal_m": {"value": _num(r.expected_legal[0]), "se": _num(r.expected_legal_se[0])},
            "message": None,
        }
        if not math.isfinite(f2):
            out["message"] = "the candidate or some of its perturbed throws " + NOT_RESOLVED
        out["server_ms"] = (time.perf_counter() - t0) * 1e3
        return out

    # ------------------------------------------------------------------ sensitivity

    def sensitivity(self, x, cond: V.Conditions, seed: int | None = None) -> dict:
        """:func:`discus_jax.sensitivity` at ``x``: per variable, the distance change for an
        error of ∓ its MC half-width alone (simulated) and its share of the spread of distance."""
        t0 = time.perf_counter()
        seed = new_seed() if seed is None else int(seed)
        x = np.asarray(x, float)
        # The gradient flies the scan loop; a t_max just past the flight changes no step of it.
        t_grad = self._record_t_max(self._fly(jnp.asarray(x, jnp.float64), cond))
        sim, key = self._batch.get(cond), jax.random.key(seed)
        if t_grad is None:
            s = discus_jax.sensitivity(x, sim, cond, key=key, n=self.sens_n, m=self.sens_m)
        else:
            s = discus_jax.sensitivity(x, sim, cond, key=key, n=self.sens_n, m=self.sens_m, t_max=RECORD_T_MAX[-1])
        share_l, share_s = s.share_linear, s.share_oat
        rows = []
        for i in s.order:
            v = V.VARIABLES[int(i)]
            rows.append(
                {
                    "name": v.name,
                    "label": variable_label(v),
                    "half_width": v.mc_half_width,
                    "unit": v.unit,
                    "unit_text": unit_text(v.unit),
                    "change_minus_m": _num(-s.loss_minus[i]),
                    "change_plus_m": _num(-s.loss_plus[i]),
                    "share_linear": _num(share_l[i]),
                    "share_alone": _num(share_s[i]),
                }
            )
        return {
            "seed": seed,
            "distance_m": _num(s.distance),
            "sd_linear_m": _num(math.sqrt(float(np.sum(s.var_linear)))),
            "sd_sampled_m": _num(math.sqrt(max(float(s.var_total), 0.0))),
            "samples_total": s.samples_total,
            "samples_alone": s.samples_oat,
            "rows": rows,
            "server_ms": (time.perf_counter() - t0) * 1e3,
        }

    # ------------------------------------------------------------------ refine

    def refine(self, x, cond: V.Conditions, fixed=(), progress: Callable[[dict], None] | None = None) -> dict:
        """Refine ``x`` for the expected legal distance (:func:`discus_jax.refine`, Adam,
        ``refine_steps`` steps on ``refine_samples`` perturbed throws), then fly the start and the
        end and estimate both on the same fresh perturbed throws (paired)."""
        t0 = time.perf_counter()
        x = np.asarray(x, float)
        fixed_mask = np.array([n in set(fixed) for n in V.NAMES])
        ft = float(self._fly(jnp.asarray(x, jnp.float64), cond).flight_time)
        cfg = discus_jax.RefineConfig(
            steps=self.refine_steps,
            mc_samples=self.refine_samples,
            seed=new_seed(),
            t_max=max(discus_jax.RefineConfig().t_max, math.ceil(ft + 3.0)),
        )
        steps = cfg.steps
        if progress is not None:
            progress({"phase": "compiling", "step": 0, "steps": steps})

        def on_step(k, value, aux):
            if progress is not None:
                progress({"phase": "step", "step": k + 1, "steps": steps, "distance_m": _num(aux.get("distance"))})

        res = discus_jax.refine(x, cond, None, cfg, fixed=fixed_mask, progress=on_step)
        if progress is not None:
            progress({"phase": "evaluating", "step": steps, "steps": steps})
        x1 = np.asarray(res.x_end, float)
        seed = new_seed()
        before, after = self.throw(x, cond), self.throw(x1, cond)
        rb, ra = self.robustness(x, cond, seed), self.robustness(x1, cond, seed)
        changed = []
        for i, v in enumerate(V.VARIABLES):
            span = float(V.GA_HIGH[i] - V.GA_LOW[i])
            if abs(x1[i] - x[i]) > 1e-6 * span:
                changed.append(
                    {"name": v.name, "label": variable_label(v), "unit": v.unit, "before": x[i], "after": x1[i]}
                )
        return {
            "before": {"design": V.as_dict(x), "throw": before, "robustness": rb},
            "after": {"design": V.as_dict(x1), "throw": after, "robustness": ra},
            "changed": changed,
            "objective": "expected legal distance",
            "steps": steps,
            "best_step": int(res.best_step),
            "mc_samples": cfg.mc_samples,
            "saa_distance_m": [_num(d) for d in res.history.distance],
            "fixed": [n for n, f in zip(V.NAMES, fixed_mask) if f],
            "wall_s": time.perf_counter() - t0,
            "compile_s": float(res.compile_s),
        }

    # ------------------------------------------------------------------ warm-up

    def warm(self, x=None, *, sensitivity: bool = True, log: Callable[[str], None] | None = None) -> dict:
        """Compile everything a page needs before it is served; returns the seconds per part."""
        x = V.SWEET_SPOT if x is None else np.asarray(x, float)
        cond = self.conditions
        xj = jnp.asarray(x, jnp.float64)
        times: dict[str, float] = {}

        def timed(name, fn):
            t = time.perf_counter()
            fn()
            times[name] = time.perf_counter() - t
            if log is not None:
                log(f"compiled {name} ({times[name]:.1f} s)")

        jobs = []
        if sensitivity:  # the longest first: it runs beside all the others
            jobs.append(("sensitivity", lambda: self.sensitivity(x, cond, seed=0)))
        jobs.append(("throw outputs", lambda: jax.block_until_ready(self._fly(xj, cond))))
        for t in self._rec:
            jobs.append(
                (f"trajectory t_max {t or 'default'}", lambda t=t: jax.block_until_ready(self._rec[t](xj, cond)))
            )
        jobs.append(("F2 figures", lambda: self.robustness(x, cond, seed=0)))
        with ThreadPoolExecutor(2) as pool:  # XLA compiles release the GIL: two at a time on two cores
            for f in [pool.submit(timed, name, fn) for name, fn in jobs]:
                f.result()
        return times
