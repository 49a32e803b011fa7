"""The value types of the command line's flags (argparse ``type=``) and the one translation of a
library ``ValueError`` into the :class:`~discus_jax.variables.InputError` that names the flag."""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path

from ..variables import InputError

__all__ = ["MAX_SEED", "number", "whole", "seed", "path", "step", "number_or_derived", "library_error", "fmt"]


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


#: The largest seed: JAX's keys, NumPy's generators and scipy's Sobol' scrambling all take [0, 2^32 - 1].
MAX_SEED = 2**32 - 1


def seed(s: str) -> int:
    """A random seed: a whole number in [0, 2^32 - 1] (numpy, scipy's Sobol' and JAX keys all take it)."""
    v = whole(s)
    if not 0 <= v <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{s!r}: a seed is a whole number in [0, {MAX_SEED}]")
    return v


def path(s: str) -> Path:
    """A file or folder flag: a non-empty path (argparse's ``Path("")`` would be the current folder)."""
    if not s.strip():
        raise argparse.ArgumentTypeError("an empty path; give a file or folder name")
    return Path(s)


def step(s: str):
    """``--dt``: a step [s] or ``auto``."""
    return "auto" if s.strip().lower() == "auto" else number(s)


def number_or_derived(s: str) -> float:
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


def fmt(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)
