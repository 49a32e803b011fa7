"""``discus-jax simulate``: one throw, its outputs (eqs 17, 19-20) and a trajectory figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import variables as V
from ..variables import InputError
from . import flags as F
from .outputs import Outputs, input_files, number_or_none

__all__ = ["register", "run", "flight_summary", "resolved", "not_resolved_error"]


def resolved(fl) -> np.ndarray:
    """``bool[...]``: :attr:`Flight.resolved <discus_jax.flight.Flight>`, the integrator's step
    resolves the throw and its outputs are numbers. A throw it does not (a spin or dynamic
    pressure far outside a human throw) has no distance, landed or not."""
    return np.asarray(fl.resolved, dtype=bool)


def not_resolved_error(what: str = "the throw") -> InputError:
    return InputError(
        f"{what} is not resolved: the integrator's step cannot follow it, so it has no distance "
        "(spin or wobble rates --r/--p/--q, --speed or --rho far outside a human throw?)"
    )


def flight_summary(fl) -> dict:
    """The ``--json`` object of ``simulate``."""
    return {
        "distance_m": number_or_none(fl.distance) if bool(fl.landed) else None,
        "x_m": number_or_none(fl.x),
        "y_m": number_or_none(fl.y),
        "flight_time_s": number_or_none(fl.flight_time),
        "in_sector": bool(fl.in_sector),
        "landed": bool(fl.landed),
        "resolved": bool(fl.resolved),
        "max_height_m": number_or_none(fl.max_height),
        "release_aoa_deg": number_or_none(fl.release_aoa_deg),
    }


def register(sub):
    s = sub.add_parser(
        "simulate",
        help="simulate one throw",
        description="Simulate one throw (default: Table 2's sweet spot). " + F.precision("simulate"),
    )
    F.add_design_flags(s)
    F.add_condition_flags(s)
    F.add_aero_flags(s)
    F.add_integrator_flags(s)
    F.add_output_flags(s, json="print one JSON object", plot="write a trajectory figure (PNG; 3-D, top, side views)")
    s.set_defaults(func=run)


def _step_text(x, cond, model, integ: F.Integrator) -> str:
    if integ.dt != "auto":
        return f"dt {float(integ.dt) * 1e3:g} ms"
    import jax.numpy as jnp

    h_ms = float(integ.solver.step_size(V.to_si(jnp.asarray(x, jnp.float64)), cond, model)) * 1e3
    return f"dt auto ({h_ms:g} ms for this throw)"


def run(args) -> int:
    x = F.design_from_args(args)
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    model = F.aero_from_args(args)
    with Outputs(input_files(args)) as outputs:
        plot = outputs.file("--plot", args.plot, figure=True)

        import jax
        import jax.numpy as jnp

        from ..throw import simulate

        record = plot is not None
        fl = jax.jit(lambda x: simulate(x, cond, model, record=record, **integ.kwargs))(jnp.asarray(x, jnp.float64))
        if not resolved(fl):
            raise not_resolved_error()
        out = flight_summary(fl)
        if plot is not None:
            from ..plots import plot_trajectory

            tr = fl.trajectory
            pos = np.asarray(tr.y)[np.asarray(tr.valid), 0:3]
            land = (float(fl.x), float(fl.y)) if out["landed"] else None
            info = (
                f"distance {out['distance_m']:.2f} m, flight {out['flight_time_s']:.2f} s, "
                f"max height {out['max_height_m']:.2f} m"
                if out["landed"]
                else f"not landed within {integ.t_max:g} s"
            )
            plot_trajectory(pos, land, plot.tmp, title="discus-jax simulate", sector_deg=cond.sector_deg, info=info)
        outputs.commit()

    if args.json:
        print(json.dumps(out))
        return 0
    if out["landed"]:
        print(f"distance      {out['distance_m']:.2f} m   (F1 = {-out['distance_m']:.2f} m, eq 17)")
        print(
            f"landing point X {out['x_m']:.2f} m, Y {out['y_m']:+.2f} m   "
            f"({'inside' if out['in_sector'] else 'OUTSIDE'} the {cond.sector_deg:g}° sector)"
        )
    else:
        print(f"not landed within {integ.t_max:g} s (no distance)")
    print(f"flight time   {out['flight_time_s']:.3f} s")
    print(f"max height    {out['max_height_m']:.2f} m")
    print(f"release AoA   {out['release_aoa_deg']:.2f} deg")
    aero_txt = "off (vacuum)" if args.no_aero else Path(model.table.source).name + " / " + model.method
    print(
        f"model         {integ.formulation} RK4, {_step_text(x, cond, model, integ)}; aero "
        f"{aero_txt}{' + hysteresis' if args.hysteresis else ''}"
    )
    if plot is not None:
        print(f"plot          {plot.path}")
    return 0
