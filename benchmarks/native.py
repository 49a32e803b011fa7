"""Native C kernel vs the XLA kernel, side by side in one run (float32, default step rule).

Usage::

    python benchmarks/native.py [--sweet N] [--ga N] [--threads T] [--out PATH]

On the two release sets of ``benchmarks/throughput.py`` (``sweet``: the Table 2 sweet
spot perturbed within the Table 1 MC ranges; ``ga``: uniform in the GA box) it measures

* trajectories/s of :func:`discus_jax.batch.make_batch_simulator` with ``backend="xla"``
  (sharded over 2 forced CPU devices, one per core) and ``backend="native"`` (the C
  kernel, ``T`` threads, default one per core): best of ``--reps`` calls after a warm-up;
* core-ns per throw-step: wall time x cores used / the steps the throws take (the native
  kernel's step counts; the XLA kernel's padded lanes also run, so its figure is per
  useful step), and the process CPU time (all threads) per step, which a shared machine
  inflates less; with aerodynamics and with them disabled (vacuum: what the loop itself
  costs), and the ratios;
* the native kernel's core-ns per throw-step with stall hysteresis (the shipped model's
  falling branch; the step split at the flow switch), and its ratio to the full model's;
* the worst |distance error| of both against the diffrax float64 reference on the first
  ``--n-ref`` releases of each set (cached in ``benchmarks/results/reference_cache.npz``).

and issue 22's per-step target for the CPU's vector ISA (one thread: <= 70 CPU-ns per
full-model step on AVX2, <= 40 on AVX-512; the other ISA's is recorded as not measured).
The CPU model, its vector ISA and the flags the kernel was built with are printed and
recorded (``benchmarks/machine.py``). On a machine shared with other jobs the figures are
noisy (the load average is printed and recorded). Writes JSON (default
``benchmarks/results/native_<vector ISA>.json``: give ``--out`` where another CPU's result has
that name).
"""

from __future__ import annotations

# Two CPU devices before anything initializes the JAX backend (the XLA side's setting).
from discus_jax.batch import XLA, Native, make_batch_simulator  # noqa: I001
from discus_jax.sharding import use_cpu_devices

N_CPU_DEVICES = 2
use_cpu_devices(N_CPU_DEVICES)

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import baselines as B  # noqa: E402
from machine import machine_info, result_tag, write_json  # noqa: E402

from discus_jax import aero  # noqa: E402
from discus_jax.native import build, default_threads, native_flight  # noqa: E402

HERE = Path(__file__).resolve().parent
REF_CACHE = HERE / "results" / "reference_cache.npz"
TARGETS = {"sweet_traj_per_s": 150_000, "ga_traj_per_s": 20_000, "tol_m": 0.01}
#: issue 22: CPU-ns per full-model step with one thread, by the CPU's vector ISA
CPU_NS_TARGETS = {"avx2": 70.0, "avx512f": 40.0}


def best_time(fn, X, reps):
    """Best wall time of ``fn(X)`` over ``reps`` calls after a warm-up, and the process CPU
    time (all threads) of that call."""
    out = fn(X)
    jax.block_until_ready(out.distance)  # warm-up (compiles)
    best = (float("inf"), float("inf"))
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn(X)
        jax.block_until_ready(out.distance)
        best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
    return best, out


def max_err(d, ref):
    d, ref = np.asarray(d, float), np.asarray(ref, float)
    ok = np.isfinite(d) & np.isfinite(ref)
    return float(np.max(np.abs(d[ok] - ref[ok]))) if ok.any() else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sweet", type=int, default=40_000, help="sweet-spot MC releases")
    ap.add_argument("--ga", type=int, default=8_000, help="GA-box releases")
    ap.add_argument("--threads", type=int, default=None, help="native threads (default: one per core)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--n-ref", type=int, default=100, help="releases per set checked against the reference")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    threads = a.threads or default_threads()
    cores = min(threads, os.cpu_count() or 1)
    print(f"load average {os.getloadavg()}, {os.cpu_count()} cores, native threads {threads}")
    info = machine_info()
    _, flags = build.load("float32")
    print(f"CPU {info['cpu_model']} {info['cpu_id']}, vector ISA {info['vector_isa']}")
    print(f"native kernel built with: {' '.join(flags)} ({info['native_kernel'].get('compiler')})")
    model = aero.default_model()
    vac = dataclasses.replace(model, enabled=False)
    hyst = aero.default_model(hysteresis=True)
    sets = {"sweet": B.sweet_spot_releases(a.sweet, 0), "ga": B.ga_box_releases(a.ga, 1)}
    rows = {}
    for name, X in sets.items():
        ref = B.reference_distances(X[: a.n_ref], REF_CACHE)
        row = {"n": len(X)}
        for load, m, backends in (
            ("full", model, ("native", "xla")),
            ("vacuum", vac, ("native", "xla")),
            ("hysteresis", hyst, ("native",)),
        ):
            steps = native_flight(jnp.asarray(X, jnp.float32), aero=m, threads=threads, with_steps=True)[1]
            n_steps = int(np.sum(np.asarray(steps, np.int64)))
            for backend in backends:
                sim = make_batch_simulator(aero=m, backend=Native(threads=threads) if backend == "native" else XLA())
                (t, cpu), fl = best_time(sim, X, a.reps)
                used = cores if backend == "native" else N_CPU_DEVICES
                r = {
                    "traj_per_s": len(X) / t,
                    "core_ns_per_step": t * used / n_steps * 1e9,
                    "cpu_ns_per_step": cpu / n_steps * 1e9,
                    "steps_per_throw": n_steps / len(X),
                    "wall_s": t,
                }
                if load == "full":
                    r["max_err_vs_reference_m"] = max_err(np.asarray(fl.distance)[: a.n_ref], ref)
                row[f"{backend}_{load}"] = r
                print(
                    f"{name:5s} {load:6s} {backend:6s}: {r['traj_per_s']:10,.0f} traj/s  "
                    f"{r['core_ns_per_step']:7.1f} core-ns/step (wall x cores), {r['cpu_ns_per_step']:7.1f} CPU-ns/step "
                    f"({r['steps_per_throw']:.0f} steps/throw)"
                    + (f"  max |err| {r['max_err_vs_reference_m'] * 100:.3f} cm" if load == "full" else ""),
                    flush=True,
                )
        row["speedup_full"] = row["native_full"]["traj_per_s"] / row["xla_full"]["traj_per_s"]
        row["speedup_vacuum"] = row["native_vacuum"]["traj_per_s"] / row["xla_vacuum"]["traj_per_s"]
        row["native_full_over_vacuum"] = (
            row["native_full"]["core_ns_per_step"] / row["native_vacuum"]["core_ns_per_step"]
        )
        row["native_hysteresis_over_full"] = (
            row["native_hysteresis"]["cpu_ns_per_step"] / row["native_full"]["cpu_ns_per_step"]
        )
        print(
            f"{name:5s} native/XLA: {row['speedup_full']:.1f}x (full), {row['speedup_vacuum']:.1f}x (vacuum); "
            f"native full/vacuum per step {row['native_full_over_vacuum']:.1f}x, "
            f"hysteresis/full per step (CPU) {row['native_hysteresis_over_full']:.2f}x"
        )
        rows[name] = row
    worst_ns = max(r["native_full"]["cpu_ns_per_step"] for r in rows.values())
    ns_targets = {}
    for isa, limit in CPU_NS_TARGETS.items():
        if info["vector_isa"] == isa and threads == 1:
            ns_targets[isa] = {"limit": limit, "measured": worst_ns, "met": worst_ns <= limit}
            print(f"target {isa}: <= {limit:.0f} CPU-ns per full-model step: {worst_ns:.1f} (worst set)")
        else:
            why = "--threads 1 only" if info["vector_isa"] == isa else f"this CPU's vector ISA is {info['vector_isa']}"
            ns_targets[isa] = {"limit": limit, "measured": None, "note": f"not measured ({why})"}
            print(f"target {isa}: <= {limit:.0f} CPU-ns per full-model step: not measured ({why})")
    print(
        f"targets: sweet {TARGETS['sweet_traj_per_s']:,} traj/s (native {rows['sweet']['native_full']['traj_per_s']:,.0f}), "
        f"GA {TARGETS['ga_traj_per_s']:,} traj/s (native {rows['ga']['native_full']['traj_per_s']:,.0f}), "
        f"<= {TARGETS['tol_m'] * 100:.0f} cm"
    )
    out = a.out or HERE / "results" / f"native_{result_tag()}.json"
    write_json(
        out,
        {
            "machine": info,
            "load_average": os.getloadavg(),
            "threads": threads,
            "flags": list(flags),
            "targets": TARGETS,
            "cpu_ns_targets": ns_targets,
            "sets": rows,
        },
    )
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
