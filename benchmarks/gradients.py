"""Trajectory-gradients per second on the native kernel's tangents, beside its forward rate (issue 23).

Usage::

    python benchmarks/gradients.py [--n N] [--check-n M] [--threads T] [--out PATH]

In one run, on ``N`` releases near the sweet spot (Table 1's MC ranges) at refine's fixed step
(0.01 s, 8 s bound) and with the default step rule (20 s bound), float32 and float64: the forward rate
(trajectories per second of ``Native().flights``) and the gradient rate (trajectories per second with the
14 tangents of the design variables through the kernel's ``custom_jvp``: the batch's Jacobian as
``jax.jvp`` in the 14 unit directions, ``vmap``-ed, which is one kernel pass carrying all 14, as
``jax.grad`` of a batch objective is), best of 3 after a warm-up call, and the ratio (how many times a
gradient costs a forward trajectory). Beside it (fixed step) the same Jacobian row by row,
``jax.vmap(jax.jacfwd(...))`` of one design at a time, whose JAX side pads each row to a whole vector of 32
rows (``native._differentiable_kernel``) and so prepares the kernel's seeds 32 times over. Then the
agreement on ``M`` releases (half near the sweet spot, half in the GA box): the Jacobian of landing x, y,
flight time, maximum height and distance, relative to each row's largest entry, native against
``jax.jacfwd`` of :func:`discus_jax.simulate` (scan loop) in the same precision, and for float32 both
kernels against XLA's float64 Jacobian (which of the two float32 Jacobians is off, and in which design
variable). Writes JSON (default ``benchmarks/results/gradients_<vector ISA>.json``) and its table.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from machine import machine_info, result_tag, write_json  # noqa: E402

from discus_jax.batch import Native  # noqa: E402
from discus_jax.solvers import DEFAULT_SOLVER, InertialLawsonRK4, Solver  # noqa: E402
from discus_jax.throw import Scan, default_aero, simulate  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, NAMES, SWEET_SPOT, Conditions  # noqa: E402

SOLVER = InertialLawsonRK4(step=0.01)
T_MAX = 8.0


def outputs(fl):
    return jnp.stack([fl.x, fl.y, fl.flight_time, fl.max_height, jnp.where(fl.landed, fl.distance, 0.0)], -1)


def best_of(fn, x, k=3) -> float:
    jax.block_until_ready(fn(x))
    ts = []
    for _ in range(k):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(x))
        ts.append(time.perf_counter() - t0)
    return min(ts)


def rates(n: int, threads: int | None, dtype, solver: Solver = SOLVER, t_max: float = T_MAX, per_row=False) -> dict:
    cond, model, be = Conditions(), default_aero(), Native(threads=threads)
    X = jnp.asarray(SWEET_SPOT + np.random.default_rng(0).uniform(-1, 1, (n, 14)) * MC_HALF_WIDTH, dtype)

    def flights(X):
        return outputs(be.flights(X, cond, model, solver=solver, t_max=t_max))

    def jac(X):  # the per-row Jacobians [n, 5, 14]: one kernel pass with the 14 tangents
        eye = jnp.eye(14, dtype=X.dtype)
        return jax.vmap(lambda e: jax.jvp(flights, (X,), (jnp.broadcast_to(e, X.shape),))[1], out_axes=-1)(eye)

    tf, tg = best_of(jax.jit(flights), X), best_of(jax.jit(jac), X)
    res = {"n": n, "forward_traj_per_s": n / tf, "gradient_traj_per_s": n / tg, "ratio": tg / tf}
    if per_row:  # the same Jacobians one design at a time (each row padded to 32 on the JAX side)
        row = jax.jit(jax.vmap(jax.jacfwd(lambda x: flights(x[None])[0])))
        res["per_row_traj_per_s"] = n / best_of(row, X)
    return res


def relative(J, ref):
    """|J - ref| relative to each row's largest entry of ``ref``."""
    return np.abs(J - ref) / (np.max(np.abs(ref), axis=-1, keepdims=True) + 1e-30)


def agreement(m: int) -> dict:
    """Native against XLA on ``m`` releases, float64 and float32 (each in its own precision), and the float32
    Jacobians of both kernels against XLA's float64 one."""
    cond, model, be = Conditions(), default_aero(), Native()
    rng = np.random.default_rng(1)
    X = np.concatenate(
        [SWEET_SPOT + rng.uniform(-1, 1, (m - m // 2, 14)) * MC_HALF_WIDTH, rng.uniform(GA_LOW, GA_HIGH, (m // 2, 14))]
    )
    nat = jax.jit(
        jax.vmap(jax.jacfwd(lambda x: outputs(be.flights(x[None], cond, model, solver=SOLVER, t_max=T_MAX))[0]))
    )
    one = jax.jacfwd(lambda x: outputs(simulate(x, cond, model, solver=SOLVER, t_max=T_MAX, loop=Scan())))
    xla = jax.jit(lambda X: jax.lax.map(one, X))
    J = {}
    for name, dt in (("float64", jnp.float64), ("float32", jnp.float32)):
        Xj = jnp.asarray(X, dt)
        J[name] = np.asarray(nat(Xj), np.float64), np.asarray(xla(Xj), np.float64)
    res = {}
    for name in ("float64", "float32"):
        Jn, Jx = J[name]
        rel = relative(Jn, Jx)
        res[name] = {
            "releases": m,
            "max_relative": float(rel.max()),
            "median_relative": float(np.median(rel)),
            "finite": bool(np.isfinite(Jn).all()),
        }
    ref = J["float64"][1]
    for who, Jf in (("native", J["float32"][0]), ("xla", J["float32"][1])):
        rel = relative(Jf, ref)
        worst = np.unravel_index(rel.argmax(), rel.shape)
        res["float32"][f"{who}_vs_float64"] = float(rel.max())
        res["float32"][f"{who}_vs_float64_worst"] = {"release": int(worst[0]), "variable": NAMES[worst[2]]}
        res["float32"][f"{who}_vs_float64_over_1e-3"] = int(np.sum(rel.max(axis=(1, 2)) > 1e-3))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=4096, help="releases timed")
    ap.add_argument("--check-n", type=int, default=1000, help="releases checked against XLA (0: none)")
    ap.add_argument("--threads", type=int, default=None, help="kernel threads (default: one per core)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    res: dict = {"machine": machine_info(), "load_average": os.getloadavg(), "threads": args.threads, "tangents": 14}
    res["step_s"], res["t_max_s"] = SOLVER.step, T_MAX
    for name, dt in (("float32", jnp.float32), ("float64", jnp.float64)):
        r = rates(args.n, args.threads, dt, per_row=True)
        rule = rates(args.n, args.threads, dt, DEFAULT_SOLVER, 20.0)
        r["step_rule"] = rule
        print(f"{name}, step rule: forward {rule['forward_traj_per_s']:,.0f} traj/s, gradients "
              f"{rule['gradient_traj_per_s']:,.0f} traj/s, ratio {rule['ratio']:.1f}", flush=True)  # fmt: skip
        print(f"{name}, fixed step: forward {r['forward_traj_per_s']:,.0f} traj/s, gradients (14 tangents) "
              f"{r['gradient_traj_per_s']:,.0f} traj/s, ratio {r['ratio']:.1f} (row by row: "
              f"{r['per_row_traj_per_s']:,.0f} traj/s); load {os.getloadavg()[0]:.1f}", flush=True)  # fmt: skip
        res[name] = r
    targets = {"float64": 1e-6, "float32": 1e-3}
    if args.check_n:
        agree = agreement(args.check_n)
        for name in ("float64", "float32"):
            a = agree[name]
            a["limit"] = targets[name]
            a["met"] = a["max_relative"] <= targets[name] and a["finite"]
            print(f"{name}: native vs XLA on {a['releases']} releases, max relative {a['max_relative']:.2e} "
                  f"(<= {targets[name]:g}: {'met' if a['met'] else 'missed'})", flush=True)  # fmt: skip
            res[name]["agreement"] = a
        a = agree["float32"]
        for who in ("native", "xla"):
            w = a[f"{who}_vs_float64_worst"]
            print(f"float32 {who} vs XLA float64: max relative {a[f'{who}_vs_float64']:.2e} (release {w['release']}, "
                  f"d/d {w['variable']}; {a[f'{who}_vs_float64_over_1e-3']} releases over 1e-3)", flush=True)  # fmt: skip
    res["load_average_end"] = os.getloadavg()
    out = args.out or HERE / "results" / f"gradients_{result_tag()}.json"
    write_json(out, res)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
