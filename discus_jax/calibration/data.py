"""The observations of a calibration: ``THROWS.csv`` and ``TRACK.csv``, read and checked.

``THROWS.csv``: one row per throw.

* ``throw``: an id (unique);
* the 14 design variables under ``pareto.csv``'s names, in Table 1 units (the
  :data:`THROW_DESIGN_COLUMNS`: ``gamma_deg, chi_deg, yaw_deg, pitch_deg, roll_deg,
  p_revpers, q_revpers, r_revpers, i_t_kgm2, mass_kg, d_fca_mm, r_mr_mm, thk_mm, w_mm``);
* ``speed_mps`` and ``release_x_m, release_y_m, release_z_m`` (the seed's inertial frame:
  X_E along the sector axis, Z_E down, so ``release_z_m`` is minus the release height);
* optional ``wind_x_mps, wind_y_mps, wind_z_mps`` (absent: the command's ``--wind``; with the
  log profile the wind at ``--wind-height``);
* optional observed ``landing_x_m, landing_y_m`` (an empty cell: not observed).

``TRACK.csv`` (optional): ``throw,t_s,x_m,y_m,z_m``, positions in the same frame at time
``t_s`` after release, ``t_s`` strictly increasing within a throw; an empty cell is a
coordinate not observed (one camera may give x and y only), a row needs at least one.

Every check raises :class:`~discus_jax.variables.InputError` naming the file, the line
and the column: a missing or unknown column, a non-number or NaN/inf, a duplicated
throw id, a design outside its physical range, a track id not in the throws, ``t_s``
not increasing or negative.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple, NoReturn

import numpy as np

from .. import variables as V
from ..variables import InputError

__all__ = [
    "THROW_DESIGN_COLUMNS",
    "THROW_REQUIRED",
    "THROW_OPTIONAL",
    "TRACK_COLUMNS",
    "Throws",
    "Track",
    "read_throws",
    "read_track",
]

_UNIT = {"deg": "deg", "rev/s": "revpers", "kg m^2": "kgm2", "kg": "kg", "mm": "mm"}
#: The design columns, ``pareto.csv``'s names (variable name + unit).
THROW_DESIGN_COLUMNS = tuple(f"{v.name}_{_UNIT[v.unit]}" for v in V.VARIABLES)
THROW_REQUIRED = ("throw", *THROW_DESIGN_COLUMNS, "speed_mps", "release_x_m", "release_y_m", "release_z_m")
THROW_OPTIONAL = ("wind_x_mps", "wind_y_mps", "wind_z_mps", "landing_x_m", "landing_y_m")
TRACK_COLUMNS = ("throw", "t_s", "x_m", "y_m", "z_m")


class Throws(NamedTuple):
    """The rows of ``THROWS.csv`` (N throws).

    Attributes:
        ids: the throw ids.
        x: ``float[N, 14]`` designs, Table 1 units.
        speed: ``float[N]`` release speeds [m/s].
        release: ``float[N, 3]`` release points [m].
        wind: ``float[N, 3]`` winds [m/s] (the command's where the file has none).
        landing: ``float[N, 2]`` observed landing points [m], NaN where not observed.
        lines: the file's line of each throw.
        path: the file.
    """

    ids: tuple[str, ...]
    x: np.ndarray
    speed: np.ndarray
    release: np.ndarray
    wind: np.ndarray
    landing: np.ndarray
    lines: tuple[int, ...]
    path: str

    def __len__(self) -> int:
        return len(self.ids)


class Track(NamedTuple):
    """The tracked points, padded to ``M`` per throw (N throws, the order of :class:`Throws`).

    Attributes:
        t: ``float[N, M]`` times after release [s] (padding: NaN).
        pos: ``float[N, M, 3]`` positions [m], NaN where not observed (and in the padding).
        lines: ``int[N, M]`` the file's line of each point (0 in the padding).
        path: the file, or None for no track.
    """

    t: np.ndarray
    pos: np.ndarray
    lines: np.ndarray
    path: str | None

    @staticmethod
    def empty(n: int) -> Track:
        return Track(np.full((n, 0), np.nan), np.full((n, 0, 3), np.nan), np.zeros((n, 0), int), None)

    def count(self) -> int:
        """Observed coordinates."""
        return int(np.sum(np.isfinite(self.pos)))


def _fail(what: str, path, line: int, column: str | None, msg: str) -> NoReturn:
    where = f"{path}, line {line}" + (f", column {column!r}" if column else "")
    raise InputError(f"{what} {where}: {msg}")


def _rows(what: str, path: Path, required, optional):
    """``(header, [(line, {column: cell})])`` of a CSV with exactly the known columns."""
    try:
        text = Path(path).read_text()
    except (OSError, ValueError) as e:
        raise InputError(f"{what} {path}: cannot be read ({getattr(e, 'strerror', None) or e})") from None
    try:
        rows = list(csv.reader(text.splitlines()))
    except csv.Error as e:
        raise InputError(f"{what} {path}: not a CSV file ({e})") from None
    if not rows or not any(c.strip() for c in rows[0]):
        _fail(what, path, 1, None, "file is empty; expected the header " + ",".join(required))
    header = [h.strip() for h in rows[0]]
    for col in header:
        if col not in required and col not in optional:
            _fail(
                what,
                path,
                1,
                col,
                f"unknown column; the columns are {','.join(required)} and optional {','.join(optional) or 'none'}",
            )
    for col in required:
        if col not in header:
            _fail(what, path, 1, col, f"missing column; the header must contain {','.join(required)}")
    seen = set()
    for col in header:
        if col in seen:
            _fail(what, path, 1, col, "duplicated column")
        seen.add(col)
    out = []
    for line, rec in enumerate(rows[1:], start=2):
        if not rec or all(not c.strip() for c in rec):
            continue
        if len(rec) > len(header):
            _fail(what, path, line, None, f"{len(rec)} fields, the header has {len(header)}")
        out.append((line, {h: (rec[j].strip() if j < len(rec) else "") for j, h in enumerate(header)}))
    if not out:
        _fail(what, path, 2, None, "no data rows")
    return header, out


def _number(what, path, line, col, cell, *, empty_ok=False) -> float:
    if cell == "":
        if empty_ok:
            return math.nan
        _fail(what, path, line, col, "value missing")
    try:
        v = float(cell)
    except ValueError:
        _fail(what, path, line, col, f"{cell!r} is not a number")
    if not math.isfinite(v):
        _fail(
            what,
            path,
            line,
            col,
            f"{cell!r} is not a finite number" + (" (leave the cell empty if not observed)" if empty_ok else ""),
        )
    return v


def read_throws(path: str | Path, wind=(0.0, 0.0, 0.0)) -> Throws:
    """Read and check ``THROWS.csv`` (module docstring). ``wind`` fills absent wind columns."""
    what = "throws file"
    path = Path(path)
    header, rows = _rows(what, path, THROW_REQUIRED, THROW_OPTIONAL)
    n = len(rows)
    ids, lines = [], []
    x = np.empty((n, V.N_VARS))
    speed, release = np.empty(n), np.empty((n, 3))
    w = np.tile(np.asarray(wind, float), (n, 1))
    landing = np.full((n, 2), np.nan)
    has_landing = [c for c in ("landing_x_m", "landing_y_m") if c in header]
    if len(has_landing) == 1:
        other = ({"landing_x_m", "landing_y_m"} - set(has_landing)).pop()
        _fail(what, path, 1, other, f"missing column; {has_landing[0]} needs it")
    winds = [c for c in ("wind_x_mps", "wind_y_mps", "wind_z_mps") if c in header]
    if winds and len(winds) != 3:
        missing = sorted({"wind_x_mps", "wind_y_mps", "wind_z_mps"} - set(winds))[0]
        _fail(what, path, 1, missing, "missing column; the wind takes all three of wind_x_mps, wind_y_mps, wind_z_mps")
    for k, (line, rec) in enumerate(rows):
        tid = rec["throw"]
        if not tid:
            _fail(what, path, line, "throw", "empty throw id")
        if tid in ids:
            _fail(what, path, line, "throw", f"throw id {tid!r} repeats line {lines[ids.index(tid)]}")
        ids.append(tid)
        lines.append(line)
        for i, col in enumerate(THROW_DESIGN_COLUMNS):
            x[k, i] = _number(what, path, line, col, rec[col])
        try:
            V.validate_design(x[k])
        except InputError as e:
            col = THROW_DESIGN_COLUMNS[V.index(str(e).split(" ", 1)[0])]
            _fail(what, path, line, col, str(e))
        speed[k] = _number(what, path, line, "speed_mps", rec["speed_mps"])
        for j, col in enumerate(("release_x_m", "release_y_m", "release_z_m")):
            release[k, j] = _number(what, path, line, col, rec[col])
        for j, col in enumerate(("wind_x_mps", "wind_y_mps", "wind_z_mps")):
            if col in rec:
                w[k, j] = _number(what, path, line, col, rec[col])
        if has_landing:
            lx = _number(what, path, line, "landing_x_m", rec["landing_x_m"], empty_ok=True)
            ly = _number(what, path, line, "landing_y_m", rec["landing_y_m"], empty_ok=True)
            if math.isnan(lx) != math.isnan(ly):
                col = "landing_x_m" if math.isnan(lx) else "landing_y_m"
                _fail(what, path, line, col, "value missing: a landing point takes both coordinates (or neither)")
            landing[k] = (lx, ly)
        cond = V.Conditions(speed=float(speed[k]), release=tuple(release[k]), wind=tuple(w[k]))
        try:
            cond.validate()
        except InputError as e:
            field = str(e).split(" ", 1)[0]
            col = {"speed": "speed_mps", "release": "release_z_m", "wind": "wind_x_mps"}.get(field, field)
            _fail(what, path, line, col, str(e))
    return Throws(tuple(ids), x, speed, release, w, landing, tuple(lines), str(path))


def read_track(path: str | Path, throws: Throws) -> Track:
    """Read and check ``TRACK.csv`` (module docstring) against ``throws``."""
    what = "track file"
    path = Path(path)
    _, rows = _rows(what, path, TRACK_COLUMNS, ())
    per: dict[int, list[tuple[int, float, tuple[float, float, float]]]] = {k: [] for k in range(len(throws))}
    for line, rec in rows:
        tid = rec["throw"]
        if tid not in throws.ids:
            _fail(what, path, line, "throw", f"throw id {tid!r} is not in the throws file {throws.path}")
        k = throws.ids.index(tid)
        t = _number(what, path, line, "t_s", rec["t_s"])
        if t < 0:
            _fail(what, path, line, "t_s", f"{t:g} s: a time after release is >= 0")
        if per[k] and t <= per[k][-1][1]:
            _fail(
                what,
                path,
                line,
                "t_s",
                f"{t:g} s after {per[k][-1][1]:g} s (line {per[k][-1][0]}): t must increase within a throw",
            )
        p = tuple(_number(what, path, line, c, rec[c], empty_ok=True) for c in ("x_m", "y_m", "z_m"))
        if all(math.isnan(v) for v in p):
            _fail(what, path, line, "x_m", "no coordinate observed: give at least one of x_m, y_m, z_m")
        per[k].append((line, t, p))  # pyright: ignore[reportArgumentType]
    m = max(len(v) for v in per.values())
    n = len(throws)
    t = np.full((n, m), np.nan)
    pos = np.full((n, m, 3), np.nan)
    lines = np.zeros((n, m), int)
    for k, pts in per.items():
        for j, (line, tj, pj) in enumerate(pts):
            t[k, j], pos[k, j], lines[k, j] = tj, pj, line
    return Track(t, pos, lines, str(path))
