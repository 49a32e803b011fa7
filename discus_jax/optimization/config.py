"""The configuration of an optimization run: what defines it, stored in ``run.json``.

:class:`OptimizeConfig` holds the search settings and composes the throw's
:class:`~discus_jax.variables.Conditions` and an :class:`AeroSpec` (how to build the
aerodynamic model) rather than re-declaring their fields. ``to_json`` /
``from_json`` round-trip it through ``run.json`` (``from_json`` also reads the flat
layout of earlier run folders).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from .. import aero as _aero
from .. import defaults
from ..batch import BACKENDS, Backend, backend_from_name
from ..objectives import F1_OBJECTIVES, SWEET_SPOT_RULES, SweetSpotRule
from ..robustness import SAMPLERS, Sampler, check_samples, sampler_from_name
from ..search import ALGORITHMS, ScalarizedCMAES, Search
from ..solvers import Solver, solver_from_spec
from ..variables import N_VARS, Conditions, InputError

__all__ = ["AeroSpec", "OptimizeConfig", "PRESETS", "SEED_STUDY"]

#: The seed's own study (section 4.1, 4.4): its population and generations, and its estimator of
#: eq (18), plain Monte Carlo with n = 50 (``--preset paper --sampler mc --mc-samples 50``).
SEED_STUDY: dict[str, Any] = dict(pop=500, generations=700, mc_samples=50, sampler="mc")

PRESETS: dict[str, dict[str, Any]] = {
    # The seed's scale (pop 500, 700 generations) with the search's estimator of eq (18)
    # (defaults.SEARCH_SAMPLER, SEARCH_SAMPLES: half the seed's trajectories, see defaults).
    "paper": dict(pop=500, generations=700, mc_samples=defaults.SEARCH_SAMPLES, sampler=defaults.SEARCH_SAMPLER),
    # A front in well under a minute of search on 2 CPU cores.
    "quick": dict(pop=64, generations=30, mc_samples=16, sampler="mc"),
}


@dataclasses.dataclass(frozen=True)
class AeroSpec:
    """How to build the aerodynamic model (:func:`discus_jax.aero.default_model`'s arguments).

    ``table``/``falling`` are paths (absolute, as stored in ``run.json``) or ``None`` for the shipped tables.
    """

    method: str = _aero.interpolant_name(_aero.DEFAULT_INTERPOLANT)
    hysteresis: bool = False
    enabled: bool = True
    table: str | None = None
    falling: str | None = None

    def model(self) -> _aero.AeroModel:
        return _aero.default_model(
            method=self.method, hysteresis=self.hysteresis, enabled=self.enabled, table=self.table, falling=self.falling
        )


# Earlier run.json files stored these fields flat; new name (section, field) for each.
_FLAT_CONDITIONS = ("speed", "release", "rho", "g", "wind", "sector_deg", "i_l")
_FLAT_AERO = {
    "interp": "method",
    "hysteresis": "hysteresis",
    "aero_table": "table",
    "falling_table": "falling",
}


@dataclasses.dataclass(frozen=True)
class OptimizeConfig:
    """Everything that defines a run (stored in ``run.json``; a resume must match it).

    **Fields:**

    - ``algorithm``: a name in :data:`discus_jax.search.ALGORITHMS` (:meth:`search` builds it).
    - ``pop``: population (NSGA-II) or archive (CMA-ES) size; ``generations``.
    - ``objective``: F1, a name in :data:`discus_jax.objectives.F1_OBJECTIVES` (``distance``, the
      seed's; ``expected-legal``: a foul scores 0 m); F2 is eq (18) in both.
    - ``sweet_spot``: the rule that picks the sweet spot from the fresh front, a name in
      :data:`discus_jax.objectives.SWEET_SPOT_RULES` (``legal``, the default: at most 2 % fouls;
      ``knee``, the seed's; run folders written before the rule existed resume with ``knee``).
    - ``mc_samples``: n of eq (18) during the search; ``sampler`` (a name in
      :data:`discus_jax.robustness.SAMPLERS`); ``crn`` (common random numbers). Default: scrambled
      Sobol' points, n = 24 (:data:`discus_jax.defaults.SEARCH_SAMPLES`); the seed's is plain MC,
      n = 50 (:data:`SEED_STUDY`), which run folders written without these fields resume with.
    - ``seed``: every key of the run derives from it.
    - ``cmaes_k``: number of weight vectors / CMA-ES instances (``cmaes-scalarized``).
    - ``conditions``: the throw's :class:`~discus_jax.variables.Conditions`; ``aero``: :class:`AeroSpec`.
    - ``formulation``, ``dt``, ``t_max``: the integrator (:func:`~discus_jax.solvers.solver_from_spec`).
    - ``backend``: ``"xla"``, ``"native"`` or ``"auto"`` (:data:`discus_jax.batch.BACKENDS`; auto: the
      native CPU kernel where it builds and supports the model).
    - ``checkpoint_every``: generations between checkpoints.
    - ``final_samples``: n of the fresh re-evaluation of the final front (keys independent of the
      search's); the reported F2, mean distance, foul fraction and sweet spot come from it.
    - ``resample_survivors``: each generation, re-evaluate the survivors (NSGA-II parents, CMA-ES
      archive) with fresh perturbations and pool them with their earlier samples, so that a lucky
      draw does not survive for free (costs ``pop × (1 + n)`` trajectories per generation).
    """

    algorithm: str = "nsga2"
    objective: str = "distance"
    sweet_spot: str = "legal"
    pop: int = 500
    generations: int = 700
    mc_samples: int = defaults.SEARCH_SAMPLES
    sampler: str = defaults.SEARCH_SAMPLER
    crn: bool = False
    seed: int = 0
    cmaes_k: int = 10
    conditions: Conditions = Conditions()
    aero: AeroSpec = AeroSpec()
    formulation: str = "inertial"
    dt: float | str | None = None
    t_max: float = defaults.T_MAX
    backend: str = "auto"
    checkpoint_every: int = 5
    final_samples: int = defaults.FINAL_SAMPLES
    resample_survivors: bool = True

    def validate(self) -> OptimizeConfig:
        """Raise :class:`InputError` (naming the CLI flag) for a bad setting; return self."""
        if self.algorithm not in ALGORITHMS:
            raise InputError(f"--algorithm = {self.algorithm!r}: valid values are {', '.join(ALGORITHMS)}")
        if int(self.pop) < 4:
            raise InputError(f"--pop = {self.pop}: valid range is [4, inf)")
        if int(self.generations) < 1:
            raise InputError(f"--generations = {self.generations}: valid range is [1, inf)")
        if self.objective not in F1_OBJECTIVES:
            raise InputError(f"--objective = {self.objective!r}: valid values are {', '.join(F1_OBJECTIVES)}")
        if self.sweet_spot not in SWEET_SPOT_RULES:
            raise InputError(f"--sweet-spot = {self.sweet_spot!r}: valid values are {', '.join(SWEET_SPOT_RULES)}")
        if self.sampler not in SAMPLERS:
            raise InputError(f"--sampler = {self.sampler!r}: valid values are {', '.join(SAMPLERS)}")
        check_samples(self.mc_samples)
        if int(self.checkpoint_every) < 1:
            raise InputError(f"--checkpoint-every = {self.checkpoint_every}: valid range is [1, inf)")
        if int(self.final_samples) != 0 and int(self.final_samples) < 2:
            raise InputError(
                f"--final-samples = {self.final_samples}: valid range is [2, inf), or 0 to skip the re-evaluation"
            )
        if self.algorithm == ScalarizedCMAES.name:
            if int(self.cmaes_k) < 2:
                raise InputError(f"--cmaes-k = {self.cmaes_k}: valid range is [2, pop/4]")
            if int(self.pop) // int(self.cmaes_k) < 4:
                raise InputError(
                    f"--pop = {self.pop} with --cmaes-k = {self.cmaes_k}: each CMA-ES needs >= 4 samples "
                    f"(pop >= 4 k = {4 * int(self.cmaes_k)})"
                )
        self.conditions.validate(flags=True)
        try:
            self.solver()
        except ValueError as e:
            raise InputError(f"--formulation / --dt: {e}") from None
        if self.backend not in BACKENDS:
            raise InputError(f"--backend = {self.backend!r}: valid values are {', '.join(BACKENDS)}")
        return self

    def solver(self) -> Solver:
        """The integrator's solver object."""
        return solver_from_spec(self.formulation, self.dt)

    def search(self) -> Search:
        """The search object of ``algorithm`` (:mod:`discus_jax.search`) with this run's sizes."""
        if self.algorithm == ScalarizedCMAES.name:
            return ScalarizedCMAES(pop_size=int(self.pop), k=int(self.cmaes_k), n_var=N_VARS)
        return ALGORITHMS[self.algorithm](pop_size=int(self.pop))

    def sampler_object(self, seed: int) -> Sampler:
        """The perturbation sampler (``seed``: the Sobol' scramble of this evaluation)."""
        return sampler_from_name(self.sampler, seed)

    def sweet_spot_rule(self) -> SweetSpotRule:
        """The sweet-spot rule object (:data:`discus_jax.objectives.SWEET_SPOT_RULES`)."""
        return SWEET_SPOT_RULES[self.sweet_spot]()

    def backend_object(self) -> Backend:
        """The batch backend (:mod:`discus_jax.batch`)."""
        return backend_from_name(self.backend)

    def aero_model(self) -> _aero.AeroModel:
        return self.aero.model()

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        c = d["conditions"]
        c["release"] = list(c["release"])
        c["wind"] = list(c["wind"])
        c["i_l"] = None if math.isnan(float(c["i_l"])) else float(c["i_l"])
        return d

    @classmethod
    def from_json(cls, d: dict) -> OptimizeConfig:
        """The configuration stored in ``run.json``'s ``"config"`` (also the flat layout of earlier
        run folders); ``ValueError`` naming the field for a value of the wrong type."""
        if not isinstance(d, dict):
            raise ValueError(f"config: expected a JSON object, got {type(d).__name__}")
        d = dict(d)
        cond: dict[str, Any] = dict(_typed("conditions", d.pop("conditions", {}), (dict,)))
        aero: dict[str, Any] = dict(_typed("aero", d.pop("aero", {}), (dict,)))
        for k in _FLAT_CONDITIONS:
            if k in d:
                cond[k] = d.pop(k)
        for old, new in _FLAT_AERO.items():
            if old in d:
                aero[new] = d.pop(old)
        if "no_aero" in d:
            aero["enabled"] = not d.pop("no_aero")
        for k in ("release", "wind"):
            if k in cond:
                v = cond[k]
                if not (isinstance(v, list) and len(v) == 3 and all(_is_number(c) for c in v)):
                    raise ValueError(f"conditions.{k} = {v!r}: expected a list of three numbers")
                cond[k] = tuple(float(c) for c in v)
        if cond.get("i_l", 0.0) is None:
            del cond["i_l"]  # NaN: derived from the design (the default object, so configs compare equal)
        d.setdefault("sweet_spot", "knee")  # a run folder from before the rule existed keeps its rule
        # and one from before the search's estimator changed (from the seed's) keeps the seed's
        d.setdefault("sampler", SEED_STUDY["sampler"])
        d.setdefault("mc_samples", SEED_STUDY["mc_samples"])
        fields = {f.name: f for f in dataclasses.fields(cls)}
        kw = {k: _typed(k, v, _FIELD_TYPES[k]) for k, v in d.items() if k in fields and k in _FIELD_TYPES}
        for k, v in cond.items():
            if k in _CONDITION_TYPES:
                cond[k] = _typed(f"conditions.{k}", v, _CONDITION_TYPES[k])
        for k, v in aero.items():
            if k in _AERO_TYPES:
                aero[k] = _typed(f"aero.{k}", v, _AERO_TYPES[k])
        try:
            return cls(conditions=Conditions(**cond), aero=AeroSpec(**aero), **kw)
        except TypeError as e:  # an unknown key in conditions or aero
            raise ValueError(f"config: {e}") from None


#: The JSON types of the stored fields (``bool`` is not an ``int`` here, nor an ``int`` a ``str``).
_FIELD_TYPES: dict[str, tuple] = {
    "algorithm": (str,),
    "objective": (str,),
    "sweet_spot": (str,),
    "pop": (int,),
    "generations": (int,),
    "mc_samples": (int,),
    "sampler": (str,),
    "crn": (bool,),
    "seed": (int,),
    "cmaes_k": (int,),
    "formulation": (str,),
    "dt": (float, int, str, type(None)),
    "t_max": (float, int),
    "backend": (str,),
    "checkpoint_every": (int,),
    "final_samples": (int,),
    "resample_survivors": (bool,),
}
_CONDITION_TYPES: dict[str, tuple] = {
    "speed": (float, int),
    "release": (tuple,),
    "rho": (float, int),
    "g": (float, int),
    "wind": (tuple,),
    "sector_deg": (float, int),
    "i_l": (float, int),
}
_AERO_TYPES: dict[str, tuple] = {
    "method": (str,),
    "hysteresis": (bool,),
    "enabled": (bool,),
    "table": (str, type(None)),
    "falling": (str, type(None)),
}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _typed(name: str, value: Any, types: tuple) -> Any:
    """``value`` if it has one of ``types`` (a JSON bool is not a number), else ``ValueError`` naming it."""
    if isinstance(value, bool) and bool not in types:
        ok = False
    else:
        ok = isinstance(value, types)
    if not ok:
        names = " or ".join("null" if t is type(None) else str({"str": "a string", "int": "an integer",
                            "float": "a number", "bool": "true or false", "dict": "an object",
                            "tuple": "a list"}.get(t.__name__, t.__name__)) for t in types)  # fmt: skip
        raise ValueError(f"{name} = {value!r}: expected {names}")
    return value
