"""Head-wind re-optimization: the full 14-variable robust optimization in still air and in a
5 m/s head wind, same seed and scale, and how the optimal release changes.

The seed has no wind. The literature (``wind.py``'s docstring, ``../shared/references.md``)
reports that a moderate head wind lengthens a discus throw: a thrower who adapts the release
gains from the larger air-relative speed (lift grows with its square). ``wind.py`` re-tunes
two variables (gamma, pitch) of Table 2's design; here all 14 are re-optimized.

For each seed, two runs of :func:`discus_jax.optimization.run_optimization` (NSGA-II,
survivors resampled, the final front re-evaluated with ``--final-samples`` fresh
perturbations, the default backend ``auto``: the native CPU kernel) differ only in
``Conditions(wind=...)``: ``(0, 0, 0)`` and ``(-u, 0, 0)`` m/s (a head wind blows against the
throw, towards -X_E; ``--wind`` in ``discus_jax/cli/flags.py``). Each run's sweet spot (the
library's rule on the fresh front) is then flown in *both* winds at ``--fresh-n`` new
perturbations (keys independent of both searches; :func:`discus_jax.robustness.evaluate`):
distance, F2 (eq 18), expected legal distance (a foul scores 0 m), the foul fraction, with
standard errors, the release AoA and the max |AoA| over the flight against the geometry's stall
angle (:mod:`common`).

"A head wind helps" is read as: the head-wind sweet spot in the head wind has a longer
expected legal distance than the still-air sweet spot in still air (also given: nominal
distances and the longest throw on each front). Two runs of one seed differ by search noise
as well as by the wind; ``--seeds 0 1`` repeats the pair with another seed.

Usage::

    python experiments/headwind.py [--pop 200 --generations 150 --mc-samples 30] [--seeds 0] [--quick]

``--tables`` writes ``summary.md`` again from the stored ``summary.json``. A run writes
``headwind.png``, ``sweet_spots.csv``, ``summary.json``, its table ``summary.md`` and the run
folders ``still_seed<S>/``, ``head_seed<S>/`` (``pareto.csv``, ``history.csv``, ``run.json``,
``sweet_spot.json``, ``pareto.png``) into ``experiments/results/headwind/``.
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

from discus_jax.aero import default_model  # noqa: E402
from discus_jax.batch import BACKENDS, make_batch_simulator  # noqa: E402
from discus_jax.defaults import FINAL_SAMPLES, FRESH_SAMPLES  # noqa: E402
from discus_jax.optimization import OptimizeConfig  # noqa: E402
from discus_jax.optimization.outputs import read_pareto  # noqa: E402
from discus_jax.optimization.runner import FINAL_BATCH  # noqa: E402
from discus_jax.variables import NAMES, Conditions, as_dict  # noqa: E402

FRESH_TAG = 0x4EAD_3A1D  # the sweet spots' fresh perturbations: a key no search uses


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: per seed the fronts and the head-wind-minus-still
    differences, the first seed's sweet spots (14 variables), every sweet spot flown in both winds,
    their angles, and each front's best expected legal distance."""
    sc, runs, u = summary["scale"], summary["runs"], summary["head_wind_m_s"]
    seeds = sc["seeds"]
    label = {"still": "still air", "head": f"{u:g} m/s head wind"}

    def run(w, seed):
        return runs[f"{w}_seed{seed}"]

    fronts = []
    for seed in seeds:
        for w in ("still", "head"):
            r = run(w, seed)
            b = r["best_expected_legal_on_front"]
            fronts.append(
                [str(seed), label[w], str(r["front_size"]), f"{r['longest_throw_m']:.2f}",
                 f"{r['hypervolume_fresh']:.2f} ({r['hypervolume_search']:.2f})",
                 pm(b["expected_legal_m"], b["expected_legal_se_m"]), f"{b['distance_m']:.2f}", pct(b["foul_fraction"])]
            )  # fmt: skip
    diffs = [
        [str(d["seed"]), f"{d['gain_longest_throw_m']:+.2f}",
         pm(d["gain_best_expected_legal_on_front_m"], d["gain_best_expected_legal_on_front_se_m"], "+.2f"),
         f"{d['gain_distance_m']:+.2f}", pm(d["gain_expected_legal_m"], d["gain_expected_legal_se_m"], "+.2f"),
         f"{d['reoptimization_gain_in_head_wind_m']:+.2f}"]
        for d in summary["head_wind_vs_still"]
    ]  # fmt: skip
    s0 = seeds[0]
    cols = {
        f"{label[w]} sweet spot, in {label[w]}": {
            "design": run(w, s0)["sweet_spot"]["design"],
            "fresh": run(w, s0)["sweet_spot"]["in_both_winds"][w],
        }
        for w in ("still", "head")
    }
    cross, angles = [], []
    for seed in seeds:
        for w in ("still", "head"):
            sw = run(w, seed)["sweet_spot"]
            for flown, f in sw["in_both_winds"].items():
                cross.append(
                    [f"{label[w]}, seed {seed}", label[flown], f"{f['distance_m']:.2f}", pm(f["f2_m"], f["f2_se_m"], ".3f"),
                     pm(f["expected_legal_m"], f["expected_legal_se_m"]), pct(f["foul_fraction"])]
                )  # fmt: skip
            g = sw["angles_own_wind"]
            angles.append(
                [f"{label[w]}, seed {seed}", f"{g['release_aoa_deg']:.1f}", f"{g['max_abs_aoa_deg']:.1f}",
                 f"{g['stall_deg']:.1f}", f"{g['flight_time_s']:.2f}"]
            )  # fmt: skip
    first = next(iter(runs.values()))
    fresh_n = first["sweet_spot"]["in_both_winds"]["still"]["n"]
    front_n = first["best_expected_legal_on_front"]["n"]
    lines = [
        f"NSGA-II, population {sc['pop']}, {sc['generations']} generations, n = {sc['mc_samples']} perturbations per "
        f"design, survivors resampled; each final front re-estimated on n = {sc['final_samples']:,} fresh "
        f"perturbations per member; the two runs of a seed differ only in the wind ((0, 0, 0) or (−{u:g}, 0, 0) m/s). "
        f"Every front member's expected legal distance on n = {front_n:,} more in its own wind (the best of them is "
        "the maximum of noisy estimates: optimistic by up to a few standard errors); the sweet spots (the library's "
        f"knee rule on the fresh front) flown on n = {fresh_n:,} new perturbations in both winds. Hypervolume "
        "reference (distance, F2) = (0 m, 5 m); ± one standard error.",
        "",
        *md_table(
            [
                "seed",
                "wind",
                "front members",
                "longest throw [m]",
                "hypervolume, fresh F2 (search F2)",
                "best expected legal distance on the front [m]",
                "its distance [m]",
                "its fouls",
            ],
            fronts,
            "llrrrrrr",
        ),  # fmt: skip
        "",
        *md_table(
            [
                "seed",
                "head − still: longest throw [m]",
                "head − still: best expected legal distance on the front [m]",
                "head − still, sweet spots in their own wind: distance [m]",
                "expected legal distance [m]",
                "head-wind − still-air sweet spot, both in the head wind: expected legal distance [m]",
            ],
            diffs,
        ),  # fmt: skip
        "",
        f"The sweet spots of seed {s0}:",
        "",
        *sweet_spot_markdown(cols),
        "",
        *md_table(
            ["sweet spot", "flown in", "distance [m]", "F2, fresh [m]", "expected legal distance, fresh [m]", "fouls"],
            cross,
            "llrrrr",
        ),
        "",
        *md_table(
            [
                "sweet spot, in its own wind",
                "release AoA [deg]",
                "max abs AoA in flight [deg]",
                "stall angle [deg]",
                "flight time [s]",
            ],
            angles,
        ),  # fmt: skip
        "",
        f"Verdict on the best expected legal distance on the fronts (head − still beyond two standard errors in "
        f"every seed, either way): {summary['verdict']}.",
        "",
        table_line(
            summary,
            "python experiments/headwind.py" + ("" if seeds == [0] else " --seeds " + " ".join(map(str, seeds))),
            earlier(summary, STEP_RULE_HALVINGS),
        ),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "headwind")
    p.add_argument("--head-wind", type=float, default=5.0, help="head wind speed u [m/s]: wind = (-u, 0, 0)")
    p.add_argument("--pop", type=int, default=200)
    p.add_argument("--generations", type=int, default=150)
    p.add_argument("--mc-samples", type=int, default=30, help="n of eq 18 during the search")
    p.add_argument("--final-samples", type=int, default=FINAL_SAMPLES, help="fresh n for each final front")
    p.add_argument("--fresh-n", type=int, default=FRESH_SAMPLES, help="fresh n for the sweet spots in both winds")
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--front-n", type=int, default=500, help="fresh n for every front member's expected legal distance")
    p.add_argument("--backend", default="auto", choices=BACKENDS, help="batch backend (default auto)")
    p.add_argument("--reuse", action="store_true", help="reuse finished run folders of the same configuration")
    p.add_argument("--quick", action="store_true", help="pop 16, 3 generations, n 4, 4 / 16 fresh (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "headwind.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    if a.quick:
        a.pop, a.generations, a.mc_samples, a.final_samples, a.fresh_n, a.front_n = FINAL_BATCH, 3, 4, 4, 16, 16
    if a.head_wind <= 0:
        p.error("--head-wind > 0 needed")
    t_all = time.perf_counter()
    a.out.mkdir(parents=True, exist_ok=True)
    winds = {"still": (0.0, 0.0, 0.0), "head": (-a.head_wind, 0.0, 0.0)}

    runs = {}
    for seed in a.seeds:
        for label, wind in winds.items():
            cfg = OptimizeConfig(
                pop=a.pop,
                generations=a.generations,
                mc_samples=a.mc_samples,
                seed=seed,
                final_samples=a.final_samples,
                conditions=Conditions(wind=wind),
                backend=a.backend,
            )
            d = a.out / f"{label}_seed{seed}"
            if not (a.reuse and (d / "sweet_spot.json").exists()):
                print(
                    f"{label} (wind {wind} m/s), seed {seed}: pop {a.pop}, {a.generations} generations, n {a.mc_samples}"
                )
            try:
                info = run_or_reuse(cfg, d, f"{label} s{seed}", a.reuse)
            except ValueError as e:
                p.error(str(e))
            front = read_pareto(d)
            k = sweet_row(front, info["sweet"])
            runs[(label, seed)] = {"cfg": cfg, "dir": d, "front": front, "sweet_row": k, **info}
            print(f"  {info['wall_time_s']:.1f} s; front {len(front['distance_m'])} members")

    # the sweet spots flown in both winds, fresh perturbations (one key per (design, wind))
    backend = BACKENDS[a.backend]()
    sims = {w: make_batch_simulator(Conditions(wind=winds[w]), default_model(), backend=backend) for w in winds}
    cross = {}
    for (label, seed), r in runs.items():
        x = r["front"]["X"][r["sweet_row"]]
        for j, w in enumerate(winds):
            key = jax.random.fold_in(jax.random.fold_in(jax.random.key(FRESH_TAG), seed), j)
            cross[(label, seed, w)] = fresh_stats(x, sims[w], key, a.fresh_n)

    # every front member's expected legal distance in its own wind (the sweet-spot rule ignores fouls)
    best_legal = {}
    for i, ((label, seed), r) in enumerate(runs.items()):
        key = jax.random.fold_in(jax.random.key(FRESH_TAG + 1), i)
        st = [fresh_stats(x, sims[label], jax.random.fold_in(key, j), a.front_n) for j, x in enumerate(r["front"]["X"])]
        r["front"]["expected_legal_m"] = np.array([q["expected_legal_m"] for q in st])
        j = int(np.argmax(r["front"]["expected_legal_m"]))
        best_legal[(label, seed)] = {"member": j, "design": as_dict(r["front"]["X"][j]), **st[j]}

    # angles: release AoA, max |AoA| over the flight, the geometry's stall angle
    angles = {}
    for (label, seed), r in runs.items():
        x = r["front"]["X"][r["sweet_row"]][None]
        cond = Conditions(wind=winds[label])
        fl = sims[label](np.repeat(x, 1 + a.front_n, axis=0))  # the fresh evaluations' shape (one compilation)
        angles[(label, seed)] = {
            "release_aoa_deg": float(np.asarray(fl.release_aoa_deg)[0]),
            "max_abs_aoa_deg": float(max_aoa(x, cond, r["cfg"].aero_model())[0]),
            "stall_deg": float(stall_angles(x)[0]),
            "flight_time_s": float(np.asarray(fl.flight_time)[0]),
            "max_height_m": float(np.asarray(fl.max_height)[0]),
        }

    summary: dict = {
        "study": "14-variable re-optimization for a head wind; the seed has no wind",
        "convention": "head wind u > 0: wind = (-u, 0, 0) m/s (against the throw, towards -X_E)",
        "head_wind_m_s": a.head_wind,
        "scale": {
            "pop": a.pop,
            "generations": a.generations,
            "mc_samples": a.mc_samples,
            "final_samples": a.final_samples,
            "fresh_n": a.fresh_n,
            "seeds": a.seeds,
            "backend": a.backend,
        },
        "runs": {},
        "devices": N_DEVICES,
    }
    for (label, seed), r in runs.items():
        f = r["front"]
        k = r["sweet_row"]
        summary["runs"][f"{label}_seed{seed}"] = {
            "wind": list(winds[label]),
            "seed": seed,
            "wall_time_s": r["wall_time_s"],
            "front_size": int(len(f["distance_m"])),
            "longest_throw_m": float(f["distance_m"].max()),
            "longest_throw_fresh_f2_m": float(f["f2_m"][int(np.argmax(f["distance_m"]))]),
            "hypervolume_fresh": hypervolume(f["distance_m"], f["f2_m"]),
            "hypervolume_search": hypervolume(f["distance_m"], f["f2_search_m"]),
            "sweet_spot": {
                "design": as_dict(f["X"][k]),
                "front_fresh_f2_m": float(f["f2_m"][k]),
                "search_f2_m": float(f["f2_search_m"][k]),
                "in_both_winds": {w: cross[(label, seed, w)] for w in winds},
                "angles_own_wind": angles[(label, seed)],
            },
            "best_expected_legal_on_front": best_legal[(label, seed)],
        }
    per_seed = []
    for seed in a.seeds:
        still = cross[("still", seed, "still")]
        head = cross[("head", seed, "head")]
        per_seed.append(
            {
                "seed": seed,
                "gain_expected_legal_m": head["expected_legal_m"] - still["expected_legal_m"],
                "gain_expected_legal_se_m": float(np.hypot(head["expected_legal_se_m"], still["expected_legal_se_m"])),
                "gain_distance_m": head["distance_m"] - still["distance_m"],
                "reoptimization_gain_in_head_wind_m": head["expected_legal_m"]
                - cross[("still", seed, "head")]["expected_legal_m"],
                "gain_best_expected_legal_on_front_m": best_legal[("head", seed)]["expected_legal_m"]
                - best_legal[("still", seed)]["expected_legal_m"],
                "gain_best_expected_legal_on_front_se_m": float(
                    np.hypot(
                        best_legal[("head", seed)]["expected_legal_se_m"],
                        best_legal[("still", seed)]["expected_legal_se_m"],
                    )
                ),
                "gain_longest_throw_m": float(runs[("head", seed)]["front"]["distance_m"].max())
                - float(runs[("still", seed)]["front"]["distance_m"].max()),
            }
        )
    summary["head_wind_vs_still"] = per_seed
    g, se = "gain_best_expected_legal_on_front_m", "gain_best_expected_legal_on_front_se_m"
    helps = [s[g] > 2 * s[se] for s in per_seed]
    hurts = [s[g] < -2 * s[se] for s in per_seed]
    summary["verdict_measure"] = "best expected legal distance on the head-wind front minus that on the still-air front"
    summary["verdict"] = (
        "a head wind helps (every seed)"
        if all(helps)
        else "a head wind costs distance (every seed)"
        if all(hurts)
        else "mixed or within noise"
    )
    summary["literature"] = "a moderate head wind lengthens a discus throw (qualitative; see wind.py)"

    # files: sweet spots CSV, figure, markdown, JSON
    with open(a.out / "sweet_spots.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(
            ["run", "seed", "flown_in", *NAMES, "distance_m", "f2_m", "f2_se_m", "expected_legal_m", "foul_fraction"]
        )
        for (label, seed, w), fr in cross.items():
            x = runs[(label, seed)]["front"]["X"][runs[(label, seed)]["sweet_row"]]
            vals = [*x, fr["distance_m"], fr["f2_m"], fr["f2_se_m"], fr["expected_legal_m"], fr["foul_fraction"]]
            wr.writerow([label, seed, w, *(f"{v:.6g}" for v in vals)])
    fronts = []
    for i, ((label, seed), r) in enumerate(runs.items()):
        fronts.append(
            {
                "label": f"{'still air' if label == 'still' else f'{a.head_wind:g} m/s head wind'} (seed {seed})",
                "front": r["front"],
                "sweet": r["sweet_row"],
                "color": f"C{i}",
            }
        )
    plot_fronts(
        a.out / "headwind.png",
        fronts,
        f"NSGA-II, pop {a.pop}, {a.generations} generations, n = {a.mc_samples}; "
        f"F2 re-estimated on n = {a.final_samples} fresh perturbations",
    )
    summary["command"] = command(__file__, argv)
    summary["machine"] = machine()
    summary["wall_time_s"] = time.perf_counter() - t_all
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    md = markdown(summary)
    write_markdown(a.out / "summary.md", md)
    print(md)
    for s in per_seed:
        print(
            f"seed {s['seed']}: head-wind sweet spot in head wind vs still-air sweet spot in still air: "
            f"expected legal {s['gain_expected_legal_m']:+.2f} ± {s['gain_expected_legal_se_m']:.2f} m, "
            f"nominal {s['gain_distance_m']:+.2f} m; re-optimizing for the head wind gains "
            f"{s['reoptimization_gain_in_head_wind_m']:+.2f} m over the still-air design in the head wind; "
            f"best expected legal on the fronts {s['gain_best_expected_legal_on_front_m']:+.2f} ± "
            f"{s['gain_best_expected_legal_on_front_se_m']:.2f} m, longest throw {s['gain_longest_throw_m']:+.2f} m"
        )
    print(f"wrote {a.out} ({summary['wall_time_s']:.0f} s)")
    return summary


if __name__ == "__main__":
    main()
