"""One short, prepared accelerator run: trajectories/s of the batch simulator on a GPU.

Usage (on the lent machine, e.g. ``timeout 480 python benchmarks/gpu.py``)::

    python benchmarks/gpu.py [--sizes 1e4,1e5,1e6,1e7] [--chunks-per-device 1,4]
                             [--budget-s 60]
                             [--out benchmarks/results/gpu_<host>.json]

For the default solver (``InertialLawsonRK4`` with the per-throw step rule) and at a fixed 2.5 ms, float32, on the two release sets of
``throughput.py`` (``sweet``, ``ga``): trajectories/s per batch size and per
chunking (each device's share split into K chunks after sorting by expected step count; K = 1
is one vmapped while loop per device), compile time, device memory, and the
worst distance error on the 200 releases cached in
``benchmarks/results/reference_cache.npz`` (diffrax float64; nothing is
recomputed on the device, a missing cache entry is an error). A size whose
estimated call time (from the previous size's rate) exceeds ``--budget-s`` is
skipped, and the run stops at ``--total-s`` so it fits the device lease. Every
line is printed as soon as it is measured, and the JSON is rewritten after each
size, so a run cut short keeps what it measured.

Runs on CPU too (then it measures the CPU devices): ``tests/test_benchmarks.py``
runs it at tiny sizes so that it is known to work before a GPU is lent.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import baselines as B
import jax
import numpy as np
from machine import machine_info, write_json

from discus_jax.batch import XLA, make_batch_simulator
from discus_jax.solvers import InertialLawsonRK4

HERE = Path(__file__).resolve().parent
REF_CACHE = HERE / "results" / "reference_cache.npz"
VARIANTS = {"inertial": ("auto", InertialLawsonRK4()), "inertial-2.5ms": (0.0025, InertialLawsonRK4(step=0.0025))}
TARGET = 20_000_000  # traj/s on one H100-class GPU (issue 4)


def _sizes(text: str) -> list[int]:
    try:
        out = [int(float(t)) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--sizes {text!r}: give comma-separated counts such as 1e4,1e5") from None
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"--sizes {text!r}: counts must be >= 1")
    return sorted(out)


def _ints(text: str) -> list[int]:
    try:
        out = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give comma-separated whole numbers") from None
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: values must be >= 1")
    return out


def _memory():
    try:
        st = jax.devices()[0].memory_stats() or {}
    except Exception:  # noqa: BLE001
        return None
    return {k: int(st[k]) for k in ("peak_bytes_in_use", "bytes_in_use", "bytes_limit") if k in st} or None


def _reference(n_ref: int):
    """The cached reference of throughput.py's first n_ref/2 releases of each set."""
    half = n_ref // 2
    X = np.concatenate([B.sweet_spot_releases(half, seed=0), B.ga_box_releases(half, seed=1)])
    if not REF_CACHE.exists():
        raise SystemExit(f"{REF_CACHE} is missing: run benchmarks/throughput.py on a CPU host first")
    z = np.load(REF_CACHE)
    known = dict(zip(z["keys"].tolist(), z["distance"].tolist()))
    keys = [B._row_key(r) for r in np.asarray(X, float)]
    missing = sum(k not in known for k in keys)
    if missing:
        raise SystemExit(f"{REF_CACHE} lacks {missing} of the {n_ref} releases: run benchmarks/throughput.py first")
    return X, np.array([known[k] for k in keys])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=_sizes, default=_sizes("1e4,1e5,1e6,1e7"))
    ap.add_argument("--chunks-per-device", type=_ints, default=[1, 4])
    ap.add_argument("--budget-s", type=float, default=60.0, help="skip a size estimated to take longer per call")
    ap.add_argument("--total-s", type=float, default=420.0, help="stop starting new measurements after this")
    ap.add_argument("--n-ref", type=int, default=200)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    configs = [(name, dt, solver, k) for name, (dt, solver) in VARIANTS.items() for k in a.chunks_per_device]
    t_start = time.perf_counter()
    info = machine_info()
    host = platform.node() or "host"
    out = a.out or HERE / "results" / f"gpu_{host}.json"
    n_dev = len(jax.devices())
    print(f"== {info['platform']} x{n_dev} ({info['device_kind']}), jax {info['jax']}, host {host}", flush=True)
    Xr, ref = _reference(a.n_ref)
    half = a.n_ref // 2
    pool = max(a.sizes)
    sets = {"sweet": B.sweet_spot_releases(pool, seed=0), "ga": B.ga_box_releases(pool, seed=1)}
    res = {"machine": info, "target_traj_per_s": TARGET, "runs": []}

    def save():
        write_json(out, res)

    print(
        f"  {'variant':<15} {'driver':<6} {'K':>2} {'batch':>9} {'set':>6} {'traj/s':>14} {'call s':>8} {'compile s':>9}  worst err",
        flush=True,
    )
    for name, dt, solver, k in configs:
        rate = {}
        for n in a.sizes:
            if time.perf_counter() - t_start > a.total_s:
                print(f"  stopping: --total-s {a.total_s:g} s reached", flush=True)
                save()
                return 0
            per_dev = -(-n // n_dev)
            sim = make_batch_simulator(solver=solver, backend=XLA(chunk=max(1, -(-per_dev // k))))
            for sname in ("sweet", "ga"):
                tag = f"  {name:<15} {k:2d} {n:9d} {sname:>6}"
                if sname in rate and n / rate[sname] > a.budget_s:
                    print(f"{tag}  skipped (est. {n / rate[sname]:.0f} s)", flush=True)
                    continue
                X = sets[sname][:n]
                t0 = time.perf_counter()
                jax.block_until_ready(sim(X).distance)
                t1 = time.perf_counter()
                fl = sim(X)
                jax.block_until_ready(fl.distance)
                t2 = time.perf_counter()
                rate[sname] = n / (t2 - t1)
                err = None
                if n >= half:
                    idx = slice(0, half) if sname == "sweet" else slice(half, 2 * half)
                    d = np.asarray(sim(Xr[idx]).distance, float)
                    err = float(np.nanmax(np.abs(d - ref[idx])))
                row = {
                    "variant": name,
                    "dt": dt,
                    "chunks_per_device": k,
                    "batch": n,
                    "set": sname,
                    "traj_per_s": rate[sname],
                    "call_s": t2 - t1,
                    "compile_s": max(0.0, (t1 - t0) - (t2 - t1)),
                    "worst_err_m": err,
                    "device_memory": _memory(),
                }
                res["runs"].append(row)
                e_txt = "" if err is None else f"{err * 100:.3f} cm"
                print(f"{tag} {rate[sname]:14,.0f} {t2 - t1:8.3f} {row['compile_s']:9.2f}  {e_txt}", flush=True)
                save()
            del sim
    best = max((r["traj_per_s"] for r in res["runs"]), default=0.0)
    res["best_traj_per_s"] = best
    save()
    print(f"== best {best:,.0f} traj/s (target {TARGET:,} on an H100-class GPU); wrote {out}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
