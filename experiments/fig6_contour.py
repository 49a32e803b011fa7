"""The seed's Fig. 6: a contour map of the flight distance over two design variables around a
candidate, the Monte Carlo region and the sampled points, and the F2 (eq 18) they give.

Seo & Takaoka (2014, section 4.1, Fig. 6) explain robustness with a sketch: the local longest
distance FD_candidate (×) on a contour map over two design variables, the region of human or
manufacturing error around it and the perturbed throws FD_i in it; F2 is the standard deviation
of FD_i about FD_candidate,

    F2 = sqrt( sum_i (FD_i - FD_candidate)^2 / (n - 1) )                               (18)

with n = 50 uniform samples in the Table 1 MC ranges (section 4.4). Here the map is computed:
the Table 2 sweet spot (the seed's F1 = -78.82 m, F2 = 0.72 m in Table 2, 0.48 m in the text)
with two variables (default gamma and pitch) swept over ± `--span` MC half-widths (the other 12
at Table 2's values), one batched call of `make_batch_simulator`. Throws outside the sector
(g1 <= 0, eq 19) are hatched. The MC region is the Table 1 box ± MC half-widths of the two
variables (the seed draws a circle; its samples are uniform per variable, i.e. a box). Two sets
of n samples are drawn: perturbing the two mapped variables only (black dots: they lie on the
map) and all 14 variables, as the optimizer does (open circles: their projection; the other 12
variables also move, so their distances are not the map's). F2 of each set, and of a fresh
n = 10,000 set for all 14 (the converged value), via the library's evaluation path
(`robustness.fly` / `robustness.evaluate`, eq 18; a perturbed throw that does not land counts as
0 m). The grid's best in-sector point is marked too: the Table 2 design is not a local optimum of
this model over these two variables.

Usage::

    python experiments/fig6_contour.py [--vars gamma pitch] [--quick] [--out DIR] [--tables]

writes ``fig6_contour.png``, ``grid.csv``, ``mc_points.csv``, ``summary.json`` and its table
``summary.md`` into ``experiments/results/fig6_contour/`` (or DIR); ``--tables`` writes
``summary.md`` again from the stored ``summary.json``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import time
from pathlib import Path
from typing import ClassVar

from discus_jax.sharding import use_cpu_devices

N_DEVICES = use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import TABLES_HELP, command, machine, md_table, pct, statistics, stored, table_line, write_markdown  # noqa: E402

from discus_jax.batch import make_batch_simulator  # noqa: E402
from discus_jax.robustness import evaluate, fly  # noqa: E402
from discus_jax.samplers import MonteCarlo, perturbations, perturbed_designs  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, NAMES, SWEET_SPOT, VARIABLES, index  # noqa: E402

SEED = {"f1_m": -78.82, "f2_table2_m": 0.72, "f2_text_m": 0.48, "n": 50}


@dataclasses.dataclass(frozen=True)
class OnlyVariables:
    """A perturbation sampler that moves only the variables of ``mask``: the seed's uniform draws
    (:class:`~discus_jax.samplers.MonteCarlo`) there, δ = 0 (u = 1/2) for the others."""

    mask: tuple[bool, ...]
    name: ClassVar[str] = "mc-masked"

    def unit(self, key, m: int, n: int, dtype):
        u = MonteCarlo().unit(key, m, n, dtype)
        return jnp.where(jnp.asarray(self.mask), u, jnp.asarray(0.5, dtype))


def perturbed(x0, key, n: int, sampler, dtype) -> np.ndarray:
    """The n perturbed designs ``float[n, 14]`` that :func:`discus_jax.robustness.fly` flies for
    ``x0`` with this key, sampler and precision (for the map's points)."""
    delta = np.asarray(perturbations(key, 1, n, sampler, dtype=dtype), float)
    return perturbed_designs(x0[None], delta, np)[0, 1:]


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown (the seed's beside ours)."""
    o, seed = summary["ours"], summary["seed"]
    (va, vb), (ua, ub) = summary["vars"], summary["units"]
    best = o["grid_best_in_sector"]
    n, nc = o["n"], o["n_converged"]
    seed_f2 = f"{seed['f2_table2_m']} (Table 2) / {seed['f2_text_m']} (text)"
    rows = [
        ["distance of Table 2's design [m]", f"{o['distance_table2_m']:.2f}", f"{-seed['f1_m']:.2f}"],
        [f"F2, n = {n}, all 14 variables perturbed [m]", f"{o['f2_all14_m']:.3f}", seed_f2 + f", n = {seed['n']}"],
        [f"F2, n = {n}, {va} and {vb} only [m]", f"{o['f2_two_vars_m']:.3f}", "not given"],
        [f"F2, n = {nc:,}, all 14 (converged) [m]", f"{o['f2_all14_converged_m']:.3f}", "not given"],
        [f"fouls, n = {nc:,}", pct(o["foul_fraction_converged"]), "not given"],
        [
            f"grid's longest in-sector throw: {va} [{ua}], {vb} [{ub}], distance [m]",
            f"{best['x'][0]:.2f}, {best['x'][1]:.2f}, {best['distance_m']:.2f}",
            "not given",
        ],
        [f"its F2, n = {nc:,}, all 14 [m]", f"{o['grid_best_f2_all14_converged_m']:.3f}", "not given"],
    ]
    span = summary["span_mc_half_widths"]
    lines = [
        f"The map: {va} × {vb} over ± {span:g} MC half-widths ({summary['mc_half_widths'][0]:g} {ua}, "
        f"{summary['mc_half_widths'][1]:g} {ub}) around Table 2's design, a {summary['grid']} × {summary['grid']} "
        f"grid; {pct(o['grid_in_sector_fraction'])} of it lands in the sector.",
        "",
        *md_table(["", "ours", "seed"], rows),
        "",
        table_line(summary, "python experiments/fig6_contour.py"),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "fig6_contour")
    p.add_argument("--vars", nargs=2, default=["gamma", "pitch"], choices=NAMES, metavar="NAME")
    p.add_argument("--span", type=float, default=3.0, help="half-width of the map in MC half-widths (default 3)")
    p.add_argument("--grid", type=int, default=81, help="grid points per axis (default 81)")
    p.add_argument("--n", type=int, default=50, help="MC samples drawn on the map (seed: 50)")
    p.add_argument("--n-converged", type=int, default=10_000, help="fresh samples for the converged F2")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="grid 15, n 20, converged n 500 (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "fig6_contour.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    if a.vars[0] == a.vars[1]:
        p.error(f"--vars = {a.vars}: two different variables needed")
    if a.quick:
        a.grid, a.n, a.n_converged = 15, 20, 500
    if a.grid < 3 or a.n < 2 or a.n_converged < 2 or not a.span > 0:
        p.error("--grid >= 3, --n >= 2, --n-converged >= 2 and --span > 0 needed")
    t0 = time.perf_counter()
    sim = make_batch_simulator()  # float32, the optimizer's precision
    x0 = SWEET_SPOT.astype(float)
    ia, ib = index(a.vars[0]), index(a.vars[1])
    half = MC_HALF_WIDTH.astype(float)
    axes = []
    for i in (ia, ib):
        lo = max(GA_LOW[i], x0[i] - a.span * half[i])
        hi = min(GA_HIGH[i], x0[i] + a.span * half[i])
        axes.append(np.linspace(lo, hi, a.grid))
    A, B = np.meshgrid(axes[0], axes[1], indexing="xy")  # [grid_b, grid_a]
    Xg = np.tile(x0, (A.size, 1))
    Xg[:, ia] = A.ravel()
    Xg[:, ib] = B.ravel()
    key = jax.random.key(a.seed)
    k2, k14, kc, kb = jax.random.split(key, 4)

    # the map: one batched call over the grid
    fl = sim(Xg)
    dist, landed, ins = (np.asarray(v) for v in (fl.distance, fl.landed, fl.in_sector))
    dist = dist.astype(float)
    D = dist.reshape(A.shape)
    S = ins.reshape(A.shape)
    ok = np.where(ins, dist, -np.inf)
    k = int(np.argmax(ok))
    best = {"x": [float(Xg[k, ia]), float(Xg[k, ib])], "distance_m": float(dist[k])}
    # Table 2's design and its three perturbation sets (discus_jax.robustness: fly / evaluate)
    only2 = OnlyVariables(tuple(bool(i in (ia, ib)) for i in range(len(NAMES))))
    t2 = fly(x0[None], sim, k2, a.n, sampler=only2)
    t14 = fly(x0[None], sim, k14, a.n)
    rob2, rob14 = statistics(t2), statistics(t14)
    robc = evaluate(x0[None], sim, kc, a.n_converged)
    f2_2, f2_14, f2_conv = float(rob2.f2[0]), float(rob14.f2[0]), float(robc.f2[0])
    nominal = float(rob14.distance[0])
    P2, P14 = perturbed(x0, k2, a.n, only2, sim.dtype), perturbed(x0, k14, a.n, MonteCarlo(), sim.dtype)
    dist2, ins2 = t2.distance[0, 1:], t2.landed[0, 1:] & (t2.g1[0, 1:] > 0)
    dist14, ins14 = t14.distance[0, 1:], t14.landed[0, 1:] & (t14.g1[0, 1:] > 0)
    # the grid's best point on fresh samples
    xb = x0.copy()
    xb[ia], xb[ib] = best["x"]
    f2_best = float(evaluate(xb[None], sim, kb, a.n_converged).f2[0])

    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "grid.csv", "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow([a.vars[0], a.vars[1], "distance_m", "landed", "in_sector"])
        for row, dd, ll, ss in zip(Xg, dist, landed, ins):
            wr.writerow([f"{row[ia]:.6g}", f"{row[ib]:.6g}", f"{dd:.4f}", int(ll), int(ss)])
    with open(a.out / "mc_points.csv", "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["set", *NAMES, "distance_m", "in_sector"])
        for name, P, dd, ss in (("two_vars", P2, dist2, ins2), ("all_14", P14, dist14, ins14)):
            for row, di, si in zip(P, dd, ss):
                wr.writerow([name, *(f"{v:.6g}" for v in row), f"{di:.4f}", int(si)])
    summary = {
        "seed": SEED,
        "center": "Table 2 sweet spot (variables.SWEET_SPOT)",
        "vars": a.vars,
        "units": [VARIABLES[ia].unit, VARIABLES[ib].unit],
        "mc_half_widths": [float(half[ia]), float(half[ib])],
        "grid": a.grid,
        "span_mc_half_widths": a.span,
        "ours": {
            "distance_table2_m": nominal,
            "f2_two_vars_m": f2_2,
            "f2_all14_m": f2_14,
            "n": a.n,
            "f2_all14_converged_m": f2_conv,
            "n_converged": a.n_converged,
            "foul_fraction_converged": float(robc.foul_fraction[0]),
            "grid_best_in_sector": best,
            "grid_best_f2_all14_converged_m": f2_best,
            "grid_in_sector_fraction": float(ins.mean()),
        },
        "devices": N_DEVICES,
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t0,
    }
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    _plot(a.out / "fig6_contour.png", a, A, B, D, S, x0, ia, ib, half, P2, P14, best, summary["ours"])

    u = summary["units"]
    o = summary["ours"]
    print(f"Fig. 6 around Table 2's design over {a.vars[0]} [{u[0]}] and {a.vars[1]} [{u[1]}]:      ours      seed")
    print(f"  distance at Table 2's design            {nominal:8.2f} m   {-SEED['f1_m']:.2f} m")
    print(
        f"  F2, n = {a.n}, all 14 perturbed           {f2_14:8.3f} m   "
        f"{SEED['f2_table2_m']} m (Table 2) / {SEED['f2_text_m']} m (text)"
    )
    print(f"  F2, n = {a.n}, {a.vars[0]} and {a.vars[1]} only     {f2_2:8.3f} m")
    print(
        f"  F2, n = {a.n_converged}, all 14 (converged)      {f2_conv:8.3f} m   (fouls {o['foul_fraction_converged']:.1%})"
    )
    print(
        f"  grid best in sector: {a.vars[0]} {best['x'][0]:.2f}, {a.vars[1]} {best['x'][1]:.2f} -> "
        f"{best['distance_m']:.2f} m, F2 (n = {a.n_converged}) {f2_best:.3f} m"
    )
    print(f"wrote {a.out} ({summary['wall_time_s']:.1f} s)")
    return summary


def _plot(path, a, A, B, D, S, x0, ia, ib, half, P2, P14, best, ours):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(8.6, 6.6))
    Dm = np.where(np.isfinite(D), D, np.nan)
    lo = np.nanpercentile(Dm, 2)
    levels = np.linspace(lo, np.nanmax(Dm), 21)
    cs = ax.contourf(A, B, np.clip(Dm, lo, None), levels=levels, cmap="viridis")
    ax.contour(A, B, Dm, levels=levels[::4], colors="k", linewidths=0.4, alpha=0.5)
    fig.colorbar(cs, ax=ax, label="distance [m]")
    if (~S).any():
        ax.contourf(A, B, (~S).astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"])
        ax.contour(A, B, S.astype(float), levels=[0.5], colors="r", linewidths=1.0)
    ax.add_patch(
        Rectangle(
            (x0[ia] - half[ia], x0[ib] - half[ib]), 2 * half[ia], 2 * half[ib], fill=False, ec="w", lw=1.8, ls="--"
        )
    )
    ax.plot(P14[:, ia], P14[:, ib], "o", mfc="none", mec="w", ms=5, label=f"MC, all 14 varied (n = {a.n})")
    ax.plot(P2[:, ia], P2[:, ib], "k.", ms=6, label=f"MC, {a.vars[0]} and {a.vars[1]} varied (n = {a.n})")
    ax.plot(x0[ia], x0[ib], "wX", ms=13, mec="k", label=f"Table 2 design: {ours['distance_table2_m']:.2f} m")
    ax.plot(*best["x"], "r*", ms=14, mec="k", label=f"grid best in sector: {best['distance_m']:.2f} m")
    v = [VARIABLES[ia], VARIABLES[ib]]
    ax.set_xlabel(f"{v[0].name} ({v[0].symbol}) [{v[0].unit}]")
    ax.set_ylabel(f"{v[1].name} ({v[1].symbol}) [{v[1].unit}]")
    ax.legend(fontsize=7.5, loc="lower left", framealpha=0.85)
    ax.set_title(
        f"Fig. 6: F2 (eq 18) = {ours['f2_all14_m']:.2f} m (all 14, n = {a.n}), {ours['f2_two_vars_m']:.2f} m "
        f"(2 vars); converged {ours['f2_all14_converged_m']:.2f} m\nseed Table 2: 78.82 m, F2 0.72 m; "
        "white box: ± MC half-widths; hatched, red line: outside the sector",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
