"""The native CPU kernel (discus_jax.native) against the XLA kernel and the diffrax reference.

* 10,000 releases in all, native vs XLA (both float32, the default step rule), landing
  point within 1 mm: GA box uniform, Monte-Carlo neighbourhoods of good throws (the
  sweet spot and two designs near it), wind, a user table (one geometry, non-uniform AoA
  grid, written to tmp), the spline coefficients and a fixed step;
* stall hysteresis (a user table pair and the shipped model): GA-box releases that spin
  slowly, wobble strongly, or whose |AoA| grazes the stall angle within a step, float32
  within 1 mm and float64 within 1e-9 m of XLA;
* both within 1 cm of the diffrax reference (Dopri8, float64) on 50 releases;
* float64 kernels agree to 1e-6 m;
* degenerate flow directions (velocity along the axis, zero release speed) finite on both;
* composes with jit and vmap; the no-compiler fallback warns once and runs XLA.

Skipped only where this machine has no C compiler.
"""

import dataclasses
import os
import shutil
import subprocess
import sys
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import aero, batch, native, reference, robustness, throw, variables
from discus_jax.aero_data import variants as T
from discus_jax.batch import XLA, Auto, Native, backend_from_name, make_batch_simulator
from discus_jax.native import build
from discus_jax.solvers import DEFAULT_SOLVER, BodyRK4, InertialLawsonRK4
from discus_jax.step_rule import StepRule, release_rates
from discus_jax.throw import While
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, SWEET_SPOT, Conditions, design

pytestmark = pytest.mark.skipif(
    shutil.which(build.COMPILER) is None, reason=f"no C compiler ({build.COMPILER!r} not found)"
)

TOL_XLA_M = 1e-3  # native vs XLA landing point
TOL_REF_M = 1e-2  # either vs the diffrax reference

# Designs near the sweet spot (good throws: ~75-79 m in the sector), their MC neighbourhoods.
GOOD = np.stack([SWEET_SPOT, SWEET_SPOT + np.r_[1.5, -2, 0, 2, -3, 0, 0, 0.2, 0, 0, 0, 0, 0, 0], SWEET_SPOT])
GOOD[2, [0, 3, 7]] = (36.0, 30.0, 5.5)


def ga_box(n, seed):
    return np.random.default_rng(seed).uniform(GA_LOW, GA_HIGH, (n, variables.N_VARS))


def mc_neighbourhoods(n, seed):
    rng = np.random.default_rng(seed)
    centres = GOOD[rng.integers(0, len(GOOD), n)]
    return centres + rng.uniform(-1, 1, (n, variables.N_VARS)) * MC_HALF_WIDTH


def mixed(n, seed):
    return np.concatenate([ga_box(n // 2, seed), mc_neighbourhoods(n - n // 2, seed + 1)])


def user_table(path):
    """One geometry of the shipped table, AoA nodes 0..90 at a non-uniform spacing."""
    tab = aero.load_table(aero.DEFAULT_TABLE)
    g = tab.geometry[6]
    grid = np.array([0, 3, 5, 10, 15, 20, 25, 30, 40, 50, 60, 75, 90.0])
    rows = ["d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm"]
    for a in grid:
        c = [np.interp(a, tab.aoa_deg, tab.coeffs[6, :, k]) for k in range(3)]
        rows.append(",".join(f"{v:.6f}" for v in (*g, a, *c)))
    path.write_text("\n".join(rows) + "\n")
    model = aero.default_model(table=path)
    assert not model.table.uniform
    return model


def landing_gaps(a, b):
    """Landing-point distances [m] between two Flights (0 where not landed); landing flags must agree."""
    la, lb = np.asarray(a.landed), np.asarray(b.landed)
    np.testing.assert_array_equal(la, lb)
    dx = np.asarray(a.x, np.float64) - np.asarray(b.x, np.float64)
    dy = np.asarray(a.y, np.float64) - np.asarray(b.y, np.float64)
    return np.where(la, np.hypot(dx, dy), 0.0)


def tumbling(X, conditions, model, solver):
    """``bool[B]``: throws whose spin does not hold the attitude (the step rule's tumble ratio
    τ > 2, so its step is halved twice for tumbling). Their float32 landing point is
    ill-conditioned at the centimetre level: ``ga_box(4500, 11)[2836]`` (R = 0.0006 rev/s) moves
    by up to 1.4 cm under a 1e-7 relative change of its release (``experiments/step_rule.py
    --tumbling-only``), and the two float32 kernels land it 12 mm apart; over the 284 tumbling
    throws of that set the 99th percentile gap is 0.08 mm (``pytest -s``)."""
    if not isinstance(solver.step, StepRule):
        return np.zeros(len(X), bool)
    tau = jax.vmap(lambda x: release_rates(variables.to_si(x), conditions, solver.step, model).tumble)(
        jnp.asarray(X, jnp.float64)
    )
    return np.asarray(tau) > 2.0


def xla_while(conditions, model, dtype):
    """The XLA kernel as ``jit(vmap(simulate(loop=While())))`` (what the batch simulator runs
    per throw, without its sharding and chunking: a shorter compile)."""
    f = jax.jit(jax.vmap(lambda x: throw.simulate(x, conditions, model, loop=While())))
    return lambda X: f(jnp.asarray(X, dtype))


def compare(X, conditions=Conditions(), model=None, dt=None, dtype=jnp.float32, tol=TOL_XLA_M, xla=None):
    model = model or aero.default_model()
    kw = dict(dtype=dtype, **({} if dt is None else {"solver": InertialLawsonRK4(step=dt)}))
    if xla is None:
        xla = make_batch_simulator(conditions, model, backend=XLA(), **kw)
        assert xla.backend.name == "xla"
    nat = make_batch_simulator(conditions, model, backend=Native(), **kw)
    assert nat.backend.name == "native"
    a, b = nat(X), xla(X)
    assert np.asarray(a.distance).dtype == np.dtype(dtype)
    gaps = landing_gaps(a, b)
    tumb = tumbling(X, conditions, model, kw.get("solver", InertialLawsonRK4()))
    gap = float(gaps[~tumb].max(initial=0.0))
    # tumbling throws: as closely as the others but for the ill-conditioned few (99th percentile),
    # and each kernel within about the reference's 1 cm of the other
    if tumb.any():
        assert float(np.percentile(gaps[tumb], 99)) <= tol, np.percentile(gaps[tumb], 99)
        assert float(gaps[tumb].max()) <= 2 * TOL_REF_M, gaps[tumb].max()
    np.testing.assert_allclose(np.asarray(a.flight_time), np.asarray(b.flight_time), atol=2e-4)
    # the highest step end (not interpolated): within the 1 mm of the landing point
    np.testing.assert_allclose(np.asarray(a.max_height), np.asarray(b.max_height), atol=1e-3)
    np.testing.assert_allclose(np.asarray(a.release_aoa_deg), np.asarray(b.release_aoa_deg), atol=1e-4)
    agree = np.asarray(a.in_sector) == np.asarray(b.in_sector)
    assert np.all(agree | (np.abs(np.asarray(b.g1)) < 1e-3))  # the sector flag, except on its edge
    print(
        f"\n{len(X)} releases: max |landing point native - XLA| {gap * 1e3:.4f} mm; "
        f"{int(tumb.sum())} tumbling: 99th percentile {np.percentile(gaps[tumb], 99) if tumb.any() else 0.0:.2e} m, "
        f"max {gaps[tumb].max(initial=0.0) * 1e3:.4f} mm"
    )
    assert gap <= tol, gap
    return a, b


CASES = {
    "ga_box": dict(X=lambda tmp: ga_box(4500, 11)),
    "mc_good": dict(X=lambda tmp: mc_neighbourhoods(3000, 12)),
    "wind": dict(X=lambda tmp: mixed(1000, 13), conditions=Conditions(wind=(-3.0, 1.5, 0.5))),
    "user_table": dict(X=lambda tmp: mixed(1000, 17), model=user_table),
    "spline": dict(X=lambda tmp: mixed(300, 19), model=lambda tmp: aero.default_model(method="spline")),
    "fixed_step": dict(X=lambda tmp: mixed(200, 21), dt=0.005),
}


@pytest.mark.parametrize("case", list(CASES))
def test_native_matches_xla_float32(case, tmp_path):
    c = CASES[case]
    model = c["model"](tmp_path / "table.csv") if "model" in c else None
    a, _ = compare(c["X"](tmp_path), c.get("conditions", Conditions()), model, c.get("dt"))
    assert np.mean(np.asarray(a.landed)) > 0.99


def test_native_float64_matches_xla_float64():
    compare(mixed(200, 23), dtype=jnp.float64, tol=1e-6)


#: Of ``variants.releases(200, 11)``: slowly spinning (0-5), strongly wobbling (25-30), two
#: whose |AoA| grazes the stall angle within one step (35, 62: over it and back, both step ends
#: below it; the graze moves their landing by 7.7 and 11 mm), and uniform ones. Without the split
#: at the crossing (the flow state switched at the step end) 181 of the 200 move by > 1 mm.
HYST_RELEASES = np.r_[0:6, 25:31, 35, 62, 100:106]


@pytest.mark.parametrize("dtype,tol", [(jnp.float32, TOL_XLA_M), (jnp.float64, 1e-9)])
def test_native_matches_xla_with_hysteresis(dtype, tol, tmp_path):
    """The split step at the flow switch (the |AoA| crossing, grazes included) as XLA takes
    it: float32 the table pair of ``discus_jax.aero_data.variants`` (its own falling branch, loaded from CSV),
    float64 the shipped model with hysteresis (the same coefficients)."""
    if dtype == jnp.float32:
        p_rise, p_fall = T.write_variant("hysteresis", tmp_path)
        model = aero.default_model(table=p_rise, falling=p_fall, hysteresis=True)
    else:
        model = aero.default_model(hysteresis=True)
    assert native.unsupported_reason(model, dtype=dtype) is None
    xla = xla_while(Conditions(), model, dtype)
    a, _ = compare(T.releases(200, 11)[HYST_RELEASES], model=model, dtype=dtype, tol=tol, xla=xla)
    assert np.all(np.asarray(a.landed))


def test_vacuum_matches_xla():
    model = dataclasses.replace(aero.default_model(), enabled=False)
    compare(mixed(200, 25), model=model, dt=0.01)


def test_both_within_1cm_of_reference():
    X = mixed(50, 27)
    f = jax.jit(reference.reference_flight)
    ref = np.array([float(f(jnp.asarray(x, jnp.float64)).distance) for x in X])
    assert np.all(np.isfinite(ref))
    a, b = compare(X)
    ea = np.abs(np.asarray(a.distance, np.float64) - ref)
    eb = np.abs(np.asarray(b.distance, np.float64) - ref)
    print(f"\nvs diffrax reference, 50 releases: native {ea.max() * 100:.3f} cm, XLA {eb.max() * 100:.3f} cm")
    assert ea.max() <= TOL_REF_M and eb.max() <= TOL_REF_M


def test_degenerate_directions_finite_on_both():
    gam = SWEET_SPOT[0]
    along = design(chi=0, yaw=0, pitch=gam - 90.0, roll=0, p=0, q=0)  # velocity along the axis: AoA 90
    flat = design(chi=0, yaw=0, pitch=gam, roll=0, p=0, q=0)  # in the disc's plane: AoA 0
    X = np.stack([along, flat, SWEET_SPOT])
    for cond in (Conditions(), Conditions(speed=0.0)):  # speed 0: dropped from the release point
        a, b = compare(X, cond, tol=1e-4)
        for fl in (a, b):
            for f in ("distance", "x", "y", "flight_time", "max_height", "release_aoa_deg"):
                assert np.all(np.isfinite(np.asarray(getattr(fl, f)))), f
            assert np.all(np.asarray(fl.landed))
        if cond.speed == 0.0:  # lands near the release point (1, 1), about the vacuum drop time
            assert np.all(np.hypot(np.asarray(a.x) - 1.0, np.asarray(a.y) - 1.0) < 0.5)
            np.testing.assert_allclose(np.asarray(a.flight_time), np.sqrt(2 * 1.6 / cond.g), rtol=0.05)
            np.testing.assert_allclose(np.asarray(a.release_aoa_deg), 0.0, atol=1e-6)
        else:
            assert abs(abs(float(a.release_aoa_deg[0])) - 90.0) < 1e-4
            assert abs(float(a.release_aoa_deg[1])) < 1e-3


def test_composes_with_jit_and_vmap():
    model = aero.default_model()
    X = jnp.asarray(mc_neighbourhoods(24, 29), jnp.float32)
    direct = np.asarray(native.native_flight(X, aero=model).distance)

    @jax.jit
    def f(x):  # the batch interface inside jit, as the robust evaluator calls it
        fl = Native().flights(x, Conditions(), model, solver=DEFAULT_SOLVER, t_max=throw.DEFAULT_T_MAX)
        return jnp.nanmean(fl.distance), fl.distance

    m, d = f(X)
    # (the JAX-side set-up is fused differently in and out of jit: float32 rounding)
    np.testing.assert_allclose(np.asarray(d), direct, rtol=0, atol=1e-4)
    assert abs(float(m) - float(np.mean(direct))) < 1e-3
    v = jax.jit(jax.vmap(lambda x: native.native_flight(x, aero=model).distance))(X.reshape(3, 8, 14))
    np.testing.assert_allclose(np.asarray(v).reshape(-1), direct, rtol=0, atol=1e-4)


def test_auto_backend_and_bad_values():
    assert native.native_available()
    assert make_batch_simulator(backend=Auto()).backend == Native()  # CPU here
    # the library default is Auto(); an XLA backend names its devices
    assert make_batch_simulator().backend == Native()
    assert make_batch_simulator(backend=XLA(devices=jax.devices()[:1])).backend.name == "xla"
    ev = robustness.make_robust_evaluator(n=4)
    assert ev.backend == Native() and ev.n_devices == 1  # one call, threads inside
    ev = robustness.make_robust_evaluator(n=4, backend=XLA(devices=jax.devices()))
    assert ev.backend.name == "xla" and ev.n_devices == 2
    assert make_batch_simulator(solver=BodyRK4()).backend.name == "xla"
    assert make_batch_simulator(aero=aero.default_model(hysteresis=True)).backend == Native()
    assert make_batch_simulator(aero=aero.default_model(method="seo2014")).backend.name == "xla"
    with pytest.raises(ValueError, match="backend = 'gpu': valid values are 'xla', 'native', 'auto'"):
        backend_from_name("gpu")
    with pytest.raises(ValueError, match="integrates InertialLawsonRK4 only"):
        make_batch_simulator(backend=Native(), solver=BodyRK4())
    with pytest.raises(ValueError, match="threads = 0: valid values are integers >= 1"):
        Native(threads=0)
    x = jnp.zeros((2, 14), jnp.float32)
    with pytest.raises(ValueError, match=r"step = 0.5 s: valid values are a step in \(0, 0.1\] s"):
        native.native_flight(x, solver=InertialLawsonRK4(step=0.5))
    with pytest.raises(ValueError, match=r"t_max = -1.0 s: valid range is \(0, 120\] s"):
        native.native_flight(x, t_max=-1.0)


def test_no_compiler_falls_back_to_xla_with_one_warning(monkeypatch, tmp_path):
    X = mixed(16, 31)
    want = make_batch_simulator(backend=Native())(X)  # before the compiler goes
    monkeypatch.setattr(build, "COMPILER", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(build, "_loaded", {})
    monkeypatch.setattr(batch, "_warned", set())
    assert not native.native_available()
    assert "no C compiler" in native.unavailable_reason()
    with pytest.warns(UserWarning, match="native CPU kernel is unavailable.*no C compiler.*using the XLA path"):
        sim = make_batch_simulator(backend=Auto())
    assert sim.backend.name == "xla"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once: no second warning
        again = make_batch_simulator(backend=Auto())
    assert again.backend.name == "xla"
    assert landing_gaps(again(X), want).max() <= TOL_XLA_M
    with pytest.raises(native.NativeUnavailable, match="no C compiler"):
        make_batch_simulator(backend=Native())


def test_robust_evaluator_on_the_native_backend():
    """The robust evaluator (jitted, pop x (1 + n) throws) on the native kernel (its default
    here) against the same evaluator on XLA: same keys, same perturbations."""
    X = mc_neighbourhoods(4, 33)
    key = jax.random.key(0)
    xla = robustness.make_robust_evaluator(n=8, dtype=jnp.float32, backend=XLA())
    nat = robustness.make_robust_evaluator(n=8, dtype=jnp.float32)
    assert (xla.backend.name, nat.backend.name) == ("xla", "native")
    want, got = xla(X, key), nat(X, key)
    np.testing.assert_allclose(np.asarray(got.distance), np.asarray(want.distance), atol=1e-3)
    np.testing.assert_allclose(np.asarray(got.f2), np.asarray(want.f2), atol=2e-3)
    np.testing.assert_allclose(np.asarray(got.mean_distance), np.asarray(want.mean_distance), atol=1e-3)
    np.testing.assert_array_equal(np.asarray(got.landed), np.asarray(want.landed))


def test_float64_under_a_thread_local_x64_context():
    """JAX converts callback operands on its worker threads, where a thread-local
    ``jax.enable_x64`` does not hold: the kernel's floats travel as bits, so a float64 run
    inside the context is a float64 run (before, it got float32 operands and failed). In a
    fresh process with x64 never enabled globally, as a script has it."""
    code = (
        "import jax, jax.numpy as jnp, numpy as np\n"
        "from discus_jax.batch import Native, make_batch_simulator\n"
        "from discus_jax.variables import SWEET_SPOT\n"
        "X = np.tile(SWEET_SPOT, (2800, 1))\n"  # large enough to run on a worker thread
        "make_batch_simulator(backend=Native())(X[:3])\n"
        "with jax.enable_x64(True):\n"
        "    d = make_batch_simulator(dtype=jnp.float64, backend=Native())(X).distance\n"
        "print(d.dtype, repr(float(d[0])), repr(float(d[-1])))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_ENABLE_X64", "XLA_FLAGS")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    dtype, first, last = r.stdout.split()
    want = float(make_batch_simulator(dtype=jnp.float64, backend=Native())(SWEET_SPOT[None]).distance[0])
    assert dtype == "float64"
    assert float(first) == pytest.approx(want, abs=1e-9) and float(last) == pytest.approx(want, abs=1e-9)
