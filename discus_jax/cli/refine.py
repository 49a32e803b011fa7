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
import math
import time
from pathlib import Path

import numpy as np

from .. import variables as V
from ..variables import InputError
from . import flags as F
from .outputs import Outputs, check_new_folder

__all__ = ["register", "run"]


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _est(e) -> dict:
    return {"value": _num(e.value), "se": _num(e.se)}


def register(sub):
    p = sub.add_parser(
        "refine",
        help="refine a design by gradients through the trajectory (distance, expected legal distance, robust), "
        "or polish a Pareto front (--front)",
        description="Improve a design with optax on a sample-average approximation (common random numbers) of "
        "the objective, at a fixed integration step, inside Table 1's GA box; then re-estimate the start and the "
        "result on fresh perturbed throws at the default step. Writes refine.json and refine.png into --out. "
        "With --front pareto.csv: refine every member of the front for its own Chebyshev weight and compare the "
        "front's hypervolume on fresh throws before and after (polish.json, polish.png).",
    )
    F.add_design_flags(p, source=True)
    p.add_argument(
        "--front",
        type=Path,
        default=None,
        metavar="CSV",
        help="polish every member of this pareto.csv (instead of one design) for its own weighted objective",
    )
    p.add_argument("--objective", choices=F.OBJECTIVES, default="expected-legal")
    p.add_argument(
        "--lambda", dest="lam", type=F.number, default=None, metavar="L", help="weight of F2 for --objective robust"
    )
    p.add_argument("--optimizer", choices=F.OPTIMIZERS, default="adam")
    p.add_argument("--steps", type=F.whole, default=100, help="optimizer steps (default 100)")
    p.add_argument("--lr", type=F.number, default=0.05, help="Adam learning rate on the logit variables (default 0.05)")
    p.add_argument("--clip", type=F.number, default=1.0, help="clip the global gradient norm to this (default 1)")
    p.add_argument("--mc-samples", type=F.whole, default=64, help="SAA perturbed throws per step (default 64)")
    p.add_argument("--fresh-samples", type=F.whole, default=2000, help="fresh throws for re-estimation (default 2000)")
    p.add_argument("--seed", type=F.seed, default=0, help="root of the SAA and (independent) fresh keys")
    p.add_argument(
        "--fix", nargs="+", default=None, metavar="NAME", help=f"keep these variables fixed ({', '.join(V.NAMES)})"
    )
    p.add_argument(
        "--sector-tau", type=F.number, default=0.25, metavar="M", help="smoothing of the sector indicator [m]"
    )
    p.add_argument("--refine-dt", type=F.number, default=0.01, metavar="S", help="fixed step while refining [s]")
    p.add_argument("--refine-t-max", type=F.number, default=8.0, metavar="S", help="flight-time bound while refining")
    F.add_output_flags(p, out=("DIR", "folder for refine.json and refine.png (or polish.json, polish.png)"))
    p.set_defaults(out=Path("."))
    p.add_argument("--quiet", action="store_true", help="no per-step progress lines")
    F.add_condition_flags(p)
    F.add_aero_flags(p)
    F.add_integrator_flags(p)
    p.set_defaults(func=run)


def _config(args, objective=None):
    from .. import refine as R

    return R.RefineConfig(
        objective=F.objective_from_args(args) if objective is None else objective,
        optimizer=F.optimizer_from_args(args),
        steps=int(args.steps),
        mc_samples=int(args.mc_samples),
        seed=int(args.seed),
        tau=float(args.sector_tau),
        dt=float(args.refine_dt),
        t_max=float(args.refine_t_max),
    ).validate()


def _fresh_samples(args) -> int:
    if int(args.fresh_samples) < 2:
        raise InputError(f"--fresh-samples = {args.fresh_samples}: valid range is [2, inf)")
    return int(args.fresh_samples)


def _fixed(args):
    from .. import refine as R

    fixed = R.fixed_mask(args.fix or ())
    if fixed.all():
        raise InputError("--fix: every variable is fixed; nothing to refine")
    return fixed


@contextlib.contextmanager
def _out_files(args, names):
    """Reserve ``names`` in the ``--out`` folder (made if missing, and removed again if the command fails)."""
    out = check_new_folder("--out", Path(args.out))
    made = not out.exists()
    out.mkdir(exist_ok=True)
    try:
        with Outputs() as outs:
            yield outs, [outs.file("--out", out / n, figure=n.endswith(".png")) for n in names]
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise


def _settings(args, cfg, cond, model, integ, n_fresh) -> dict:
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
            "i_l": _num(cond.i_l),
            "wind_profile": cond.wind_profile,
            "wind_height": cond.wind_height,
            "roughness": cond.roughness,
        },
        "aero": {"table": str(model.table.source), "interp": args.interp, "enabled": not args.no_aero},
    }


def run(args) -> int:
    if args.front is not None:
        return _run_polish(args)
    x0 = F.design_from_args(args)
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    cfg = _config(args)
    n_fresh = _fresh_samples(args)
    fixed = _fixed(args)
    box = F.implement_box(args)
    box.check(x0, fixed)
    check_new_folder("--out", Path(args.out))
    model = F.aero_from_args(args)
    with _out_files(args, ("refine.json", "refine.png")) as (outs, (json_out, png_out)):
        _refine(args, x0, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out)
        outs.commit()
    return 0


def _refine(args, x0, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out):
    from .. import refine as R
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

    res = R.refine(x0, cond, model, cfg, fixed=fixed, progress=progress, box=F.implement_box(args))
    say(
        f"in sample: J {res.history.value[0]:.4f} -> {res.history.value[res.best_step]:.4f} m "
        f"(best at step {res.best_step}); {res.trajectories:,} trajectories, {res.wall_s:.1f} s "
        f"({res.compile_s:.1f} s compiling)"
    )
    if res.nonfinite_steps:
        say(f"warning: {res.nonfinite_steps} step(s) had a non-finite gradient and were skipped")

    sim = F.batch_simulator(integ, cond, model)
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
                "objective_m": _num(res.history.value[step]),
                "distance_m": _num(res.history.distance[step]),
                "g1_m": _num(res.history.g1[step]),
            },
            "out_of_sample": {"objective_m": _est(fe.objective[j])} | {k: _est(v) for k, v in s.items()},
        }

    doc = {
        "objective": {"name": cfg.objective.name, "lambda": lam, "minimized": "J [m]; see discus_jax.refine"},
        "start": state(0, res.x_start, 0),
        "end": state(1, res.x_end, res.best_step),
        "last": {"design": V.as_dict(res.x_last), "step": cfg.steps},
        "gain": {
            "in_sample_m": _num(res.history.value[0] - res.history.value[res.best_step]),
            "out_of_sample_m": _est(gain),
            "verdict": verdict,
        },
        "settings": _settings(args, cfg, cond, model, integ, fe.n)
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
            "objective_m": [_num(v) for v in res.history.value],
            "distance_m": [_num(v) for v in res.history.distance],
            "g1_m": [_num(v) for v in res.history.g1],
            "grad_norm": [_num(v) for v in res.history.grad_norm],
            "evaluations": [int(v) for v in res.history.evaluations],
        },
        "versions": R.versions(),
    }
    json_out.tmp.write_text(json.dumps(doc, indent=2) + "\n")
    plot_refine(res, fe, fixed, png_out.tmp, title=f"refine {cfg.objective.name}: {verdict}")
    say(f"files: {json_out.path}, {png_out.path}")


# ----------------------------------------------------------------------------- --front (polish)

#: Flags that pick the one design or objective of a plain refine; --front refuses them.
_NOT_WITH_FRONT = ("--from", "--row", "--objective", "--lambda", *(v.flag for v in V.VARIABLES))


def _run_front_budget(front: Path) -> dict | None:
    """pop and n of the run that wrote ``front`` (its folder's run.json), or None."""
    try:
        c = json.loads((Path(front).parent / "run.json").read_text())["config"]
        return {"pop": int(c["pop"]), "mc_samples": int(c["mc_samples"]), "generations": int(c["generations"])}
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _run_polish(args) -> int:
    from .. import refine as R

    given = F.given_flags(getattr(args, "argv", None))
    clash = [f for f in _NOT_WITH_FRONT if f in given]
    if clash:
        raise InputError(
            f"--front {args.front}: polishes the front's own designs, each for its own Chebyshev weight; "
            f"{', '.join(clash)} do not apply"
        )
    X, _ = F.designs_from_csv(args.front, "--front")
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    cfg = _config(args, objective=R.Chebyshev())
    if not isinstance(cfg.optimizer, R.Adam):
        raise InputError(f"--optimizer {cfg.optimizer.name}: --front polishes with adam (one step for all members)")
    n_fresh = _fresh_samples(args)
    fixed = _fixed(args)
    for j, x in enumerate(X):
        try:
            R.GA_BOX.check(x, fixed)
        except InputError as e:
            raise InputError(f"--front = {args.front}: row {j}: {e}") from None
    check_new_folder("--out", Path(args.out))
    model = F.aero_from_args(args)
    with _out_files(args, ("polish.json", "polish.png")) as (outs, (json_out, png_out)):
        _polish(args, X, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out)
        outs.commit()
    return 0


def _polish(args, X, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out):
    from .. import refine as R
    from ..plots import plot_polish

    say = (lambda *a, **k: None) if args.quiet else print
    k = len(X)
    say(
        f"polish {k} front members of {args.front}: each for its own Chebyshev weight, adam, {cfg.steps} steps x "
        f"{k} x (1 + {cfg.mc_samples}) throws (SAA seed {cfg.seed}), inertial RK4 at a fixed {cfg.dt * 1e3:g} ms"
    )

    def progress(s, v):
        if not args.quiet:
            print(f"step {s + 1:4d}/{cfg.steps}  J mean {np.mean(v):8.5f}  min {np.min(v):8.5f}  max {np.max(v):8.5f}")

    res = R.polish_front(X, cond, model, cfg, fixed=fixed, progress=progress)
    sim = F.batch_simulator(integ, cond, model)
    _, fresh_key = R.refine_keys(cfg.seed)
    t0 = time.perf_counter()
    fe = R.fresh_front_evaluation(np.stack([res.x_start, res.x_end]), sim, fresh_key, n_fresh, boot_seed=cfg.seed)
    fresh_s = time.perf_counter() - t0
    hv0, hv1, gain = fe.hypervolume[0], fe.hypervolume[1], fe.gain[1]
    if gain.value > 2 * gain.se:
        verdict = "the polished front's hypervolume is larger on fresh throws"
    elif gain.value < -2 * gain.se:
        verdict = "the polished front's hypervolume is smaller on fresh throws"
    else:
        verdict = "no significant change of the hypervolume on fresh throws (|gain| <= 2 standard errors)"
    run = _run_front_budget(args.front)
    per_gen = None if run is None else run["pop"] * (1 + run["mc_samples"])
    equiv = None if per_gen is None else res.trajectories / per_gen
    say(f"fresh throws (n = {fe.n}, {F.describe_integrator(integ)}, hard sector; key independent of the SAA set):")
    say(f"  hypervolume before {hv0.value:9.3f} ± {hv0.se:.3f}   after {hv1.value:9.3f} ± {hv1.se:.3f}")
    say(f"  gain {gain.value:+.3f} ± {gain.se:.3f} (paired): {verdict}; both fronts together {fe.union.value:.3f}")
    say(
        f"  polish: {res.trajectories:,} trajectories in {res.wall_s:.1f} s ({res.compile_s:.1f} s compiling)"
        + (
            f" = {equiv:.2f} generations of the run (pop {run['pop']} x (1 + {run['mc_samples']}) = "
            f"{per_gen:,} per generation)"
            if run is not None and equiv is not None
            else " (no run.json beside the front: generations not compared)"
        )
    )
    members = []
    for j in range(k):
        members.append(
            {
                "row": j,
                "weight": float(res.weights[j]),
                "best_step": int(res.best_step[j]),
                "start": {
                    "design": V.as_dict(res.x_start[j]),
                    "distance_m": _num(fe.distance[0, j]),
                    "f2_m": _num(fe.f2[0, j]),
                    "in_sector": bool(fe.feasible[0, j]),
                },
                "end": {
                    "design": V.as_dict(res.x_end[j]),
                    "distance_m": _num(fe.distance[1, j]),
                    "f2_m": _num(fe.f2[1, j]),
                    "in_sector": bool(fe.feasible[1, j]),
                },
                "in_sample_objective": [_num(v) for v in res.value[:, j]],
            }
        )
        say(
            f"  row {j:3d}  w {res.weights[j]:.3f}  distance {fe.distance[0, j]:7.3f} -> {fe.distance[1, j]:7.3f} m  "
            f"F2 {fe.f2[0, j]:6.3f} -> {fe.f2[1, j]:6.3f} m" + ("" if fe.feasible[1, j] else "  OUT of sector")
        )
    doc = {
        "front": str(args.front),
        "objective": {
            "name": "chebyshev",
            "minimized": "max(w f1, (1 - w) f2) + 0.01 (f1 + f2), f = ((-legal distance, F2) - ideal) / scale; "
            "w per member from its start (discus_jax.refine.chebyshev_weight)",
        },
        "hypervolume": {
            "reference": list(R.HV_REF),
            "objectives": "(-distance [m], F2 [m]) of the members whose nominal throw lands in the sector",
            "fresh_samples": fe.n,
            "before": _est(hv0),
            "after": _est(hv1),
            "gain": _est(gain),
            "union": _est(fe.union),
            "verdict": verdict,
        },
        "cost": {
            "polish_trajectories": res.trajectories,
            "fresh_trajectories": fe.trajectories,
            "polish_wall_s": res.wall_s,
            "polish_compile_s": res.compile_s,
            "fresh_wall_s": fresh_s,
            "nonfinite_member_steps": res.nonfinite_steps,
            "run": run,
            "trajectories_per_generation": per_gen,
            "equivalent_generations": equiv,
        },
        "settings": _settings(args, cfg, cond, model, integ, fe.n),
        "members": members,
        "versions": R.versions(),
    }
    json_out.tmp.write_text(json.dumps(doc, indent=2) + "\n")
    plot_polish(
        fe.distance,
        fe.f2,
        fe.feasible,
        png_out.tmp,
        title=f"polish {k} members: hypervolume {hv0.value:.2f} -> {hv1.value:.2f} (fresh n = {fe.n})",
    )
    say(f"files: {json_out.path}, {png_out.path}")
