"""The page's JSON requests: parsing, type checks and the errors they answer with.

A request body is a JSON object::

    {"design": {"gamma": 40, "chi": 11.07, ... all 14, Table 1 units},
     "conditions": {"speed": 26, "release": [1, 1, -1.6], "wind": [0, 0, 0], "rho": 1.225}}

``conditions`` and each of its keys may be left out (the run's, or the seed's, are used).
Malformed requests (not JSON, not an object, a missing or unknown key, a value that is
not a number) answer **400** with ``{"error": message, "field": key}``; a value out of
its valid range answers **422** with the library's message, the one the command line
prints (``discus-jax simulate --gamma 200``), and the element id of the field.
"""

from __future__ import annotations

import json
import math
import re

from .engine import InputError
from .engine import variables as V
from .labels import CONDITIONS

__all__ = ["ApiError", "parse_body", "number", "design_from", "conditions_from", "field_of"]

#: Largest request body accepted [bytes].
MAX_BODY = 64 * 1024

_FLAG_FIELD = {v.flag: v.name for v in V.VARIABLES} | {"--speed": "speed", "--rho": "rho", "--wind": "wind_x"}


class ApiError(Exception):
    """An error response: HTTP ``status``, a message and the field (element id) it is about."""

    def __init__(self, status: int, message: str, field: str | None = None):
        super().__init__(message)
        self.status, self.message, self.field = int(status), message, field

    def body(self) -> dict:
        return {"error": self.message, "field": self.field}


def parse_body(raw: bytes) -> dict:
    """The request's JSON object (400 if it is not one)."""
    try:
        obj = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise ApiError(400, f"the request body is not JSON ({e})") from None
    except RecursionError:
        raise ApiError(400, "the request body is nested too deeply") from None
    if not isinstance(obj, dict):
        raise ApiError(400, f"the request body must be a JSON object, not {type(obj).__name__}")
    return obj


def number(value, where: str, field: str | None = None) -> float:
    """A JSON number (NaN and infinities pass: the library's range check names them)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ApiError(400, f"{where}: expected a number, got {json.dumps(value)[:40]}", field or where)
    try:
        return float(value)
    except OverflowError:  # a JSON integer beyond float's range
        raise ApiError(400, f"{where}: {str(value)[:20]}... is too large a number", field or where) from None


def field_of(message: str) -> str | None:
    """The element id a library message is about: ``--gamma = 200 deg: ...`` -> ``gamma``,
    ``--release Z = ...`` -> ``release_z``."""
    m = re.match(r"(--[a-z_-]+)(?: ([XYZ]))? ", message)
    if not m:
        return None
    flag, axis = m.groups()
    if flag == "--release":
        return f"release_{(axis or 'x').lower()}"
    return _FLAG_FIELD.get(flag)


def _library(fn, *args):
    try:
        return fn(*args)
    except InputError as e:
        raise ApiError(422, str(e), field_of(str(e))) from None


def design_from(req: dict, engine):
    """``req["design"]`` -> ``float[14]`` (Table 1 units), checked by the library."""
    d = req.get("design")
    if not isinstance(d, dict):
        raise ApiError(400, 'the request needs "design": an object of the 14 variables', "design")
    unknown = sorted(set(d) - set(V.NAMES))
    if unknown:
        raise ApiError(400, f"design: unknown variable {unknown[0]!r}; known: {', '.join(V.NAMES)}", "design")
    missing = [n for n in V.NAMES if n not in d]
    if missing:
        raise ApiError(400, f"design: missing {', '.join(missing)} (all 14 variables are needed)", missing[0])
    values = {n: number(d[n], f"design.{n}", n) for n in V.NAMES}
    return _library(engine.design, values)


def _vector(value, where: str, field: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise ApiError(400, f"{where}: expected three numbers [X, Y, Z], got {json.dumps(value)[:60]}", field)
    x, y, z = (number(v, f"{where}[{i}]", field) for i, v in enumerate(value))
    return x, y, z


def conditions_from(req: dict, engine, base=None):
    """``req["conditions"]`` (optional keys speed, release, wind, rho) on top of ``base`` -> ``Conditions``."""
    base = base or engine.conditions
    c = req.get("conditions", {})
    if not isinstance(c, dict):
        raise ApiError(400, '"conditions" must be an object (speed, release, wind, rho)', "conditions")
    known = {"speed", "release", "wind", "rho"}
    unknown = sorted(set(c) - known)
    if unknown:
        raise ApiError(400, f"conditions: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}", "conditions")
    speed = number(c["speed"], "conditions.speed", "speed") if "speed" in c else base.speed
    rho = number(c["rho"], "conditions.rho", "rho") if "rho" in c else base.rho
    release = _vector(c["release"], "conditions.release", "release_x") if "release" in c else tuple(base.release)
    wind = _vector(c["wind"], "conditions.wind", "wind_x") if "wind" in c else tuple(base.wind)
    return _library(engine.conditions_from, speed, release, wind, rho, base)


def fixed_from(req: dict) -> list[str]:
    """``req["fixed"]``: names of variables the refinement keeps (default none)."""
    f = req.get("fixed", [])
    if not isinstance(f, list) or not all(isinstance(n, str) for n in f):
        raise ApiError(400, '"fixed" must be a list of variable names', "fixed")
    bad = [n for n in f if n not in V.NAMES]
    if bad:
        raise ApiError(400, f"fixed: unknown variable {bad[0]!r}; known: {', '.join(V.NAMES)}", "fixed")
    return f


def conditions_json(c) -> dict:
    """The page's condition inputs (element id -> value) for ``Conditions`` ``c``."""
    out = {}
    for spec in CONDITIONS:
        v = getattr(c, spec["field"])
        out[spec["id"]] = float(v if spec["index"] is None else v[spec["index"]])
    return out


def finite_or_none(v):
    return v if isinstance(v, (int, float)) and math.isfinite(v) else None
