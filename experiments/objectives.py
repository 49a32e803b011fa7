"""The seed's objectives against the expected legal distance, and the sweet-spot rules, on fresh throws.

    python experiments/objectives.py [RUN ...] [--n 4000] [--seed 4000] [--out DIR] [--tables]

Each RUN is a run folder of ``discus-jax optimize`` (default: the default paper study,
``experiments/results/paper_study`` (``--preset paper``: Sobol' points, n = 24); with the seed's
estimator (``--sampler mc --mc-samples 50``), the seed's objectives,
``experiments/results/objectives/distance``, and ``--objective expected-legal``,
``experiments/results/objectives/expected_legal``; and the seed's objectives on half the
trajectories, ``--mc-samples 25`` with ``--sampler sobol`` and with plain MC, ``.../sobol25`` and
``.../mc25``). For every run, each
sweet-spot rule's pick (``sweet_spot.json``: the rule the run used and the other rules' picks,
:data:`discus_jax.objectives.SWEET_SPOT_RULES`) is flown again on ``--n`` fresh perturbed
throws (Table 1's MC ranges) from keys independent of the run's: the figures a coach acts on
(distance, F2, expected legal distance, fouls) without the winner's curse of the selection.
The front's hypervolume uses the run's own fresh re-estimation (``pareto.csv``'s ``f2_m``).
Beside them, :data:`ESTIMATOR_RUNS`: the paper-scale search with each estimator of eq (18) over
seeds, read from their folders (the front's fresh hypervolume, the search's trajectories).

Writes ``summary.json`` and ``summary.md`` into ``--out`` (default
``experiments/results/objectives``); ``--tables`` rewrites the table from the stored JSON.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import numpy as np
from common import (
    ROOT,
    TABLES_HELP,
    command,
    fresh_stats,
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

from discus_jax import variables as V
from discus_jax.batch import make_batch_simulator
from discus_jax.optimization.checkpoint import read_run_config
from discus_jax.optimization.outputs import read_pareto

OUT = ROOT / "experiments/results/objectives"
RESULTS = ROOT / "experiments/results"
RUNS = (
    # the default paper study (``discus-jax optimize --preset paper``: Sobol' points, n = 24)
    RESULTS / "paper_study",
    # the seed's objectives and the expected legal distance with the seed's estimator (n = 50, mc);
    # the seed's objectives on half the trajectories (n = 25), Sobol' points and plain MC
    *(OUT / name for name in ("distance", "expected_legal", "sobol25", "mc25")),
)
#: Eq (18)'s estimator in the paper-scale search (the seed's objectives, NSGA-II, pop 500 x 700
#: generations, survivors resampled): (sampler, n) -> run folders over seeds (read, not flown).
ESTIMATOR_RUNS = {
    ("mc", 50): (
        RESULTS / "paper_study_mc50",
        OUT / "distance",
        RESULTS / "paper_seeds/runs/nsga2_s1",
        RESULTS / "paper_seeds/runs/nsga2_s2",
    ),
    ("mc", 25): (OUT / "mc25",),
    ("sobol", 25): (OUT / "sobol25", OUT / "estimators/sobol25_s1"),
    ("sobol", 24): (RESULTS / "paper_study", OUT / "estimators/sobol24_s1"),
    ("sobol", 16): (OUT / "estimators/sobol16_s0", OUT / "estimators/sobol16_s1"),
}


def picks(run: Path, used: str) -> dict[str, dict]:
    """Each sweet-spot rule's pick of ``run`` (``used``: the rule it ran with): rule name -> design
    (Table 1 units, by name)."""
    s = json.loads((run / "sweet_spot.json").read_text())
    out = {used: s["design"]}
    for name, other in (s.get("other_rules") or {}).items():
        out[name] = other["design"]
    return out


def study(run: Path, n: int, seed: int) -> dict:
    cfg = read_run_config(run)
    meta = json.loads((run / "run.json").read_text())
    sim = make_batch_simulator(cfg.conditions, cfg.aero_model(), solver=cfg.solver())
    front = read_pareto(run)
    rules = {}
    for j, (name, design) in enumerate(sorted(picks(run, cfg.sweet_spot).items())):
        x = np.array([design[k] for k in V.NAMES])
        key = jax.random.fold_in(jax.random.PRNGKey(seed), j)
        rules[name] = {"design": design, "fresh": fresh_stats(x, sim, key, n)}
    return {
        "run": rel(run),
        "objective": cfg.objective,
        "sweet_spot_rule": cfg.sweet_spot,
        "algorithm": cfg.algorithm,
        "sampler": cfg.sampler,
        "mc_samples": cfg.mc_samples,
        "pop": cfg.pop,
        "generations": cfg.generations,
        "wall_time_s": meta.get("wall_time_s"),
        "front_members": int(len(front["distance_m"])),
        "front_hv_fresh": hypervolume(front["distance_m"], front["f2_m"]),
        "front_best_expected_legal_m": float(np.nanmax(front["expected_legal_m"]))
        if "expected_legal_m" in front
        else None,
        "used_rule": cfg.sweet_spot,
        "rules": rules,
    }


def estimator_runs() -> list[dict]:
    """Per (sampler, n) of :data:`ESTIMATOR_RUNS`: each run's seed, search trajectories and wall
    time (``history.csv``'s last row), front members and the front's hypervolume on its fresh F2."""
    out = []
    for (sampler, n), folders in ESTIMATOR_RUNS.items():
        runs = []
        for f in folders:
            cfg = read_run_config(f)
            if (cfg.sampler, cfg.mc_samples, cfg.objective, cfg.algorithm) != (sampler, n, "distance", "nsga2"):
                raise SystemExit(f"{rel(f)}: {cfg.sampler}, n = {cfg.mc_samples}, {cfg.objective}, {cfg.algorithm}; "
                                 f"expected {sampler}, n = {n}, distance, nsga2")  # fmt: skip
            last = np.loadtxt(f / "history.csv", delimiter=",", skiprows=1, ndmin=2)[-1]
            front = read_pareto(f)
            runs.append({"run": rel(f), "seed": cfg.seed, "trajectories": int(last[5]), "wall_s": float(last[6]),
                         "front_members": int(len(front["distance_m"])),
                         "hv_fresh": hypervolume(front["distance_m"], front["f2_m"])})  # fmt: skip
        out.append({"sampler": sampler, "n": n, "runs": runs})
    return out


def estimator_markdown(est: list[dict]) -> list[str]:
    base = next(e for e in est if (e["sampler"], e["n"]) == ("mc", 50))["runs"][0]["trajectories"]
    rows = []
    for e in est:
        hv = [r["hv_fresh"] for r in e["runs"]]
        traj = e["runs"][0]["trajectories"]
        rows.append(
            [
                f"{e['sampler']}, {e['n']}" + (" (the seed's)" if (e["sampler"], e["n"]) == ("mc", 50) else ""),
                f"{traj / 1e6:.1f} M ({100 * traj / base:.0f} %)",
                ", ".join(f"{r['hv_fresh']:.2f} (seed {r['seed']})" for r in e["runs"]),
                f"{np.mean(hv):.2f}" + (f" ({min(hv):.2f}-{max(hv):.2f})" if len(hv) > 1 else ""),
                ", ".join(f"{r['wall_s']:.0f}" for r in e["runs"]),
            ]
        )
    head = ["F2 sampler, n", "search trajectories", "front HV, fresh F2, per run", "mean (range)", "search wall [s]"]
    return md_table(head, rows)


def markdown(res: dict) -> str:
    head = ["run (objective)", "rule", "distance [m]", "F2, fresh [m]", "expected legal, fresh [m]", "fouls, fresh"]
    rows = []
    for r in res["runs"]:
        for name, v in r["rules"].items():
            f = v["fresh"]
            mark = " (used)" if name == r["used_rule"] else ""
            rows.append(
                [
                    f"`{Path(r['run']).name}` ({r['objective']})",
                    f"{name}{mark}",
                    num(f["distance_m"]),
                    pm(f["f2_m"], f["f2_se_m"], ".3f"),
                    pm(f["expected_legal_m"], f["expected_legal_se_m"]),
                    pct(f["foul_fraction"], f["foul_fraction_se"]),
                ]
            )
    fronts = [
        [
            f"`{Path(r['run']).name}`",
            r["objective"],
            f"{r.get('sampler', 'mc')}, {r.get('mc_samples', 50)}",
            str(r["front_members"]),
            f"{r['front_hv_fresh']:.1f}",
            num(r["front_best_expected_legal_m"]),
            f"{r['wall_time_s'] / 60:.1f}" if r.get("wall_time_s") else "—",
        ]
        for r in res["runs"]
    ]
    lines = md_table(head, rows)
    lines += ["", f"Each pick flown on {res['n']:,} fresh perturbed throws (keys from seed {res['seed']}, independent "
              "of the runs'); ± one standard error.", ""]  # fmt: skip
    lines += md_table(
        [
            "run",
            "objective",
            "F2 sampler, n",
            "front members",
            "front HV, fresh F2",
            "best expected legal on the front [m]",
            "wall [min]",
        ],
        fronts,
    )
    lines += ["", "The front's figures are the run's own fresh re-estimation (1,000 throws a member; the best "
              "expected legal distance is a maximum over members, so biased high).", ""]  # fmt: skip
    if res.get("estimators"):
        lines += ["Eq (18)'s estimator in the paper-scale search (NSGA-II, pop 500 x 700 generations, the seed's "
                  "objectives, survivors resampled), over seeds:", ""]  # fmt: skip
        lines += estimator_markdown(res["estimators"])
        lines += ["", "Search trajectories as `history.csv` counts them (initial population included), against the "
                  "seed's estimator; each front's hypervolume on its own fresh F2 (1,000 throws a member); the "
                  "search's wall time from `history.csv` (start-up, the final re-estimation and the files not "
                  "included; the first mc, 50 run on the Intel VM, the others on the AMD VM, some while other jobs "
                  "ran).", ""]  # fmt: skip
    lines.append(table_line(res, "python experiments/objectives.py"))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "runs", nargs="*", type=Path, default=list(RUNS), help="run folders (default: the two paper studies)"
    )
    ap.add_argument("--n", type=int, default=4000, help="fresh throws per pick (4000)")
    ap.add_argument("--seed", type=int, default=4000, help="the fresh throws' seed (4000)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = ap.parse_args(argv)
    if a.tables:
        res = stored(a.out / "summary.json", "objectives.py")
    else:
        t0 = time.perf_counter()
        res = {
            "command": command(__file__, argv),
            "machine": machine(),
            "n": a.n,
            "seed": a.seed,
            "runs": [study(Path(r), a.n, a.seed) for r in a.runs],
            "estimators": estimator_runs(),
        }
        res["wall_s"] = time.perf_counter() - t0
        a.out.mkdir(parents=True, exist_ok=True)
        (a.out / "summary.json").write_text(json.dumps(res, indent=2) + "\n")
    md = write_markdown(a.out / "summary.md", markdown(res))
    print(md.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
