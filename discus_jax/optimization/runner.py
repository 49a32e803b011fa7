"""Robust multi-objective optimization runs: the generation loop, in memory (:func:`optimize`) or in a folder (:func:`run_optimization`).

Problem (seed section 4, :mod:`discus_jax.objectives`): over the 14 variables in
Table 1's GA box, minimize F1 = -distance (eq 17) and F2 (eq 18) subject to g1 > 0
(eq 19), with constrained domination.

A generation is a few jitted calls: the search's ask (:mod:`discus_jax.search`), one
robust evaluation of the offspring (``λ × (1 + n)`` trajectories), optionally one of
the survivors (``pop × (1 + n)``, pooled with their earlier samples, see
``OptimizeConfig.resample_survivors``), and the algorithm's tell. Python only loops
over generations, prints progress and writes checkpoints. Keys derive from ``seed``
and the generation number, so a run resumed from a checkpoint ends with exactly the
front of an uninterrupted run.

Key streams, all from ``root = jax.random.key(seed)``: ``alg, eval = split(root)``
(the algorithm; the offspring's perturbations ``fold_in(eval, g)``), survivors'
resampling ``fold_in(fold_in(root, T_r), g)``, the final re-evaluation
``fold_in(root, T_f)`` (two large tags): independent streams (tested).

At the end (and at the end of a resumed run) the reported front is re-evaluated
with ``final_samples`` fresh perturbations (:meth:`Optimizer.final_estimates`): the
minimum of noisy estimates is biased low (the winner's curse), so the figures a
user reads, and the sweet spot, come from samples that played no part in the
selection.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.core import Tracer

from .. import pareto
from ..objectives import HV_REF, SWEET_SPOT_RULES, objectives
from ..robustness import Robustness, evaluate_batched, make_robust_evaluator, pool_robustness
from ..search import Population, SearchState
from ..variables import GA_HIGH, GA_LOW
from . import checkpoint, outputs
from .config import PRESETS, OptimizeConfig

__all__ = [
    "FINAL_BATCH",
    "HISTORY_COLUMNS",
    "HV_REF",
    "PRESETS",
    "Front",
    "OptimizeConfig",
    "Optimizer",
    "front_metrics",
    "optimize",
    "planned_trajectories",
    "run_optimization",
]

HISTORY_COLUMNS = outputs.HISTORY_COLUMNS
#: Rows per call of the final re-evaluation (``FINAL_BATCH × (1 + final_samples)`` trajectories a call).
FINAL_BATCH = 16
# Tags far from the small integers: with the threefry PRNG, fold_in(root, i) equals split(root, m)[i], so
# fold_in(root, 1) would BE the search's eval key (split(root)[1]).
_RESAMPLE_TAG, _FINAL_TAG = 0x5E5A_3B1E, 0x0F1A_E7A1


class Front(NamedTuple):
    """The reported front of a search and its estimates (NumPy, members sorted by nominal distance,
    longest first): what :func:`optimize` returns and :func:`run_optimization` writes.

    Attributes:
        rows: rows of the members in the final population, ``int[m]``.
        X: designs ``float[m, 14]`` (Table 1 units).
        search: :class:`~discus_jax.robustness.Robustness` the members were selected with.
        fresh: the fresh re-evaluation (``final_samples`` perturbations, independent keys), or ``None``.
        fresh_front: ``bool[m]``, non-dominated on (distance, fresh F2) (all True without ``fresh``).
        sweet: member index of the sweet spot (by the run's rule, on the fresh estimates; -1 for an
            empty front).
        final_samples: n of ``fresh`` (0: none).
        trajectories: trajectories the re-evaluation simulated.
        history: per generation (0 = initial population), the rows of ``history.csv``
            (:data:`HISTORY_COLUMNS`).
        population: the final :class:`~discus_jax.search.Population` (the front is its feasible
            non-dominated part).
        picks: the member each sweet-spot rule picks (:data:`discus_jax.objectives.SWEET_SPOT_RULES`).
    """

    rows: np.ndarray
    X: np.ndarray
    search: Robustness
    fresh: Robustness | None
    fresh_front: np.ndarray
    sweet: int
    final_samples: int
    trajectories: int
    history: list | None = None
    population: Population | None = None
    picks: dict | None = None

    @property
    def reported(self) -> Robustness:
        """The estimates to report: fresh when there are, else the search's."""
        return self.search if self.fresh is None else self.fresh

    @property
    def sweet_spot(self) -> np.ndarray | None:
        """The sweet spot's design ``float[14]`` (None for an empty front)."""
        return None if self.sweet < 0 else self.X[self.sweet]

    def gap(self) -> dict | None:
        """Selection-time vs fresh F2 over the front: mean ratio fresh / search and mean difference [m]."""
        if self.fresh is None:
            return None
        a, b = np.asarray(self.search.f2, float), np.asarray(self.fresh.f2, float)
        ok = a > 0
        return {
            "f2_fresh_over_search_mean": float(np.mean(b[ok] / a[ok])) if ok.any() else float("nan"),
            "f2_fresh_minus_search_mean_m": float(np.mean(b - a)),
            "members": int(len(a)),
        }


def planned_trajectories(cfg: OptimizeConfig) -> tuple[int, int]:
    """``(search, final_max)``: trajectories of the whole search as ``history.csv`` counts them
    (initial population included), and the most the final re-evaluation can take (a front of ``pop``)."""
    per_gen = _per_generation(cfg, cfg.search().num_offspring)
    search = int(cfg.pop) * (1 + int(cfg.mc_samples)) + int(cfg.generations) * per_gen
    final = int(cfg.pop) * (1 + int(cfg.final_samples)) if int(cfg.final_samples) else 0
    return search, final


def _per_generation(cfg: OptimizeConfig, num_offspring: int) -> int:
    n1 = 1 + int(cfg.mc_samples)
    return num_offspring * n1 + (int(cfg.pop) * n1 if cfg.resample_survivors else 0)


class Optimizer:
    """Holds the jitted pieces of one configuration. ``state`` (a :class:`~discus_jax.search.SearchState`)
    is a pytree checkpointed whole.

    ``evaluate`` / ``final_evaluate``: robust evaluators ``(X float[m, 14], key) -> Robustness``
    with ``mc_samples`` and ``final_samples`` perturbations (built from ``cfg`` when not given).
    """

    def __init__(self, cfg: OptimizeConfig, evaluate: Callable | None = None, final_evaluate: Callable | None = None):
        self.cfg = cfg.validate()
        self.dtype = jnp.float32
        self.low = jnp.asarray(GA_LOW, self.dtype)
        self.high = jnp.asarray(GA_HIGH, self.dtype)
        self._model = None
        self.evaluate = evaluate or self._evaluator(int(cfg.mc_samples), int(cfg.seed), crn=bool(cfg.crn))
        self._final_evaluate = final_evaluate
        root = jax.random.key(int(cfg.seed))
        self._alg_key, self._eval_key = jax.random.split(root)
        self._resample_key = jax.random.fold_in(root, _RESAMPLE_TAG)
        self._final_key = jax.random.fold_in(root, _FINAL_TAG)
        self.algorithm = self.cfg.search()

    def _evaluator(self, n: int, sobol_seed: int, crn: bool = False):
        cfg = self.cfg
        if self._model is None:
            self._model = cfg.aero_model()
        return make_robust_evaluator(
            cfg.conditions,
            self._model,
            n=n,
            sampler=cfg.sampler_object(sobol_seed),
            crn=crn,
            solver=cfg.solver(),
            backend=cfg.backend_object(),
            t_max=float(cfg.t_max),
            dtype=self.dtype,
        )

    @property
    def final_evaluate(self):
        if self._final_evaluate is None:
            # its own Sobol' base too (a different scramble seed), and no common random numbers
            self._final_evaluate = self._evaluator(int(self.cfg.final_samples), int(self.cfg.seed) + 1)
        return self._final_evaluate

    # -- keys (one place: tests check their independence) ----------------------------
    def search_key(self, generation: int):
        """Key of the offspring's perturbations in ``generation`` (0: the initial population)."""
        return jax.random.fold_in(self._eval_key, generation)

    def resample_key(self, generation: int):
        """Key of the survivors' fresh perturbations in ``generation``."""
        return jax.random.fold_in(self._resample_key, generation)

    @property
    def final_key(self):
        """Key of the final re-evaluation (batch ``b`` uses ``fold_in(final_key, b)``)."""
        return self._final_key

    # -- the loop's pieces ------------------------------------------------------------
    def _rob(self, X, key) -> Robustness:
        # As host data, X has the same (uncommitted) type in every generation, so the
        # evaluator compiles once; arrays coming back from it carry the mesh's sharding.
        if not isinstance(X, Tracer):  # (traced by state_template's eval_shape)
            X = np.asarray(X, dtype=self.dtype)
        return self.evaluate(X, key)

    def init_state(self) -> SearchState:
        X0 = self.algorithm.init(self._alg_key, self.low, self.high)
        F, cv, aux = objectives(self._rob(X0, self.search_key(0)), self.cfg.objective)
        return self.algorithm.initial_state(self._alg_key, X0, F, cv, aux)

    def step(self, state: SearchState, generation: int) -> SearchState:
        """One generation: ask, (survivors' resampling), evaluate, tell."""
        X = self.algorithm.ask(state, self.low, self.high)
        if self.cfg.resample_survivors:
            pop = state.population
            pooled = pool_robustness(pop.aux, self._rob(pop.X, self.resample_key(generation)))
            F, cv, aux = objectives(pooled, self.cfg.objective)
            F, cv = pareto.sanitize(F, cv)
            state = state._replace(population=pop._replace(F=F, cv=cv, aux=aux))
        F, cv, aux = objectives(self._rob(X, self.search_key(generation)), self.cfg.objective)
        return self.algorithm.tell(state, X, F, cv, aux)

    def population(self, state: SearchState) -> Population:
        """The population whose front is reported (NSGA-II's and ARGA's parents, the CMA-ES archive)."""
        return state.population

    def state_template(self):
        return jax.eval_shape(self.init_state)

    def initial_evaluations(self) -> int:
        return int(self.cfg.pop) * (1 + int(self.cfg.mc_samples))

    def evaluations_per_generation(self) -> int:
        return _per_generation(self.cfg, self.algorithm.num_offspring)

    def evaluations_after(self, generation: int) -> int:
        """Trajectories simulated by the search up to and including ``generation``."""
        return self.initial_evaluations() + generation * self.evaluations_per_generation()

    def final_estimates(self, state, history: list | None = None) -> Front:
        """The feasible non-dominated front of the final population, re-evaluated with
        ``final_samples`` fresh perturbations (key :attr:`final_key`); sweet spot on the fresh values."""
        pop = self.population(state)
        X = np.asarray(pop.X, dtype=float)
        F = np.asarray(pop.F, dtype=float)
        cv = np.asarray(pop.cv, dtype=float)
        search = jax.tree_util.tree_map(np.asarray, pop.aux)
        mask = np.asarray(pareto.pareto_mask(jnp.asarray(F), jnp.asarray(cv)))
        idx = np.nonzero(mask)[0]
        idx = idx[np.argsort(-np.asarray(search.distance, float)[idx], kind="stable")]
        search = jax.tree_util.tree_map(lambda a: a[idx], search)
        n = int(self.cfg.final_samples)
        fresh, fresh_front, traj = None, np.ones(len(idx), bool), 0
        if n and len(idx):
            fresh = evaluate_batched(self.final_evaluate, X[idx].astype(np.float32), self.final_key, FINAL_BATCH)
            traj = (-(-len(idx) // FINAL_BATCH)) * FINAL_BATCH * (1 + n)
        rep = search if fresh is None else fresh
        picks: dict[str, int] = {}
        if len(idx):
            Ff = np.stack([-np.asarray(search.distance, float), np.asarray(rep.f2, float)], axis=1)
            fresh_front = np.asarray(pareto.pareto_mask(jnp.asarray(Ff), jnp.zeros(len(idx))))
            stats = (search.distance, rep.f2, rep.foul_fraction, rep.expected_legal)
            picks = {name: rule().pick(*stats) for name, rule in SWEET_SPOT_RULES.items()}
        sweet = picks.get(self.cfg.sweet_spot, -1)
        final_n = n if fresh is not None else 0
        return Front(idx, X[idx], search, fresh, fresh_front, sweet, final_n, traj, history, pop, picks)


def front_metrics(pop: Population):
    """Hypervolume (ref :data:`HV_REF`), best distance and lowest F2 among feasible members."""
    F = np.asarray(pop.F, dtype=float)
    cv = np.asarray(pop.cv, dtype=float)
    feas = cv <= 0
    if not feas.any():
        return 0.0, float("nan"), float("nan")
    Ff = jnp.asarray(np.where(feas[:, None], F, np.inf))
    hv = float(pareto.hypervolume_2d(Ff, jnp.asarray(HV_REF, Ff.dtype)))
    return hv, float(-F[feas, 0].min()), float(F[feas, 1].min())


def _generations(opt: Optimizer, state, gen: int, history: list, wall0: float, progress, after_generation=None):
    """Generations ``gen + 1 .. cfg.generations`` from ``state``: history rows appended, a progress line
    per generation, ``after_generation(state, gen, wall)`` after each (checkpoints; True stops early).
    Returns ``(state, gen, finished)``."""
    n_gen = int(opt.cfg.generations)
    per_gen = opt.evaluations_per_generation()
    t_start = time.perf_counter()
    last = t_start
    gen_times: list[float] = []  # per-generation wall times (the first includes compilation)
    while gen < n_gen:
        gen += 1
        state = opt.step(state, gen)
        hv, bd, bf2 = front_metrics(opt.population(state))
        now = time.perf_counter()
        wall = wall0 + (now - t_start)
        history.append([gen, hv, bd, -bd, bf2, opt.evaluations_after(gen), wall])
        gen_times.append(now - last)
        last = now
        stop = after_generation is not None and after_generation(state, gen, wall)
        if progress is not None:
            recent = gen_times[1:][-10:] or gen_times
            mean_t = sum(recent) / len(recent)
            eps = per_gen / mean_t if mean_t > 0 else float("nan")
            eta = (n_gen - gen) * mean_t
            progress(
                f"gen {gen:4d}/{n_gen}  {eps:9,.0f} traj/s  ETA {_fmt_time(eta)}  "
                f"best {bd:6.2f} m  min F2 {bf2:5.3f} m  HV {hv:8.2f}"
            )
        if stop and gen < n_gen:
            return state, gen, False
    return state, gen, True


def _initial(opt: Optimizer):
    """``(state, history, wall)`` of generation 0 (the evaluated initial population)."""
    t0 = time.perf_counter()
    state = opt.init_state()
    hv, bd, bf2 = front_metrics(opt.population(state))
    wall0 = time.perf_counter() - t0
    return state, [[0, hv, bd, -bd, bf2, opt.evaluations_after(0), wall0]], wall0


def _final(opt: Optimizer, state, history: list, progress) -> tuple[Front, float]:
    if progress is not None and opt.cfg.final_samples:
        progress(f"re-evaluating the final front with {opt.cfg.final_samples} fresh perturbations per member")
    t0 = time.perf_counter()
    front = opt.final_estimates(state, history)  # every process takes part (a collective evaluation)
    return front, time.perf_counter() - t0


def optimize(cfg: OptimizeConfig, *, progress: Callable[[str], None] | None = None) -> Front:
    """Run one search in memory and return its :class:`Front`, re-estimated on fresh samples
    (no files: :func:`run_optimization` writes, checkpoints and resumes a run folder)."""
    opt = Optimizer(cfg)
    state, history, wall0 = _initial(opt)
    state, _, _ = _generations(opt, state, 0, history, wall0, progress)
    return _final(opt, state, history, progress)[0]


def run_optimization(
    cfg: OptimizeConfig,
    out: Path,
    *,
    resume: bool = False,
    progress: Callable[[str], None] | None = print,
    stop_after: int | None = None,
    optimizer: Optimizer | None = None,
) -> tuple[Any, list, dict | None]:
    """Run (or resume) an optimization into folder ``out``. Returns ``(state, history, sweet)``.

    ``resume`` continues from ``out/checkpoint.npz``, or starts at generation 0 when the folder
    holds only ``run.json`` (the process ended before the first checkpoint).
    ``stop_after`` ends the process's work after that generation (for tests of resume).
    Multi-host (after ``jax.distributed.initialize`` in every process): all processes
    run the same loop on identical, gathered evaluations; process 0 alone reports and
    writes ``out`` (a resume reads it, so it must be visible to every process).
    """
    out = Path(out)
    lead = jax.process_index() == 0
    if not lead:
        progress = None
    opt = optimizer or Optimizer(cfg)
    if resume and checkpoint.has_checkpoint(out):
        state, gen, history, wall0 = checkpoint.load_checkpoint(out, opt.state_template(), opt.algorithm)
    else:
        if lead and not resume:
            checkpoint.prepare_out_dir(out)
            outputs.write_run_json(out, cfg)
        state, history, wall0 = _initial(opt)
        gen = 0
        if lead:
            checkpoint.save_checkpoint(out, state, 0, history, wall0, len(HISTORY_COLUMNS))
    if resume and lead:  # the checkpoint was read (or there was none): the resume is on record
        outputs.record_resume(out)

    def after_generation(state, g, wall):
        if lead and (g % int(cfg.checkpoint_every) == 0 or g == int(cfg.generations)):
            checkpoint.save_checkpoint(out, state, g, history, wall, len(HISTORY_COLUMNS))
        return stop_after is not None and g >= stop_after

    state, gen, finished = _generations(opt, state, gen, history, wall0, progress, after_generation)
    if not finished:
        return state, history, None
    front, t_final = _final(opt, state, history, progress)
    if not lead:
        return state, history, None
    sweet = outputs.write_outputs(out, cfg, front, opt.population(state), history)
    meta_path = out / checkpoint.RUN_JSON
    meta = json.loads(meta_path.read_text())
    meta["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    meta["wall_time_s"] = history[-1][-1]
    meta["final_reevaluation"] = {
        "samples": front.final_samples,
        "members": int(len(front.rows)),
        "trajectories": front.trajectories,
        "wall_time_s": t_final,
        "f2_gap": front.gap(),
    }
    checkpoint.atomic_write_text(meta_path, json.dumps(meta, indent=2) + "\n")
    return state, history, sweet


def _fmt_time(s: float) -> str:
    if not math.isfinite(s):
        return "--:--"
    s = int(round(s))
    h, r = divmod(s, 3600)
    m, s = divmod(r, 60)
    return f"{h:d}h{m:02d}m" if h else f"{m:02d}:{s:02d}"
