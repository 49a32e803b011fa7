"""``discus-jax aero``: interpolated CD, CL, CM of a discus geometry against the angle of attack."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .. import variables as V
from ..variables import InputError
from . import flags as F
from .outputs import Outputs, input_files

__all__ = ["register", "run"]

_SIZES = ("d_fca", "r_mr", "thk", "w")


def register(sub):
    a = sub.add_parser(
        "aero",
        help="interpolated aerodynamic coefficients",
        description="Print CD, CL, CM for a discus geometry. " + F.precision("aero"),
    )
    ss = V.SWEET_SPOT
    for name in _SIZES:
        var = V.VARIABLES[V.index(name)]
        a.add_argument(var.flag, dest=name, type=F.number, default=float(ss[V.index(name)]), help=f"{var.symbol} [mm]")
    a.add_argument(
        "--aoa",
        type=F.number,
        nargs="+",
        default=[0, 10, 20, 25, 30, 35, 40, 60, 90],
        metavar="A",
        help="angles of attack [deg], each in [-90, 90]",
    )
    F.add_aero_flags(a, model_options=False)
    F.add_output_flags(a, json="print one JSON object", plot="plot CD, CL, CM against AoA (PNG)")
    a.set_defaults(func=run)


def run(args) -> int:
    sizes = {n: getattr(args, n) for n in _SIZES}
    x = V.validate_design(V.design(**sizes), flags=True)  # the sizes' physical ranges
    for a in args.aoa:
        if not (math.isfinite(a) and -90 <= a <= 90):
            raise InputError(f"--aoa = {a:g} deg: valid range is [-90, 90] deg")
    model = F.aero_from_args(args)
    with Outputs(input_files(args)) as outputs:
        plot = outputs.file("--plot", args.plot, figure=True)

        import jax
        import jax.numpy as jnp

        from .. import aero

        x_si = V.to_si(jnp.asarray(x, jnp.float64))
        curve = aero.prepare(model, x_si)
        f = jax.jit(jax.vmap(lambda a: aero.coefficients(model, curve, a)))
        aoa = np.asarray(args.aoa, dtype=float)
        c = np.asarray(f(jnp.asarray(aoa)))
        geometry = f"D_FCA {args.d_fca:g}, R_MR {args.r_mr:g}, THK {args.thk:g}, w {args.w:g} mm"
        if plot is not None:
            from ..plots import plot_coefficients

            grid = np.linspace(0.0, 90.0, 361)
            plot_coefficients(
                grid,
                np.asarray(f(jnp.asarray(grid))),
                plot.tmp,
                table_points=(aoa, c),
                title=f"{args.interp} interpolation, {geometry}",
            )
        outputs.commit()

    rows = [{"aoa_deg": float(a), "cd": float(r[0]), "cl": float(r[1]), "cm": float(r[2])} for a, r in zip(aoa, c)]
    if args.json:
        print(
            json.dumps(
                {
                    "d_fca_mm": args.d_fca,
                    "r_mr_mm": args.r_mr,
                    "thk_mm": args.thk,
                    "w_mm": args.w,
                    "interp": args.interp,
                    "table": model.table.source,
                    "coefficients": rows,
                }
            )
        )
        return 0
    print(
        f"geometry D_FCA {args.d_fca:g} mm, R_MR {args.r_mr:g} mm, THK {args.thk:g} mm, w {args.w:g} mm "
        f"({args.interp}; {Path(model.table.source).name})"
    )
    print(f"{'AoA [deg]':>10} {'CD':>8} {'CL':>8} {'CM':>8}")
    for r in rows:
        print(f"{r['aoa_deg']:10.2f} {r['cd']:8.4f} {r['cl']:8.4f} {r['cm']:8.4f}")
    if plot is not None:
        print(f"plot {plot.path}")
    return 0
