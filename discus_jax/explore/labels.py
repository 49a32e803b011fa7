"""Words for the page: each variable and condition by its meaning, its symbol and its Table 1 unit.

A coach reads "release angle γ [deg]", not ``gamma``; the element ids stay the
variables' names (:data:`discus_jax.variables.NAMES`), so a test or a script finds
``#gamma`` while a person reads the words. Units are Table 1's (deg, rev/s, kg m²,
kg, mm) and m, m/s, kg/m³ for the conditions.
"""

from __future__ import annotations

__all__ = ["VARIABLE_WORDS", "CONDITIONS", "OUTPUT_LABELS", "unit_text", "variable_label"]

#: Plain-language name of each of the 14 variables (Table 1 order, :data:`~discus_jax.variables.NAMES`).
VARIABLE_WORDS: dict[str, str] = {
    "gamma": "release angle",
    "chi": "release direction",
    "yaw": "yaw angle",
    "pitch": "pitch angle",
    "roll": "roll angle",
    "p": "wobble rate about x",
    "q": "wobble rate about y",
    "r": "spin rate",
    "i_t": "moment of inertia",
    "mass": "mass",
    "d_fca": "flat centre diameter",
    "r_mr": "rim radius",
    "thk": "thickness",
    "w": "diameter",
}

_UNIT_TEXT = {"kg m^2": "kg m²"}


def unit_text(unit: str) -> str:
    """A Table 1 unit as the page prints it (``kg m^2`` -> ``kg m²``)."""
    return _UNIT_TEXT.get(unit, unit)


def variable_label(var) -> str:
    """``"release angle γ [deg]"`` for a :class:`~discus_jax.variables.Variable`."""
    return f"{VARIABLE_WORDS[var.name]} {var.symbol} [{unit_text(var.unit)}]"


#: The conditions the page sets: element id -> (label, unit, default source, step).
#: ``field`` is the :class:`~discus_jax.variables.Conditions` attribute, ``index`` the component of a 3-vector.
CONDITIONS: tuple[dict, ...] = (
    {"id": "speed", "label": "release speed [m/s]", "field": "speed", "index": None, "step": 0.1},
    {"id": "release_x", "label": "release point X [m]", "field": "release", "index": 0, "step": 0.05},
    {"id": "release_y", "label": "release point Y [m]", "field": "release", "index": 1, "step": 0.05},
    {
        "id": "release_z",
        "label": "release point Z [m] (down: −1.6 is 1.6 m above ground)",
        "field": "release",
        "index": 2,
        "step": 0.05,
    },
    {"id": "wind_x", "label": "wind along the throw X [m/s] (head wind < 0)", "field": "wind", "index": 0, "step": 0.5},
    {"id": "wind_y", "label": "cross wind Y [m/s]", "field": "wind", "index": 1, "step": 0.5},
    {"id": "wind_z", "label": "vertical wind Z [m/s] (down > 0)", "field": "wind", "index": 2, "step": 0.5},
    {"id": "rho", "label": "air density [kg/m³]", "field": "rho", "index": None, "step": 0.005},
)

#: Labels of the outputs and axes, the same words the static figures use.
OUTPUT_LABELS: dict[str, str] = {
    "distance": "distance [m]",
    "f2": "robustness F2 [m]",
    "expected_legal": "expected legal distance [m]",
    "mean_distance": "mean distance of the imperfect throws [m]",
    "foul_fraction": "foul fraction [%]",
    "flight_time": "flight time [s]",
    "max_height": "highest point [m]",
    "release_aoa": "angle of attack at release [deg]",
    "height": "height [m]",
    "x": "along the throw X [m]",
    "y": "across the throw Y [m]",
}
