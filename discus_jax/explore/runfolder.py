"""A run folder of ``discus-jax optimize --out DIR``, read for the page's front.

The folder holds ``pareto.csv`` (one row per front member: the 14 variables, their
columns named ``<name>_<unit>`` or by name, and ``distance_m``, ``f2_m`` with their
standard errors from the fresh re-evaluation), ``sweet_spot.json`` (the member the
sweet-spot rule picks, its ``"design"`` object) and ``run.json`` (the run's
configuration: its conditions, aerodynamic model and integrator). Errors name the
file, the row (0 = first data row) and the column, and the design checks are the
library's (:func:`discus_jax.variables.validate_design`).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from .engine import variables as V

__all__ = ["RunFolder", "load_run", "DEFAULT_MODEL"]

#: ``run.json``'s model settings of a run made without aerodynamic or integrator flags, the ones
#: the explorer flies; a run made with others is shown with a note saying so.
DEFAULT_MODEL = {
    "aero": {"method": "rbf", "hysteresis": False, "enabled": True, "table": None, "falling": None},
    "formulation": "inertial",
    "dt": "auto",
}

_SPELLINGS = {v.name: v.name for v in V.VARIABLES} | {v.flag[2:]: v.name for v in V.VARIABLES}


@dataclasses.dataclass(frozen=True)
class RunFolder:
    """What the page shows of a run.

    Attributes:
        path: the folder.
        designs: ``float[k, 14]`` front members (Table 1 units).
        distance, f2: ``float[k]`` [m] from ``pareto.csv`` (NaN where a column is missing).
        columns: the other columns of each row, as text.
        sweet_index: the member nearest ``sweet_spot.json``'s design, or None.
        conditions: the run's conditions (``run.json``), or None.
        notes: what the page should say about the run (a model other than the explorer's).
    """

    path: Path
    designs: np.ndarray
    distance: np.ndarray
    f2: np.ndarray
    columns: list[dict[str, str]]
    sweet_index: int | None
    conditions: V.Conditions | None
    notes: list[str]

    def members(self) -> list[dict]:
        """The front for the page: one entry per row of ``pareto.csv``."""
        out = []
        for k, x in enumerate(self.designs):
            out.append(
                {
                    "member": k,
                    "design": V.as_dict(x),
                    "distance_m": _finite(self.distance[k]),
                    "f2_m": _finite(self.f2[k]),
                    "foul_fraction": _finite(_cell(self.columns[k], "foul_fraction")),
                    "sweet_spot": k == self.sweet_index,
                }
            )
        return out


def _finite(v):
    return float(v) if v is not None and math.isfinite(float(v)) else None


def _cell(row: dict[str, str], name: str) -> float:
    try:
        return float(row.get(name, "nan"))
    except ValueError:
        return math.nan


def _variable_of(header: str) -> str | None:
    """The variable a column holds: its name or flag spelling, alone or followed by ``_unit``."""
    parts = header.strip().split("_")
    for k in range(len(parts), 0, -1):  # longest prefix first: r_mr_mm is r_mr, not r
        name = _SPELLINGS.get("_".join(parts[:k]))
        if name is not None:
            return name
    return None


def _read_front(path: Path) -> tuple[np.ndarray, list[dict[str, str]]]:
    try:
        text = path.read_text()
    except (OSError, ValueError) as e:
        raise V.InputError(f"--run: cannot read {path} ({getattr(e, 'strerror', None) or e})") from None
    rows = [r for r in csv.reader(text.splitlines()) if any(c.strip() for c in r)]
    if len(rows) < 2:
        raise V.InputError(f"--run: {path} has no data rows (a pareto.csv of discus-jax optimize expected)")
    head = [h.strip() for h in rows[0]]
    cols: dict[str, int] = {}
    for j, h in enumerate(head):
        name = _variable_of(h)
        if name is not None and name not in cols:
            cols[name] = j
    missing = [n for n in V.NAMES if n not in cols]
    if missing:
        raise V.InputError(f"--run: {path} has no column for {', '.join(missing)} (a pareto.csv expected)")
    X = np.empty((len(rows) - 1, len(V.NAMES)))
    for k, r in enumerate(rows[1:]):
        for i, name in enumerate(V.NAMES):
            cell = r[cols[name]] if cols[name] < len(r) else ""
            try:
                X[k, i] = float(cell)
            except ValueError:
                raise V.InputError(
                    f"--run: {path}: row {k}, column {head[cols[name]]!r} = {cell!r} is not a number"
                ) from None
        try:
            V.validate_design(X[k])
        except V.InputError as e:
            raise V.InputError(f"--run: {path}: row {k}: {e}") from None
    return X, [dict(zip(head, r)) for r in rows[1:]]


def _conditions(cfg: dict) -> V.Conditions | None:
    c = cfg.get("conditions")
    if not isinstance(c, dict):
        return None
    d = V.Conditions()
    il = c.get("i_l")
    try:
        cond = V.Conditions(
            speed=float(c.get("speed", d.speed)),
            release=tuple(float(v) for v in c.get("release", d.release)),  # pyright: ignore[reportArgumentType]
            rho=float(c.get("rho", d.rho)),
            g=float(c.get("g", d.g)),
            wind=tuple(float(v) for v in c.get("wind", d.wind)),  # pyright: ignore[reportArgumentType]
            sector_deg=float(c.get("sector_deg", d.sector_deg)),
            i_l=float("nan") if il is None else float(il),
        )
    except (TypeError, ValueError) as e:
        raise V.InputError(f"--run: run.json: conditions are not numbers ({e})") from None
    try:
        return cond.validate()
    except V.InputError as e:
        raise V.InputError(f"--run: run.json: {e}") from None


def _model_notes(cfg: dict) -> list[str]:
    notes = []
    aero = cfg.get("aero") or {}
    for key, default in DEFAULT_MODEL["aero"].items():
        if key in aero and aero[key] != default:
            notes.append(
                f"this run used aero {key} = {aero[key]!r}; the explorer flies the package's default model "
                f"({key} = {default!r}), so its numbers differ from the run's"
            )
    for key in ("formulation", "dt"):
        if key in cfg and cfg[key] != DEFAULT_MODEL[key]:
            notes.append(
                f"this run used {key} = {cfg[key]!r}; the explorer flies {key} = {DEFAULT_MODEL[key]!r}, "
                "so its numbers differ from the run's"
            )
    return notes


def load_run(path) -> RunFolder:
    """Read a run folder (``pareto.csv`` required; ``sweet_spot.json`` and ``run.json`` if present)."""
    path = Path(path)
    if not path.is_dir():
        raise V.InputError(f"--run = {path}: not a folder (a folder of discus-jax optimize --out DIR expected)")
    front = path / "pareto.csv"
    if not front.is_file():
        raise V.InputError(f"--run = {path}: no pareto.csv in it (a folder of discus-jax optimize --out DIR expected)")
    X, columns = _read_front(front)
    distance = np.array([_cell(r, "distance_m") for r in columns])
    f2 = np.array([_cell(r, "f2_m") for r in columns])
    sweet_index = None
    sweet = path / "sweet_spot.json"
    if sweet.is_file():
        try:
            design = json.loads(sweet.read_text()).get("design", {})
            xs = np.array([float(design[n]) for n in V.NAMES])
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise V.InputError(f"--run: cannot read the design in {sweet} ({e})") from None
        span = V.GA_HIGH - V.GA_LOW
        sweet_index = int(np.argmin(np.sum(((X - xs) / span) ** 2, axis=1)))
    conditions, notes = None, []
    cfg_path = path / "run.json"
    if cfg_path.is_file():
        try:
            cfg = json.loads(cfg_path.read_text()).get("config", {})
        except (OSError, ValueError, AttributeError) as e:
            raise V.InputError(f"--run: cannot read {cfg_path} ({e})") from None
        conditions = _conditions(cfg)
        notes = _model_notes(cfg)
    return RunFolder(path, X, distance, f2, columns, sweet_index, conditions, notes)
