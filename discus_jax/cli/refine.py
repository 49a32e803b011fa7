"""``discus-jax refine``: improve a design (or polish a whole front) by gradients through the trajectory.

A design (``--from sweet_spot.json``, ``--from pareto.csv --row K`` or the design
flags) is refined for ``--objective`` (:mod:`discus_jax.refine`); ``--front
pareto.csv`` refines every member of a front for its own Chebyshev weight
(:func:`discus_jax.refine.polish_front`) and compares the fresh-sample hypervolume
before and after. Every input is checked and every output file reserved before
anything is computed (:mod:`discus_jax.cli.outputs`).
"""

from __future__ import annotations

import contextlib
import json
import time
from pathlib import Path

import numpy as np

from .. import defaults
from .. import refinement as R
from .. import variables as V
from ..provenance import versions
from ..variables import InputError
from . import flags as F
from .implement import implement_box
from .outputs import Outputs, check_new_folder, input_files, number_or_none

__all__ = ["register", "run"]


def estimate_doc(e) -> dict:
    return {"value": number_or_none(e.value), "se": number_or_none(e.se)}


#: ``--objective`` values -> the objective (``λ`` for ``robust``; :mod:`discus_jax.refinement.objectives`).
OBJECTIVES = {
    "distance": lambda lam: R.Distance(),
    "expected-legal": lambda lam: R.ExpectedLegal(),
    "robust": lambda lam: R.Robust(lam=float(lam)),
}
#: ``--optimizer`` values (:class:`discus_jax.refinement.Adam`, :class:`discus_jax.refinement.LBFGS`).
OPTIMIZERS = ("adam", "lbfgs")


def objective_from_args(args):
    """``--objective`` (and ``--lambda`` for ``robust``) -> a :mod:`discus_jax.refinement` objective."""
    if args.lam is not None and args.objective != "robust":
        raise InputError(f"--lambda = {args.lam:g}: only with --objective robust")
    if args.objective == "robust" and args.lam is None:
        raise InputError("--lambda = (missing): --objective robust needs the weight λ of F2 (valid range [0, inf))")
    return OBJECTIVES[args.objective](args.lam)


def optimizer_from_args(args):
    """``--optimizer`` (``--lr``, ``--clip`` for Adam) -> :class:`~discus_jax.refinement.Adam` or ``LBFGS``."""
    make = {
        "adam": lambda: R.Adam(learning_rate=float(args.lr), clip_norm=float(args.clip)),
        "lbfgs": lambda: R.LBFGS(),
    }
    return make[args.optimizer]()


def register(sub):
    p = sub.add_parser(
        "refine",
        help="refine a design by gradients through the trajectory (distance, expected legal distance, robust), "
        "or polish a Pareto front (--front)",
        description="Improve a design with optax on a sample-average approximation (common random numbers) of "
        "the objective, at a fixed integration step, inside Table 1's GA box; then re-estimate the start and the "
        "result on fresh perturbed throws at the default step. Writes refine.json and refine.png into --out. "
        "With --front pareto.csv: refine every member of the front for its own Chebyshev weight and compare the "
        "front's hypervolume on fresh throws before and after (polish.json, polish.png). " + F.precision("refine"),
    )
    F.add_design_flags(p, source=True)
    p.add_argument(
        "--front",
        type=F.path,
        default=None,
        metavar="CSV",
        help="polish every member of this pareto.csv (instead of one design) for its own weighted objective",
    )
    p.add_argument("--objective", choices=tuple(OBJECTIVES), default="expected-legal")
    p.add_argument(
        "--lambda", dest="lam", type=F.number, default=None, metavar="L", help="weight of F2 for --objective robust"
    )
    p.add_argument("--optimizer", choices=OPTIMIZERS, default="adam")
    p.add_argument(
        "--steps",
        type=F.whole,
        default=defaults.REFINE_STEPS,
        help=f"optimizer steps (default {defaults.REFINE_STEPS})",
    )
    p.add_argument("--lr", type=F.number, default=0.05, help="Adam learning rate on the logit variables (default 0.05)")
    p.add_argument("--clip", type=F.number, default=1.0, help="clip the global gradient norm to this (default 1)")
    p.add_argument(
        "--mc-samples",
        type=F.whole,
        default=defaults.REFINE_MC_SAMPLES,
        help=f"SAA perturbed throws per step (default {defaults.REFINE_MC_SAMPLES})",
    )
    p.add_argument(
        "--fresh-samples",
        type=F.whole,
        default=defaults.FRESH_SAMPLES,
        help=f"fresh throws for re-estimation (default {defaults.FRESH_SAMPLES})",
    )
    p.add_argument("--seed", type=F.seed, default=0, help="root of the SAA and (independent) fresh keys")
    p.add_argument(
        "--fix", nargs="+", default=None, metavar="NAME", help=f"keep these variables fixed ({', '.join(V.NAMES)})"
    )
    p.add_argument(
        "--sector-tau",
        type=F.number,
        default=defaults.SECTOR_TAU,
        metavar="M",
        help=f"smoothing of the sector indicator [m] (default {defaults.SECTOR_TAU:g})",
    )
    p.add_argument(
        "--refine-dt",
        type=F.number,
        default=defaults.REFINE_DT,
        metavar="S",
        help=f"fixed step while refining [s] (default {defaults.REFINE_DT:g})",
    )
    p.add_argument(
        "--refine-t-max",
        type=F.number,
        default=defaults.REFINE_T_MAX,
        metavar="S",
        help=f"flight-time bound while refining [s] (default {defaults.REFINE_T_MAX:g})",
    )
    F.add_backend_flag(p)
    F.add_output_flags(p, out=("DIR", "folder for refine.json and refine.png (or polish.json, polish.png)"))
    p.set_defaults(out=Path("."))
    p.add_argument("--quiet", action="store_true", help="no per-step progress lines")
    F.add_condition_flags(p)
    F.add_aero_flags(p)
    F.add_integrator_flags(p)
    p.set_defaults(func=run)


def config_from_args(args, objective=None):

    return R.RefineConfig(
        objective=objective_from_args(args) if objective is None else objective,
        optimizer=optimizer_from_args(args),
        steps=int(args.steps),
        mc_samples=int(args.mc_samples),
        seed=int(args.seed),
        tau=float(args.sector_tau),
        dt=float(args.refine_dt),
        t_max=float(args.refine_t_max),
        backend=F.backend_from_args(args),
    ).validate()


def fresh_samples_from_args(args) -> int:
    if int(args.fresh_samples) < 2:
        raise InputError(f"--fresh-samples = {args.fresh_samples}: valid range is [2, inf)")
    return int(args.fresh_samples)


def check_refine_memory(cfg, n_fresh: int, members: int = 1) -> None:
    """Refuse sizes whose gradient (every SAA throw's steps kept for the backward pass) or fresh
    evaluation does not fit in memory (:func:`discus_jax.resources.check_memory`)."""
    import math

    from ..resources import STEP_BYTES, check_memory, throw_bytes

    steps = math.ceil(cfg.t_max / cfg.dt)
    saa = members * ((1 + cfg.mc_samples) if cfg.objective.uses_samples else 1)
    check_memory(
        saa * steps * STEP_BYTES,
        f"--mc-samples = {cfg.mc_samples} ({saa:,} throws of {steps:,} steps, --refine-t-max / --refine-dt)",
        "give a smaller --mc-samples (or a larger --refine-dt)",
    )
    fresh = 2 * members * (1 + n_fresh)
    check_memory(fresh * throw_bytes("float64"), f"--fresh-samples = {n_fresh} ({fresh:,} throws)", "give fewer")


def check_backend(args, cfg, model) -> None:
    """``--backend`` can differentiate this model (before anything is written): a named backend that
    cannot (``native`` with stall hysteresis) is refused, saying why."""
    with F.library_error("--backend", args.backend):
        cfg.gradient_backend(model, np.float64)


def fixed_from_args(args):

    fixed = R.fixed_mask(args.fix or ())
    if fixed.all():
        raise InputError("--fix: every variable is fixed; nothing to refine")
    return fixed


@contextlib.contextmanager
def out_files(args, names):
    """Reserve ``names`` in the ``--out`` folder (made if missing, and removed again if the command fails)."""
    out = check_new_folder("--out", Path(args.out))
    made = not out.exists()
    out.mkdir(exist_ok=True)
    try:
        with Outputs(input_files(args)) as outs:
            yield outs, [outs.file("--out", out / n, figure=n.endswith(".png")) for n in names]
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise


def settings_doc(args, cfg, cond, model, integ, n_fresh) -> dict:
    return {
        "optimizer": cfg.optimizer.name,
        "learning_rate": getattr(cfg.optimizer, "learning_rate", None),
        "clip_norm": getattr(cfg.optimizer, "clip_norm", None),
        "steps": cfg.steps,
        "mc_samples": cfg.mc_samples,
        "seed": cfg.seed,
        "sector_tau_m": cfg.tau,
        "refine_dt_s": cfg.dt,
        "refine_t_max_s": cfg.t_max,
        "backend": cfg.gradient_backend(model, np.float64).name,
        "fixed": list(args.fix or []),
        "fresh_samples": n_fresh,
        "fresh_integrator": integ.json(),
        "conditions": {
            "speed": cond.speed,
            "release": list(cond.release),
            "rho": cond.rho,
            "g": cond.g,
            "wind": list(cond.wind),
            "sector_deg": cond.sector_deg,
            "i_l": number_or_none(cond.i_l),
            "wind_profile": cond.wind_profile,
            "wind_height": cond.wind_height,
            "roughness": cond.roughness,
        },
        "aero": {"table": str(model.table.source), "interp": args.interp, "enabled": not args.no_aero},
    }


def run(args) -> int:
    if args.front is not None:
        from .refine_front import run_polish

        return run_polish(args)

    x0 = F.design_from_args(args)
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    cfg = config_from_args(args)
    n_fresh = fresh_samples_from_args(args)
    check_refine_memory(cfg, n_fresh)
    fixed = fixed_from_args(args)
    implement_box(args).check(x0, fixed)
    check_new_folder("--out", Path(args.out))
    model = F.aero_from_args(args)
    check_backend(args, cfg, model)
    with out_files(args, ("refine.json", "refine.png")) as (outs, (json_out, png_out)):
        _refine(args, x0, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out)
        outs.commit()
    return 0


def _refine(args, x0, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out):
    from ..plots import plot_refine

    say = (lambda *a, **k: None) if args.quiet else print
    per = (1 + cfg.mc_samples) if cfg.objective.uses_samples else 1
    free = [n for n, f in zip(V.NAMES, fixed) if not f]
    lam = getattr(cfg.objective, "lam", None)
    say(
        f"refine {cfg.objective.name}{f' (λ = {lam:g})' if lam is not None else ''}: "
        f"{cfg.optimizer.name}, {cfg.steps} steps x {per} throws (SAA n = {cfg.mc_samples}, seed {cfg.seed}), "
        f"inertial RK4 at a fixed {cfg.dt * 1e3:g} ms; {len(free)} free variables"
        + (f" (fixed: {', '.join(args.fix)})" if args.fix else "")
    )

    def progress(k, v, aux):
        if args.quiet:
            return
        extra = f"  fouls {int(aux['fouls'])}/{cfg.mc_samples}" if cfg.objective.uses_samples else ""
        nl = f"  NOT LANDED {int(aux['not_landed'])}" if aux["not_landed"] else ""
        print(
            f"step {k + 1:4d}/{cfg.steps}  J {v:9.4f} m  distance {aux['distance']:7.3f} m  "
            f"g1 {aux['g1']:7.3f} m  |grad| {aux['grad_norm']:9.3g}{extra}{nl}"
        )

    res = R.refine(x0, cond, model, cfg, fixed=fixed, progress=progress, box=implement_box(args))
    say(
        f"in sample: J {res.history.value[0]:.4f} -> {res.history.value[res.best_step]:.4f} m "
        f"(best at step {res.best_step}); {res.trajectories:,} trajectories, {res.wall_s:.1f} s "
        f"({res.compile_s:.1f} s compiling)"
    )
    if res.nonfinite_steps:
        say(f"warning: {res.nonfinite_steps} step(s) had a non-finite gradient and were skipped")

    sim = F.batch_simulator(integ, cond, model, backend=cfg.backend)
    _, fresh_key = R.refine_keys(cfg.seed)
    t0 = time.perf_counter()
    fe = R.fresh_evaluation(
        cfg.objective, np.stack([res.x_start, res.x_end]), sim, fresh_key, n_fresh, boot_seed=cfg.seed
    )
    fresh_s = time.perf_counter() - t0
    gain = fe.gain[1]
    if gain.value > 2 * gain.se:
        verdict = "holds out of sample"
    elif gain.value < -2 * gain.se:
        verdict = "reversed out of sample (the refined design is worse on fresh throws)"
    else:
        verdict = "not significant out of sample (|gain| <= 2 standard errors)"

    def row(label, j):
        s = fe.stats[j]
        return (
            f"{label:6s} J {fe.objective[j].value:9.3f} ± {fe.objective[j].se:.3f} m   distance "
            f"{s['distance'].value:7.3f} m ({'in' if s['in_sector'].value > 0 else 'OUT of'} sector)  mean "
            f"{s['mean_distance'].value:7.3f} ± {s['mean_distance'].se:.3f}  F2 {s['f2'].value:6.3f} ± "
            f"{s['f2'].se:.3f}  legal {s['expected_legal'].value:7.3f} ± {s['expected_legal'].se:.3f}  "
            f"fouls {100 * s['foul_fraction'].value:5.1f} %"
        )

    say(f"out of sample (n = {fe.n} fresh throws, {F.describe_integrator(integ)}, hard sector):")
    say(row("start", 0))
    say(row("end", 1))
    say(f"gain   {gain.value:+.3f} ± {gain.se:.3f} m (paired): {verdict}")

    def state(j, x, step):
        s = fe.stats[j]
        return {
            "design": V.as_dict(x),
            "step": step,
            "in_sample": {
                "objective_m": number_or_none(res.history.value[step]),
                "distance_m": number_or_none(res.history.distance[step]),
                "g1_m": number_or_none(res.history.g1[step]),
            },
            "out_of_sample": {"objective_m": estimate_doc(fe.objective[j])}
            | {k: estimate_doc(v) for k, v in s.items()},
        }

    doc = {
        "objective": {"name": cfg.objective.name, "lambda": lam, "minimized": "J [m]; see discus_jax.refine"},
        "start": state(0, res.x_start, 0),
        "end": state(1, res.x_end, res.best_step),
        "last": {"design": V.as_dict(res.x_last), "step": cfg.steps},
        "gain": {
            "in_sample_m": number_or_none(res.history.value[0] - res.history.value[res.best_step]),
            "out_of_sample_m": estimate_doc(gain),
            "verdict": verdict,
        },
        "settings": settings_doc(args, cfg, cond, model, integ, fe.n)
        | {"from": None if args.from_file is None else str(args.from_file), "row": args.row},
        "cost": {
            "refine_trajectories": res.trajectories,
            "fresh_trajectories": fe.trajectories,
            "refine_wall_s": res.wall_s,
            "refine_compile_s": res.compile_s,
            "fresh_wall_s": fresh_s,
            "nonfinite_steps": res.nonfinite_steps,
        },
        "history": {
            "objective_m": [number_or_none(v) for v in res.history.value],
            "distance_m": [number_or_none(v) for v in res.history.distance],
            "g1_m": [number_or_none(v) for v in res.history.g1],
            "grad_norm": [number_or_none(v) for v in res.history.grad_norm],
            "evaluations": [int(v) for v in res.history.evaluations],
        },
        "versions": versions(),
    }
    json_out.tmp.write_text(json.dumps(doc, indent=2) + "\n")
    plot_refine(
        res, fe, fixed, png_out.tmp, title=f"refine for {cfg.objective.name}: {verdict}", objective=cfg.objective
    )
    say(f"files: {json_out.path}, {png_out.path}")
