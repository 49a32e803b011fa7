"""``discus-jax robustness``: F2 (eq 18), mean perturbed distance and foul fraction of one candidate."""

from __future__ import annotations

import json

import numpy as np

from .. import defaults
from ..robustness import SAMPLERS
from . import flags as F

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


def run(args) -> int:
    x = F.design_from_args(args)
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    model = F.aero_from_args(args)
    import jax
    import jax.numpy as jnp

    from ..robustness import make_robust_evaluator, sampler_from_name

    ev = make_robust_evaluator(  # checks --sampler and --mc-samples first
        cond,
        model,
        n=int(args.mc_samples),
        sampler=sampler_from_name(args.sampler, int(args.seed)),
        dtype=jnp.float64,
        backend=F.backend_from_args(args),
        **integ.kwargs,
    )
    r = ev(jnp.asarray(x[None], jnp.float64), jax.random.key(int(args.seed)))
    if not bool(np.isfinite(np.asarray(r.f2[0]))):
        from .simulate import not_resolved_error

        raise not_resolved_error("the candidate or some of its perturbed throws")
    res = {
        "distance_m": float(r.distance[0]) if bool(r.landed[0]) else None,
        "f2_m": float(r.f2[0]),
        "mean_distance_m": float(r.mean_distance[0]),
        "foul_fraction": float(r.foul_fraction[0]),
    }
    if args.json:
        print(json.dumps(res))
        return 0
    dist = res["distance_m"]
    print(f"distance                 {dist:.2f} m" if dist is not None else "distance                 not landed")
    print(f"F2 (eq 18)               {res['f2_m']:.3f} m   (n = {args.mc_samples}, {args.sampler}, seed {args.seed})")
    print(f"mean perturbed distance  {res['mean_distance_m']:.2f} m")
    print(f"foul fraction            {100 * res['foul_fraction']:.1f} %")
    return 0
