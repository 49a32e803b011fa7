"""F2 (eq 18) from 50 throws: which estimator scatters least, and how far can one go?

    python experiments/f2_estimators.py [--n 50] [--repeats 200] [--reference 20000] [--quick] [--out DIR] [--tables]

At one design (default Table 2's, the command line's float32 batch simulator, Table 1's MC
ranges), each estimator is computed ``--repeats`` times on independent perturbation sets of
``--n`` throws; the table gives the mean and the standard deviation of the estimates (and the sd of
the first ten, the issue's "10 seeds"), the distance of the mean from plain Monte Carlo at
``--reference`` throws, the trajectories one estimate costs, and the efficiency against plain
Monte Carlo (variance x cost, both measured here; > 1 is better):

* ``mc``, ``lhs``, ``sobol``: eq (18) on the samplers of :mod:`discus_jax.samplers`;
* ``antithetic``: n/2 Monte Carlo draws and their negatives;
* ``cv``: :func:`discus_jax.robustness.f2_control_variate`, the first-order control variate
  ``c = (g · Δ)^2`` with its exact mean, ``g`` the distance's gradient at the design (the native
  kernel's tangents where they run); on ``mc`` and ``lhs`` draws. Unbiased for any ``g``;
* ``cv2``: the second-order Taylor term added, ``c = (g · Δ + Δ^T H Δ / 2)^2`` with its exact mean
  (moments of independent uniforms: ``E Δ^2 = h^2/3``, ``E Δ^4 = h^4/5``), ``H`` by central
  differences of the gradient (step 5 % of each half-width); still unbiased.

The limit: how good can any control variate built from a smooth surrogate of the distance be?
A cubic polynomial in the five release angles (with all quadratic terms in the 14 variables),
fitted by least squares to half of the reference throws, leaves ``Var(s - s_hat)`` on the other
half; that is the variance a control variate with that surrogate (and its exact mean) would
leave, so ``sqrt(Var(s - s_hat) / n) / (2 F2)`` bounds the sd such an estimator can reach at n
(an oracle: the surrogate costs thousands of throws per design). Beside it, the n that plain
Monte Carlo needs for an sd of ``--target`` m.

Writes ``summary.json`` and ``summary.md`` into ``--out`` (default
``experiments/results/f2_estimators``); ``--tables`` rewrites the table from the stored JSON.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import ROOT, TABLES_HELP, command, machine, md_table, num, stored, table_line, write_markdown  # noqa: E402

from discus_jax.batch import make_batch_simulator  # noqa: E402
from discus_jax.objectives import f2 as eq18  # noqa: E402
from discus_jax.robustness import Throws, f2_control_variate  # noqa: E402
from discus_jax.samplers import LatinHypercube, MonteCarlo, SobolShift, perturbations  # noqa: E402
from discus_jax.variables import MC_HALF_WIDTH, SWEET_SPOT, as_dict, validate_design  # noqa: E402

OUT = ROOT / "experiments/results/f2_estimators"
H = np.asarray(MC_HALF_WIDTH, float)
ANGLES = range(5)  # gamma, chi, yaw, pitch, roll


def distances(sim, X) -> np.ndarray:
    fl = sim(np.asarray(X))
    return np.where(np.asarray(fl.landed), np.asarray(fl.distance, float), 0.0)


def gradient_function(sim):
    """``X -> ∂D/∂x`` at the rows of ``X`` through the batch simulator (the native kernel's tangents
    on a CPU), compiled once."""

    def dist(x):
        fl = sim(x[None])
        return jnp.where(fl.landed[0], fl.distance[0], 0.0)

    one = jax.jit(jax.vmap(jax.grad(dist)))
    return lambda X: np.asarray(one(jnp.asarray(X, sim.dtype)), float)


def hessian(x, g_of) -> np.ndarray:
    """Central differences of the gradient, step 5 % of each half-width, symmetrized."""
    eps = 0.05 * H
    X = np.concatenate([x + np.diag(eps), x - np.diag(eps)])
    G = g_of(X)
    Hm = (G[:14] - G[14:]) / (2 * eps[:, None])
    return 0.5 * (Hm + Hm.T)


def second_order_mean(g, Hm) -> float:
    """``E[(g·Δ + ΔᵀHΔ/2)^2]`` for independent ``Δ_k`` uniform on ±h_k: the odd moments vanish, so
    ``Σ g_k^2 h_k^2/3 + E[(ΔᵀHΔ)^2]/4`` with ``E Δ_k^4 = h_k^4/5``, ``E Δ_j^2 Δ_k^2 = h_j^2 h_k^2/9``."""
    A = Hm * np.outer(H, H)  # in units of δ
    d = np.diag(A)
    quart = np.sum(d**2) / 5 + (np.sum(np.outer(d, d)) - np.sum(d**2)) / 9 + 2 * (np.sum(A**2) - np.sum(d**2)) / 9
    return float(np.sum(g**2 * H**2) / 3 + quart / 4)


def cv2(e, delta, g, Hm, ec) -> np.ndarray:
    D = delta * H
    q = D @ g + 0.5 * np.einsum("...ni,ij,...nj->...n", D, Hm, D)
    n = e.shape[-1]
    return np.sqrt(np.maximum((np.sum(e**2 - q**2, axis=-1) + n * ec) / (n - 1), 0.0))


def surrogate_limit(e, delta, n: int) -> dict:
    """The oracle control variate (module docstring): fit on half, residual variance on the other."""
    d = delta
    quad = [d[:, i] * d[:, j] for i, j in itertools.combinations_with_replacement(range(14), 2)]
    cub = [d[:, i] * d[:, j] * d[:, k] for i, j, k in itertools.combinations_with_replacement(ANGLES, 3)]
    X = np.column_stack([np.ones(len(e)), d, *quad, *cub])
    half = len(e) // 2
    coef, *_ = np.linalg.lstsq(X[:half], e[:half], rcond=None)
    s, s_hat = e[half:] ** 2, (X[half:] @ coef) ** 2
    r2 = 1 - np.var(e[half:] - X[half:] @ coef) / np.var(e[half:])
    f2 = float(np.sqrt(np.mean(e**2)))
    ratio = float(np.var(s - s_hat) / np.var(s))
    return {
        "terms": int(X.shape[1]),
        "fitted_on": half,
        "r2_distance": float(r2),
        "var_ratio": ratio,
        "sd_at_n_m": float(np.sqrt(np.var(s - s_hat) / n) / (2 * f2)),
    }


def study(x, n: int, repeats: int, reference: int, seed: int, target: float) -> dict:
    sim = make_batch_simulator()  # float32, as the command line's robustness
    key = jax.random.PRNGKey(seed)
    fc = distances(sim, x[None])[0]

    def fly(delta):  # [R, m, 14] -> e [R, m]
        X = x + delta.reshape(-1, 14) * H
        return distances(sim, X).reshape(delta.shape[:-1]) - fc

    # the gradient (and its cost against a forward throw, per row of a batch, warm, in this process)
    g_of = gradient_function(sim)
    batch = np.repeat(x[None], 28, 0)
    for _ in range(2):
        t = time.perf_counter()
        g_of(batch)
        t_grad = (time.perf_counter() - t) / len(batch)
        t = time.perf_counter()
        fly(np.zeros((1, 1000, 14)))
        t_fwd = (time.perf_counter() - t) / 1000
    g = g_of(x[None])[0]
    Hm = hessian(x, g_of)
    ec2 = second_order_mean(g, Hm)

    draws = {
        name: np.asarray(perturbations(jax.random.fold_in(key, i), repeats, n, s, dtype=np.float64))
        for i, (name, s) in enumerate((("mc", MonteCarlo()), ("lhs", LatinHypercube()), ("sobol", SobolShift())))
    }
    half = np.asarray(perturbations(jax.random.fold_in(key, 9), repeats, n // 2, MonteCarlo(), dtype=np.float64))
    draws["antithetic"] = np.concatenate([half, -half], axis=1)
    e = {k: fly(v) for k, v in draws.items()}
    G = np.broadcast_to(g, (repeats, 14))

    def cv(k):
        d = np.concatenate([np.full((repeats, 1), fc), fc + e[k]], 1)
        t_ = Throws(d, d, np.ones(d.shape, bool), np.ones(d.shape))  # only the distances are read
        return np.asarray(f2_control_variate(t_, draws[k], G)[0])

    grad_cost = 1 + t_grad / t_fwd  # the nominal throw and the gradient, in forward trajectories
    est = {
        "mc": (np.asarray(eq18(np.zeros(repeats), e["mc"])), n + 1),
        "lhs": (np.asarray(eq18(np.zeros(repeats), e["lhs"])), n + 1),
        "sobol": (np.asarray(eq18(np.zeros(repeats), e["sobol"])), n + 1),
        "antithetic": (np.asarray(eq18(np.zeros(repeats), e["antithetic"])), n + 1),
        "cv (mc)": (cv("mc"), n + grad_cost),
        "cv (lhs)": (cv("lhs"), n + grad_cost),
        "cv2 (mc)": (cv2(e["mc"], draws["mc"], g, Hm, ec2), n + grad_cost + 28 * t_grad / t_fwd),
    }
    ref_delta = np.asarray(perturbations(jax.random.fold_in(key, 99), 1, reference, MonteCarlo(), dtype=np.float64))
    ref_e = fly(ref_delta)[0]
    s = ref_e**2
    ref_f2 = float(np.sqrt(np.sum(s) / (reference - 1)))
    ref_se = float(np.sqrt(reference * np.var(s, ddof=1)) / (2 * (reference - 1) * ref_f2))
    base_var = float(np.var(est["mc"][0], ddof=1))
    rows = {}
    for name, (v, cost) in est.items():
        var = float(np.var(v, ddof=1))
        rows[name] = {
            "mean_m": float(np.mean(v)),
            "sd_m": float(np.sqrt(var)),
            "sd_first10_m": float(np.std(v[:10], ddof=1)),
            "bias_vs_reference_m": float(np.mean(v) - ref_f2),
            "trajectories": float(cost),
            "efficiency_vs_mc": float(base_var * (n + 1) / (var * cost)),
        }
    return {
        "design": as_dict(x),
        "nominal_distance_m": float(fc),
        "n": n,
        "repeats": repeats,
        "seed": seed,
        "target_sd_m": target,
        "gradient_s": t_grad,
        "forward_s_per_throw": t_fwd,
        "gradient_in_forward_throws": t_grad / t_fwd,
        "reference": {"n": reference, "f2_m": ref_f2, "f2_se_m": ref_se},
        "estimators": rows,
        "limit": surrogate_limit(ref_e, ref_delta[0], n),
        "loses_over_4m_fraction": float(np.mean(ref_e < -4.0)),
        "mc_n_for_target": int(np.ceil(np.var(s) / (4 * ref_f2**2 * target**2))),
    }


def markdown(res: dict) -> str:
    n, ref = res["n"], res["reference"]
    head = [
        "estimator",
        "mean F2 [m]",
        f"sd, {res['repeats']} repeats [m]",
        "sd, first 10 [m]",
        f"mean - MC at {ref['n']:,} [m]",
        "trajectories",
        "efficiency vs mc",
    ]
    rows = [
        [
            name,
            num(r["mean_m"], ".3f"),
            num(r["sd_m"], ".3f"),
            num(r["sd_first10_m"], ".3f"),
            num(r["bias_vs_reference_m"], "+.3f"),
            num(r["trajectories"], ".1f"),
            num(r["efficiency_vs_mc"], ".2f"),
        ]
        for name, r in res["estimators"].items()
    ]
    lim = res["limit"]
    lines = [
        f"F2 at {n} throws, design at {res['nominal_distance_m']:.2f} m; plain MC at {ref['n']:,} throws: "
        f"{ref['f2_m']:.3f} ± {ref['f2_se_m']:.3f} m; {100 * res['loses_over_4m_fraction']:.1f} % of those throws "
        "fly more than 4 m shorter than the design.",
        "",
        *md_table(head, rows),
        "",
        f"A gradient (14 tangents) costs {res['gradient_in_forward_throws']:.1f} forward throws here "
        f"({1e3 * res['gradient_s']:.2f} ms against {1e3 * res['forward_s_per_throw']:.3f} ms a throw, "
        "each per row of a batch); "
        "`cv2`'s Hessian 28 more gradients. Efficiency: plain MC's variance x cost over the estimator's.",
        "",
        f"The limit of control variates: a surrogate with {lim['terms']} terms (cubic in the five release angles) "
        f"fitted to {lim['fitted_on']:,} throws of this design explains {100 * lim['r2_distance']:.1f} % of the "
        f"variance of the distance, yet leaves {100 * lim['var_ratio']:.1f} % of the variance of "
        f"s = (FD - FD_c)^2: with its exact mean it would give an sd of {lim['sd_at_n_m']:.3f} m at n = {n} "
        f"(target {res['target_sd_m']} m). Plain MC needs n = {res['mc_n_for_target']:,} for an sd of "
        f"{res['target_sd_m']} m.",
        "",
        table_line(res, "python experiments/f2_estimators.py"),
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--design", type=float, nargs=14, metavar="X", help="14 values, Table 1 units (Table 2's)")
    ap.add_argument("--n", type=int, default=50, help="throws per estimate (50)")
    ap.add_argument("--repeats", type=int, default=200, help="independent estimates per estimator (200)")
    ap.add_argument("--reference", type=int, default=20000, help="plain MC throws of the reference (20000)")
    ap.add_argument("--target", type=float, default=0.05, help="the sd to reach [m] (0.05)")
    ap.add_argument("--seed", type=int, default=2500)
    ap.add_argument("--quick", action="store_true", help="20 repeats, 4,000 reference throws")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = ap.parse_args(argv)
    if a.n < 4 or a.n % 2 or a.repeats < 10 or a.reference < 200:
        ap.error(f"--n = {a.n} (even, >= 4), --repeats = {a.repeats} (>= 10), --reference = {a.reference} (>= 200)")
    if a.tables:
        res = stored(a.out / "summary.json", "f2_estimators.py")
    else:
        if a.quick:
            a.repeats, a.reference = 20, 4000
        x = SWEET_SPOT.astype(float) if a.design is None else validate_design(np.array(a.design), flags=True)
        t0 = time.perf_counter()
        res = {"command": command(__file__, argv), "machine": machine()}
        res |= study(np.asarray(x, float), a.n, a.repeats, a.reference, a.seed, a.target)
        res["wall_s"] = time.perf_counter() - t0
        a.out.mkdir(parents=True, exist_ok=True)
        (a.out / "summary.json").write_text(json.dumps(res, indent=2) + "\n")
    md = write_markdown(a.out / "summary.md", markdown(res))
    print(md.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
