"""A cambered, disc-golf-like coefficient table over AoA -90..90 for the tests (no fore-aft or
top/bottom symmetry: CL and CM are not zero at AoA 0), and a driver's release.

The curves are smooth formulas of the shape of published disc-golf CFD tables (lift at zero
AoA, a nose-down moment there, stall near 30-40 degrees), not data.
"""

import numpy as np

import discus_jax as dj
from discus_jax import aero

#: mass [kg], I_T and I_L [kg m^2], diameter [mm] of a 175 g driver
MASS, I_T, I_L, W_MM = 0.175, 1.31e-3, 6.6e-4, 211.0


def cambered_curves(aoa_deg):
    """``float[A, 3]`` (CD, CL, CM) at ``aoa_deg`` (signed, degrees)."""
    a = np.radians(np.asarray(aoa_deg, dtype=float))
    stall = 1.0 / (1.0 + np.exp((np.abs(a) - np.radians(35.0)) / np.radians(4.0)))
    cd = 0.06 + 1.1 * np.sin(a) ** 2 + 0.02 * np.sin(a)
    cl = (0.12 * np.cos(a) ** 2 + 2.6 * np.sin(a) * np.cos(a)) * (0.45 + 0.55 * stall)
    cm = -0.02 * np.cos(a) ** 2 + 0.30 * np.sin(a) * np.cos(a) * (0.5 + 0.5 * stall)
    return np.stack([cd, cl, cm], axis=-1)


def cambered_table(step_deg: float = 5.0, w_mm: float = W_MM):
    """A single-geometry signed table on a uniform grid of ``step_deg``."""
    grid = np.arange(-90.0, 90.0 + 1e-9, step_deg)
    return aero.table_from_curves([[50.0, 6.0, 20.0, w_mm]], grid, cambered_curves(grid)[None], source="cambered")


def cambered_model(step_deg: float = 5.0):
    return aero.AeroModel(table=cambered_table(step_deg)).check()


def driver_design(**overrides) -> np.ndarray:
    """A backhand drive: 22 rev/s, 10 deg up, the disc pitched 12 deg, rolled 15 deg."""
    x = dj.design(
        gamma=10.0, chi=0.0, yaw=0.0, pitch=12.0, roll=15.0, p=0.0, q=0.0, r=22.0,
        i_t=I_T, mass=MASS, d_fca=50.0, r_mr=6.0, thk=20.0, w=W_MM,
    )  # fmt: skip
    for k, v in overrides.items():
        x[dj.variables.index(k)] = float(v)
    return x


def driver_conditions(**kw) -> dj.Conditions:
    return dj.Conditions(**{"speed": 24.0, "release": (0.0, 0.0, -1.5), "i_l": I_L, **kw})
