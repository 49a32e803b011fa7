"""Accuracy and throughput against the RK4 step, per formulation and release set.

    python benchmarks/step_size.py [--n-ref 100] [--batch 4096] [--out benchmarks/results/step_size_<vector ISA>.json]

For each release set (``sweet``: Table 2's design perturbed within the Table 1 MC
ranges, the optimizer's late-run load; ``ga``: uniform in the GA box) it computes
the diffrax float64 reference on ``--n-ref`` releases, then for each formulation
and step: the worst and median |distance error| (float32) and the batched
throughput on ``--batch`` releases of the same set (2 CPU devices). It shows
where a larger step than the default would keep the error below 1 cm.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

use_cpu_devices(2)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from machine import machine_info, result_tag, write_json  # noqa: E402

from discus_jax.batch import XLA, make_batch_simulator  # noqa: E402
from discus_jax.reference import reference_flight  # noqa: E402
from discus_jax.solvers import BodyRK4, InertialLawsonRK4  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, SWEET_SPOT  # noqa: E402

STEPS = {"inertial": ("auto", 0.0025, 0.005, 0.01, 0.02), "body": (0.001, 0.002, 0.004)}


def solver_of(form: str, dt):
    if form == "body":
        return BodyRK4(dt=dt)
    return InertialLawsonRK4() if dt == "auto" else InertialLawsonRK4(step=dt)


def release_set(name: str, n: int) -> np.ndarray:
    if name == "sweet":
        rng = np.random.default_rng(0)
        return SWEET_SPOT + MC_HALF_WIDTH * (2 * rng.random((n, 14)) - 1)
    rng = np.random.default_rng(1)
    return GA_LOW + (GA_HIGH - GA_LOW) * rng.random((n, 14))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-ref", type=int, default=100)
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    out = args.out or Path(__file__).parent / "results" / f"step_size_{result_tag()}.json"
    print(
        f"== {platform.node()} cores {os.cpu_count()} jax {jax.__version__} devices {len(jax.devices())} "
        f"load {tuple(round(v, 2) for v in os.getloadavg())}"
    )
    jax.config.update("jax_enable_x64", True)
    ref_fn = jax.jit(lambda x: reference_flight(x).distance)
    results = {}
    for sname in ("sweet", "ga"):
        X = release_set(sname, max(args.n_ref, args.batch))
        t = time.perf_counter()
        ref = np.array([float(ref_fn(jnp.asarray(x, jnp.float64))) for x in X[: args.n_ref]])
        print(f"-- {sname}: reference on {args.n_ref} releases in {time.perf_counter() - t:.1f} s")
        for form, steps in STEPS.items():
            for dt in steps:
                sim = make_batch_simulator(solver=solver_of(form, dt), backend=XLA())  # float32
                d = np.asarray(sim(X[: args.n_ref]).distance, dtype=float)
                err = np.abs(d - ref)
                jax.block_until_ready(sim(X[: args.batch]).distance)  # compile for the batch shape
                t = time.perf_counter()
                jax.block_until_ready(sim(X[: args.batch]).distance)
                rate = args.batch / (time.perf_counter() - t)
                row = {"worst_cm": 100 * float(err.max()), "median_cm": 100 * float(np.median(err)), "traj_per_s": rate}
                results.setdefault(sname, {}).setdefault(form, {})[str(dt)] = row
                label = "auto    " if dt == "auto" else f"{dt * 1e3:5.2f} ms"
                print(
                    f"   {form:<9} dt {label}  worst {row['worst_cm']:7.3f} cm  median "
                    f"{row['median_cm']:7.4f} cm  {rate:9,.0f} traj/s",
                    flush=True,
                )
    meta = machine_info() | {"loadavg_end": list(os.getloadavg()), "n_ref": args.n_ref, "batch": args.batch}
    write_json(out, {"meta": meta, "results": results})
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
