"""Designs for sweeps: product grids over any of the 14 variables and random designs in the GA box.

``discus-jax sweep`` (:mod:`discus_jax.cli.sweep`) evaluates them in one batched call.
"""

from __future__ import annotations

import math

import numpy as np

from . import variables as V
from .variables import InputError

__all__ = ["parse_grid", "grid_designs", "random_designs"]


def parse_grid(spec: str):
    """``"gamma=30:45:16"`` -> ``("gamma", array of 16 values)``.

    NAME is a variable's name or its flag's spelling (``i_t`` or ``it``, ``d_fca`` or ``dfca``).
    """
    try:
        name, rng = spec.split("=", 1)
        start, stop, count = rng.split(":")
        start, stop, count = float(start), float(stop), int(count)
    except ValueError:
        raise InputError(f"--grid = {spec!r}: expected NAME=START:STOP:COUNT, e.g. gamma=30:45:16") from None
    try:
        name = V.NAMES[V.index(name.strip())]
    except KeyError:
        raise InputError(
            f"--grid = {spec!r}: unknown variable {name.strip()!r}; valid names are {', '.join(V.NAMES)} "
            "(or the flags' spellings it, dfca, rmr)"
        ) from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise InputError(f"--grid = {spec!r}: START and STOP must be finite")
    if count < 1 or count > 100_000:
        raise InputError(f"--grid = {spec!r}: COUNT = {count}, valid range is [1, 100000]")
    return name, np.linspace(start, stop, count)


def grid_designs(base: np.ndarray, grids: list[tuple[str, np.ndarray]]) -> np.ndarray:
    """Cartesian product of the grids (first grid varies slowest), other variables from ``base``."""
    names = [g[0] for g in grids]
    if len(set(names)) != len(names):
        raise InputError(f"--grid: variable given twice ({', '.join(names)})")
    total = int(np.prod([len(g[1]) for g in grids]))
    if total > 20_000_000:
        raise InputError(f"--grid: {total:,} throws; valid range is up to 20,000,000")
    X = np.repeat(base[None], total, axis=0)
    # the product's order (the first grid slowest) is C order of an "ij" mesh
    for col, vals in zip((V.index(n) for n in names), np.meshgrid(*[g[1] for g in grids], indexing="ij")):
        X[:, col] = vals.ravel()
    return X


def random_designs(n: int, seed: int) -> np.ndarray:
    """``n`` designs uniform in Table 1's GA box, ``n`` in [1, 20,000,000]."""
    if not 1 <= n <= 20_000_000:
        raise InputError(f"--random = {n}: valid range is [1, 20000000]")
    rng = np.random.default_rng(seed)
    return V.GA_LOW + (V.GA_HIGH - V.GA_LOW) * rng.random((n, V.N_VARS))
