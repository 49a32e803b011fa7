"""Aerodynamic coefficients CD, CL, CM: tables, interpolants and forces.

* :mod:`.table`: the CSV format, :class:`AeroTable`, :func:`load_table` (validation).
* :mod:`.model`: :class:`AeroModel`, :func:`default_model`, :func:`prepare`,
  :func:`coefficients`, :func:`forces_moments`.
* Interpolants, one object per module: :class:`Blended` (a cross-geometry blend,
  :class:`RBF` (default) or :class:`Shepard`, then an AoA lookup, :class:`LinearAoA`
  (default) or :class:`NaturalSplineAoA`) and :class:`Seo2014` (eq 16 of the seed).
  :data:`INTERPOLANTS` names them for the command line.
"""

from .blend import Blended
from .curve import Curve
from .eq16 import Seo2014
from .linear import LinearAoA
from .model import AeroModel, aero_forces_moments, coefficients, default_model, forces_moments, prepare
from .protocols import AoALookup, GeometryBlend, Interpolant
from .rbf import RBF, Cubic, ThinPlate
from .registry import DEFAULT_INTERPOLANT, INTERPOLANTS, interpolant, interpolant_name
from .shepard import Shepard
from .sizes import normalized_sizes
from .spline import NaturalSplineAoA, natural_spline_matrix
from .table import (
    COLUMNS,
    DEFAULT_FALLING_TABLE,
    DEFAULT_TABLE,
    ZERO_AOA_TOL,
    AeroTable,
    TableWarning,
    load_table,
    save_table,
    table_from_curves,
)

#: Interpolation names accepted by :func:`default_model` and the CLI (keys of :data:`INTERPOLANTS`).
METHODS = tuple(INTERPOLANTS)

__all__ = [
    "COLUMNS",
    "METHODS",
    "ZERO_AOA_TOL",
    "AeroTable",
    "TableWarning",
    "DEFAULT_TABLE",
    "DEFAULT_FALLING_TABLE",
    "load_table",
    "save_table",
    "table_from_curves",
    "AeroModel",
    "Curve",
    "default_model",
    "prepare",
    "coefficients",
    "aero_forces_moments",
    "forces_moments",
    "Interpolant",
    "GeometryBlend",
    "AoALookup",
    "Blended",
    "RBF",
    "Cubic",
    "ThinPlate",
    "Shepard",
    "LinearAoA",
    "NaturalSplineAoA",
    "natural_spline_matrix",
    "Seo2014",
    "DEFAULT_INTERPOLANT",
    "INTERPOLANTS",
    "interpolant",
    "interpolant_name",
    "normalized_sizes",
]
