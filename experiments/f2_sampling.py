"""The seed's Fig. 7 study: how much does the estimate of F2 (eq 18) scatter with n?

Seo & Takaoka (2014, section 4.4) estimated F2 ten times at a candidate with
FD_candidate = 78 m and found a standard deviation among the ten trials of
0.29 m with n = 50 and 0.025 m with n = 10,000 (plain Monte Carlo).

Here, for each perturbation sampler (mc, sobol, lhs) and n in {50, 10,000},
the ten trials are one call of the jitted robust evaluator on a population of
ten copies of the same design (crn off: every copy draws its own δ set, so the
ten F2 values are ten independent estimates).

The candidate: the Table 2 design flies 76.4 m in this model (inertial
formulation, float32). A short (1 + λ) hill climb from it, in steps of a few
Table 1 MC half-widths within the GA box, stops at the first generation that
reaches 78 m; the evaluated in-sector design whose distance is closest to
78 m is the candidate.

Samples to match plain MC at n = 10,000 (the issue's question): every sampler is also run
on a ladder of n (``--ladder``, ten trials each), and the sd of its ten estimates is fitted
by a power law ``sd = c n^b`` (least squares on log-log over the ladder). Its n to match is
where the fit reaches the target, plain MC's *measured* sd at n = 10,000 (``--match-n``); the
log-log linear interpolation between the two ladder rungs that bracket the target is given
beside it. The sd of ten estimates is itself uncertain by about 1/sqrt(2 (10 - 1)) = 24 %
(normal theory), so a single rung scatters and the fit, which uses every rung, is the
reported figure; with a slope near -1/2 a 24 % error in the sd is a factor of about 1.5 in n.

Usage::

    python experiments/f2_sampling.py [--quick]   # writes experiments/results/f2_sampling.{json,md,png}
    python experiments/f2_sampling.py --tables    # writes f2_sampling.md again from the stored JSON
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

N_DEVICES = use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax  # noqa: E402
import numpy as np  # noqa: E402
from common import TABLES_HELP, command, machine, md_table, num, pct, stored, table_line, write_markdown  # noqa: E402

from discus_jax.batch import BACKENDS, make_batch_simulator  # noqa: E402
from discus_jax.robustness import make_robust_evaluator  # noqa: E402
from discus_jax.samplers import SAMPLERS, sampler_from_name  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, NAMES, SWEET_SPOT, as_dict  # noqa: E402

SEED_PAPER = {"candidate_distance_m": 78.0, "sd_n50_m": 0.29, "sd_n10000_m": 0.025, "sampler": "mc"}


def find_candidate(
    target: float, lam: int = 256, max_rounds: int = 40, sigma: float = 1.0, tol: float = 0.25, seed: int = 0
):
    """(1 + λ) hill climb from the Table 2 design towards ``target`` metres.

    Steps are Gaussian with standard deviation ``sigma`` Table 1 MC half-widths per
    variable, clipped to the GA box; the climb stops at the first round whose best
    throw reaches ``target``. Of all evaluated in-sector designs within ``tol`` m of
    ``target``, the one nearest the Table 2 design (rms offset in MC half-widths) is
    returned: ``(x, distance, log)``.
    """
    sim = make_batch_simulator()  # float32
    rng = np.random.default_rng(seed)
    x = SWEET_SPOT.astype(float).copy()
    fl = sim(x[None])
    best = float(fl.distance[0])
    log = {
        "start_distance_m": best,
        "rounds": 0,
        "evaluated": 1,
        "lambda": lam,
        "sigma_mc_half_widths": sigma,
        "tolerance_m": tol,
    }
    pool_x, pool_d = [x.copy()], [best]
    for rnd in range(1, max_rounds + 1):
        cand = x + rng.normal(size=(lam, len(NAMES))) * sigma * MC_HALF_WIDTH
        cand = np.clip(cand, GA_LOW, GA_HIGH)
        fl = sim(cand)
        ok = np.asarray(fl.in_sector)
        d = np.where(ok, np.asarray(fl.distance, dtype=float), -np.inf)
        log["evaluated"] += lam
        pool_x.extend(cand[ok])
        pool_d.extend(d[ok])
        i = int(np.argmax(d))
        if d[i] > best:
            x, best = cand[i].copy(), float(d[i])
        log["rounds"] = rnd
        if best >= target:
            break
    pool_x, pool_d = np.asarray(pool_x), np.asarray(pool_d)
    log["best_distance_found_m"] = best
    near = np.abs(pool_d - target) <= tol
    if not near.any():
        j = int(np.argmin(np.abs(pool_d - target)))
    else:
        off = np.sqrt(np.mean(((pool_x - SWEET_SPOT) / MC_HALF_WIDTH) ** 2, axis=1))
        j = int(np.argmin(np.where(near, off, np.inf)))
    return pool_x[j], float(pool_d[j]), log


def trials(x, n: int, sampler: str, n_trials: int, seed: int, backend: str = "auto"):
    ev = make_robust_evaluator(n=n, sampler=sampler_from_name(sampler, seed), backend=BACKENDS[backend]())  # float32
    X = np.tile(x, (n_trials, 1)).astype(np.float32)
    key = jax.random.fold_in(jax.random.key(seed), n)
    t0 = time.perf_counter()
    r = jax.block_until_ready(ev(X, key))  # includes compilation
    t_first = time.perf_counter() - t0
    f2 = np.asarray(r.f2, dtype=float)
    return {
        "sampler": sampler,
        "n": n,
        "f2_trials_m": [round(float(v), 6) for v in f2],
        "mean_f2_m": float(f2.mean()),
        "sd_f2_m": float(f2.std(ddof=1)),
        # the delta-method standard error of one estimate (discus_jax.robustness.DeltaMethod), to compare with sd_f2_m
        "mean_f2_se_m": float(np.mean(np.asarray(r.f2_se, dtype=float))),
        "min_f2_m": float(f2.min()),
        "max_f2_m": float(f2.max()),
        "nominal_distance_m": float(r.distance[0]),
        "mean_perturbed_distance_m": float(np.mean(np.asarray(r.mean_distance))),
        "foul_fraction": float(np.mean(np.asarray(r.foul_fraction))),
        "trajectories": int(n_trials * (1 + n)),
        "wall_time_s": t_first,
    }


def samples_to_match(results, samplers, match_n: int, reference: str = "mc") -> dict:
    """Per sampler, the n at which the sd of its F2 estimates reaches ``reference``'s sd at ``match_n``.

    ``fit``: the power law ``sd = c n^b`` fitted (least squares in log-log) to every n of the sampler,
    solved for the target; ``bracket``: log-log linear interpolation between the two measured n that
    bracket the target (None when the ladder does not reach it)."""
    ref = [r for r in results if r["sampler"] == reference and r["n"] == match_n]
    if not ref:
        return {}
    target = ref[0]["sd_f2_m"]
    target_se = ref[0]["mean_f2_se_m"]
    out = {
        "target_sd_m": target,
        "target_delta_se_m": target_se,
        "reference": f"{reference} at n = {match_n}",
        "samplers": {},
    }
    for smp in samplers:
        rr = sorted((r["n"], r["sd_f2_m"]) for r in results if r["sampler"] == smp and r["sd_f2_m"] > 0)
        if len(rr) < 2:
            continue
        ln = np.log([n for n, _ in rr])
        ls = np.log([sd for _, sd in rr])
        b, lc = np.polyfit(ln, ls, 1)
        fit_n = float(np.exp((np.log(target) - lc) / b)) if b < 0 else float("nan")
        fit_n_se = float(np.exp((np.log(target_se) - lc) / b)) if b < 0 else float("nan")
        bracket = None
        for (n0, s0), (n1, s1) in zip(rr[:-1], rr[1:]):
            if s0 > target >= s1:
                t = (np.log(target) - np.log(s0)) / (np.log(s1) - np.log(s0))
                bracket = float(np.exp(np.log(n0) + t * (np.log(n1) - np.log(n0))))
                break
        if bracket is None and rr[0][1] <= target:
            bracket = f"<= {rr[0][0]}"
        out["samplers"][smp] = {
            "n_to_match_fit": fit_n,
            "n_to_match_fit_delta_se_target": fit_n_se,
            "n_to_match_bracket": bracket,
            "slope_log_sd_per_log_n": float(b),
            "ladder": [{"n": n, "sd_f2_m": sd} for n, sd in rr],
        }
    return out


def markdown(res) -> str:
    """The figures of ``f2_sampling.json`` as markdown: every (sampler, n), the seed's two beside them,
    and the samples each sampler needs to match plain MC at ``--match-n``."""
    c, s, k = res["candidate"], SEED_PAPER, res["trials"]
    rows = [
        [r["sampler"], f"{r['n']:,}", f"{r['mean_f2_m']:.3f}", f"{r['sd_f2_m']:.4f}", f"{r['mean_f2_se_m']:.4f}",
         f"{r['min_f2_m']:.3f}", f"{r['max_f2_m']:.3f}", pct(r["foul_fraction"])]
        for r in res["results"]
    ]  # fmt: skip
    rows += [
        [f"seed ({s['sampler']}, {s['candidate_distance_m']:g} m candidate)", f"{n:,}", "–", f"{sd:g}", "–", "–", "–", "–"]
        for n, sd in ((50, s["sd_n50_m"]), (10_000, s["sd_n10000_m"]))
    ]  # fmt: skip
    lines = [
        f"Candidate: a design of nominal distance {c['distance_m']:.2f} m ({c['how']}). {k} independent estimates "
        f"of F2 (eq 18) per sampler and n; {res['formulation']} formulation, {res['dtype']}.",
        "",
        *md_table(
            [
                "sampler",
                "n",
                "mean F2 [m]",
                f"sd of F2 over {k} estimates [m]",
                "delta-method SE of one estimate [m]",
                "min [m]",
                "max [m]",
                "fouls",
            ],
            rows,
            "llrrrrrr",
        ),  # fmt: skip
    ]
    ratio = res.get("sd_ratio_50_over_10000") or {}
    if ratio:
        lines += [
            "",
            "sd(n = 50) / sd(n = 10,000): "
            + ", ".join(f"{name} {v:.1f}" for name, v in ratio.items())
            + f"; 1/sqrt(n) predicts {np.sqrt(10000 / 50):.1f}, the seed's plain MC gives "
            f"{s['sd_n50_m'] / s['sd_n10000_m']:.1f}.",
        ]
    m = res.get("samples_to_match")
    if m:
        match = []
        for smp, v in m["samplers"].items():
            br = v["n_to_match_bracket"]
            br = "not reached" if br is None else (br if isinstance(br, str) else f"{br:,.0f}")
            match.append(
                [smp, num(v["n_to_match_fit"], ",.0f"), br, num(v["n_to_match_fit_delta_se_target"], ",.0f"),
                 f"{v['slope_log_sd_per_log_n']:.2f}"]
            )  # fmt: skip
        lines += [
            "",
            f"Samples to match {m['reference']} (per sampler): target (a) is the measured sd of its {k} "
            f"estimates, {m['target_sd_m']:.4f} m (itself uncertain by about {100 / np.sqrt(2 * (k - 1)):.0f} %), "
            f"target (b) its delta-method standard error, {m['target_delta_se_m']:.4f} m (the iid formula on all "
            "the samples of its trials).",
            "",
            *md_table(
                [
                    "sampler",
                    "n to match (a), power-law fit",
                    "n to match (a), bracketing rungs",
                    "n to match (b), power-law fit",
                    "fitted slope of log sd over log n",
                ],
                match,
            ),  # fmt: skip
            "",
            "Fit: least squares of log sd on log n over every n of the sampler, solved for the target; bracketing: "
            "log-log linear interpolation between the first two rungs whose sds bracket the target.",
        ]
    lines += ["", table_line(res, "python experiments/f2_sampling.py")]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results")
    p.add_argument("--trials", type=int, default=10)
    p.add_argument("--n", type=int, nargs="+", default=[50, 10_000])
    p.add_argument("--samplers", nargs="+", default=list(SAMPLERS), choices=SAMPLERS)
    p.add_argument("--target", type=float, default=78.0, help="candidate distance [m] (seed: 78 m)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--ladder",
        type=int,
        nargs="+",
        default=[100, 200, 500, 1000, 2000, 5000],
        help="further n for the samples-to-match count (with --n)",
    )
    p.add_argument("--match-n", type=int, default=10_000, help="plain MC's n to match (default 10,000)")
    p.add_argument(
        "--backend", default="auto", choices=BACKENDS, help="batch backend (default auto: the native kernel)"
    )
    p.add_argument("--quick", action="store_true", help="n 16 and 64 only, 4 trials, a short climb (smoke run)")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        res = stored(a.out / "f2_sampling.json", "f2_sampling.py")
        print(f"wrote {write_markdown(a.out / 'f2_sampling.md', markdown(res))}")
        return
    if a.quick:
        a.n, a.ladder, a.match_n, a.trials = [16, 64], [], 64, 4
    a.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    x, dist, log = find_candidate(a.target, seed=a.seed, **(dict(lam=32, max_rounds=2) if a.quick else {}))
    hw = (x - SWEET_SPOT) / MC_HALF_WIDTH
    print(
        f"Table 2 design: {log['start_distance_m']:.2f} m; hill climb: {log['rounds']} rounds, "
        f"{log['evaluated']} throws, best {log['best_distance_found_m']:.2f} m"
    )
    print(f"candidate: {dist:.2f} m, {np.sqrt(np.mean(hw**2)):.1f} MC half-widths (rms) from Table 2")
    print("  " + ", ".join(f"{k} {v:.4g}" for k, v in as_dict(x).items()))

    results = []
    ns = sorted(set(a.n) | set(a.ladder) | {a.match_n})
    for sampler in a.samplers:
        for n in ns:
            r = trials(x, n, sampler, a.trials, a.seed, a.backend)
            results.append(r)
            print(
                f"{sampler:5s} n = {n:6d}: F2 mean {r['mean_f2_m']:.3f} m, sd {r['sd_f2_m']:.4f} m "
                f"(min {r['min_f2_m']:.3f}, max {r['max_f2_m']:.3f}); {r['trajectories']:,} throws "
                f"in {r['wall_time_s']:.1f} s ({r['trajectories'] / r['wall_time_s']:,.0f} throws/s incl. compilation)"
            )
    ratio = {}
    lo, hi = min(a.n), max(a.n)
    for sampler in a.samplers:
        sd = {r["n"]: r["sd_f2_m"] for r in results if r["sampler"] == sampler}
        if lo in sd and hi in sd and sd[hi] > 0:
            ratio[sampler] = sd[lo] / sd[hi]
    match = samples_to_match(results, a.samplers, a.match_n)
    devs = jax.devices()
    res = {
        "study": "seed Fig. 7: n dependence of F2 (eq 18), 10 repeated estimates per (sampler, n)",
        "candidate": {
            "design": as_dict(x),
            "distance_m": dist,
            "how": f"(1 + {log['lambda']}) hill climb from the Table 2 design ({log['start_distance_m']:.2f} m in "
            f"this model) to the first round reaching {a.target:g} m; of the evaluated designs within "
            f"{log['tolerance_m']:g} m of {a.target:g} m the one nearest Table 2",
            "search": log,
            "rms_offset_from_table2_mc_half_widths": float(np.sqrt(np.mean(hw**2))),
        },
        "trials": a.trials,
        "formulation": "inertial",
        "dtype": "float32",
        "results": results,
        "sd_ratio_50_over_10000": ratio,
        "samples_to_match": match,
        "backend": a.backend,
        "seed_paper": SEED_PAPER,
        "device": {
            "platform": devs[0].platform,
            "count": len(devs),
            "cpu_count": __import__("os").cpu_count(),
            "host": platform.node(),
        },
        "jax": jax.__version__,
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t0,
    }
    (a.out / "f2_sampling.json").write_text(json.dumps(res, indent=2) + "\n")
    write_markdown(a.out / "f2_sampling.md", markdown(res))
    _plot(a.out / "f2_sampling.png", res)
    print(markdown(res))
    print(f"wrote {a.out / 'f2_sampling.json'}, .md, .png ({res['wall_time_s']:.0f} s)")


def _plot(path, res):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.8))
    m = res.get("samples_to_match") or {}
    for i, smp in enumerate(sorted({r["sampler"] for r in res["results"]})):
        rr = sorted((r["n"], r["sd_f2_m"]) for r in res["results"] if r["sampler"] == smp)
        n, sd = np.array(rr, float).T
        ax.loglog(n, sd, "o", color=f"C{i}", label=smp)
        v = (m.get("samplers") or {}).get(smp)
        if v:
            b = v["slope_log_sd_per_log_n"]
            c = np.exp(np.mean(np.log(np.maximum(sd, 1e-12)) - b * np.log(n)))
            ax.loglog(n, c * n**b, "-", color=f"C{i}", lw=0.8, label=f"{smp} fit, slope {b:.2f}")
            if np.isfinite(v["n_to_match_fit"]):
                ax.axvline(v["n_to_match_fit"], color=f"C{i}", ls=":", lw=0.8)
    if m:
        ax.axhline(m["target_sd_m"], color="k", ls="--", lw=0.8, label=f"target (a): sd of {m['reference']}")
        ax.axhline(m["target_delta_se_m"], color="0.5", ls="-.", lw=0.8, label="target (b): its delta-method SE")
    s = SEED_PAPER
    ax.loglog([50, 10_000], [s["sd_n50_m"], s["sd_n10000_m"]], "k*", ms=10, label="seed (mc)")
    ax.set_xlabel("n (perturbations per estimate)")
    ax.set_ylabel(f"sd of F2 over {res['trials']} independent estimates [m]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title(f"Fig. 7: scatter of F2 at a {res['candidate']['distance_m']:.1f} m candidate", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
