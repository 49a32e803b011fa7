"""Per-variable sensitivity (discus_jax.sensitivities): gradient against the simulated ± MC-range
losses, first-order variance shares against sampling, the CLI."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import sensitivities as S
from discus_jax import variables as V
from discus_jax.batch import make_batch_simulator
from discus_jax.solvers import InertialLawsonRK4

INTEG = dict(solver=InertialLawsonRK4(step=0.01), t_max=6.0)


@pytest.fixture(scope="module")
def sim():
    return make_batch_simulator(dtype=jnp.float64, **INTEG)


@pytest.fixture(scope="module")
def sens(sim):
    return S.sensitivity(V.SWEET_SPOT, sim, key=jax.random.key(0), n=400, m=100, **INTEG)


#: One display unit in Table 1 units: a gram is 0.001 kg; the others are Table 1's own.
DISPLAY_UNIT = {"mass": 0.001, "gamma": 1.0, "r": 1.0, "w": 1.0}


@pytest.mark.parametrize("name", DISPLAY_UNIT)
def test_displayed_gradient_is_metres_per_displayed_unit(sens, sim, name):
    """The gradient in its display unit (m/g for mass, m per Table 1 unit otherwise) is the distance
    one such unit of change makes, by a central difference of simulated throws over ±0.2 of it."""
    i, unit = V.index(name), DISPLAY_UNIT[name]
    x = np.tile(V.SWEET_SPOT, (2, 1))
    x[0, i] += 0.2 * unit
    x[1, i] -= 0.2 * unit
    d = np.asarray(sim(x).distance)
    per_unit = (d[0] - d[1]) / 0.4
    assert S.DISPLAY_UNITS[i] == ("m/g" if name == "mass" else f"m/({V.VARIABLES[i].unit})")
    np.testing.assert_allclose(sens.gradient[i] * S.DISPLAY_SCALE[i], per_unit, rtol=0.03, atol=1e-4)


def test_gradient_agrees_with_simulated_one_variable_errors(sens):
    gh = sens.gradient * V.MC_HALF_WIDTH
    central = 0.5 * (sens.loss_minus - sens.loss_plus)  # (D(x + h) - D(x - h)) / 2 = g h + O(h^3)
    scale = np.abs(gh).max()
    assert scale > 0.5  # some variable moves the distance by more than 0.5 m over its MC half-width
    big = np.abs(gh) > 0.1 * scale
    assert np.all(np.sign(central[big]) == np.sign(gh[big]))
    # the release angles curve over ±5 deg (third-order terms up to a third of g h); the rest is near linear
    np.testing.assert_array_less(np.abs(central - gh), 0.35 * np.abs(gh) + 0.02 * scale)
    near_linear = [V.index(n) for n in ("p", "q", "r", "i_t", "mass")]
    np.testing.assert_allclose(central[near_linear], gh[near_linear], rtol=0.05, atol=0.002)
    assert sens.order[0] == int(np.argmax(np.abs(gh)))


def test_variance_shares_against_sampling(sens):
    np.testing.assert_allclose(sens.share_linear.sum(), 1.0)
    big = sens.order[:4]
    # variable alone: sampled variance agrees with g_i^2 sigma_i^2 within sampling error and curvature
    for i in big:
        assert abs(sens.var_oat[i] - sens.var_linear[i]) < 4 * sens.var_oat_se[i] + 0.15 * sens.var_linear[i], i
    # all at once: the first-order sum agrees with the sampled total
    total = sens.var_linear.sum()
    assert abs(sens.var_total - total) < 4 * sens.var_total_se + 0.2 * total
    assert sens.samples_total == 400 and sens.samples_oat == 100


def test_cli_sensitivity_json_and_plot(tmp_path, capsys):
    from discus_jax.cli import main

    png = tmp_path / "s.png"
    argv = ["sensitivity", "--json", "--plot", str(png), "--mc-samples", "20", "--oat-samples", "4"]
    assert main(argv + ["--dt", "0.01", "--t-max", "6"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert png.stat().st_size > 0
    assert [r["name"] for r in doc["ranked"]] and len(doc["ranked"]) == V.N_VARS
    mass = next(r for r in doc["ranked"] if r["name"] == "mass")
    assert mass["gradient_unit"] == "m/g"
    assert doc["variance_sampled_m2"]["value"] > 0
    assert doc["gradient_backend"] == "native"  # auto on a CPU: the kernel's tangents


def test_cli_sensitivity_bad_input(tmp_path, capsys):
    from discus_jax.cli import main

    assert main(["sensitivity", "--mc-samples", "1"]) == 2
    assert "--mc-samples = 1" in capsys.readouterr().err
    assert main(["sensitivity", "--plot", str(tmp_path / "no" / "p.png")]) == 2
    assert "--plot" in capsys.readouterr().err
    png = tmp_path / "h.png"
    assert main(["sensitivity", "--backend", "native", "--hysteresis", "--plot", str(png)]) == 2
    assert "--backend native" in capsys.readouterr().err and not png.exists()
