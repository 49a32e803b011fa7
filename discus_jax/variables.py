"""The 14 design variables of Seo & Takaoka (2014), Table 1, and the fixed conditions.

This module is the *one* definition of the variables: their order, symbols, units,
GA (search) ranges, MC (perturbation) half-widths and the factor that converts the
user's unit (Table 1: degrees, rev/s, kg m^2, kg, mm) into SI (rad, rad/s, kg m^2,
kg, m). Every other module, the CLI and the reports read it from here.

A design is a flat vector ``x: float[14]`` in **Table 1 units** at the user's
edges; :func:`to_si` gives the SI vector the flight model consumes.

Naming of the Euler angles
--------------------------
Table 1 labels the third row "Roll angle Ψ" and the fifth "Yaw angle Φ", contrary
to section 2.2, which defines Ψ as the yaw about Z_0, Θ the pitch about y_1 and
Φ the roll about x_b (the Stevens & Lewis 3-2-1 sequence used in eqs 1-4). We
follow section 2.2: row 3 is the *yaw* Ψ and row 5 the *roll* Φ. Table 2's sweet
spot then reads yaw 1.78°, pitch 34.30°, roll 36.29°.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

__all__ = [
    "Variable",
    "VARIABLES",
    "NAMES",
    "N_VARS",
    "GA_LOW",
    "GA_HIGH",
    "MC_HALF_WIDTH",
    "SI_SCALE",
    "SWEET_SPOT",
    "Conditions",
    "InputError",
    "WIND_PROFILES",
    "to_si",
    "from_si",
    "design",
    "as_dict",
    "validate_design",
    "index",
]


class InputError(ValueError):
    """A user input is outside its valid range. The message names the field, the value and the range."""


class Variable(NamedTuple):
    """One row of Table 1.

    Attributes:
        name: identifier used in code, CSV columns and JSON (``gamma``, ``chi``...).
        symbol: the seed paper's symbol.
        flag: the CLI flag (``--gamma``).
        unit: the user's unit (Table 1).
        description: plain-language meaning.
        ga_low, ga_high: "Ranges for GA" (the search box of the optimizer).
        mc_half_width: "Ranges for MC": perturbations are uniform in ±mc_half_width.
        si_scale: multiply a value in ``unit`` by this to obtain SI.
    """

    name: str
    symbol: str
    flag: str
    unit: str
    description: str
    ga_low: float
    ga_high: float
    mc_half_width: float
    si_scale: float


_DEG = math.pi / 180.0
_REV = 2.0 * math.pi
_MM = 1e-3

#: Table 1, in its row order (rows 3 and 5 named after section 2.2, see module docstring).
VARIABLES: tuple[Variable, ...] = (
    Variable("gamma", "γ", "--gamma", "deg", "flight path angle (release elevation)", 15.0, 60.0, 5.0, _DEG),
    Variable("chi", "χ", "--chi", "deg", "azimuth angle of the release velocity", -30.0, 30.0, 5.0, _DEG),
    Variable("yaw", "Ψ", "--yaw", "deg", "yaw angle about Z (Table 1 row 3, 'roll' there)", -45.0, 45.0, 5.0, _DEG),
    Variable("pitch", "Θ", "--pitch", "deg", "pitch angle about y_1", -60.0, 60.0, 5.0, _DEG),
    Variable("roll", "Φ", "--roll", "deg", "roll angle about x_b (Table 1 row 5, 'yaw' there)", -45.0, 45.0, 5.0, _DEG),
    Variable("p", "P", "--p", "rev/s", "angular rate about x_b", -3.0, 3.0, 0.1, _REV),
    Variable("q", "Q", "--q", "rev/s", "angular rate about y_b", -3.0, 3.0, 0.1, _REV),
    Variable("r", "R", "--r", "rev/s", "spin rate about the symmetry axis z_b", 0.0, 7.0, 0.1, _REV),
    Variable(
        "i_t",
        "I_T",
        "--it",
        "kg m^2",
        "moment of inertia about the symmetry (transverse) axis",
        0.0055,
        0.006,
        0.0001,
        1.0,
    ),
    Variable("mass", "m", "--mass", "kg", "mass of the discus", 1.005, 1.025, 0.005, 1.0),
    Variable("d_fca", "D_FCA", "--dfca", "mm", "diameter of the flat centre area", 50.0, 57.0, 0.1, _MM),
    Variable("r_mr", "R_MR", "--rmr", "mm", "radius of the metal rim", 5.85, 6.45, 0.1, _MM),
    Variable("thk", "THK", "--thk", "mm", "thickness", 37.0, 39.0, 0.1, _MM),
    Variable("w", "w", "--w", "mm", "width (diameter)", 180.0, 182.0, 0.1, _MM),
)

#: The number of design variables (Table 1).
N_VARS = len(VARIABLES)
#: The 14 variables' names, in the order of every design vector.
NAMES: tuple[str, ...] = tuple(v.name for v in VARIABLES)
#: Lower bounds of the GA search box (Table 1 units).
GA_LOW = np.array([v.ga_low for v in VARIABLES])
#: Upper bounds of the GA search box (Table 1 units).
GA_HIGH = np.array([v.ga_high for v in VARIABLES])
#: Table 1's "Ranges for MC": the half-widths of a thrower's errors (Table 1 units).
MC_HALF_WIDTH = np.array([v.mc_half_width for v in VARIABLES])
SI_SCALE = np.array([v.si_scale for v in VARIABLES])

#: Table 2 of the seed: the sweet-spot solution (F1 = -78.82 m, F2 = 0.72 m), Table 1 units.
SWEET_SPOT = np.array([37.70, 11.07, 1.78, 34.30, 36.29, 0.024, 0.018, 6.22, 0.0058, 1.007, 55.09, 6.31, 38.01, 181.51])


def index(name: str) -> int:
    """Position of variable ``name`` in the design vector; its flag's spelling (``it``, ``dfca``, ``rmr``) also works."""
    for i, var in enumerate(VARIABLES):
        if name in (var.name, var.flag[2:]):
            return i
    raise KeyError(f"unknown design variable {name!r}; known: {', '.join(NAMES)}")


def to_si(x):
    """Table 1 units -> SI. ``x: float[..., 14]`` -> ``float[..., 14]`` (rad, rad/s, kg m^2, kg, m)."""
    return x * jnp.asarray(SI_SCALE, dtype=jnp.result_type(x))


def from_si(x_si):
    """SI -> Table 1 units (inverse of :func:`to_si`)."""
    return x_si / jnp.asarray(SI_SCALE, dtype=jnp.result_type(x_si))


def design(**overrides: float) -> np.ndarray:
    """The sweet spot of Table 2 with some variables replaced, e.g. ``design(gamma=35, r=7)``."""
    x = SWEET_SPOT.copy()
    for k, v in overrides.items():
        x[index(k)] = float(v)
    return x


def as_dict(x) -> dict[str, float]:
    """Design vector (Table 1 units) -> ``{name: value}``."""
    x = np.asarray(x, dtype=float)
    return {n: float(v) for n, v in zip(NAMES, x)}


# Physical validity (not the GA box: a left-handed throw with R < 0 is a valid throw).
# The rates are bounded by what a human can impart, with a wide margin, and by what the
# integrator's step resolves: Table 1's GA box has |P|, |Q| <= 3 and 0 <= R <= 7 rev/s
# (world-class discus throws spin at 6-7 rev/s, a disc-golf driver at about 22 rev/s);
# beyond 10 rev/s of wobble or 30 rev/s of spin a disc is no longer thrown by hand, and
# the per-throw step rule is checked against the reference up to 30 rev/s
# (tests/test_spin.py).
_PHYSICAL: dict[str, tuple[float, float, bool, bool]] = {
    # name: (low, high, low_open, high_open)
    "gamma": (-90.0, 90.0, True, True),
    "p": (-10.0, 10.0, False, False),
    "q": (-10.0, 10.0, False, False),
    "r": (-30.0, 30.0, False, False),
    "i_t": (0.0, math.inf, True, True),
    "mass": (0.0, math.inf, True, True),
    "d_fca": (0.0, math.inf, True, True),
    "r_mr": (0.0, math.inf, True, True),
    "thk": (0.0, math.inf, True, True),
    "w": (0.0, math.inf, True, True),
}


def _range_text(lo, hi, lo_open, hi_open):
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def validate_design(x, *, flags: bool = False) -> np.ndarray:
    """Check that a design vector (Table 1 units) describes a physical throw.

    Raises :class:`InputError` naming the variable (or its CLI flag when ``flags``),
    the value and the valid range. Returns the design as a float64 numpy array.
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (N_VARS,):
        raise InputError(f"a design has {N_VARS} variables ({', '.join(NAMES)}); got shape {x.shape}")
    for i, var in enumerate(VARIABLES):  # every design at once; the first bad value is named
        vals = np.atleast_1d(x[..., i]).ravel()
        bad = ~np.isfinite(vals)
        if var.name in _PHYSICAL:
            lo, hi, lo_open, hi_open = _PHYSICAL[var.name]
            with np.errstate(invalid="ignore"):
                bad |= (vals <= lo if lo_open else vals < lo) | (vals >= hi if hi_open else vals > hi)
        if not bad.any():
            continue
        label, val = (var.flag if flags else var.name), vals[int(np.argmax(bad))]
        if not np.isfinite(val):
            raise InputError(f"{label} = {val}: must be a finite number ({var.unit})")
        lo, hi, lo_open, hi_open = _PHYSICAL[var.name]
        raise InputError(
            f"{label} = {val:g} {var.unit}: valid range is {_range_text(lo, hi, lo_open, hi_open)} {var.unit}"
        )
    _check_geometry(x, flags)
    return x


def _check_geometry(x, flags: bool) -> None:
    """The sizes must make a discus (each over every design, the first offender named): the flat
    centre and the two rims inside the diameter (``D_FCA + 2 R_MR < w``), the rim inside the
    thickness (``2 R_MR <= THK``), and a disc thinner than it is wide (``THK < w``)."""
    col = {n: np.atleast_1d(x[..., index(n)]).ravel() for n in ("d_fca", "r_mr", "thk", "w")}
    lab = {n: (VARIABLES[index(n)].flag if flags else n) for n in col}
    d, r, t, w = col["d_fca"], col["r_mr"], col["thk"], col["w"]
    rules = (
        (d + 2 * r < w, "the flat centre and the rims (D_FCA + 2 R_MR = {s:g} mm) must fit inside the diameter "
         "(valid: D_FCA + 2 R_MR < w)", ("d_fca", "r_mr", "w"), d + 2 * r),
        (2 * r <= t, "the rim (2 R_MR = {s:g} mm) must fit inside the thickness (valid: 2 R_MR <= THK)",
         ("r_mr", "thk"), 2 * r),
        (t < w, "a discus is thinner than it is wide (valid: THK < w)", ("thk", "w"), t),
    )  # fmt: skip
    for ok, why, names, size in rules:
        if not ok.all():
            k = int(np.argmin(ok))
            given = ", ".join(f"{lab[n]} = {col[n][k]:g} mm" for n in names)
            raise InputError(f"{given}: {why.format(s=size[k])}")


@dataclasses.dataclass(frozen=True)
class Conditions:
    """Fixed conditions of a throw (SI units), a pytree of scalars/3-vectors.

    Defaults are the seed's section 4.2: release speed 26 m/s at (1.0, 1.0, -1.6) m
    (Z_E points down, so -1.6 m is 1.6 m above ground), the 34.92° landing sector
    (eqs 19-20), sea-level air, standard gravity, no wind.

    The wind profile (``wind_profile``): ``"constant"`` (default) blows ``wind`` at every
    height; ``"log"``, the neutral atmospheric surface layer, blows ``wind`` at height
    ``wind_height`` H above ground and at height ``h = -Z_E`` ::

        u(h) = wind · ln(h / z0) / ln(H / z0),      h clamped to >= z0 (no wind below z0)

    with the aerodynamic roughness length z0 (``roughness``: 0.0002 m open water,
    0.03 m short grass, 0.1 m long grass / crops, 0.5-1 m suburbs and woods).

    Attributes:
        speed: release speed |V| [m/s].
        release: release point (X_E, Y_E, Z_E) [m], Z_E < 0 above ground.
        rho: air density [kg/m^3].
        g: gravitational acceleration [m/s^2].
        wind: constant wind velocity in the inertial frame (X_E, Y_E, Z_E) [m/s];
            forces use the air-relative velocity. A head wind is negative X.
        sector_deg: landing-sector opening angle [deg] (eq 20).
        i_l: moment of inertia about a diameter [kg m^2]; NaN (default) derives it
            from the design as ``I_L = 0.5 I_T + m THK^2 / 12`` (see :func:`longitudinal_inertia`).
        wind_profile: ``"constant"`` (default) or ``"log"`` (static; see above).
        wind_height: H, the height above ground at which ``wind`` blows with the log profile [m].
        roughness: z0, the roughness length of the log profile [m].
    """

    speed: float = 26.0
    release: tuple[float, float, float] = (1.0, 1.0, -1.6)
    rho: float = 1.225
    g: float = 9.80665
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sector_deg: float = 34.92
    i_l: float = float("nan")
    wind_profile: str = "constant"
    wind_height: float = 10.0
    roughness: float = 0.03

    def validate(self, *, flags: bool = False) -> Conditions:
        """Raise :class:`InputError` for a condition outside the physical envelope; return self.

        The envelope (each bound a wide margin around what a throw on Earth can meet, and
        within what the table, one flow regime, and the step rule are made for):

        * ``speed`` (0, 40] m/s: world-class release speeds are 24-26 m/s;
        * ``rho`` (0, 2] kg/m^3: sea-level air is 1.225, the densest natural air ~1.5;
        * ``g`` (0.5, 30] m/s^2: Earth's is 9.78-9.83 (the Moon 1.62, Jupiter 24.8);
        * ``wind`` |wind| <= 30 m/s: a storm; competitions are held in < 5 m/s;
        * ``release`` |X|, |Y| <= 10 m (the circle is 2.5 m across) and -3 <= Z < 0 m
          (released by hand above ground, Z_E down);
        * ``sector_deg`` (0, 180) deg; ``i_l`` > 0 or NaN;
        * ``wind_profile`` one of :data:`WIND_PROFILES`; ``wind_height`` (0, 100] m (the
          standard anemometer height is 10 m); ``roughness`` (0, 2] m and below ``wind_height``.

        With ``flags`` the message names the CLI flag (``--speed``) instead of the field.
        """

        def lab(name):
            return _CONDITION_FLAGS[name] if flags else name

        checks = [
            ("speed", self.speed, "m/s", lambda v: 0 < v <= 40, "(0, 40]"),
            ("rho", self.rho, "kg/m^3", lambda v: 0 < v <= 2, "(0, 2]"),
            ("g", self.g, "m/s^2", lambda v: 0.5 < v <= 30, "(0.5, 30]"),
            ("sector_deg", self.sector_deg, "deg", lambda v: 0 < v < 180, "(0, 180)"),
        ]
        for name, val, unit, ok, rng in checks:
            val = float(val)
            if not np.isfinite(val) or not ok(val):
                raise InputError(f"{lab(name)} = {val:g} {unit}: valid range is {rng} {unit}")
        rel = np.asarray(self.release, dtype=float)
        if rel.shape != (3,) or not np.all(np.isfinite(rel)):
            raise InputError(f"{lab('release')} = {tuple(rel.tolist())}: must be three finite numbers X Y Z in m")
        if not (-3 <= rel[2] < 0):
            raise InputError(
                f"{lab('release')} Z = {rel[2]:g} m: the release point must be above ground, by hand; valid range is "
                "[-3, 0) m (Z_E points down)"
            )
        for i, axis in ((0, "X"), (1, "Y")):
            if abs(rel[i]) > 10:
                raise InputError(f"{lab('release')} {axis} = {rel[i]:g} m: valid range is [-10, 10] m")
        wind = np.asarray(self.wind, dtype=float)
        if wind.shape != (3,) or not np.all(np.isfinite(wind)):
            raise InputError(f"{lab('wind')} = {tuple(wind.tolist())}: must be three finite numbers VX VY VZ in m/s")
        if float(np.linalg.norm(wind)) > 30:
            raise InputError(
                f"{lab('wind')} = {tuple(wind.tolist())}: |wind| = {float(np.linalg.norm(wind)):g} m/s, valid range is [0, 30] m/s"
            )
        il = float(self.i_l)
        if not np.isnan(il) and not (np.isfinite(il) and il > 0):
            raise InputError(f"{lab('i_l')} = {il:g} kg m^2: valid range is (0, inf) kg m^2 (or NaN to derive it)")
        if self.wind_profile not in WIND_PROFILES:
            raise InputError(
                f"{lab('wind_profile')} = {self.wind_profile!r}: valid values are {', '.join(map(repr, WIND_PROFILES))}"
            )
        hh, z0 = float(self.wind_height), float(self.roughness)
        if not (np.isfinite(hh) and 0 < hh <= 100):
            raise InputError(f"{lab('wind_height')} = {hh:g} m: valid range is (0, 100] m")
        if not (np.isfinite(z0) and 0 < z0 <= 2 and z0 < hh):
            raise InputError(
                f"{lab('roughness')} = {z0:g} m: valid range is (0, 2] m and below {lab('wind_height')} = {hh:g} m"
            )
        return self


#: ``Conditions.wind_profile`` values: the wind at every height, or the logarithmic surface layer.
WIND_PROFILES = ("constant", "log")

_CONDITION_FLAGS = {
    "speed": "--speed",
    "release": "--release",
    "rho": "--rho",
    "g": "--g",
    "wind": "--wind",
    "sector_deg": "--sector",
    "i_l": "--il",
    "wind_profile": "--wind-profile",
    "wind_height": "--wind-height",
    "roughness": "--roughness",
}


def _conditions_flatten(c: Conditions):
    leaves = (c.speed, c.release, c.rho, c.g, c.wind, c.sector_deg, c.i_l, c.wind_height, c.roughness)
    return leaves, c.wind_profile


def _conditions_unflatten(profile, leaves):
    speed, release, rho, g, wind, sector_deg, i_l, wind_height, roughness = leaves
    return Conditions(speed, release, rho, g, wind, sector_deg, i_l, profile, wind_height, roughness)


import jax  # noqa: E402  (registration only)

jax.tree_util.register_pytree_node(Conditions, _conditions_flatten, _conditions_unflatten)


def longitudinal_inertia(x_si, conditions: Conditions):
    """I_L [kg m^2] about a diameter.

    The seed derives I_L linearly from I_T through unpublished CAD data (section 4.2).
    Our documented default is the thin-disc perpendicular-axis relation plus the
    thickness term of a cylinder: ``I_L = 0.5 I_T + m THK^2 / 12``. A finite
    ``conditions.i_l`` overrides it.
    """
    i_t = x_si[..., index("i_t")]
    m = x_si[..., index("mass")]
    thk = x_si[..., index("thk")]
    derived = 0.5 * i_t + m * thk**2 / 12.0
    il = jnp.asarray(conditions.i_l, dtype=derived.dtype)
    return jnp.where(jnp.isnan(il), derived, il)


__all__.append("longitudinal_inertia")
