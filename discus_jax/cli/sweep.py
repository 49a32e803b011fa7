"""``discus-jax sweep``: many throws in one batched, sharded call.

Grids (``--grid NAME=START:STOP:COUNT``, any of the 14 variables; the rest at
their flags' values) or random designs uniform in the GA box (``--random N
--seed S``). Writes a CSV of inputs and outputs, a heatmap for two-variable grids
(a profile where one of the two has a single value) and a summary (text or JSON).
Throughput figures live in ``benchmarks/throughput.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import defaults
from .. import variables as V
from ..sweep import grid_designs, parse_grid, random_designs
from ..variables import InputError
from . import flags as F
from .distributed import add_distributed_flags, start_distributed
from .outputs import Outputs, input_files
from .progress import Progress
from .simulate import resolved

__all__ = ["register", "run"]

_FIELDS = ("distance", "x", "y", "flight_time", "landed", "in_sector", "max_height", "release_aoa_deg")


def register(sub):
    p = sub.add_parser(
        "sweep",
        help="batched sweep over a grid or random designs",
        description="Evaluate many throws in one batched call (grid or random designs). "
        + F.precision("sweep")
        + " (--float64 for double).",
    )
    p.add_argument(
        "--grid",
        action="append",
        default=None,
        metavar="NAME=START:STOP:COUNT",
        help="grid over a variable (repeat for a product grid); names: "
        + ", ".join(V.NAMES)
        + " (or the flags' spellings it, dfca, rmr)",
    )
    p.add_argument("--random", type=F.whole, default=None, metavar="N", help="N random designs uniform in the GA box")
    p.add_argument("--seed", type=F.seed, default=0)
    F.add_output_flags(
        p,
        json="print a JSON summary",
        plot="heatmap of a two-variable grid (a profile if one of them has COUNT 1)",
        out=("FILE", "write inputs and outputs: CSV, or columnar NumPy arrays for a name ending in .npz"),
    )
    p.add_argument("--float64", action="store_true", help="double precision (default float32)")
    p.add_argument(
        "--chunk",
        type=F.whole,
        default=defaults.CHUNK,
        help=f"throws per vmapped chunk on an XLA device (default {defaults.CHUNK})",
    )
    p.add_argument(
        "--devices",
        type=F.whole,
        default=None,
        metavar="N",
        help="use the first N devices on the XLA path (default: the backend's choice)",
    )
    add_distributed_flags(p)
    F.add_design_flags(p)
    F.add_condition_flags(p)
    F.add_aero_flags(p)
    F.add_integrator_flags(p)
    F.add_backend_flag(p)
    p.set_defaults(func=run)


def _designs(args, base):
    if (args.grid is None) == (args.random is None):
        raise InputError("give either --grid NAME=START:STOP:COUNT [...] or --random N")
    if args.grid:
        grids = [parse_grid(g) for g in args.grid]
        return grids, grid_designs(base, grids)
    return [], random_designs(int(args.random), int(args.seed))


#: The CSV's columns after the 14 variables, from the flights' fields.
_OUTPUT_COLUMNS = (
    ("distance_m", "distance"),
    ("x_m", "x"),
    ("y_m", "y"),
    ("flight_time_s", "flight_time"),
    ("landed", "landed"),
    ("in_sector", "in_sector"),
    ("max_height_m", "max_height"),
    ("release_aoa_deg", "release_aoa_deg"),
)


def _write_npz(path, X, res):
    """Columnar output (``--out NAME.npz``): one array per column, as the CSV's, in milliseconds."""
    cols = {name: X[:, i] for i, name in enumerate(V.NAMES)} | {c: res[k] for c, k in _OUTPUT_COLUMNS}
    with open(path, "wb") as f:
        np.savez(f, **cols)


def _write_csv(path, X, res, progress=None, rows: int = 50_000):
    """The CSV, ``rows`` lines at a time (progress after each; Ctrl-C between them)."""
    head = ",".join(list(V.NAMES) + [c for c, _ in _OUTPUT_COLUMNS])
    fmt = ",".join(["%.6g"] * (V.N_VARS + 4) + ["%d", "%d", "%.6g", "%.6g"])
    cols = (
        [X[:, i] for i in range(V.N_VARS)]
        + [res[k] for k in ("distance", "x", "y", "flight_time")]
        + [res["landed"].astype(int), res["in_sector"].astype(int), res["max_height"], res["release_aoa_deg"]]
    )
    n = len(X)
    with open(path, "w") as f:
        f.write(head + "\n")
        for s in range(0, n, rows):
            block = [c[s : s + rows].tolist() for c in cols]
            f.write("\n".join(fmt % row for row in zip(*block)) + "\n")
            if progress is not None:
                progress(min(s + rows, n), n)


def _write_plot(path, grids, res, n):
    from ..plots import plot_heatmap, plot_profile

    (n1, v1), (n2, v2) = grids
    z = np.where(res["in_sector"], res["distance"], np.nan).reshape(len(v1), len(v2))
    lab1 = f"{n1} [{V.VARIABLES[V.index(n1)].unit}]"
    lab2 = f"{n2} [{V.VARIABLES[V.index(n2)].unit}]"
    title = f"distance (in-sector throws), others at the given design; {n:,} throws"
    if len(v1) > 1 and len(v2) > 1:
        plot_heatmap(v2, v1, z, path, xlabel=lab2, ylabel=lab1, title=title)
    elif len(v1) > 1:  # pitch fixed: a profile over the first variable
        plot_profile(v1, z[:, 0], path, xlabel=lab1, title=f"{title}; {n2} = {v2[0]:g}")
    else:
        plot_profile(v2, z[0], path, xlabel=lab2, title=f"{title}; {n1} = {v1[0]:g}")


def run(args) -> int:
    start_distributed(args)  # before anything starts the JAX backend
    base = F.design_from_args(args)
    cond = F.conditions_from_args(args)
    integ = F.integrator_from_args(args)
    grids, X = _designs(args, base)
    V.validate_design(X, flags=True)
    if args.plot is not None and len(grids) != 2:
        raise InputError("--plot draws a heatmap of a two-variable --grid; give exactly two --grid flags")
    from ..resources import check_memory

    check_memory(
        len(X) * (V.N_VARS + len(_FIELDS) + 8) * 8 + (1 << 20) * 3200,
        f"{len(X):,} throws (their designs and results)",
        "give a smaller --grid or --random",
    )
    model = F.aero_from_args(args)

    import jax
    import jax.numpy as jnp

    from ..batch import make_batch_simulator

    devices = None
    if args.devices is not None:
        if not (1 <= args.devices <= len(jax.devices())):
            raise InputError(f"--devices = {args.devices}: valid range is [1, {len(jax.devices())}]")
        devices = jax.devices()[: args.devices]
    dtype = jnp.float64 if args.float64 else jnp.float32
    backend = F.backend_from_args(args, devices=devices, chunk=args.chunk)
    sim = make_batch_simulator(cond, model, dtype=dtype, backend=backend, **integ.kwargs)
    lead = jax.process_index() == 0  # every process computes; process 0 reports and writes

    with Outputs(input_files(args)) as outputs:
        out = outputs.file("--out", args.out) if lead else None
        plot = outputs.file("--plot", args.plot, figure=True) if lead else None
        progress = Progress("sweep", "throws")
        fl = sim.in_chunks(X, progress=progress)
        progress.close()
        res = {k: np.asarray(getattr(fl, k)) for k in _FIELDS}
        n = len(X)
        if out is not None and Path(args.out).suffix.lower() == ".npz":
            _write_npz(out.tmp, X, res)
        elif out is not None:
            writing = Progress(f"writing {args.out}", "rows")
            _write_csv(out.tmp, X, res, writing)
            writing.close()
        if plot is not None:
            _write_plot(plot.tmp, grids, res, n)
        outputs.commit()
    if not lead:
        return 0

    summary = {
        "throws": n,
        "landed": int(res["landed"].sum()),
        "in_sector": int(res["in_sector"].sum()),
        "not_resolved": int((~resolved(fl)).sum()),
        "best_distance_m": float(np.nanmax(np.where(res["in_sector"], res["distance"], np.nan)))
        if res["in_sector"].any()
        else None,
        "devices": sim.n_devices,
        "backend": sim.backend.name,
        "processes": jax.process_count(),
        "device_kind": jax.devices()[0].device_kind,
        "formulation": integ.formulation,
        "dt_s": integ.dt,
        "dtype": "float64" if args.float64 else "float32",
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(
        f"{n:,} throws ({summary['landed']:,} landed, {summary['in_sector']:,} in sector) on "
        f"{summary['devices']} {summary['device_kind']} device(s), {summary['formulation']} dt "
        f"{'auto (per throw)' if summary['dt_s'] == 'auto' else format(summary['dt_s'] * 1e3, 'g') + ' ms'}"
    )
    if summary["not_resolved"]:
        print(f"{summary['not_resolved']:,} throws not resolved by the integrator (no distance; NaN in the CSV)")
    if summary["best_distance_m"] is not None:
        print(f"best in-sector distance {summary['best_distance_m']:.2f} m")
    if out is not None:
        print(f"out  {out.path}")
    if plot is not None:
        print(f"plot {plot.path}")
    return 0
