"""``discus-jax optimize``: a robust Pareto front (distance vs F2), checkpointed and resumable."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from .. import variables as V
from ..robustness import SAMPLERS
from ..variables import InputError
from . import flags as F
from .outputs import check_new_folder

__all__ = ["register", "run"]

# CLI flag -> OptimizeConfig field, for flags that define a run.
_FLAG_FIELDS = {
    "--algorithm": "algorithm",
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
    from ..optimize.config import PRESETS, AeroSpec, OptimizeConfig

    base = dict(PRESETS[args.preset]) if args.preset else {}
    pick = lambda name, default: getattr(args, name) if getattr(args, name) is not None else base.get(name, default)  # noqa: E731
    d = OptimizeConfig()
    integ = F.integrator_from_args(args)
    c = F.conditions_from_args(args)
    return OptimizeConfig(
        algorithm=args.algorithm,
        pop=pick("pop", d.pop),
        generations=pick("generations", d.generations),
        mc_samples=pick("mc_samples", d.mc_samples),
        sampler=args.sampler,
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
    from ..optimize.checkpoint import has_checkpoint, prepare_out_dir, read_run_config
    from ..optimize.runner import planned_trajectories, run_optimization

    if args.resume is not None and args.out is not None:
        raise InputError(
            f"--resume {args.resume} continues that folder and --out {args.out} starts a new one; give one of them"
        )
    if args.resume is None and args.out is None:
        raise InputError("--out = (missing): give a new folder for the run's files (or --resume DIR)")
    F.start_distributed(args)  # before anything starts the JAX backend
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
                fields = [field] if field else ["pop", "generations", "mc_samples"]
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
        if "--final-samples" in given:  # only the re-evaluation after the search: may change on resume
            cfg = dataclasses.replace(cfg, final_samples=int(args.final_samples)).validate()
        say(
            f"resuming {out} ({cfg.algorithm}, pop {cfg.pop}, {cfg.generations} generations, n = {cfg.mc_samples})"
            + ("" if from_checkpoint else ": no checkpoint was written yet, starting at generation 0")
        )
        _, history, sweet = run_optimization(cfg, out, resume=True, progress=None if quiet else print)
    else:
        cfg = _config_from_args(args).validate()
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
            f"mean perturbed {sweet['mean_distance_m']:.2f} m, fouls {100 * sweet['foul_fraction']:.1f} %"
            + (
                f" (fresh n = {sweet['final_samples']}; the search had F2 {sweet['f2_search_m']:.3f} m)"
                if sweet["final_samples"]
                else " (the search's estimates)"
            )
        )
        say("  " + ", ".join(f"{k} {v:.4g}" for k, v in d.items()))
    say(f"files: {out / 'pareto.csv'}, history.csv, run.json, pareto.png, sweet_spot.json")
    return 0


def register(sub):
    from ..optimize.algorithms import ALGORITHMS
    from ..optimize.config import PRESETS

    p = sub.add_parser(
        "optimize",
        help="robust multi-objective optimization (Pareto front of distance vs F2)",
        description="Maximize distance (F1, eq 17) and robustness (minimize F2, eq 18) subject to the sector "
        "(g1, eq 19) over the 14 variables of Table 1. Interrupt at any time; continue with --resume DIR.",
    )
    p.add_argument("--algorithm", choices=tuple(ALGORITHMS), default="nsga2")
    p.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        default=None,
        help="paper: pop 500, 700 generations, n = 50 (the seed); quick: pop 64, 30 generations, n = 16",
    )
    p.add_argument("--pop", type=F.whole, default=None, help="population size (default 500)")
    p.add_argument("--generations", type=F.whole, default=None, help="generations (default 700)")
    p.add_argument("--mc-samples", type=F.whole, default=None, help="n of eq 18 (default 50)")
    p.add_argument("--sampler", default="mc", help=f"perturbation sampler: {', '.join(SAMPLERS)} (default mc)")
    p.add_argument("--crn", action="store_true", help="common random numbers: one perturbation set per generation")
    p.add_argument("--seed", type=F.seed, default=0)
    p.add_argument("--cmaes-k", type=F.whole, default=10, help="number of weight vectors / CMA-ES instances")
    F.add_output_flags(p, out=("DIR", "new folder for the run's files"))
    p.add_argument("--resume", type=Path, default=None, metavar="DIR", help="continue the run in DIR")
    p.add_argument("--checkpoint-every", type=F.whole, default=5, metavar="G", help="checkpoint every G generations")
    p.add_argument(
        "--final-samples",
        type=F.whole,
        default=1000,
        metavar="N",
        help="fresh perturbations per member to re-evaluate the final front (default 1000; 0: skip)",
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
    F.add_distributed_flags(p)
    p.set_defaults(func=run)
