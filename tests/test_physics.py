"""Physics and numerics of the flight model (float64 unless a test says float32).

Closed-form and conserved-quantity checks in vacuum, the torque-free spin limit,
the observed order of RK4, mirror symmetry, jit / vmap / grad / loop consistency,
gradients against finite differences, non-landing, degenerate flow directions,
the sector flag (eqs 19-20) and the stall hysteresis option.

Compiled simulators are cached (``_runner``) and shared between tests: compilation,
not integration, dominates the run time on CPU.
"""

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import aero, rotations, step_rule, throw, variables
from discus_jax.batch import XLA
from discus_jax.solvers import BodyRK4, InertialLawsonRK4
from discus_jax.throw import Scan, While
from discus_jax.variables import Conditions, design

V = variables
#: Fixed steps per formulation [s]: BodyRK4's default and the inertial solver's fixed 2.5 ms.
DT = {"body": BodyRK4().dt, "inertial": 0.0025}
BODY = BodyRK4()
COND = Conditions()


# --------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------


@functools.cache
def _model(key):
    if key == "aero":
        return aero.default_model()
    if key == "vacuum":
        return dataclasses.replace(aero.default_model(), enabled=False)
    if key == "hyst":
        return aero.default_model(hysteresis=True)
    if key == "hyst90":
        return dataclasses.replace(aero.default_model(hysteresis=True), stall_deg=90.0).check()
    raise KeyError(key)


def _runner(form, model="aero", dt=None, t_max=throw.DEFAULT_T_MAX, record=False, loop=Scan(), batched=True):
    """jit(vmap(simulate)) over designs ``x: [n, 14]`` with ``conditions`` broadcast (cached)."""
    return _runner_cached(form, model, float(DT[form] if dt is None else dt), float(t_max), record, loop, batched)


@functools.cache
def _runner_cached(form, model, dt, t_max, record, loop, batched):
    m = _model(model)

    def one(x, cond):
        solver = BodyRK4(dt=dt) if form == "body" else InertialLawsonRK4(step=dt)
        return throw.simulate(x, cond, m, solver=solver, t_max=t_max, loop=loop, record=record)

    return jax.jit(jax.vmap(one, in_axes=(0, None)) if batched else one)


def _run(xs, form, dtype=jnp.float64, cond=COND, chunk=8, **kw):
    """Run designs ``xs`` in padded chunks of ``chunk`` (one compiled shape per runner)."""
    xs = np.atleast_2d(np.asarray(xs, float))
    n = len(xs)
    pad = (-n) % chunk
    xs = np.concatenate([xs, np.repeat(xs[-1:], pad, axis=0)])
    f = _runner(form, **kw)
    outs = [
        jax.tree_util.tree_map(np.asarray, f(jnp.asarray(xs[i : i + chunk], dtype), cond))
        for i in range(0, len(xs), chunk)
    ]
    return jax.tree_util.tree_map(lambda *a: np.concatenate(a)[:n], *outs)


def _aero_body(xs, cond=COND):
    """The shared body-formulation runner with aerodynamics (recording: one compile for all users)."""
    return _run(xs, "body", cond=cond, record=True)


def _row(tree, i):
    return jax.tree_util.tree_map(lambda a: a[i], tree)


def _si(x):
    return V.to_si(jnp.asarray(x, jnp.float64))


def _inertia(x):
    xs = _si(x)
    return float(V.longitudinal_inertia(xs, COND)), float(xs[V.index("i_t")]), float(xs[V.index("mass")])


def _valid(traj, i):
    v = traj.valid[i]
    return traj.t[i][v], traj.y[i][v]


def _mirror(x):
    x = np.array(x, float)
    for n in ("chi", "yaw", "roll", "p", "r"):
        x[V.index(n)] *= -1.0
    return x


MIRROR_COND = Conditions(release=(COND.release[0], -COND.release[1], COND.release[2]))

#: Releases with nonzero rates and attitudes (GA-range corners and interior), one left-handed (R < 0).
VAC_DESIGNS = np.stack(
    [
        V.SWEET_SPOT,
        design(gamma=15, chi=-30, yaw=45, pitch=-60, roll=-45, p=3, q=-3, r=7),
        design(gamma=60, chi=25, yaw=-30, pitch=50, roll=20, p=-2.5, q=2, r=0),
        design(gamma=45, chi=0, yaw=0, pitch=0, roll=0, p=0, q=0, r=0),
        design(gamma=30, chi=10, yaw=10, pitch=-20, roll=5, p=1, q=1, r=-5),
        design(r=7, p=3, q=3),
    ]
)

#: Releases flown with aerodynamics.
AERO_DESIGNS = np.stack(
    [
        V.SWEET_SPOT,
        design(
            gamma=40,
            chi=-5,
            yaw=-3,
            pitch=28,
            roll=12,
            p=0.05,
            q=-0.03,
            r=5.5,
            i_t=0.0056,
            mass=1.02,
            d_fca=52,
            r_mr=6.0,
            thk=38.5,
            w=181,
        ),
        design(gamma=30, chi=-12, pitch=20, roll=-10, p=1, q=-1, r=5),
        design(chi=25),
        design(chi=-26, gamma=25, pitch=10),
        design(pitch=40),
        design(pitch=20),
        design(r=7, p=3, q=3),
    ]
)
I_SWEET, I_SMOOTH2, I_WOBBLE, I_OUT_POS, I_OUT_NEG, I_STALL, I_NOSTALL, I_CORNER = range(8)


def _closed_form(x, cond=COND):
    """Vacuum projectile from the release: landing X, Y, time, distance."""
    g, v = cond.g, cond.speed
    gam, chi = math.radians(x[0]), math.radians(x[1])
    x0, y0, z0 = cond.release
    vs = v * math.sin(gam)
    t = (vs + math.sqrt(vs * vs - 2 * g * z0)) / g  # Z(t) = z0 - vs t + g t^2 / 2 = 0
    xl = x0 + v * math.cos(gam) * math.cos(chi) * t
    yl = y0 + v * math.cos(gam) * math.sin(chi) * t
    return np.array([xl, yl, t, math.hypot(xl, yl)])


# --------------------------------------------------------------------------------------
# Vacuum: closed-form projectile
# --------------------------------------------------------------------------------------

# (formulation, dtype, dt factor of the default, tolerance [m or s]).
# * inertial: position and velocity are polynomials of degree <= 2 and the coning is
#   rotated exactly, so RK4 + Hermite contact are exact up to rounding (measured 1e-12 m).
# * body: the body frame spins at |w| (up to ~50 rad/s), and RK4's phase error of that
#   rotation leaves up to 4 mm at the default dt 0.002 s (measured 3.97 mm at the GA corner
#   R = 7, P = Q = 3 rev/s; 0.94 mm at the sweet spot) and 0.23 mm at dt/2 (16x: h^4).
# * float32 body: ~2000 rounded position increments of ~5 cm on X ~ 50 m (ulp 3.8e-6 m)
#   add to the truncation error; measured 3.19 mm worst at the default dt. At dt = 0.001
#   rounding dominates (2.8 mm), so float32 body cannot reach 1 mm at any dt.
# * float32 inertial: measured 0.37 mm worst.
VACUUM_CASES = [
    ("inertial", jnp.float64, 1.0, 1e-9),
    ("inertial", jnp.float32, 1.0, 1e-3),
    ("body", jnp.float64, 0.5, 1e-3),
    ("body", jnp.float64, 1.0, 5e-3),
    ("body", jnp.float32, 1.0, 5e-3),
]


@pytest.mark.parametrize("form, dtype, dt_factor, tol", VACUUM_CASES)
def test_vacuum_matches_closed_form(form, dtype, dt_factor, tol):
    r = _run(VAC_DESIGNS, form, dtype, model="vacuum", dt=DT[form] * dt_factor, record=True)
    assert r.distance.dtype == np.dtype(dtype)
    assert np.all(r.landed)
    got = np.stack([r.x, r.y, r.flight_time, r.distance], axis=1).astype(np.float64)
    want = np.stack([_closed_form(x) for x in VAC_DESIGNS])
    err = np.abs(got - want)
    print(f"\nvacuum {form} {np.dtype(dtype).name} dt={DT[form] * dt_factor}: worst {np.max(err):.3e}")
    assert np.max(err) < tol, f"{form} {np.dtype(dtype).name} dt={DT[form] * dt_factor}: worst {np.max(err):.3e}\n{err}"


def test_vacuum_spin_does_not_matter_inertial():
    # Same gamma, chi; different attitude and rates: identical landing in vacuum (inertial: exact).
    xs = np.stack(
        [
            design(gamma=35, chi=5, yaw=a, pitch=b, roll=c, p=p, q=q, r=r)
            for a, b, c, p, q, r in [(0, 0, 0, 0, 0, 0), (40, -50, 30, 3, -2, 7), (-20, 10, -40, -1, 3, -4)]
        ]
    )
    r = _run(xs, "inertial", model="vacuum", record=True)
    np.testing.assert_allclose(r.distance, r.distance[0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(r.flight_time, r.flight_time[0], rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------
# Quaternion norm (body formulation, no projection)
# --------------------------------------------------------------------------------------


def _qnorm_drift(r, i):
    _, y = _valid(r.trajectory, i)
    return float(np.max(np.abs(np.linalg.norm(y[:, 9:13], axis=1) - 1.0)))


def test_quaternion_norm_stays_one():
    r = _aero_body(AERO_DESIGNS)
    drift = np.array([_qnorm_drift(r, i) for i in range(len(AERO_DESIGNS))])
    # Sweet spot (measured 4.9e-8): the brief's bound.
    assert drift[I_SWEET] < 1e-7, drift
    # RK4 shrinks the norm by ~(|w| h / 2)^6 / 144 per step: at the GA corner R = 7, P = Q = 3 rev/s
    # (|w| = 51 rad/s) that is ~2.6e-7 over the flight (measured 4.6e-7).
    assert np.max(drift) < 1e-6, drift


def test_quaternion_norm_drift_is_rk4_truncation():
    # Halving dt divides the drift by ~2^5 (measured 32): truncation, not a formula error.
    d1 = _run(VAC_DESIGNS, "body", model="vacuum", record=True)
    d2 = _run(VAC_DESIGNS, "body", model="vacuum", dt=DT["body"] * 0.5, record=True)
    for i in (0, 1, 5):
        a, b = _qnorm_drift(d1, i), _qnorm_drift(d2, i)
        assert a / b > 20, (i, a, b)


# --------------------------------------------------------------------------------------
# Conserved quantities without aerodynamics
# --------------------------------------------------------------------------------------


def _dcm(y):
    """quat_to_dcm of every recorded state (full, fixed-shape trajectory: one compile)."""
    return np.asarray(jax.jit(rotations.quat_to_dcm)(jnp.asarray(y[..., 9:13])))


def _body_invariants(x, y, c):
    il, it, m = _inertia(x)
    hb = np.stack([il * y[:, 6], il * y[:, 7], it * y[:, 8]], axis=-1)
    h = np.einsum("nij,nj->ni", c, hb)
    ve = np.einsum("nij,nj->ni", c, y[:, 3:6])
    e = (
        0.5 * m * np.sum(ve**2, 1)
        - m * COND.g * y[:, 2]
        + 0.5 * (il * (y[:, 6] ** 2 + y[:, 7] ** 2) + it * y[:, 8] ** 2)
    )
    return h, e


def _rel_drift(h, e):
    dh = np.max(np.linalg.norm(h - h[0], axis=1)) / max(np.linalg.norm(h[0]), 1e-12)
    de = np.max(np.abs(e - e[0])) / abs(e[0])
    return dh, de


def test_conservation_body():
    r1 = _run(VAC_DESIGNS, "body", model="vacuum", record=True)
    r2 = _run(VAC_DESIGNS, "body", model="vacuum", dt=DT["body"] * 0.5, record=True)
    c1, c2 = _dcm(r1.trajectory.y), _dcm(r2.trajectory.y)

    def drift(r, c, i):
        v = r.trajectory.valid[i]
        return _rel_drift(*_body_invariants(VAC_DESIGNS[i], r.trajectory.y[i][v], c[i][v]))

    for i in range(len(VAC_DESIGNS)):
        dh1, de1 = drift(r1, c1, i)
        dh2, de2 = drift(r2, c2, i)
        # RK4 damps the body-frame rotation of the velocity and of (P, Q): not exactly
        # conservative. Measured worst at the default dt: dH 1.1e-6, dE 1.5e-5 (R = 7,
        # P = Q = 3 rev/s); sweet spot 8.3e-8, 2.9e-6.
        assert dh1 < 3e-6 and de1 < 5e-5, (i, dh1, de1)
        # ... and it is truncation: halving dt gains ~2^5 (measured 26-32).
        if dh1 > 1e-9:
            assert dh1 / dh2 > 16, (i, dh1, dh2)
        if de1 > 1e-9:
            assert de1 / de2 > 16, (i, de1, de2)
    dh_s, de_s = drift(r1, c1, 0)
    assert dh_s < 2e-7 and de_s < 6e-6


def test_conservation_inertial():
    r = _run(VAC_DESIGNS, "inertial", model="vacuum", record=True)
    for i, x in enumerate(VAC_DESIGNS):
        il, it, m = _inertia(x)
        _, y = _valid(r.trajectory, i)
        h, n = y[:, 6:9], y[:, 9:12]
        hn = np.sum(h * n, axis=1)
        hmag = np.linalg.norm(h[0])
        spin = it * float(_si(x)[V.index("r")])
        e_rot = 0.5 * (np.sum(h**2, 1) - hn**2) / il + 0.5 * hn**2 / it
        e = 0.5 * m * np.sum(y[:, 3:6] ** 2, 1) - m * COND.g * y[:, 2] + e_rot
        scale = max(hmag, 1e-12)
        assert np.max(np.linalg.norm(h - h[0], axis=1)) <= 1e-12 * scale  # dH/dt = 0 exactly
        assert np.max(np.abs(hn - spin)) <= 1e-11 * scale, (i, np.max(np.abs(hn - spin)))  # H.n = I_T R
        assert np.max(np.abs(np.linalg.norm(n, axis=1) - 1)) < 1e-12
        assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-12


# --------------------------------------------------------------------------------------
# Torque-free spin (vacuum)
# --------------------------------------------------------------------------------------

SPIN_DESIGNS = np.stack([design(p=1.0, q=-0.5, r=5.0), design(yaw=20, pitch=-30, roll=40, p=-2.0, q=1.5, r=3.0)])


def test_torque_free_body_rates():
    # P' = -lam Q, Q' = lam P, lam = R (I_T/I_L - 1); R constant. RK4's phase error per step
    # is (lam h)^5 / 120, so dt = 1e-4 over 1 s is needed for < 1e-8 (measured 1.1e-10).
    r = _run(SPIN_DESIGNS, "body", model="vacuum", dt=1e-4, t_max=1.0, record=True, chunk=2)
    assert not np.any(r.landed)
    dcm = _dcm(r.trajectory.y)
    for i, x in enumerate(SPIN_DESIGNS):
        il, it, _ = _inertia(x)
        p0, q0, r0 = (float(v) for v in _si(x)[5:8])
        lam = r0 * (it / il - 1.0)
        t, y = _valid(r.trajectory, i)
        assert t[-1] > 0.99
        p = p0 * np.cos(lam * t) - q0 * np.sin(lam * t)
        q = p0 * np.sin(lam * t) + q0 * np.cos(lam * t)
        assert np.max(np.abs(y[:, 6] - p)) < 1e-8
        assert np.max(np.abs(y[:, 7] - q)) < 1e-8
        assert np.max(np.abs(y[:, 8] - r0)) < 1e-12
        # The symmetry axis cones about the fixed H at |H| / I_L.
        c = dcm[i][r.trajectory.valid[i]]
        hvec = c[0] @ np.array([il * p0, il * q0, it * r0])
        n = c[:, :, 2]
        assert np.max(np.abs(n - _coning(n[0], hvec, il, t))) < 1e-9


def _coning(n0, hvec, il, t):
    k = hvec / np.linalg.norm(hvec)
    ang = (np.linalg.norm(hvec) / il * t)[:, None]
    return n0 * np.cos(ang) + np.cross(k, n0) * np.sin(ang) + k * np.dot(k, n0) * (1 - np.cos(ang))


def test_torque_free_coning_inertial_exact_at_default_dt():
    r = _run(VAC_DESIGNS, "inertial", model="vacuum", record=True)
    for i, x in enumerate(VAC_DESIGNS):
        il, _, _ = _inertia(x)
        t, y = _valid(r.trajectory, i)
        if np.linalg.norm(y[0, 6:9]) == 0:
            continue
        assert np.max(np.abs(y[:, 9:12] - _coning(y[0, 9:12], y[0, 6:9], il, t))) < 1e-11


# --------------------------------------------------------------------------------------
# Observed order of RK4 (aerodynamics on)
# --------------------------------------------------------------------------------------


def _state_at(form, dt, t_end=2.0):
    """State at t_end of the sweet-spot throw. At the default dt this reads the trajectory of
    the shared (t_max = 12 s) runner; other steps use a t_max = t_end runner."""
    if dt == DT[form]:
        r = _run(V.SWEET_SPOT, form, record=True)
    else:
        r = _run(V.SWEET_SPOT, form, dt=dt, t_max=t_end, record=True, chunk=1)
    k = int(round(t_end / dt))
    assert abs(r.trajectory.t[0, k] - t_end) < 1e-9 and r.trajectory.valid[0, k]
    return r.trajectory.y[0, k, :6]


@pytest.mark.parametrize("form, dts", [("body", (0.004, 0.002, 0.001)), ("inertial", (0.02, 0.01, 0.005))])
def test_observed_rk4_order(form, dts):
    # Sweet spot over 0-2 s. Measured: body 3.94, 3.97; inertial 3.74, 3.90.
    # (Throws that wobble across many AoA nodes of the piecewise-linear table show lower
    # observed orders, e.g. 1.1-2.7: the right-hand side is only C0 in the AoA.)
    fine = _state_at(form, dts[-1] / 16)
    e = [float(np.max(np.abs(_state_at(form, dt) - fine))) for dt in dts]
    orders = [math.log2(e[i] / e[i + 1]) for i in range(2)]
    print(f"\n{form}: errors {e}, observed orders {orders}")
    assert all(3.5 <= o <= 4.6 for o in orders), (e, orders)


def test_not_landed_by_t_max():
    # (shares compiled runners with the order test)
    r = _run(V.SWEET_SPOT, "body", dt=0.004, t_max=2.0, record=True, chunk=1)
    assert not np.any(r.landed)
    assert np.all(np.isnan(r.distance))
    assert not np.any(r.in_sector)
    np.testing.assert_allclose(r.flight_time, 2.0, atol=1e-9)
    i = _run(V.SWEET_SPOT, "inertial", dt=0.02, t_max=2.0, record=True, chunk=1)
    assert not np.any(i.landed) and np.all(np.isnan(i.distance))
    w = _run(AERO_DESIGNS[:3], "inertial", t_max=1.0, loop=While())
    assert not np.any(w.landed) and np.all(np.isnan(w.distance))
    np.testing.assert_allclose(w.flight_time, 1.0, atol=1e-9)


# --------------------------------------------------------------------------------------
# Mirror symmetry
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("form", ["body", "inertial"])
def test_mirror_symmetry(form):
    xs = AERO_DESIGNS[[I_SWEET, I_SMOOTH2, I_WOBBLE, I_CORNER]]
    a = _run(xs, form, record=True)
    b = _run(np.stack([_mirror(x) for x in xs]), form, cond=MIRROR_COND, record=True)
    assert np.all(a.landed) and np.all(b.landed)
    assert np.max(np.abs(a.y)) > 1.0  # the lateral offset is not trivially zero
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.y, -a.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.distance, a.distance, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.flight_time, a.flight_time, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------
# jit / vmap / grad / loop consistency
# --------------------------------------------------------------------------------------

FIELDS = ("distance", "x", "y", "flight_time", "landed", "in_sector", "g1", "max_height", "release_aoa_deg")
FIVE = AERO_DESIGNS[[I_SWEET, I_SMOOTH2, I_WOBBLE, I_OUT_POS, I_CORNER]]


def _assert_flights_close(a, b, rtol=1e-12, atol=1e-12):
    for f in FIELDS:
        np.testing.assert_allclose(
            np.asarray(getattr(a, f)), np.asarray(getattr(b, f)), rtol=rtol, atol=atol, err_msg=f
        )


def test_jit_equals_unjitted():
    x = jnp.asarray(V.SWEET_SPOT)
    eager = throw.simulate(x, solver=BODY)
    single = _runner("body", batched=False)(x, COND)
    _assert_flights_close(single, eager)


def test_vmap_equals_loop():
    batched = _aero_body(FIVE)
    single = _runner("body", batched=False)
    for i, x in enumerate(FIVE):
        _assert_flights_close(_row(batched, i), single(jnp.asarray(x), COND))


@pytest.mark.parametrize("form", ["body", "inertial"])
def test_scan_equals_while(form):
    s = _run(FIVE, form, record=True)
    w = _run(FIVE, form, loop=While())
    _assert_flights_close(s, w)


@functools.cache
def _value_and_grad():
    return jax.jit(jax.value_and_grad(lambda x: throw.simulate(x, solver=BODY).distance))


def test_grad_value_equals_simulate():
    v, g = _value_and_grad()(jnp.asarray(V.SWEET_SPOT))
    d = _aero_body(V.SWEET_SPOT).distance[0]
    np.testing.assert_allclose(float(v), d, rtol=1e-12)
    assert np.all(np.isfinite(np.asarray(g)))


RANGE = V.GA_HIGH - V.GA_LOW


@pytest.mark.parametrize("which", [I_SWEET, I_SMOOTH2])
def test_grad_matches_finite_differences(which):
    # Central differences, step 3e-6 of each variable's GA range. The discrete map has tiny
    # kinks wherever an RK4 stage crosses a node of the piecewise-linear AoA table, so the
    # AD slope varies by up to ~1e-4 (relative) from piece to piece; steps of 1e-4 of the
    # range average over several pieces (measured rel. error 1.2e-4 at the sweet spot,
    # 3.6e-4 at the second design) while 3e-6 resolves the local piece (6e-7, 1.6e-5).
    x = AERO_DESIGNS[which]
    _, g = _value_and_grad()(jnp.asarray(x))
    g = np.asarray(g)
    assert np.all(np.isfinite(g))
    h = 3e-6 * RANGE
    steps = np.diag(h)
    d = _aero_body(np.concatenate([x + steps, x - steps])).distance
    fd = (d[:14] - d[14:]) / (2 * h)
    err = np.abs(g - fd)
    tol = 1e-4 * np.abs(fd) + 1e-5 / RANGE  # 1e-5 m over a full GA range
    bad = {V.NAMES[i]: (g[i], fd[i]) for i in np.nonzero(err > tol)[0]}
    assert not bad, bad
    # every variable matters (no silently dropped dependency)
    assert np.all(np.abs(fd) * RANGE > 1e-3)


def test_jacfwd_while_equals_grad_scan():
    x = jnp.asarray(V.SWEET_SPOT)
    _, g = _value_and_grad()(x)
    jf = jax.jit(jax.jacfwd(lambda x: throw.simulate(x, solver=BODY, loop=While()).distance))(x)
    np.testing.assert_allclose(np.asarray(jf), np.asarray(g), rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------------------
# Degenerate flow directions
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["smooth", "seo2014"])
def test_aero_forces_degenerate_directions(method):
    model = aero.default_model(method=method)
    x_si = _si(V.SWEET_SPOT)
    curve = aero.prepare(model, x_si)
    w = x_si[V.index("w")]
    n = jnp.array([0.0, 0.0, 1.0])

    def fm(v):
        f, m, a = aero.aero_forces_moments(model, curve, v, n, 1.225, w)
        return jnp.concatenate([f, m]), a

    weights = jnp.array([1.0, -2.0, 3.0, 0.5, 1.5, -1.0])

    @jax.jit
    def evaluate(v):
        out, a = fm(v)
        grad = jax.grad(lambda v: jnp.sum(fm(v)[0] * weights))(v)
        return out, a, grad, jax.jacfwd(lambda v: fm(v)[0])(v)

    cases = {
        "along +n (AoA 90)": ([0.0, 0.0, 26.0], 90.0),
        "along -n (AoA -90)": ([0.0, 0.0, -26.0], -90.0),
        "in plane (AoA 0)": ([26.0, 0.0, 0.0], 0.0),
        "in plane, oblique (AoA 0)": ([10.0, -20.0, 0.0], 0.0),
        "zero velocity": ([0.0, 0.0, 0.0], 0.0),
    }
    for name, (v, alpha) in cases.items():
        v = jnp.asarray(v)
        out, a, grad, jac = (np.asarray(t) for t in evaluate(v))
        assert np.all(np.isfinite(out)), name
        assert abs(float(a) - alpha) < 1e-6, (name, float(a))
        assert np.all(np.isfinite(grad)), name
        assert np.all(np.isfinite(jac)), name
        if name == "zero velocity":
            np.testing.assert_allclose(np.asarray(out), 0.0, atol=1e-12)
        if name.startswith("along"):  # pure drag along the axis: CD(90) q S
            cd90 = float(aero.coefficients(model, curve, 90.0)[0])
            q_s = 0.5 * 1.225 * math.pi * (float(w) / 2) ** 2 * 26.0**2
            np.testing.assert_allclose(float(out[2]), -math.copysign(cd90 * q_s, float(v[2])), rtol=1e-9)
        if method == "smooth":  # physically sized derivatives (N per m/s), not just finite
            assert np.max(np.abs(jac)) < 10.0, name


def test_disc_perpendicular_to_flight_path():
    gam = V.SWEET_SPOT[0]
    x = design(chi=0, yaw=0, pitch=gam - 90.0, roll=0, p=0, q=0)
    r = _aero_body(x)
    assert abs(abs(float(r.release_aoa_deg[0])) - 90.0) < 1e-6
    assert bool(r.landed[0]) and np.isfinite(r.distance[0]) and r.distance[0] > 5
    v, g = _value_and_grad()(jnp.asarray(x))
    assert np.isfinite(float(v)) and np.all(np.isfinite(np.asarray(g)))


# --------------------------------------------------------------------------------------
# Sector flag (eqs 19-20)
# --------------------------------------------------------------------------------------


def test_sector_flag():
    r = _aero_body(AERO_DESIGNS)
    assert np.all(r.landed)
    g1 = math.tan(math.radians(34.92 / 2)) * r.x - np.abs(r.y)
    np.testing.assert_allclose(r.g1, g1, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.in_sector, r.landed & (g1 > 0))
    np.testing.assert_allclose(r.distance, np.hypot(r.x, r.y), rtol=1e-15)  # eq (17)
    assert r.in_sector[I_SWEET] and not r.in_sector[I_OUT_POS] and not r.in_sector[I_OUT_NEG]
    assert r.y[I_OUT_NEG] < 0 < r.y[I_OUT_POS]


# --------------------------------------------------------------------------------------
# Stall hysteresis
# --------------------------------------------------------------------------------------

HYST = AERO_DESIGNS[[I_SWEET, I_STALL, I_NOSTALL]]


def test_hysteresis_never_separating_equals_plain():
    plain = _aero_body(HYST)
    h90 = _run(HYST, "body", model="hyst90")
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(h90, f), getattr(plain, f), err_msg=f)


def test_hysteresis_changes_only_stalling_throws():
    plain = _aero_body(HYST)
    hyst = _run(HYST, "body", model="hyst")
    m = _model("hyst")
    for i, x in enumerate(HYST):
        stall = float(aero.prepare(m, _si(x)).stall_deg)
        _, y = _valid(plain.trajectory, i)
        aoa = np.degrees(np.arctan2(y[:, 5], np.hypot(y[:, 3], y[:, 4])))
        reaches = np.max(np.abs(aoa)) > stall
        if i == 1:  # pitch 40: released below stall, |AoA| rises past it during the flight
            assert abs(aoa[0]) < stall < np.max(np.abs(aoa)), (aoa[0], stall)
            assert abs(hyst.distance[i] - plain.distance[i]) > 0.01, (hyst.distance[i], plain.distance[i])
        else:  # never reaches stall: identical flight
            assert not reaches, (i, np.max(np.abs(aoa)), stall)
            for f in FIELDS:
                np.testing.assert_array_equal(getattr(hyst, f)[i], getattr(plain, f)[i], err_msg=f)


def test_threshold_crossing_of_a_quadratic_aoa_is_exact():
    """|AoA| through the last three step ends is interpolated by a quadratic: for |AoA| that
    is a quadratic in time the crossing is exact, and a crossing between two step ends on
    the same side of the threshold (a graze) is found; the first step uses the chord."""
    from discus_jax.throw import _threshold_crossing

    def crossing(b, c, a0, thr, quadratic=True):
        q = lambda s: a0 + b * s + c * s * s  # noqa: E731
        args = [jnp.asarray(v, jnp.float64) for v in (q(-1.0), q(0.0), q(1.0), thr)]
        s, graze = _threshold_crossing(*args, jnp.asarray(quadratic))
        return float(s), bool(graze)

    # rising through the stall angle (attached): the root of a0 + b s + c s^2 = thr
    b, c, a0, thr = 3.0, -0.8, 28.5, 30.0
    want = (-b + np.sqrt(b * b - 4 * c * (a0 - thr))) / (2 * c)
    s, graze = crossing(b, c, a0, thr)
    assert not graze and s == pytest.approx(want, abs=1e-12) and abs(s - 0.5) < 0.5
    # a graze: both ends below 30 deg, the peak 30.25 deg at s = 0.5; the first root is 0.5 - √(1/8)
    s, graze = crossing(2.0, -2.0, 29.75, 30.0)
    assert graze and s == pytest.approx(0.5 - np.sqrt(0.125), abs=1e-12)
    # the same bump peaking below the threshold: no crossing
    s, graze = crossing(2.0, -2.0, 29.0, 30.0)
    assert not graze
    # separated, |AoA| dipping below the reattachment angle and back: a graze from above
    s, graze = crossing(-2.0, 2.0, 25.2, 25.0)
    assert graze and s == pytest.approx(0.5 - np.sqrt(0.25 - 0.1), abs=1e-12)
    # a crossing on the first step (no earlier point): the chord's linear estimate
    s, graze = crossing(3.0, -0.8, 28.5, 30.0, quadratic=False)
    assert not graze and s == pytest.approx((30.0 - 28.5) / (3.0 - 0.8), abs=1e-12)


def test_euler_quaternion_dcm_round_trip():
    """Eqs (1)-(4) then the DCM of eq (15) give back the Euler angles, and the DCM is a rotation."""
    from discus_jax.rotations import dcm_to_euler, euler_to_quat, quat_to_dcm

    rng = np.random.default_rng(5)
    yaw = rng.uniform(-3.0, 3.0, 50)
    pitch = rng.uniform(-1.5, 1.5, 50)
    roll = rng.uniform(-3.0, 3.0, 50)
    q = euler_to_quat(jnp.asarray(yaw), jnp.asarray(pitch), jnp.asarray(roll))
    np.testing.assert_allclose(np.linalg.norm(np.asarray(q), axis=-1), 1.0, atol=1e-14)
    m = quat_to_dcm(q)
    np.testing.assert_allclose(
        np.asarray(m @ jnp.swapaxes(m, -1, -2)), np.broadcast_to(np.eye(3), (50, 3, 3)), atol=1e-13
    )
    back = dcm_to_euler(m)
    for a, b in zip(back, (yaw, pitch, roll)):
        np.testing.assert_allclose(np.asarray(a), b, atol=1e-12)


def test_step_rule_ladder():
    """The default rule: the largest step h_base 2^k <= h_max with (ω⊥ + M_ref / (I_T R)) h <= turn_rad,
    halved once per factor 4 of the table's severity."""
    rule = step_rule.AUTO_STEP
    cond = Conditions()
    rev = 2 * np.pi
    r = 6.0  # rev/s
    xs = V.to_si(jnp.asarray(V.design(r=r)))
    w = float(xs[V.index("w")])
    m_ref = 0.5 * cond.rho * cond.speed**2 * np.pi * w**2 / 4 * w * rule.cm_moment
    prec = m_ref / (float(xs[V.index("i_t")]) * r * rev)
    for h_want in (0.02, 0.01, 0.005):
        for side, expect in ((-1, h_want), (1, h_want / 2)):  # just inside / outside its threshold
            wperp = rule.turn_rad / h_want - prec + side * 1e-3
            x = V.design(r=r, p=wperp / rev / np.sqrt(2), q=-wperp / rev / np.sqrt(2))
            h = float(step_rule.step_for(V.to_si(jnp.asarray(x)), cond, rule))
            assert h == pytest.approx(expect), (h_want, side, wperp, h)
    # a discus that barely spins tumbles: h_base halved min(ceil(log2 τ), 2) times, τ = sqrt(I_L M) / (I_T |R|)
    assert rule.tumble_halvings == 2
    for r_slow in (0.5, 0.25, 0.1, 0.0):
        xs_slow = V.to_si(jnp.asarray(V.design(r=r_slow, p=0.0, q=0.0)))
        i_l = float(V.longitudinal_inertia(xs_slow, cond))
        tau = np.sqrt(i_l * m_ref) / max(float(xs_slow[V.index("i_t")]) * r_slow * rev, 1e-30)
        assert float(step_rule.release_rates(xs_slow, cond, rule).tumble) == pytest.approx(tau, rel=1e-9)
        want = max(rule.h_base / 2 ** min(math.ceil(math.log2(tau)), rule.tumble_halvings), rule.h_min)
        assert float(step_rule.step_for(xs_slow, cond, rule)) == pytest.approx(want), r_slow
        for cap in (0, 1, 3):
            want = max(rule.h_base / 2 ** min(math.ceil(math.log2(tau)), cap), rule.h_min)
            got = float(step_rule.step_for(xs_slow, cond, rule._replace(tumble_halvings=cap)))
            assert got == pytest.approx(want), (r_slow, cap)
    assert float(step_rule.step_for(V.to_si(jnp.asarray(V.design(r=0.0))), cond, rule)) == rule.h_base / 4
    slow = V.design(r=0.5, p=0.0, q=0.0)
    # a table twice as sharp (σ = 2) halves every step; 5x sharper (σ in (4, 16]) quarters it
    for factor, div in ((1.0, 1), (2.0, 2), (5.0, 4)):
        sharp = rule._replace(kink_ref=rule.kink_ref / factor)
        for x in (V.design(r=6.0), slow):
            xs = V.to_si(jnp.asarray(x))
            want = float(step_rule.step_for(xs, cond, rule)) / div
            assert float(step_rule.step_for(xs, cond, sharp)) == pytest.approx(want)
    with pytest.raises(ValueError, match="valid values"):
        throw.simulate(V.SWEET_SPOT, solver=BodyRK4(dt=step_rule.AUTO_STEP))
    with pytest.raises(ValueError, match="valid values"):
        throw.simulate(V.SWEET_SPOT, solver=InertialLawsonRK4(step="fast"))
    with pytest.raises(ValueError, match="tumble_halvings"):
        throw.simulate(V.SWEET_SPOT, solver=InertialLawsonRK4(step=step_rule.AUTO_STEP._replace(tumble_halvings=-1)))
    with pytest.raises(ValueError, match="power of 2"):
        throw.simulate(V.SWEET_SPOT, solver=InertialLawsonRK4(step=step_rule.StepRule(0.003, 0.02, 0.04)))


def test_auto_step_respects_t_max_and_records():
    """A per-throw step keeps 'not landed by t_max' exact, in both loop drivers."""
    x = jnp.asarray(V.SWEET_SPOT)
    for loop in (Scan(), While()):
        fl = throw.simulate(x, t_max=1.0, loop=loop)
        assert not bool(fl.landed) and np.isnan(float(fl.distance))
        assert float(fl.flight_time) == pytest.approx(1.0, abs=1e-9)
    fl = throw.simulate(x, record=True)
    tr = fl.trajectory
    assert float(tr.t[1] - tr.t[0]) == pytest.approx(step_rule.AUTO_STEP.h_max)
    n_valid = int(np.sum(np.asarray(tr.valid)))
    assert abs(n_valid * step_rule.AUTO_STEP.h_max - float(fl.flight_time)) < step_rule.AUTO_STEP.h_max


def test_vacuum_flight_time_and_expected_steps():
    """The batch's cost estimate: vacuum flight time (closed form) over the throw's step."""
    for x in VAC_DESIGNS:
        xs = V.to_si(jnp.asarray(x))
        t = float(step_rule.vacuum_flight_time(xs, COND))
        assert t == pytest.approx(_closed_form(x)[2], rel=1e-12)
        h = float(step_rule.step_for(xs, COND))
        assert float(step_rule.expected_steps(xs, COND, step_rule.AUTO_STEP)) == pytest.approx(t / h, rel=1e-12)
        assert float(step_rule.expected_steps(xs, COND, 0.002)) == pytest.approx(t / 0.002, rel=1e-12)


def test_rotate_about_equals_matrix_exponential():
    """Rodrigues on Vec3 components (the Lawson step's E(τ) v) against expm(τ [ω×]) v."""
    from jax.scipy.linalg import expm

    from discus_jax.vec3 import Vec3

    rng = np.random.default_rng(5)
    for scale in (0.0, 1e-6, 1.0, 80.0):
        om, v = rng.normal(size=3) * scale, rng.normal(size=3)
        for tau in (0.0025, 0.02, 0.1):
            k = np.array([[0, -om[2], om[1]], [om[2], 0, -om[0]], [-om[1], om[0], 0]])
            want = np.asarray(expm(jnp.asarray(tau * k))) @ v
            a, b = rotations.rodrigues_coefficients(jnp.sum(jnp.asarray(om) ** 2), tau)
            got = rotations.rotate_about(Vec3.of(jnp.asarray(om)), a, b, Vec3.of(jnp.asarray(v))).array()
            np.testing.assert_allclose(np.asarray(got), want, atol=1e-12)
            back = rotations.rotate_about(Vec3.of(jnp.asarray(om)), -a, b, Vec3.of(jnp.asarray(want))).array()
            np.testing.assert_allclose(np.asarray(back), v, atol=1e-12)
            np.testing.assert_allclose(
                np.asarray(rotations.axis_angle_matrix(jnp.asarray(om), tau)) @ v, want, atol=1e-12
            )


def test_grad_through_default_solver_scan():
    """jax.grad through simulate's scan loop with the default solver (InertialLawsonRK4, per-throw
    step) is the exact derivative of the discrete map: it equals forward mode on the while loop."""
    x = jnp.asarray(V.SWEET_SPOT)
    v, g = jax.jit(jax.value_and_grad(lambda x: throw.simulate(x).distance))(x)
    jf = jax.jit(jax.jacfwd(lambda x: throw.simulate(x, loop=While()).distance))(x)
    assert np.all(np.isfinite(np.asarray(g))) and np.any(np.asarray(g) != 0)
    np.testing.assert_allclose(np.asarray(jf), np.asarray(g), rtol=1e-9, atol=1e-12)
    assert float(v) == pytest.approx(float(throw.simulate(x, loop=While()).distance), abs=1e-12)


# --------------------------------------------------------------------------------------
# Impossible physics: never a landed distance (issue 13)
# --------------------------------------------------------------------------------------


def test_unresolvable_throws_are_never_landed():
    """Rates or drag that the step cannot resolve give resolved = False, landed = False and NaN
    distance, never a distance (nor a landing at t = 0); a human throw is resolved."""
    from discus_jax.batch import make_batch_simulator

    cases = [
        ("r = 1e6 rev/s", V.design(r=1e6), COND, None),
        ("p = 1e4 rev/s", V.design(p=1e4), COND, None),
        ("speed 1e4 m/s", V.SWEET_SPOT, Conditions(speed=1e4), None),
        ("speed 1e6 m/s", V.SWEET_SPOT, Conditions(speed=1e6), None),
        ("rho 1e6", V.SWEET_SPOT, Conditions(rho=1e6), None),
        ("body, r = 200 rev/s", V.design(r=200), COND, BODY),
        ("body, r = 1000 rev/s", V.design(r=1000), COND, BODY),
    ]
    for label, x, cond, solver in cases:
        fl = throw.simulate(jnp.asarray(x), cond, solver=solver, loop=While())
        assert not bool(fl.resolved), label
        assert not bool(fl.landed) and not bool(fl.in_sector), label
        assert np.isnan(float(fl.distance)), label
    for solver in (None, BODY):
        fl = throw.simulate(jnp.asarray(V.SWEET_SPOT), solver=solver, loop=While())
        assert bool(fl.resolved) and bool(fl.landed) and float(fl.distance) > 70
    # the batch path flags and counts them alike; the GA box is always resolved
    X = np.concatenate([np.stack([V.design(r=1e6), V.design(p=1e4)]), random_ga(30)])
    b = make_batch_simulator(backend=XLA(chunk=8))(X)
    resolved, landed = np.asarray(b.resolved), np.asarray(b.landed)
    assert int(np.sum(~resolved)) == 2 and not np.any(resolved[:2]) and np.all(resolved[2:])
    assert not np.any(landed[:2]) and np.all(np.isnan(np.asarray(b.distance)[:2])) and np.all(landed[2:])


def random_ga(n, seed=3):
    return np.random.default_rng(seed).uniform(V.GA_LOW, V.GA_HIGH, size=(n, V.N_VARS))


@pytest.mark.parametrize(
    "field, value, text",
    [
        ("speed", 41.0, "speed = 41 m/s: valid range is (0, 40] m/s"),
        ("rho", 2.5, "rho = 2.5 kg/m^3: valid range is (0, 2] kg/m^3"),
        ("g", 0.1, "g = 0.1 m/s^2: valid range is (0.5, 30] m/s^2"),
        ("g", 100.0, "g = 100 m/s^2: valid range is (0.5, 30] m/s^2"),
        ("wind", (40.0, 0.0, 0.0), "valid range is [0, 30] m/s"),
        ("release", (1.0, 1.0, -5.0), "valid range is [-3, 0) m"),
        ("release", (50.0, 1.0, -1.6), "X = 50 m: valid range is [-10, 10] m"),
    ],
)
def test_conditions_physical_envelope(field, value, text):
    with pytest.raises(V.InputError, match=None) as e:
        dataclasses.replace(COND, **{field: value}).validate()
    assert text in str(e.value) and field in str(e.value)
    COND.validate()  # the seed's conditions are inside


@pytest.mark.parametrize("name, value", [("p", 10.5), ("q", -11.0), ("r", 30.5), ("r", 1e6)])
def test_design_rates_physical_envelope(name, value):
    with pytest.raises(V.InputError) as e:
        V.validate_design(V.design(**{name: value}))
    lim = "[-30, 30]" if name == "r" else "[-10, 10]"
    assert f"{name} = {value:g} rev/s: valid range is {lim} rev/s" in str(e.value)
    V.validate_design(V.design(**{name: -value / abs(value) * (9.9 if name != "r" else 29.9)}))
