"""A run's output files: ``run.json``, ``pareto.csv``, ``history.csv``, ``sweet_spot.json``, ``pareto.png``.

``pareto.csv`` (one row per member of the reported front, longest nominal distance
first): the 14 variables in Table 1 units, then

* ``distance_m``: nominal distance (deterministic);
* ``f2_m``, ``f2_se_m``, ``mean_distance_m``, ``mean_distance_se_m``, ``foul_fraction``,
  ``foul_fraction_se``: the fresh re-evaluation (``final_samples`` perturbations drawn
  with keys independent of the search's) and standard errors (see
  :mod:`discus_jax.objectives`);
* ``f2_search_m``, ``mean_distance_search_m``, ``foul_fraction_search``, ``samples_search``:
  the estimates the member was selected with, and how many perturbations they pooled;
* ``fresh_front``: 1 if the member is non-dominated on (distance, fresh F2);
* ``expected_legal_m``, ``expected_legal_se_m``: the fresh expected legal distance (a foul scores
  0 m) and its standard error; ``expected_legal_search_m`` the search's.

With ``final_samples = 0`` the fresh columns repeat the search's estimates.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..provenance import device_info, versions
from ..variables import VARIABLES, as_dict
from .checkpoint import RUN_JSON, atomic_write_text

__all__ = [
    "HISTORY_COLUMNS",
    "PARETO_COLUMNS",
    "VARIABLE_COLUMNS",
    "read_pareto",
    "record_resume",
    "version_change",
    "write_outputs",
    "write_run_json",
]

HISTORY_COLUMNS = (
    "generation",
    "hypervolume",
    "best_distance_m",
    "best_f1_m",
    "best_f2_m",
    "evaluations",
    "wall_time_s",
)
VARIABLE_COLUMNS = tuple(f"{v.name}_{v.unit.replace(' ', '').replace('^', '').replace('/', 'per')}" for v in VARIABLES)
ESTIMATE_COLUMNS = (
    "distance_m",
    "f2_m",
    "f2_se_m",
    "mean_distance_m",
    "mean_distance_se_m",
    "foul_fraction",
    "foul_fraction_se",
    "f2_search_m",
    "mean_distance_search_m",
    "foul_fraction_search",
    "samples_search",
    "fresh_front",
    "expected_legal_m",
    "expected_legal_se_m",
    "expected_legal_search_m",
)
PARETO_COLUMNS = VARIABLE_COLUMNS + ESTIMATE_COLUMNS

SE_RULE = (
    "standard errors: F2 by the delta method, sqrt(n var(s)) / (2 (n - 1) F2) with s_i = (FD_i - FD_c)^2; "
    "mean distance std/sqrt(n); foul fraction sqrt(p (1 - p) / n)"
)


def read_pareto(run_dir: Path) -> dict[str, np.ndarray]:
    """A run folder's ``pareto.csv`` as columns (``float[m]`` each); ``X`` holds the 14 variables
    (``float[m, 14]``, Table 1 units, :data:`discus_jax.variables.NAMES` order)."""
    import csv

    with open(Path(run_dir) / "pareto.csv") as f:
        rows = list(csv.DictReader(f))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]} if rows else {}
    cols["X"] = np.stack([cols[c] for c in VARIABLE_COLUMNS], axis=1) if rows else np.zeros((0, len(VARIABLES)))
    return cols


def version_change(out: Path) -> str | None:
    """The stored versions of ``out/run.json`` that differ from the installed ones, in words (None: same)."""
    try:
        stored = json.loads((Path(out) / RUN_JSON).read_text()).get("versions", {})
    except (OSError, ValueError, AttributeError):
        return None
    now = versions()
    diff = [
        f"{k} {stored.get(k)} (now {now.get(k)})"
        for k in now
        if isinstance(stored, dict) and stored.get(k) != now.get(k)
    ]
    return ", ".join(diff) or None


def record_resume(out: Path) -> None:
    """Append the time and the installed versions to ``run.json``'s ``"resumed"`` list."""
    path = Path(out) / RUN_JSON
    meta = json.loads(path.read_text())
    meta.setdefault("resumed", []).append({"at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "versions": versions()})
    atomic_write_text(path, json.dumps(meta, indent=2) + "\n")


def write_run_json(out: Path, cfg):
    meta = {
        "config": cfg.to_json(),
        "versions": versions(),
        "device": device_info(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    atomic_write_text(Path(out) / RUN_JSON, json.dumps(meta, indent=2) + "\n")


def how_estimated(cfg, final_samples: int) -> str:
    if final_samples:
        return (
            f"re-evaluated after the search with n = {final_samples} fresh {cfg.sampler} perturbations per member, "
            f"drawn with keys independent of the search's (which selected with n = {cfg.mc_samples}"
            f"{', survivors resampled and pooled each generation' if cfg.resample_survivors else ''}); " + SE_RULE
        )
    return (
        f"the search's own estimates (n = {cfg.mc_samples} {cfg.sampler}; no fresh re-evaluation: "
        "final_samples = 0), biased low by the selection"
    )


def write_outputs(out: Path, cfg, est, pop, history: list):
    """pareto.csv, history.csv, sweet_spot.json, pareto.png from a
    :class:`~discus_jax.optimization.runner.Front`. Returns the sweet-spot dict (or None)."""
    out = Path(out)
    s, r = est.search, est.reported
    f = lambda a: np.asarray(a, dtype=float)  # noqa: E731
    cols = [
        f(s.distance),
        f(r.f2),
        f(r.f2_se),
        f(r.mean_distance),
        f(r.mean_distance_se),
        f(r.foul_fraction),
        f(r.foul_fraction_se),
        f(s.f2),
        f(s.mean_distance),
        f(s.foul_fraction),
        f(s.n),
        est.fresh_front.astype(float),
        f(r.expected_legal),
        f(r.expected_legal_se),
        f(s.expected_legal),
    ]
    lines = [",".join(PARETO_COLUMNS)]
    for i in range(len(est.rows)):
        vals = list(est.X[i]) + [c[i] for c in cols]
        lines.append(",".join(f"{v:.6g}" for v in vals))
    atomic_write_text(out / "pareto.csv", "\n".join(lines) + "\n")
    hl = [",".join(HISTORY_COLUMNS)] + [
        ",".join(str(int(r[0])) if j == 0 else (str(int(r[j])) if j == 5 else f"{r[j]:.6g}") for j in range(len(r)))
        for r in history
    ]
    atomic_write_text(out / "history.csv", "\n".join(hl) + "\n")
    if not len(est.rows):
        return None
    k = est.sweet
    how = how_estimated(cfg, est.final_samples)
    rule = cfg.sweet_spot_rule()

    def member(j: int) -> dict:
        return {
            "member": int(j),
            "design": as_dict(est.X[j]),
            "distance_m": float(s.distance[j]),
            "f2_m": float(r.f2[j]),
            "foul_fraction": float(r.foul_fraction[j]),
            "expected_legal_m": float(r.expected_legal[j]),
        }

    sweet = {
        "rule": f"{rule.name}: {rule.describe()}; on the members of the feasible Pareto front, their F2, fouls "
        "and expected legal distance "
        + ("from the fresh re-evaluation" if est.final_samples else "from the search's estimates"),
        "estimates": how,
        "design": as_dict(est.X[k]),
        "units": {v.name: v.unit for v in VARIABLES},
        "distance_m": float(s.distance[k]),
        "f2_m": float(r.f2[k]),
        "f2_se_m": float(r.f2_se[k]),
        "mean_distance_m": float(r.mean_distance[k]),
        "mean_distance_se_m": float(r.mean_distance_se[k]),
        "foul_fraction": float(r.foul_fraction[k]),
        "foul_fraction_se": float(r.foul_fraction_se[k]),
        "expected_legal_m": float(r.expected_legal[k]),
        "expected_legal_se_m": float(r.expected_legal_se[k]),
        "final_samples": int(est.final_samples),
        "f2_search_m": float(s.f2[k]),
        "samples_search": int(s.n[k]),
        "mc_samples": int(cfg.mc_samples),
        "sampler": cfg.sampler,
        "front_f2_gap": est.gap(),
        "objective": cfg.objective,
        "other_rules": {name: member(j) for name, j in (est.picks or {}).items() if name != rule.name},
    }
    atomic_write_text(out / "sweet_spot.json", json.dumps(sweet, indent=2) + "\n")
    _plot_front(out / "pareto.png", cfg, est, pop)
    return sweet


def _plot_front(path: Path, cfg, est, pop):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, r = est.search, est.reported
    d = np.asarray(s.distance, float)
    fig, ax = plt.subplots(figsize=(7, 4.8))
    feas = np.asarray(pop.cv) <= 0
    aux = pop.aux
    ax.plot(
        np.asarray(aux.distance)[feas], np.asarray(aux.f2)[feas], ".", color="0.8", ms=3, label="population (search F2)"
    )
    o = np.argsort(d)
    if est.final_samples:
        ax.plot(d[o], np.asarray(s.f2, float)[o], "o", mfc="none", color="0.45", ms=4, label="front, search F2")
        ax.errorbar(
            d[o],
            np.asarray(r.f2, float)[o],
            yerr=np.asarray(r.f2_se, float)[o],
            fmt="o-",
            color="C0",
            ms=3,
            lw=0.8,
            elinewidth=0.8,
            label=f"front, fresh F2 (n = {est.final_samples}) ± SE",
        )
    else:
        ax.plot(d[o], np.asarray(r.f2, float)[o], "o-", color="C0", ms=3, lw=0.8, label="front (search F2)")
    k = est.sweet
    ax.plot([d[k]], [float(r.f2[k])], "x", color="C3", ms=12, mew=2.5, label="sweet spot")
    ax.set_xlabel("flight distance −F1 [m]")
    ax.set_ylabel("robustness F2 [m] (lower is more robust)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    how = (
        f"F2 re-estimated on n = {est.final_samples} fresh {cfg.sampler} perturbations (independent keys)"
        if est.final_samples
        else "F2: the search's estimates (biased low)"
    )
    ax.set_title(
        f"{cfg.algorithm}: pop {cfg.pop}, {cfg.generations} generations, n = {cfg.mc_samples} ({cfg.sampler})\n{how}",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
