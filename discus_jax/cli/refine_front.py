"""``discus-jax refine --front pareto.csv``: polish every member of a front for its own Chebyshev weight.

Each member is refined for :class:`~discus_jax.refinement.Chebyshev` with its own weight
(:func:`discus_jax.refinement.polish_front`), and the front's hypervolume on fresh throws is
compared before and after (:func:`discus_jax.refinement.fresh_front_evaluation`). The flags are
the refine command's (:mod:`discus_jax.cli.refine`); every input is checked and every output
reserved before anything is computed.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .. import refinement as R
from .. import variables as V
from ..objectives import HV_REF
from ..provenance import versions
from ..variables import InputError
from . import flags as F
from .implement import implement_box
from .outputs import check_new_folder, number_or_none
from .refine import (
    check_backend,
    check_refine_memory,
    config_from_args,
    estimate_doc,
    fixed_from_args,
    fresh_samples_from_args,
    out_files,
    settings_doc,
)

__all__ = ["run_polish"]


#: Flags that pick the one design or objective of a plain refine; --front refuses them.
_NOT_WITH_FRONT = ("--from", "--row", "--objective", "--lambda", *(v.flag for v in V.VARIABLES))


def _run_front_budget(front: Path) -> dict | None:
    """pop and n of the run that wrote ``front`` (its folder's run.json), or None."""
    try:
        c = json.loads((Path(front).parent / "run.json").read_text())["config"]
        return {"pop": int(c["pop"]), "mc_samples": int(c["mc_samples"]), "generations": int(c["generations"])}
    except (OSError, ValueError, KeyError, TypeError):
        return None


def run_polish(args) -> int:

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
    cfg = config_from_args(args, objective=R.Chebyshev())
    if not isinstance(cfg.optimizer, R.Adam):
        raise InputError(f"--optimizer {cfg.optimizer.name}: --front polishes with adam (one step for all members)")
    n_fresh = fresh_samples_from_args(args)
    check_refine_memory(cfg, n_fresh, members=len(X))
    fixed = fixed_from_args(args)
    box = implement_box(args)
    for j, x in enumerate(X):
        try:
            box.check(x, fixed)
        except InputError as e:
            raise InputError(f"--front = {args.front}: row {j}: {e}") from None
    check_new_folder("--out", Path(args.out))
    model = F.aero_from_args(args)
    check_backend(args, cfg, model)
    with out_files(args, ("polish.json", "polish.png")) as (outs, (json_out, png_out)):
        _polish(args, X, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out)
        outs.commit()
    return 0


def _polish(args, X, cond, integ, cfg, n_fresh, fixed, model, json_out, png_out):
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

    res = R.polish_front(X, cond, model, cfg, fixed=fixed, progress=progress, box=implement_box(args))
    sim = F.batch_simulator(integ, cond, model, backend=cfg.backend)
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
                    "distance_m": number_or_none(fe.distance[0, j]),
                    "f2_m": number_or_none(fe.f2[0, j]),
                    "in_sector": bool(fe.feasible[0, j]),
                },
                "end": {
                    "design": V.as_dict(res.x_end[j]),
                    "distance_m": number_or_none(fe.distance[1, j]),
                    "f2_m": number_or_none(fe.f2[1, j]),
                    "in_sector": bool(fe.feasible[1, j]),
                },
                "in_sample_objective": [number_or_none(v) for v in res.value[:, j]],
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
            "reference": list(HV_REF),
            "objectives": "(-distance [m], F2 [m]) of the members whose nominal throw lands in the sector",
            "fresh_samples": fe.n,
            "before": estimate_doc(hv0),
            "after": estimate_doc(hv1),
            "gain": estimate_doc(gain),
            "union": estimate_doc(fe.union),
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
        "settings": settings_doc(args, cfg, cond, model, integ, fe.n),
        "members": members,
        "versions": versions(),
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
