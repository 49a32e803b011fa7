"""Scaling: the optimizer's per-generation cost against the Monte-Carlo sample count,
and the XLA loop's floor (full model against vacuum).

Usage::

    python benchmarks/scaling.py [--quick] [--parts mc,floor] [--out PATH]

Two parts, on the package defaults (``InertialLawsonRK4()``, float32, ``discus_jax.defaults.CHUNK``
throws per chunk, 2 forced CPU devices, the XLA backend):

1. ``mc``: one robust evaluation (:func:`discus_jax.make_robust_evaluator`, the
   optimizer's per-generation call) of ``pop = 500`` candidates with ``n = 2 ... 100``
   Monte-Carlo samples each, i.e. ``pop x (1 + n)`` trajectories, for a population
   near the sweet spot and one spread over the GA box: wall time, trajectories/s and
   the time per trajectory relative to ``n = 50`` (what a larger ``--mc-samples``
   costs).
2. ``floor``: the batch simulator on all devices, 8,192 sweet-spot releases, the full
   model against the same simulator in vacuum (``AeroModel(enabled=False)``: no AoA,
   lookup, force or moment; the integrator, the Lawson rotation, the landing test and
   the drivers unchanged), timed in interleaved pairs. Each model's time divided by
   its own useful steps (real flight times) gives core-ns per throw-step, and the
   ceiling of trajectories/s that each cost allows at the full model's step count.

Timings: the fastest of 5 calls after a compile call. Printed and written as JSON
(default ``benchmarks/results/scaling_<vector ISA>.json``; ``..._quick.json`` with ``--quick``).
"""

from __future__ import annotations

from discus_jax.sharding import use_cpu_devices  # noqa: I001

use_cpu_devices(2)

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import os  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import baselines as B  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from machine import machine_info, result_tag, write_json  # noqa: E402

from discus_jax.batch import XLA, make_batch_simulator  # noqa: E402
from discus_jax.defaults import CHUNK  # noqa: E402
from discus_jax.robustness import make_robust_evaluator  # noqa: E402
from discus_jax.step_rule import AUTO_STEP, step_for  # noqa: E402
from discus_jax.throw import default_aero  # noqa: E402
from discus_jax.variables import Conditions, to_si  # noqa: E402

HERE = Path(__file__).resolve().parent
ALL_PARTS = {"mc", "floor"}
RESULTS = HERE / "results"


def timed(fn, *args, reps=5):
    """(fastest of ``reps`` calls after one compile call, last result). The VM's timings
    scatter by up to ~30 % between identical calls; noise only adds time, so the
    minimum is the reproducible figure."""
    out = fn(*args)
    jax.block_until_ready(out)
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn(*args)
        jax.block_until_ready(out)
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def steps_of(X, flight_time, conditions=Conditions()):
    h = np.asarray(jax.vmap(lambda x: step_for(to_si(x), conditions, AUTO_STEP))(jnp.asarray(X, jnp.float32)))
    return np.ceil(np.asarray(flight_time) / h), h


def part_mc(sets, pop, ns):
    out = {}
    for sname, pool in sets.items():
        X = pool[:pop].astype(np.float32)
        rows = {}
        for n in ns:
            ev = make_robust_evaluator(n=n, backend=XLA())
            t, _ = timed(ev, X, jax.random.key(0))
            thr = pop * (1 + n)
            rows[str(n)] = {"trajectories": thr, "seconds": t, "traj_per_s": thr / t}
            print(f"  mc {sname:5s} pop {pop} n {n:4d}: {thr:7d} throws  {t:7.3f} s  {thr / t:9.0f} traj/s", flush=True)
        ref = rows.get("50", rows[str(ns[-1])])
        for r in rows.values():
            r["time_per_traj_vs_n50"] = (r["seconds"] / r["trajectories"]) / (ref["seconds"] / ref["trajectories"])
        out[sname] = rows
    return out


def part_floor(sweet, reps=20):
    full = default_aero()
    X = sweet.astype(np.float32)
    sims = {
        "full": make_batch_simulator(aero=full, backend=XLA()),
        "vacuum": make_batch_simulator(aero=dataclasses.replace(full, enabled=False), backend=XLA()),
    }
    steps = {}
    for k, sim in sims.items():  # compile, and each model's own useful steps (real flight times)
        st, _ = steps_of(X, sim(X).flight_time)
        steps[k] = float(st.mean())
    ts = {k: [] for k in sims}
    for _ in range(reps):  # interleaved: slow drifts of the VM hit both alike
        for k, sim in sims.items():
            t0 = time.perf_counter()
            jax.block_until_ready(sim(X).distance)
            ts[k].append(time.perf_counter() - t0)
    n_dev = len(jax.devices())
    n = X.shape[0]
    core_ns = {k: n_dev * min(v) / (n * steps[k]) * 1e9 for k, v in ts.items()}
    per_step = {k: np.asarray(v) / steps[k] for k, v in ts.items()}
    ratio = float(np.median(per_step["vacuum"] / per_step["full"]))
    ref = steps["full"]
    out = {
        "n": n,
        "devices": n_dev,
        "traj_per_s": {k: n / min(v) for k, v in ts.items()},
        "useful_steps": steps,
        "core_ns_per_step": core_ns,
        "vacuum_over_full_median": ratio,
        "ceiling_traj_per_s": {k: n_dev / (v * 1e-9 * ref) for k, v in core_ns.items()},
        "budget_ns_per_step_for_1e5": n_dev / 1e5 / ref * 1e9,
    }
    for k in sims:
        print(
            f"  floor {k:6s}: {out['traj_per_s'][k]:9.0f} traj/s, {steps[k]:5.1f} useful steps per throw, "
            f"{core_ns[k]:6.1f} core-ns per throw-step -> {out['ceiling_traj_per_s'][k]:9.0f} traj/s at the full "
            f"model's {ref:.0f} steps",
            flush=True,
        )
    print(
        f"  floor: vacuum / full cost per throw-step, median of {reps} interleaved pairs: {ratio:.2f}; "
        f"100,000 traj/s needs <= {out['budget_ns_per_step_for_1e5']:.0f} core-ns per throw-step",
        flush=True,
    )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (smoke test, ~1 min)")
    ap.add_argument("--parts", default="mc,floor", help="comma-separated subset of the two parts")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    quick = a.quick
    parts = set(a.parts.split(","))
    if not parts <= ALL_PARTS:
        ap.error(f"--parts = {a.parts!r}: valid parts are {', '.join(sorted(ALL_PARTS))}")
    sets = {"sweet": B.sweet_spot_releases(16384, seed=0), "ga": B.ga_box_releases(16384, seed=1)}
    res = {"machine": machine_info(), "chunk": CHUNK}
    print(
        f"scaling on {res['machine']['cpu_model']} ({res['machine']['cpu_count']} cores), "
        f"{len(jax.devices())} devices, load {os.getloadavg()[0]:.2f}",
        flush=True,
    )
    if "mc" in parts:
        pop = 64 if quick else 500
        ns = (2, 10) if quick else (2, 5, 10, 25, 50, 100)
        print("1. Monte-Carlo samples (one robust evaluation of the population)", flush=True)
        res["mc"] = part_mc(sets, pop, ns)
        res["mc_pop"] = pop
    if "floor" in parts:
        print("2. the loop's floor: full model vs vacuum (batch simulator, all devices)", flush=True)
        res["floor"] = part_floor(sets["sweet"][: 1024 if quick else 8192], reps=6 if quick else 20)
    res["machine"]["loadavg_end"] = list(os.getloadavg())
    sub = "" if parts == ALL_PARTS else "_" + "_".join(sorted(parts))
    name = f"scaling_{result_tag()}{sub}{'_quick' if quick else ''}.json"
    path = write_json(a.out or RESULTS / name, res)
    print(f"wrote {path}  (load at end {os.getloadavg()[0]:.2f})")
    return res


if __name__ == "__main__":
    main()
