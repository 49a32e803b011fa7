"""Helpers shared by the studies in this folder (script plumbing, not library material).

Imported as ``import common`` / ``from common import ...``: a script's own folder is on
``sys.path`` when it runs as ``python experiments/x.py``. What the library has is called,
not rewritten here: a run (:func:`discus_jax.optimization.run_optimization`), its front
(:func:`discus_jax.optimization.outputs.read_pareto`), the fresh evaluation of a design
(:func:`discus_jax.robustness.evaluate`: nominal throw, ``n`` perturbed throws
``x + δ ⊙ h``, F2 of eq 18, mean distance, foul fraction, expected legal distance, their
standard errors), the hypervolume (:func:`discus_jax.pareto.hypervolume_2d`).

* :func:`run_config`, :func:`run_or_reuse`: a run with a progress line every 10 generations,
  or a finished run folder of the same configuration read back;
* :func:`figures`, :func:`fresh_stats`: a :class:`~discus_jax.robustness.Robustness` row as a
  JSON-ready dict (the keys every study's tables use); :func:`statistics` of per-throw values;
* :class:`SubsetProblem`: NSGA-II over some of the 14 variables, the others fixed (the coach's
  skill, the designer's equipment);
* :func:`hypervolume`, :func:`sweet_row`, :func:`sweet_spot_markdown`, :func:`plot_fronts`;
* :func:`stall_angles`, :func:`max_aoa`: the geometry's own stall angle and the max |AoA| over a
  flight (the AoA the equations of motion use, :func:`discus_jax.dynamics.inertial_rhs`), so
  "stalls" means max |AoA| over the flight above the geometry's stall angle
  (:func:`discus_jax.aero.prepare` of the hysteresis model: the AoA of the maximum CL of its
  rising curve);
* the markdown tables every study writes beside its JSON (``markdown(summary) -> str`` in each
  script, ``--tables`` to write them again from the stored JSON without computing): :func:`machine`
  and :func:`command` recorded in the summary, :func:`table_line` (the table's last line: the
  command and the machine), :func:`md_table`, :func:`pm`, :func:`pct`, :func:`num`,
  :func:`stored`, :func:`write_markdown`, :func:`earlier`.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shlex
import shutil
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from discus_jax import pareto
from discus_jax.aero import AeroModel, default_model, prepare
from discus_jax.batch import make_batch_simulator
from discus_jax.dynamics import flight_params, inertial_rhs
from discus_jax.objectives import HV_REF, objectives, sweet_spot_index
from discus_jax.optimization import OptimizeConfig, Optimizer, run_optimization
from discus_jax.optimization.runner import FINAL_BATCH
from discus_jax.robustness import Robustness, Throws, evaluate, make_robust_evaluator, robustness_stats
from discus_jax.search import NSGA2
from discus_jax.throw import simulate
from discus_jax.variables import VARIABLES, Conditions, to_si

__all__ = [
    "ROOT",
    "SHEPARD_DEFAULT",
    "STEP_RULE_HALVINGS",
    "TABLES_HELP",
    "SubsetProblem",
    "command",
    "earlier",
    "figures",
    "fresh_stats",
    "hypervolume",
    "machine",
    "machine_line",
    "max_aoa",
    "md_table",
    "num",
    "pct",
    "plot_fronts",
    "pm",
    "rel",
    "run_config",
    "run_or_reuse",
    "stall_angles",
    "stored",
    "sweet_row",
    "statistics",
    "sweet_spot_markdown",
    "table_line",
    "write_markdown",
]

#: The repository's root (commands and paths in the tables are relative to it).
ROOT = Path(__file__).resolve().parent.parent


# ----------------------------------------------------------------------------- runs


def run_config(cfg: OptimizeConfig, out: Path, label: str, optimizer=None) -> dict:
    """``run_optimization(cfg, out)`` with a progress line every 10 generations; its wall time."""

    def progress(line: str):
        if line.startswith("gen") and int(line.split()[1].split("/")[0]) % 10 != 0:
            return
        print(f"  [{label}] {line}", flush=True)

    t0 = time.perf_counter()
    _, history, sweet = run_optimization(cfg, out, progress=progress, optimizer=optimizer)
    return {"wall_time_s": time.perf_counter() - t0, "search_wall_time_s": float(history[-1][-1]), "sweet": sweet}


def run_or_reuse(cfg: OptimizeConfig, folder: Path, label: str, reuse: bool) -> dict:
    """The run of ``cfg`` in ``folder`` (:func:`run_config`, its checkpoint removed once finished), or
    with ``reuse`` a finished run there read back (``ValueError`` if it has another configuration).

    When the fresh re-evaluation has the search's n and the population is one final batch, the
    run's two evaluators are one compiled function."""
    if reuse and (folder / "sweet_spot.json").exists():
        stored = json.loads((folder / "run.json").read_text())
        if OptimizeConfig.from_json(stored["config"]) != cfg:
            raise ValueError(f"--reuse: {folder} was run with another configuration")
        t = float(stored["wall_time_s"])
        print(f"{label}: reusing {folder}")
        return {
            "wall_time_s": t,
            "search_wall_time_s": t,
            "sweet": json.loads((folder / "sweet_spot.json").read_text()),
        }
    if folder.exists():
        shutil.rmtree(folder)
    opt = None
    if cfg.final_samples == cfg.mc_samples and cfg.pop == FINAL_BATCH:
        ev = Optimizer(cfg).evaluate
        opt = Optimizer(cfg, evaluate=ev, final_evaluate=ev)
    info = run_config(cfg, folder, label, optimizer=opt)
    (folder / "checkpoint.npz").unlink(missing_ok=True)  # the run is finished; pareto.csv holds the front
    return info


def sweet_row(front: dict, sweet: dict) -> int:
    """The row of a front (:func:`~discus_jax.optimization.outputs.read_pareto`) that is the run's sweet spot."""
    return int(np.argmin(np.abs(front["distance_m"] - sweet["distance_m"])))


def hypervolume(distance, f2) -> float:
    """Hypervolume of the points (distance, F2) against ``HV_REF`` (distance 0 m, F2 5 m), float32."""
    F = np.stack([-np.asarray(distance, float), np.asarray(f2, float)], axis=1)
    if not len(F):
        return 0.0
    return float(pareto.hypervolume_2d(jnp.asarray(F, jnp.float32), jnp.asarray(HV_REF, jnp.float32)))


# ----------------------------------------------------------------------------- fresh evaluation


def figures(rob: Robustness, i: int = 0) -> dict:
    """Member ``i`` of a :class:`~discus_jax.robustness.Robustness` as the studies' dict: the nominal
    throw's distance (NaN if it does not land), sector flag and margin g1, and F2 (eq 18), mean
    perturbed distance, foul fraction and expected legal distance with their standard errors."""
    return {
        "distance_m": float(rob.distance[i]),
        "in_sector": bool(rob.landed[i] and rob.g1[i] > 0),
        "g1_m": float(rob.g1[i]),
        "f2_m": float(rob.f2[i]),
        "f2_se_m": float(rob.f2_se[i]),
        "mean_distance_m": float(rob.mean_distance[i]),
        "mean_distance_se_m": float(rob.mean_distance_se[i]),
        "foul_fraction": float(rob.foul_fraction[i]),
        "foul_fraction_se": float(rob.foul_fraction_se[i]),
        "expected_legal_m": float(rob.expected_legal[i]),
        "expected_legal_se_m": float(rob.expected_legal_se[i]),
        "n": int(rob.n[i]),
    }


def statistics(throws: Throws) -> Robustness:
    """:func:`discus_jax.robustness.robustness_stats` of NumPy :class:`~discus_jax.robustness.Throws`
    (:func:`discus_jax.robustness.fly`'s), as NumPy arrays: for a study that needs the per-throw
    values as well (what :func:`discus_jax.robustness.evaluate` composes)."""
    rob = robustness_stats(jax.tree_util.tree_map(jnp.asarray, throws))
    return jax.tree_util.tree_map(np.asarray, rob)


def fresh_stats(x, simulator, key, n: int) -> dict:
    """:func:`figures` of one design ``x: float[14]`` on ``n`` perturbations drawn from ``key``
    (:func:`discus_jax.robustness.evaluate` with ``simulator``)."""
    return figures(evaluate(np.asarray(x, float)[None], simulator, key, n))


class SubsetProblem:
    """The seed's two objectives (F1 = -distance, eq 17; F2, eq 18; g1 > 0, eq 19) over the variables
    ``free`` of the 14 (the others fixed at ``fixed``'s values), at one release speed.

    ``evaluate(X: float[pop, 14], key) -> (F, cv, rob)``: the robust evaluator
    (:func:`~discus_jax.robustness.make_robust_evaluator`, ``n`` perturbations of all 14 variables)
    with the runner's objectives; ``optimize(key, generations) -> (Xfree, F, cv)``: NSGA-II
    (:class:`~discus_jax.search.NSGA2`, ``pop``) over the free variables in ``[low, high]``, driven
    by ask/tell so that generation ``g`` draws its perturbations from ``fold_in(k_eval, g)``;
    ``sweet(F, cv)``: the runner's sweet-spot rule; ``simulator``: the batch simulator at the same
    conditions (nominal throws, fresh evaluations). Every evaluation has ``pop`` rows (one compiled
    shape).
    """

    def __init__(self, speed: float, n: int, pop: int, free, fixed, low, high):
        self.conditions = Conditions(speed=float(speed))
        self.pop = int(pop)
        self.free = np.asarray(free)
        self.fixed = np.asarray(fixed, float)
        self.low, self.high = jnp.asarray(low, jnp.float32), jnp.asarray(high, jnp.float32)
        self.evaluator = make_robust_evaluator(self.conditions, n=int(n))
        self.simulator = make_batch_simulator(self.conditions)
        self.search = NSGA2(pop_size=self.pop)

    def embed(self, Xfree) -> np.ndarray:
        """Free variables ``[B, k]`` -> designs ``[B, 14]`` (Table 1 units), the rest at ``fixed``."""
        Xfree = np.asarray(Xfree, float)
        X = np.tile(self.fixed, (len(Xfree), 1))
        X[:, self.free] = Xfree
        return X

    def evaluate(self, X, key):
        rob = self.evaluator(np.asarray(X, np.float32), key)
        F, cv, _ = objectives(rob)
        return np.asarray(F, float), np.asarray(cv, float), rob

    def optimize(self, key, generations: int):
        alg, f32 = self.search, jnp.float32
        k_alg, k_eval = jax.random.split(key)
        X = alg.init(k_alg, self.low, self.high)
        F, cv, _ = self.evaluate(self.embed(X), jax.random.fold_in(k_eval, 0))
        state = alg.initial_state(k_alg, X, jnp.asarray(F, f32), jnp.asarray(cv, f32))
        for g in range(1, generations + 1):
            X = alg.ask(state, self.low, self.high)
            F, cv, _ = self.evaluate(self.embed(X), jax.random.fold_in(k_eval, g))
            state = alg.tell(state, X, jnp.asarray(F, f32), jnp.asarray(cv, f32))
        pop = state.population
        return np.asarray(pop.X, float), np.asarray(pop.F, float), np.asarray(pop.cv, float)

    @staticmethod
    def sweet(F, cv) -> int:
        return int(sweet_spot_index(jnp.asarray(F), jnp.asarray(cv)))

    def nominal(self, X):
        """``(distance, landed, in_sector)`` of the nominal throws of ``X: float[B, 14]`` (distance 0
        where not landed)."""
        fl = self.simulator(np.asarray(X, float))
        landed = np.asarray(fl.landed, bool)
        return np.where(landed, np.asarray(fl.distance, float), 0.0), landed, np.asarray(fl.in_sector, bool)


# ----------------------------------------------------------------------------- angles


def stall_angles(X) -> np.ndarray:
    """Each design's own stall angle [deg] (the hysteresis model's separation threshold)."""
    model = default_model(hysteresis=True)
    f = jax.jit(jax.vmap(lambda x: prepare(model, to_si(x)).stall_deg))
    return np.asarray(f(jnp.asarray(np.asarray(X, np.float32))), float)


def max_aoa(X, conditions: Conditions, aero: AeroModel) -> np.ndarray:
    """max |AoA| [deg] over each design's flight (release to ground contact), ``float[m]``."""

    def one(x):
        fl = simulate(x, conditions, aero, record=True)
        p = flight_params(to_si(x), conditions, aero)
        alpha = jax.vmap(lambda y: inertial_rhs(y, p)[1])(fl.trajectory.y)
        return jnp.max(jnp.where(fl.trajectory.valid, jnp.abs(alpha), 0.0))

    f = jax.jit(jax.vmap(one))
    return np.asarray(f(jnp.asarray(np.asarray(X, np.float32))), float)


# ----------------------------------------------------------------------------- markdown tables

#: ``--tables``' help, the same in every script.
TABLES_HELP = "write the markdown table(s) from the stored results in --out and exit (computes nothing)"
#: What differed in the code that made a stored result (clauses of :func:`earlier`'s note): the
#: default coefficient interpolant before the RBF blend, and the step rule before its cap on the
#: tumble halvings (:class:`discus_jax.step_rule.StepRule` ``tumble_halvings = 2``).
SHEPARD_DEFAULT = (
    "whose default coefficient interpolant blended the geometries by Shepard weighting "
    "(`--method shepard` today; the default is now `rbf`)"
)
STEP_RULE_HALVINGS = (
    "whose step rule halved the step of a strongly tumbling throw more than twice (such throws flew at smaller steps)"
)
#: vector instruction sets, widest first: (name, /proc/cpuinfo flag)
_ISAS = (
    ("avx512f", "avx512f"),
    ("avx2", "avx2"),
    ("avx", "avx"),
    ("sse4.2", "sse4_2"),
    ("sve", "sve"),
    ("neon", "asimd"),
)


def machine() -> dict:
    """The machine a result is made on: CPU model, widest vector ISA (``/proc/cpuinfo``'s flags) and
    cores (``os.cpu_count()``); every study records it in its summary as ``"machine"``."""
    model, flags = None, set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, val = line.partition(":")
            key = key.strip().lower()
            if key == "model name" and model is None:
                model = val.strip()
            elif key in ("flags", "features") and not flags:
                flags = set(val.split())
    except OSError:
        pass
    isa = next((name for name, flag in _ISAS if flag in flags), None)
    if isa is None and platform.machine().lower() in ("arm64", "aarch64"):
        isa = "neon"
    return {
        "cpu_model": model or platform.processor() or platform.machine(),
        "vector_isa": isa,
        "cpu_count": os.cpu_count(),
    }


def machine_line(m: dict | None) -> str:
    """A :func:`machine` record in words (``machine not recorded`` for a result stored without one)."""
    if not m or not m.get("cpu_model"):
        return "machine not recorded"
    return f"{m['cpu_model']}, {m.get('vector_isa') or 'vector ISA not recorded'}, {m.get('cpu_count', '?')} cores"


def command(script: str, argv=None) -> str:
    """The command line that runs ``script`` with ``argv`` (default ``sys.argv[1:]``), from the
    repository's root: ``python experiments/NAME.py ARGS``."""
    args = sys.argv[1:] if argv is None else [str(v) for v in argv]
    return shlex.join(["python", f"experiments/{Path(script).name}", *args])


def rel(path) -> str:
    """``path`` relative to the repository's root where it lies inside it."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return str(path)


def table_line(summary: dict, default_command: str, note: str | None = None) -> str:
    """A table's last line: the command that made it (``summary["command"]``, else
    ``default_command``: what made a result stored without its command), the machine
    (:func:`machine_line`) and ``note`` (e.g. that a stored result predates a change of the code)."""
    line = f"`{summary.get('command') or default_command}`; {machine_line(summary.get('machine'))}"
    return line + (f"; {note}" if note else "") + "."


def earlier(summary: dict, *clauses: str) -> str | None:
    """The note for a stored result without a machine record (made by a version of the code before
    the tables): "made with an earlier version of the code, " and ``clauses`` (e.g.
    :data:`STEP_RULE_HALVINGS`); None for a result of the current scripts or without clauses."""
    if (summary.get("machine") or {}).get("cpu_model") or not clauses:
        return None
    return "made with an earlier version of the code, " + " and ".join(clauses)


def md_table(head, rows, align: str | None = None) -> list[str]:
    """Lines of a markdown table: ``head`` the column titles, ``rows`` lists of cells, ``align`` one
    letter per column (``l`` or ``r``; default: the first column left, the others right)."""
    align = align or "l" + "r" * (len(head) - 1)
    sep = "|" + "".join("---|" if c == "l" else "---:|" for c in align)
    return ["| " + " | ".join(map(str, head)) + " |", sep, *("| " + " | ".join(map(str, r)) + " |" for r in rows)]


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and not math.isfinite(v))


def num(v, fmt: str = ".2f") -> str:
    """``v`` formatted, ``–`` for None or NaN."""
    return "–" if _missing(v) else format(v, fmt)


def pm(v, se=None, fmt: str = ".2f") -> str:
    """``v ± se`` (``v`` alone without ``se``; ``–`` for None); a ``+`` in ``fmt`` signs ``v`` only."""
    if _missing(v):
        return "–"
    return format(v, fmt) + ("" if _missing(se) else f" ± {format(se, fmt.replace('+', ''))}")


def pct(p, se=None) -> str:
    """A fraction as a percentage (two decimals below 1 %), with its standard error if given."""
    if _missing(p):
        return "–"
    fmt = ".2f" if 0 < abs(p) < 0.01 else ".1f"
    return f"{100 * p:{fmt}}" + ("" if _missing(se) else f" ± {100 * se:{fmt}}") + " %"


def stored(path: Path, script: str) -> dict:
    """The stored result ``path`` (JSON) for ``--tables``; exits naming it if it does not exist."""
    path = Path(path)
    if not path.is_file():
        raise SystemExit(
            f"--tables: {path} does not exist: run python experiments/{script} (with the same --out) first"
        )
    return json.loads(path.read_text())


def write_markdown(path: Path, text: str) -> Path:
    """Write a table file (ending in one newline); returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text.rstrip("\n") + "\n")
    return path


def sweet_spot_markdown(columns: dict[str, dict]) -> list[str]:
    """Table lines: the 14 variables (Table 1 units) and the fresh figures, one column per design.

    ``columns``: label -> {"design": {name: value}, "fresh": :func:`figures` dict}."""
    labels = list(columns)
    rows = []
    for v in VARIABLES:
        fmt = ".5f" if v.name == "i_t" else (".4f" if v.name == "mass" else ".2f")
        rows.append([f"{v.name} [{v.unit}]", *(format(columns[k]["design"][v.name], fmt) for k in labels)])
    fresh = [columns[k]["fresh"] for k in labels]
    rows += [
        ["distance [m]", *(num(f["distance_m"]) for f in fresh)],
        ["F2, fresh [m]", *(pm(f["f2_m"], f.get("f2_se_m"), ".3f") for f in fresh)],
        [
            "expected legal distance, fresh [m]",
            *(pm(f["expected_legal_m"], f.get("expected_legal_se_m")) for f in fresh),
        ],
        ["fouls, fresh", *(pct(f["foul_fraction"]) for f in fresh)],
    ]
    return md_table(["", *labels], rows)


# ----------------------------------------------------------------------------- figures


def plot_fronts(path: Path, fronts: list[dict], title: str):
    """Fronts in one plot: fresh F2 (with SE) against distance, the search's F2 faint, sweet spots marked.

    ``fronts``: dicts with ``label``, ``front`` (:func:`~discus_jax.optimization.outputs.read_pareto`),
    ``sweet`` (row), ``color``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5))
    for fr in fronts:
        c, f = fr["color"], fr["front"]
        d = f["distance_m"]
        o = np.argsort(d)
        ax.plot(d[o], f["f2_search_m"][o], "o", mfc="none", color=c, alpha=0.35, ms=4)
        ax.errorbar(
            d[o],
            f["f2_m"][o],
            yerr=f["f2_se_m"][o],
            fmt="o-",
            color=c,
            ms=3,
            lw=0.8,
            elinewidth=0.8,
            label=f"{fr['label']}: fresh F2 ± SE (open: search F2, selection-biased)",
        )
        k = fr["sweet"]
        ax.plot([d[k]], [f["f2_m"][k]], "X", color=c, mec="k", ms=12, label=f"{fr['label']}: sweet spot")
    ax.set_xlabel("nominal distance [m]")
    ax.set_ylabel("F2 (eq 18) [m], lower is more robust")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
