"""For a coach: the best robust release of one given discus at release speeds 22-28 m/s.

The equipment is fixed at one discus: Table 2's six equipment variables (I_T 0.0058 kg m^2, mass
1.007 kg, D_FCA 55.09 mm, R_MR 6.31 mm, THK 38.01 mm, w 181.51 mm). Table 1's equipment ranges
(1.005-1.025 kg, 180-182 mm) are those of the women's 1 kg discus, so this is a regulation 1 kg
discus, not the men's 2 kg one. Only the thrower's 8 skill variables (gamma, chi, yaw, pitch,
roll, P, Q, R) are optimized, in Table 1's GA box, for the seed's two objectives

    minimize F1 = -distance (eq 17) and F2 (eq 18),  subject to g1 > 0 (eq 19),

by NSGA-II (``discus_jax.search.NSGA2``, driven by ask/tell so that every generation gets fresh
perturbations) with ``discus_jax.robustness.make_robust_evaluator`` at each release speed; the
six equipment values are inserted before evaluation (``common.SubsetProblem``, shared with
``designer.py``). The evaluator perturbs all 14 variables (it has no mask): the thrower's ±5 deg
/ ±0.1 rev/s and the discus's manufacturing tolerance (±0.0001 kg m^2, ±5 g, ±0.1 mm) of Table
1's MC ranges. Per speed the coach's release is the member of the final front (feasible,
non-dominated), or Table 2's own release if it does better, with the highest expected legal
distance on ``--n-select`` fresh perturbations (the same set for every candidate); being a
maximum over noisy estimates, it is then re-evaluated on ``n_fresh`` new perturbations
(independent keys) for the table (every fresh figure by ``discus_jax.robustness.evaluate``). The
front's sweet spot by the runner's knee rule (nearest the ideal point after normalizing distance
and F2) is re-evaluated the same way for comparison: eq 18 does not see fouls, so the knee can
foul often. So is Table 2's own release (the seed's 26 m/s skill) with this discus at each
speed, the baseline the coach's release has to beat. Reported for the coach's release (all 14
perturbed, standard errors):

- expected legal distance E[FD_i · 1{in sector}] (a foul scores 0 m), F2 (eq 18), foul fraction;
- metres per degree of release error, from ``discus_jax.sensitivities`` (float64): the gradient of
  distance per angle (m/deg; m/(rev/s) for the spins; reverse mode through the flight), the
  metres lost for an error of one MC half-width in that variable alone (-5 / +5 deg, -0.1 / +0.1
  rev/s; simulated, not linearized: both positive means the release sits near a maximum in that
  angle), and each variable's first-order share of the variance of distance under the full
  perturbation, with the first-order SD beside the sampled one as the check.

The seed has none of this: it optimizes equipment and skill together at 26 m/s only.

Usage::

    python experiments/coach.py [--speeds 22 24 26 28] [--pop 200] [--generations 150] [--n 30]
                                [--n-fresh 2048] [--quick] [--out DIR] [--tables]

writes ``coach.csv``, ``coach.json``, its table ``summary.md`` and ``coach.png`` into
``experiments/results/coach/``; ``--tables`` writes ``summary.md`` again from the stored ``coach.json``.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

N_DEVICES = use_cpu_devices()  # one XLA CPU device per core, before JAX starts

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import (  # noqa: E402
    STEP_RULE_HALVINGS,
    TABLES_HELP,
    SubsetProblem,
    command,
    earlier,
    figures,
    fresh_stats,
    machine,
    md_table,
    pct,
    pm,
    stored,
    table_line,
    write_markdown,
)

from discus_jax import pareto  # noqa: E402
from discus_jax.defaults import FRESH_SAMPLES, OAT_SAMPLES  # noqa: E402
from discus_jax.robustness import evaluate  # noqa: E402
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, NAMES, SWEET_SPOT, index  # noqa: E402

SKILL = NAMES[:8]
EQUIPMENT = SWEET_SPOT[8:].astype(float)  # Table 2's discus
ANGLES = ("gamma", "pitch", "roll", "yaw", "chi")
SPINS = ("p", "q", "r")
SOURCE_NOTE = {"front": "", "table2": "  (Table 2's release: no front member did better)"}
SEED = {"speed_m_s": 26.0, "distance_m": 78.82, "f2_table2_m": 0.72, "f2_text_m": 0.48}


def make_problem(speed: float, n: int, pop: int) -> SubsetProblem:
    """The 8 skill variables free in Table 1's GA box, Table 2's equipment fixed, at ``speed``."""
    return SubsetProblem(speed, n, pop, np.arange(8), SWEET_SPOT, GA_LOW[:8], GA_HIGH[:8])


def sensitivities(speed, x, key, n: int, m: int):
    """:func:`discus_jax.sensitivities.sensitivity` of the release ``x[14]`` at ``speed``, for the 8 skill variables.

    Per variable: the gradient of distance (m per deg, m per rev/s; reverse mode through the
    flight at the throw's own step), the simulated loss for an error of one MC half-width alone
    (±5 deg, ±0.1 rev/s), that loss per unit of error, and the first-order share of the variance
    of distance under the full 14-variable perturbation; also the first-order and sampled SD."""
    from discus_jax.batch import make_batch_simulator
    from discus_jax.sensitivities import sensitivity
    from discus_jax.variables import VARIABLES, Conditions

    cond = Conditions(speed=float(speed))
    sim = make_batch_simulator(cond, dtype=jnp.float64)
    s = sensitivity(np.asarray(x, float), sim, cond, key=key, n=n, m=m)
    share = s.share_linear
    out = {}
    for nm in ANGLES + SPINS:
        i = index(nm)
        h = float(MC_HALF_WIDTH[i])
        out[nm] = {
            "unit": VARIABLES[i].unit,
            "gradient_m_per_unit": float(s.gradient[i]),
            "half_width": h,
            "loss_minus_m": float(s.loss_minus[i]),
            "loss_plus_m": float(s.loss_plus[i]),
            "loss_mean_m": float((s.loss_minus[i] + s.loss_plus[i]) / 2.0),
            "loss_per_unit_m": float(max(s.loss_minus[i], s.loss_plus[i]) / h),
            "variance_share_first_order": float(share[i]),
        }
    out["_total"] = {
        "distance_m": float(s.distance),
        "sd_first_order_m": float(np.sqrt(np.sum(s.var_linear))),
        "sd_sampled_m": float(np.sqrt(max(s.var_total, 0.0))),
        "samples_total": s.samples_total,
        "samples_alone_per_variable": s.samples_oat,
        "equipment_share_first_order": float(np.sum(share[8:])),
    }
    return out


def markdown(summary: dict) -> str:
    """The figures of ``coach.json`` as markdown: the coach's release per speed, what an error in one
    variable costs there, and the knee sweet spot and Table 2's release beside it (seed's at 26 m/s)."""
    sc, rows = summary["scale"], summary["rows"]
    eq = summary["equipment"]
    rel_rows = []
    for r in rows:
        x, f = r["release"], r["fresh"]
        rel_rows.append(
            [f"{r['speed_m_s']:g}", *(f"{x[nm]:.1f}" for nm in ANGLES), *(f"{x[nm]:.2f}" for nm in SPINS),
             "Table 2's" if r["release_source"] == "table2" else "front", f"{f['distance_m']:.2f}",
             pm(f["expected_legal_m"], f["expected_legal_se_m"]), pm(f["f2_m"], f["f2_se_m"]), pct(f["foul_fraction"])]
        )  # fmt: skip
    sens, spins = [], []
    for r in rows:
        s = r["sensitivity"]
        cell = [
            f"{s[nm]['gradient_m_per_unit']:+.3f}; {s[nm]['loss_minus_m']:.2f} / {s[nm]['loss_plus_m']:.2f}; "
            f"{100 * s[nm]['variance_share_first_order']:.0f} %"
            for nm in ANGLES
        ]
        t = s["_total"]
        sens.append(
            [f"{r['speed_m_s']:g}", *cell, f"{t['sd_first_order_m']:.2f} / {t['sd_sampled_m']:.2f}",
             f"{100 * t['equipment_share_first_order']:.0f} %"]
        )  # fmt: skip
        spins.append(
            [f"{r['speed_m_s']:g}",
             *(f"{s[nm]['gradient_m_per_unit']:+.2f}; {s[nm]['loss_minus_m']:.2f} / {s[nm]['loss_plus_m']:.2f}; "
               f"{100 * s[nm]['variance_share_first_order']:.1f} %" for nm in SPINS)]
        )  # fmt: skip
    others = []
    for r in rows:
        for what, f in (("knee sweet spot of the front", r["knee_sweet_spot"]["fresh"]),
                        ("Table 2's release", r["table2_release_fresh"])):  # fmt: skip
            others.append(
                [f"{r['speed_m_s']:g}", what, f"{f['distance_m']:.2f}", pm(f["expected_legal_m"], f["expected_legal_se_m"]),
                 pm(f["f2_m"], f["f2_se_m"]), pct(f["foul_fraction"])]
            )  # fmt: skip
    seed = summary["seed"]
    first = rows[0]["sensitivity"]["_total"] if rows else {}
    lines = [
        "One discus, Table 2's equipment ("
        + ", ".join(f"{nm} {v:g}" for nm, v in eq.items())
        + "; Table 1 units); the 8 skill variables optimized in Table 1's GA box by NSGA-II (population "
        f"{sc['pop']}, {sc['generations']} generations, n = {sc['n']} perturbations of all 14 variables per "
        f"candidate, seed {sc['seed']}) at each release speed. The coach's release: the front member (or Table 2's "
        "release, if it does better) with the highest expected legal distance on one fresh set of perturbations, "
        f"reported on n = {sc['n_fresh']:,} new ones; ± one standard error.",
        "",
        *md_table(
            [
                "release speed [m/s]",
                *(f"{nm} [deg]" for nm in ANGLES),
                *(f"{nm.upper()} [rev/s]" for nm in SPINS),
                "from",
                "distance [m]",
                "expected legal distance [m]",
                "F2, fresh [m]",
                "fouls",
            ],
            rel_rows,
        ),  # fmt: skip
        "",
        f"At {seed['speed_m_s']:g} m/s the seed (equipment optimized as well, its CFD table) reports {seed['distance_m']} "
        f"m with F2 {seed['f2_table2_m']} m (Table 2) / {seed['f2_text_m']} m (text).",
        "",
        "What an error in one release variable costs at the coach's release (`discus_jax.sensitivities`, float64): "
        "the gradient of the distance (m per deg, m per rev/s), the metres lost for an error of one MC half-width in "
        "that variable alone (− / +; simulated; negative: that error throws farther), and its first-order share of "
        f"the variance of the distance under the full perturbation; last, the SD of distance to first order beside "
        f"the sampled one (n = {first.get('samples_total', '?')}; {first.get('samples_alone_per_variable', '?')} per "
        "variable alone) and the equipment tolerances' share.",
        "",
        *md_table(
            [
                "release speed [m/s]",
                *(f"{nm}: m/deg; −5° / +5° [m]; share" for nm in ANGLES),
                "SD of distance, first order / sampled [m]",
                "equipment's share",
            ],
            sens,
        ),  # fmt: skip
        "",
        *md_table(
            ["release speed [m/s]", *(f"{nm.upper()}: m per rev/s; −0.1 / +0.1 rev/s [m]; share" for nm in SPINS)],
            spins,
        ),
        "",
        "Beside it, re-evaluated the same way: the front's knee sweet spot (the library's rule on distance and F2, "
        "blind to fouls) and Table 2's own release with this discus (the baseline the coach's release has to beat):",
        "",
        *md_table(
            ["release speed [m/s]", "release", "distance [m]", "expected legal distance [m]", "F2, fresh [m]", "fouls"],
            others,
            "llrrrr",
        ),
        "",
        table_line(summary, "python experiments/coach.py", earlier(summary, STEP_RULE_HALVINGS)),
    ]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "coach")
    p.add_argument("--speeds", type=float, nargs="+", default=[22.0, 24.0, 26.0, 28.0], help="release speeds [m/s]")
    p.add_argument("--pop", type=int, default=200)
    p.add_argument("--generations", type=int, default=150)
    p.add_argument("--n", type=int, default=30, help="MC perturbations per candidate during the search")
    p.add_argument("--n-fresh", type=int, default=2048, help="fresh perturbations for the chosen release")
    p.add_argument("--n-select", type=int, default=500, help="fresh perturbations to pick the release on the front")
    p.add_argument(
        "--n-sens", type=int, default=FRESH_SAMPLES, help="throws for the sampled variance of the sensitivity"
    )
    p.add_argument(
        "--n-sens-alone", type=int, default=OAT_SAMPLES, help="throws per variable perturbed alone (sensitivity)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--quick",
        action="store_true",
        help="one speed (26 m/s), pop 16, 3 generations, n 4, 64 fresh, small sensitivity",
    )
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "coach.json", "coach.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    # float64 available for the sensitivity (the search passes float32 arrays)
    jax.config.update("jax_enable_x64", True)
    if a.quick:
        a.speeds, a.pop, a.generations, a.n, a.n_fresh, a.n_select = [26.0], 16, 3, 4, 64, 32
        a.n_sens, a.n_sens_alone = 64, 8
    if a.pop < 4 or a.pop % 2 or a.generations < 1 or a.n < 2 or a.n_fresh < 2 or a.n_select < 2:
        p.error("--pop even >= 4, --generations >= 1, --n >= 2, --n-fresh >= 2 and --n-select >= 2 needed")
    if a.n_sens < 2 or a.n_sens_alone < 2:
        p.error("--n-sens >= 2 and --n-sens-alone >= 2 needed")
    if any(not s > 0 for s in a.speeds):
        p.error(f"--speeds = {a.speeds}: valid range is (0, inf) m/s")
    t0 = time.perf_counter()
    root = jax.random.key(a.seed)
    table2_skill = SWEET_SPOT.astype(float)
    rows = []
    for si, speed in enumerate(a.speeds):
        ts = time.perf_counter()
        prob = make_problem(speed, a.n, a.pop)
        sim = prob.simulator
        k_opt, k_fresh, k_fd = jax.random.split(jax.random.fold_in(root, si), 3)
        X8, F, cv = prob.optimize(k_opt, a.generations)
        k_knee = prob.sweet(F, cv)
        front = np.nonzero(np.asarray(pareto.pareto_mask(jnp.asarray(F), jnp.asarray(cv))))[0]
        k_sel, k_fresh, k_knee_fresh = jax.random.split(k_fresh, 3)
        # candidates: the front's members and Table 2's release (the known baseline), the same
        # n_select perturbations for all (common random numbers)
        cand = np.concatenate([prob.embed(X8[front]), table2_skill[None]])
        legal = evaluate(cand, sim, k_sel, a.n_select, crn=True).expected_legal
        best = int(np.argmax(legal))
        from_front = best < len(front)
        k = int(front[best]) if from_front else -1
        x = prob.embed(X8[k : k + 1])[0] if from_front else table2_skill.copy()
        fr = fresh_stats(x, sim, k_fresh, a.n_fresh)
        knee = fresh_stats(prob.embed(X8[k_knee : k_knee + 1])[0], sim, k_knee_fresh, a.n_fresh)
        sens = sensitivities(speed, x, k_fd, a.n_sens, a.n_sens_alone)
        t2 = figures(evaluate(table2_skill[None], sim, jax.random.fold_in(k_fd, 2), a.n_fresh))
        rows.append(
            {
                "speed_m_s": speed,
                "release": {nm: float(x[index(nm)]) for nm in SKILL},
                "release_source": "front" if from_front else "table2",
                "search_f1_m": float(F[k, 0]) if from_front else None,
                "search_f2_m": float(F[k, 1]) if from_front else None,
                "front_size": int(len(front)),
                "selection_expected_legal_m": float(np.max(legal)),
                "fresh": fr,
                "knee_sweet_spot": {
                    "release": {nm: float(X8[k_knee, i]) for i, nm in enumerate(SKILL)},
                    "fresh": knee,
                },
                "sensitivity": sens,
                "table2_release_distance_m": t2["distance_m"],
                "table2_release_in_sector": t2["in_sector"],
                "table2_release_fresh": t2,
                "wall_time_s": time.perf_counter() - ts,
            }
        )
    summary = {
        "equipment": {nm: float(v) for nm, v in zip(NAMES[8:], EQUIPMENT)},
        "equipment_note": "Table 2's six equipment variables (a regulation 1 kg discus: Table 1's ranges are the "
        "women's 1 kg discus rules)",
        "perturbation": "all 14 variables, uniform in Table 1's MC ranges (make_robust_evaluator has no mask)",
        "scale": {"pop": a.pop, "generations": a.generations, "n": a.n, "n_fresh": a.n_fresh, "seed": a.seed},
        "algorithm": "NSGA-II (search.NSGA2 ask/tell), 8 skill variables in Table 1's GA box",
        "release_rule": "the front member with the highest expected legal distance on n_select fresh "
        "perturbations, re-evaluated on n_fresh new ones",
        "knee_rule": "objectives.sweet_spot_index (nearest the ideal point on the normalized front), for comparison",
        "rows": rows,
        "seed": SEED,
        "devices": N_DEVICES,
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t0,
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "coach.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    _write_csv(a.out / "coach.csv", rows)
    _plot(a.out / "coach.png", rows, summary["scale"])
    _print(rows, summary)
    return summary


def _write_csv(path, rows):
    cols = ["speed_m_s", *SKILL, "distance_m", "expected_legal_m", "expected_legal_se_m", "f2_m", "f2_se_m"]
    cols += ["foul_fraction", *(f"gradient_{nm}_m_per_deg" for nm in ANGLES), *(f"loss_5deg_{nm}_m" for nm in ANGLES)]
    cols += [f"gradient_{nm}_m_per_rev_s" for nm in SPINS] + [f"loss_0.1rev_s_{nm}_m" for nm in SPINS]
    cols += [f"share_{nm}" for nm in ANGLES + SPINS] + ["sd_first_order_m", "sd_sampled_m"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            fr, s = r["fresh"], r["sensitivity"]
            vals = [r["speed_m_s"], *(r["release"][nm] for nm in SKILL)]
            vals += [fr[k] for k in ("distance_m", "expected_legal_m", "expected_legal_se_m", "f2_m", "f2_se_m")]
            vals += [fr["foul_fraction"], *(s[nm]["gradient_m_per_unit"] for nm in ANGLES)]
            vals += [max(s[nm]["loss_minus_m"], s[nm]["loss_plus_m"]) for nm in ANGLES]
            vals += [s[nm]["gradient_m_per_unit"] for nm in SPINS]
            vals += [max(s[nm]["loss_minus_m"], s[nm]["loss_plus_m"]) for nm in SPINS]
            vals += [s[nm]["variance_share_first_order"] for nm in ANGLES + SPINS]
            vals += [s["_total"]["sd_first_order_m"], s["_total"]["sd_sampled_m"]]
            w.writerow([f"{float(v):.6g}" for v in vals])


def _print(rows, summary):
    sc = summary["scale"]
    print(
        f"Coach's table: Table 2's discus, 8 skill variables optimized (NSGA-II pop {sc['pop']}, "
        f"{sc['generations']} generations, n {sc['n']}); fresh n {sc['n_fresh']}, all 14 perturbed"
    )
    print("  speed  gamma  pitch   roll    yaw    chi     P      Q      R   | dist  E[legal]      F2        fouls")
    for r in rows:
        x, fr = r["release"], r["fresh"]
        print(
            f"  {r['speed_m_s']:5.1f} {x['gamma']:6.1f} {x['pitch']:6.1f} {x['roll']:6.1f} {x['yaw']:6.1f} "
            f"{x['chi']:6.1f} {x['p']:6.2f} {x['q']:6.2f} {x['r']:5.2f} | {fr['distance_m']:5.1f} "
            f"{fr['expected_legal_m']:5.1f}±{fr['expected_legal_se_m']:.2f} {fr['f2_m']:5.2f}±{fr['f2_se_m']:.2f} "
            f"{fr['foul_fraction']:6.1%}{SOURCE_NOTE[r['release_source']]}"
        )
    print(
        "  discus_jax.sensitivities: gradient [m/deg] and metres lost for a -5 / +5 deg error alone (simulated);"
        " share of the variance (first order)"
    )
    print("  speed " + "".join(f"{nm:>26}" for nm in ANGLES) + "   SD 1st/sampled")
    for r in rows:
        s = r["sensitivity"]
        cells = "".join(
            f"{s[nm]['gradient_m_per_unit']:+6.3f} {s[nm]['loss_minus_m']:5.2f}/{s[nm]['loss_plus_m']:5.2f}"
            f" {100 * s[nm]['variance_share_first_order']:3.0f}%"
            for nm in ANGLES
        )
        t = s["_total"]
        print(f"  {r['speed_m_s']:5.1f} {cells}   {t['sd_first_order_m']:.2f}/{t['sd_sampled_m']:.2f} m")
    for title, get in (
        ("the knee sweet spot of the same front", lambda r: r["knee_sweet_spot"]["fresh"]),
        ("Table 2's release with this discus", lambda r: r["table2_release_fresh"]),
    ):
        print(f"  {title} (fresh): distance, expected legal, F2, fouls")
        for r in rows:
            kf = get(r)
            print(
                f"  {r['speed_m_s']:5.1f}  {kf['distance_m']:5.1f}  {kf['expected_legal_m']:5.1f}±{kf['expected_legal_se_m']:.2f}"
                f"  {kf['f2_m']:5.2f}±{kf['f2_se_m']:.2f}  {kf['foul_fraction']:6.1%}"
            )
    for r in rows:
        if r["speed_m_s"] == SEED["speed_m_s"]:
            print(
                f"  26 m/s: the coach's release {r['fresh']['distance_m']:.2f} m, F2 {r['fresh']['f2_m']:.2f} m "
                f"(seed, equipment also optimized: 78.82 m, F2 0.72 m Table 2 / 0.48 m text); "
                f"Table 2's release with this discus: {r['table2_release_distance_m']:.2f} m"
            )
    print(f"wrote coach results ({summary['wall_time_s']:.1f} s)")


def _plot(path, rows, scale):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sp = np.array([r["speed_m_s"] for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    ax = axes[0]
    for nm in ANGLES:
        ax.plot(sp, [r["release"][nm] for r in rows], "o-", ms=4, label=nm)
    ax.set_xlabel("release speed [m/s]")
    ax.set_ylabel("release angle [deg]")
    ax.set_title("sweet-spot release angles")
    ax.legend(fontsize=8)
    ax = axes[1]
    el = [r["fresh"]["expected_legal_m"] for r in rows]
    se = [r["fresh"]["expected_legal_se_m"] for r in rows]
    ax.errorbar(sp, el, yerr=se, fmt="o-", ms=4, label="expected legal distance (fresh)")
    ax.plot(sp, [r["fresh"]["distance_m"] for r in rows], "s--", ms=4, label="nominal distance")
    ax.plot(sp, [r["table2_release_distance_m"] for r in rows], "^:", ms=4, label="Table 2's release, nominal")
    ax.plot(
        sp,
        [r["table2_release_fresh"]["expected_legal_m"] for r in rows],
        "v:",
        ms=4,
        label="Table 2's release, expected legal (fresh)",
    )
    ax2 = ax.twinx()
    ax2.errorbar(
        sp, [r["fresh"]["f2_m"] for r in rows], yerr=[r["fresh"]["f2_se_m"] for r in rows], fmt="x-", color="C3"
    )
    ax2.set_ylabel("F2 on fresh samples [m]", color="C3")
    ax.set_xlabel("release speed [m/s]")
    ax.set_ylabel("distance [m]")
    ax.set_title("distance and F2 (eq 18)")
    ax.legend(fontsize=7, loc="upper left")
    ax = axes[2]
    width = 0.8 / max(1, len(rows))
    xs = np.arange(len(ANGLES))
    for j, r in enumerate(rows):
        ax.bar(
            xs + j * width,
            [max(r["sensitivity"][nm]["loss_minus_m"], r["sensitivity"][nm]["loss_plus_m"]) for nm in ANGLES],
            width,
            label=f"{r['speed_m_s']:g} m/s",
        )
    ax.set_xticks(xs + width * (len(rows) - 1) / 2, ANGLES)
    ax.set_ylabel("metres lost, worse of -5 / +5 deg")
    ax.set_title("cost of a 5 deg release error (discus_jax.sensitivities)")
    ax.legend(fontsize=8)
    for a_ in axes:
        a_.grid(alpha=0.3)
    fig.suptitle(
        f"Table 2's discus, skill optimized (NSGA-II pop {scale['pop']}, {scale['generations']} gen, "
        f"n {scale['n']}; fresh n {scale['n_fresh']})"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
