"""``discus-jax optimize``: a robust Pareto front (distance vs F2), checkpointed and resumable."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

from .. import defaults
from .. import variables as V
from ..robustness import SAMPLERS
from ..variables import InputError
from . import flags as F
from .distributed import add_distributed_flags, start_distributed
from .outputs import check_new_folder

__all__ = ["register", "run"]

# CLI flag -> OptimizeConfig field, for flags that define a run.
_FLAG_FIELDS = {
    "--algorithm": "algorithm",
    "--objective": "objective",
    "--pop": "pop",
    "--generations": "generations",
    "--mc-samples": "mc_samples",
    "--sampler": "sampler",
    "--crn": "crn",
    "--seed": "seed",
    "--cmaes-k": "cmaes_k",
    "--formulation": "formulation",
    "--dt": "dt",
    "--t-max": "t_max",
    "--backend": "backend",
    "--speed": "conditions.speed",
    "--release": "conditions.release",
    "--rho": "conditions.rho",
    "--g": "conditions.g",
    "--wind": "conditions.wind",
    "--sector": "conditions.sector_deg",
    "--il": "conditions.i_l",
    "--wind-profile": "conditions.wind_profile",
    "--wind-height": "conditions.wind_height",
    "--roughness": "conditions.roughness",
    "--aero-table": "aero.table",
    "--falling-table": "aero.falling",
    "--interp": "aero.method",
    "--hysteresis": "aero.hysteresis",
    "--no-aero": "aero.enabled",
    "--no-survivor-resampling": "resample_survivors",
    "--preset": None,
}


def _field(cfg, path: str):
    for part in path.split("."):
        cfg = getattr(cfg, part)
    return cfg


def _same(a, b) -> bool:
    if isinstance(b, (list, tuple)):
        a, b = list(a), list(b)
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _config_from_args(args):
    from ..optimization.config import PRESETS, AeroSpec, OptimizeConfig

    base = dict(PRESETS[args.preset]) if args.preset else {}
    pick = lambda name, default: getattr(args, name) if getattr(args, name) is not None else base.get(name, default)  # noqa: E731
    d = OptimizeConfig()
    integ = F.integrator_from_args(args)
    c = F.conditions_from_args(args)
    return OptimizeConfig(
        algorithm=args.algorithm,
        objective=args.objective,
        sweet_spot=args.sweet_spot,
        pop=pick("pop", d.pop),
        generations=pick("generations", d.generations),
        mc_samples=pick("mc_samples", d.mc_samples),
        sampler=pick("sampler", d.sampler),
        crn=bool(args.crn),
        seed=int(args.seed),
        cmaes_k=int(args.cmaes_k),
        formulation=integ.formulation,
        dt=integ.dt,
        t_max=integ.t_max,
        backend=args.backend,
        conditions=c if not math.isnan(c.i_l) else dataclasses.replace(c, i_l=V.Conditions().i_l),
        aero=AeroSpec(
            method=args.interp,
            hysteresis=bool(args.hysteresis),
            enabled=not args.no_aero,
            table=None if args.aero_table is None else str(Path(args.aero_table).resolve()),
            falling=None if args.falling_table is None else str(Path(args.falling_table).resolve()),
        ),
        checkpoint_every=int(args.checkpoint_every),
        final_samples=int(args.final_samples),
        resample_survivors=not args.no_survivor_resampling,
    )


def run(args) -> int:
    from ..optimization.checkpoint import has_checkpoint, prepare_out_dir, read_run_config
    from ..optimization.outputs import version_change
    from ..optimization.runner import planned_trajectories, run_optimization

    if args.resume is not None and args.out is not None:
        raise InputError(
            f"--resume {args.resume} continues that folder and --out {args.out} starts a new one; give one of them"
        )
    if args.resume is None and args.out is None:
        raise InputError("--out = (missing): give a new folder for the run's files (or --resume DIR)")
    start_distributed(args)  # before anything starts the JAX backend
    import jax

    lead = jax.process_index() == 0  # process 0 reports and writes; the others compute
    say = print if lead else (lambda *a, **k: None)
    quiet = args.quiet or not lead
    given = F.given_flags(args.argv)
    if args.resume is not None:
        out = Path(args.resume)
        if not out.is_dir():
            raise InputError(f"--resume = {out}: no such run folder")
        stored = read_run_config(out)
        from_checkpoint = has_checkpoint(out)  # InputError naming the file for a damaged folder
        explicit = [f for f in given if f in _FLAG_FIELDS]
        if explicit:
            new = _config_from_args(args)
            changed = []
            for flag in explicit:
                field = _FLAG_FIELDS[flag]
                fields = [field] if field else ["pop", "generations", "mc_samples", "sampler"]
                for fld in fields:
                    a, b = _field(new, fld), _field(stored, fld)
                    if not _same(a, b):
                        changed.append(f"{flag} {a!r} (run has {b!r})")
            if changed:
                raise InputError(
                    f"--resume {out}: the configuration differs from the stored run: {'; '.join(changed)}. "
                    "Resume with the same settings (or none), or start a new --out folder"
                )
        cfg = stored
        if "--checkpoint-every" in given:
            cfg = dataclasses.replace(cfg, checkpoint_every=int(args.checkpoint_every))
        if "--sweet-spot" in given:  # only the pick from the final front: may change on resume
            cfg = dataclasses.replace(cfg, sweet_spot=args.sweet_spot).validate()
        if "--final-samples" in given:  # only the re-evaluation after the search: may change on resume
            cfg = dataclasses.replace(cfg, final_samples=int(args.final_samples)).validate()
        changed = version_change(out)
        if changed and lead:
            print(
                f"discus-jax optimize: warning: {out} was started with {changed}; resuming with the installed "
                "versions (the front may differ from an uninterrupted run's; run.json records both)",
                file=sys.stderr,
            )
        say(
            f"resuming {out} ({cfg.algorithm}, pop {cfg.pop}, {cfg.generations} generations, n = {cfg.mc_samples})"
            + ("" if from_checkpoint else ": no checkpoint was written yet, starting at generation 0")
        )
        _, history, sweet = run_optimization(cfg, out, resume=True, progress=None if quiet else print)
    else:
        cfg = _config_from_args(args).validate()
        check_run_memory(cfg)
        F.aero_from_args(args)  # a bad table is refused before the folder is made
        out = check_new_folder("--out", Path(str(args.out)))  # given: checked above
        if lead:
            prepare_out_dir(out)  # refuse before any work
        search, final = planned_trajectories(cfg)
        say(
            f"{cfg.algorithm}: pop {cfg.pop}, {cfg.generations} generations, n = {cfg.mc_samples}: "
            f"{search:,} trajectories (initial population included"
            f"{', survivors resampled' if cfg.resample_survivors else ''}) "
            + (f"+ up to {final:,} to re-evaluate the front (n = {cfg.final_samples}) " if final else "")
            + f"on {len(jax.devices())} device(s); output {out}"
        )
        _, history, sweet = run_optimization(cfg, out, progress=None if quiet else print)
    say(f"done in {history[-1][-1]:.1f} s; hypervolume {history[-1][1]:.2f}")
    if sweet:
        d = sweet["design"]
        say(
            f"sweet spot: {sweet['distance_m']:.2f} m, F2 {sweet['f2_m']:.3f} ± {sweet['f2_se_m']:.3f} m, "
            f"mean perturbed {sweet['mean_distance_m']:.2f} m, expected legal {sweet['expected_legal_m']:.2f} m, "
            f"fouls {100 * sweet['foul_fraction']:.1f} %"
            + (
                f" (fresh n = {sweet['final_samples']}; the search had F2 {sweet['f2_search_m']:.3f} m)"
                if sweet["final_samples"]
                else " (the search's estimates)"
            )
        )
        say("  " + ", ".join(f"{k} {v:.4g}" for k, v in d.items()))
    written = ["pareto.csv", "history.csv", "run.json"] + (["pareto.png", "sweet_spot.json"] if sweet else [])
    say(f"files: {out / written[0]}, " + ", ".join(written[1:]))
    if not sweet:
        say("the final front is empty (no feasible member): no sweet_spot.json or pareto.png")
    return 0


def check_run_memory(cfg) -> None:
    """Refuse a run whose largest call (a generation's population and its perturbations, or a batch of
    the final re-evaluation) does not fit in memory (:func:`discus_jax.resources.check_memory`)."""
    from ..optimization.runner import FINAL_BATCH
    from ..resources import check_memory, throw_bytes

    per = throw_bytes("float32")
    search = int(cfg.pop) * (1 + int(cfg.mc_samples))
    check_memory(
        search * per,
        f"--pop = {cfg.pop} with --mc-samples = {cfg.mc_samples} ({search:,} throws per call)",
        "give a smaller --pop or --mc-samples",
    )
    final = FINAL_BATCH * (1 + int(cfg.final_samples))
    check_memory(final * per, f"--final-samples = {cfg.final_samples} ({final:,} throws per call)", "give fewer")


def register(sub):
    from ..objectives import F1_OBJECTIVES, SWEET_SPOT_RULES
    from ..optimization.config import PRESETS
    from ..search import ALGORITHMS

    p = sub.add_parser(
        "optimize",
        help="robust multi-objective optimization (Pareto front of distance vs F2)",
        description="Maximize distance (F1, eq 17) and robustness (minimize F2, eq 18) subject to the sector "
        "(g1, eq 19) over the 14 variables of Table 1, within Table 1's GA ranges (the seed's, for its 1 kg "
        "discus; optimize takes no --implement: refine's box follows one). Interrupt at any time; continue with "
        "--resume DIR. " + F.precision("optimize"),
    )
    p.add_argument("--algorithm", choices=tuple(ALGORITHMS), default="nsga2")
    p.add_argument(
        "--objective",
        choices=F1_OBJECTIVES,
        default="distance",
        help="F1: distance (eq 17, the seed's) or expected-legal (minus the expected legal distance of the "
        "perturbed throws, a foul scoring 0 m); F2 is eq 18 in both (default distance)",
    )
    p.add_argument(
        "--sweet-spot",
        choices=tuple(SWEET_SPOT_RULES),
        default="legal",
        help="the rule that picks the sweet spot from the fresh front: legal (default: the knee of distance "
        "and F2 among members fouling <= 2 %% of fresh throws), knee (the seed's, fouls not counted) or "
        "expected-legal (the knee of expected legal distance and F2); sweet_spot.json gives the others' picks too",
    )
    p.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        default=None,
        help=f"paper: pop 500, 700 generations (the seed's scale), n = {defaults.SEARCH_SAMPLES} "
        f"{defaults.SEARCH_SAMPLER} (the seed's estimator: --sampler mc --mc-samples 50); "
        "quick: pop 64, 30 generations, n = 16 mc",
    )
    p.add_argument("--pop", type=F.whole, default=None, help="population size (default 500)")
    p.add_argument("--generations", type=F.whole, default=None, help="generations (default 700)")
    p.add_argument(
        "--mc-samples",
        type=F.whole,
        default=None,
        help=f"n of eq 18 (default {defaults.SEARCH_SAMPLES}; the seed's 50)",
    )
    p.add_argument(
        "--sampler",
        default=None,
        help=f"perturbation sampler: {', '.join(SAMPLERS)} (default {defaults.SEARCH_SAMPLER}; the seed's mc)",
    )
    p.add_argument("--crn", action="store_true", help="common random numbers: one perturbation set per generation")
    p.add_argument("--seed", type=F.seed, default=0)
    p.add_argument("--cmaes-k", type=F.whole, default=10, help="number of weight vectors / CMA-ES instances")
    F.add_output_flags(p, out=("DIR", "new folder for the run's files"))
    p.add_argument("--resume", type=F.path, default=None, metavar="DIR", help="continue the run in DIR")
    p.add_argument("--checkpoint-every", type=F.whole, default=5, metavar="G", help="checkpoint every G generations")
    p.add_argument(
        "--final-samples",
        type=F.whole,
        default=defaults.FINAL_SAMPLES,
        metavar="N",
        help=f"fresh perturbations per member to re-evaluate the final front (default {defaults.FINAL_SAMPLES}; 0: skip)",
    )
    p.add_argument(
        "--no-survivor-resampling",
        action="store_true",
        help="do not re-evaluate the survivors with fresh perturbations each generation (half the cost, biased front)",
    )
    F.add_backend_flag(p)
    p.add_argument("--quiet", action="store_true", help="no per-generation progress lines")
    F.add_condition_flags(p)
    F.add_aero_flags(p)
    F.add_integrator_flags(p)
    add_distributed_flags(p)
    p.set_defaults(func=run)
