"""The commands a user runs, timed from outside: each a fresh process, start-up, compile and files included.

    python benchmarks/commands.py [--paper] [--out results/commands_TAG.json]

* ``discus-jax simulate`` (the README's throw);
* ``discus-jax optimize --preset quick`` (a front), then ``refine`` (40 steps from its sweet spot),
  ``sensitivity`` (of its sweet spot) and ``refine --front`` (every member of it): issue 23's
  derivatives from outside;
* ``discus-jax sweep`` over a 408,000-throw grid around Table 2's design and over a 2,000-throw
  one, and over 102,000 and 2,000 uniform GA-box designs: the differences of the wall times give
  the throughput a long sweep reaches from outside (start-up and compilation cancel);
* with ``--paper``, ``discus-jax optimize --preset paper`` (the seed's scale with the search's
  estimator of eq 18; minutes).

The package's modules are byte-compiled first (``compileall``, as ``pip install`` does; an
environment with ``PYTHONDONTWRITEBYTECODE`` set would otherwise compile them anew in every
process, about 1.2 s of each start-up). JAX's compilation cache is emptied (a new folder) before
the first round and kept for the second: the first round is a first run on a machine, the second a run after it (the native
kernel's build is cached in both). The table (``.md``) is written beside the JSON
(``benchmarks/tables.py``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import machine
import tables

HERE = Path(__file__).resolve().parent
GRID_LARGE = ["--grid", "gamma=30:45:680", "--grid", "pitch=25:40:600"]  # 408,000 throws around Table 2
GRID_SMALL = ["--grid", "gamma=30:45:40", "--grid", "pitch=25:40:50"]  # 2,000


def _dj() -> list[str]:
    exe = Path(sys.executable).with_name("discus-jax")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "discus_jax.cli"]


def timed(args: list[str], env: dict, cwd: Path) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(_dj() + args, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"discus-jax {' '.join(args)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return wall


def in_process(diffs: list[dict]) -> list[dict]:
    """The same long sweeps' throws in this process, warm (the second of two calls): the batch
    simulator the command builds (its defaults: float32, the default solver, ``Auto()``), its
    ``in_chunks`` as the command calls it; beside each, the rate from outside as a share of it."""
    from discus_jax.batch import make_batch_simulator
    from discus_jax.sweep import grid_designs, parse_grid, random_designs
    from discus_jax.variables import SWEET_SPOT

    sim = make_batch_simulator()
    sets = {
        "grid: 408k minus 2k": grid_designs(SWEET_SPOT, [parse_grid(GRID_LARGE[1]), parse_grid(GRID_LARGE[3])]),
        "GA box: 102k minus 2k": random_designs(102_000, 0),
    }
    out = []
    for d in diffs:
        X = sets[d["label"]]
        for _ in range(2):
            t0 = time.perf_counter()
            sim.in_chunks(X)
            wall = time.perf_counter() - t0
        rate = len(X) / wall
        out.append(
            {
                "label": d["label"].split(":")[0] + f": {len(X):,} throws in process",
                "throws": len(X),
                "wall_s": wall,
                "throws_per_s": rate,
                "outside_share": d["throws_per_s"] / rate,
                "backend": type(sim.backend).__name__,
            }
        )
        print(f"in process, {out[-1]['label']}: {rate:,.0f} throws/s (outside: {100 * out[-1]['outside_share']:.0f} %)")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paper", action="store_true", help="also time optimize --preset paper (several minutes)")
    ap.add_argument("--rounds", type=int, default=2, help="rounds: the first with an empty compilation cache")
    ap.add_argument("--out", type=Path, default=None, help="JSON (default results/commands_<cpu>.json)")
    a = ap.parse_args(argv)
    info = machine.machine_info()
    out = a.out or HERE / "results" / f"commands_{info.get('vector_isa') or 'cpu'}.json"
    work = Path(tempfile.mkdtemp(prefix="dj_commands_"))
    cache = work / "jax_cache"
    env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(cache))
    env.pop("XLA_FLAGS", None)
    import discus_jax

    subprocess.run([sys.executable, "-m", "compileall", "-q", str(Path(discus_jax.__file__).parent)], check=True)
    plan = [
        ("simulate", ["simulate"], 1, "one throw, the README's"),
        ("optimize quick", ["optimize", "--preset", "quick", "--quiet", "--out", "{d}/q"], 66_368, "a front: pop 64, 30 generations, n = 16, survivors resampled (+ the fresh front)"),
        ("refine", ["refine", "--from", "{d}/q/sweet_spot.json", "--objective", "expected-legal", "--steps", "40", "--quiet", "--out", "{d}/rf"], None, "40 Adam steps from the quick front's sweet spot (float64, native tangents)"),
        ("sensitivity", ["sensitivity", "--from", "{d}/q/sweet_spot.json"], None, "the quick front's sweet spot (float64, native tangents)"),
        ("refine front", ["refine", "--front", "{d}/q/pareto.csv", "--quiet", "--out", "{d}/rff"], None, "every member of the quick front, then the fronts' fresh hypervolumes"),
        ("sweep grid 408k", ["sweep", *GRID_LARGE, "--out", "{d}/g.npz"], 408_000, "Table 2's design, gamma x pitch"),
        ("sweep grid 2k", ["sweep", *GRID_SMALL, "--out", "{d}/s.npz"], 2_000, ""),
        ("sweep GA 102k", ["sweep", "--random", "102000", "--out", "{d}/r.npz"], 102_000, "uniform in the GA box"),
        ("sweep GA 2k", ["sweep", "--random", "2000", "--out", "{d}/r2.npz"], 2_000, ""),
        ("sweep grid 408k, CSV", ["sweep", *GRID_LARGE, "--out", "{d}/g.csv"], 408_000, "the same, written as CSV"),
    ]  # fmt: skip
    if a.paper:
        plan.append(
            (
                "optimize paper",
                ["optimize", "--preset", "paper", "--quiet", "--out", "{d}/p"],
                17_512_500,
                "the default paper study: pop 500 x 700 generations, n = 24 Sobol', survivors resampled",
            )
        )
    rounds = []
    for k in range(a.rounds):
        if k == 0 and cache.exists():
            shutil.rmtree(cache)
        d = work / f"round{k}"
        d.mkdir()
        res = {}
        for name, args, _throws, _note in plan:
            if name == "optimize paper" and k > 0:
                continue
            wall = timed([s.format(d=d) for s in args], env, work)
            res[name] = wall
            print(f"round {k} ({'empty' if k == 0 else 'warm'} cache): {name:22s} {wall:8.1f} s", flush=True)
        rounds.append(res)
    last = rounds[-1]
    cmds = []
    for name, args, throws, note in plan:
        wall = last.get(name, rounds[0].get(name))
        first = rounds[0][name]
        cmds.append(
            {
                "command": "discus-jax " + " ".join(args).replace("{d}/", ""),
                "name": name,
                "wall_s": wall,
                "first_run_s": first,
                "throws": throws,
                "throws_per_s": throws / wall if throws and throws > 1 else None,
                "note": note + (f"; first run (empty cache) {first:.1f} s" if len(rounds) > 1 else ""),
            }
        )
    diffs = []
    for big, small, label in (
        ("sweep grid 408k", "sweep grid 2k", "grid: 408k minus 2k"),
        ("sweep GA 102k", "sweep GA 2k", "GA box: 102k minus 2k"),
    ):
        n = {"grid": 406_000, "GA b": 100_000}[label[:4]]
        dw = last[big] - last[small]
        diffs.append({"label": label, "wall_s": dw, "throws": n, "throws_per_s": n / dw if dw > 0 else float("inf"),
                      "note": "the long sweep's rate from outside (start-up and compile cancel)"})  # fmt: skip
    kernel = in_process(diffs)
    res = {
        "machine": info,
        "kernel_in_process": kernel,
        "loadavg_end": list(os.getloadavg()),
        "rounds": rounds,
        "commands": cmds,
        "differences": diffs,
        "compilation_cache": "emptied before the first of two rounds; the table gives the second (the first in its notes)",
    }
    shutil.rmtree(work, ignore_errors=True)
    path = machine.write_json(out, res)
    print(f"wrote {path} and {tables.write(path, res)}")
    for d in diffs:
        print(f"{d['label']}: {d['throws_per_s']:,.0f} throws/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
