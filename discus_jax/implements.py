"""World Athletics discus implements: mass, diameter, thickness and moments of inertia.

The seed (and :data:`~discus_jax.variables.SWEET_SPOT`, the package's default design) is
the women's 1 kg discus. :data:`IMPLEMENTS` holds every class of the rules, so that a
command's ``--implement NAME`` sets the equipment variables (I_T, m, D_FCA, R_MR, THK, w)
of a design, its coefficient table and its search ranges.

Sources
-------
Masses, diameters, flat-centre diameters and thicknesses: World Athletics Technical
Rules, TR 32 (Discus Throw), the table of specifications (IAAF Rule 189.2 until 2019),
as reproduced by equipment suppliers, e.g. Kings Track & Field, "Technical
Specifications: Discus" (ktf.com.au):

===========================  =======  ==============  ===============  ==============
class                        mass     rim diameter w  flat centre      thickness over
                             (min)                    diameter D_FCA   the centre THK
===========================  =======  ==============  ===============  ==============
men (senior)                 2.000 kg 219-221 mm      50-57 mm         44-46 mm
U20 men (junior)             1.750 kg 210-212 mm      50-57 mm         41-43 mm
U18 men (youth)              1.500 kg 200-202 mm      50-57 mm         38-40 mm
women, U20 and U18 women     1.000 kg 180-182 mm      50-57 mm         37-39 mm
===========================  =======  ==============  ===============  ==============

The masses are the minimum for competition; manufacturers supply +5 to +25 g over it
(the seed's Table 1 mass range 1.005-1.025 kg is that band for 1 kg). The rim radius
R_MR is "approximately 6 mm" in the rule for every class; its range here is the seed's
(5.85-6.45 mm). U20 and U18 women throw the senior women's 1 kg discus.

Moments of inertia (a model, not a measurement)
-----------------------------------------------
The rules fix no inertia. We take the mass distribution of every class to be
geometrically similar to the seed's sweet-spot discus (the same share of the mass in
the rim, at the same radius relative to w/2), which fixes the normalized radius of
gyration::

    I_T = k m (w/2)^2,    k = I_T / (m (w/2)^2) of the sweet spot = 0.0058 / (1.007 · 0.090755^2) = 0.6993

(a uniform disc has k = 0.5, a thin ring k = 1: the seed's discus is rim-weighted).
The search range of I_T follows the seed's: k from 0.0055 / (1.015 · 0.0905^2) = 0.6616
to 0.0060 / (1.015 · 0.0905^2) = 0.7217 (Table 1's I_T range at its mid mass and size),
at the class's mid mass and diameter. I_L about a diameter is the package's rule,
``0.5 I_T + m THK^2 / 12`` (:func:`~discus_jax.variables.longitudinal_inertia`). Real
discuses differ in rim weight ("low spin" to "high spin" models, roughly 65-90 % of the
mass in the rim), which moves k by about ±0.1: give ``--it`` where it is known.

Aerodynamics
------------
The shipped table (``aero_data/seo2014_model.csv``) models the 1 kg discus; its
interpolant extrapolates badly far outside the 1 kg sizes (CL below -9 at w = 220 mm). For
the other classes :func:`implement_table` gives a single-geometry table at the class's
nominal sizes holding the shipped model's curve of the sweet-spot geometry: the
coefficients are dimensionless and the Reynolds number of a 2 kg discus at 25 m/s
(about 3.7e5) is close to the 1 kg one's (3.1e5), but the table has no geometry effect
within the class and is a similarity assumption, not data. Calibrate it to flights of
the implement (``discus-jax calibrate``) where they exist. The files
``aero_data/implement_<name>.csv`` are :func:`implement_table`'s output (a test checks it).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .variables import GA_HIGH, GA_LOW, SWEET_SPOT, InputError, index

__all__ = [
    "Implement",
    "IMPLEMENTS",
    "ALIASES",
    "K_GYRATION",
    "K_GYRATION_RANGE",
    "implement",
    "implement_table",
    "implement_table_path",
    "write_implement_tables",
]

_EQUIPMENT = ("i_t", "mass", "d_fca", "r_mr", "thk", "w")

#: I_T / (m (w/2)^2) of the seed's sweet spot (module docstring).
K_GYRATION = SWEET_SPOT[index("i_t")] / (SWEET_SPOT[index("mass")] * (SWEET_SPOT[index("w")] * 0.5e-3) ** 2)
_M_MID = 0.5 * (GA_LOW[index("mass")] + GA_HIGH[index("mass")])
_R_MID = 0.25e-3 * (GA_LOW[index("w")] + GA_HIGH[index("w")])
#: The seed's I_T search range as a range of k at its mid mass and size.
K_GYRATION_RANGE = (
    GA_LOW[index("i_t")] / (_M_MID * _R_MID**2),
    GA_HIGH[index("i_t")] / (_M_MID * _R_MID**2),
)


@dataclasses.dataclass(frozen=True)
class Implement:
    """One discus class of the World Athletics rules (module docstring for the sources).

    Attributes:
        name: the ``--implement`` value.
        label: who throws it.
        mass_min: minimum mass for competition [kg].
        w_range, thk_range, d_fca_range: the rule's ranges [mm].
        r_mr_range: the rim radius range [mm] (the seed's; the rule says "approximately 6 mm").
    """

    name: str
    label: str
    mass_min: float
    w_range: tuple[float, float]
    thk_range: tuple[float, float]
    d_fca_range: tuple[float, float] = (50.0, 57.0)
    r_mr_range: tuple[float, float] = (5.85, 6.45)

    @property
    def is_default(self) -> bool:
        """The seed's 1 kg discus (the package's default design and table)."""
        return self.mass_min == 1.0

    def equipment(self) -> dict[str, float]:
        """Nominal equipment variables (Table 1 units). The women's class gives the sweet spot's
        (Table 2); the others: 7 g over the minimum mass (as the sweet spot's 1.007 kg), the rule's
        mid diameter and thickness, the sweet spot's D_FCA and R_MR, and ``I_T = k m (w/2)^2``."""
        if self.is_default:
            return {n: float(SWEET_SPOT[index(n)]) for n in _EQUIPMENT}
        mass = self.mass_min + 0.007
        w = 0.5 * sum(self.w_range)
        return {
            "i_t": round(float(K_GYRATION * mass * (0.5e-3 * w) ** 2), 7),
            "mass": mass,
            "d_fca": float(SWEET_SPOT[index("d_fca")]),
            "r_mr": float(SWEET_SPOT[index("r_mr")]),
            "thk": 0.5 * sum(self.thk_range),
            "w": w,
        }

    def design(self, x=None) -> np.ndarray:
        """``x`` (default the sweet spot; Table 1 units) with this class's equipment."""
        x = np.array(SWEET_SPOT if x is None else x, dtype=float)
        for n, v in self.equipment().items():
            x[index(n)] = v
        return x

    def ga_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Search ranges ``(low, high): float[14]`` each: the seed's for the release variables; for
        the equipment the rule's (mass: the +5..+25 g supply band), I_T from :data:`K_GYRATION_RANGE`
        at the class's mid mass and diameter. The women's class gives Table 1's box."""
        if self.is_default:
            return GA_LOW.copy(), GA_HIGH.copy()
        lo, hi = GA_LOW.copy(), GA_HIGH.copy()
        m_lo, m_hi = self.mass_min + 0.005, self.mass_min + 0.025
        r2 = (0.25e-3 * sum(self.w_range)) ** 2
        m_mid = 0.5 * (m_lo + m_hi)
        for name, (a, b) in {
            "mass": (m_lo, m_hi),
            "i_t": (K_GYRATION_RANGE[0] * m_mid * r2, K_GYRATION_RANGE[1] * m_mid * r2),
            "d_fca": self.d_fca_range,
            "r_mr": self.r_mr_range,
            "thk": self.thk_range,
            "w": self.w_range,
        }.items():
            lo[index(name)], hi[index(name)] = float(a), float(b)
        return lo, hi


#: The World Athletics discus classes by name (men, u20-men, u18-men, women: mass, diameter and thickness
#: ranges of the rules; :data:`ALIASES` for the other names).
IMPLEMENTS: dict[str, Implement] = {
    imp.name: imp
    for imp in (
        Implement(
            "women", "women's 1 kg discus (also U20 and U18 women; the seed's)", 1.0, (180.0, 182.0), (37.0, 39.0)
        ),
        Implement("men", "men's 2 kg discus (senior men)", 2.0, (219.0, 221.0), (44.0, 46.0)),
        Implement("u20-men", "junior (U20) men's 1.75 kg discus", 1.75, (210.0, 212.0), (41.0, 43.0)),
        Implement("u18-men", "youth (U18) men's 1.5 kg discus", 1.5, (200.0, 202.0), (38.0, 40.0)),
    )
}

#: Other names of a class: U20 and U18 women throw the women's 1 kg discus.
ALIASES = {"u20-women": "women", "u18-women": "women", "junior-men": "u20-men", "youth-men": "u18-men"}


def implement(name: str) -> Implement:
    """The class ``name`` (a key of :data:`IMPLEMENTS` or :data:`ALIASES`); :class:`InputError` otherwise."""
    key = ALIASES.get(name, name)
    if key not in IMPLEMENTS:
        valid = ", ".join([*IMPLEMENTS, *ALIASES])
        raise InputError(f"--implement = {name!r}: valid values are {valid}")
    return IMPLEMENTS[key]


def implement_table(imp: Implement):
    """The coefficient table of ``imp`` (module docstring): the shipped table for the women's class,
    else the shipped model's sweet-spot curve as a single geometry at the class's nominal sizes."""
    from . import aero
    from .variables import to_si

    model = aero.default_model()
    if imp.is_default:
        return model.table
    import jax.numpy as jnp

    curve = aero.prepare(model, to_si(jnp.asarray(SWEET_SPOT, jnp.float64)))
    eq = imp.equipment()
    geometry = np.array([[eq["d_fca"], eq["r_mr"], eq["thk"], eq["w"]]])
    coeffs = np.round(np.asarray(curve.rising, dtype=float), 6)[None]
    coeffs[:, 0, 1:] = 0.0  # CL, CM vanish at AoA 0 (the symmetric table's odd extension)
    return aero.table_from_curves(
        geometry, model.table.aoa_deg, coeffs, source=f"{imp.name}: similarity to the 1 kg sweet spot"
    )


def implement_table_path(imp: Implement) -> Path:
    """The shipped file of :func:`implement_table` (the shipped default table for the women's class)."""
    from .aero import DEFAULT_TABLE

    if imp.is_default:
        return DEFAULT_TABLE
    return DEFAULT_TABLE.with_name(f"implement_{imp.name}.csv")


def write_implement_tables(folder: Path | None = None) -> list[Path]:
    """Write ``implement_<name>.csv`` for every class but the default into ``folder`` (default: beside
    the shipped table). ``python -m discus_jax.implements`` runs it."""
    from .aero import save_table

    out = []
    for imp in IMPLEMENTS.values():
        if imp.is_default:
            continue
        path = implement_table_path(imp) if folder is None else Path(folder) / implement_table_path(imp).name
        save_table(implement_table(imp), path)
        out.append(path)
    return out


if __name__ == "__main__":  # pragma: no cover
    for p in write_implement_tables():
        print(p)
    for imp in IMPLEMENTS.values():
        eq = imp.equipment()
        print(f"{imp.name:8s} " + ", ".join(f"{k} {v:g}" for k, v in eq.items()), f"k {K_GYRATION:.4f}")
    assert math.isclose(IMPLEMENTS["women"].equipment()["i_t"], 0.0058)
