"""Does an optimizer's front cluster on the aerodynamic table's geometries (nodes)?

Reads a run folder's ``pareto.csv`` (columns ``d_fca_mm, r_mr_mm, thk_mm, w_mm``),
normalizes the four sizes over the seed's Table 1 GA ranges (the GA box is the unit
4-cube) and prints the fraction of front members within normalized distance ``r``
(default 0.02) of a node of the table, against the probability that a design drawn
uniformly from the GA box lands that close:

    p = Σ_nodes vol(B(z_g, r) ∩ [0, 1]^4),     vol(B(r)) = π² r⁴ / 2   (4-ball)

(the balls do not overlap for the shipped table), each intersection estimated by
Monte Carlo: uniform points in the ball, the fraction inside the box. An
interpolant with stationary points at its nodes draws the front's extremes onto
them (fraction >> p).

    python experiments/node_clustering.py RUN_DIR [RUN_DIR ...] [--radius 0.02] [--table CSV] [--out FILE.json]
    python experiments/node_clustering.py --tables [--out FILE.json]

prints each run's count; with ``--out`` it writes them as JSON and their table beside it (``.md``);
``--tables`` writes the table again from a stored JSON (default ``experiments/results/node_clustering.json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from common import TABLES_HELP, command, machine, md_table, pct, rel, stored, table_line, write_markdown

from discus_jax.aero import DEFAULT_TABLE, load_table, normalized_sizes
from discus_jax.optimization.outputs import read_pareto
from discus_jax.variables import index

SIZES = ("d_fca", "r_mr", "thk", "w")


def front_sizes(run_dir: Path) -> np.ndarray:
    """``float[M, 4]`` sizes (mm) of the front members in ``run_dir/pareto.csv``."""
    return read_pareto(run_dir)["X"][:, [index(nm) for nm in SIZES]]


def nearest_node(z: np.ndarray, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(distance float[M], index int[M])`` of the nearest node to each ``z: float[M, 4]``."""
    d = np.linalg.norm(z[:, None, :] - nodes[None, :, :], axis=-1)
    return d.min(axis=1), d.argmin(axis=1)


def random_expectation(nodes: np.ndarray, radius: float, samples: int = 200_000, seed: int = 0) -> float:
    """P(a uniform design of the unit 4-cube lies within ``radius`` of a node) (module docstring)."""
    rng = np.random.default_rng(seed)
    ball = np.pi**2 * radius**4 / 2
    total = 0.0
    for z in nodes:
        u = rng.normal(size=(samples, 4))
        u *= (radius * rng.random(samples) ** 0.25 / np.linalg.norm(u, axis=1))[:, None]
        p = z + u
        total += ball * np.mean(np.all((p >= 0) & (p <= 1), axis=1))
    return total


def report(run_dir: Path, nodes_mm: np.ndarray, radius: float) -> dict:
    nodes = normalized_sizes(nodes_mm, np)
    z = normalized_sizes(front_sizes(run_dir), np)
    dist, idx = nearest_node(z, nodes)
    near = dist <= radius
    p = random_expectation(nodes, radius)
    cfg = {}
    if (run_dir / "run.json").exists():
        cfg = json.loads((run_dir / "run.json").read_text()).get("config", {})
    out = {
        "run": rel(run_dir),
        "algorithm": cfg.get("algorithm"),
        "interpolant": (cfg.get("aero") or {}).get("method"),
        "members": int(z.shape[0]),
        "near": int(near.sum()),
        "fraction": float(near.mean()),
        "random_p": p,
        "nodes_hit": sorted({tuple(float(v) for v in nodes_mm[i]) for i in idx[near]}),
        "median_distance": float(np.median(dist)),
    }
    print(
        f"{run_dir}: {out['near']}/{out['members']} front members within {radius:g} of a table node "
        f"(fraction {out['fraction']:.4f}; uniform random design: {p:.2e}, expected count {p * z.shape[0]:.1e}); "
        f"median distance to the nearest node {out['median_distance']:.3f}"
    )
    for g in out["nodes_hit"]:
        print(f"    node (D_FCA, R_MR, THK, w) = {g} mm: {int(np.sum(near & np.all(nodes_mm[idx] == g, axis=1)))}")
    return out


DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "node_clustering.json"


def markdown(res: dict) -> str:
    """The counts of a stored result (``--out``'s JSON) as markdown."""
    r = res["radius"]
    rows = [
        [f"`{x['run']}`", x["algorithm"] or "not recorded", x["interpolant"] or "not recorded", str(x["members"]),
         f"{x['near']} ({pct(x['fraction'])})", f"{x['random_p']:.1e}", f"{x['median_distance']:.3f}",
         "; ".join("(" + ", ".join(f"{v:g}" for v in g) + ")" for g in x["nodes_hit"]) or "none"]
        for x in res["runs"]
    ]  # fmt: skip
    lines = [
        f"Front members within a normalized distance {r:g} of a geometry of the coefficient table "
        f"(`{res['table']}`; the four sizes D_FCA, R_MR, THK, w normalized to Table 1's GA ranges), against the "
        "probability that a design drawn uniformly from the GA box lies that close to one:",
        "",
        *md_table(
            [
                "run",
                "optimizer",
                "interpolant",
                "front members",
                "within the radius of a node",
                "uniform random design: probability",
                "median distance to the nearest node",
                "nodes hit [mm]",
            ],
            rows,
            "lllrrrrl",
        ),  # fmt: skip
        "",
        table_line(res, "python experiments/node_clustering.py " + " ".join(x["run"] for x in res["runs"])),
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="*", type=Path, help="run folders holding pareto.csv")
    ap.add_argument("--radius", type=float, default=0.02, help="normalized distance (default 0.02)")
    ap.add_argument("--table", type=Path, default=DEFAULT_TABLE, help="coefficient table (default the shipped one)")
    ap.add_argument(
        "--out", type=Path, default=None, help="write the counts as JSON here and their table beside it (.md)"
    )
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP + f" (default --out {rel(DEFAULT_OUT)})")
    args = ap.parse_args(argv)
    if args.tables:
        out = args.out or DEFAULT_OUT
        print(f"wrote {write_markdown(out.with_suffix('.md'), markdown(stored(out, 'node_clustering.py')))}")
        return 0
    if not args.runs:
        ap.error("give at least one run folder (or --tables)")
    if not args.radius > 0:
        ap.error(f"--radius = {args.radius}: valid range is (0, inf)")
    nodes_mm = load_table(args.table).geometry
    reports = [report(run, nodes_mm, args.radius) for run in args.runs]
    if args.out is not None:
        res = {
            "radius": args.radius,
            "table": rel(args.table),
            "runs": reports,
            "command": command(__file__, argv),
            "machine": machine(),
        }
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.out}, {write_markdown(args.out.with_suffix('.md'), markdown(res))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
