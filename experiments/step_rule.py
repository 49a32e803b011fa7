"""Validate the per-throw step rule (the default ``StepRule``) and compare the AoA interpolants.

    python experiments/step_rule.py [--seeds 20140101,777,4242] [--n 400] [--out experiments/results/step_rule.json]
    python experiments/step_rule.py --tables   # step_rule.md again from the stored JSON

For each seed, ``n`` releases uniform in the GA box. For each coefficient model
(``--methods``, names of :data:`discus_jax.aero.INTERPOLANTS`; default the package's interpolant,
:data:`discus_jax.aero.DEFAULT_INTERPOLANT`: piecewise linear in AoA, and ``spline``: C2 natural
cubic spline through the same nodes) the diffrax float64 reference of that model is
computed, then the ``inertial`` RK4 simulator's worst and median |distance error|
(float32) with the default rule (:func:`discus_jax.step_rule.step_for` of the model)
and with fixed steps of 2.5, 5 and 10 ms, the step histogram of the rule and the
throughput; for the default interpolant also looser rules (``--rules``), to show the margins.
Seeds 20140101 (its first 200 releases are ``tests/test_reference.py``'s) and 777
were used, with ``benchmarks/step_size.py``'s sets, to calibrate the rule; 4242 is a
fresh check. This is where the README's figures on the rule's fresh validation sets
and on the kinks of the linear interpolant come from.

Then the tumbling throws (``--tumbling-seeds``, default 11 and 12, 4,500 GA-box releases
each; those with the rule's tumble ratio τ > 2, which it halves twice): their worst, 99th
percentile and median error against the diffrax reference (rtol = atol = 1e-10) at 1.25,
0.625 (the rule's step for them on the shipped table) and 0.3125 ms, float32 and float64,
and for the worst one at the rule's step its conditioning: the largest change of the
reference distance under five random relative changes of the release of 1e-7 and 1e-6.
Last, how many tumble halvings the rule needs (``StepRule.tumble_halvings``, default 2): on the
shipped table and the variant tables of :mod:`discus_jax.aero_data.variants` (200 releases each,
:func:`~discus_jax.aero_data.variants.releases` of seed 11, the tables ``tests/test_step_rule_tables.py``
checks), against their references (:func:`~discus_jax.aero_data.variants.reference_distances`,
cached in ``--cache``), the worst error of all releases and of the slowly spinning eighth with 0 to
3 halvings, and the steps that costs. ``--tumbling-only`` runs these last two parts alone. The
table of the figures (:func:`markdown`) is written beside the JSON (``step_rule.md``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from discus_jax.sharding import use_cpu_devices

use_cpu_devices(2)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import TABLES_HELP, command, machine, md_table, stored, table_line, write_markdown  # noqa: E402

from discus_jax import aero, reference, step_rule, throw, variables  # noqa: E402
from discus_jax.aero_data import variants  # noqa: E402
from discus_jax.batch import XLA, make_batch_simulator  # noqa: E402
from discus_jax.solvers import InertialLawsonRK4  # noqa: E402

STEPS = ("auto", 0.0025, 0.005, 0.01)
DEFAULT_METHOD = aero.interpolant_name(aero.DEFAULT_INTERPOLANT)
#: The tables' releases (``tests/test_step_rule_tables.py``'s): count and seed of ``variants.releases``.
TABLE_RELEASES, TABLE_SEED = 200, 11
CACHE = Path(__file__).resolve().parent / "results" / "step_rule_tables_reference.npz"


#: Interpolant names as the tables show them (``smooth`` is the Shepard blend's older name).
SHOWN = {"smooth": "shepard"}


def markdown(res: dict) -> str:
    """The figures of ``step_rule.json`` as markdown: the rule against fixed steps per interpolant and
    seed, the looser rules, the tumbling throws and the tumble halvings on every test table."""
    lines: list[str] = []
    results = res.get("results") or {}
    methods = sorted({m for per in results.values() for m in per}, key=lambda m: (m != DEFAULT_METHOD, m))
    if results:
        rows, loose = [], []
        for seed, per in results.items():
            for m in methods:
                r = per.get(m)
                if not r:
                    continue
                auto = r["auto"]
                steps = ", ".join(
                    f"{k} {v}" for k, v in sorted(auto["steps"].items(), key=lambda kv: float(kv[0][:-3]))
                )
                rows.append(
                    [seed, f"`{SHOWN.get(m, m)}`", f"{auto['worst_cm']:.3f}", f"{auto['median_cm']:.4f}",
                     *(f"{r[k]['worst_cm']:.3f}" for k in ("2.5 ms", "5 ms", "10 ms")), steps]
                )  # fmt: skip
                loose += [[seed, f"`{SHOWN.get(m, m)}`", k.removeprefix("rule "), f"{v['worst_cm']:.3f}", f"{v['median_cm']:.4f}"]
                          for k, v in r.items() if k.startswith("rule ")]  # fmt: skip
        lines += [
            f"Distance error against each interpolant's own diffrax float64 reference, {res['n']} releases uniform in "
            "the GA box per seed, float32 RK4 (inertial formulation):",
            "",
            *md_table(
                [
                    "seed",
                    "interpolant",
                    "step rule: worst [cm]",
                    "step rule: median [cm]",
                    "fixed 2.5 ms: worst [cm]",
                    "fixed 5 ms: worst [cm]",
                    "fixed 10 ms: worst [cm]",
                    "releases per step of the rule",
                ],
                rows,
                "llrrrrrl",
            ),  # fmt: skip
        ]
        if loose:
            lines += [
                "",
                "Looser rules (the calibration's margins):",
                "",
                *md_table(["seed", "interpolant", "rule", "worst [cm]", "median [cm]"], loose, "lllrr"),
            ]
    t = res.get("tumbling")
    if t:
        rows = []
        for step, per in t["steps"].items():
            cells = []
            for dt in ("float32", "float64"):
                r = per[dt]
                cells += [f"{r['worst_cm']:.3f}", f"{r['p99_cm']:.3f}", f"{r['median_cm']:.4f}", str(r["over_1cm"])]
            rows.append([step, *cells])
        w = t["worst_at_rule"]
        cond = ", ".join(f"{v:.2f} cm under {k}" for k, v in w["max_change_cm_under_relative_perturbation"].items())
        lines += [
            "",
            f"Tumbling throws (tumble ratio τ > 2): {t['releases']} of {len(t['seeds']) * t['n_per_seed']:,} GA-box "
            f"releases (seeds {', '.join(map(str, t['seeds']))}), against the diffrax reference at rtol = atol = "
            f"{t['reference_tol']:g}:",
            "",
            *md_table(
                [
                    "fixed step",
                    "float32: worst [cm]",
                    "99th percentile [cm]",
                    "median [cm]",
                    "over 1 cm",
                    "float64: worst [cm]",
                    "99th percentile [cm]",
                    "median [cm]",
                    "over 1 cm",
                ],
                rows,
            ),  # fmt: skip
            "",
            f"The worst at the rule's step (seed, release {tuple(w['release'])}, R = {w['r_revpers']:.4f} rev/s) is "
            f"ill-conditioned: five random relative changes of its release move its reference distance by up to {cond}.",
        ]
    h = res.get("tumble_halvings")
    if h:
        caps = sorted(next(iter(h.values())), key=int)

        def cells(row, key, fmt):
            return " / ".join(format(row[c][key], fmt) for c in caps)

        rows = [
            [
                name,
                cells(r, "worst_cm", ".3f"),
                cells(r, "slow_spin_worst_cm", ".3f"),
                cells(r, "mean_steps_per_s", ".0f"),
            ]
            for name, r in h.items()
        ]
        lines += [
            "",
            f"Tumble halvings of the step rule, {TABLE_RELEASES} releases per table (`variants.releases` of seed "
            f"{TABLE_SEED}; the slowly spinning eighth separately), error against each table's reference, "
            f"with {' / '.join(caps)} halvings:",
            "",
            *md_table(
                ["table", "worst [cm]", "slowly spinning eighth: worst [cm]", "mean steps per second of flight"], rows
            ),
        ]
    cmd = res.get("command") or "python experiments/step_rule.py"
    if res.get("tumbling_command"):
        cmd += f"` then `{res['tumbling_command']}"
    note = None
    if "smooth" in methods:
        note = (
            "made with an earlier version of the script, whose default interpolant was the Shepard blend across "
            "geometries (then named `smooth`; the default is now `rbf`)"
        )
    lines += ["", table_line({**res, "command": cmd}, cmd, note)]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="20140101,777,4242")
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument(
        "--methods",
        default=f"{DEFAULT_METHOD},spline",
        help=f"comma-separated interpolants of discus_jax.aero.INTERPOLANTS (default {DEFAULT_METHOD},spline)",
    )
    ap.add_argument(
        "--rules",
        default="0.06:0.2,0.05:0.15,0.05:0",
        help="extra StepRule(turn_rad:cm_moment) variants for the default interpolant, to show the calibration's margins",
    )
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "step_rule.json")
    ap.add_argument("--tumbling-seeds", default="11,12")
    ap.add_argument("--tumbling-only", action="store_true", help="run only the tumbling-throw part")
    ap.add_argument("--cache", type=Path, default=CACHE, help="reference distances of the tables (computed if missing)")
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP.replace("in --out", "of --out"))
    a = ap.parse_args(argv)
    md = a.out.with_suffix(".md")
    if a.tables:
        print(f"wrote {write_markdown(md, markdown(stored(a.out, 'step_rule.py')))}")
        return 0
    jax.config.update("jax_enable_x64", True)
    res = {"n": a.n, "results": {}}
    if a.tumbling_only and a.out.exists():
        res = json.loads(a.out.read_text())
    for seed in [] if a.tumbling_only else [int(s) for s in a.seeds.split(",") if s.strip()]:
        X = np.random.default_rng(seed).uniform(variables.GA_LOW, variables.GA_HIGH, size=(a.n, variables.N_VARS))
        x_si = jax.vmap(variables.to_si)(jnp.asarray(X))
        for method in [m.strip() for m in a.methods.split(",") if m.strip()]:
            model = aero.default_model(method=method)
            ref_fn = jax.jit(lambda x, m=model: reference.reference_flight(x, aero=m).distance)
            t0 = time.perf_counter()
            ref = np.array([float(ref_fn(jnp.asarray(x))) for x in X])
            print(f"seed {seed} {method}: reference on {a.n} releases in {time.perf_counter() - t0:.1f} s", flush=True)
            h = np.asarray(jax.vmap(lambda x, m=model: step_rule.step_for(x, rule=step_rule.AUTO_STEP, aero=m))(x_si))
            hist = {f"{k * 1e3:g} ms": int(v) for k, v in zip(*np.unique(h, return_counts=True))}
            extra = []
            if method == DEFAULT_METHOD:
                for spec in [r for r in a.rules.split(",") if r.strip()]:
                    t, c = (float(v) for v in spec.split(":"))
                    extra.append(step_rule.StepRule(turn_rad=t, cm_moment=c))
            for dt in STEPS + tuple(extra):
                solver = InertialLawsonRK4() if dt == "auto" else InertialLawsonRK4(step=dt)
                sim = make_batch_simulator(aero=model, solver=solver)
                d = np.asarray(sim(X).distance, float)
                t0 = time.perf_counter()
                jax.block_until_ready(sim(X).distance)
                rate = a.n / (time.perf_counter() - t0)
                e = np.abs(d - ref) * 100
                row = {"worst_cm": float(e.max()), "median_cm": float(np.median(e)), "traj_per_s": rate}
                if dt == "auto":
                    row["steps"] = hist
                if isinstance(dt, step_rule.StepRule):
                    label = f"rule turn_rad {dt.turn_rad:g}, cm_moment {dt.cm_moment:g}"
                else:
                    label = "auto" if dt == "auto" else f"{dt * 1e3:g} ms"
                res["results"].setdefault(str(seed), {}).setdefault(method, {})[label] = row
                print(
                    f"  {method:<7} dt {label:<7} worst {row['worst_cm']:7.3f} cm  median {row['median_cm']:7.4f} cm  "
                    f"{rate:8,.0f} traj/s" + (f"  steps {hist}" if dt == "auto" else ""),
                    flush=True,
                )
    tumbling_seeds = [int(s) for s in a.tumbling_seeds.split(",") if s.strip()]
    if tumbling_seeds:
        res["tumbling"] = tumbling(tumbling_seeds)
    res["tumble_halvings"] = tumble_halvings(a.cache)
    if a.tumbling_only:
        res["tumbling_command"] = command(__file__, argv)
    else:
        res["command"] = command(__file__, argv)
        res.pop("tumbling_command", None)
    res["machine"] = machine()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(res, indent=2) + "\n")
    write_markdown(md, markdown(res))
    print(f"wrote {a.out}, {md}")
    return 0


def tumbling(seeds, n: int = 4500, tol: float = 1e-10) -> dict:
    """The tumbling part of the module docstring (float64 must be enabled)."""
    model = aero.default_model()
    X = np.concatenate(
        [np.random.default_rng(s).uniform(variables.GA_LOW, variables.GA_HIGH, (n, variables.N_VARS)) for s in seeds]
    )
    origin = [(s, i) for s in seeds for i in range(n)]
    rates = jax.vmap(lambda x: step_rule.release_rates(variables.to_si(x), aero=model))(jnp.asarray(X))
    pick = np.nonzero(np.asarray(rates.tumble) > 2.0)[0]
    S = X[pick]
    t0 = time.perf_counter()
    ref_fn = jax.jit(jax.vmap(lambda x: reference.reference_flight(x, aero=model, rtol=tol, atol=tol).distance))
    ref = np.asarray(ref_fn(jnp.asarray(S)))
    print(
        f"tumbling (tau > 2): {len(S)} of {len(X)} GA-box releases (seeds {seeds}), reference in "
        f"{time.perf_counter() - t0:.1f} s",
        flush=True,
    )
    out = {"seeds": list(seeds), "n_per_seed": n, "releases": int(len(S)), "reference_tol": tol, "steps": {}}
    worst_at_rule = None
    for dt in (0.00125, 0.000625, 0.0003125):
        solver = InertialLawsonRK4(step=dt)
        sim = jax.jit(
            jax.vmap(lambda x, s=solver: throw.simulate(x, aero=model, solver=s, loop=throw.While()).distance)
        )
        for dtype in (jnp.float32, jnp.float64):
            e = np.abs(np.asarray(sim(jnp.asarray(S, dtype)), np.float64) - ref) * 100
            k = int(np.argmax(e))
            row = {
                "worst_cm": float(e.max()),
                "over_1cm": int((e > 1.0).sum()),
                "p99_cm": float(np.percentile(e, 99)),
                "median_cm": float(np.median(e)),
                "worst_release": list(origin[pick[k]]),
            }
            out["steps"].setdefault(f"{dt * 1e3:g} ms", {})[np.dtype(dtype).name] = row
            if dt == 0.000625 and dtype == jnp.float32:
                worst_at_rule = k
            print(
                f"  {dt * 1e3:6.4g} ms {np.dtype(dtype).name}: worst {row['worst_cm']:.3f} cm (seed, release "
                f"{tuple(row['worst_release'])}), {row['over_1cm']} over 1 cm, 99th pct {row['p99_cm']:.3f} cm, "
                f"median {row['median_cm']:.4f} cm",
                flush=True,
            )
    assert worst_at_rule is not None
    x = S[worst_at_rule]
    f = jax.jit(lambda x: reference.reference_flight(x, aero=model, rtol=1e-11, atol=1e-11).distance)
    d0 = float(f(jnp.asarray(x)))
    rng = np.random.default_rng(0)
    cond = {}
    for eps in (1e-7, 1e-6):
        dd = [abs(float(f(jnp.asarray(x * (1 + eps * rng.standard_normal(x.shape))))) - d0) for _ in range(5)]
        cond[f"{eps:g}"] = float(max(dd) * 100)
    out["worst_at_rule"] = {
        "release": list(origin[pick[worst_at_rule]]),
        "r_revpers": float(x[variables.index("r")]),
        "max_change_cm_under_relative_perturbation": cond,
    }
    print(
        f"  worst at the rule's step, (seed, release) {tuple(origin[pick[worst_at_rule]])}, R "
        f"{x[variables.index('r')]:.4f} rev/s: its reference distance moves by up to "
        + ", ".join(f"{v:.2f} cm under {k}" for k, v in cond.items()),
        flush=True,
    )
    return out


def tumble_halvings(cache: Path, caps=(0, 1, 2, 3)) -> dict:
    """The last part of the module docstring: ``{table: {cap: row}}``."""
    import tempfile

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("shipped", *variants.VARIANTS):
            out[name] = _halvings(name, Path(tmp), cache, caps)
    return out


def _halvings(name: str, folder: Path, cache: Path, caps) -> dict:
    model, paths = variants.variant_model(name, folder)
    x = variants.releases(TABLE_RELEASES, TABLE_SEED)
    ref = variants.reference_distances(name, model, paths, x, cache)
    slow = slice(0, TABLE_RELEASES // 8)
    out = {}
    for cap in caps:
        solver = InertialLawsonRK4(step=step_rule.AUTO_STEP._replace(tumble_halvings=cap))
        d = np.asarray(make_batch_simulator(aero=model, solver=solver, backend=XLA(chunk=64))(x).distance)
        e = np.abs(d.astype(np.float64) - ref) * 100
        h = np.asarray(
            jax.vmap(lambda xi, s=solver: s.step_size(variables.to_si(xi), variables.Conditions(), model))(
                jnp.asarray(x)
            )
        )
        row = {
            "worst_cm": float(e.max()),
            "slow_spin_worst_cm": float(e[slow].max()),
            "mean_steps_per_s": float(np.mean(1 / h)),
        }
        out[str(cap)] = row
        print(
            f"  {name:13s} tumble halvings {cap}: worst {row['worst_cm']:.3f} cm, slowly spinning eighth "
            f"{row['slow_spin_worst_cm']:.3f} cm, mean 1/h {row['mean_steps_per_s']:.0f} steps/s of flight",
            flush=True,
        )
    return out


if __name__ == "__main__":
    raise SystemExit(main())
