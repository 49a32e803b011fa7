"""Aerodynamic calibration: corrections of CD, CL, CM identified from observed throws.

The seed, FrisPy and shotshaper take a disc's coefficients as given; here they are
corrected to measured flights by least squares through the differentiable simulator:

* :mod:`.data`: ``THROWS.csv`` and ``TRACK.csv`` (formats, checks naming file, line, column);
* :mod:`.correction`: the unknowns, smooth B-spline corrections over the AoA the flights
  visit, with a Gaussian prior pulling toward the base table;
* :mod:`.fit`: predictions of landing points and tracked positions, Levenberg-Marquardt
  (optimistix) with forward-mode Jacobians, the Gauss-Newton / Laplace posterior;
* :mod:`.api`: :func:`calibrate`, held-out error by a hold-out set or K folds;
* :mod:`.report`: ``calibration.json``, ``calibration.png`` and the summary.

``discus-jax calibrate`` (:mod:`discus_jax.cli.calibrate`) writes them with the calibrated
table (``calibrated_table.csv``, the ``--aero-table`` format). docs/calibrate.md has the
method, the formats and the validation studies.
"""

from .api import Calibration, Settings, calibrate, split
from .correction import COEFFICIENTS, Correction, bspline_basis, corrected_table, fine_table
from .data import (
    THROW_DESIGN_COLUMNS,
    THROW_OPTIONAL,
    THROW_REQUIRED,
    TRACK_COLUMNS,
    Throws,
    Track,
    read_throws,
    read_track,
)
from .fit import Observations, Problem, predict
from .report import errors, plot, summary, to_json

__all__ = [
    "COEFFICIENTS",
    "Calibration",
    "Correction",
    "Observations",
    "Problem",
    "Settings",
    "THROW_DESIGN_COLUMNS",
    "THROW_OPTIONAL",
    "THROW_REQUIRED",
    "TRACK_COLUMNS",
    "Throws",
    "Track",
    "bspline_basis",
    "calibrate",
    "corrected_table",
    "errors",
    "fine_table",
    "plot",
    "predict",
    "read_throws",
    "read_track",
    "split",
    "summary",
    "to_json",
]
