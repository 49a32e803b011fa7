"""Coefficient tables that are not the shipped one, for checks of the step rule and the kernels.

Built from ``generate_default.py`` (the shipped table's generator, beside this file) with some
of its constants changed, written to CSV and loaded with :func:`discus_jax.aero.load_table`;
:func:`reference_distances` flies releases through them with the accurate reference (cached).
Importable as ``discus_jax.aero_data.variants`` by the tests and the studies alike.
"""

import hashlib
import importlib.util
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

#: name -> (generator constants to change, AoA grid step [deg], geometries ("all" or "sweet"), hysteresis)
VARIANTS = {
    "sharp-stall": ({"DELTA": 1.0, "CL_SEP_AMP": 0.45}, 1.0, "all", False),
    "soft-stall": ({"DELTA": 20.0}, 5.0, "all", False),
    "low-cl-slope": ({"CL_REF_25": 0.45, "CM_REF_25": 0.12}, 5.0, "all", False),
    "single-sharp": ({"DELTA": 1.0, "CL_SEP_AMP": 0.45, "CM_REF_25": 0.25}, 1.0, "sweet", False),
    "hysteresis": ({}, 5.0, "all", True),
}


def _generator():
    spec = importlib.util.spec_from_file_location("generate_default_copy", HERE / "generate_default.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def write_variant(name: str, folder: Path) -> tuple[Path, Path | None]:
    """Write the rising (and, with hysteresis, falling) table of ``VARIANTS[name]`` into ``folder``."""
    consts, step, geoms, hyst = VARIANTS[name]
    gen = _generator()
    for k, v in consts.items():
        setattr(gen, k, v)
    aoa = np.arange(0.0, 90.0 + 1e-9, step)
    g_list = gen.geometries() if geoms == "all" else np.array([gen.SWEET])
    rising, falling = [], []
    for g in g_list:
        r, f = gen.branches(g, aoa)
        for i, a in enumerate(aoa):
            rising.append((g, a, r[i]))
            falling.append((g, a, f[i]))
    folder.mkdir(parents=True, exist_ok=True)
    p_r = folder / f"{name}.csv"
    gen.write_csv(p_r, rising)
    p_f = None
    if hyst:
        p_f = folder / f"{name}_falling.csv"
        gen.write_csv(p_f, falling)
    return p_r, p_f


def releases(n: int, seed: int) -> np.ndarray:
    """``n`` GA-box releases (Table 1 units): uniform, except that the first eighth spin
    slowly (R in [0, 0.4] rev/s) and the second eighth wobble strongly (|P|, |Q| in [2, 3] rev/s)."""
    import discus_jax.variables as V

    rng = np.random.default_rng(seed)
    x = rng.uniform(V.GA_LOW, V.GA_HIGH, size=(n, V.N_VARS))
    k = n // 8
    x[:k, V.index("r")] = rng.uniform(0.0, 0.4, k)
    for name in ("p", "q"):
        x[k : 2 * k, V.index(name)] = rng.choice([-1.0, 1.0], k) * rng.uniform(2.0, 3.0, k)
    return x


#: The reference of :func:`reference_distances`: adaptive Dopri8 at this tolerance; with hysteresis
#: (the diffrax reference has no flow state) the package's simulator at 1/32 of the base step, float64.
RTOL = 1e-9
FINE_FRACTION = 32


def variant_model(name: str, folder: Path):
    """``(model, paths)`` of the shipped table (``"shipped"``) or of ``VARIANTS[name]`` written into ``folder``."""
    from discus_jax import aero

    if name == "shipped":
        return aero.default_model(), (aero.DEFAULT_TABLE, None)
    p_rise, p_fall = write_variant(name, folder)
    return aero.default_model(table=p_rise, falling=p_fall, hysteresis=p_fall is not None), (p_rise, p_fall)


def _key(paths, x, tag) -> str:
    h = hashlib.sha256()
    for p in paths:
        if p is not None:
            h.update(Path(p).read_bytes())
    h.update(np.ascontiguousarray(x, np.float64).tobytes())
    h.update(tag.encode())
    return h.hexdigest()[:24]


def reference_distances(name: str, model, paths, x, cache: Path) -> np.ndarray:
    """Reference distances ``float[B]`` [m] of releases ``x`` through ``model`` (its table files
    ``paths``), cached in the ``.npz`` file ``cache`` under a key of the tables, the releases and
    the method (computed and stored when missing)."""
    import jax
    import jax.numpy as jnp

    from discus_jax import reference, throw
    from discus_jax.solvers import InertialLawsonRK4
    from discus_jax.step_rule import AUTO_STEP

    fine = InertialLawsonRK4(step=AUTO_STEP.h_base / FINE_FRACTION)
    tag = (f"fine {fine.step} quadratic crossing" if model.hysteresis else f"dopri8 rtol {RTOL}") + f" {model.interp!r}"
    key = f"{name}_{_key(paths, x, tag)}"
    cache = Path(cache)
    if cache.exists():
        z = np.load(cache)
        if key in z.files:
            return z[key]
    if model.hysteresis:
        f = jax.vmap(lambda xi: throw.simulate(xi, aero=model, solver=fine, loop=throw.While()).distance)
    else:
        f = jax.vmap(lambda xi: reference.reference_flight(xi, aero=model, rtol=RTOL, atol=RTOL).distance)
    ref = np.asarray(jax.jit(f)(jnp.asarray(x, jnp.float64)))
    print(f"\n{name}: reference computed (not in {cache.name}; key {key}), stored")
    stored = dict(np.load(cache)) if cache.exists() else {}
    stored = {k: v for k, v in stored.items() if not k.startswith(name + "_")} | {key: ref}
    cache.parent.mkdir(parents=True, exist_ok=True)
    np.savez(cache, **stored)
    return ref
