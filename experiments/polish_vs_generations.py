"""Gradient polish of a finished front against the same trajectories spent on more generations.

A finished run (default ``experiments/results/paper_study_mc50/``, the paper-scale NSGA-II run) has
a front of k members. Two ways to spend a few more trajectories on it:

* **polish** (:func:`discus_jax.refinement.polish_front`, what ``discus-jax refine --front`` runs):
  every member refined by Adam for its own augmented Chebyshev weight on an SAA set of
  ``--mc-samples`` perturbations, ``--steps`` steps at a fixed 10 ms step; it flies
  ``T_p = (1 + S + 1) k (1 + n)`` trajectories (forward and reverse passes counted once);
* **more generations**: the run resumed from its ``checkpoint.npz`` (a copy of the folder) for
  ``G`` more generations, ``G`` the smallest count whose trajectories (``history.csv``'s
  count) reach ``T_p`` (at least 1), and also ``4 G``.

The start front, the polished one and the extended runs' fronts are then flown on the same
``--fresh`` perturbed throws (:func:`discus_jax.refinement.fresh_front_evaluation`: the key is
independent of every search and SAA key; fronts of unequal size are padded with copies of
their own members, which leaves a hypervolume unchanged), and their hypervolumes of
``(-distance, F2)`` (reference ``HV_REF`` = (0 m, 5 m)) compared with bootstrap standard
errors over the throws, gains paired against the start.

Usage::

    python experiments/polish_vs_generations.py [--run DIR] [--steps 10] [--mc-samples 16]
        [--fresh 1000] [--out experiments/results/polish_vs_generations] [--quick]

writes ``summary.json``, its table ``summary.md`` and ``polish_vs_generations.png`` into ``--out``;
``--tables`` writes ``summary.md`` again from the stored ``summary.json``. ``--quick`` makes its own
tiny run first (pop 8, 3 generations) and polishes it for 1 step (a smoke test).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import shutil
import tempfile
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import (  # noqa: E402  # noqa: E402
    STEP_RULE_HALVINGS,
    TABLES_HELP,
    command,
    earlier,
    machine,
    md_table,
    num,
    pm,
    rel,
    stored,
    table_line,
    write_markdown,
)

from discus_jax import refinement as R  # noqa: E402
from discus_jax.batch import make_batch_simulator  # noqa: E402
from discus_jax.objectives import HV_REF  # noqa: E402
from discus_jax.optimization import OptimizeConfig, Optimizer, run_optimization  # noqa: E402
from discus_jax.optimization.checkpoint import read_run_config  # noqa: E402
from discus_jax.optimization.outputs import read_pareto  # noqa: E402

HERE = Path(__file__).resolve().parent


def pad(front: np.ndarray, k: int) -> np.ndarray:
    """``front`` with copies of its first member appended up to k rows (the hypervolume is unchanged)."""
    return np.concatenate([front, np.repeat(front[:1], k - len(front), axis=0)]) if len(front) < k else front


def extend(run: Path, generations: int, work: Path) -> tuple[np.ndarray, int, float]:
    """Resume a copy of ``run`` for ``generations`` more: (front, trajectories spent, wall s)."""
    dst = work / f"plus{generations}"
    shutil.copytree(run, dst)
    for f in ("pareto.csv", "sweet_spot.json", "pareto.png"):
        (dst / f).unlink(missing_ok=True)
    cfg = read_run_config(dst)
    before = Optimizer(cfg).evaluations_after(cfg.generations)
    cfg = dataclasses.replace(cfg, generations=cfg.generations + generations)
    t0 = time.perf_counter()
    run_optimization(cfg, dst, resume=True, progress=None)
    wall = time.perf_counter() - t0
    spent = Optimizer(cfg).evaluations_after(cfg.generations) - before
    return read_pareto(dst)["X"], int(spent), wall


def quick_run(work: Path) -> Path:
    out = work / "tiny"
    run_optimization(OptimizeConfig(pop=8, generations=3, mc_samples=3, final_samples=20), out, progress=None)
    return out


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: each front's fresh hypervolume and its paired gain."""
    pol = summary["polish"]
    rows = [
        [r["front"], str(r["members"]), f"{r['trajectories']:,}", pm(r["fresh_hypervolume"]["value"], r["fresh_hypervolume"]["se"]),
         "" if r["front"] == "start" else pm(r["gain_vs_start"]["value"], r["gain_vs_start"]["se"], "+.2f"),
         num(r["best_distance_m"]), num(r["min_fresh_f2_m"], ".3f")]
        for r in summary["rows"]
    ]  # fmt: skip
    u = summary["union_hypervolume"]
    run = summary["run"]
    run = "a tiny run of its own (`--quick`)" if run.startswith("(") else f"`{rel(run)}`"
    lines = [
        f"The front of {run}: polished for {pol['steps']} Adam steps (augmented Chebyshev weight per member, SAA "
        f"n = {pol['mc_samples']}, fixed {1000 * pol['dt_s']:g} ms step), or its run resumed for more generations; "
        f"every front flown on the same {summary['fresh_samples']:,} fresh perturbed throws per member. Hypervolume "
        f"reference (distance, F2) = ({summary['hv_reference'][0]:g} m, {summary['hv_reference'][1]:g} m), ± one "
        "bootstrap standard error over the throws, gains paired against the start.",
        "",
        *md_table(
            [
                "front",
                "members",
                "trajectories spent",
                "fresh hypervolume",
                "gain vs the start",
                "longest throw [m]",
                "lowest fresh F2 [m]",
            ],
            rows,
        ),  # fmt: skip
        "",
        f"Union of the four fronts: {pm(u['value'], u['se'])}.",
        "",
        table_line(summary, "python experiments/polish_vs_generations.py", earlier(summary, STEP_RULE_HALVINGS)),
    ]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", type=Path, default=HERE / "results" / "paper_study_mc50", help="finished run folder")
    ap.add_argument("--steps", type=int, default=10, help="polish steps (refine --front's --steps)")
    ap.add_argument("--mc-samples", type=int, default=16, help="polish SAA samples")
    ap.add_argument("--fresh", type=int, default=1000, help="fresh perturbed throws per member for the comparison")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "polish_vs_generations")
    ap.add_argument("--quick", action="store_true", help="a tiny run of its own, 1 polish step (smoke test)")
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = ap.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "polish_vs_generations.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        run = quick_run(work) if a.quick else a.run
        steps, n_saa, n_fresh = (1, 2, 20) if a.quick else (a.steps, a.mc_samples, a.fresh)
        if not (run / "checkpoint.npz").exists():
            raise SystemExit(f"--run {run}: no checkpoint.npz to resume from")
        X0 = read_pareto(run)["X"]
        k = len(X0)
        cfg = R.RefineConfig(objective=R.Chebyshev(), steps=steps, mc_samples=n_saa, seed=a.seed)
        print(f"polish {k} members of {run / 'pareto.csv'}: {steps} steps, SAA n = {n_saa}", flush=True)
        pol = R.polish_front(X0, config=cfg)
        per_gen = Optimizer(read_run_config(run)).evaluations_per_generation()
        g1 = max(1, math.ceil(pol.trajectories / per_gen))
        print(f"  {pol.trajectories:,} trajectories in {pol.wall_s:.1f} s; one generation is {per_gen:,}", flush=True)
        runs = {}
        for g in (g1, 4 * g1):
            front, spent, wall = extend(run, g, work)
            runs[g] = (front, spent, wall)
            print(f"  +{g} generations: {spent:,} trajectories in {wall:.1f} s, front of {len(front)}", flush=True)
    fronts = {"start": X0, "polished": pol.x_end} | {f"+{g} generations": f for g, (f, _, _) in runs.items()}
    kmax = max(len(f) for f in fronts.values())
    sim = make_batch_simulator(dtype=jnp.float64)
    _, fresh_key = R.refine_keys(a.seed)
    t0 = time.perf_counter()
    fe = R.fresh_front_evaluation(
        np.stack([pad(f, kmax) for f in fronts.values()]), sim, fresh_key, n_fresh, boot_seed=a.seed
    )
    fresh_s = time.perf_counter() - t0
    spent = {"start": 0, "polished": pol.trajectories} | {f"+{g} generations": s for g, (_, s, _) in runs.items()}
    walls = {"start": 0.0, "polished": pol.wall_s} | {f"+{g} generations": w for g, (_, _, w) in runs.items()}
    rows = []
    for j, name in enumerate(fronts):
        ok = fe.feasible[j]
        rows.append(
            {
                "front": name,
                "members": int(len(fronts[name])),
                "trajectories": int(spent[name]),
                "wall_s": float(walls[name]),
                "fresh_hypervolume": fe.hypervolume[j]._asdict(),
                "gain_vs_start": fe.gain[j]._asdict(),
                "best_distance_m": float(fe.distance[j][ok].max()) if ok.any() else None,
                "min_fresh_f2_m": float(fe.f2[j][ok].min()) if ok.any() else None,
            }
        )
    summary = {
        "run": rel(run) if not a.quick else "(quick: a tiny run of its own)",
        "polish": {"steps": steps, "mc_samples": n_saa, "seed": a.seed, "dt_s": cfg.dt},
        "fresh_samples": n_fresh,
        "hv_reference": list(HV_REF),
        "rows": rows,
        "union_hypervolume": fe.union._asdict(),
        "fresh_evaluation_s": fresh_s,
        "wall_s": time.perf_counter() - t_start,
        "command": command(__file__, argv),
        "machine": machine() | {"host": platform.node()},
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    _plot(fronts, fe, a.out / "polish_vs_generations.png")
    print(f"fresh hypervolumes on the same {n_fresh} perturbed throws per member (reference {tuple(HV_REF)}):")
    for r in rows:
        h, g = r["fresh_hypervolume"], r["gain_vs_start"]
        print(
            f"  {r['front']:18s} {r['trajectories']:>10,} traj  HV {h['value']:8.3f} ± {h['se']:.3f}"
            f"  gain {g['value']:+7.3f} ± {g['se']:.3f}"
        )
    print(f"wrote {a.out / 'summary.json'}, {a.out / 'polish_vs_generations.png'}")
    return summary


def _plot(fronts, fe, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for j, name in enumerate(fronts):
        ok = fe.feasible[j][: len(fronts[name])]
        d, f2 = fe.distance[j][: len(fronts[name])][ok], fe.f2[j][: len(fronts[name])][ok]
        o = np.argsort(d)
        h = fe.hypervolume[j]
        ax.plot(d[o], f2[o], "o-", ms=3, lw=0.8, label=f"{name}: HV {h.value:.2f} ± {h.se:.2f}")
    ax.set_xlabel("distance [m]")
    ax.set_ylabel(f"F2 on {fe.n} fresh perturbed throws [m]")
    ax.set_title("front polish against more generations (fresh samples)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
