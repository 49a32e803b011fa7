"""Coefficient tables: the CSV format, :class:`AeroTable`, :func:`load_table` and its validation.

A table is a CSV with columns ``d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm``:
one block of rows per discus geometry, AoA ascending over [0, 90] degrees
(*symmetric*) or over [-90, 90] degrees (*signed*). The project ships a documented
model in the seed's shape (``aero_data/``, 13 geometries x 19 AoA = 247 cases);
users bring their own in the same format (a single geometry is valid).
:func:`load_table` rejects malformed files with an error naming the file, the row
(line number) and the column.

Symmetric tables (every geometry spans 0..90): negative angles of attack use the
discus's top/bottom symmetry, ``CD(-α) = CD(α)``, ``CL(-α) = -CL(α)``, ``CM(-α) = -CM(α)``.
A table whose CL or CM is not zero at α = 0 makes that odd extension jump at 0 by
``2 CL(0)`` (a discontinuity every throw crosses): :func:`load_table` warns
(:class:`TableWarning`) or, with ``strict=True``, rejects it.

Signed tables (every geometry spans -90..90): a disc without top/bottom symmetry
(a cambered disc-golf disc, whose CL and CM are not zero at α = 0) gives its
coefficients at negative AoA itself; the model looks them up at the signed AoA and
nothing is extended. A table mixing the two kinds is rejected.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import warnings
from pathlib import Path
from typing import NoReturn

import jax
import numpy as np

from ..variables import InputError

__all__ = [
    "COLUMNS",
    "ZERO_AOA_TOL",
    "AeroTable",
    "TableWarning",
    "DEFAULT_TABLE",
    "DEFAULT_FALLING_TABLE",
    "load_table",
    "save_table",
    "table_from_curves",
]

COLUMNS = ("d_fca_mm", "r_mr_mm", "thk_mm", "w_mm", "aoa_deg", "cd", "cl", "cm")
#: |CL(0)| or |CM(0)| above this is reported (the odd extension jumps by twice the value).
ZERO_AOA_TOL = 1e-6


class TableWarning(UserWarning):
    """A table that loads but whose coefficients break an assumption of the flight model."""


def _data_dir() -> Path:
    """The shipped ``aero_data`` folder: beside the package in a checkout, or installed as package data."""
    here = Path(__file__).resolve().parent.parent
    for cand in (here.parent / "aero_data", here / "aero_data"):
        if (cand / "seo2014_model.csv").exists():
            return cand
    try:
        import importlib.resources as ir

        return Path(str(ir.files("discus_jax.aero_data")))
    except (ModuleNotFoundError, TypeError):
        return here.parent / "aero_data"


_DATA_DIR = _data_dir()
DEFAULT_TABLE = _DATA_DIR / "seo2014_model.csv"
DEFAULT_FALLING_TABLE = _DATA_DIR / "seo2014_model_falling.csv"


@dataclasses.dataclass(frozen=True, eq=False)
class AeroTable:
    """A coefficient table resampled onto one AoA grid.

    Equality and hash are by content (arrays, ``uniform``, ``source``), so an
    :class:`~discus_jax.aero.AeroModel` holding tables is hashable (a valid static
    ``jax.jit`` argument) and two loads of one file compare equal.

    Attributes:
        geometry: ``float[G, 4]`` sizes (D_FCA, R_MR, THK, w) in mm.
        aoa_deg: ``float[A]`` ascending AoA grid from 0 (``signed``: -90) to 90 (union of the file's grids).
        coeffs: ``float[G, A, 3]`` (CD, CL, CM) on that grid (exact resampling of the
            piecewise-linear curves).
        cases: ``float[N, 5]`` the file's rows (sizes mm, AoA deg), for eq (16).
        case_coeffs: ``float[N, 3]``.
        uniform: the AoA grid is uniformly spaced (static; enables index arithmetic).
        source: file path or description (static, for provenance).
        warnings: what :func:`load_table` reported about the table (static).
        signed: the table spans AoA -90..90 and is looked up at the signed AoA (static);
            False: it spans 0..90 and negative AoA use the odd/even extension.
    """

    geometry: np.ndarray
    aoa_deg: np.ndarray
    coeffs: np.ndarray
    cases: np.ndarray
    case_coeffs: np.ndarray
    uniform: bool = True
    source: str = ""
    warnings: tuple[str, ...] = ()
    signed: bool = False

    @property
    def aoa_low(self) -> float:
        """The smallest AoA the table holds [deg]: 0 (symmetric) or -90 (signed)."""
        return -90.0 if self.signed else 0.0

    def _key(self):
        arrays = (self.geometry, self.aoa_deg, self.coeffs, self.cases, self.case_coeffs)
        if not all(isinstance(a, np.ndarray) for a in arrays):  # traced: identity
            return (id(self),)
        return (self.uniform, self.source, self.warnings, self.signed) + tuple((a.shape, a.tobytes()) for a in arrays)

    def __eq__(self, other):
        return isinstance(other, AeroTable) and (self is other or self._key() == other._key())

    def __hash__(self):
        return hash(self._key())


jax.tree_util.register_dataclass(
    AeroTable,
    data_fields=["geometry", "aoa_deg", "coeffs", "cases", "case_coeffs"],
    meta_fields=["uniform", "source", "warnings", "signed"],
)


def _geom(key) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in key) + ")"


def _fail(path, line, column, msg) -> NoReturn:
    where = f"{path}, line {line}" + (f", column {column!r}" if column else "")
    raise InputError(f"aerodynamic table {where}: {msg}")


def load_table(path: str | Path, strict: bool = False) -> AeroTable:
    """Read and validate a coefficient CSV (format in the module docstring).

    Raises :class:`InputError` naming the file, line and column for: a missing
    column, an empty table, a non-numeric or NaN/inf value, AoA outside [-90, 90],
    AoA not ascending or duplicated within a geometry, a geometry whose AoA does
    not span 0..90 (symmetric) or -90..90 (signed), geometries of both kinds, CD < 0,
    or non-positive sizes.

    A symmetric table's CL or CM at AoA 0 with ``|value| > ZERO_AOA_TOL`` (the odd
    extension to negative AoA jumps there): a :class:`TableWarning` naming file, line,
    column and value, also kept in :attr:`AeroTable.warnings`; with ``strict=True`` an
    :class:`InputError`. A signed table has no such condition (nothing is extended).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"aerodynamic table {path}: cannot be read ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        raise InputError(
            f"aerodynamic table {path}: not a UTF-8 text (CSV) file ({e.reason} at byte {e.start})"
        ) from None
    try:
        reader = iter(list(csv.reader(text.splitlines())))
    except csv.Error as e:
        raise InputError(f"aerodynamic table {path}: not a CSV file ({e})") from None
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        _fail(path, 1, None, "file is empty; expected header " + ",".join(COLUMNS))
    for col in COLUMNS:
        if col not in header:
            _fail(path, 1, col, f"missing column; the header must contain {','.join(COLUMNS)}")
    pos = [header.index(c) for c in COLUMNS]
    rows, lines = [], []
    for lineno, rec in enumerate(reader, start=2):
        if not rec or all(not f.strip() for f in rec):
            continue
        vals = []
        for col, p in zip(COLUMNS, pos):
            if p >= len(rec):
                _fail(path, lineno, col, "value missing")
            try:
                v = float(rec[p])
            except ValueError:
                _fail(path, lineno, col, f"{rec[p]!r} is not a number")
            if not math.isfinite(v):
                _fail(path, lineno, col, f"{rec[p]!r} is not a finite number")
            vals.append(v)
        rows.append(vals)
        lines.append(lineno)
    if not rows:
        _fail(path, 2, None, "table has no data rows")
    data = np.asarray(rows, dtype=float)
    for j, col in enumerate(COLUMNS[:4]):
        bad = np.nonzero(data[:, j] <= 0)[0]
        if bad.size:
            _fail(path, lines[bad[0]], col, f"{data[bad[0], j]:g} mm: sizes must be > 0")
    aoa = data[:, 4]
    bad = np.nonzero((aoa < -90) | (aoa > 90))[0]
    if bad.size:
        _fail(
            path,
            lines[bad[0]],
            "aoa_deg",
            f"{aoa[bad[0]]:g} deg is outside the valid range [0, 90] (or [-90, 90] for a signed table)",
        )
    bad = np.nonzero(data[:, 5] < 0)[0]
    if bad.size:
        _fail(path, lines[bad[0]], "cd", f"{data[bad[0], 5]:g}: a drag coefficient must be >= 0")

    # Group rows into geometries (consecutive or not), keeping first-seen order.
    geoms: list[tuple] = []
    members: dict[tuple, list[int]] = {}
    for k, r in enumerate(data):
        key = tuple(r[:4])
        if key not in members:
            members[key] = []
            geoms.append(key)
        members[key].append(k)
    signed = bool(aoa[members[geoms[0]][0]] < 0)  # the first geometry sets the kind
    low = -90.0 if signed else 0.0
    for key in geoms:
        idx = members[key]
        a = aoa[idx]
        for t in range(1, len(idx)):
            if a[t] == a[t - 1]:
                _fail(path, lines[idx[t]], "aoa_deg", f"{a[t]:g} deg duplicated for geometry {_geom(key)} mm")
            if a[t] < a[t - 1]:
                _fail(path, lines[idx[t]], "aoa_deg", f"{a[t]:g} deg after {a[t - 1]:g}: AoA must be ascending")
        if a[0] != low or a[-1] != 90.0:
            kind = (
                "the table is signed (its first geometry starts below 0), so each geometry must span -90..90 deg"
                if signed
                else "each geometry must span 0..90 deg (symmetric table) or -90..90 deg (signed table)"
            )
            _fail(
                path,
                lines[idx[0]] if a[0] != low else lines[idx[-1]],
                "aoa_deg",
                f"geometry {_geom(key)} mm covers {a[0]:g}..{a[-1]:g} deg; {kind}",
            )
    notes = () if signed else _zero_aoa_findings(path, data, lines, geoms, members, strict)
    grid = np.unique(aoa)
    coeffs = np.empty((len(geoms), grid.size, 3))
    for g, key in enumerate(geoms):
        idx = members[key]
        for c in range(3):
            coeffs[g, :, c] = np.interp(grid, aoa[idx], data[idx, 5 + c])
    d = np.diff(grid)
    uniform = bool(np.allclose(d, d[0], rtol=1e-9, atol=1e-12))
    return AeroTable(
        geometry=np.asarray(geoms, dtype=float),
        aoa_deg=grid,
        coeffs=coeffs,
        cases=data[:, :5].copy(),
        case_coeffs=data[:, 5:].copy(),
        uniform=uniform,
        source=str(path),
        warnings=notes,
        signed=signed,
    )


def table_from_curves(geometry, aoa_deg, coeffs, *, signed: bool | None = None, source: str = "") -> AeroTable:
    """An :class:`AeroTable` from curves on one AoA grid: ``geometry: float[G, 4]`` (mm),
    ``aoa_deg: float[A]`` ascending from 0 or -90 to 90, ``coeffs: float[G, A, 3]``.

    ``signed`` defaults to ``aoa_deg[0] < 0``. The rows (``cases``) are every geometry at
    every grid AoA, the form :func:`save_table` writes.
    """
    geometry = np.asarray(geometry, dtype=float).reshape(-1, 4)
    grid = np.asarray(aoa_deg, dtype=float)
    coeffs = np.asarray(coeffs, dtype=float).reshape(geometry.shape[0], grid.size, 3)
    signed = bool(grid[0] < 0) if signed is None else bool(signed)
    if grid[0] != (-90.0 if signed else 0.0) or grid[-1] != 90.0 or np.any(np.diff(grid) <= 0):
        raise ValueError(f"AoA grid {grid[0]:g}..{grid[-1]:g}: must ascend from {'-90' if signed else '0'} to 90 deg")
    cases = np.concatenate([np.repeat(geometry, grid.size, axis=0), np.tile(grid, geometry.shape[0])[:, None]], axis=1)
    d = np.diff(grid)
    return AeroTable(
        geometry=geometry,
        aoa_deg=grid,
        coeffs=coeffs,
        cases=cases,
        case_coeffs=coeffs.reshape(-1, 3).copy(),
        uniform=bool(np.allclose(d, d[0], rtol=1e-9, atol=1e-12)),
        source=source,
        signed=signed,
    )


def save_table(table: AeroTable, path: str | Path) -> None:
    """Write ``table``'s rows in the CSV format :func:`load_table` reads (``COLUMNS``, 9 significant
    digits for the coefficients), so that ``load_table(path)`` gives the same curves."""
    rows = [",".join(COLUMNS)]
    for case, c in zip(np.asarray(table.cases), np.asarray(table.case_coeffs)):
        rows.append(",".join([*(f"{v:.6g}" for v in case[:4]), f"{case[4]:.9g}", *(f"{v:.9g}" for v in c)]))
    Path(path).write_text("\n".join(rows) + "\n")


def _zero_aoa_findings(path, data, lines, geoms, members, strict) -> tuple[str, ...]:
    """CL and CM must vanish at AoA 0 (odd in the AoA); warn, or raise when ``strict``."""
    notes = []
    for key in geoms:
        k0 = members[key][0]  # the AoA-0 row (checked above)
        for col, j in (("cl", 6), ("cm", 7)):
            v = data[k0, j]
            if abs(v) > ZERO_AOA_TOL:
                msg = (
                    f"aerodynamic table {path}, line {lines[k0]}, column {col!r}: {v:g} at AoA 0 deg for geometry "
                    f"{_geom(key)} mm; {col.upper()} is odd in the AoA, so it must be 0 there (|value| <= {ZERO_AOA_TOL:g}), "
                    f"else the coefficient jumps by {2 * abs(v):g} at AoA 0"
                )
                if strict:
                    raise InputError(msg)
                notes.append(msg)
    for msg in notes:
        warnings.warn(msg, TableWarning, stacklevel=3)
    return tuple(notes)
