"""``discus-jax sensitivity``: per-variable gradient, ± MC-range losses and variance shares of the distance."""

from __future__ import annotations

import json
import math

import numpy as np

from .. import defaults
from .. import variables as V
from ..batch import gradient_backend
from ..variables import InputError
from . import flags as F
from .outputs import Outputs, input_files, number_or_none

__all__ = ["register", "run"]


def register(sub):
    p = sub.add_parser(
        "sensitivity",
        help="per-variable gradient, ± MC-range losses and variance shares of the distance",
        description="For one design: the gradient of distance per Table 1 unit (mass per gram), the distance lost "
        "for a ± MC-range error in each variable alone (simulated), and each variable's first-order share of the "
        "variance of distance under the MC perturbation, checked by sampling; ranked. " + F.precision("sensitivity"),
    )
    F.add_design_flags(p, source=True)
    p.add_argument(
        "--mc-samples",
        type=F.whole,
        default=defaults.FRESH_SAMPLES,
        help=f"throws for the sampled total variance (default {defaults.FRESH_SAMPLES})",
    )
    p.add_argument(
        "--oat-samples",
        type=F.whole,
        default=defaults.OAT_SAMPLES,
        help=f"throws per variable perturbed alone (default {defaults.OAT_SAMPLES})",
    )
    p.add_argument("--seed", type=F.seed, default=0)
    F.add_backend_flag(p)
    F.add_output_flags(p, json="print one JSON object", plot="bar chart of the shares and losses")
    F.add_condition_flags(p)
    F.add_aero_flags(p)
    F.add_integrator_flags(p)
    p.set_defaults(func=run)


def run(args) -> int:
    x = F.design_from_args(args)
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    if int(args.mc_samples) < 2:
        raise InputError(f"--mc-samples = {args.mc_samples}: valid range is [2, inf)")
    if int(args.oat_samples) < 2:
        raise InputError(f"--oat-samples = {args.oat_samples}: valid range is [2, inf)")
    from ..resources import check_memory, throw_bytes

    throws = max(1 + int(args.mc_samples), V.N_VARS * int(args.oat_samples))
    check_memory(
        throws * throw_bytes("float64"),
        f"--mc-samples = {args.mc_samples} / --oat-samples = {args.oat_samples} ({throws:,} throws in one call)",
        "give smaller sample counts",
    )
    model = F.aero_from_args(args)
    backend = F.backend_from_args(args)
    with F.library_error("--backend", args.backend):
        gradient_backend(backend, model, integ.solver, np.float64)
    with Outputs(input_files(args)) as outs:
        plot = outs.file("--plot", args.plot, figure=True)
        code = _run(args, x, cond, integ, model, plot, backend)
        outs.commit()
    return code


def _run(args, x, cond, integ, model, plot, backend) -> int:
    import jax

    from .. import sensitivities as S
    from .simulate import not_resolved_error

    sim = F.batch_simulator(integ, cond, model, backend=backend)
    nominal = sim(x[None])
    if not bool(np.asarray(nominal.resolved)[0]):
        raise not_resolved_error()
    if not bool(np.asarray(nominal.landed)[0]):
        raise InputError(
            f"the throw does not land within --t-max = {integ.t_max:g} s: it has no distance to be sensitive; "
            "give a longer --t-max"
        )
    s = S.sensitivity(
        x,
        sim,
        cond,
        model,
        key=jax.random.key(int(args.seed)),
        n=int(args.mc_samples),
        m=int(args.oat_samples),
        backend=backend,
        **integ.kwargs,
    )
    share_l, share_s = s.share_linear, s.share_oat
    rows = []
    for i in s.order:
        var = V.VARIABLES[i]
        rows.append(
            {
                "name": var.name,
                "gradient": number_or_none(s.gradient[i] * S.DISPLAY_SCALE[i]),
                "gradient_unit": S.DISPLAY_UNITS[i],
                "mc_half_width": float(V.MC_HALF_WIDTH[i]),
                "mc_half_width_unit": var.unit,
                "gradient_times_half_width_m": number_or_none(s.gradient[i] * V.MC_HALF_WIDTH[i]),
                "loss_minus_m": number_or_none(s.loss_minus[i]),
                "loss_plus_m": number_or_none(s.loss_plus[i]),
                "variance_linear_m2": number_or_none(s.var_linear[i]),
                "variance_sampled_alone_m2": {
                    "value": number_or_none(s.var_oat[i]),
                    "se": number_or_none(s.var_oat_se[i]),
                },
                "share_linear": number_or_none(share_l[i]),
                "share_sampled_alone": number_or_none(share_s[i]),
            }
        )
    doc = {
        "design": V.as_dict(x),
        "distance_m": number_or_none(s.distance),
        "variance_linear_m2": number_or_none(np.sum(s.var_linear)),
        "variance_sampled_m2": {"value": number_or_none(s.var_total), "se": number_or_none(s.var_total_se)},
        "sd_linear_m": number_or_none(math.sqrt(np.sum(s.var_linear))),
        "sd_sampled_m": number_or_none(math.sqrt(max(s.var_total, 0.0))),
        "samples_total": s.samples_total,
        "samples_alone_per_variable": s.samples_oat,
        "integrator": integ.json(),
        "gradient_backend": gradient_backend(backend, model, integ.solver, np.float64).name,
        "ranked": rows,
    }
    if args.json:
        print(json.dumps(doc))
    else:
        print(f"distance {s.distance:.3f} m; under the MC perturbation (Table 1 ranges, uniform):")
        print(
            f"  SD of distance: first order sqrt(Σ g_i² σ_i²) = {doc['sd_linear_m']:.3f} m, sampled "
            f"{doc['sd_sampled_m']:.3f} m (n = {s.samples_total}; variance {s.var_total:.3f} ± {s.var_total_se:.3f} m²)"
        )
        print(
            f"{'variable':9s} {'gradient':>12s} {'unit':11s} {'g·h [m]':>8s} {'lost -h':>8s} {'lost +h':>8s} "
            f"{'share 1st':>9s} {'alone':>7s}"
        )
        for r in rows:
            print(
                f"{r['name']:9s} {r['gradient']:12.4g} {r['gradient_unit']:11s} {r['gradient_times_half_width_m']:8.3f} "
                f"{r['loss_minus_m']:8.3f} {r['loss_plus_m']:8.3f} {100 * r['share_linear']:8.1f}% "
                f"{100 * r['share_sampled_alone']:6.1f}%"
            )
        print(
            "lost ±h: D(x) - D(x ± h_i) simulated with variable i alone off by its MC half-width h_i; "
            f"share 1st: g_i² σ_i² / Σ; alone: sampled variance with i alone perturbed (m = {s.samples_oat}) "
            "over the sampled total"
        )
    if plot is not None:
        from ..plots import plot_sensitivity

        plot_sensitivity(rows, plot.tmp, title=f"sensitivity at distance {s.distance:.2f} m")
        if not args.json:
            print(f"plot {plot.path}")
    return 0
