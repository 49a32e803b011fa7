"""The seed's numbers beside ours: one table gathered from the studies' stored results.

Reads the stored JSON of ``table2.py``, ``fig4_fig9_coefficients.py``, ``f2_sampling.py`` and
``paper_seeds.py`` under ``experiments/results/`` (computes nothing) and writes
``experiments/results/summary.md``, which the repository's README and ``experiments/README.md``
include. Each row names the script whose own table (with its command and machine) holds the figure.

Usage::

    python experiments/summary.py [--results DIR] [--tables]

(``--tables`` is accepted for symmetry with the studies: this script only ever writes the table.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from common import TABLES_HELP, md_table, pct, pm, stored, write_markdown

HERE = Path(__file__).resolve().parent
#: The seed's Fig. 8 (its section 5): the longest throw and its F2, the robust end, the sweet spot [m].
SEED_FIG8 = {"longest": "79.0 (F2 1.3)", "most_robust": "45.3", "sweet": "78.8, F2 0.48 (text) / 0.72 (Table 2)"}


def _seed0(runs: list[dict], algorithm: str) -> dict:
    return next(r for r in runs if r["algorithm"] == algorithm and r["seed"] == 0)


def markdown(results: Path) -> str:
    """The table from the stored results under ``results``."""
    t2 = stored(results / "table2" / "table2.json", "table2.py")
    f4 = stored(results / "fig4_fig9_coefficients" / "summary.json", "fig4_fig9_coefficients.py")
    f7 = stored(results / "f2_sampling.json", "f2_sampling.py")
    f8 = stored(results / "paper_seeds" / "summary.json", "paper_seeds.py")
    o, seed = t2["ours"], t2["seed"]
    keys = o["fresh"]
    rows = [
        [
            "Table 2's design: distance [m]",
            f"{seed['distance_m']:.2f}",
            f"{o['distance_m']:.2f} ({'in' if o['in_sector'] else 'outside'} the sector, lands at X "
            f"{o['landing_x_m']:.2f}, Y {o['landing_y_m']:.2f} after {o['flight_time_s']:.2f} s)",
            "`experiments/table2.py`",
        ],
        [
            "Table 2's design: F2 (eq 18) [m]",
            f"{seed['f2_table2_m']} (Table 2) / {seed['f2_text_m']} (text), n = {seed['n']}",
            " and ".join(pm(k["f2_m"], k["f2_se_m"], ".3f") for k in keys) + f" (two keys, n = {keys[0]['n']:,} each)",
            "`experiments/table2.py`",
        ],
    ]
    a25, s4 = f4["ours"]["anchor_reference_25deg"], f4["seed"]["anchor_fine_mesh"]
    st = f4["ours"]["stall"]
    method = {"smooth": "shepard"}.get(f4.get("method", "smooth"), f4.get("method"))  # "smooth": its older name

    def node(name):
        return st[name].get("node_deg", st[name].get("smooth_node_deg"))

    rows += [
        [
            "Fig. 4: CD, CL, CM at 25°",
            f"({s4['cd']}, {s4['cl']}, {s4['cm']}), fine mesh",
            f"({a25['cd']:.3f}, {a25['cl']:.3f}, {a25['cm']:.3f}) (the model table is anchored there)",
            "`experiments/fig4_fig9_coefficients.py`",
        ],
        [
            "Fig. 9: stall angle of the sweet-spot geometry [deg]",
            f"{f4['seed']['stall_deg']['sweet_spot']:g}",
            f"{st['sweet_spot']['spline_deg']:.2f} (`spline`), {node('sweet_spot'):.1f} (`{method}`: a table node)",
            "`experiments/fig4_fig9_coefficients.py`",
        ],
        [
            "Fig. 9: stall angle of the minimum / maximum geometry [deg]",
            f"{f4['seed']['stall_deg']['minimum']} / {f4['seed']['stall_deg']['maximum']}",
            f"{st['minimum']['spline_deg']:.2f} / {st['maximum']['spline_deg']:.2f} (`spline`)",
            "`experiments/fig4_fig9_coefficients.py`",
        ],
    ]
    sd = {(r["sampler"], r["n"]): r["sd_f2_m"] for r in f7["results"]}
    sp = f7["seed_paper"]
    match = (f7.get("samples_to_match") or {}).get("samplers", {})
    rows.append(
        [
            f"Fig. 7: sd of F2 over {f7['trials']} estimates, n = 50 / 10,000, plain MC [m]",
            f"{sp['sd_n50_m']} / {sp['sd_n10000_m']}",
            f"{sd.get(('mc', 50), float('nan')):.3f} / {sd.get(('mc', 10000), float('nan')):.4f} (a "
            f"{f7['candidate']['distance_m']:.2f} m candidate)",
            "`experiments/f2_sampling.py`",
        ]
    )
    if match:
        rows.append(
            [
                "Fig. 7: samples to match plain MC at n = 10,000",
                "not studied",
                "; ".join(
                    f"{smp} {v['n_to_match_fit']:,.0f}-{v['n_to_match_fit_delta_se_target']:,.0f}"
                    for smp, v in match.items()
                    if smp != "mc"
                )
                + " (power-law fit to the measured sd and to the delta-method SE)",
                "`experiments/f2_sampling.py`",
            ]
        )
    runs = f8["runs"]
    n0, a0 = _seed0(runs, "nsga2"), _seed0(runs, "arga")
    both = ((n0, "NSGA-II"), (a0, "ARGA"))
    rows += [
        [
            "Fig. 8: longest throw on the front [m]",
            SEED_FIG8["longest"],
            "; ".join(
                f"{lab} {r['longest_m']:.2f} (fresh F2 {r['longest_f2_m']:.2f}, fouls {pct(r['longest_fouls'])})"
                for r, lab in both
            ),
            "`experiments/paper_seeds.py`",
        ],
        [
            "Fig. 8: most robust end of the front [m]",
            SEED_FIG8["most_robust"],
            "; ".join(f"{lab} {r['most_robust_m']:.2f} (fresh F2 {r['most_robust_f2_m']:.3f})" for r, lab in both),
            "`experiments/paper_seeds.py`",
        ],
        [
            "Fig. 8: sweet spot [m]",
            SEED_FIG8["sweet"],
            "; ".join(
                f"{lab} {r['sweet_m']:.2f}, fresh F2 {pm(r['sweet_f2_m'], r['sweet_f2_se_m'], '.3f')}, fouls "
                f"{pct(r['sweet_fouls'])}"
                for r, lab in both
            ),
            "`experiments/paper_seeds.py`",
        ],
        [
            f"Fig. 8 over seeds: fresh hypervolume (reference {f8['hv_ref'][0]:g} m, {f8['hv_ref'][1]:g} m)",
            "not reported",
            "; ".join(
                f"{lab} {v['hv_fresh_range'][0]:.2f}-{v['hv_fresh_range'][1]:.2f} (median {v['hv_fresh_median']:.2f}, "
                f"{v['seeds']} seeds)"
                for a, v in f8["per_algorithm"].items()
                for lab in [{"nsga2": "NSGA-II", "arga": "ARGA"}.get(a, a)]
            ),
            "`experiments/paper_seeds.py`",
        ],
    ]
    scale = f8["scale"]
    lines = [
        *md_table(["result", "seed", "ours", "script"], rows, "llll"),
        "",
        f"Fig. 8 rows: seed 0 of each optimizer at the seed's scale (population {scale['pop']}, "
        f"{scale['generations']} generations, n = {scale['mc_samples']}), F2 and fouls re-estimated on "
        f"{scale['final_samples']:,} fresh perturbations per front member; ± one standard error.",
        "",
        "`python experiments/summary.py` gathers the stored results of the scripts in the last column; each "
        "script's own table names the command and the machine that made its figures.",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--results", type=Path, default=HERE / "results", help="the studies' results folder")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    print(f"wrote {write_markdown(a.results / 'summary.md', markdown(a.results))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
