"""Trajectories per second: JAX batch simulator vs NumPy RK4 vs SciPy solve_ivp, and accuracy.

Usage::

    python benchmarks/throughput.py [--quick] [--max-batch N] [--out PATH]

One run measures, on the same two release sets,

* ``sweet``: the seed's Table 2 sweet spot perturbed uniformly within the Table 1
  MC ranges (the robust optimizer's typical load), and
* ``ga``: uniform in the Table 1 GA box,

1. JAX (:func:`discus_jax.batch.make_batch_simulator`, float32, sharded over the
   devices; on a CPU host 2 forced CPU devices) for batch sizes 1e2 ... 1e6 and both
   solvers at their default steps: steady-state trajectories/s (median over
   repeated calls), compile time (first call minus second call), peak RSS and the
   device's ``memory_stats()`` where it has them;
2. the NumPy RK4 baseline (:func:`baselines.numpy_rk4_batch`, float64, 2 ms, one
   core: NumPy elementwise code is single-threaded) and the SciPy baseline
   (:func:`baselines.scipy_solve_ivp_throw`, one throw at a time);
3. for every method the worst |distance error| against the diffrax Dopri8 float64
   reference (:func:`discus_jax.reference.reference_flight`) on the first
   ``n_ref/2`` releases of each set (200 in all; 40 with ``--quick``), computed once
   in a float64 subprocess and cached in ``benchmarks/results/reference_cache.npz``
   keyed by each release's hash.

Batch sizes whose estimated run time (from the previous size's rate) exceeds
``--budget-s`` are skipped and reported as such. Everything is printed and
written as JSON (default ``benchmarks/results/throughput_<vector ISA>.json``;
``..._quick.json`` with ``--quick``).
"""

from __future__ import annotations

# Two CPU devices before anything initializes the JAX backend.
from discus_jax.sharding import use_cpu_devices  # noqa: I001

N_CPU_DEVICES = 2
use_cpu_devices(N_CPU_DEVICES)

import argparse  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import baselines as B  # noqa: E402
import jax  # noqa: E402
import numpy as np  # noqa: E402
from machine import machine_info, result_tag, write_json  # noqa: E402

from discus_jax.batch import XLA, Native, make_batch_simulator  # noqa: E402
from discus_jax.defaults import CHUNK  # noqa: E402
from discus_jax.solvers import BodyRK4, InertialLawsonRK4  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
REF_CACHE = RESULTS / "reference_cache.npz"
TOL_M = 0.01
TARGETS = {
    "cpu_sweet_traj_per_s": 150_000,
    "cpu_ga_traj_per_s": 20_000,
    "vs_scipy": 10_000,
    "vs_numpy": 20,
    "gpu_traj_per_s": 20_000_000,
    "paper_study_s": 300,
}


#: Benchmarked variants: name -> (formulation, dt, solver, backend). "inertial" is the package
#: default solver (InertialLawsonRK4 with the per-throw step rule) on the XLA path, "native" the
#: same solver on the native C kernel (the commands' default on a CPU), "inertial-2.5ms" a
#: fixed-step counterpart.
VARIANTS = {
    "native": ("inertial", "auto", InertialLawsonRK4(), "native"),
    "inertial": ("inertial", "auto", InertialLawsonRK4(), "xla"),
    "inertial-2.5ms": ("inertial", 0.0025, InertialLawsonRK4(step=0.0025), "xla"),
    "body": ("body", BodyRK4().dt, BodyRK4(), "xla"),
}


def _dt_label(dt) -> str:
    return dt if isinstance(dt, str) else f"{dt:.4f}"


def rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def device_memory():
    try:
        st = jax.devices()[0].memory_stats()
    except Exception:  # noqa: BLE001
        return None
    if not st:
        return None
    keep = ("peak_bytes_in_use", "bytes_in_use", "bytes_limit")
    return {k: int(st[k]) for k in keep if k in st}


def _block(fl):
    fl.distance.block_until_ready()
    return fl


def time_calls(fn, X, min_total_s=1.0, max_reps=7, min_reps=1, first=None):
    """Median wall time of ``fn(X)`` over repeated calls (``first``: an already timed call to include)."""
    ts = [] if first is None else [first]
    out = None
    while len(ts) < min_reps or (sum(ts) < min_total_s and len(ts) < max_reps):
        t0 = time.perf_counter()
        out = fn(X)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), ts, out


def fmt_rate(r):
    return "      -" if r is None or not np.isfinite(r) else f"{r:12,.0f}"


def max_err(d, ref):
    d, ref = np.asarray(d, float), np.asarray(ref, float)
    both = np.isfinite(d) & np.isfinite(ref)
    mism = int(np.sum(np.isfinite(d) != np.isfinite(ref)))
    return (float(np.max(np.abs(d[both] - ref[both]))) if both.any() else float("nan")), mism


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced run for smoke-testing (<= ~2 min)")
    ap.add_argument("--max-batch", type=int, default=None, help="largest JAX batch (default 1e6; 1e3 with --quick)")
    ap.add_argument("--out", type=Path, default=None, help="JSON output path")
    ap.add_argument(
        "--budget-s",
        type=float,
        default=None,
        help="skip a JAX batch size whose estimated call time exceeds this (default 240 s; 15 s --quick); 0: never skip",
    )
    ap.add_argument(
        "--chunk",
        type=int,
        default=None,
        help="throws per vmapped chunk (default: package default on CPU, whole batch on GPU)",
    )
    ap.add_argument(
        "--formulations",
        default=None,
        help=f"comma-separated variants: {', '.join(VARIANTS)} (default all; without native off a CPU)",
    )
    a = ap.parse_args(argv)

    quick = a.quick
    max_batch = a.max_batch or (1_000 if quick else 1_000_000)
    sizes = [n for n in (100, 1_000, 10_000, 100_000, 1_000_000) if n <= max_batch]
    budget = a.budget_s if a.budget_s is not None else (15.0 if quick else 240.0)
    n_ref = 40 if quick else 200
    numpy_sizes = [1_000] if quick else [1_000, 10_000]
    numpy_sizes = [n for n in numpy_sizes if n <= max(max_batch, n_ref // 2)] or [n_ref // 2]
    n_scipy = 20 if quick else n_ref
    on_cpu = jax.default_backend() == "cpu"
    spec = a.formulations or ",".join(v for v in VARIANTS if on_cpu or VARIANTS[v][3] != "native")
    forms = [f.strip() for f in spec.split(",") if f.strip()]
    for f in forms:
        if f not in VARIANTS:
            ap.error(f"--formulations: {f!r} is not one of {', '.join(VARIANTS)}")
    host = result_tag()
    out_path = a.out or RESULTS / (f"throughput_{host}_quick.json" if quick else f"throughput_{host}.json")

    info = machine_info()
    gpu = info["platform"] != "cpu"
    chunk = a.chunk or (None if gpu else CHUNK)
    print("== machine")
    print(
        f"  host {info['host']}  cpu {info['cpu_model']}  cores {info['cpu_count']} (affinity {info['cpu_affinity']})"
    )
    print(f"  jax {info['jax']}  jaxlib {info['jaxlib']}  numpy {info['numpy']}  scipy {info['scipy']}")
    print(f"  devices {info['devices']}")
    print(f"  load average {tuple(round(x, 2) for x in info['loadavg_start'])}")
    print(
        f"  mode {'quick' if quick else 'full'}  sizes {sizes}  budget {budget:g} s/call  chunk {chunk or 'whole batch'}",
        flush=True,
    )

    n_pool = max(max(sizes), max(numpy_sizes), n_ref // 2, n_scipy // 2)
    sets = {"sweet": B.sweet_spot_releases(n_pool, seed=0), "ga": B.ga_box_releases(n_pool, seed=1)}
    half = n_ref // 2
    ref_X = np.concatenate([sets["sweet"][:half], sets["ga"][:half]])
    res: dict = {
        "machine": info,
        "config": {
            "quick": quick,
            "sizes": sizes,
            "budget_s": budget,
            "chunk": chunk,
            "n_ref": n_ref,
            "numpy_sizes": numpy_sizes,
            "n_scipy": n_scipy,
            "dtype": "float32",
            "dt": {f: VARIANTS[f][1] for f in forms},
            "numpy_dt": B.RK4_DT,
            "scipy": {"method": "RK45", "rtol": B.SCIPY_RTOL, "atol": B.SCIPY_ATOL},
            "release_sets": {
                "sweet": "SWEET_SPOT + U(-1,1) * MC_HALF_WIDTH, seed 0",
                "ga": "U(GA_LOW, GA_HIGH), seed 1",
            },
            "reference": "diffrax Dopri8 float64 rtol=atol=1e-11 (discus_jax.reference.reference_flight)",
        },
        "targets": TARGETS,
    }

    # ---- reference -------------------------------------------------------------------
    print(f"\n== reference: {n_ref} releases ({half} per set), cache {REF_CACHE.relative_to(HERE.parent)}", flush=True)
    t0 = time.perf_counter()
    ref = B.reference_distances(ref_X, REF_CACHE)
    ref_by_set = {"sweet": ref[:half], "ga": ref[half:]}
    print(
        f"  {time.perf_counter() - t0:.1f} s; landed {np.isfinite(ref).sum()}/{n_ref}; "
        f"distances {np.nanmin(ref):.2f} .. {np.nanmax(ref):.2f} m",
        flush=True,
    )
    res["reference"] = {"n": n_ref, "landed": int(np.isfinite(ref).sum()), "seconds": time.perf_counter() - t0}

    # ---- JAX ---------------------------------------------------------------------------
    res["jax"] = {}
    print("\n== JAX float32 batch simulator (make_batch_simulator)")
    print(
        f"  {'variant':<13} {'dt':>6} {'batch':>9} {'set':>6} {'traj/s':>12} {'call s':>8} {'compile s':>9} {'peak RSS MiB':>12}"
    )
    for form in forms:
        solver, native = VARIANTS[form][2], VARIANTS[form][3] == "native"
        dt_txt = _dt_label(VARIANTS[form][1])

        def simulator(chunk):
            """The variant's float32 batch simulator (XLA with ``chunk`` throws per vmapped chunk)."""
            return make_batch_simulator(solver=solver, backend=Native() if native else XLA(chunk=chunk or CHUNK))

        entry = {
            "formulation": VARIANTS[form][0],
            "dt": VARIANTS[form][1],
            "backend": VARIANTS[form][3],
            "sizes": {},
            "max_err_m": {},
            "landing_mismatch": {},
        }
        res["jax"][form] = entry
        est_rate = {}  # per release set, from the previous batch size
        err_done = False
        for n in sizes:
            rec = {}
            entry["sizes"][str(n)] = rec
            todo = [s_ for s_ in ("sweet", "ga") if not (budget > 0 and s_ in est_rate and n / est_rate[s_] > budget)]
            for s_ in ("sweet", "ga"):
                if s_ not in todo:
                    rec[s_] = {"skipped": f"estimated {n / est_rate[s_]:.0f} s per call > budget {budget:g} s"}
                    print(f"  {form:<13} {dt_txt:>6} {n:9d} {s_:>6}  skipped ({rec[s_]['skipped']})", flush=True)
            if not todo:
                rec["skipped"] = "all sets over budget"
                continue
            sim = simulator(chunk if not gpu or a.chunk else max(1, n // len(jax.devices())))
            dists = {}
            for k, sname in enumerate(todo):
                Xs = sets[sname][:n]
                if k == 0:  # compile time on the first set measured at this size
                    t0 = time.perf_counter()
                    _block(sim(Xs))
                    t_first = time.perf_counter() - t0
                    t0 = time.perf_counter()
                    fl = _block(sim(Xs))
                    t_second = time.perf_counter() - t0
                    med, ts, _ = time_calls(lambda X: _block(sim(X)), Xs, first=t_second)
                    rec["compile_s"] = max(0.0, t_first - t_second)
                    rec["first_call_s"] = t_first
                else:
                    med, ts, fl = time_calls(lambda X: _block(sim(X)), Xs)
                dists[sname] = np.asarray(fl.distance)
                rate = n / med
                est_rate[sname] = rate
                rec[sname] = {
                    "traj_per_s": rate,
                    "call_s": med,
                    "calls_s": ts,
                    "not_landed": int(np.sum(~np.isfinite(dists[sname]))),
                }
                comp = f"{rec['compile_s']:9.2f}" if k == 0 else " " * 9
                print(
                    f"  {form:<13} {dt_txt:>6} {n:9d} {sname:>6} {fmt_rate(rate)} {med:8.3f} {comp} {rss_mib():12.0f}",
                    flush=True,
                )
            rec["peak_rss_mib"] = rss_mib()
            rec["device_memory"] = device_memory()
            if not err_done and n >= half and len(dists) == 2:
                for sname in ("sweet", "ga"):
                    e, mm = max_err(dists[sname][:half], ref_by_set[sname])
                    entry["max_err_m"][sname] = e
                    entry["landing_mismatch"][sname] = mm
                entry["max_err_m"]["all"] = max(entry["max_err_m"].values())
                entry["err_from_batch"] = n
                err_done = True
            del sim
        rates = [
            r[s]["traj_per_s"]
            for r in entry["sizes"].values()
            for s in ("sweet", "ga")
            if s in r and "traj_per_s" in r[s]
        ]
        entry["best_traj_per_s"] = max(rates) if rates else None
        big = [
            int(k) for k, r in entry["sizes"].items() if all(s in r and "traj_per_s" in r[s] for s in ("sweet", "ga"))
        ]
        entry["largest_batch"] = max(big) if big else None  # largest size measured on both sets
        if not err_done:
            print(f"  (no batch >= {half}: errors for {form} not computed)")

    # ---- NumPy RK4 ---------------------------------------------------------------------
    print(f"\n== NumPy RK4 baseline (float64, dt {B.RK4_DT} s, 1 core)")
    res["numpy"] = {"dt": B.RK4_DT, "sizes": {}, "max_err_m": {}, "landing_mismatch": {}}
    for n in numpy_sizes:
        rec = {}
        res["numpy"]["sizes"][str(n)] = rec
        for sname in ("sweet", "ga"):
            t0 = time.perf_counter()
            d = B.numpy_rk4_batch(sets[sname][:n])
            t = time.perf_counter() - t0
            rec[sname] = {"traj_per_s": n / t, "call_s": t, "not_landed": int(np.sum(~np.isfinite(d)))}
            print(f"  batch {n:7d} {sname:>6} {fmt_rate(n / t)} traj/s  ({t:.2f} s)", flush=True)
            if n >= half and sname not in res["numpy"]["max_err_m"]:
                e, mm = max_err(d[:half], ref_by_set[sname])
                res["numpy"]["max_err_m"][sname] = e
                res["numpy"]["landing_mismatch"][sname] = mm
    if res["numpy"]["max_err_m"]:
        res["numpy"]["max_err_m"]["all"] = max(res["numpy"]["max_err_m"].values())
    big = max(numpy_sizes)
    res["numpy"]["traj_per_s"] = {s: res["numpy"]["sizes"][str(big)][s]["traj_per_s"] for s in ("sweet", "ga")}

    # ---- SciPy -------------------------------------------------------------------------
    print(f"\n== SciPy solve_ivp baseline (RK45, rtol {B.SCIPY_RTOL:g}, atol {B.SCIPY_ATOL:g}, one throw at a time)")
    res["scipy"] = {
        "method": "RK45",
        "rtol": B.SCIPY_RTOL,
        "atol": B.SCIPY_ATOL,
        "max_err_m": {},
        "landing_mismatch": {},
        "traj_per_s": {},
    }
    m = n_scipy // 2
    for sname in ("sweet", "ga"):
        X = sets[sname][:m]
        t0 = time.perf_counter()
        d = np.array([B.scipy_solve_ivp_throw(x) for x in X])
        t = time.perf_counter() - t0
        res["scipy"]["traj_per_s"][sname] = m / t
        e, mm = max_err(d, ref_by_set[sname][:m])
        res["scipy"]["max_err_m"][sname] = e
        res["scipy"]["landing_mismatch"][sname] = mm
        print(
            f"  {m:4d} throws {sname:>6} {fmt_rate(m / t)} traj/s  ({t:.2f} s, {t / m * 1e3:.0f} ms/throw)", flush=True
        )
    res["scipy"]["max_err_m"]["all"] = max(res["scipy"]["max_err_m"].values())
    res["scipy"]["n"] = 2 * m

    # ---- summary -----------------------------------------------------------------------
    print(f"\n== accuracy: worst |distance - diffrax float64| (releases: {n_ref} reference; SciPy: its {2 * m})")
    for name, e in [(f"jax {f} f32", res["jax"][f]["max_err_m"]) for f in forms] + [
        ("numpy RK4 f64", res["numpy"]["max_err_m"]),
        ("scipy RK45 f64", res["scipy"]["max_err_m"]),
    ]:
        if e:
            print(
                f"  {name:<20} sweet {e['sweet'] * 100:8.4f} cm   ga {e['ga'] * 100:8.4f} cm   "
                f"{'<= 1 cm' if e['all'] <= TOL_M else '> 1 cm !'}"
            )
    mism = {f"jax_{f}": res["jax"][f]["landing_mismatch"] for f in forms}
    mism.update(numpy=res["numpy"]["landing_mismatch"], scipy=res["scipy"]["landing_mismatch"])
    if any(v for d in mism.values() for v in d.values()):
        print(f"  landing mismatches vs reference (landed vs not): {mism}")

    print("\n== ratios (JAX at its largest measured batch / baseline, same release set)")
    res["ratios"] = {}
    for f in forms:
        lb = res["jax"][f]["largest_batch"]
        if lb is None:
            continue
        r = res["jax"][f]["sizes"][str(lb)]
        for sname in ("sweet", "ga"):
            jr = r[sname]["traj_per_s"]
            vn = jr / res["numpy"]["traj_per_s"][sname]
            vs = jr / res["scipy"]["traj_per_s"][sname]
            res["ratios"][f"{f}/{sname}"] = {"jax_batch": lb, "jax_traj_per_s": jr, "vs_numpy": vn, "vs_scipy": vs}
            print(f"  {f:<14} {sname:>6} batch {lb:8d}: {fmt_rate(jr)} traj/s   x{vn:8.1f} NumPy   x{vs:10.0f} SciPy")

    print("\n== targets (2-core CPU, float32, <= 1 cm; rates at each variant's largest batch)")
    res["target_check"] = {}
    for f in forms:
        e = res["jax"][f]["max_err_m"].get("all", float("nan"))
        sw, ga = res["ratios"].get(f"{f}/sweet"), res["ratios"].get(f"{f}/ga")
        if sw is None or ga is None:
            continue
        chk = {
            "sweet_traj_per_s": sw["jax_traj_per_s"],
            "ga_traj_per_s": ga["jax_traj_per_s"],
            "max_err_m": e,
            "sweet_ok": sw["jax_traj_per_s"] >= TARGETS["cpu_sweet_traj_per_s"],
            "ga_ok": ga["jax_traj_per_s"] >= TARGETS["cpu_ga_traj_per_s"],
            "accuracy_ok": bool(e <= TOL_M),
            "vs_numpy_ok": bool(min(sw["vs_numpy"], ga["vs_numpy"]) >= TARGETS["vs_numpy"]),
            "vs_scipy_ok": bool(sw["vs_scipy"] >= TARGETS["vs_scipy"]),
        }
        res["target_check"][f] = chk

        def ok(b):
            return "ok" if b else "MISSED"

        print(
            f"  {f:<14} sweet {sw['jax_traj_per_s']:10,.0f} traj/s (>= {TARGETS['cpu_sweet_traj_per_s']:,}) "
            f"{ok(chk['sweet_ok'])};  GA {ga['jax_traj_per_s']:9,.0f} (>= {TARGETS['cpu_ga_traj_per_s']:,}) "
            f"{ok(chk['ga_ok'])};  err {e * 100:.3f} cm {ok(chk['accuracy_ok'])};  "
            f"x{min(sw['vs_numpy'], ga['vs_numpy']):.1f} NumPy (>= {TARGETS['vs_numpy']}) {ok(chk['vs_numpy_ok'])};  "
            f"x{sw['vs_scipy']:,.0f} SciPy on sweet (>= {TARGETS['vs_scipy']:,}) {ok(chk['vs_scipy_ok'])}"
        )

    info["loadavg_end"] = list(os.getloadavg())
    res["peak_rss_mib"] = rss_mib()
    res["device_memory"] = device_memory()
    print(
        f"\n  peak RSS {res['peak_rss_mib']:.0f} MiB; device memory_stats {res['device_memory']}; "
        f"load average at end {tuple(round(x, 2) for x in info['loadavg_end'])}"
    )
    write_json(out_path, res)
    print(f"  wrote {out_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
