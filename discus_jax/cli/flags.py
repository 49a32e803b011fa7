"""The flag groups the commands share and the one mapping from flags to library objects.

Each group has an ``add_*_flags(parser)`` that declares its flags and a
``*_from_args(args)`` that turns them into what the library takes:

============  =======================  ==============================================
group         flags                    library object
============  =======================  ==============================================
design        ``--gamma`` .. ``--w``   ``float[14]`` design, Table 1 units
              (``--from FILE --row K``)
conditions    ``--speed`` .. ``--il``  :class:`~discus_jax.variables.Conditions`
aero          ``--aero-table`` ...     :class:`~discus_jax.aero.AeroModel`
integrator    ``--formulation`` ...    the integrator keywords of ``simulate``
backend       ``--backend``            :class:`~discus_jax.batch.Backend` object
outputs       ``--json/--plot/--out``  :class:`~discus_jax.cli.outputs.Outputs`
============  =======================  ==============================================

Validation lives in the library (``validate_design``, ``Conditions.validate``, the
table loader, the integrator's and the batch simulator's checks); a mapping calls
it and turns its error into the :class:`~discus_jax.variables.InputError` that the
command line reports with exit status 2, naming the flag.
"""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import defaults
from .. import variables as V
from ..aero import DEFAULT_INTERPOLANT, INTERPOLANTS, interpolant_name
from ..batch import BACKENDS, Backend, backend_from_name
from ..solvers import FORMULATIONS, BodyRK4, Solver, solver_from_spec
from ..throw import DEFAULT_T_MAX, check_steps, check_t_max
from ..variables import InputError
from .designs import design_from_file, designs_from_csv

__all__ = [
    "number",
    "whole",
    "seed",
    "step",
    "path",
    "FORMULATIONS",
    "add_design_flags",
    "given_flags",
    "design_from_file",
    "designs_from_csv",
    "add_condition_flags",
    "add_aero_flags",
    "add_integrator_flags",
    "add_backend_flag",
    "backend_from_args",
    "precision",
    "add_output_flags",
    "design_from_args",
    "conditions_from_args",
    "aero_from_args",
    "integrator_from_args",
    "Integrator",
    "batch_simulator",
    "describe_integrator",
    "library_error",
]


# ----------------------------------------------------------------------------- value types


def number(s: str) -> float:
    """A float flag (NaN and inf pass here; the library's range check names them)."""
    try:
        return float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a number") from None


def whole(s: str) -> int:
    """An integer flag."""
    try:
        return int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a whole number") from None


#: The largest seed: JAX's keys, NumPy's generators and scipy's Sobol' scrambling all take [0, 2^32 - 1].
MAX_SEED = 2**32 - 1


def seed(s: str) -> int:
    """A random seed: a whole number in [0, 2^32 - 1] (numpy, scipy's Sobol' and JAX keys all take it)."""
    v = whole(s)
    if not 0 <= v <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{s!r}: a seed is a whole number in [0, {MAX_SEED}]")
    return v


def path(s: str) -> Path:
    """A file or folder flag: a non-empty path (argparse's ``Path("")`` would be the current folder)."""
    if not s.strip():
        raise argparse.ArgumentTypeError("an empty path; give a file or folder name")
    return Path(s)


def step(s: str):
    """``--dt``: a step [s] or ``auto``."""
    return "auto" if s.strip().lower() == "auto" else number(s)


def _number_or_derived(s: str) -> float:
    v = number(s)
    if math.isnan(v):  # NaN is the library's "derive it"; as a flag value it is a mistake
        raise argparse.ArgumentTypeError(f"{s!r} is not a number (leave --il out to derive I_L)")
    return v


@contextlib.contextmanager
def library_error(flag: str, value):
    """Turn a library ``ValueError`` about the setting behind ``flag`` into an :class:`InputError`."""
    try:
        yield
    except InputError:
        raise
    except ValueError as e:
        raise InputError(f"{flag} {value}: {e}") from None


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


# ----------------------------------------------------------------------------- design


def add_design_flags(p: argparse.ArgumentParser, defaults=V.SWEET_SPOT, *, source: bool = False):
    """One flag per Table 1 variable (default: the seed's sweet spot, Table 2).

    ``source``: also ``--from FILE`` (``sweet_spot.json``, a flat JSON object, or
    ``pareto.csv`` with ``--row K``), which the design flags given explicitly override.
    """
    if source:
        p.add_argument(
            "--from",
            dest="from_file",
            type=path,
            default=None,
            metavar="FILE",
            help="read the design from sweet_spot.json, a flat JSON object of the 14 variables, or pareto.csv "
            "with --row (design flags given explicitly override it)",
        )
        p.add_argument("--row", type=whole, default=None, metavar="K", help="row of pareto.csv (0 = first data row)")
    g = p.add_argument_group("design variables (Table 1 units; default: the seed's sweet spot, Table 2)")
    for var, d in zip(V.VARIABLES, defaults):
        g.add_argument(
            var.flag,
            dest=var.name,
            type=number,
            default=float(d),
            metavar="X",
            help=f"{var.symbol} {var.description} [{var.unit}] (GA range {var.ga_low:g}..{var.ga_high:g}; default {d:g})",
        )


def given_flags(argv) -> set[str]:
    """The ``--flags`` present on the command line (``--x=1`` counts as ``--x``)."""
    return {t.split("=", 1)[0] for t in (argv or []) if t.startswith("--")}


def design_from_args(args) -> np.ndarray:
    """Design flags (and ``--from`` / ``--row`` where the command has them) -> ``float[14]`` (Table 1 units).

    Checked by :func:`~discus_jax.variables.validate_design`; with ``--from``, the design
    flags given explicitly (``args.argv``) replace the file's values.
    """
    path, row = getattr(args, "from_file", None), getattr(args, "row", None)
    if path is None:
        if row is not None:
            raise InputError(f"--row = {row}: needs --from pareto.csv")
        x = np.array([getattr(args, n) for n in V.NAMES], dtype=float)
        return V.validate_design(x, flags=True)
    given = given_flags(getattr(args, "argv", None))
    keep = {v.name: float(getattr(args, v.name)) for v in V.VARIABLES if v.flag in given}
    return design_from_file(path, keep, row=row)


# ----------------------------------------------------------------------------- conditions


def add_condition_flags(p: argparse.ArgumentParser):
    """The fixed conditions of a throw (:class:`~discus_jax.variables.Conditions`)."""
    c = V.Conditions()
    g = p.add_argument_group("fixed conditions")
    g.add_argument("--speed", type=number, default=c.speed, help=f"release speed [m/s] (default {c.speed:g})")
    g.add_argument(
        "--release",
        type=number,
        nargs=3,
        default=list(c.release),
        metavar=("X", "Y", "Z"),
        help="release point [m], Z_E down (default 1.0 1.0 -1.6)",
    )
    g.add_argument("--rho", type=number, default=c.rho, help=f"air density [kg/m^3] (default {c.rho:g})")
    g.add_argument("--g", type=number, default=c.g, help=f"gravity [m/s^2] (default {c.g:g})")
    g.add_argument(
        "--wind",
        type=number,
        nargs=3,
        default=list(c.wind),
        metavar=("VX", "VY", "VZ"),
        help="constant wind [m/s] in X_E Y_E Z_E (head wind: negative VX; default 0 0 0)",
    )
    g.add_argument("--sector", type=number, default=c.sector_deg, help="landing sector angle [deg] (default 34.92)")
    g.add_argument(
        "--il",
        type=_number_or_derived,
        default=None,
        help="I_L about a diameter [kg m^2] (default: 0.5 I_T + m THK^2/12)",
    )


def conditions_from_args(args) -> V.Conditions:
    """Condition flags -> :class:`~discus_jax.variables.Conditions`, checked by ``Conditions.validate``."""
    rx, ry, rz = (float(v) for v in args.release)  # argparse gives three (nargs=3)
    wx, wy, wz = (float(v) for v in args.wind)
    c = V.Conditions(
        speed=float(args.speed),
        release=(rx, ry, rz),
        rho=float(args.rho),
        g=float(args.g),
        wind=(wx, wy, wz),
        sector_deg=float(args.sector),
        i_l=float("nan") if args.il is None else float(args.il),
    )
    return c.validate(flags=True)


# ----------------------------------------------------------------------------- aerodynamics


def add_aero_flags(p: argparse.ArgumentParser, *, model_options: bool = True):
    """The aerodynamic model; ``model_options=False`` keeps only the table and the interpolation."""
    a = p.add_argument_group("aerodynamics")
    a.add_argument(
        "--aero-table",
        type=path,
        default=None,
        metavar="PATH",
        help="coefficient CSV (d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm); default aero_data/seo2014_model.csv",
    )
    a.add_argument(
        "--interp",
        choices=tuple(INTERPOLANTS),
        default=interpolant_name(DEFAULT_INTERPOLANT),
        help="coefficient interpolation: rbf (default; polyharmonic RBF across geometries, linear in AoA), "
        "spline (RBF, C2 cubic in AoA), shepard/smooth (inverse-distance weights) or seo2014 (eq 16)",
    )
    a.add_argument(
        "--strict",
        action="store_true",
        help="refuse a table whose CL or CM is not zero at AoA 0 (default: warn)",
    )
    if not model_options:
        p.set_defaults(falling_table=None, no_aero=False, hysteresis=False)
        return
    a.add_argument(
        "--falling-table",
        type=path,
        default=None,
        metavar="PATH",
        help="falling-AoA branch CSV for --hysteresis with a user table",
    )
    a.add_argument("--no-aero", action="store_true", help="vacuum flight (no aerodynamic forces)")
    a.add_argument(
        "--hysteresis", action="store_true", help="EFD-style stall hysteresis (default off, as the seed's CFD)"
    )


def aero_from_args(args):
    """Aero flags -> :class:`~discus_jax.aero.AeroModel` (the loader names a bad table's file, line, column)."""
    from .. import aero

    if args.no_aero and (args.hysteresis or args.falling_table is not None or args.aero_table is not None):
        given = [f for f, v in (("--hysteresis", args.hysteresis), ("--falling-table", args.falling_table),
                                ("--aero-table", args.aero_table)) if v]  # fmt: skip
        raise InputError(
            f"--no-aero with {', '.join(given)}: a vacuum flight has no aerodynamics; give one or the other"
        )
    if args.falling_table is not None and not args.hysteresis:
        raise InputError(
            f"--falling-table = {args.falling_table}: the falling branch is read only with --hysteresis; add it or drop the table"
        )
    return aero.default_model(
        method=args.interp,
        hysteresis=bool(args.hysteresis),
        enabled=not args.no_aero,
        table=args.aero_table,
        falling=args.falling_table,
        strict=bool(args.strict),
    )


# ----------------------------------------------------------------------------- integrator


def add_integrator_flags(p: argparse.ArgumentParser):
    """``--formulation``, ``--dt``, ``--t-max`` (default: the package's one default solver,
    :data:`~discus_jax.solvers.DEFAULT_SOLVER`, inertial with the per-throw step)."""
    default_formulation = "inertial"
    g = p.add_argument_group("integrator")
    g.add_argument(
        "--formulation",
        choices=FORMULATIONS,
        default=default_formulation,
        help=f"body: the paper's body-frame eqs 5-15; inertial: spin-phase-free, larger steps (default {default_formulation})",
    )
    g.add_argument(
        "--dt",
        type=step,
        default=None,
        help="RK4 step [s], or 'auto' (inertial only: a per-throw step of 2.5-20 ms set at release); "
        "default body 0.002, inertial auto",
    )
    g.add_argument(
        "--t-max", type=number, default=DEFAULT_T_MAX, help=f"maximum flight time [s] (default {DEFAULT_T_MAX:g})"
    )


class Integrator(NamedTuple):
    """The integrator flags mapped to library objects: ``kwargs`` go to ``simulate``, the
    batch simulator and the robust evaluator; ``formulation`` and ``dt`` are the flags'
    values, for display and JSON."""

    solver: Solver
    t_max: float
    formulation: str
    dt: float | str

    @property
    def kwargs(self) -> dict:
        return {"solver": self.solver, "t_max": self.t_max}

    def json(self) -> dict:
        return {"formulation": self.formulation, "dt": self.dt, "t_max": self.t_max}


def integrator_from_args(args) -> Integrator:
    """Integrator flags -> :class:`Integrator` (solver object and ``t_max``), checked by the
    solver's and the integrator's own range checks (named by flag)."""
    if args.dt == "auto" and args.formulation != "inertial":
        raise InputError(f"--dt auto: valid only with --formulation inertial, not {args.formulation}")
    with library_error("--dt", _fmt(args.dt)):
        solver = solver_from_spec(args.formulation, args.dt)
    with library_error("--t-max", _fmt(args.t_max)):
        check_t_max(args.t_max)
    with library_error("--dt", _fmt(args.dt)):
        check_steps(solver, float(args.t_max))
    dt = args.dt if args.dt is not None else ("auto" if args.formulation == "inertial" else BodyRK4().dt)
    return Integrator(solver, float(args.t_max), args.formulation, dt)


def add_backend_flag(p: argparse.ArgumentParser):
    """``--backend`` of the batch paths (:data:`discus_jax.batch.BACKENDS`)."""
    p.add_argument(
        "--backend",
        choices=tuple(BACKENDS),
        default="auto",
        help="xla, native (the C kernel on the CPU) or auto (native where it builds and supports the model; default)",
    )


def backend_from_args(args, *, devices=None, chunk: int = defaults.CHUNK) -> Backend:
    """``--backend`` (absent: auto) -> the :class:`~discus_jax.batch.Backend` object; ``devices`` and
    ``chunk`` set its XLA path (named ``devices`` make ``auto`` the XLA path: they only exist there)."""
    from ..batch import XLA, Auto

    name = getattr(args, "backend", "auto")
    with library_error("--chunk", chunk):
        xla = XLA(devices=devices, chunk=chunk)
    if name == XLA.name or (name == Auto.name and devices is not None):
        return xla
    return Auto(xla=xla) if name == Auto.name else backend_from_name(name)


def precision(command: str) -> str:
    """The precision ``command`` runs in (:data:`discus_jax.defaults.COMMAND_PRECISION`), for ``--help``."""
    return f"Runs in {defaults.COMMAND_PRECISION[command]}."


def batch_simulator(integ: Integrator, conditions: V.Conditions, model, backend: Backend | None = None):
    """The float64 batch simulator ``X float[B, 14] -> Flight`` of :func:`integrator_from_args`'s settings."""
    from ..batch import Auto, make_batch_simulator

    return make_batch_simulator(conditions, model, dtype="float64", backend=backend or Auto(), **integ.kwargs)


def describe_integrator(integ: Integrator) -> str:
    """``inertial RK4 dt auto`` / ``body RK4 dt 2 ms``: :func:`integrator_from_args`'s settings in words."""
    dt = integ.dt
    return f"{integ.formulation} RK4 dt {'auto' if dt == 'auto' else f'{float(dt) * 1e3:g} ms'}"


# ----------------------------------------------------------------------------- outputs


def add_output_flags(p: argparse.ArgumentParser, *, json: str | None = None, plot: str | None = None, out=None):
    """``--json`` (print one JSON object), ``--plot PNG`` and ``--out PATH``; each given help text turns one on.

    ``out`` is ``(metavar, help)``. The paths are checked and reserved by
    :class:`~discus_jax.cli.outputs.Outputs` before the command computes.
    """
    g = p.add_argument_group("outputs")
    if json is not None:
        g.add_argument("--json", action="store_true", help=json)
    if plot is not None:
        g.add_argument("--plot", type=path, default=None, metavar="PNG", help=plot)
    if out is not None:
        g.add_argument("--out", type=path, default=None, metavar=out[0], help=out[1])
