"""For a discus designer: the thrower's skill fixed at Table 2's release, the six equipment variables
optimized: which of them matter, and by how much.

The 8 skill variables are fixed at Table 2's values (gamma 37.70, chi 11.07, yaw 1.78, pitch 34.30,
roll 36.29 deg, P 0.024, Q 0.018, R 6.22 rev/s), with the thrower's Monte Carlo spread of Table 1
(±5 deg, ±0.1 rev/s); the six equipment variables (I_T, mass, D_FCA, R_MR, THK, w) are optimized in
Table 1's GA box for the seed's two objectives (F1 = -distance, eq 17; F2, eq 18; g1 > 0, eq 19)
by NSGA-II with ``robustness.make_robust_evaluator`` at the seed's conditions (26 m/s); the
evaluator perturbs all 14 variables, so the equipment's manufacturing tolerance is in F2 too.
Library calls: ``common.SubsetProblem`` (shared with ``coach.py``); the fresh figures by
``discus_jax.robustness.evaluate``.

Reported:

- the front: the range of F1 and F2 over it, and per equipment variable the front's spread in
  the normalized variable (x - low) / (high - low) (min, max, sd) with its correlation with F1
  and F2 along the front (which variable moves the trade-off);
- the front's sweet spot and Table 2's design re-evaluated on fresh perturbations (n_fresh);
- a one-at-a-time sweep: each equipment variable across its whole GA range, the other 13 at
  Table 2's values: the nominal distance change (max - min over the sweep; deterministic).

The seed gives only its sweet spot's equipment (Table 2) and the remark that the sweet spot's
I_T is "relatively high" and its mass "almost the lowest permissible".

Usage::

    python experiments/designer.py [--pop 200] [--generations 150] [--n 30] [--sweep-points 11]
                                   [--n-fresh 2048] [--quick] [--out DIR] [--tables]

writes ``designer.json``, its table ``summary.md``, ``front.csv``, ``sweep.csv`` and ``designer.png``
into ``experiments/results/designer/``; ``--tables`` writes ``summary.md`` again from the stored
``designer.json``.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import (  # noqa: E402
    STEP_RULE_HALVINGS,
    TABLES_HELP,
    SubsetProblem,
    command,
    earlier,
    fresh_stats,
    machine,
    md_table,
    pct,
    pm,
    stored,
    table_line,
    write_markdown,
)

from discus_jax import pareto  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, NAMES, SWEET_SPOT, VARIABLES  # noqa: E402

EQUIP = NAMES[8:]
SKILL_VALUES = SWEET_SPOT[:8].astype(float)
SEED = {"distance_m": 78.82, "f2_table2_m": 0.72, "f2_text_m": 0.48, "equipment": dict(zip(EQUIP, SWEET_SPOT[8:]))}


def sweep(prob: SubsetProblem, points: int):
    """One-at-a-time: each equipment variable over its GA range, the rest at Table 2's values."""
    rows = []
    for j, nm in enumerate(EQUIP):
        i = 8 + j
        vals = np.linspace(GA_LOW[i], GA_HIGH[i], points)
        X = np.tile(SWEET_SPOT.astype(float), (points, 1))
        X[:, i] = vals
        d, _, ins = prob.nominal(X)
        rows += [
            {"variable": nm, "value": float(v), "distance_m": float(dd), "in_sector": bool(s)}
            for v, dd, s in zip(vals, d, ins)
        ]
    return rows


def markdown(summary: dict) -> str:
    """The figures of ``designer.json`` as markdown: per equipment variable the front's spread, its
    correlations along the front and the one-at-a-time sweep; the sweet spot beside Table 2's equipment."""
    sc, fr = summary["scale"], summary["front"]
    rows = []
    for nm in summary["sweep_order"]:
        v = fr["per_variable"][nm]
        i = NAMES.index(nm)
        fmt = ".5f" if nm == "i_t" else (".4f" if nm == "mass" else ".2f")
        rows.append(
            [f"{nm} [{v['unit']}]", f"{GA_LOW[i]:g}-{GA_HIGH[i]:g}", f"{max(v['normalized_min'], 0.0):.2f}-{min(v['normalized_max'], 1.0):.2f}",
             f"{v['normalized_sd']:.2f}", f"{v['corr_with_distance']:+.2f} / {v['corr_with_f2']:+.2f}",
             f"{summary['sweep_distance_range'][nm]['range_m']:.2f}", format(v["sweet_spot"], fmt), format(v["table2"], fmt)]
        )  # fmt: skip
    fresh = []
    for what, f in (
        ("the front's sweet spot", summary["sweet_spot"]["fresh"]),
        ("Table 2's equipment", summary["table2_fresh"]),
    ):
        fresh.append(
            [what, f"{f['distance_m']:.2f}", pm(f["f2_m"], f["f2_se_m"], ".3f"),
             pm(f["expected_legal_m"], f["expected_legal_se_m"]), pct(f["foul_fraction"], f.get("foul_fraction_se"))]
        )  # fmt: skip
    seed = summary["seed"]
    fresh.append(["seed's sweet spot (Table 2, equipment and skill optimized)", f"{seed['distance_m']:.2f}",
                  f"{seed['f2_table2_m']} (Table 2) / {seed['f2_text_m']} (text)", "not given", "not given"])  # fmt: skip
    (d0, d1), (f0, f1) = fr["distance_range_m"], fr["f2_range_m"]
    lines = [
        "The thrower's 8 skill variables fixed at Table 2's release (perturbed by Table 1's MC ranges, as the "
        "equipment is), the six equipment variables optimized in Table 1's GA box by NSGA-II (population "
        f"{sc['pop']}, {sc['generations']} generations, n = {sc['n']}, seed {sc['seed']}) at 26 m/s. The front: "
        f"{fr['size']} designs, {d0:.2f}-{d1:.2f} m, search F2 {f0:.2f}-{f1:.2f} m (n = {sc['n']} estimates). Per "
        "variable: the front's values normalized to the GA range, their spread, their correlation with distance and "
        "F2 along the front, and the nominal distance change of a one-at-a-time sweep over the whole GA range (the "
        "other 13 at Table 2's values).",
        "",
        *md_table(
            [
                "variable",
                "GA range",
                "front, normalized",
                "front's normalized sd",
                "corr. with distance / F2",
                "sweep over the GA range: distance change [m]",
                "sweet spot",
                "Table 2",
            ],
            rows,
            "llrrrrrr",
        ),  # fmt: skip
        "",
        f"Re-evaluated on n = {sc['n_fresh']:,} fresh perturbations (± one standard error):",
        "",
        *md_table(["design", "distance [m]", "F2, fresh [m]", "expected legal distance, fresh [m]", "fouls"], fresh),
        "",
        table_line(summary, "python experiments/designer.py", earlier(summary, STEP_RULE_HALVINGS)),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "designer")
    p.add_argument("--pop", type=int, default=200)
    p.add_argument("--generations", type=int, default=150)
    p.add_argument("--n", type=int, default=30, help="MC perturbations per candidate during the search")
    p.add_argument("--n-fresh", type=int, default=2048, help="fresh perturbations for the re-evaluated designs")
    p.add_argument("--sweep-points", type=int, default=11)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="pop 16, 3 generations, n 4, 64 fresh, 3 sweep points")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "designer.json", "designer.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    if a.quick:
        a.pop, a.generations, a.n, a.n_fresh, a.sweep_points = 16, 3, 4, 64, 3
    if a.pop < 4 or a.pop % 2 or a.generations < 1 or a.n < 2 or a.n_fresh < 2 or a.sweep_points < 2:
        p.error("--pop even >= 4, --generations >= 1, --n >= 2, --n-fresh >= 2, --sweep-points >= 2 needed")
    t0 = time.perf_counter()
    k_opt, k_fresh, _ = jax.random.split(jax.random.key(a.seed), 3)
    prob = SubsetProblem(26.0, a.n, a.pop, np.arange(8, 14), SWEET_SPOT, GA_LOW[8:], GA_HIGH[8:])
    E, F, cv = prob.optimize(k_opt, a.generations)
    feas = np.asarray(pareto.pareto_mask(jnp.asarray(F), jnp.asarray(cv)))  # feasible, non-dominated
    if not feas.any():
        raise SystemExit("no feasible design on the final population")
    k = prob.sweet(F, cv)
    Ef, Ff = E[feas], F[feas]
    lo, hi = GA_LOW[8:], GA_HIGH[8:]
    Z = (Ef - lo) / (hi - lo)

    def corr(u, v):
        return float(np.corrcoef(u, v)[0, 1]) if np.std(u) > 0 and np.std(v) > 0 else 0.0

    per_var = {
        nm: {
            "front_min": float(Ef[:, j].min()),
            "front_max": float(Ef[:, j].max()),
            "normalized_min": float(Z[:, j].min()),
            "normalized_max": float(Z[:, j].max()),
            "normalized_sd": float(Z[:, j].std()),
            "corr_with_distance": corr(Ef[:, j], -Ff[:, 0]),
            "corr_with_f2": corr(Ef[:, j], Ff[:, 1]),
            "sweet_spot": float(E[k, j]),
            "table2": float(SWEET_SPOT[8 + j]),
            "unit": VARIABLES[8 + j].unit,
        }
        for j, nm in enumerate(EQUIP)
    }
    x_ours = prob.embed(E[k : k + 1])[0]
    fr_ours = fresh_stats(x_ours, prob.simulator, jax.random.fold_in(k_fresh, 0), a.n_fresh)
    fr_t2 = fresh_stats(SWEET_SPOT.astype(float), prob.simulator, jax.random.fold_in(k_fresh, 1), a.n_fresh)
    sw = sweep(prob, a.sweep_points)
    sweep_range = {}
    for nm in EQUIP:
        d = np.array([r["distance_m"] for r in sw if r["variable"] == nm])
        sweep_range[nm] = {"min_m": float(d.min()), "max_m": float(d.max()), "range_m": float(d.max() - d.min())}
    order = sorted(EQUIP, key=lambda nm: -sweep_range[nm]["range_m"])
    summary = {
        "skill": dict(zip(NAMES[:8], SKILL_VALUES.tolist())),
        "skill_note": "Table 2's release, perturbed by Table 1's MC ranges (all 14 variables perturbed)",
        "scale": {"pop": a.pop, "generations": a.generations, "n": a.n, "n_fresh": a.n_fresh, "seed": a.seed},
        "front": {
            "size": int(feas.sum()),
            "distance_range_m": [float(-Ff[:, 0].max()), float(-Ff[:, 0].min())],
            "f2_range_m": [float(Ff[:, 1].min()), float(Ff[:, 1].max())],
            "per_variable": per_var,
        },
        "sweet_spot": {
            "equipment": dict(zip(EQUIP, E[k].tolist())),
            "search_f1_m": float(F[k, 0]),
            "search_f2_m": float(F[k, 1]),
            "fresh": fr_ours,
        },
        "table2_fresh": fr_t2,
        "sweep_distance_range": sweep_range,
        "sweep_order": order,
        "seed": SEED,
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t0,
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "designer.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    with open(a.out / "front.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([*EQUIP, "distance_m", "f2_m"])
        for e, ff in zip(Ef, Ff):
            w.writerow([f"{v:.6g}" for v in (*e, -ff[0], ff[1])])
    with open(a.out / "sweep.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["variable", "value", "distance_m", "in_sector"])
        w.writeheader()
        w.writerows(sw)
    _plot(a.out / "designer.png", Ff, Z, sw, summary)

    fr = summary["front"]
    print(
        f"Designer: Table 2's skill fixed, 6 equipment variables optimized (NSGA-II pop {a.pop}, "
        f"{a.generations} generations, n {a.n})"
    )
    print(
        f"  front of {fr['size']}: distance {fr['distance_range_m'][0]:.2f}-{fr['distance_range_m'][1]:.2f} m, "
        f"F2 {fr['f2_range_m'][0]:.2f}-{fr['f2_range_m'][1]:.2f} m (search estimates, n {a.n})"
    )
    print("  variable  front (normalized) min-max  sd    corr(dist)  corr(F2)  sweep distance range   sweet  Table2")
    for nm in order:
        v = per_var[nm]
        print(
            f"  {nm:<8}  {v['normalized_min']:5.2f}-{v['normalized_max']:4.2f}   {v['normalized_sd']:5.2f}  "
            f"{v['corr_with_distance']:+6.2f}    {v['corr_with_f2']:+6.2f}   {sweep_range[nm]['range_m']:7.3f} m"
            f"          {v['sweet_spot']:.5g}  {v['table2']:.5g}"
        )
    print(
        f"  fresh n {a.n_fresh}: our sweet spot {fr_ours['distance_m']:.2f} m, F2 {fr_ours['f2_m']:.3f} ± "
        f"{fr_ours['f2_se_m']:.3f} m, expected legal {fr_ours['expected_legal_m']:.2f} m; Table 2's equipment "
        f"{fr_t2['distance_m']:.2f} m, F2 {fr_t2['f2_m']:.3f} ± {fr_t2['f2_se_m']:.3f} m "
        f"[seed: 78.82 m, F2 0.72 m Table 2 / 0.48 m text]"
    )
    print(f"wrote {a.out} ({summary['wall_time_s']:.1f} s)")
    return summary


def _plot(path, Ff, Z, sw, summary):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    ax = axes[0]
    ax.plot(-Ff[:, 0], Ff[:, 1], "o", ms=4, label="front (search F2, n of the search)")
    s = summary["sweet_spot"]
    ax.plot(-s["search_f1_m"], s["search_f2_m"], "x", color="k", ms=10, mew=2, label="sweet spot")
    ax.plot(s["fresh"]["distance_m"], s["fresh"]["f2_m"], "+", color="C3", ms=12, mew=2, label="sweet spot, fresh F2")
    t2 = summary["table2_fresh"]
    ax.plot(t2["distance_m"], t2["f2_m"], "s", color="C2", ms=6, label="Table 2's equipment, fresh F2")
    ax.set_xlabel("distance [m]")
    ax.set_ylabel("F2 [m]")
    ax.set_title("front over the equipment (skill fixed)")
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.boxplot([Z[:, j] for j in range(Z.shape[1])], tick_labels=list(EQUIP))
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("(x - GA low) / (GA high - GA low)")
    ax.set_title("front's spread per equipment variable")
    ax = axes[2]
    for nm in EQUIP:
        rr = [r for r in sw if r["variable"] == nm]
        lo, hi = rr[0]["value"], rr[-1]["value"]
        z = [(r["value"] - lo) / (hi - lo) for r in rr]
        d0 = np.mean([r["distance_m"] for r in rr])
        ax.plot(z, [r["distance_m"] - d0 for r in rr], "o-", ms=3, label=nm)
    ax.set_xlabel("variable across its GA range (normalized)")
    ax.set_ylabel("distance - sweep mean [m]")
    ax.set_title("one-at-a-time sweep at Table 2's design")
    ax.legend(fontsize=7)
    for a_ in axes:
        a_.grid(alpha=0.3)
    sc = summary["scale"]
    fig.suptitle(
        f"Designer study (NSGA-II pop {sc['pop']}, {sc['generations']} gen, n {sc['n']}; fresh n {sc['n_fresh']})"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
