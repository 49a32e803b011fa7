"""Hysteresis front study: the robust optimization with and without the EFD-style stall
hysteresis, and which front members stall and what that costs them.

The seed's CFD table has no hysteresis; its EFD (Fig. 4) shows one: once the flow separates
above the stall angle, CL and CM follow a lower falling branch until the AoA drops below
about 25°. ``AeroSpec(hysteresis=True)`` flies the shipped model's falling branch
(``aero_data``; :class:`discus_jax.aero.AeroModel`): the flow starts attached, separates
when |AoA| rises above the geometry's own stall angle and reattaches below 25°. A throw whose
|AoA| never exceeds its stall angle flies exactly as without hysteresis.

1. Two runs of :func:`~discus_jax.optimization.run_optimization` (NSGA-II, survivors
   resampled, final front re-evaluated with ``--final-samples`` fresh perturbations) that
   differ only in ``aero=AeroSpec(hysteresis=...)``, same seed and scale (the default scale is
   ``headwind.py``'s, so its still-air run folder can be reused as the run without hysteresis).
2. Every member of both fronts (and of ``--extra-front DIR``, e.g. the larger still-air run of
   ``headwind.py``) is flown in both models: nominal distance; and without hysteresis the max
   |AoA| over the flight (:func:`common.max_aoa`) against its stall angle. "Stalls" means max |AoA| >
   stall angle in the model without hysteresis (the flights are identical up to that
   instant); the distance change (with − without hysteresis) is what the falling branch
   costs that design.
3. The sweet spots flown in both models at ``--fresh-n`` new perturbations (keys independent
   of the searches; :func:`discus_jax.robustness.evaluate`): distance, F2 (eq 18), expected
   legal distance, fouls.

Usage::

    python experiments/hysteresis_front.py [--pop 200 --generations 150 --mc-samples 30]
        [--extra-front experiments/results/headwind/still_seed0] [--quick]

``--tables`` writes ``summary.md`` again from the stored ``summary.json``. A run writes
``hysteresis_front.png``, ``members.csv``, ``summary.json``, its table ``summary.md`` and the run
folders ``off_seed<S>/``, ``on_seed<S>/`` into ``experiments/results/hysteresis_front/``.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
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
    fresh_stats,
    hypervolume,
    machine,
    max_aoa,
    md_table,
    num,
    pct,
    plot_fronts,
    pm,
    run_or_reuse,
    stall_angles,
    stored,
    sweet_row,
    sweet_spot_markdown,
    table_line,
    write_markdown,
)

from discus_jax.batch import BACKENDS, make_batch_simulator  # noqa: E402
from discus_jax.defaults import FINAL_SAMPLES  # noqa: E402
from discus_jax.native import unsupported_reason  # noqa: E402
from discus_jax.optimization import AeroSpec, OptimizeConfig  # noqa: E402
from discus_jax.optimization.outputs import read_pareto  # noqa: E402
from discus_jax.optimization.runner import FINAL_BATCH  # noqa: E402
from discus_jax.variables import NAMES, Conditions, as_dict  # noqa: E402

FRESH_TAG = 0x4757_E2E5  # the sweet spots' fresh perturbations: a key no search uses
MODELS = ("off", "on")  # hysteresis off / on


def fly_members(X, models, sims, size: int, pad_to: int):
    """Per member: nominal distance and in-sector flag in each model, max |AoA| without hysteresis
    (the flights are the same up to the first separation), stall angle.

    The throws go through each model's batch simulator in batches of ``size`` rows (the fresh
    evaluations' 1 + n: one compiled shape per model)."""
    X = np.asarray(X, np.float32)
    out = {"stall_deg": stall_angles(X)}
    for m in models:
        sim = sims[m]
        d, ins = [], []
        for i in range(0, len(X), size):
            b = X[i : i + size]
            fl = sim(np.concatenate([b, np.repeat(b[:1], size - len(b), axis=0)]))
            d.append(np.asarray(fl.distance, float)[: len(b)])
            ins.append(np.asarray(fl.in_sector, bool)[: len(b)])
        out[f"distance_{m}_m"] = np.concatenate(d)
        out[f"in_sector_{m}"] = np.concatenate(ins)
    Xp = np.concatenate([X, np.repeat(X[:1], pad_to - len(X), axis=0)])  # one compiled shape for every front
    out["max_aoa_off_deg"] = max_aoa(Xp, Conditions(), models["off"])[: len(X)]
    out["stalls"] = out["max_aoa_off_deg"] > out["stall_deg"]
    out["distance_change_m"] = out["distance_on_m"] - out["distance_off_m"]
    return out


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: both fronts, which members stall and what the
    falling branch costs them, and both sweet spots flown in both models (14 variables)."""
    sc, runs, fronts = summary["scale"], summary["runs"], summary["fronts"]
    lab = {"off": "without hysteresis", "on": "with hysteresis"}
    front_rows = []
    for name, fs in fronts.items():
        m = name.split("_")[0]
        r = runs.get(m) if name == f"{m}_seed{sc['seed']}" else None
        c = fs["distance_change_stalling_m"]
        other = fs["max_abs_distance_change_not_stalling_m"]
        front_rows.append(
            [f"optimized {lab[m]}" if r else name, str(fs["members"]),
             "–" if r is None else f"{r['longest_throw_m']:.2f}",
             "–" if r is None else f"{r['hypervolume_fresh']:.2f} ({r['hypervolume_search']:.2f})",
             str(fs["stalling"]),
             "–" if c["mean"] is None else f"{c['mean']:+.2f} ({c['min']:+.2f}, {c['max']:+.2f})",
             num(other, ".4f"),
             f"{fs['max_aoa_off_deg_range'][0]:.1f}-{fs['max_aoa_off_deg_range'][1]:.1f}",
             f"{fs['stall_deg_range'][0]:.1f}-{fs['stall_deg_range'][1]:.1f}"]
        )  # fmt: skip
    cross = []
    for m, r in runs.items():
        sw = r["sweet_spot"]
        for mm, f in sw["in_both_models"].items():
            cross.append(
                [f"optimized {lab[m]}", f"flown {lab[mm]}", f"{f['distance_m']:.2f}", pm(f["f2_m"], f["f2_se_m"], ".3f"),
                 pm(f["expected_legal_m"], f["expected_legal_se_m"]), pct(f["foul_fraction"])]
            )  # fmt: skip
    stall = [
        [f"optimized {lab[m]}", "yes" if r["sweet_spot"]["stalls"] else "no", f"{r['sweet_spot']['max_aoa_deg']:.1f}",
         f"{r['sweet_spot']['stall_deg']:.1f}"]
        for m, r in runs.items()
    ]  # fmt: skip
    cols = {
        f"sweet spot optimized {lab[m]}, flown {lab[m]}": {
            "design": r["sweet_spot"]["design"],
            "fresh": r["sweet_spot"]["in_both_models"][m],
        }
        for m, r in runs.items()
    }
    lines = [
        f"NSGA-II, population {sc['pop']}, {sc['generations']} generations, n = {sc['mc_samples']} perturbations per "
        f"design, survivors resampled, seed {sc['seed']}; each final front re-estimated on n = {sc['final_samples']:,} "
        "fresh perturbations per member. Every front member is flown in both models; it stalls when its max |AoA| "
        "over the flight (without hysteresis) exceeds its geometry's stall angle. Hypervolume reference (distance, "
        "F2) = (0 m, 5 m).",
        "",
        *md_table(
            [
                "front",
                "members",
                "longest throw [m]",
                "hypervolume, fresh F2 (search F2)",
                "members that stall",
                "their distance change, with − without hysteresis: mean (min, max) [m]",
                "largest change of the others [m]",
                "max abs AoA in flight [deg]",
                "stall angles [deg]",
            ],
            front_rows,
        ),  # fmt: skip
        "",
        f"The sweet spots (the library's knee rule on each fresh front) on n = {sc['fresh_n']:,} new perturbations in "
        "both models, ± one standard error:",
        "",
        *md_table(
            ["sweet spot", "flown", "distance [m]", "F2, fresh [m]", "expected legal distance, fresh [m]", "fouls"],
            cross,
            "llrrrr",
        ),
        "",
        *md_table(["sweet spot", "stalls", "max abs AoA in flight [deg]", "stall angle [deg]"], stall),
        "",
        *sweet_spot_markdown(cols),
        "",
        table_line(summary, "python experiments/hysteresis_front.py", earlier(summary, STEP_RULE_HALVINGS)),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "hysteresis_front")
    p.add_argument("--pop", type=int, default=200)
    p.add_argument("--generations", type=int, default=150)
    p.add_argument("--mc-samples", type=int, default=30, help="n of eq 18 during the search")
    p.add_argument("--final-samples", type=int, default=FINAL_SAMPLES, help="fresh n for each final front")
    p.add_argument("--fresh-n", type=int, default=1000, help="fresh n for the sweet spots in both models")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--backend", default="auto", choices=BACKENDS, help="batch backend (default auto)")
    p.add_argument(
        "--extra-front", type=Path, default=None, help="a finished run folder (no hysteresis) whose front is also flown"
    )
    p.add_argument("--reuse", action="store_true", help="reuse finished run folders of the same configuration")
    p.add_argument("--quick", action="store_true", help="pop 16, 1 generation, n 2, 2 / 15 fresh (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "hysteresis_front.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    if a.quick:
        a.pop, a.generations, a.mc_samples, a.final_samples, a.fresh_n = FINAL_BATCH, 1, 2, 2, 15
    t_all = time.perf_counter()
    a.out.mkdir(parents=True, exist_ok=True)
    specs = {"off": AeroSpec(hysteresis=False), "on": AeroSpec(hysteresis=True)}
    models = {m: s.model() for m, s in specs.items()}
    native_why = unsupported_reason(models["on"])

    runs = {}
    for m in MODELS:
        cfg = OptimizeConfig(
            pop=a.pop,
            generations=a.generations,
            mc_samples=a.mc_samples,
            seed=a.seed,
            final_samples=a.final_samples,
            aero=specs[m],
            backend=a.backend,
        )
        d = a.out / f"{m}_seed{a.seed}"
        if not (a.reuse and (d / "sweet_spot.json").exists()):
            print(f"hysteresis {m}: pop {a.pop}, {a.generations} generations, n {a.mc_samples}, seed {a.seed}")
        try:
            info = run_or_reuse(cfg, d, f"hysteresis {m}", a.reuse)
        except ValueError as e:
            p.error(str(e))
        front = read_pareto(d)
        runs[m] = {"cfg": cfg, "front": front, "sweet_row": sweet_row(front, info["sweet"]), **info}
        print(f"  {info['wall_time_s']:.1f} s; front {len(front['distance_m'])} members")

    fronts = {f"{m}_seed{a.seed}": runs[m]["front"] for m in MODELS}
    if a.extra_front is not None:
        fronts[a.extra_front.name] = read_pareto(a.extra_front)
    backend = BACKENDS[a.backend]()
    sims = {m: make_batch_simulator(Conditions(), models[m], backend=backend) for m in MODELS}
    t0 = time.perf_counter()
    pad = max(len(f["X"]) for f in fronts.values())
    members = {name: fly_members(f["X"], models, sims, 1 + a.fresh_n, pad) for name, f in fronts.items()}
    t_members = time.perf_counter() - t0

    t0 = time.perf_counter()
    cross = {}
    for i, r in enumerate(runs.values()):
        x = r["front"]["X"][r["sweet_row"]]
        for j, m in enumerate(MODELS):
            key = jax.random.fold_in(jax.random.fold_in(jax.random.key(FRESH_TAG), i), j)
            cross[(MODELS[i], m)] = fresh_stats(x, sims[m], key, a.fresh_n)
    t_cross = time.perf_counter() - t0

    summary: dict = {
        "study": "NSGA-II with and without the EFD-style stall hysteresis (falling branch); the seed's CFD has none",
        "scale": {
            "pop": a.pop,
            "generations": a.generations,
            "mc_samples": a.mc_samples,
            "final_samples": a.final_samples,
            "fresh_n": a.fresh_n,
            "seed": a.seed,
            "backend": a.backend,
            "native_refuses_hysteresis": native_why,
        },
        "runs": {},
        "fronts": {},
        "devices": N_DEVICES,
        "members_wall_time_s": t_members,
        "sweet_spots_wall_time_s": t_cross,
    }
    for m, r in runs.items():
        f, k = r["front"], r["sweet_row"]
        summary["runs"][m] = {
            "hysteresis": m == "on",
            "wall_time_s": r["wall_time_s"],
            "front_size": int(len(f["distance_m"])),
            "longest_throw_m": float(f["distance_m"].max()),
            "hypervolume_fresh": hypervolume(f["distance_m"], f["f2_m"]),
            "hypervolume_search": hypervolume(f["distance_m"], f["f2_search_m"]),
            "sweet_spot": {
                "design": as_dict(f["X"][k]),
                "front_fresh_f2_m": float(f["f2_m"][k]),
                "search_f2_m": float(f["f2_search_m"][k]),
                "in_both_models": {mm: cross[(m, mm)] for mm in MODELS},
                "stalls": bool(members[f"{m}_seed{a.seed}"]["stalls"][k]),
                "max_aoa_deg": float(members[f"{m}_seed{a.seed}"]["max_aoa_off_deg"][k]),
                "stall_deg": float(members[f"{m}_seed{a.seed}"]["stall_deg"][k]),
            },
        }
    for name, mb in members.items():
        s = mb["stalls"]
        dc = mb["distance_change_m"]
        summary["fronts"][name] = {
            "members": int(len(s)),
            "stalling": int(s.sum()),
            "distance_change_stalling_m": {
                "mean": float(np.mean(dc[s])) if s.any() else None,
                "min": float(np.min(dc[s])) if s.any() else None,
                "max": float(np.max(dc[s])) if s.any() else None,
            },
            "max_abs_distance_change_not_stalling_m": float(np.max(np.abs(dc[~s]))) if (~s).any() else None,
            "max_aoa_off_deg_range": [float(mb["max_aoa_off_deg"].min()), float(mb["max_aoa_off_deg"].max())],
            "stall_deg_range": [float(mb["stall_deg"].min()), float(mb["stall_deg"].max())],
        }

    with open(a.out / "members.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        keys = ["distance_off_m", "distance_on_m", "distance_change_m", "max_aoa_off_deg"]
        keys += ["stall_deg", "stalls", "in_sector_off", "in_sector_on"]
        wr.writerow(["front", "member", *NAMES, "fresh_f2_own_model_m", *keys])
        for name, mb in members.items():
            f = fronts[name]
            for i in range(len(f["distance_m"])):
                vals = [*f["X"][i], f["f2_m"][i], *(float(mb[k][i]) for k in keys)]
                wr.writerow([name, i, *(f"{v:.6g}" for v in vals)])

    _plot(a, runs, members, fronts)
    summary["command"] = command(__file__, argv)
    summary["machine"] = machine()
    summary["wall_time_s"] = time.perf_counter() - t_all
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    md = markdown(summary)
    write_markdown(a.out / "summary.md", md)
    print(md)
    print(f"native kernel and hysteresis: {native_why or 'supported'}")
    print(f"wrote {a.out} ({summary['wall_time_s']:.0f} s)")
    return summary


def _plot(a, runs, members, fronts):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = a.out / "hysteresis_front.png"
    plot_fronts(
        path,
        [
            {"label": f"hysteresis {m}", "front": runs[m]["front"], "sweet": runs[m]["sweet_row"], "color": f"C{i}"}
            for i, m in enumerate(MODELS)
        ],
        f"NSGA-II, pop {a.pop}, {a.generations} generations, n = {a.mc_samples}, seed {a.seed}; "
        f"F2 re-estimated on n = {a.final_samples} fresh perturbations",
    )
    # a second panel: what the falling branch costs each front member, against its AoA margin
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for i, (name, mb) in enumerate(members.items()):
        margin = mb["max_aoa_off_deg"] - mb["stall_deg"]
        ax.plot(margin, mb["distance_change_m"], "o", color=f"C{i}", ms=4, label=f"front {name}")
    ax.axvline(0.0, color="k", lw=0.7)
    ax.axhline(0.0, color="k", lw=0.7)
    ax.set_xlabel("max |AoA| over the flight − the geometry's stall angle [deg] (no hysteresis)")
    ax.set_ylabel("distance with − without hysteresis [m]")
    ax.set_title("Front members flown in both models: only the stalling ones (right of 0) change", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out / "hysteresis_members.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
