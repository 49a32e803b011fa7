"""Wind study of the sweet spot: distance, F2 (eq 18) and expected legal distance for head, tail
and cross winds from -10 to +10 m/s.

The seed has no wind. The literature reports that a moderate head wind lengthens a discus throw
and a strong one shortens it (Taylor 1932; wind-tunnel work in "Why? The Science of Athletics";
Spathopoulos), and Seo (JSME Symposium on Sports Engineering 2014) that the optimal discus size
changes little between tail and head wind (see ``../shared/references.md``).

For each constant wind (inertial frame; head wind u_h > 0 means wind = (-u_h, 0, 0), tail wind
u_h < 0; cross wind = (0, v, 0), +Y to the thrower's right), the Table 2 design is flown once
(nominal) and at the same n perturbations (uniform in ± the Table 1 MC half-widths; one set of
δ for every wind, so the curves differ by the wind only). Reported:

- distance of the nominal throw (eq 17) and whether it lands in the sector (eq 19);
- F2 (eq 18) about the nominal distance, via `robustness.evaluate` (the library's evaluation path);
- expected legal distance E[FD_i 1{in sector}] over the perturbed throws (a foul scores 0 m), and
  the foul fraction.

For head and tail winds the release angles are also re-tuned: the longest in-sector throw over a
grid of gamma × pitch (± `--retune-span` degrees around Table 2's values, the other 12 variables at
Table 2's) at each wind, since the literature's claim is about a thrower who adapts the release.
This is a grid search over two variables, not the full re-optimization of the issue (not done).

Usage::

    python experiments/wind.py [--n 1000] [--quick] [--out DIR] [--tables]

writes ``wind.png``, ``wind.csv``, ``summary.json`` and its table ``summary.md`` into
``experiments/results/wind/``; ``--tables`` writes ``summary.md`` again from the stored ``summary.json``.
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
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import (  # noqa: E402
    SHEPARD_DEFAULT,
    TABLES_HELP,
    command,
    earlier,
    figures,
    machine,
    md_table,
    num,
    pct,
    stored,
    table_line,
    write_markdown,
)

from discus_jax.batch import XLA, BatchSimulator  # noqa: E402
from discus_jax.defaults import BATCH_DTYPE  # noqa: E402
from discus_jax.robustness import evaluate  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, SWEET_SPOT, Conditions, index  # noqa: E402


class WindSimulator:
    """Batch simulators ``sim(X: float[B, 14]) -> Flight`` at any wind, from one jitted program.

    The wind is a traced argument (the other conditions are the seed's defaults) and every batch is
    padded to ``size`` rows (copies of row 0, trimmed from the result), so all calls reuse one
    compilation; :meth:`at` gives the simulator of one wind (what
    :func:`discus_jax.robustness.evaluate` flies). XLA's sharded driver
    (:func:`discus_jax.sharding.sharded_simulate`) over all devices.
    """

    def __init__(self, size: int):
        from discus_jax.aero import default_model
        from discus_jax.sharding import batch_mesh, sharded_simulate

        self.size = int(size)
        self.dtype = np.dtype(BATCH_DTYPE)
        mesh, aero = batch_mesh(), default_model()
        self._run = jax.jit(
            lambda x, wind: sharded_simulate(x, Conditions(wind=wind), aero, mesh=mesh)._replace(trajectory=None)
        )

    def __call__(self, X, wind):
        X = np.asarray(X, self.dtype)
        b = X.shape[0]
        if b > self.size:
            raise ValueError(f"batch of {b} designs > size {self.size}")
        Xp = np.concatenate([X, np.repeat(X[:1], self.size - b, axis=0)])
        fl = self._run(jnp.asarray(Xp), jnp.asarray(wind, self.dtype))
        return jax.tree_util.tree_map(lambda v: np.asarray(v)[:b], fl)

    def at(self, wind) -> BatchSimulator:
        """The batch simulator ``X -> Flight`` at one ``wind`` [m/s]."""
        return BatchSimulator(lambda X: self(X, wind), backend=XLA(), dtype=self.dtype)


def wind_stats(fly, x0, key, n: int, wind):
    """Nominal distance, in-sector flag, F2, expected legal distance and foul fraction at one wind:
    :func:`discus_jax.robustness.evaluate` on the n perturbations of ``key`` (the same at every wind)."""
    s = figures(evaluate(x0[None], fly.at(wind), key, n))
    return {k: s[k] for k in ("distance_m", "in_sector", "g1_m", "f2_m", "expected_legal_m", "foul_fraction")}


def retune_grid(x0, span: float, step: float):
    """Designs `float[G, 14]`: Table 2's with gamma and pitch on a grid of ± `span` deg (GA box)."""
    ig, ip = index("gamma"), index("pitch")
    axes = []
    for i in (ig, ip):
        v = np.arange(x0[i] - span, x0[i] + span + step / 2, step)
        axes.append(v[(v >= GA_LOW[i]) & (v <= GA_HIGH[i])])
    G, P = np.meshgrid(*axes, indexing="ij")
    X = np.tile(x0, (G.size, 1))
    X[:, ig], X[:, ip] = G.ravel(), P.ravel()
    return X


def retuned(fly, X, wind):
    """Longest in-sector throw over the designs `X` at `wind`: `(distance, gamma, pitch)`."""
    fl = fly(X, wind)
    score = np.where(fl.in_sector, fl.distance.astype(float), -np.inf)
    k = int(np.argmax(score))
    return float(score[k]), float(X[k, index("gamma")]), float(X[k, index("pitch")])


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: one row per wind speed, head/tail and cross wind
    side by side, the re-tuned release beside the head/tail wind's."""
    by = {(r["kind"], r["speed_m_s"]): r for r in summary["rows"]}
    speeds = sorted({r["speed_m_s"] for r in summary["rows"]}, reverse=True)
    rows = []
    for u in speeds:
        h, c = by.get(("head", u)), by.get(("cross", u))
        cells = [f"{u:+g}" if u else "0 (calm)"]
        for r in (h, c):
            if r is None:
                cells += ["–"] * 4
                continue
            d = num(r["distance_m"]) + ("" if r["in_sector"] else " (foul)")
            cells += [d, num(r["f2_m"]), num(r["expected_legal_m"]), pct(r["foul_fraction"])]
        if h is not None and "retuned_distance_m" in h:
            cells.append(
                f"{h['retuned_distance_m']:.2f} ({h['retuned_gamma_deg']:.1f}°, {h['retuned_pitch_deg']:.1f}°)"
            )
        else:
            cells.append("–")
        rows.append(cells)
    g, b, br = summary["retune_grid"], summary["best_head_wind"], summary["best_head_wind_retuned"]
    lines = [
        f"Table 2's design in constant winds, n = {summary['n']:,} perturbations (the same set at every wind); head "
        "wind u > 0 blows against the throw (wind = (−u, 0, 0) m/s), u < 0 is a tail wind; cross wind v: wind = "
        f"(0, v, 0) m/s, v > 0 towards the thrower's right. Re-tuned: the longest in-sector throw over gamma × pitch "
        f"± {g['span_deg']:g}° around Table 2's in {g['step_deg']:g}° steps ({g['designs']} designs), the other 12 "
        "variables at Table 2's.",
        "",
        *md_table(
            [
                "u (head/tail) or v (cross) [m/s]",
                "head/tail: distance [m]",
                "F2 [m]",
                "expected legal distance [m]",
                "fouls",
                "cross: distance [m]",
                "F2 [m]",
                "expected legal distance [m]",
                "fouls",
                "head/tail, re-tuned: distance [m] (gamma, pitch)",
            ],
            rows,
        ),  # fmt: skip
        "",
        f"Longest throw with Table 2's release: {b['distance_m']:.2f} m at u = {b['speed_m_s']:+g} m/s; re-tuned: "
        f"{br['retuned_distance_m']:.2f} m at u = {br['speed_m_s']:+g} m/s.",
        "",
        table_line(summary, "python experiments/wind.py", earlier(summary, SHEPARD_DEFAULT)),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "wind")
    p.add_argument("--n", type=int, default=1000, help="MC perturbations per wind (default 1000)")
    p.add_argument("--max-wind", type=float, default=10.0, help="largest wind speed [m/s] (default 10)")
    p.add_argument("--step", type=float, default=1.0, help="wind speed step [m/s] (default 1)")
    p.add_argument("--retune-span", type=float, default=12.0, help="gamma/pitch re-tuning half-range [deg]")
    p.add_argument("--retune-step", type=float, default=1.0, help="gamma/pitch re-tuning grid step [deg]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="n 30, wind step 5 m/s, re-tuning step 4 deg (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "wind.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    if a.quick:
        a.n, a.step, a.retune_step = 30, 5.0, 4.0
    if a.n < 2 or not a.step > 0 or not a.max_wind > 0:
        p.error("--n >= 2, --step > 0 and --max-wind > 0 needed")
    t0 = time.perf_counter()
    x0 = SWEET_SPOT.astype(float)
    key = jax.random.key(a.seed)  # the same n perturbations at every wind
    speeds = np.round(np.arange(-a.max_wind, a.max_wind + a.step / 2, a.step), 6)
    Xr = retune_grid(x0, a.retune_span, a.retune_step)
    fly = WindSimulator(max(1 + a.n, len(Xr)))
    rows = []
    for kind in ("head", "cross"):
        for u in speeds:
            wind = (-u, 0.0, 0.0) if kind == "head" else (0.0, u, 0.0)
            r = {"kind": kind, "speed_m_s": float(u), "wind": list(wind), **wind_stats(fly, x0, key, a.n, wind)}
            if kind == "head":
                r["retuned_distance_m"], r["retuned_gamma_deg"], r["retuned_pitch_deg"] = retuned(fly, Xr, wind)
            rows.append(r)

    a.out.mkdir(parents=True, exist_ok=True)
    cols = ["kind", "speed_m_s", "distance_m", "in_sector", "f2_m", "expected_legal_m", "foul_fraction"]
    cols += ["retuned_distance_m", "retuned_gamma_deg", "retuned_pitch_deg"]
    with open(a.out / "wind.csv", "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(cols)
        for r in rows:
            vals = [r.get(c, "") for c in cols]
            wr.writerow([v if isinstance(v, str) else f"{float(v):.6g}" for v in vals])
    calm = next(r for r in rows if r["kind"] == "head" and r["speed_m_s"] == 0.0)
    head = [r for r in rows if r["kind"] == "head"]
    best_head = max(head, key=lambda r: r["distance_m"] if np.isfinite(r["distance_m"]) else -1)
    best_retuned = max(head, key=lambda r: r["retuned_distance_m"])
    summary = {
        "design": "Table 2 sweet spot (variables.SWEET_SPOT)",
        "convention": "head wind u > 0: wind = (-u, 0, 0) m/s; cross wind v: wind = (0, v, 0) m/s",
        "n": a.n,
        "rows": rows,
        "calm": calm,
        "best_head_wind": {"speed_m_s": best_head["speed_m_s"], "distance_m": best_head["distance_m"]},
        "best_head_wind_retuned": {
            k: best_retuned[k] for k in ("speed_m_s", "retuned_distance_m", "retuned_gamma_deg", "retuned_pitch_deg")
        },
        "retune_grid": {"span_deg": a.retune_span, "step_deg": a.retune_step, "designs": int(len(Xr))},
        "literature": "moderate head wind lengthens a discus throw, a strong one shortens it (qualitative)",
        "devices": N_DEVICES,
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t0,
    }
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    _plot(a.out / "wind.png", rows, a.n)

    print(f"Wind study of Table 2's design (n = {a.n} perturbations per wind; seed: no wind)")
    print("  kind   speed   distance   F2     E[legal]  fouls   re-tuned: distance  gamma  pitch")
    for r in rows:
        extra = ""
        if "retuned_distance_m" in r:
            extra = f"   {r['retuned_distance_m']:7.2f}  {r['retuned_gamma_deg']:5.1f}  {r['retuned_pitch_deg']:5.1f}"
        print(
            f"  {r['kind']:<5} {r['speed_m_s']:+6.1f}  {r['distance_m']:7.2f}  {r['f2_m']:6.3f}  "
            f"{r['expected_legal_m']:7.2f}  {r['foul_fraction']:5.1%}{extra}"
            f"{'' if r['in_sector'] else '  (nominal foul)'}"
        )
    gain = best_head["distance_m"] - calm["distance_m"]
    print(
        f"Table 2's release: longest throw at head wind {best_head['speed_m_s']:+.1f} m/s, "
        f"{best_head['distance_m']:.2f} m ({gain:+.2f} m vs calm)"
    )
    gain_r = best_retuned["retuned_distance_m"] - calm["retuned_distance_m"]
    verdict = "agrees" if best_retuned["speed_m_s"] > 0 and gain_r > 0 else "does not agree"
    print(
        f"re-tuned gamma/pitch: longest throw at head wind {best_retuned['speed_m_s']:+.1f} m/s, "
        f"{best_retuned['retuned_distance_m']:.2f} m ({gain_r:+.2f} m vs calm re-tuned); "
        f"literature: a moderate head wind helps -> this model {verdict}"
    )
    print(f"wrote {a.out} ({summary['wall_time_s']:.1f} s)")
    return summary


def _plot(path, rows, n):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.3))
    for kind, c, lab in (("head", "C0", "head (+) / tail (-) wind"), ("cross", "C1", "cross wind (+Y right)")):
        rr = [r for r in rows if r["kind"] == kind]
        u = np.array([r["speed_m_s"] for r in rr])
        for ax, key in zip(axes, ("distance_m", "f2_m", "expected_legal_m")):
            ax.plot(u, [r[key] for r in rr], "o-", color=c, ms=3.5, label=lab)
        if kind == "head":
            axes[0].plot(
                u,
                [r["retuned_distance_m"] for r in rr],
                "s--",
                color="C2",
                ms=3.5,
                label="head/tail, gamma and pitch re-tuned",
            )
    titles = ("nominal distance [m]", f"F2, eq 18 [m] (n = {n})", "expected legal distance [m]")
    for ax, t in zip(axes, titles):
        ax.set_xlabel("wind speed [m/s]")
        ax.set_title(t)
        ax.grid(alpha=0.3)
        ax.axvline(0, color="k", lw=0.6)
    axes[0].legend(fontsize=8)
    fig.suptitle("Table 2 design in wind (same perturbations at every wind)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
