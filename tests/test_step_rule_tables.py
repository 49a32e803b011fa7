"""The default step (StepRule, chosen per throw at release) on coefficient tables that are not the shipped one.

For the shipped table and each table of :data:`discus_jax.aero_data.variants.VARIANTS` (a sharper and a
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

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import aero
from discus_jax.aero_data import variants as T
from discus_jax.batch import XLA, make_batch_simulator
from discus_jax.solvers import InertialLawsonRK4
from discus_jax.step_rule import AUTO_STEP, SHIPPED_CM_MAX, SHIPPED_KINK, step_for, table_severity
from discus_jax.variables import to_si

N, SEED = 200, 11
TOL = 0.01  # m
CACHE = Path(__file__).parent / "data" / "step_rule_tables_reference.npz"


def _reference(name, model, paths, x) -> np.ndarray:
    return T.reference_distances(name, model, paths, x, CACHE)


def _table(name, folder):
    return T.variant_model(name, folder)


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
    fl = make_batch_simulator(aero=model, backend=XLA(chunk=64))(x)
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
    fl = make_batch_simulator(aero=model, solver=none, backend=XLA(chunk=64))(x[: N // 8])
    err = np.abs(np.asarray(fl.distance, np.float64) - ref)
    print(f"\nsoft-stall, slow spinners, no tumble halving: worst {err.max() * 100:.3f} cm")
    assert err.max() > 2 * TOL
