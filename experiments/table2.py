"""Table 2's sweet-spot design flown in this model: distance, landing point, sector, flight time, and
F2 (eq 18), mean perturbed distance and foul fraction on fresh Monte Carlo samples.

The seed (Seo & Takaoka 2014) reports for its sweet spot F1 = -78.82 m and F2 = 0.72 m in Table 2,
but "the standard deviation is 0.48 meters" in the text of section 5 and in the conclusions: the
paper is inconsistent, and neither number can be checked (the seed's n = 50 gives an F2 with a
sampling spread of 0.29 m, its Fig. 7). Here the design (``variables.SWEET_SPOT``, 14 variables in
Table 1 units, rows 3 and 5 read as yaw and roll after section 2.2) is flown once at the seed's
conditions (26 m/s from (1.0, 1.0, -1.6) m, sea-level air), then at n fresh perturbations
x + δ ⊙ h, δ uniform in [-1, 1]^14 and h the Table 1 MC half-widths, for two independent keys.
Per key:

    F2 = sqrt( Σ_i (FD_i - FD_c)^2 / (n - 1) )                                           (18)

(a perturbed throw that does not land counts as 0 m), the mean perturbed distance, the foul
fraction (outside the sector of eqs 19-20, or not landed) and the expected legal distance
E[FD_i · 1{in sector}] (a foul scores 0 m), all by the library's one evaluation path
(``discus_jax.robustness``: ``fly``, then ``robustness_stats``). Standard errors by its delta
method (``DeltaMethod``): sd/sqrt(n) for the means, sqrt(p (1 - p) / n) for the foul fraction, and
se(F2) = sqrt(n Var(d_i^2)) / (2 (n - 1) F2) with d_i = FD_i - FD_c.

Any other design can be flown the same way with ``--design FILE`` (a JSON object whose
``"design"`` maps the 14 variable names to Table 1 values, e.g. an optimization run's
``sweet_spot.json``): that is how a front's sweet spot gets its fresh-sample F2.

Usage::

    python experiments/table2.py [--n 4000] [--design FILE] [--quick] [--out DIR] [--tables]

writes ``table2.json``, its table ``summary.md`` and ``table2.png`` (histogram of the perturbed
distances) into ``experiments/results/table2/``; ``--tables`` writes ``summary.md`` again from the
stored ``table2.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

N_DEVICES = use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax  # noqa: E402
import numpy as np  # noqa: E402
from common import (  # noqa: E402
    TABLES_HELP,
    command,
    figures,
    machine,
    md_table,
    pct,
    pm,
    statistics,
    stored,
    table_line,
    write_markdown,
)

from discus_jax.batch import make_batch_simulator  # noqa: E402
from discus_jax.robustness import fly  # noqa: E402
from discus_jax.variables import NAMES, SWEET_SPOT, as_dict, validate_design  # noqa: E402

SEED = {"f1_m": -78.82, "distance_m": 78.82, "f2_table2_m": 0.72, "f2_text_m": 0.48, "n": 50, "f2_sd_n50_m": 0.29}


def fly_with_perturbations(x0, n: int, keys):
    """All library calls of this script. For each key: the nominal flight of ``x0: float[14]`` and
    its n perturbed throws (:func:`discus_jax.robustness.fly`, one batch of 1 + n throws per key),
    their statistics by :func:`discus_jax.robustness.robustness_stats` (eq 18 and its companions;
    :func:`common.statistics`).

    Returns ``(nominal, runs)``: ``nominal`` the nominal :class:`~discus_jax.flight.Flight`'s fields
    (distance, x, y, flight_time, landed, in_sector, g1), and per key a dict of ``throws`` (the
    per-throw :class:`~discus_jax.robustness.Throws`, index 0 nominal) and ``stats``
    (:func:`common.figures` of the :class:`~discus_jax.robustness.Robustness`).
    """
    sim = make_batch_simulator()  # the seed's conditions (variables.Conditions()), default aero model
    fl = sim(x0[None])
    fields = ("distance", "x", "y", "flight_time", "landed", "in_sector", "g1")
    nominal = {k: np.asarray(getattr(fl, k))[0] for k in fields}
    runs = []
    for key in keys:
        t = fly(x0[None], sim, key, n)
        runs.append({"throws": t, "stats": figures(statistics(t))})
    return nominal, runs


def markdown(summary: dict) -> str:
    """The figures of ``table2.json`` as markdown: the nominal throw, then the fresh estimates per key
    (the seed's values beside ours when the design is Table 2's)."""
    o, seed = summary["ours"], summary["seed"]
    fr = o["fresh"]
    t2 = str(summary.get("design_source", "")).startswith("Table 2")
    s = (lambda v: [v]) if t2 else (lambda v: [])
    nominal = [
        ["distance (eq 17) [m]", *s(f"{seed['distance_m']:.2f}"), f"{o['distance_m']:.2f}"],
        ["landing point X, Y [m]", *s("not given"), f"{o['landing_x_m']:.2f}, {o['landing_y_m']:.2f}"],
        [
            "sector (eq 19), margin g1 [m]",
            *s("inside"),
            f"{'inside' if o['in_sector'] else 'outside'}, {o['g1_m']:.2f}",
        ],
        ["flight time [s]", *s("not given"), f"{o['flight_time_s']:.3f}"],
    ]
    ng = "not given"
    fresh = [
        ["perturbations n", *s(str(seed["n"])), *(f"{f['n']:,}" for f in fr)],
        [
            "F2 (eq 18) [m]",
            *s(f"{seed['f2_table2_m']} (Table 2) / {seed['f2_text_m']} (text)"),
            *(pm(f["f2_m"], f["f2_se_m"], ".3f") for f in fr),
        ],
        ["mean perturbed distance [m]", *s(ng), *(pm(f["mean_distance_m"], f["mean_distance_se_m"]) for f in fr)],
        ["fouls", *s(ng), *(pct(f["foul_fraction"], f.get("foul_fraction_se")) for f in fr)],
        ["expected legal distance [m]", *s(ng), *(pm(f["expected_legal_m"], f["expected_legal_se_m"]) for f in fr)],
    ]
    conditions = str(summary["conditions"]).removeprefix("seed's: ")
    lines = [
        f"Design: {summary['design_source']}, flown at the seed's conditions: {conditions}.",
        "",
        *md_table(["nominal throw", *s("seed"), "ours"], nominal),
        "",
        *md_table(["fresh perturbations", *s("seed"), *(f"ours, key {f['seed']}" for f in fr)], fresh),
        "",
        "Perturbations uniform in ± Table 1's MC half-widths, all 14 variables; a throw that does not land "
        "counts as 0 m in F2, a foul (outside the sector or not landed) as 0 m in the expected legal distance; "
        f"± one standard error (delta method). The two keys' F2 differ by {o['f2_keys_difference_m']:+.3f} ± "
        f"{o['f2_keys_difference_se_m']:.3f} m.",
        "",
        table_line(summary, "python experiments/table2.py"),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "table2")
    p.add_argument("--n", type=int, default=4000, help="fresh MC perturbations per key (default 4000)")
    p.add_argument("--seeds", type=int, nargs=2, default=[1515, 2626], help="the two independent PRNG seeds")
    p.add_argument("--design", type=Path, default=None, help="JSON file with a 'design' object (default: Table 2)")
    p.add_argument("--quick", action="store_true", help="n = 200 (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "table2.json", "table2.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    if a.quick:
        a.n = 200
    if a.n < 2:
        p.error(f"--n = {a.n}: valid range is [2, inf) (eq 18 divides by n - 1)")
    t0 = time.perf_counter()
    x0, label = SWEET_SPOT.astype(float), "Table 2 of the seed (variables.SWEET_SPOT)"
    if a.design is not None:
        d = json.loads(a.design.read_text()).get("design", {})
        missing = [nm for nm in NAMES if nm not in d]
        if missing:
            p.error(f"--design {a.design}: 'design' lacks {', '.join(missing)}")
        x0, label = validate_design([float(d[nm]) for nm in NAMES]), str(a.design)
    nom, runs = fly_with_perturbations(x0, a.n, [jax.random.key(s) for s in a.seeds])
    stats = [r["stats"] for r in runs]
    f2s = np.array([s["f2_m"] for s in stats])
    ses = np.array([s["f2_se_m"] for s in stats])
    summary = {
        "design": as_dict(x0),
        "design_source": label,
        "design_note": "Table 1 rows 3/5 read as yaw/roll (section 2.2)",
        "conditions": "seed's: 26 m/s from (1.0, 1.0, -1.6) m, rho 1.225 kg/m^3, I_L = 0.5 I_T + m THK^2/12",
        "ours": {
            "distance_m": float(nom["distance"]),
            "landing_x_m": float(nom["x"]),
            "landing_y_m": float(nom["y"]),
            "flight_time_s": float(nom["flight_time"]),
            "landed": bool(nom["landed"]),
            "in_sector": bool(nom["in_sector"]),
            "g1_m": float(nom["g1"]),
            "fresh": [dict(seed=s, **st) for s, st in zip(a.seeds, stats)],
            "f2_keys_difference_m": float(f2s[0] - f2s[1]),
            "f2_keys_difference_se_m": float(np.hypot(*ses)),
        },
        "seed": SEED,
        "seed_inconsistency": "F2 of the sweet spot is 0.72 m in Table 2 but 0.48 m in the text (section 5, "
        "conclusions); the seed does not say which is right",
        "devices": N_DEVICES,
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t0,
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "table2.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    _plot(a.out / "table2.png", runs, stats, float(nom["distance"]), a.seeds)

    o = summary["ours"]
    print(f"design: {label}; in this model (the seed's Table 2 numbers in brackets)")
    print(f"  distance        {o['distance_m']:7.2f} m   [seed 78.82 m]")
    print(f"  landing point   X {o['landing_x_m']:.2f} m, Y {o['landing_y_m']:.2f} m  [seed: not given]")
    print(f"  in sector       {o['in_sector']} (g1 {o['g1_m']:.2f} m)   flight time {o['flight_time_s']:.3f} s")
    for s, st in zip(a.seeds, stats):
        print(
            f"  key {s}: n {st['n']}: F2 {st['f2_m']:.3f} ± {st['f2_se_m']:.3f} m [seed 0.72 m Table 2 / 0.48 m text], "
            f"mean perturbed {st['mean_distance_m']:.2f} ± {st['mean_distance_se_m']:.2f} m, "
            f"fouls {st['foul_fraction']:.1%} ± {st['foul_fraction_se']:.1%}, "
            f"expected legal {st['expected_legal_m']:.2f} ± {st['expected_legal_se_m']:.2f} m"
        )
    print(f"  the two keys' F2 differ by {o['f2_keys_difference_m']:+.3f} m (se {o['f2_keys_difference_se_m']:.3f} m)")
    print("  note: the seed is inconsistent about this design's F2 (0.72 m in Table 2, 0.48 m in its text)")
    print(f"wrote {a.out} ({summary['wall_time_s']:.1f} s)")
    return summary


def _plot(path, runs, stats, d0, seeds):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for r, st, s, c in zip(runs, stats, seeds, ("C0", "C1")):
        t = r["throws"]
        fd = t.distance[0, 1:]  # 0 m where not landed
        ins = t.landed[0, 1:] & (t.g1[0, 1:] > 0)
        ax.hist(fd[ins], bins=40, histtype="step", color=c, label=f"key {s}: in sector, F2 {st['f2_m']:.2f} m")
        if (~ins).any():
            ax.hist(fd[~ins], bins=40, histtype="stepfilled", alpha=0.3, color=c, label=f"key {s}: fouls")
    ax.axvline(d0, color="k", lw=1.2, label=f"nominal {d0:.2f} m (ours)")
    ax.axvline(SEED["distance_m"], color="r", ls="--", lw=1.2, label="seed Table 2: 78.82 m")
    ax.set_xlabel("distance of a perturbed throw [m]")
    ax.set_ylabel("throws")
    ax.set_title(f"n = {stats[0]['n']} fresh perturbations (all 14 variables) per key")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
