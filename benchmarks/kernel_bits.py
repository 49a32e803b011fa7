"""Two builds of the native kernel, bit for bit on the same inputs, per step variant (and their speed).

Usage::

    python benchmarks/kernel_bits.py [--ref COMMIT] [--ref-flags FLAGS] [--new-flags FLAGS]
                                     [--n N] [--time] [--out PATH]

``ref``: ``discus_jax/native/kernel.c`` of ``COMMIT`` (default ``e66f626``, before issue 22)
built with that commit's own ``build.py`` (its flag sets, first that compiles), or with
``--ref-flags``; ``new``: the working tree's kernel built as :func:`discus_jax.native.build.load`
builds it, or with ``--new-flags``. Both are called through their C entry point
(``discus_simulate_f32`` / ``_f64``) on identical inputs, which the package prepares once per
model and precision (the per-throw release state, constants, step, step bound and blended
coefficient curve of ``discus_jax.native``), and every output is compared as bits: landed,
landing x, y, time, max height, steps taken.

The nine step variants of the kernel, each in float32 and float64:

* ``vacuum`` (aerodynamics off);
* ``u_*``: the shipped table (uniform AoA grid, 19 nodes), ``n_*``: the same generator's
  coefficients (``aero_data/generate_default.py``, every geometry) on a non-uniform grid of
  26 nodes, dense around the stall (written to a temporary folder);
* ``*_lin`` / ``*_spl``: linear in the AoA / the natural cubic spline;
* ``*_h``: with stall hysteresis (the table's falling branch);

and two more non-uniform grids: ``f_*`` with three nodes within 0.02 deg (the kernel's cell index
of the grid needs thousands of cells) and ``d_*`` with three within 0.0002 deg (too dense for it:
the lookup scans the nodes); the cells each grid gets are printed (``cells``).

Releases, ``N`` of each kind: uniform in the GA box; Table 2's sweet spot perturbed within the
Table 1 MC ranges; ``discus_jax.aero_data.variants.releases`` (GA box, an eighth barely spinning, an eighth
wobbling strongly). The hysteresis variants' coverage is shown by how many throws hysteresis
moves (against the same variant without it).

With ``--time``: each build's CPU-ns per throw-step per variant (one thread, best of 3).
Exits 1 if any output differs. Writes JSON (default ``benchmarks/results/kernel_bits_<vector ISA>.json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from machine import machine_info, result_tag, write_json  # noqa: E402

from discus_jax import aero, native, variables  # noqa: E402
from discus_jax.aero_data import variants as aero_tables  # noqa: E402
from discus_jax.native import build  # noqa: E402
from discus_jax.solvers import InertialLawsonRK4  # noqa: E402
from discus_jax.throw import DEFAULT_T_MAX  # noqa: E402
from discus_jax.variables import Conditions  # noqa: E402

FIELDS = ("landed", "x", "y", "t", "max_height", "steps")
#: the non-uniform AoA grid [deg] of the ``n_*`` variants (dense around the stall, 26 nodes)
NONUNIFORM_GRID = np.array(
    [0, 2, 4, 6, 8, 10, 12, 15, 18, 20, 22, 24, 26, 28, 30, 32, 34, 36, 38, 41, 45, 50, 60, 70, 80, 90.0]
)
#: the ``f_*`` grid: three nodes within 0.02 deg (the kernel's cell index needs thousands of cells)
FINE_GRID = np.sort(np.r_[NONUNIFORM_GRID, 30.01, 30.02])
#: the ``d_*`` grid: three nodes within 0.0002 deg (too dense for the cell index: the lookup scans)
DENSE_GRID = np.sort(np.r_[NONUNIFORM_GRID, 30.0001, 30.0002])


def nonuniform_tables(folder: Path, grid=NONUNIFORM_GRID, name="nonuniform") -> tuple[Path, Path]:
    """Rising and falling tables of the shipped generator on the AoA nodes ``grid``."""
    spec = importlib.util.spec_from_file_location("generate_default_bits", ROOT / "aero_data" / "generate_default.py")
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    rising, falling = [], []
    for g in gen.geometries():
        r, f = gen.branches(g, grid)
        for i, a in enumerate(grid):
            rising.append((g, a, r[i]))
            falling.append((g, a, f[i]))
    folder.mkdir(parents=True, exist_ok=True)
    p_r, p_f = folder / f"{name}.csv", folder / f"{name}_falling.csv"
    for path, rows in ((p_r, rising), (p_f, falling)):  # the generator's CSV, the AoA to 1e-6 deg
        lines = [gen.HEADER] + [
            ",".join([*(f"{v:.2f}" for v in g), f"{a:.6f}", *(f"{v:.6f}" for v in np.asarray(c) + 0.0)])
            for g, a, c in rows
        ]
        path.write_text("\n".join(lines) + "\n")
    return p_r, p_f


def models(folder: Path) -> dict[str, aero.AeroModel]:
    """The nine step variants' models, by the kernel's variant name, and the ``f_*`` / ``d_*`` grids."""
    p_r, p_f = nonuniform_tables(folder)
    m = {"vacuum": dataclasses.replace(aero.default_model(), enabled=False)}
    for grid, table, falling in (("u", None, None), ("n", p_r, p_f)):
        for interp, method in (("lin", None), ("spl", "spline")):
            m[f"{grid}_{interp}"] = aero.default_model(method=method, table=table)
            m[f"{grid}_{interp}_h"] = aero.default_model(method=method, hysteresis=True, table=table, falling=falling)
    for tag, nodes in (("f", FINE_GRID), ("d", DENSE_GRID)):
        r, f = nonuniform_tables(folder, nodes, f"grid_{tag}")
        m[f"{tag}_lin"] = aero.default_model(table=r)
        m[f"{tag}_spl_h"] = aero.default_model(method="spline", hysteresis=True, table=r, falling=f)
    return m


def releases(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ga = rng.uniform(variables.GA_LOW, variables.GA_HIGH, (n, variables.N_VARS))
    sweet = variables.SWEET_SPOT + rng.uniform(-1, 1, (n, variables.N_VARS)) * variables.MC_HALF_WIDTH
    return np.concatenate([ga, sweet, aero_tables.releases(n, seed + 1)])


def kernel_inputs(X, model: aero.AeroModel, dtype, conditions=Conditions()):
    """The C entry point's arguments for releases ``X`` (as ``discus_jax.native`` prepares them)."""
    f = jax.jit(jax.vmap(lambda xi: native._throw_arrays(xi, conditions, model, InertialLawsonRK4(), DEFAULT_T_MAX)))
    y0, prm, maxs, curves, _cost, _alpha0, _resolved = f(jnp.asarray(X, dtype))
    spline = bool(model.enabled and aero.prepare(model, jnp.zeros(14, dtype)).rising_d2 is not None)
    npd = np.dtype(dtype)
    arrays = {
        "y0": np.ascontiguousarray(y0, npd),
        "prm": np.ascontiguousarray(prm, npd),
        "maxs": np.ascontiguousarray(maxs, np.int32),
        "curves": np.ascontiguousarray(curves, npd),
        "grid": np.ascontiguousarray(model.table.aoa_deg, npd),
    }
    flags = {
        "uniform": int(bool(model.table.uniform)),
        "aero": int(model.enabled),
        "hyst": int(bool(model.enabled and model.hysteresis)),
        "spline": int(spline),
    }
    return arrays, flags, conditions


def run_kernel(lib, a, f, conditions, dtype, threads=1):
    """Call ``discus_simulate``: ``(out float[n, 5], steps int32[n])``, and the CPU seconds it took."""
    suffix = "_f64" if np.dtype(dtype) == np.float64 else "_f32"
    n = len(a["maxs"])
    out = np.empty((n, 5), np.dtype(dtype))
    steps = np.empty((n,), np.int32)
    c0 = time.process_time()
    rc = getattr(lib, "discus_simulate" + suffix)(
        n, threads, a["y0"].ctypes.data, a["prm"].ctypes.data, a["maxs"].ctypes.data, a["curves"].ctypes.data,
        a["grid"].ctypes.data, len(a["grid"]), f["uniform"], f["aero"], f["hyst"], f["spline"],
        conditions.rho, conditions.g, *conditions.wind, out.ctypes.data, steps.ctypes.data,
    )  # fmt: skip
    cpu = time.process_time() - c0
    if rc != 0:
        raise RuntimeError(f"kernel status {rc}")
    return out, steps, cpu


def as_bits(out, steps):
    u = np.uint64 if out.dtype == np.float64 else np.uint32
    b = out.view(u)
    return [b[:, k] for k in range(5)] + [steps]


def ref_library(commit: str, precision: str, flags: str | None, folder: Path):
    """The kernel of ``commit``, built by that commit's ``build.py`` (or with ``flags``)."""
    d = folder / f"ref_{commit}"
    d.mkdir(parents=True, exist_ok=True)
    for name in ("kernel.c", "build.py"):
        src = subprocess.run(
            ["git", "show", f"{commit}:discus_jax/native/{name}"], cwd=ROOT, capture_output=True, check=True
        ).stdout
        (d / name).write_bytes(src)
    if flags is not None:
        return build.compile_library(precision, (tuple(shlex.split(flags)),), source=d / "kernel.c")
    spec = importlib.util.spec_from_file_location(f"ref_build_{commit}", d / "build.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.load(precision)  # its own flag sets, into the same cache folder


def new_library(precision: str, flags: str | None):
    if flags is not None:
        return build.compile_library(precision, (tuple(shlex.split(flags)),))
    return build.compile_library(precision)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", default="e66f626", help="commit whose kernel is the reference")
    ap.add_argument("--ref-flags", default=None, help="build the reference with these flags (default: its build.py's)")
    ap.add_argument("--new-flags", default=None, help="build the working tree's kernel with these flags")
    ap.add_argument("--n", type=int, default=1500, help="releases of each kind (three kinds)")
    ap.add_argument("--variants", default=None, help="comma-separated subset of the variants")
    ap.add_argument("--dtypes", default="float32,float64")
    ap.add_argument("--time", action="store_true", help="also time both builds (CPU-ns per throw-step)")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    print(f"load average {os.getloadavg()}")
    X = releases(a.n)
    res = {"machine": machine_info(), "ref_commit": a.ref, "n_throws": len(X), "variants": {}}
    total_diff = 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ms = models(tmp)
        names = a.variants.split(",") if a.variants else list(ms)
        for precision in a.dtypes.split(","):
            dtype = np.dtype(precision)
            lib_r, fl_r = ref_library(a.ref, precision, a.ref_flags, tmp)
            lib_n, fl_n = new_library(precision, a.new_flags)
            print(f"{precision}: ref {a.ref} [{' '.join(fl_r)}]  new [{' '.join(fl_n)}]")
            res[f"flags_ref_{precision}"], res[f"flags_new_{precision}"] = list(fl_r), list(fl_n)
            plain = {}
            for name in names:
                arrays, flags, cond = kernel_inputs(X, ms[name], dtype)
                cells_fn = getattr(lib_n, "discus_grid_cells" + ("_f64" if dtype == np.float64 else "_f32"))
                cells = None if flags["uniform"] else int(cells_fn(arrays["grid"].ctypes.data, len(arrays["grid"])))
                out_r, st_r, _ = run_kernel(lib_r, arrays, flags, cond, dtype)
                out_n, st_n, _ = run_kernel(lib_n, arrays, flags, cond, dtype)
                br, bn = as_bits(out_r, st_r), as_bits(out_n, st_n)
                diff = {f: int(np.sum(r != q)) for f, r, q in zip(FIELDS, br, bn)}
                same = int(np.sum(np.all([r == q for r, q in zip(br, bn)], axis=0)))
                row = {
                    "throws": len(X),
                    "bit_identical": same,
                    "differing_by_field": diff,
                    "landed": int(np.sum(out_r[:, 0] > 0.5)),
                    "grid_cells": cells,
                    "steps": int(np.sum(st_r, dtype=np.int64)),
                    "max_abs_diff": {
                        f: float(np.nanmax(np.abs(out_r[:, k].astype(float) - out_n[:, k].astype(float)), initial=0.0))
                        for k, f in enumerate(FIELDS[:5])
                    },
                }
                total_diff += len(X) - same
                if name.endswith("_h") and name[:-2] in plain:
                    row["throws_moved_by_hysteresis"] = int(np.sum(np.any(out_r != plain[name[:-2]], axis=1)))
                plain[name] = out_r
                if a.time:
                    t = {}
                    for tag, lib in (("ref", lib_r), ("new", lib_n)):
                        cpu = min(run_kernel(lib, arrays, flags, cond, dtype)[2] for _ in range(3))
                        t[tag] = cpu / row["steps"] * 1e9
                    row["cpu_ns_per_step"] = t
                res["variants"][f"{precision}/{name}"] = row
                print(
                    f"  {name:9s} {same:6d} / {len(X)} bit-identical"
                    + ("" if cells is None else f"  (cells {cells})")
                    + ("" if same == len(X) else f"  differing {diff}  max |diff| {row['max_abs_diff']}")
                    + (
                        f"  (hysteresis moves {row['throws_moved_by_hysteresis']})"
                        if "throws_moved_by_hysteresis" in row
                        else ""
                    )
                    + (f"  CPU-ns/step ref {t['ref']:.1f} new {t['new']:.1f}" if a.time else ""),
                    flush=True,
                )
    res["total_differing_throws"] = total_diff
    res["loadavg_end"] = list(os.getloadavg())
    out = a.out or HERE / "results" / f"kernel_bits_{result_tag()}.json"
    write_json(out, res)
    print(f"{total_diff} throws differ in all; wrote {out}")
    return 1 if total_diff else 0


if __name__ == "__main__":
    sys.exit(main())
