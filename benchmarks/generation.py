"""Wall time of one optimization generation at the paper's scale, and of the whole study.

Usage::

    python benchmarks/generation.py [--steps 3] [--full [--generations 700] [--run-dir DIR]] [--out PATH]

The seed's study (section 4.1, 4.4; ``--preset paper``) is NSGA-II with a
population of 500 and 50 Monte-Carlo perturbations per candidate for F2 (eq 18),
700 generations: ``500 x (1 + 50) = 25,500`` offspring trajectories per generation.
With the survivors' resampling (``OptimizeConfig.resample_survivors``, the default)
the 500 parents are re-evaluated too: 51,000 per generation. ``--full`` also pays
the final re-evaluation of the front (``final_samples = 1000`` per member).

Default: build :class:`discus_jax.optimization.Optimizer` for
``OptimizeConfig(pop=500, mc_samples=50, generations=700)`` (the package's
defaults otherwise: ``inertial`` formulation at its default step, float32),
``opt.init_state()`` (compiles and evaluates the initial population), then time
``opt.step(state, g)`` for ``g = 1 .. steps + 1``; the first step is reported
separately (it compiles ask/tell) and excluded. Also times
:func:`~discus_jax.optimization.runner.front_metrics` (hypervolume, printed each
generation by ``run_optimization``). The 700-generation run is extrapolated as
``init + first step + 699 x (mean step + metrics)``.

``--full`` runs :func:`discus_jax.optimization.run_optimization` for real
(paper preset, ``--generations`` to shorten it) into a temporary folder (or
``--run-dir DIR``, kept for ``experiments/front_steps.py DIR``) and reports its
wall time.

Two CPU devices are forced, as in ``throughput.py``. JSON goes to
``benchmarks/results/generation_<vector ISA>.json`` (``..._full.json`` with ``--full``).
"""

from __future__ import annotations

from discus_jax.sharding import use_cpu_devices  # noqa: I001

use_cpu_devices(2)

import argparse  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402
from machine import machine_info, result_tag, write_json  # noqa: E402

from discus_jax.optimization import PRESETS, OptimizeConfig, Optimizer, run_optimization  # noqa: E402
from discus_jax.optimization.runner import front_metrics  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
TARGET_S = 300.0


def _fmt(s):
    s = float(s)
    if s < 120:
        return f"{s:.1f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.2f} h"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3, help="timed generations after the first (compile) one")
    ap.add_argument("--full", action="store_true", help="run run_optimization (paper preset) for real")
    ap.add_argument("--generations", type=int, default=None, help="with --full: generations (default 700)")
    ap.add_argument(
        "--run-dir",
        type=Path,
        default=None,
        help="with --full: keep the run's folder here (pareto.csv, history.csv, sweet_spot.json, ...)"
        " instead of a temporary one",
    )
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)

    paper = PRESETS["paper"]
    host = result_tag()
    info = machine_info()
    print(
        f"== machine: {info['host']}  {info['cpu_model']}  cores {info['cpu_count']}  jax {info['jax']}  "
        f"devices {info['devices']}  load {tuple(round(x, 2) for x in info['loadavg_start'])}",
        flush=True,
    )
    res = {"machine": info, "target_s": TARGET_S}

    if a.full:
        gens = a.generations or paper["generations"]
        cfg = OptimizeConfig(pop=paper["pop"], mc_samples=paper["mc_samples"], generations=gens)
        per_gen = Optimizer(cfg).evaluations_per_generation()
        print(
            f"== run_optimization: pop {cfg.pop}, mc_samples {cfg.mc_samples}, {gens} generations "
            f"({per_gen:,} trajectories per generation), formulation {cfg.formulation}",
            flush=True,
        )
        with tempfile.TemporaryDirectory() as td:
            run_dir = a.run_dir or Path(td) / "run"
            t0 = time.perf_counter()
            _, history, sweet = run_optimization(cfg, run_dir, progress=print)
            wall = time.perf_counter() - t0
        res["full"] = {
            "config": cfg.to_json(),
            "wall_s": wall,
            "history_wall_s": history[-1][-1],
            "run_dir": str(a.run_dir) if a.run_dir else None,
            "trajectories": history[-1][5],
            "traj_per_s": history[-1][5] / wall,
            "final_hypervolume": history[-1][1],
            "best_distance_m": history[-1][2],
            "sweet_spot": sweet,
            "meets_target": wall <= TARGET_S if gens == paper["generations"] else None,
        }
        print(
            f"\n== full run: {_fmt(wall)} wall ({res['full']['traj_per_s']:,.0f} traj/s); "
            f"final HV {history[-1][1]:.2f}, best {history[-1][2]:.2f} m"
            + (
                f"; target {_fmt(TARGET_S)} {'met' if wall <= TARGET_S else 'MISSED'}"
                if gens == paper["generations"]
                else ""
            )
        )
    else:
        cfg = OptimizeConfig(pop=paper["pop"], mc_samples=paper["mc_samples"], generations=paper["generations"])
        per_gen = Optimizer(cfg).evaluations_per_generation()
        print(
            f"== one generation: ({cfg.pop} offspring{f' + {cfg.pop} survivors' if cfg.resample_survivors else ''}) "
            f"x (1 + {cfg.mc_samples}) = {per_gen:,} trajectories, "
            f"formulation {cfg.formulation}, float32",
            flush=True,
        )
        t0 = time.perf_counter()
        opt = Optimizer(cfg)
        t_build = time.perf_counter() - t0
        t0 = time.perf_counter()
        state = jax.block_until_ready(opt.init_state())
        t_init = time.perf_counter() - t0
        print(f"  Optimizer() {t_build:.2f} s; init_state (compile + evaluate {per_gen:,}) {t_init:.2f} s", flush=True)
        steps, metrics = [], []
        for g in range(1, a.steps + 2):
            t0 = time.perf_counter()
            state = jax.block_until_ready(opt.step(state, g))
            ts = time.perf_counter() - t0
            t0 = time.perf_counter()
            hv, bd, bf2 = front_metrics(opt.population(state))
            tm = time.perf_counter() - t0
            steps.append(ts)
            metrics.append(tm)
            print(
                f"  step {g}: {ts:7.2f} s ({per_gen / ts:9,.0f} traj/s)  front_metrics {tm:.3f} s   "
                f"HV {hv:.2f}  best {bd:.2f} m{'   (first: compile, excluded)' if g == 1 else ''}",
                flush=True,
            )
        timed = steps[1:]
        mean_step = statistics.mean(timed)
        mean_metric = statistics.mean(metrics[1:])
        n_gen = cfg.generations
        est = t_init + steps[0] + metrics[0] + (n_gen - 1) * (mean_step + mean_metric)
        res["generation"] = {
            "config": cfg.to_json(),
            "trajectories_per_generation": per_gen,
            "optimizer_build_s": t_build,
            "init_state_s": t_init,
            "first_step_s": steps[0],
            "step_s": timed,
            "mean_step_s": mean_step,
            "median_step_s": statistics.median(timed),
            "front_metrics_s": metrics,
            "traj_per_s": per_gen / mean_step,
            "extrapolated_run_s": est,
            "generations": n_gen,
            "meets_target": est <= TARGET_S,
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        }
        print(
            f"\n== mean generation {mean_step:.2f} s ({per_gen / mean_step:,.0f} traj/s) + metrics {mean_metric:.3f} s"
        )
        print(
            f"== extrapolated {n_gen}-generation paper study: {_fmt(est)} "
            f"(target {_fmt(TARGET_S)}: {'met' if est <= TARGET_S else 'MISSED'}; "
            f"needs <= {TARGET_S / n_gen:.3f} s/generation = {per_gen * n_gen / TARGET_S:,.0f} traj/s)"
        )

    info["loadavg_end"] = list(os.getloadavg())
    out = a.out or RESULTS / (f"generation_{host}_full.json" if a.full else f"generation_{host}.json")
    write_json(out, res, default=str)
    print(f"  load at end {tuple(round(x, 2) for x in info['loadavg_end'])}; wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
