"""Designs read from files: ``sweet_spot.json``, a flat JSON object of the 14 variables, or a ``pareto.csv``.

Keys and columns are the variables' names or their flags' spellings (``i_t`` or ``it``),
optionally with a unit suffix in a CSV header (``gamma_deg``, ``i_t_kgm2``). Every error names
the file and the key (or row and column) and exits with status 2 (:class:`InputError`).
"""

from __future__ import annotations

import contextlib
import csv
import json
from pathlib import Path

import numpy as np

from .. import variables as V
from ..variables import InputError

__all__ = ["design_from_file", "designs_from_csv"]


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
    or ``it``); a JSON design holds those keys only, each a number. ``keep`` maps names to values
    that replace the file's (explicit flags); a JSON file may then lack those. Errors name the
    file and the key (or row and column).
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
    except RecursionError:
        raise InputError(
            f"--from = {path}: nested too deeply to be a design (a JSON object of the 14 variables)"
        ) from None
    design = d.get("design", d) if isinstance(d, dict) else None
    if not isinstance(design, dict):
        raise InputError(f"--from = {path}: expected a JSON object of the 14 variables (or sweet_spot.json)")
    found: dict[str, tuple[str, object]] = {}
    for key, value in design.items():
        try:
            name = V.NAMES[V.index(str(key))]
        except KeyError:
            where = 'its "design" object' if "design" in d else "the design"
            raise InputError(
                f"--from = {path}: unknown key {key!r} in {where}; valid keys are the variables' names "
                f"({', '.join(V.NAMES)}) or their flags' spellings"
            ) from None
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
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(
                f"--from = {path}: key {key!r} = {json.dumps(value)} is not a number ({V.VARIABLES[i].unit})"
            )
        x[i] = float(value)
    from_file = np.where([n in keep for n in V.NAMES], V.SWEET_SPOT, x)
    try:
        V.validate_design(from_file)  # the file's values, named by key
    except InputError as e:
        raise InputError(f"--from = {path}: key {e}") from None
    return V.validate_design(x, flags=True)  # with the flags' values
