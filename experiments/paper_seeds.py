"""Fig. 8 at the seed's scale, several seeds: NSGA-II and ARGA, pop 500 x 700 generations x n = 50.

Each (algorithm, seed) is one run of ``discus-jax optimize --preset paper --sampler mc --mc-samples 50
--algorithm ALG --seed S``
(the library's :func:`~discus_jax.optimization.run_optimization`: survivors resampled every
generation, the final front re-estimated on n = 1000 fresh perturbations per member, keys
independent of the search's) in the folder ``RUNS/ALG_sS``. A folder that already holds a finished
run (``pareto.csv``) is read, one with a checkpoint is resumed, a missing one is run. Seed 0 of each
algorithm is, by default, the stored full-scale run of ``results/paper_study_mc50`` (NSGA-II) and
``results/paper_study_arga`` (ARGA).

Per run, from its ``pareto.csv`` and ``sweet_spot.json``: the front's hypervolume with F1 = -(nominal
distance) and the fresh F2 (reference point :data:`discus_jax.objectives.HV_REF` = (0 m, 5 m), by
:func:`discus_jax.pareto.hypervolume_2d`) beside the hypervolume with the F2 the search
selected with (biased high by that selection), the longest and the most robust member, and the
sweet spot (the knee rule) with its fresh F2 and foul fraction; the search's wall time and
trajectories per second (``history.csv``) beside the number of front members that barely spin
(tumbling: the default step rule flies them at a quarter of its base step, the costly ones). Per algorithm: the median and
the range of the fresh hypervolume over the seeds.

Usage::

    python experiments/paper_seeds.py [--seeds 0 1 2] [--algorithms nsga2 arga] [--runs DIR]
                                      [--no-stored] [--quick] [--out DIR] [--tables]

writes ``paper_seeds.csv``, ``summary.json``, its table ``summary.md`` and ``paper_seeds.png`` (every
run's fresh front) into ``experiments/results/paper_seeds/``; ``--tables`` writes ``summary.md`` again
from the stored results. ``--quick`` runs pop 16 x 3 generations x n = 4 (fresh n = 16) for two seeds.
"""

from __future__ import annotations

import argparse
import csv
import json
from dataclasses import replace
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

N_DEVICES = use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import numpy as np  # noqa: E402
from common import (  # noqa: E402
    ROOT,
    STEP_RULE_HALVINGS,
    TABLES_HELP,
    command,
    earlier,
    hypervolume,
    machine,
    md_table,
    num,
    pct,
    pm,
    rel,
    stored,
    table_line,
    write_markdown,
)

from discus_jax.objectives import HV_REF  # noqa: E402
from discus_jax.optimization import OptimizeConfig, run_optimization  # noqa: E402
from discus_jax.optimization.config import SEED_STUDY  # noqa: E402
from discus_jax.optimization.outputs import read_pareto  # noqa: E402
from discus_jax.solvers import DEFAULT_SOLVER  # noqa: E402
from discus_jax.variables import SWEET_SPOT, VARIABLES  # noqa: E402

HERE = Path(__file__).resolve().parent
STORED = {"nsga2": HERE / "results" / "paper_study_mc50", "arga": HERE / "results" / "paper_study_arga"}
LABEL = {"nsga2": "NSGA-II", "arga": "ARGA"}
COLOR = {"nsga2": "C0", "arga": "C3"}
QUICK = dict(pop=16, generations=3, mc_samples=4, final_samples=16)
COLUMNS = (
    "algorithm",
    "seed",
    "members",
    "hv_fresh",
    "hv_search",
    "longest_m",
    "longest_f2_m",
    "longest_fouls",
    "most_robust_m",
    "most_robust_f2_m",
    "sweet_m",
    "sweet_f2_m",
    "sweet_f2_se_m",
    "sweet_fouls",
    "search_wall_s",
    "search_traj_per_s",
    "front_tumbling",
)


def config(algorithm: str, seed: int, quick: bool) -> OptimizeConfig:
    """The seed's settings (:data:`~discus_jax.optimization.config.SEED_STUDY`: ``--preset paper
    --sampler mc --mc-samples 50``) or the quick ones, for one algorithm and seed."""
    scale = QUICK if quick else SEED_STUDY
    return replace(OptimizeConfig(), algorithm=algorithm, seed=int(seed), **scale)


def ensure_run(cfg: OptimizeConfig, folder: Path) -> None:
    """Run (or resume) ``cfg`` into ``folder`` unless it holds a finished run."""
    if (folder / "pareto.csv").exists():
        return
    resume = (folder / "run.json").exists()
    folder.parent.mkdir(parents=True, exist_ok=True)
    print(f"  running {folder} ({'resumed' if resume else 'new'})", flush=True)
    run_optimization(cfg, folder, resume=resume, progress=None)


def search_cost(folder: Path) -> tuple[int, float]:
    """``(trajectories, wall time [s])`` of a finished run's search (``history.csv``'s last row)."""
    with open(folder / "history.csv") as f:
        rows = list(csv.DictReader(f))
    return int(rows[-1]["evaluations"]), float(rows[-1]["wall_time_s"])


def tumbling(X) -> np.ndarray:
    """``bool[m]``: designs whose spin does not hold the attitude (the default step rule's tumble
    ratio τ > 2: it flies them at ``h_base / 4``, 32 times the steps of a throw at ``h_max``)."""
    import jax
    import jax.numpy as jnp

    from discus_jax.step_rule import StepRule, release_rates
    from discus_jax.throw import default_aero
    from discus_jax.variables import Conditions, to_si

    aero, cond = default_aero(), Conditions()
    rule = DEFAULT_SOLVER.step  # the default solver's rule
    assert isinstance(rule, StepRule)
    tau = jax.vmap(lambda x: release_rates(to_si(x), cond, rule, aero).tumble)(jnp.asarray(X, jnp.float32))
    return np.asarray(tau) > 2.0


def summarize(algorithm: str, seed: int, folder: Path) -> dict:
    """One run's row (module docstring) from its ``pareto.csv`` and ``sweet_spot.json``."""
    fr = read_pareto(folder)
    sweet = json.loads((folder / "sweet_spot.json").read_text())
    gap = sweet.get("front_f2_gap") or {}
    d = fr["distance_m"]
    i, j = int(np.argmax(d)), int(np.argmin(d))
    traj, wall = search_cost(folder)
    return {
        "algorithm": algorithm,
        "seed": int(seed),
        "members": int(len(d)),
        "hv_fresh": hypervolume(d, fr["f2_m"]),
        "hv_search": hypervolume(d, fr["f2_search_m"]),
        "longest_m": float(d[i]),
        "longest_f2_m": float(fr["f2_m"][i]),
        "longest_fouls": float(fr["foul_fraction"][i]),
        "most_robust_m": float(d[j]),
        "most_robust_f2_m": float(fr["f2_m"][j]),
        "sweet_m": float(sweet["distance_m"]),
        "sweet_f2_m": float(sweet["f2_m"]),
        "sweet_f2_se_m": float(sweet["f2_se_m"]),
        "sweet_fouls": float(sweet["foul_fraction"]),
        "search_wall_s": wall,
        "search_traj_per_s": traj / wall,
        "front_tumbling": int(tumbling(fr["X"]).sum()),
        "sweet_design": sweet["design"],
        "f2_fresh_over_search_mean": gap.get("f2_fresh_over_search_mean"),
        "folder": rel(folder),
    }


#: The seed's Fig. 8 (section 5): its longest throw and that throw's F2, the robust end, the sweet spot.
SEED_FIG8 = {"longest_m": 79.0, "longest_f2_m": 1.3, "most_robust_m": 45.3, "sweet_m": 78.8, "sweet_f2_m": (0.72, 0.48)}


def folder_of(row: dict) -> Path:
    """A row's run folder (stored relative to the repository's root, or absolute)."""
    p = Path(row["folder"])
    return p if p.is_absolute() else ROOT / p


def complete(summary: dict) -> dict:
    """``summary`` with each run's sweet-spot design and fresh/search F2 gap, which a summary stored
    before the tables lacks: read from the runs' stored ``sweet_spot.json`` (computes nothing)."""
    runs = []
    for r in summary["runs"]:
        if "sweet_design" not in r:
            sw = json.loads((folder_of(r) / "sweet_spot.json").read_text())
            gap = sw.get("front_f2_gap") or {}
            r = {**r, "sweet_design": sw["design"], "f2_fresh_over_search_mean": gap.get("f2_fresh_over_search_mean")}
        runs.append(r)
    return {**summary, "runs": runs}


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown (:func:`complete` first for a summary stored before
    the tables): every run's front beside the seed's Fig. 8, the medians over seeds, the sweet spots'
    14 variables beside Table 2's."""
    sc, runs, ref = summary["scale"], summary["runs"], summary["hv_ref"]
    s = SEED_FIG8
    paper = all(sc.get(k) == SEED_STUDY[k] for k in ("pop", "generations", "mc_samples"))
    settings = " (the seed's settings)" if paper else ""
    rows = [
        ["seed paper (ARGA)", "", "not given", "not given", f"{s['longest_m']} ({s['longest_f2_m']}, not given)",
         f"{s['most_robust_m']} (not given)", f"{s['sweet_m']}", f"{s['sweet_f2_m'][0]} (Table 2) / {s['sweet_f2_m'][1]} (text)",
         "not given", "not given", "not given"]
    ]  # fmt: skip
    for r in runs:
        rows.append(
            [LABEL[r["algorithm"]], str(r["seed"]), str(r["members"]), f"{r['hv_fresh']:.2f} ({r['hv_search']:.2f})",
             f"{r['longest_m']:.2f} ({r['longest_f2_m']:.2f}, {pct(r['longest_fouls'])})",
             f"{r['most_robust_m']:.2f} ({r['most_robust_f2_m']:.3f})", f"{r['sweet_m']:.2f}",
             pm(r["sweet_f2_m"], r["sweet_f2_se_m"], ".3f"), pct(r["sweet_fouls"]),
             num(r.get("f2_fresh_over_search_mean")), str(int(r["front_tumbling"]))]
        )  # fmt: skip
    per = [
        f"{LABEL[a]}: median {v['hv_fresh_median']:.2f}, range {v['hv_fresh_range'][0]:.2f}-{v['hv_fresh_range'][1]:.2f} "
        f"({v['seeds']} seeds)"
        for a, v in summary["per_algorithm"].items()
    ]
    lines = [
        f"Population {sc['pop']}, {sc['generations']} generations, n = {sc['mc_samples']} perturbations per design"
        f"{settings}, survivors resampled; every front re-estimated on n = {sc['final_samples']:,} fresh "
        f"perturbations per member (keys independent of the search's). Hypervolume of (−distance, F2), reference "
        f"({ref[0]:g} m, {ref[1]:g} m), on the fresh F2 (on the search's F2 in brackets); the sweet spot is the "
        "library's knee rule on the fresh front; tumbling members: the step rule's tumble ratio above 2.",
        "",
        *md_table(
            [
                "optimizer",
                "seed",
                "front members",
                "hypervolume, fresh (search)",
                "longest throw [m] (fresh F2 [m], fouls)",
                "most robust end [m] (fresh F2 [m])",
                "sweet spot [m]",
                "sweet spot's F2, fresh [m]",
                "sweet spot's fouls",
                "fresh / search F2 on the front, mean",
                "tumbling members",
            ],
            rows,
            "llrrrrrrrrr",
        ),  # fmt: skip
        "",
        "Fresh hypervolume over the seeds: " + "; ".join(per) + ".",
    ]
    if runs and all("sweet_design" in r for r in runs):
        labels = [f"{LABEL[r['algorithm']]} {r['seed']}" for r in runs]
        var_rows = []
        for v in VARIABLES:
            fmt = ".5f" if v.name == "i_t" else (".3f" if v.name in ("mass", "p", "q", "r") else ".2f")
            var_rows.append(
                [f"{v.name} [{v.unit}]", format(float(SWEET_SPOT[VARIABLES.index(v)]), fmt),
                 *(format(r["sweet_design"][v.name], fmt) for r in runs)]
            )  # fmt: skip
        lines += [
            "",
            "The sweet spots' 14 variables beside the seed's (Table 2):",
            "",
            *md_table(["variable", "Table 2 (seed)", *labels], var_rows),
        ]
    stored_seed0 = any(r["seed"] == 0 and Path(r["folder"]).name.startswith("paper_study") for r in runs)
    what = " (seed 0 read from `experiments/results/paper_study_mc50` and `paper_study_arga`)" if stored_seed0 else ""
    lines += [
        "",
        f"Each run: `discus-jax optimize {'--preset paper --sampler mc --mc-samples 50' if paper else '(the settings above)'} --algorithm ALG "
        f"--seed S`{what}.",
        "",
        table_line(summary, "python experiments/paper_seeds.py", earlier(summary, STEP_RULE_HALVINGS)),
    ]
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--algorithms", nargs="+", default=["nsga2", "arga"], choices=sorted(LABEL))
    p.add_argument("--runs", type=Path, default=None, help="folder of the run folders ALG_sSEED (default: under --out)")
    p.add_argument("--no-stored", action="store_true", help="run seed 0 too instead of reading results/paper_study*")
    p.add_argument("--quick", action="store_true", help="pop 16 x 3 generations x n 4, fresh n 16, seeds 0 1")
    p.add_argument("--out", type=Path, default=HERE / "results" / "paper_seeds")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = complete(stored(a.out / "summary.json", "paper_seeds.py"))
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    if a.quick:
        a.seeds, a.no_stored = [0, 1], True
    if len(set(a.seeds)) != len(a.seeds) or min(a.seeds) < 0:
        p.error(f"--seeds = {a.seeds}: give distinct seeds >= 0")
    runs = a.runs if a.runs is not None else a.out / "runs"
    rows = []
    for alg in a.algorithms:
        for s in a.seeds:
            reuse = s == 0 and not a.no_stored
            folder = STORED[alg] if reuse else runs / f"{alg}_s{s}"
            if not reuse:
                ensure_run(config(alg, s, a.quick), folder)
            rows.append(summarize(alg, s, folder))
            r = rows[-1]
            print(
                f"{LABEL[alg]:8s} seed {s}: {r['members']:3d} members, fresh HV {r['hv_fresh']:.2f} "
                f"(search {r['hv_search']:.2f}), longest {r['longest_m']:.2f} m, most robust "
                f"{r['most_robust_m']:.2f} m, sweet spot {r['sweet_m']:.2f} m F2 {r['sweet_f2_m']:.3f} m "
                f"fouls {100 * r['sweet_fouls']:.1f} %; search {r['search_wall_s']:.0f} s "
                f"({r['search_traj_per_s']:,.0f} traj/s), {r['front_tumbling']} tumbling front members",
                flush=True,
            )
    per_alg = {}
    for alg in a.algorithms:
        hv = np.array([r["hv_fresh"] for r in rows if r["algorithm"] == alg])
        per_alg[alg] = {
            "seeds": len(hv),
            "hv_fresh_median": float(np.median(hv)),
            "hv_fresh_range": [hv.min(), hv.max()],
        }
        print(
            f"{LABEL[alg]:8s} fresh HV median {np.median(hv):.2f}, range {hv.min():.2f}-{hv.max():.2f} ({len(hv)} seeds)"
        )
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "paper_seeds.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r[c] if isinstance(r[c], str) else f"{float(r[c]):.6g}" for c in COLUMNS])
    scale = QUICK if a.quick else dict(SEED_STUDY, final_samples=OptimizeConfig().final_samples)
    summary = {
        "scale": scale,
        "hv_ref": list(HV_REF),
        "devices": N_DEVICES,
        "per_algorithm": per_alg,
        "runs": rows,
        "command": command(__file__, argv),
        "machine": machine(),
    }
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    _plot(a.out / "paper_seeds.png", rows, scale)
    return summary


def _plot(path: Path, rows, scale):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.8))
    styles = ("-", "--", ":", "-.")
    for r in rows:
        fr = read_pareto(folder_of(r))
        o = np.argsort(fr["distance_m"])
        ax.plot(
            fr["distance_m"][o],
            fr["f2_m"][o],
            styles[r["seed"] % len(styles)],
            color=COLOR[r["algorithm"]],
            marker=".",
            ms=3,
            lw=1,
            label=f"{LABEL[r['algorithm']]} seed {r['seed']}: HV {r['hv_fresh']:.2f}",
        )
    ax.set_xlabel("nominal distance [m]")
    ax.set_ylabel("F2 on fresh samples [m]")
    ax.set_title(
        f"Fronts at pop {scale['pop']} x {scale['generations']} gen x n {scale['mc_samples']} (fresh n "
        f"{scale['final_samples']})"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
