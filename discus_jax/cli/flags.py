"""The flag groups the commands share and the one mapping from flags to library objects.

Each group has an ``add_*_flags(parser)`` that declares its flags and a
``*_from_args(args)`` that turns them into what the library takes:

============  =======================  ==============================================
group         flags                    library object
============  =======================  ==============================================
design        ``--gamma`` .. ``--w``   ``float[14]`` design, Table 1 units
              (``--from FILE --row K``)
refinement    ``--objective`` ...      :mod:`discus_jax.refine` objective, optimizer
conditions    ``--speed`` .. ``--il``  :class:`~discus_jax.variables.Conditions`
aero          ``--aero-table`` ...     :class:`~discus_jax.aero.AeroModel`
integrator    ``--formulation`` ...    the integrator keywords of ``simulate``
distributed   ``--coordinator`` ...    ``jax.distributed.initialize``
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
import csv
import json
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import variables as V
from ..aero import DEFAULT_INTERPOLANT, INTERPOLANTS, interpolant_name
from ..solvers import FORMULATIONS, BodyRK4, Solver, solver_from_spec
from ..throw import DEFAULT_T_MAX, check_t_max
from ..variables import InputError

__all__ = [
    "number",
    "whole",
    "seed",
    "step",
    "FORMULATIONS",
    "add_design_flags",
    "given_flags",
    "design_from_file",
    "designs_from_csv",
    "add_condition_flags",
    "add_aero_flags",
    "add_integrator_flags",
    "add_backend_flag",
    "add_distributed_flags",
    "add_output_flags",
    "design_from_args",
    "conditions_from_args",
    "aero_from_args",
    "integrator_from_args",
    "Integrator",
    "batch_simulator",
    "describe_integrator",
    "OBJECTIVES",
    "OPTIMIZERS",
    "objective_from_args",
    "optimizer_from_args",
    "start_distributed",
    "library_error",
    "add_implement_flag",
    "apply_implement",
    "implement_box",
    "add_wind_profile_flags",
    "wind_profile_from_args",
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


def seed(s: str) -> int:
    """A random seed: a whole number >= 0 (numpy, scipy's Sobol' and JAX keys all take it)."""
    v = whole(s)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{s!r}: a seed is a whole number >= 0")
    return v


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
            type=Path,
            default=None,
            metavar="FILE",
            help="read the design from sweet_spot.json, a flat JSON object of the 14 variables, or pareto.csv "
            "with --row (design flags given explicitly override it)",
        )
        p.add_argument("--row", type=whole, default=None, metavar="K", help="row of pareto.csv (0 = first data row)")
    g = p.add_argument_group("design variables (Table 1 units; default: the seed's sweet spot, Table 2)")
    add_implement_flag(g)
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
    apply_implement(args)
    path, row = getattr(args, "from_file", None), getattr(args, "row", None)
    if path is None:
        if row is not None:
            raise InputError(f"--row = {row}: needs --from pareto.csv")
        x = np.array([getattr(args, n) for n in V.NAMES], dtype=float)
        return V.validate_design(x, flags=True)
    given = given_flags(getattr(args, "argv", None))
    keep = {v.name: float(getattr(args, v.name)) for v in V.VARIABLES if v.flag in given}
    return design_from_file(path, keep, row=row)


def _column_name(header: str) -> str | None:
    """The variable a ``pareto.csv`` column holds: its name, flag spelling, or either plus ``_unit``."""
    parts = header.strip().split("_")
    for k in range(len(parts), 0, -1):  # longest prefix first: r_mr_mm is r_mr, not r
        with contextlib.suppress(KeyError):
            return V.NAMES[V.index("_".join(parts[:k]))]
    return None


def designs_from_csv(path: Path, flag: str = "--from") -> tuple[np.ndarray, list[dict[str, str]]]:
    """All rows of a ``pareto.csv``: ``(X float[K, 14] (Table 1 units), the rows as {column: text})``.

    Columns are the variables' names or flag spellings, optionally with a unit suffix
    (``gamma_deg``, ``i_t_kgm2``); other columns are kept in the rows. Errors name the
    file, the row (0 = first data row) and the column.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, ValueError) as e:  # UnicodeDecodeError is a ValueError
        raise InputError(f"{flag} = {path}: cannot read it ({getattr(e, 'strerror', None) or e})") from None
    rows = [r for r in csv.reader(text.splitlines()) if any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"{flag} = {path}: empty (a pareto.csv header and data rows expected)")
    head = [h.strip() for h in rows[0]]
    cols: dict[str, int] = {}
    for j, h in enumerate(head):
        name = _column_name(h)
        if name is None:
            continue
        if name in cols:
            raise InputError(f"{flag} = {path}: columns {head[cols[name]]!r} and {h!r} both give {name}")
        cols[name] = j
    for name in V.NAMES:
        if name not in cols:
            raise InputError(f"{flag} = {path}: no column for {name!r} (pareto.csv columns expected)")
    if len(rows) < 2:
        raise InputError(f"{flag} = {path}: no data rows")
    X = np.empty((len(rows) - 1, V.N_VARS))
    for k, r in enumerate(rows[1:]):
        for i, name in enumerate(V.NAMES):
            j = cols[name]
            cell = r[j] if j < len(r) else ""
            try:
                X[k, i] = float(cell)
            except ValueError:
                raise InputError(f"{flag} = {path}: row {k}, column {head[j]!r} = {cell!r} is not a number") from None
        try:
            V.validate_design(X[k])
        except InputError as e:
            raise InputError(f"{flag} = {path}: row {k}: {e}") from None
    return X, [dict(zip(head, r)) for r in rows[1:]]


def design_from_file(path: Path, keep: dict[str, float] | None = None, *, row: int | None = None) -> np.ndarray:
    """The design (Table 1 units, ``float[14]``) in ``sweet_spot.json`` (its ``"design"`` object), a flat
    JSON object, or row ``row`` (0 = first data row, default 0) of a ``pareto.csv``.

    JSON keys and CSV columns are the variables' names or their flags' spellings (``i_t``
    or ``it``). ``keep`` maps names to values that replace the file's (explicit flags);
    a JSON file may then lack those. Errors name the file and the key (or row and column).
    """
    keep = keep or {}
    path = Path(path)
    if path.suffix.lower() == ".csv":
        X, _ = designs_from_csv(path)
        k = 0 if row is None else int(row)
        if not (0 <= k < len(X)):
            raise InputError(f"--row = {k}: valid range is [0, {len(X) - 1}] ({path} has {len(X)} rows)")
        x = X[k].copy()
        for name, value in keep.items():
            x[V.index(name)] = value
        return V.validate_design(x, flags=True)
    if row is not None:
        raise InputError(f"--row = {row}: only with a pareto.csv --from file, not {path.name}")
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as e:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise InputError(f"--from = {path}: cannot read a JSON design from it ({e})") from None
    design = d.get("design", d) if isinstance(d, dict) else None
    if not isinstance(design, dict):
        raise InputError(f"--from = {path}: expected a JSON object of the 14 variables (or sweet_spot.json)")
    found: dict[str, tuple[str, object]] = {}
    for key, value in design.items():
        try:
            name = V.NAMES[V.index(str(key))]
        except KeyError:
            continue  # other fields of the file (distance_m, units...)
        if name in found:
            raise InputError(f"--from = {path}: keys {found[name][0]!r} and {key!r} both give {name}")
        found[name] = (str(key), value)
    x = np.empty(V.N_VARS)
    for i, name in enumerate(V.NAMES):
        if name in keep:
            x[i] = keep[name]
            continue
        if name not in found:
            raise InputError(f"--from = {path}: key {name!r} missing (the file must give all 14 variables)")
        key, value = found[name]
        try:
            x[i] = float(value)  # pyright: ignore[reportArgumentType]
        except (TypeError, ValueError):
            raise InputError(f"--from = {path}: key {key!r} = {value!r} is not a number") from None
    from_file = np.where([n in keep for n in V.NAMES], V.SWEET_SPOT, x)
    try:
        V.validate_design(from_file)  # the file's values, named by key
    except InputError as e:
        raise InputError(f"--from = {path}: key {e}") from None
    return V.validate_design(x, flags=True)  # with the flags' values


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
    add_wind_profile_flags(g)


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
        **wind_profile_from_args(args),
    )
    return c.validate(flags=True)


# ----------------------------------------------------------------------------- aerodynamics


def add_aero_flags(p: argparse.ArgumentParser, *, model_options: bool = True):
    """The aerodynamic model; ``model_options=False`` keeps only the table and the interpolation."""
    a = p.add_argument_group("aerodynamics")
    a.add_argument(
        "--aero-table",
        type=Path,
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
        type=Path,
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

    apply_implement(args)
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
    dt = args.dt if args.dt is not None else ("auto" if args.formulation == "inertial" else BodyRK4().dt)
    return Integrator(solver, float(args.t_max), args.formulation, dt)


def add_backend_flag(p: argparse.ArgumentParser):
    """``--backend`` of the batch paths (:func:`discus_jax.native.resolve_backend`)."""
    from ..native import BACKENDS

    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="auto",
        help="xla, native (the C kernel on the CPU) or auto (native where it builds and supports the model; default)",
    )


def batch_simulator(integ: Integrator, conditions: V.Conditions, model, backend: str = "auto"):
    """The float64 batch simulator ``X float[B, 14] -> Flight`` of :func:`integrator_from_args`'s settings."""
    import jax.numpy as jnp

    from ..batch import make_batch_simulator

    return make_batch_simulator(conditions, model, dtype=jnp.float64, backend=backend, **integ.kwargs)


def describe_integrator(integ: Integrator) -> str:
    """``inertial RK4 dt auto`` / ``body RK4 dt 2 ms``: :func:`integrator_from_args`'s settings in words."""
    dt = integ.dt
    return f"{integ.formulation} RK4 dt {'auto' if dt == 'auto' else f'{float(dt) * 1e3:g} ms'}"


# ----------------------------------------------------------------------------- refinement


def _objectives():
    from .. import refine as R

    return {
        "distance": lambda lam: R.Distance(),
        "expected-legal": lambda lam: R.ExpectedLegal(),
        "robust": lambda lam: R.Robust(lam=float(lam)),
    }


#: ``--objective`` values (:mod:`discus_jax.refine` objectives).
OBJECTIVES = ("distance", "expected-legal", "robust")
#: ``--optimizer`` values (:class:`discus_jax.refine.Adam`, :class:`discus_jax.refine.LBFGS`).
OPTIMIZERS = ("adam", "lbfgs")


def objective_from_args(args):
    """``--objective`` (and ``--lambda`` for ``robust``) -> a :mod:`discus_jax.refine` objective."""
    if args.lam is not None and args.objective != "robust":
        raise InputError(f"--lambda = {args.lam:g}: only with --objective robust")
    if args.objective == "robust" and args.lam is None:
        raise InputError("--lambda = (missing): --objective robust needs the weight λ of F2 (valid range [0, inf))")
    return _objectives()[args.objective](args.lam)


def optimizer_from_args(args):
    """``--optimizer`` (``--lr``, ``--clip`` for Adam) -> :class:`~discus_jax.refine.Adam` or ``LBFGS``."""
    from .. import refine as R

    make = {
        "adam": lambda: R.Adam(learning_rate=float(args.lr), clip_norm=float(args.clip)),
        "lbfgs": lambda: R.LBFGS(),
    }
    return make[args.optimizer]()


# ----------------------------------------------------------------------------- distributed


def add_distributed_flags(p: argparse.ArgumentParser):
    g = p.add_argument_group("multi-host (jax.distributed); run the same command in every process")
    g.add_argument(
        "--coordinator",
        default=None,
        metavar="HOST:PORT",
        help="address of process 0's coordinator; with --num-processes and --process-id",
    )
    g.add_argument("--num-processes", type=whole, default=None, metavar="N")
    g.add_argument("--process-id", type=whole, default=None, metavar="I", help="0 .. N-1; process 0 writes the outputs")


def start_distributed(args) -> None:
    """``jax.distributed.initialize`` from the multi-host flags (before the backend starts)."""
    multi = (args.coordinator, args.num_processes, args.process_id)
    if all(v is None for v in multi):
        return
    if any(v is None for v in multi):
        raise InputError("--coordinator, --num-processes and --process-id go together")
    if args.num_processes < 1:
        raise InputError(f"--num-processes = {args.num_processes}: valid range is [1, inf)")
    if not (0 <= args.process_id < args.num_processes):
        raise InputError(f"--process-id = {args.process_id}: valid range is [0, {args.num_processes - 1}]")
    from ..batch import init_distributed

    init_distributed(coordinator_address=args.coordinator, num_processes=args.num_processes, process_id=args.process_id)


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
        g.add_argument("--plot", type=Path, default=None, metavar="PNG", help=plot)
    if out is not None:
        g.add_argument("--out", type=Path, default=None, metavar=out[0], help=out[1])


# ----------------------------------------------------------------------------- implement, wind profile
#
# Self-contained additions (issue 24): ``--implement`` joins the design flags, the wind
# profile the condition flags; each existing group calls one function below.


def add_implement_flag(g):
    """``--implement NAME`` (:mod:`discus_jax.implements`): the World Athletics class whose
    equipment variables and coefficient table the design takes."""
    from ..implements import ALIASES, IMPLEMENTS

    g.add_argument(
        "--implement",
        default=None,
        choices=(*IMPLEMENTS, *ALIASES),
        metavar="NAME",
        help="World Athletics discus class: " + ", ".join(IMPLEMENTS) + " (aliases " + ", ".join(ALIASES) + "); "
        "sets I_T, m, D_FCA, R_MR, THK, w (flags given explicitly win) and, without --aero-table, the class's "
        "table (default: women, the seed's 1 kg discus); refine's box follows the class (I_T, m and the sizes)",
    )


def apply_implement(args) -> None:
    """Put ``--implement``'s equipment into the design flags not given explicitly and its table
    into an absent ``--aero-table`` (idempotent; no-op without the flag)."""
    name = getattr(args, "implement", None)
    if name is None or getattr(args, "_implement_applied", False):
        return
    from ..implements import implement, implement_table_path

    imp = implement(name)
    if getattr(args, "from_file", None) is not None:
        raise InputError(f"--implement {name} with --from {args.from_file}: the file gives the equipment; give one")
    given = given_flags(getattr(args, "argv", None))
    for var_name, value in imp.equipment().items():
        if V.VARIABLES[V.index(var_name)].flag not in given and hasattr(args, var_name):
            setattr(args, var_name, float(value))
    if hasattr(args, "aero_table") and args.aero_table is None and not imp.is_default:
        args.aero_table = implement_table_path(imp)
    args._implement_applied = True


def implement_box(args):
    """The refinement box (:class:`discus_jax.refine.Box`) of ``--implement`` (Table 1's GA box without it)."""
    from .. import refine as R

    name = getattr(args, "implement", None)
    if name is None:
        return R.GA_BOX
    from ..implements import implement

    lo, hi = implement(name).ga_box()
    return R.Box(lo, hi)


def add_wind_profile_flags(g):
    """``--wind-profile constant|log``, ``--wind-height H``, ``--roughness Z0``
    (:class:`~discus_jax.variables.Conditions`)."""
    c = V.Conditions()
    g.add_argument(
        "--wind-profile",
        choices=V.WIND_PROFILES,
        default=c.wind_profile,
        help="constant: --wind at every height (default); log: --wind at --wind-height above ground, "
        "u(h) = u ln(h/z0)/ln(H/z0), none below --roughness",
    )
    g.add_argument(
        "--wind-height",
        type=number,
        default=c.wind_height,
        metavar="H",
        help=f"height of --wind with --wind-profile log [m] (default {c.wind_height:g})",
    )
    g.add_argument(
        "--roughness",
        type=number,
        default=c.roughness,
        metavar="Z0",
        help=f"roughness length z0 of the log profile [m] (default {c.roughness:g}: short grass)",
    )


def wind_profile_from_args(args) -> dict:
    """The wind-profile flags as :class:`~discus_jax.variables.Conditions` keywords."""
    return {
        "wind_profile": str(args.wind_profile),
        "wind_height": float(args.wind_height),
        "roughness": float(args.roughness),
    }
