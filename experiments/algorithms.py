"""NSGA-II, ARGA and the scalarized CMA-ES at equal trajectory budgets, several seeds each.

Each algorithm of :data:`discus_jax.search.ALGORITHMS` runs through
:func:`discus_jax.optimization.run_optimization` (the library's generation loop: survivors
resampled each generation, the final front re-evaluated on fresh samples) on the seed's
problem (maximize the distance, minimize F2 of eq 18, subject to g1 > 0), with the same
population ``pop``, n = ``mc_samples`` plain MC perturbations, ``final_samples`` fresh ones and the
default backend (``auto``: the native CPU kernel where it builds).

**Equal budgets.** The budget is the search's trajectories as ``history.csv`` counts them (its
``evaluations`` column: the initial population and, each generation, the offspring and the
resampled survivors, ``pop (1 + n) + G [λ (1 + n) + pop (1 + n)]``), not counting the final
re-evaluation (a measurement, ``final_samples`` per front member for every algorithm). NSGA-II's
``pop`` and ``generations`` set the target; each other algorithm gets the number of generations
whose planned total (:func:`~discus_jax.optimization.runner.planned_trajectories`) is nearest to it,
and the script stops if a total differs from the target by more than ``--tolerance`` (2 %). With
λ = ``pop`` for NSGA-II and ARGA and ``cmaes_k × (pop // cmaes_k)`` = ``pop`` for the CMA-ES
(``pop`` a multiple of ``cmaes_k``), the totals are equal.

**Quality.** The final hypervolume of a run is that of its reported front (``pareto.csv``: the
feasible non-dominated members of the final population or archive) with F1 = -(nominal
distance) and F2 re-estimated on ``final_samples`` fresh perturbations (keys independent of the
search's), reference point :data:`discus_jax.objectives.HV_REF` = (F1, F2) = (0 m, 5 m), computed
with :func:`discus_jax.pareto.hypervolume_2d` (checked against ``moocore``). The
per-generation hypervolume of ``history.csv`` uses the F2 the population was selected with (n =
``mc_samples``, pooled over resamplings): it is biased high by the selection and is drawn as
such, with the fresh final value as each curve's end marker.

The search and final evaluators are built once (by the first run's
:class:`~discus_jax.optimization.Optimizer`) and shared by all runs: with the ``mc`` sampler
and no common random numbers they do not depend on the seed (the keys do), and every run
evaluates ``pop`` rows a call, so one compilation serves all.

Usage::

    PYTHONPATH=$PWD python experiments/algorithms.py [--seeds 5] [--pop 200] [--generations 60]
        [--mc-samples 30] [--final-samples 500] [--quick] [--out DIR] [--keep-runs DIR] [--tables]

writes ``algorithms.png``, ``algorithms.csv`` (one row per run), ``fronts.csv`` (every run's
final front, search and fresh F2), ``summary.json`` and its table ``summary.md`` into
``experiments/results/algorithms/``; ``--tables`` writes ``summary.md`` again from the stored results.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

N_DEVICES = use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax  # noqa: E402
import numpy as np  # noqa: E402
from common import (  # noqa: E402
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

from discus_jax.objectives import HV_REF  # noqa: E402
from discus_jax.optimization import OptimizeConfig, Optimizer, run_optimization  # noqa: E402
from discus_jax.optimization.outputs import read_pareto  # noqa: E402
from discus_jax.optimization.runner import planned_trajectories  # noqa: E402

ORDER = ("nsga2", "arga", "cmaes-scalarized")
LABEL = {"nsga2": "NSGA-II", "arga": "ARGA", "cmaes-scalarized": "scalarized CMA-ES"}
COLOR = {"nsga2": "C0", "arga": "C3", "cmaes-scalarized": "C2"}
QUICK = dict(seeds=2, pop=16, generations=3, mc_samples=4, final_samples=16, cmaes_k=4)
CSV_COLUMNS = (
    "algorithm",
    "seed",
    "pop",
    "generations",
    "trajectories",
    "hv_fresh",
    "hv_selection",
    "best_distance_m",
    "min_f2_fresh_m",
    "min_f2_search_m",
    "front_size",
    "wall_s",
)


def hypervolume_moocore(F) -> float:
    """Hypervolume of ``F: float[k, 2]`` (minimization) by ``moocore``, the check of the package's."""
    import moocore

    F = np.asarray(F, np.float64).reshape(-1, 2)
    F = F[np.all(F < np.asarray(HV_REF), axis=1)]
    return float(moocore.hypervolume(F, ref=np.asarray(HV_REF, np.float64))) if len(F) else 0.0


def matched_configs(base: OptimizeConfig, tolerance: float) -> dict[str, OptimizeConfig]:
    """One config per algorithm: NSGA-II's (``base``) sets the search budget; each other algorithm
    gets the generations whose planned total is nearest to it (ValueError beyond ``tolerance``)."""
    target = planned_trajectories(replace(base, algorithm="nsga2"))[0]
    out = {}
    for name in ORDER:
        c1 = replace(base, algorithm=name, generations=1)
        c2 = replace(base, algorithm=name, generations=2)
        s1, s2 = planned_trajectories(c1)[0], planned_trajectories(c2)[0]
        per_gen, initial = s2 - s1, s1 - (s2 - s1)
        gens = max(1, int(round((target - initial) / per_gen)))
        cfg = replace(base, algorithm=name, generations=gens).validate()
        total = planned_trajectories(cfg)[0]
        if abs(total - target) > tolerance * target:
            raise ValueError(
                f"{name}: {gens} generations plan {total:,} trajectories, target {target:,} (tolerance {tolerance:.0%})"
            )
        out[name] = cfg
    return out


def read_history(path: Path) -> dict[str, np.ndarray]:
    """A run's ``history.csv`` as columns."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    cols = rows[0].keys() if rows else []
    return {c: np.array([float(r[c]) for r in rows]) for c in cols}


def one_run(cfg: OptimizeConfig, run_dir: Path, shared: Optimizer | None, log):
    """Run ``cfg`` into ``run_dir`` (sharing ``shared``'s evaluators); returns (row, curve, front, optimizer)."""
    opt = (
        Optimizer(cfg)
        if shared is None
        else Optimizer(cfg, evaluate=shared.evaluate, final_evaluate=shared.final_evaluate)
    )
    every = max(1, int(cfg.generations) // 4)

    def progress(msg: str):
        if msg.startswith("gen") and int(msg.split()[1].split("/")[0]) % every == 0:
            log(f"    {msg}")

    t0 = time.perf_counter()
    run_optimization(cfg, run_dir, progress=progress, optimizer=opt)
    wall = time.perf_counter() - t0
    hist = read_history(run_dir / "history.csv")
    front = read_pareto(run_dir)
    d, f2, f2s = front["distance_m"], front["f2_m"], front["f2_search_m"]
    F = np.stack([-d, f2], axis=1)
    row = {
        "algorithm": cfg.algorithm,
        "seed": int(cfg.seed),
        "pop": int(cfg.pop),
        "generations": int(cfg.generations),
        "trajectories": int(hist["evaluations"][-1]),
        "hv_fresh": hypervolume(d, f2),
        "hv_selection": float(hist["hypervolume"][-1]),
        "best_distance_m": float(d.max()),
        "min_f2_fresh_m": float(f2.min()),
        "min_f2_search_m": float(f2s.min()),
        "front_size": int(len(d)),
        "min_f2_fresh_long_end_m": long_end_f2(d, f2),
        "wall_s": wall,
    }
    row["hv_fresh_moocore"] = hypervolume_moocore(F)
    curve = np.stack([hist["evaluations"], hist["hypervolume"]], axis=1)
    return row, curve, {"distance_m": d, "f2_fresh_m": f2, "f2_search_m": f2s}, opt


#: The long end of a front: members of at least this distance [m] (the table's lowest fresh F2 there).
LONG_END_M = 77.0


def long_end_f2(distance, f2) -> float | None:
    """The lowest fresh F2 among front members of at least :data:`LONG_END_M` (None if there are none)."""
    d, f = np.asarray(distance, float), np.asarray(f2, float)
    return float(f[d >= LONG_END_M].min()) if (d >= LONG_END_M).any() else None


def complete(summary: dict, folder: Path) -> dict:
    """``summary`` with its per-run rows: a summary stored before the tables has them only in the
    stored ``algorithms.csv`` (and the fronts in ``fronts.csv``), which this reads (computes nothing)."""
    if "runs" in summary:
        return summary
    with open(folder / "algorithms.csv") as f:
        runs = [{k: (v if k == "algorithm" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]
    fronts: dict = {}
    with open(folder / "fronts.csv") as f:
        for r in csv.DictReader(f):
            fr = fronts.setdefault((r["algorithm"], int(r["seed"])), ([], []))
            fr[0].append(float(r["distance_m"]))
            fr[1].append(float(r["f2_fresh_m"]))
    for r in runs:
        r["seed"] = int(r["seed"])
        r["min_f2_fresh_long_end_m"] = long_end_f2(*fronts.get((r["algorithm"], r["seed"]), ([], [])))
    return {**summary, "runs": runs, "long_end_m": LONG_END_M}


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: per algorithm the final fresh hypervolume over the
    seeds and the front's extremes, per pair the difference and its tests (:func:`complete` first for a
    summary stored before the tables)."""
    sc, per, runs = summary["scale"], summary["per_algorithm"], summary.get("runs", [])

    def med(a, key):
        v = [r[key] for r in runs if r["algorithm"] == a and r.get(key) is not None]
        return float(np.median(v)) if v else None

    def gap(a):
        v = [r["hv_selection"] - r["hv_fresh"] for r in runs if r["algorithm"] == a]
        return float(np.median(v)) if v else None

    rows = []
    for a in ORDER:
        s = per[a]
        h = s["hv_fresh"]
        rows.append(
            [LABEL[a], f"{h['median']:.2f} [{h['min']:.2f}, {h['max']:.2f}]", f"{h['q25']:.2f}-{h['q75']:.2f}",
             f"{s['hv_selection']['median']:.2f}", num(gap(a)), f"{s['best_distance_m']['median']:.2f}",
             f"{s['min_f2_fresh_m']['median']:.3f}", num(med(a, "min_f2_fresh_long_end_m"), ".2f"),
             num(med(a, "front_size"), ".0f")]
        )  # fmt: skip
    pairs = []
    for k, v in summary["pairs"].items():
        a, b = k.split(" - ")
        va = [r["hv_fresh"] for r in runs if r["algorithm"] == a]
        vb = [r["hv_fresh"] for r in runs if r["algorithm"] == b]
        wins = sum(x > y for x in va for y in vb)
        pairs.append(
            [f"{LABEL[a]} − {LABEL[b]}", f"{v['median_difference']:+.2f}", "yes" if v["ranges_separated"] else "no",
             f"{v['mann_whitney_p']:.3f}", f"{wins} of {len(va) * len(vb)}" if va and vb else "–"]
        )  # fmt: skip
    b = summary["budget"]
    gens = ", ".join(f"{LABEL[a]} {g}" for a, g in sc["generations"].items())
    ref = summary["hv_reference_point"]
    lines = [
        f"{len(sc['seeds'])} seeds per algorithm, population / archive {sc['pop']}, n = {sc['mc_samples']} "
        f"{sc['sampler']} perturbations per design, survivors resampled ({gens} generations); every run spends "
        f"{b['target']:,} search trajectories (largest mismatch {pct(b['max_relative_mismatch'])}), the final fresh "
        f"re-estimate (n = {sc['final_samples']:,} per front member) not counted. Hypervolume of (−distance, F2), "
        f"reference ({ref['f1_m']:g} m, {ref['f2_m']:g} m): fresh, on the re-estimated F2; selection, on the F2 the "
        f"search selected with (biased high). Long end: the lowest fresh F2 among members of at least "
        f"{summary.get('long_end_m', LONG_END_M):g} m.",
        "",
        *md_table(
            [
                "algorithm",
                "final fresh HV, median [min, max]",
                "IQR",
                "selection HV, median",
                "selection − fresh, median",
                "longest throw, median [m]",
                "lowest fresh F2, median [m]",
                "long end's lowest fresh F2, median [m]",
                "front members, median",
            ],
            rows,
        ),  # fmt: skip
        "",
        *md_table(
            [
                "pair",
                "median difference of the fresh HV",
                "seed ranges separated",
                "Mann-Whitney p (two-sided, exact)",
                "runs of the first beating the second",
            ],
            pairs,
        ),  # fmt: skip
        "",
        f"The package's hypervolume agrees with `moocore` to {summary['hv_fresh_max_abs_difference_moocore']:.1e}.",
        "",
        table_line(summary, "python experiments/algorithms.py", earlier(summary, STEP_RULE_HALVINGS)),
    ]
    return "\n".join(lines)


def spread(v) -> dict:
    v = np.asarray(v, float)
    q25, q50, q75 = np.percentile(v, [25, 50, 75])
    return {"median": float(q50), "min": float(v.min()), "max": float(v.max()), "q25": float(q25), "q75": float(q75)}


def compare(rows: list[dict]) -> dict:
    """Per-algorithm medians and spreads, and each pair's median difference of fresh HV against
    the seed-to-seed spread (ranges separated or not; Mann-Whitney U, two-sided, exact)."""
    from scipy.stats import mannwhitneyu

    by = {a: [r for r in rows if r["algorithm"] == a] for a in ORDER}
    stats = {
        a: {k: spread([r[k] for r in rs]) for k in ("hv_fresh", "hv_selection", "best_distance_m", "min_f2_fresh_m")}
        | {"runs": len(rs), "wall_s_median": float(np.median([r["wall_s"] for r in rs]))}
        for a, rs in by.items()
    }
    pairs = {}
    for i, a in enumerate(ORDER):
        for b in ORDER[i + 1 :]:
            va = np.array([r["hv_fresh"] for r in by[a]])
            vb = np.array([r["hv_fresh"] for r in by[b]])
            p = float(mannwhitneyu(va, vb, alternative="two-sided", method="exact").pvalue)
            pairs[f"{a} - {b}"] = {
                "median_difference": float(np.median(va) - np.median(vb)),
                "ranges_separated": bool(va.min() > vb.max() or vb.min() > va.max()),
                "mann_whitney_p": p,
            }
    ranking = sorted(ORDER, key=lambda a: -stats[a]["hv_fresh"]["median"])
    return {"per_algorithm": stats, "pairs": pairs, "ranking_by_median_fresh_hv": ranking}


def plot(path: Path, rows, curves, fronts, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, axf, axs) = plt.subplots(1, 3, figsize=(16, 5), gridspec_kw={"width_ratios": [1.5, 1.2, 0.8]})
    for r, c in zip(rows, curves, strict=True):
        a = r["algorithm"]
        first = r["seed"] == min(q["seed"] for q in rows if q["algorithm"] == a)
        ax.plot(c[:, 0] / 1e6, c[:, 1], color=COLOR[a], lw=0.9, alpha=0.7, label=f"{LABEL[a]}" if first else None)
        ax.plot(
            [c[-1, 0] / 1e6],
            [r["hv_fresh"]],
            "o",
            color=COLOR[a],
            mec="k",
            mew=0.6,
            ms=6,
            label=f"{LABEL[a]}, final front, fresh F2" if first else None,
        )
    ax.set_xlabel("trajectories simulated by the search [millions] (history.csv)")
    ax.set_ylabel(f"hypervolume, reference (F1, F2) = ({HV_REF[0]:g} m, {HV_REF[1]:g} m)")
    ax.set_title(
        "lines: population HV on the search's F2 (selection-biased, high)\nmarkers: final front, F2 re-estimated on fresh samples",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    for r, fr in zip(rows, fronts, strict=True):
        a = r["algorithm"]
        o = np.argsort(fr["distance_m"])
        first = r["seed"] == min(q["seed"] for q in rows if q["algorithm"] == a)
        axf.plot(
            fr["distance_m"][o], fr["f2_fresh_m"][o], ".-", color=COLOR[a], ms=2.5, lw=0.6, alpha=0.7,
            label=LABEL[a] if first else None,
        )  # fmt: skip
    axf.set_xlabel("nominal distance −F1 [m]")
    axf.set_ylabel("F2 [m], fresh samples")
    axf.set_ylim(0, HV_REF[1])
    axf.set_title("final fronts, every seed (fresh F2)", fontsize=9)
    axf.grid(alpha=0.3)
    axf.legend(fontsize=7)
    for i, a in enumerate(ORDER):
        v = np.array([r["hv_fresh"] for r in rows if r["algorithm"] == a])
        x = i + np.linspace(-0.12, 0.12, len(v)) if len(v) > 1 else np.array([float(i)])
        axs.plot(x, v, "o", color=COLOR[a], mec="k", mew=0.5)
        axs.plot([i - 0.25, i + 0.25], [np.median(v)] * 2, color="k", lw=1.5)
    axs.set_xticks(range(len(ORDER)), [LABEL[a] for a in ORDER], fontsize=8)
    axs.set_xlim(-0.5, len(ORDER) - 0.5)
    axs.set_ylabel("final hypervolume (fresh F2)")
    axs.set_title("final fresh HV per seed (bar: median)", fontsize=9)
    axs.grid(alpha=0.3, axis="y")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "algorithms")
    p.add_argument("--seeds", type=int, default=5, help="seeds 0 .. SEEDS-1 per algorithm (default 5)")
    p.add_argument("--pop", type=int, default=200, help="population / archive size (default 200)")
    p.add_argument("--generations", type=int, default=60, help="NSGA-II's generations: set the budget (default 60)")
    p.add_argument("--mc-samples", type=int, default=30, help="n of eq 18 during the search (default 30)")
    p.add_argument("--final-samples", type=int, default=500, help="fresh n of the final front (default 500)")
    p.add_argument("--cmaes-k", type=int, default=10, help="CMA-ES instances (default 10; pop a multiple of it)")
    p.add_argument("--tolerance", type=float, default=0.02, help="largest relative budget mismatch (default 0.02)")
    p.add_argument("--keep-runs", type=Path, default=None, help="keep the 3 x SEEDS run folders under this folder")
    p.add_argument("--quick", action="store_true", help="2 seeds, pop 16, 3 generations, n = 4 (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = complete(stored(a.out / "summary.json", "algorithms.py"), a.out)
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return
    if a.quick:
        for k, v in QUICK.items():
            setattr(a, k, v)
    a.out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    base = OptimizeConfig(
        algorithm="nsga2",
        pop=a.pop,
        generations=a.generations,
        mc_samples=a.mc_samples,
        sampler="mc",  # the shared evaluators rely on it (no Sobol' scramble seed)
        crn=False,
        cmaes_k=a.cmaes_k,
        final_samples=a.final_samples,
        checkpoint_every=max(1, a.generations),
        resample_survivors=True,
    )
    cfgs = matched_configs(base, a.tolerance)
    for name, c in cfgs.items():
        print(f"{LABEL[name]}: pop {c.pop}, {c.generations} generations, {planned_trajectories(c)[0]:,} trajectories")

    backend = base.backend_object().resolve(base.aero_model(), base.solver(), np.float32).name
    tmp = None
    if a.keep_runs is None:
        tmp = tempfile.TemporaryDirectory(prefix="algorithms-")
        runs_root = Path(tmp.name)
    else:
        runs_root = a.keep_runs
        runs_root.mkdir(parents=True, exist_ok=True)
    rows, curves, fronts = [], [], []
    shared = None
    try:
        for seed in range(a.seeds):
            for name in ORDER:
                cfg = replace(cfgs[name], seed=seed)
                print(f"  {LABEL[name]} seed {seed} ...", flush=True)
                row, curve, front, opt = one_run(cfg, runs_root / f"{name}-seed{seed}", shared, print)
                shared = shared or opt
                rows.append(row)
                curves.append(curve)
                fronts.append(front)
                print(
                    f"  {LABEL[name]} seed {seed}: HV fresh {row['hv_fresh']:.2f} (selection {row['hv_selection']:.2f}), "
                    f"best {row['best_distance_m']:.2f} m, min fresh F2 {row['min_f2_fresh_m']:.3f} m, "
                    f"{row['trajectories']:,} trajectories, {row['wall_s']:.1f} s",
                    flush=True,
                )
    finally:
        if tmp is not None:
            tmp.cleanup()
    order = {n: i for i, n in enumerate(ORDER)}
    idx = sorted(range(len(rows)), key=lambda i: (order[rows[i]["algorithm"]], rows[i]["seed"]))
    rows, curves, fronts = [rows[i] for i in idx], [curves[i] for i in idx], [fronts[i] for i in idx]

    budgets = [r["trajectories"] for r in rows]
    target = planned_trajectories(cfgs["nsga2"])[0]
    mismatch = max(abs(b - target) for b in budgets) / target
    assert mismatch <= a.tolerance, (budgets, target)
    moocore_diff = max(abs(r["hv_fresh"] - r.pop("hv_fresh_moocore")) for r in rows)

    with open(a.out / "algorithms.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for r in rows:
            w.writerow([r[c] if isinstance(r[c], (int, str)) else f"{r[c]:.6g}" for c in CSV_COLUMNS])
    with open(a.out / "fronts.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(("algorithm", "seed", "distance_m", "f2_fresh_m", "f2_search_m"))
        for r, fr in zip(rows, fronts, strict=True):
            for d, f2, f2s in zip(fr["distance_m"], fr["f2_fresh_m"], fr["f2_search_m"], strict=True):
                w.writerow((r["algorithm"], r["seed"], f"{d:.6g}", f"{f2:.6g}", f"{f2s:.6g}"))

    wall = time.perf_counter() - t_all
    title = (
        f"equal budgets: {target:,} search trajectories per run (pop {a.pop}, n = {a.mc_samples}, survivors "
        f"resampled; generations {', '.join(f'{LABEL[n]} {c.generations}' for n, c in cfgs.items())}), "
        f"{a.seeds} seeds each; final F2 on n = {a.final_samples} fresh samples"
    )
    plot(a.out / "algorithms.png", rows, curves, fronts, title)
    summary = {
        "what": "final fresh-sample hypervolume of nsga2, arga and cmaes-scalarized at equal search budgets",
        "hv_reference_point": {"f1_m": HV_REF[0], "f2_m": HV_REF[1], "note": "F1 = -distance; distance 0 m, F2 5 m"},
        "hv_fresh": (
            f"hypervolume of the reported front (pareto.csv) with F1 = -nominal distance and F2 re-estimated on "
            f"n = {a.final_samples} fresh mc perturbations (keys independent of the search's); "
            "discus_jax.pareto.hypervolume_2d"
        ),
        "hv_fresh_max_abs_difference_moocore": moocore_diff,
        "hv_selection": (
            f"history.csv's last hypervolume: the feasible population on the F2 it was selected with "
            f"(n = {a.mc_samples}, pooled over resamplings), biased by the selection"
        ),
        "budget": {
            "rule": (
                "search trajectories as history.csv counts them (initial population, offspring and resampled "
                "survivors: pop(1+n) + G[lambda(1+n) + pop(1+n)]), final re-evaluation excluded; NSGA-II's "
                "generations set the target, the others get the generations nearest to it"
            ),
            "target": target,
            "per_run": budgets,
            "max_relative_mismatch": mismatch,
            "tolerance": a.tolerance,
        },
        "scale": {
            "seeds": list(range(a.seeds)),
            "pop": a.pop,
            "generations": {n: int(c.generations) for n, c in cfgs.items()},
            "mc_samples": a.mc_samples,
            "sampler": "mc",
            "final_samples": a.final_samples,
            "cmaes_k": a.cmaes_k,
            "resample_survivors": True,
            "quick": bool(a.quick),
        },
        "algorithm_settings": {name: repr(c.search()) for name, c in cfgs.items()},  # discus_jax.search objects
        **compare(rows),
        "run_on": {
            "host": platform.node(),
            "xla_devices": N_DEVICES,
            "platform": jax.devices()[0].platform,
            "backend": backend,
            "dtype": "float32",
            "jax": jax.__version__,
        },
        "runs": rows,
        "long_end_m": LONG_END_M,
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": wall,
    }
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    print("\nfinal fresh-sample hypervolume (reference (F1, F2) = (0 m, 5 m)), median [min, max]:")
    for n in ORDER:
        s = summary["per_algorithm"][n]["hv_fresh"]
        print(f"  {LABEL[n]:18s} {s['median']:8.2f} [{s['min']:.2f}, {s['max']:.2f}]")
    for k, v in summary["pairs"].items():
        print(
            f"  {k}: median difference {v['median_difference']:+.2f}, ranges "
            f"{'separated' if v['ranges_separated'] else 'overlap'}, Mann-Whitney p = {v['mann_whitney_p']:.3f}"
        )
    print(f"budgets {target:,} trajectories (mismatch {mismatch:.1%}); backend {backend}; {wall:.0f} s; wrote {a.out}")


if __name__ == "__main__":
    main()
