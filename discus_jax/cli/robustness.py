"""``discus-jax robustness``: F2 (eq 18), mean perturbed distance and foul fraction of one candidate."""

from __future__ import annotations

import json

import numpy as np

from .. import defaults
from ..robustness import SAMPLERS
from ..variables import InputError
from . import flags as F
from .progress import Progress

__all__ = ["register", "run"]


def register(sub):
    p = sub.add_parser(
        "robustness",
        help="F2 (eq 18), mean perturbed distance and foul fraction of one candidate",
        description="Re-evaluate a candidate's robustness by Monte-Carlo perturbation within Table 1's MC ranges. "
        + F.precision("robustness"),
    )
    F.add_design_flags(p, source=True)
    p.add_argument(
        "--mc-samples",
        type=F.whole,
        default=defaults.ROBUSTNESS_SAMPLES,
        help=f"perturbed throws n (default {defaults.ROBUSTNESS_SAMPLES})",
    )
    p.add_argument("--sampler", default="mc", help=f"{', '.join(SAMPLERS)} (default mc)")
    p.add_argument("--seed", type=F.seed, default=0)
    F.add_output_flags(p, json="print one JSON object")
    F.add_condition_flags(p)
    F.add_aero_flags(p)
    F.add_integrator_flags(p)
    F.add_backend_flag(p)
    p.set_defaults(func=run)


#: Perturbed throws per call: larger --mc-samples are streamed in calls of this size and pooled.
STREAM = 262_144
#: The most perturbed throws a run may take (F2's standard error is ~1e-4 m there; 30 minutes of work).
MAX_SAMPLES = 100_000_000


def run(args) -> int:
    x = F.design_from_args(args)
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    model = F.aero_from_args(args)
    n = int(args.mc_samples)
    if not 2 <= n <= MAX_SAMPLES:
        raise InputError(
            f"--mc-samples = {n}: valid range is [2, {MAX_SAMPLES:,}] (eq 18 divides by n - 1; beyond, the "
            "standard error of F2 is below 0.1 mm and the run takes hours)"
        )
    import jax
    import jax.numpy as jnp

    from ..robustness import make_robust_evaluator, pool_robustness, sampler_from_name

    sampler = sampler_from_name(args.sampler, int(args.seed))  # a bad --sampler is refused before any compile
    if n > STREAM and args.sampler == "sobol":
        raise InputError(
            f"--mc-samples = {n} with --sampler sobol: one scrambled Sobol' set holds at most {STREAM:,} points "
            "here; give --sampler mc or lhs for more (streamed in parts and pooled)"
        )
    parts = [STREAM] * (n // STREAM) + ([n % STREAM] if n % STREAM else [])
    if len(parts) > 1 and parts[-1] < 2:  # eq 18 needs 2 throws per part
        parts[-2], parts[-1] = parts[-2] - 1, parts[-1] + 1
    evaluators: dict = {}
    key = jax.random.key(int(args.seed))
    progress = Progress("robustness", "throws")
    r, done = None, 0
    for c, m in enumerate(parts):
        if m not in evaluators:
            evaluators[m] = make_robust_evaluator(
                cond, model, n=m, sampler=sampler, dtype=jnp.float64, backend=F.backend_from_args(args), **integ.kwargs
            )
        k = key if len(parts) == 1 else jax.random.fold_in(key, c)  # one part: the key itself, as always
        part = jax.tree_util.tree_map(np.asarray, evaluators[m](jnp.asarray(x[None], jnp.float64), k))
        r = part if r is None else jax.tree_util.tree_map(np.asarray, pool_robustness(r, part))
        done += m
        progress(done, n)
    progress.close()
    assert r is not None
    if not bool(np.isfinite(np.asarray(r.f2[0]))):
        from .simulate import not_resolved_error

        raise not_resolved_error("the candidate or some of its perturbed throws")
    res = {
        "distance_m": float(r.distance[0]) if bool(r.landed[0]) else None,
        "f2_m": float(r.f2[0]),
        "f2_se_m": float(r.f2_se[0]),
        "mean_distance_m": float(r.mean_distance[0]),
        "mean_distance_se_m": float(r.mean_distance_se[0]),
        "expected_legal_m": float(r.expected_legal[0]),
        "expected_legal_se_m": float(r.expected_legal_se[0]),
        "foul_fraction": float(r.foul_fraction[0]),
        "foul_fraction_se": float(r.foul_fraction_se[0]),
        "n": n,
    }
    if args.json:
        print(json.dumps(res))
        return 0
    dist = res["distance_m"]
    print(f"distance                 {dist:.2f} m" if dist is not None else "distance                 not landed")
    print(
        f"F2 (eq 18)               {res['f2_m']:.3f} ± {res['f2_se_m']:.3f} m   (n = {n}, {args.sampler}, seed {args.seed})"
    )
    print(f"mean perturbed distance  {res['mean_distance_m']:.2f} ± {res['mean_distance_se_m']:.2f} m")
    print(
        f"expected legal distance  {res['expected_legal_m']:.2f} ± {res['expected_legal_se_m']:.2f} m   (a foul scores 0 m)"
    )
    print(f"foul fraction            {100 * res['foul_fraction']:.1f} ± {100 * res['foul_fraction_se']:.1f} %")
    return 0
