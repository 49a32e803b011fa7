"""Fast spin (up to 30 rev/s: a disc-golf driver spins about 22): the per-throw step rule
against the adaptive diffrax reference, float64.

Without the rule's coning cap (:class:`~discus_jax.step_rule.StepRule` ``coning_rad``) the
step grew with the spin (the gyroscopic precession slows) while the coning of the axis about
H sped up, and a 30 rev/s disc landed up to 27 cm from the reference; with it, within 2 cm.
The cap never acts on Table 1's GA box, so every result there is unchanged.
"""

import disc_tables as D
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import discus_jax as dj
from discus_jax import step_rule
from discus_jax.aero_data.variants import releases

NO_CAP = step_rule.StepRule(coning_rad=1e9)


def _releases():
    """A random driver (12-30 rev/s, either sense) and a 30 rev/s one (the case the uncapped rule fails)."""
    rng = np.random.default_rng(3)
    X, S = [], []
    for _ in range(1):
        r = rng.uniform(12, 30) * rng.choice([-1, 1])
        X.append(
            D.driver_design(
                gamma=rng.uniform(5, 20),
                pitch=rng.uniform(0, 25),
                roll=rng.uniform(-30, 30),
                p=rng.uniform(-1, 1),
                q=rng.uniform(-1, 1),
                r=r,
            )  # fmt: skip
        )
        S.append(rng.uniform(18, 28))
    X.append(D.driver_design(r=30.0))
    S.append(24.0)
    return np.array(X), np.array(S)


def _landings(model, X, S, rule):
    sim = jax.jit(
        jax.vmap(
            lambda x, s: dj.simulate(
                x, D.driver_conditions(speed=s), model, solver=dj.InertialLawsonRK4(step=rule), loop=dj.While()
            )
        )
    )
    fl = sim(jnp.asarray(X), jnp.asarray(S))
    assert np.all(np.asarray(fl.landed))
    return np.stack([np.asarray(fl.x), np.asarray(fl.y)], -1)


def test_disc_golf_spin_against_reference():
    model = D.cambered_model()
    X, S = _releases()
    refs = [dj.reference_flight(jnp.asarray(x), D.driver_conditions(speed=float(s)), model) for x, s in zip(X, S)]
    assert all(bool(r.landed) for r in refs)
    ref = np.array([[float(r.x), float(r.y)] for r in refs])
    err = np.hypot(*(_landings(model, X, S, step_rule.AUTO_STEP) - ref).T)
    assert err.max() <= 0.02, err
    err_old = np.hypot(*(_landings(model, X, S, NO_CAP) - ref).T)
    assert err_old.max() > 0.05, err_old  # the rule without the cap fails here


@pytest.mark.parametrize("r", [30.0, -30.0])
def test_discus_fast_spin_against_reference(r):
    x = jnp.asarray(dj.design(r=r))
    fl = dj.simulate(x, loop=dj.While())
    ref = dj.reference_flight(x)
    assert float(np.hypot(fl.x - ref.x, fl.y - ref.y)) <= 0.01


def test_coning_cap_idle_on_the_ga_box():
    X = jnp.asarray(releases(4000, seed=11))

    def steps(rule):
        return np.asarray(jax.jit(jax.vmap(lambda x: step_rule.step_for(dj.to_si(x), rule=rule)))(X))

    np.testing.assert_array_equal(steps(step_rule.AUTO_STEP), steps(NO_CAP))


def test_spin_limit_is_30_revs():
    dj.validate_design(dj.design(r=30.0))
    dj.validate_design(dj.design(r=-30.0))
    with pytest.raises(dj.InputError, match=r"valid range is \[-30, 30\] rev/s"):
        dj.validate_design(dj.design(r=30.5))
