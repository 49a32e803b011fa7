"""The logarithmic wind profile (``Conditions(wind_profile="log", wind_height=H, roughness=z0)``), float64.

``u(h) = u_ref ln(h / z0) / ln(H / z0)`` at height ``h = -Z_E``, none below z0. Checks:

* an analytic limit: a throw that stays below z0 feels no wind at all, so it flies the
  still-air throw exactly;
* the other limit, z0 -> 0: the profile tends to the constant wind as ``1 / ln(H / z0)``,
  and so does the landing point;
* the right-hand sides blow ``u(h)`` (both formulations) and the diffrax reference agrees
  with the RK4 simulator under the profile;
* validation names the field; ``run.json`` stores the profile; the native kernel does not
  run it (``Auto()`` falls back to XLA, ``Native()`` refuses).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import discus_jax as dj
from discus_jax import dynamics
from discus_jax.batch import Auto, Native, make_batch_simulator

WIND = (-4.0, 1.5, 0.0)


def _land(x, cond):
    fl = jax.jit(lambda x: dj.simulate(x, cond, loop=dj.While()))(jnp.asarray(x))
    assert bool(fl.landed)
    return np.array([float(fl.x), float(fl.y), float(fl.flight_time)])


def test_below_the_roughness_length_there_is_no_wind():
    x = dj.design(gamma=0.0, pitch=2.0, roll=0.0, p=0.0, q=0.0)  # a flat throw from 1.6 m: it only falls
    still = dj.Conditions(speed=6.0)
    log = dataclasses.replace(still, wind=WIND, wind_profile="log", wind_height=10.0, roughness=1.9)
    fl = jax.jit(lambda x: dj.simulate(x, log, record=True, t_max=3.0))(jnp.asarray(x))
    assert float(fl.max_height) < 1.9
    np.testing.assert_array_equal(_land(x, log), _land(x, still))
    const = dataclasses.replace(log, wind_profile="constant")
    assert np.abs(_land(x, const)[:2] - _land(x, still)[:2]).max() > 0.02  # the same wind, everywhere, moves it


def test_profile_tends_to_the_constant_wind_as_roughness_vanishes():
    x = dj.SWEET_SPOT
    const = dj.Conditions(wind=WIND)
    ref = _land(x, const)
    errs, logs = [], []
    for z0 in (1e-2, 1e-5, 1e-10, 1e-20):
        c = dataclasses.replace(const, wind_profile="log", wind_height=10.0, roughness=z0)
        errs.append(np.hypot(*(_land(x, c) - ref)[:2]))
        logs.append(np.log(10.0 / z0))
    errs, logs = np.array(errs), np.array(logs)
    assert np.all(np.diff(errs) < 0) and errs[-1] < 0.2 * errs[0]
    scaled = errs * logs  # the error is c / ln(H / z0)
    assert scaled.max() / scaled.min() < 1.1, scaled


def test_right_hand_sides_blow_the_profile():
    x_si = dj.to_si(jnp.asarray(dj.SWEET_SPOT))
    log = dj.Conditions(wind=WIND, wind_profile="log", wind_height=8.0, roughness=0.05)
    model = dj.default_model()
    for h in (0.02, 0.05, 1.3, 8.0, 25.0):
        k = np.log(max(h, 0.05) / 0.05) / np.log(8.0 / 0.05)
        const = dj.Conditions(wind=tuple(k * w for w in WIND))
        y = np.array(dynamics.inertial_initial_state(x_si, log))
        y[2] = -h
        a, _ = dynamics.inertial_rhs(jnp.asarray(y), dynamics.flight_params(x_si, log, model))
        b, _ = dynamics.inertial_rhs(jnp.asarray(y), dynamics.flight_params(x_si, const, model))
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)
        yb = np.array(dynamics.body_initial_state(x_si, log))
        yb[2] = -h
        a, _ = dynamics.body_rhs(jnp.asarray(yb), dynamics.flight_params(x_si, log, model))
        b, _ = dynamics.body_rhs(jnp.asarray(yb), dynamics.flight_params(x_si, const, model))
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)


def test_reference_agrees_under_the_profile():
    log = dj.Conditions(wind=WIND, wind_profile="log", wind_height=10.0, roughness=0.03)
    x = jnp.asarray(dj.SWEET_SPOT)
    fl, ref = dj.simulate(x, log, loop=dj.While()), dj.reference_flight(x, log)
    assert float(np.hypot(fl.x - ref.x, fl.y - ref.y)) < 0.01
    const = dj.reference_flight(x, dj.Conditions(wind=WIND))
    assert float(np.hypot(const.x - ref.x, const.y - ref.y)) > 0.05  # the profile matters


@pytest.mark.parametrize(
    "field, value, text",
    [
        ("wind_profile", "linear", "valid values are 'constant', 'log'"),
        ("wind_height", 0.0, "valid range is (0, 100] m"),
        ("wind_height", 150.0, "valid range is (0, 100] m"),
        ("roughness", 0.0, "valid range is (0, 2] m"),
        ("roughness", 12.0, "below wind_height"),
    ],
)
def test_profile_validation(field, value, text):
    with pytest.raises(dj.InputError) as e:
        dataclasses.replace(dj.Conditions(), **{field: value}).validate()
    assert text in str(e.value) and field in str(e.value)


def test_cli_flags_and_run_json(tmp_path, capsys):
    import json

    from discus_jax.cli import main
    from discus_jax.optimization import OptimizeConfig

    args = [
        "simulate",
        "--wind",
        *map(str, WIND),
        "--wind-profile",
        "log",
        "--wind-height",
        "10",
        "--roughness",
        "0.03",
    ]
    assert main([*args, "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = dj.simulate(jnp.asarray(dj.SWEET_SPOT), dj.Conditions(wind=WIND, wind_profile="log", wind_height=10.0))
    assert abs(got["distance_m"] - float(want.distance)) < 1e-9
    assert main(["simulate", "--wind-profile", "log", "--roughness", "20"]) == 2
    assert "--roughness = 20 m" in capsys.readouterr().err
    cfg = OptimizeConfig(conditions=dj.Conditions(wind=WIND, wind_profile="log", wind_height=6.0, roughness=0.1))
    d = json.loads(json.dumps(cfg.to_json()))
    assert d["conditions"]["wind_profile"] == "log" and d["conditions"]["roughness"] == 0.1
    assert OptimizeConfig.from_json(d) == cfg


def test_native_kernel_does_not_blow_the_profile():
    from discus_jax import native

    log = dj.Conditions(wind=WIND, wind_profile="log")
    why = native.unsupported_reason(dj.default_model(), conditions=log)
    assert why is not None and "log" in why
    assert native.unsupported_reason(dj.default_model(), conditions=dj.Conditions(wind=WIND)) is None
    sim = make_batch_simulator(log, dtype=jnp.float64, backend=Auto())
    assert sim.backend.name == "xla"
    fl = sim(np.stack([dj.SWEET_SPOT, dj.design(gamma=30.0)]))
    one = dj.simulate(jnp.asarray(dj.SWEET_SPOT), log)
    np.testing.assert_allclose(float(fl.distance[0]), float(one.distance), rtol=1e-12)
    with pytest.raises(ValueError, match="wind profile"):
        make_batch_simulator(log, dtype=jnp.float64, backend=Native())
