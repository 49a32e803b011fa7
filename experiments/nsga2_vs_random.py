"""NSGA-II against random search with the same number of robust evaluations.

NSGA-II (the ``quick`` preset by default: pop 64, 30 generations, n = 16, mc;
survivors resampled each generation unless ``--no-survivor-resampling``) spends
``T`` trajectories (``history.csv``'s count). Random search evaluates ``T / (1 + n)``
designs drawn uniformly in Table 1's GA box (the same number of trajectories), with
the same jitted robust evaluator (same n, sampler and formulation); its front is the
feasible non-dominated set of everything it evaluated. NSGA-II's front is the
feasible non-dominated set of its final population (as ``pareto.csv``).

Both fronts' F2 values are n = 16 estimates selected for being low (the winner's
curse), so both fronts are re-evaluated with ``--reeval-n`` (default 1000) fresh
perturbations per member drawn with the run's final-re-evaluation key (independent
of every search key), with standard errors (:mod:`discus_jax.objectives`), and
their hypervolumes and dominance recomputed on the fresh values; the
selection-vs-fresh gap of F2 (mean ratio, mean difference) is reported per front.

Reported: hypervolumes (reference ``discus_jax.objectives.HV_REF``: distance 0 m, F2 5 m), the
fraction of random-front points dominated by the NSGA-II front (and the converse),
best distances and lowest F2. Writes ``experiments/results/nsga2_vs_random.json``, its table
``nsga2_vs_random.md`` and ``nsga2_vs_random.png``.

Usage::

    python experiments/nsga2_vs_random.py [--pop 64] [--generations 30] [--mc-samples 16] [--reeval-n 1000] [--quick]
    python experiments/nsga2_vs_random.py --tables   # nsga2_vs_random.md again from the stored JSON
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

N_DEVICES = use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import (  # noqa: E402
    SHEPARD_DEFAULT,
    STEP_RULE_HALVINGS,
    TABLES_HELP,
    command,
    earlier,
    hypervolume,
    machine,
    md_table,
    num,
    pct,
    stored,
    table_line,
    write_markdown,
)

from discus_jax import pareto  # noqa: E402
from discus_jax.defaults import FINAL_SAMPLES  # noqa: E402
from discus_jax.objectives import HV_REF, objectives  # noqa: E402
from discus_jax.optimization import PRESETS, OptimizeConfig, Optimizer  # noqa: E402
from discus_jax.optimization.runner import FINAL_BATCH, front_metrics  # noqa: E402
from discus_jax.robustness import evaluate_batched, make_robust_evaluator  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, N_VARS  # noqa: E402


def front_of(F, cv):
    mask = np.asarray(pareto.pareto_mask(jnp.asarray(F), jnp.asarray(cv)))
    return np.nonzero(mask)[0]


def hv(F) -> float:
    """Hypervolume of ``F: float[k, 2]`` = (-distance, F2) against :data:`HV_REF`."""
    F = np.asarray(F, dtype=float).reshape(-1, 2)
    return hypervolume(-F[:, 0], F[:, 1])


def dominated_fraction(A, B) -> float:
    """Share of the points of B (minimization, [k, 2]) dominated by some point of A."""
    A, B = np.asarray(A, float), np.asarray(B, float)
    if len(B) == 0:
        return float("nan")
    le = np.all(A[:, None, :] <= B[None, :, :], axis=-1)
    lt = np.any(A[:, None, :] < B[None, :, :], axis=-1)
    return float(np.mean(np.any(le & lt, axis=0)))


def evaluate_in_batches(ev, X, pop, key):
    """Objectives ``(F, cv, aux)`` of ``X`` (rows) in batches of ``pop`` (one compiled shape)."""
    F, cv, aux = objectives(jax.tree_util.tree_map(jnp.asarray, evaluate_batched(ev, X.astype(np.float32), key, pop)))
    return np.asarray(F, float), np.asarray(cv, float), aux


def markdown(res: dict) -> str:
    """The figures of ``nsga2_vs_random.json`` as markdown: both fronts on the search's estimates
    and re-estimated on fresh samples."""
    st, nsga, rnd, re = res["settings"], res["nsga2"], res["random"], res.get("reevaluated")
    n = st["mc_samples"]
    rows = [
        ["trajectories (designs evaluated × (1 + n))", f"{st['throws_each']:,}", f"{st['throws_each']:,}"],
        ["front members", str(nsga["front_size"]), str(rnd["front_size"])],
        [f"hypervolume, search F2 (n = {n})", f"{nsga['hypervolume']:.2f}", f"{rnd['hypervolume']:.2f}"],
        ["longest throw on the front [m]", f"{nsga['best_distance_m']:.2f}", f"{rnd['best_distance_m']:.2f}"],
        [f"lowest search F2 on the front (n = {n}) [m]", f"{nsga['min_f2_m']:.3f}", f"{rnd['min_f2_m']:.3f}"],
        [
            "the other front's members it dominates (search F2)",
            pct(res["random_front_dominated_by_nsga2"]),
            pct(res["nsga2_front_dominated_by_random"]),
        ],
    ]
    if re:
        rows += [
            [
                f"hypervolume, fresh F2 (n = {re['n']:,})",
                f"{re['nsga2_hypervolume']:.2f}",
                f"{re['random_hypervolume']:.2f}",
            ],
            [
                "the other front's members it dominates (fresh F2)",
                pct(re["random_front_dominated_by_nsga2"]),
                pct(re["nsga2_front_dominated_by_random"]),
            ],
            [
                "fresh F2 / search F2 on the front, mean",
                num(re["nsga2_gap"]["f2_fresh_over_search_mean"]),
                num(re["random_gap"]["f2_fresh_over_search_mean"]),
            ],
            [
                "fresh − search F2 on the front, mean [m]",
                num(re["nsga2_gap"]["f2_fresh_minus_search_mean_m"], "+.3f"),
                num(re["random_gap"]["f2_fresh_minus_search_mean_m"], "+.3f"),
            ],
        ]
    lines = [
        f"Both searches spend {st['throws_each']:,} trajectories (NSGA-II: pop {st['pop']}, {st['generations']} "
        f"generations, n = {n} {st['sampler']} perturbations per design, survivors "
        f"{'resampled' if st['resample_survivors'] else 'not resampled'}, seed {st['seed']}; random search: designs "
        f"uniform in Table 1's GA box, the same evaluator). Hypervolume reference (distance, F2) = "
        f"({st['hv_ref'][0]:g} m, {st['hv_ref'][1]:g} m).",
        "",
        *md_table(["", "NSGA-II", "random search"], rows),
        "",
        table_line(res, "python experiments/nsga2_vs_random.py", earlier(res, SHEPARD_DEFAULT, STEP_RULE_HALVINGS)),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results")
    p.add_argument("--pop", type=int, default=PRESETS["quick"]["pop"])
    p.add_argument("--generations", type=int, default=PRESETS["quick"]["generations"])
    p.add_argument("--mc-samples", type=int, default=PRESETS["quick"]["mc_samples"])
    p.add_argument(
        "--reeval-n", type=int, default=FINAL_SAMPLES, help="fresh n for re-evaluating both fronts (0: skip)"
    )
    p.add_argument("--no-survivor-resampling", action="store_true", help="NSGA-II without survivors' resampling")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="pop 8, 2 generations, n 4, re-evaluation n 16 (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        res = stored(a.out / "nsga2_vs_random.json", "nsga2_vs_random.py")
        print(f"wrote {write_markdown(a.out / 'nsga2_vs_random.md', markdown(res))}")
        return
    if a.quick:
        a.pop, a.generations, a.mc_samples, a.reeval_n = 8, 2, 4, 16
    a.out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()

    cfg = OptimizeConfig(
        algorithm="nsga2",
        pop=a.pop,
        generations=a.generations,
        mc_samples=a.mc_samples,
        seed=a.seed,
        final_samples=a.reeval_n,
        resample_survivors=not a.no_survivor_resampling,
    )
    ev = make_robust_evaluator(
        cfg.conditions,
        cfg.aero_model(),
        n=cfg.mc_samples,
        sampler=cfg.sampler_object(cfg.seed),
        crn=cfg.crn,
        solver=cfg.solver(),
        t_max=cfg.t_max,
        backend=cfg.backend_object(),
    )
    opt = Optimizer(cfg, evaluate=ev)
    throws = opt.evaluations_after(cfg.generations)
    n_designs = throws // (1 + cfg.mc_samples)
    print(
        f"NSGA-II: pop {cfg.pop}, {cfg.generations} generations, n = {cfg.mc_samples} ({cfg.sampler}, survivors "
        f"{'resampled' if cfg.resample_survivors else 'not resampled'}); {throws:,} throws each on {N_DEVICES} device(s)"
    )

    # ---- NSGA-II
    t0 = time.perf_counter()
    state = opt.init_state()
    hv_hist = [front_metrics(state.population)[0]]
    for g in range(1, cfg.generations + 1):
        state = opt.step(state, g)
        hv_hist.append(front_metrics(state.population)[0])
    pop = jax.block_until_ready(state.population)
    t_nsga = time.perf_counter() - t0
    Fn, cvn = np.asarray(pop.F, float), np.asarray(pop.cv, float)
    Xn = np.asarray(pop.X, float)
    fn = front_of(Fn, cvn)
    print(f"  {t_nsga:.1f} s; front {len(fn)} points, HV {hv(Fn[fn]):.2f}")

    # ---- random search, same number of designs, same evaluator
    t0 = time.perf_counter()
    rng = np.random.default_rng(10_000 + a.seed)
    Xr = GA_LOW + rng.random((n_designs, N_VARS)) * (GA_HIGH - GA_LOW)
    Fr, cvr, _ = evaluate_in_batches(ev, Xr, cfg.pop, jax.random.key(10_000 + a.seed))
    t_rand = time.perf_counter() - t0
    fr = front_of(Fr, cvr)
    print(
        f"random search: {n_designs} designs in {t_rand:.1f} s; {int(np.sum(cvr <= 0))} feasible; "
        f"front {len(fr)} points, HV {hv(Fr[fr]):.2f}"
    )

    A, B = Fn[fn], Fr[fr]
    res = {
        "settings": {
            "pop": cfg.pop,
            "generations": cfg.generations,
            "mc_samples": cfg.mc_samples,
            "sampler": cfg.sampler,
            "formulation": cfg.formulation,
            "dtype": "float32",
            "seed": a.seed,
            "resample_survivors": cfg.resample_survivors,
            "random_designs": n_designs,
            "throws_each": throws,
            "hv_ref": list(HV_REF),
        },
        "nsga2": {
            "hypervolume": hv(A),
            "front_size": len(fn),
            "best_distance_m": float(-A[:, 0].min()),
            "min_f2_m": float(A[:, 1].min()),
            "hypervolume_history": hv_hist,
            "wall_time_s": t_nsga,
            "front": [{"distance_m": float(-f[0]), "f2_m": float(f[1])} for f in A],
        },
        "random": {
            "hypervolume": hv(B),
            "front_size": len(fr),
            "feasible": int(np.sum(cvr <= 0)),
            "best_distance_m": float(-B[:, 0].min()),
            "min_f2_m": float(B[:, 1].min()),
            "wall_time_s": t_rand,
            "front": [{"distance_m": float(-f[0]), "f2_m": float(f[1])} for f in B],
        },
        "random_front_dominated_by_nsga2": dominated_fraction(A, B),
        "nsga2_front_dominated_by_random": dominated_fraction(B, A),
    }
    print(
        f"random-front points dominated by the NSGA-II front: {100 * res['random_front_dominated_by_nsga2']:.0f} %"
        f"; NSGA-II points dominated by the random front: {100 * res['nsga2_front_dominated_by_random']:.0f} %"
    )

    # ---- re-evaluation of both fronts: fresh n, the run's final key (independent of all search keys)
    re = None
    if a.reeval_n >= 2:
        t0 = time.perf_counter()
        Xboth = np.concatenate([Xn[fn], Xr[fr]]).astype(np.float32)
        rob = evaluate_batched(opt.final_evaluate, Xboth, opt.final_key, FINAL_BATCH)
        # nominal distances are deterministic (F1 and feasibility unchanged); F2 is re-estimated
        f2 = np.asarray(rob.f2, float)
        An = np.stack([np.r_[A[:, 0], B[:, 0]], f2], 1)[: len(fn)]
        Br = np.stack([np.r_[A[:, 0], B[:, 0]], f2], 1)[len(fn) :]
        se = np.asarray(rob.f2_se, float)

        def gap(fresh, sel):
            return {
                "f2_fresh_over_search_mean": float(np.mean(fresh / sel)),
                "f2_fresh_minus_search_mean_m": float(np.mean(fresh - sel)),
            }

        re = {
            "n": a.reeval_n,
            "how": "fresh mc perturbations per member with the run's final-re-evaluation key; F2 SE by the delta method",
            "nsga2_hypervolume": hv(An),
            "random_hypervolume": hv(Br),
            "random_front_dominated_by_nsga2": dominated_fraction(An, Br),
            "nsga2_front_dominated_by_random": dominated_fraction(Br, An),
            "nsga2_gap": gap(An[:, 1], A[:, 1]),
            "random_gap": gap(Br[:, 1], B[:, 1]),
            "nsga2_f2_mean_shift_m": float(np.mean(An[:, 1] - A[:, 1])),
            "random_f2_mean_shift_m": float(np.mean(Br[:, 1] - B[:, 1])),
            "nsga2_f2_m": [float(v) for v in An[:, 1]],
            "nsga2_f2_se_m": [float(v) for v in se[: len(fn)]],
            "random_f2_m": [float(v) for v in Br[:, 1]],
            "random_f2_se_m": [float(v) for v in se[len(fn) :]],
            "wall_time_s": time.perf_counter() - t0,
        }
        res["reevaluated"] = re
        print(
            f"re-evaluated with n = {a.reeval_n}: HV NSGA-II {re['nsga2_hypervolume']:.2f}, random "
            f"{re['random_hypervolume']:.2f}; F2 fresh/search NSGA-II {re['nsga2_gap']['f2_fresh_over_search_mean']:.2f}x "
            f"({re['nsga2_f2_mean_shift_m']:+.3f} m), random {re['random_gap']['f2_fresh_over_search_mean']:.2f}x "
            f"({re['random_f2_mean_shift_m']:+.3f} m); random points dominated "
            f"{100 * re['random_front_dominated_by_nsga2']:.0f} %"
        )

    # ---- figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5), dpi=120)
    feas = cvr <= 0
    ax.scatter(-Fr[feas, 0], Fr[feas, 1], s=4, c="0.8", label=f"random designs, feasible ({feas.sum()})")
    for F, style, lab in ((A, "o-", "NSGA-II"), (B, "s-", "random search")):
        o = np.argsort(-F[:, 0])
        ax.plot(-F[o, 0], F[o, 1], style, ms=4, lw=1, label=f"{lab} front (n = {cfg.mc_samples}), HV {hv(F):.1f}")
    if re is not None:
        ax.scatter(
            -An[:, 0],
            An[:, 1],
            marker="x",
            s=14,
            c="C0",
            alpha=0.6,
            label=f"NSGA-II front re-evaluated (n = {re['n']})",
        )
        ax.scatter(
            -Br[:, 0], Br[:, 1], marker="+", s=18, c="C1", alpha=0.8, label=f"random front re-evaluated (n = {re['n']})"
        )
    ax.set_xlabel("distance [m] (−F1)")
    ax.set_ylabel("F2 [m] (eq 18)")
    top = float(np.nanmax(np.r_[A[:, 1], B[:, 1]] if re is None else np.r_[A[:, 1], B[:, 1], An[:, 1], Br[:, 1]]))
    ax.axhline(HV_REF[1], color="0.5", ls="--", lw=0.8)
    ax.set_ylim(0, max(1.0, min(top, 2 * HV_REF[1])) * 1.1)
    ax.set_title(f"NSGA-II vs random search: {throws:,} throws each, n = {cfg.mc_samples}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    png = a.out / "nsga2_vs_random.png"
    fig.savefig(png)
    plt.close(fig)

    devs = jax.devices()
    res["device"] = {
        "platform": devs[0].platform,
        "count": len(devs),
        "cpu_count": os.cpu_count(),
        "host": platform.node(),
    }
    res["jax"] = jax.__version__
    res["command"] = command(__file__, argv)
    res["machine"] = machine()
    res["wall_time_s"] = time.perf_counter() - t_all
    (a.out / "nsga2_vs_random.json").write_text(json.dumps(res, indent=2) + "\n")
    write_markdown(a.out / "nsga2_vs_random.md", markdown(res))
    print(
        f"HV NSGA-II {res['nsga2']['hypervolume']:.2f} vs random {res['random']['hypervolume']:.2f}; "
        f"wrote {a.out / 'nsga2_vs_random.json'}, {png} ({res['wall_time_s']:.0f} s)"
    )


if __name__ == "__main__":
    main()
