"""``discus-jax calibrate``: corrections of CD, CL, CM identified from observed throws (:mod:`discus_jax.calibration`).

Writes into a new ``--out DIR`` (refused if it exists and is not empty; all files or none):
``calibrated_table.csv`` (the ``--aero-table`` format: every geometry of the base table with
the correction), ``calibration.json`` and ``calibration.png``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .. import variables as V
from ..variables import InputError
from . import flags as F
from .outputs import Outputs, check_new_folder, input_files

__all__ = ["register", "run"]


def _nuisance(s: str) -> tuple[str, float]:
    import argparse

    name, sep, sd = s.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{s!r}: expected NAME=SD, e.g. r=2 (a prior sd of 2 rev/s on the spin)")
    return name.strip(), F.number(sd)


def register(sub):
    p = sub.add_parser(
        "calibrate",
        help="identify CD, CL, CM corrections from observed throws (landing points, tracks)",
        description="Fit smooth corrections of the base table's CD, CL and CM over the AoA the throws visit, by "
        "Levenberg-Marquardt through the simulator (forward-mode Jacobians), with a Gaussian prior toward the base; "
        "report held-out prediction error and the directions the data do not constrain. docs/calibrate.md.",
    )
    d = p.add_argument_group("observations")
    d.add_argument("--throws", type=F.path, required=True, metavar="CSV", help="one row per throw: throw, the 14 design "
                   "columns of pareto.csv, speed_mps, release_x_m/y/z, optional wind_x_mps/y/z, landing_x_m/y")  # fmt: skip
    d.add_argument("--track", type=F.path, default=None, metavar="CSV", help="tracked positions: throw,t_s,x_m,y_m,z_m")
    d.add_argument(
        "--sigma-landing", type=F.number, default=0.05, metavar="M", help="landing point noise sd [m] (0.05)"
    )
    d.add_argument(
        "--sigma-track", type=F.number, default=0.05, metavar="M", help="tracked position noise sd [m] (0.05)"
    )
    m = p.add_argument_group("the correction and its prior")
    m.add_argument("--basis", type=F.whole, default=5, metavar="K", help="B-splines per coefficient (5)")
    m.add_argument("--coefficients", default="cd,cl,cm", help="corrected coefficients (cd,cl,cm)")
    m.add_argument("--prior-sd", type=F.number, nargs="+", default=None, metavar="SD",
                   help="prior sd of each corrected coefficient's correction (0.05 0.1 0.03 for CD CL CM)")  # fmt: skip
    m.add_argument("--aoa-support", type=F.number, nargs=2, default=None, metavar=("LO", "HI"),
                   help="AoA range of the correction [deg] (default: the range the base flights visit, +- max(5 deg, 10 %%))")  # fmt: skip
    m.add_argument("--nuisance", type=_nuisance, action="append", default=[], metavar="NAME=SD",
                   help="a per-throw unknown offset of a design variable with its prior sd in Table 1 units, "
                   "e.g. r=2 for an unmeasured spin (repeatable)")  # fmt: skip
    h = p.add_argument_group("held-out error (one of them; default --folds min(5, N))")
    h.add_argument("--holdout", type=F.whole, default=None, metavar="K", help="hold K throws out of the fit")
    h.add_argument(
        "--folds", type=F.whole, default=None, metavar="K", help="K-fold cross-validation (K = N: leave one out)"
    )
    h.add_argument("--seed", type=F.seed, default=0, help="the held-out draw (0)")
    c = p.add_argument_group("conditions shared by the throws (speed, release and wind are each throw's)")
    cc = V.Conditions()
    c.add_argument("--rho", type=F.number, default=cc.rho, help=f"air density [kg/m^3] ({cc.rho:g})")
    c.add_argument("--g", type=F.number, default=cc.g, help=f"gravity [m/s^2] ({cc.g:g})")
    c.add_argument("--wind", type=F.number, nargs=3, default=list(cc.wind), metavar=("VX", "VY", "VZ"),
                   help="the wind of throws whose file has no wind columns [m/s] (0 0 0)")  # fmt: skip
    c.add_argument(
        "--il", type=F.number, default=None, help="I_L about a diameter [kg m^2] (default 0.5 I_T + m THK^2/12)"
    )
    F.add_wind_profile_flags(c)
    F.add_aero_flags(p, model_options=False)
    g = p.add_argument_group("fit")
    g.add_argument(
        "--dt",
        type=F.number,
        default=None,
        help="the fixed RK4 step [s] (default: the smallest step-rule step of the throws)",
    )
    g.add_argument("--max-steps", type=F.whole, default=60, help="Levenberg-Marquardt steps (60)")
    g.add_argument("--quiet", action="store_true")
    F.add_output_flags(p, json="print calibration.json's summary as one JSON object",
                       out=("DIR", "new folder for calibrated_table.csv, calibration.json, calibration.png"))  # fmt: skip
    p.set_defaults(func=run)


def _settings(args):
    from ..calibration import COEFFICIENTS, Settings

    coeffs = tuple(c.strip().lower() for c in args.coefficients.split(",") if c.strip())
    defaults = dict(zip(COEFFICIENTS, Settings().prior_sd))
    prior = tuple(args.prior_sd) if args.prior_sd is not None else tuple(defaults.get(c, 0.05) for c in coeffs)
    return Settings(
        n_basis=int(args.basis),
        coefficients=coeffs,
        prior_sd=prior,
        nuisance=tuple(args.nuisance),
        sigma_landing=float(args.sigma_landing),
        sigma_track=float(args.sigma_track),
        holdout=args.holdout,
        folds=args.folds,
        seed=int(args.seed),
        dt=args.dt,
        aoa_support=None if args.aoa_support is None else (float(args.aoa_support[0]), float(args.aoa_support[1])),
        max_steps=int(args.max_steps),
    )


def run(args) -> int:
    if args.out is None:
        raise InputError(
            "--out = (missing): give a new folder for calibrated_table.csv, calibration.json, calibration.png"
        )
    out = check_new_folder("--out", Path(args.out))
    if out.exists() and any(out.iterdir()):
        raise InputError(f"--out = {out}: the folder exists and is not empty; give a new folder")
    for flag, path in (("--throws", args.throws), ("--track", args.track)):
        if path is not None and out.exists() and Path(path).resolve().parent == out.resolve():
            raise InputError(f"{flag} = {path}: is inside --out {out}")
    wx, wy, wz = (float(v) for v in args.wind)
    cond = V.Conditions(
        rho=float(args.rho), g=float(args.g), wind=(wx, wy, wz),
        i_l=float("nan") if args.il is None else float(args.il), **F.wind_profile_from_args(args),
    ).validate(flags=True)  # fmt: skip
    model = F.aero_from_args(args)
    settings = _settings(args)
    from ..calibration import calibrate
    from ..calibration import report as R

    if args.quiet:
        say = lambda *a, **k: None  # noqa: E731
    elif args.json:  # stdout holds the one JSON object
        say = lambda *a, **k: print(*a, file=sys.stderr, **k)  # noqa: E731
    else:
        say = print
    cal = calibrate(args.throws, args.track, model, settings, cond, progress=say)
    created = not out.exists()
    out.mkdir(exist_ok=True)
    try:
        with Outputs(input_files(args)) as outputs:
            table = outputs.file("--out", out / "calibrated_table.csv")
            js = outputs.file("--out", out / "calibration.json")
            png = outputs.file("--out", out / "calibration.png", figure=True)
            assert table is not None and js is not None and png is not None
            from ..aero import load_table, save_table

            save_table(cal.table, table.tmp)
            load_table(table.tmp, strict=True)  # the written table is a valid --aero-table
            doc = R.to_json(cal, command=["discus-jax", *getattr(args, "argv", sys.argv[1:])])
            js.tmp.write_text(json.dumps(doc, indent=1))
            R.plot(cal, png.tmp)
            outputs.commit()
    except BaseException:
        if created and out.exists() and not any(out.iterdir()):
            out.rmdir()
        raise
    if args.json:
        print(json.dumps({"summary": doc["summary"], "out": str(out)}))
        return 0
    for line in R.lines(cal):
        say(line)
    say(f"files: {out / 'calibrated_table.csv'}, calibration.json, calibration.png ({cal.wall_s:.1f} s)")
    return 0
