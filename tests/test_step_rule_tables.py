"""The default step (StepRule, chosen per throw at release) on coefficient tables that are not the shipped one.

For the shipped table and each table of :data:`aero_tables.VARIANTS` (a sharper and a
softer stall, a low CL slope, a single geometry with a sharp stall and a large CM, the
shipped model with hysteresis), 200 GA-box releases (a slowly spinning eighth, R <= 0.4 rev/s, and a
strongly wobbling eighth, |P|, |Q| >= 2 rev/s) are flown in float32 by the batch
simulator with the default solver, and compared with the diffrax reference
(Dopri8, rtol = atol = 1e-9, float64). Worst error <= 1 cm for each table, printed per
table (``pytest -s``).

The reference takes minutes on 2 cores, so its distances are cached in
``tests/data/step_rule_tables_reference.npz`` under a hash of the table files, the
releases and the tolerances: a table or release set that changes is recomputed.
"""

import hashlib
from pathlib import Path

import aero_tables as T
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import aero, reference, throw
from discus_jax.batch import make_batch_simulator
from discus_jax.solvers import InertialLawsonRK4
from discus_jax.step_rule import AUTO_STEP, SHIPPED_CM_MAX, SHIPPED_KINK, step_for, table_severity
from discus_jax.variables import to_si

N, SEED, RTOL = 200, 11, 1e-9
TOL = 0.01  # m
CACHE = Path(__file__).parent / "data" / "step_rule_tables_reference.npz"
#: Hysteresis: the reference is the same simulator at 1/32 of the base step, float64 (the
#: diffrax reference has no flow state).
FINE = InertialLawsonRK4(step=AUTO_STEP.h_base / 32)


def _key(paths, x, tag) -> str:
    h = hashlib.sha256()
    for p in paths:
        if p is not None:
            h.update(Path(p).read_bytes())
    h.update(np.ascontiguousarray(x, np.float64).tobytes())
    h.update(tag.encode())
    return h.hexdigest()[:24]


def _reference(name, model, paths, x) -> np.ndarray:
    tag = (f"fine {FINE.step} quadratic crossing" if model.hysteresis else f"dopri8 rtol {RTOL}") + f" {model.interp!r}"
    key = f"{name}_{_key(paths, x, tag)}"
    if CACHE.exists():
        z = np.load(CACHE)
        if key in z.files:
            return z[key]
    if model.hysteresis:
        f = jax.vmap(lambda xi: throw.simulate(xi, aero=model, solver=FINE, loop="while").distance)
    else:
        f = jax.vmap(lambda xi: reference.reference_flight(xi, aero=model, rtol=RTOL, atol=RTOL).distance)
    ref = np.asarray(jax.jit(f)(jnp.asarray(x, jnp.float64)))
    print(f"\n{name}: reference computed (not in {CACHE.name}; key {key}), stored")
    stored = dict(np.load(CACHE)) if CACHE.exists() else {}
    stored = {k: v for k, v in stored.items() if not k.startswith(name + "_")} | {key: ref}
    CACHE.parent.mkdir(exist_ok=True)
    np.savez(CACHE, **stored)
    return ref


def _table(name, folder):
    """``(model, paths)`` of the shipped table or of ``aero_tables.VARIANTS[name]``."""
    if name == "shipped":
        return aero.default_model(), (aero.DEFAULT_TABLE, None)
    p_rise, p_fall = T.write_variant(name, folder)
    return aero.default_model(table=p_rise, falling=p_fall, hysteresis=p_fall is not None), (p_rise, p_fall)


@pytest.mark.parametrize(
    "name",
    [
        "shipped",
        "sharp-stall",
        "soft-stall",
        "low-cl-slope",
        "single-sharp",
        "hysteresis",
    ],
)
def test_default_step_within_1cm_on_other_tables(name, tmp_path):
    model, paths = _table(name, tmp_path)
    x = T.releases(N, SEED)
    ref = _reference(name, model, paths, x)
    assert np.all(np.isfinite(ref)), "every release lands in the reference"
    fl = make_batch_simulator(aero=model, chunk=64, backend="xla")(x)
    d = np.asarray(fl.distance, np.float64)
    assert np.all(np.asarray(fl.landed))
    err = np.abs(d - ref)
    h = np.asarray(jax.vmap(lambda xi: step_for(to_si(xi), rule=AUTO_STEP, aero=model))(jnp.asarray(x)))
    kappa, cm = (float(v) for v in table_severity(model))
    k = int(np.argmax(err))
    groups = {"slow spin": err[: N // 8], "wobbling": err[N // 8 : N // 4], "rest": err[N // 4 :]}
    print(
        f"\n{name:13s} kink {kappa:6.2f}/rad CM_max {cm:.3f}: worst {err.max() * 100:.3f} cm (release #{k}, "
        f"step {h[k] * 1e3:g} ms), "
        + ", ".join(f"{g} {e.max() * 100:.3f}" for g, e in groups.items())
        + f"; steps {sorted({round(v * 1e3, 4) for v in h})} ms"
    )
    assert err.max() <= TOL


def test_table_severity_of_shipped_table_is_the_rules_reference():
    """The rule's kink_ref and cm_ref are the shipped table's own values, so the shipped
    table is never halved (its calibration holds) and any sharper table is."""
    kappa, cm = table_severity(aero.default_model())
    assert float(kappa) == pytest.approx(SHIPPED_KINK, rel=1e-6) and AUTO_STEP.kink_ref == SHIPPED_KINK
    assert float(cm) == pytest.approx(SHIPPED_CM_MAX, rel=1e-6) and AUTO_STEP.cm_ref == SHIPPED_CM_MAX


def test_slow_spinners_need_the_tumble_halvings(tmp_path):
    """The rule's tumble halvings are needed: without them the soft-stall table's slowly spinning
    releases (the first eighth, R <= 0.4 rev/s) err by more than 1 cm; with the default two
    they stay within 1 cm (the test above)."""
    model, paths = _table("soft-stall", tmp_path)
    x = T.releases(N, SEED)
    ref = _reference("soft-stall", model, paths, x)[: N // 8]
    none = InertialLawsonRK4(step=AUTO_STEP._replace(tumble_halvings=0))
    fl = make_batch_simulator(aero=model, solver=none, chunk=64, backend="xla")(x[: N // 8])
    err = np.abs(np.asarray(fl.distance, np.float64) - ref)
    print(f"\nsoft-stall, slow spinners, no tumble halving: worst {err.max() * 100:.3f} cm")
    assert err.max() > 2 * TOL
