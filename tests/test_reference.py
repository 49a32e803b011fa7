"""RK4 `simulate` against the adaptive diffrax reference (Dopri8, rtol = atol = 1e-11, event at Z = 0).

200 releases drawn uniformly from the GA ranges of Table 1 (fixed seed). The reference
is computed once per module (float64, body equations) and reused for both formulations
and both precisions. Run with ``pytest -s`` to see the worst errors.
"""

import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import reference, step_rule, throw, variables
from discus_jax.solvers import BodyRK4, InertialLawsonRK4
from discus_jax.throw import While

N_RELEASES = 200
SEED = 20140101
TOL = 0.01  # m, the documented accuracy of the default steps (README)
DT = {"body": BodyRK4().dt, "inertial": 0.0025}

# Measured with this seed at dt = 0.005 s, the inertial formulation was 1.98 cm off on
# release #103 (wobble sqrt(P^2 + Q^2) = 7.8 rad/s, spin R = 8.9 rad/s: its |AoA| sweeps the
# kinks of the piecewise-linear AoA interpolation many times; with the C2 `spline`
# coefficients the error at 5 ms is ten times smaller), hence the fixed default 0.0025 s; the
# per-throw rule (dt="auto") gives such throws 2.5 ms and low-wobble, fast-spinning ones up to 20 ms.


@pytest.fixture(scope="module")
def releases():
    rng = np.random.default_rng(SEED)
    return rng.uniform(variables.GA_LOW, variables.GA_HIGH, size=(N_RELEASES, variables.N_VARS))


@pytest.fixture(scope="module")
def ref(releases):
    t0 = time.perf_counter()
    f = jax.jit(reference.reference_flight)
    out = {k: [] for k in ("distance", "x", "y", "flight_time", "landed")}
    for x in releases:
        r = f(jnp.asarray(x, jnp.float64))
        for k in out:
            out[k].append(np.asarray(getattr(r, k)))
    out = {k: np.stack(v) for k, v in out.items()}
    print(f"\nreference: {N_RELEASES} releases in {time.perf_counter() - t0:.1f} s")
    assert np.all(out["landed"]), "every GA-range release lands before t_max"
    return out


def _solver(form, dt):
    if form == "body":
        return BodyRK4(dt=dt)
    return InertialLawsonRK4() if dt == "auto" else InertialLawsonRK4(step=dt)


def _compare(releases, ref, form, dtype, dt):
    solver = _solver(form, dt)
    f = jax.jit(jax.vmap(lambda x: throw.simulate(x, solver=solver, loop=While())))
    r = jax.tree_util.tree_map(np.asarray, f(jnp.asarray(releases, dtype)))
    assert r.distance.dtype == np.dtype(dtype)
    assert np.all(r.landed)
    err = {k: np.abs(getattr(r, k).astype(np.float64) - ref[k]) for k in ("distance", "x", "y", "flight_time")}
    k = int(np.argmax(err["distance"]))
    print(
        f"\n{form:8s} {np.dtype(dtype).name} dt={dt}: |distance error| max {err['distance'][k] * 100:.3f} cm "
        f"(release #{k}, {ref['distance'][k]:.2f} m), median {np.median(err['distance']) * 100:.4f} cm, "
        f"99th pct {np.percentile(err['distance'], 99) * 100:.3f} cm; max |dX| {err['x'].max() * 100:.3f} cm, "
        f"|dY| {err['y'].max() * 100:.3f} cm, |dt_f| {err['flight_time'].max() * 1e3:.3f} ms"
    )
    return err["distance"]


@pytest.mark.parametrize(
    "form, dtype",
    [
        ("body", jnp.float64),
        ("body", jnp.float32),
        pytest.param("inertial", jnp.float64),
        pytest.param("inertial", jnp.float32),
    ],
)
def test_default_dt_within_1cm_of_reference(releases, ref, form, dtype):
    err = _compare(releases, ref, form, dtype, DT[form])
    assert np.max(err) <= TOL


def test_inertial_half_default_dt_within_1cm_of_reference(releases, ref):
    err = _compare(releases, ref, "inertial", jnp.float64, DT["inertial"] / 2)
    assert np.max(err) <= TOL


@pytest.fixture(scope="module")
def sweet_releases():
    """The sweet spot perturbed within the Table 1 MC ranges: the robust optimizer's late-run load."""
    rng = np.random.default_rng(SEED + 1)
    return variables.SWEET_SPOT + rng.uniform(-1, 1, size=(100, variables.N_VARS)) * variables.MC_HALF_WIDTH


@pytest.fixture(scope="module")
def sweet_ref(sweet_releases):
    f = jax.jit(lambda x: reference.reference_flight(x).distance)
    return np.array([float(f(jnp.asarray(x, jnp.float64))) for x in sweet_releases])


@pytest.mark.parametrize("dtype", [jnp.float64, jnp.float32])
def test_auto_step_within_1cm_of_reference(releases, ref, sweet_releases, sweet_ref, dtype):
    """The per-throw step rule (dt="auto", the inertial default) on both release sets."""
    err = _compare(releases, ref, "inertial", dtype, "auto")
    assert np.max(err) <= TOL
    x_si = jax.vmap(variables.to_si)(jnp.asarray(sweet_releases))
    steps = np.asarray(jax.vmap(step_rule.step_for)(x_si))
    rule = step_rule.AUTO_STEP
    assert np.mean(steps == rule.h_max) >= 0.8 and np.all(steps >= rule.h_max / 2), "near the sweet spot: large steps"
    f = jax.jit(jax.vmap(lambda x: throw.simulate(x, loop=While()).distance))
    e2 = np.abs(np.asarray(f(jnp.asarray(sweet_releases, dtype)), np.float64) - sweet_ref)
    print(
        f"\ninertial {np.dtype(dtype).name} auto, sweet-spot neighbourhood: max {e2.max() * 100:.3f} cm, "
        f"median {np.median(e2) * 100:.4f} cm"
    )
    assert np.max(e2) <= TOL


def test_auto_step_exceeds_1cm_where_the_rule_would_be_wrong(releases, ref):
    """The rule is needed: the largest step on every (wobbling) GA release errs by more than 1 cm."""
    err = _compare(releases, ref, "inertial", jnp.float32, step_rule.AUTO_STEP.h_max)
    assert np.max(err) > 2 * TOL


def test_spline_coefficients_auto_step_within_1cm_of_its_reference(releases):
    """With the C2 `spline` coefficients (same nodes, same severity) the default rule holds too."""
    from discus_jax import aero

    m = aero.default_model(method="spline")
    f = jax.jit(lambda x: reference.reference_flight(x, aero=m).distance)
    ref_d = np.array([float(f(jnp.asarray(x, jnp.float64))) for x in releases])
    sim = jax.jit(jax.vmap(lambda x: throw.simulate(x, aero=m, loop=While()).distance))
    err = np.abs(np.asarray(sim(jnp.asarray(releases, jnp.float32)), np.float64) - ref_d)
    print(
        f"\ninertial float32 auto, spline coefficients: max {err.max() * 100:.3f} cm, median {np.median(err) * 100:.4f} cm"
    )
    assert np.max(err) <= TOL
    # and the kinks were what limited the linear interpolant: at 2.5 ms the spline model is far closer
    sim25 = jax.jit(
        jax.vmap(lambda x: throw.simulate(x, aero=m, solver=InertialLawsonRK4(step=0.0025), loop=While()).distance)
    )
    e25 = np.abs(np.asarray(sim25(jnp.asarray(releases, jnp.float64))) - ref_d)
    assert np.max(e25) < 0.001  # 0.023 cm measured; the linear model's is 0.538 cm
