"""Interpolants by name: the one mapping from the CLI's ``--interp`` names to objects.

================  =====================================================================
``rbf``           :class:`Blended` (``RBF()``, ``LinearAoA()``): the default
``spline``        :class:`Blended` (``RBF()``, ``NaturalSplineAoA()``): C2 in the AoA
``shepard``       :class:`Blended` (``Shepard()``, ``LinearAoA()``); ``smooth`` is its older name
``seo2014``       :class:`Seo2014`: eq (16) of the seed
================  =====================================================================
"""

from __future__ import annotations

from types import MappingProxyType

from ..variables import InputError
from .blend import Blended
from .eq16 import Seo2014
from .linear import LinearAoA
from .rbf import RBF
from .shepard import Shepard
from .spline import NaturalSplineAoA

__all__ = ["DEFAULT_INTERPOLANT", "INTERPOLANTS", "interpolant", "interpolant_name"]

#: The default interpolant: polyharmonic RBF across geometries, linear in the AoA.
DEFAULT_INTERPOLANT = Blended(RBF(), LinearAoA())

#: The interpolants by the names the command line (``--interp``) and ``run.json`` use.
INTERPOLANTS = MappingProxyType(
    {
        "rbf": DEFAULT_INTERPOLANT,
        "spline": Blended(RBF(), NaturalSplineAoA()),
        "shepard": Blended(Shepard(), LinearAoA()),
        "smooth": Blended(Shepard(), LinearAoA()),
        "seo2014": Seo2014(),
    }
)


def interpolant(spec):
    """An interpolant object from ``spec``: an object (returned as is), a name of
    :data:`INTERPOLANTS`, or None (the default). Raises :class:`InputError` for an unknown name."""
    if spec is None:
        return DEFAULT_INTERPOLANT
    if isinstance(spec, str):
        try:
            return INTERPOLANTS[spec]
        except KeyError:
            raise InputError(
                f"interpolation method = {spec!r}: valid values are {', '.join(map(repr, INTERPOLANTS))}"
            ) from None
    return spec


def interpolant_name(interp) -> str:
    """The first name of :data:`INTERPOLANTS` for ``interp``, else its ``repr``."""
    for name, obj in INTERPOLANTS.items():
        if obj == interp:
            return name
    return repr(interp)
