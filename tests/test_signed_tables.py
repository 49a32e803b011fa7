"""Coefficient tables over AoA -90..90 (discs without top/bottom symmetry), float64.

* the shipped table written as its own odd/even extension over -90..90 flies the same
  throw to rounding (the signed lookup is the symmetric one where they agree);
* a cambered table (CL, CM not zero at 0) loads without a warning, even ``strict``, and is
  looked up at the signed AoA (no extension);
* malformed signed tables are refused naming file, line and column; hysteresis refuses one;
* the native kernel (|AoA|, odd extension) refuses one and ``Auto()`` runs XLA;
* ``save_table`` / ``load_table`` round trip; the step rule's severity of the mirrored table
  is the symmetric one's.
"""

import warnings

import disc_tables as D
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import discus_jax as dj
from discus_jax import aero, native, step_rule
from discus_jax.batch import Auto, Native, make_batch_simulator
from discus_jax.variables import InputError

HEADER = "d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm"


def _mirrored(table):
    """The symmetric ``table`` as a signed one: CD even, CL and CM odd, on -90..90."""
    grid = np.concatenate([-table.aoa_deg[:0:-1], table.aoa_deg])
    neg = table.coeffs[:, :0:-1, :] * np.array([1.0, -1.0, -1.0])
    return aero.table_from_curves(table.geometry, grid, np.concatenate([neg, table.coeffs], axis=1), source="mirror")


def _write(path, table):
    aero.save_table(table, path)
    return path


def test_mirrored_shipped_table_flies_the_same(tmp_path):
    base = aero.default_model()
    signed = aero.load_table(_write(tmp_path / "mirror.csv", _mirrored(base.table)))
    assert signed.signed and signed.uniform and signed.aoa_deg[0] == -90.0
    model = aero.AeroModel(table=signed).check()
    x = jnp.asarray(np.stack([dj.SWEET_SPOT, dj.design(pitch=-10.0, gamma=20.0), dj.design(r=0.5, roll=-30.0)]))
    run = jax.jit(jax.vmap(lambda xi, m: dj.simulate(xi, aero=m, loop=dj.While()), in_axes=(0, None)))
    a, b = run(x, base), run(x, model)
    np.testing.assert_allclose(np.asarray(b.x), np.asarray(a.x), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(b.y), np.asarray(a.y), rtol=0, atol=1e-9)
    # the step rule sees the same kinks
    for u, v in zip(step_rule.table_severity(model), step_rule.table_severity(base)):
        np.testing.assert_allclose(float(u), float(v), rtol=1e-12)


def test_cambered_table_is_looked_up_at_the_signed_aoa(tmp_path):
    table = D.cambered_table()
    path = _write(tmp_path / "cambered.csv", table)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no TableWarning for CL(0) != 0
        loaded = aero.load_table(path, strict=True)
    assert loaded.signed and loaded.warnings == ()
    np.testing.assert_allclose(loaded.coeffs, table.coeffs, rtol=0, atol=5e-9)
    model = aero.AeroModel(table=loaded).check()
    x_si = dj.to_si(jnp.asarray(D.driver_design()))
    curve = aero.prepare(model, x_si)
    aoa = np.array([-47.5, -10.0, -2.5, 0.0, 3.0, 10.0, 62.0])
    got = np.asarray(jax.vmap(lambda a: aero.coefficients(model, curve, a))(jnp.asarray(aoa)))
    want = np.stack([np.interp(aoa, table.aoa_deg, table.coeffs[0, :, c]) for c in range(3)], -1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-8)
    assert got[3, 1] > 0.1 and got[3, 2] < 0  # lift and a nose-down moment at AoA 0
    assert not np.allclose(got[1], got[5] * np.array([1, -1, -1]))  # no odd extension


def _csv(rows):
    return HEADER + "\n" + "\n".join(",".join(f"{v:g}" for v in r) for r in rows) + "\n"


@pytest.mark.parametrize(
    "case, line, column",
    [
        ("signed stops short", 4, "aoa_deg"),
        ("second geometry symmetric", 5, "aoa_deg"),
        ("below -90", 2, "aoa_deg"),
    ],
)
def test_malformed_signed_tables(tmp_path, case, line, column):
    g1, g2 = (50, 6, 20, 211), (51, 6, 20, 211)
    rows = {
        "signed stops short": [(*g1, -90, 1, 0, 0), (*g1, 0, 0.1, 0.1, 0), (*g1, 80, 1, 0.1, 0)],
        "second geometry symmetric": [(*g1, -90, 1, 0, 0), (*g1, 0, 0.1, 0.1, 0), (*g1, 90, 1, 0, 0)]
        + [(*g2, 0, 0.1, 0, 0), (*g2, 90, 1, 0, 0)],
        "below -90": [(*g1, -95, 1, 0, 0), (*g1, 0, 0.1, 0.1, 0), (*g1, 90, 1, 0, 0)],
    }[case]
    path = tmp_path / "bad.csv"
    path.write_text(_csv(rows))
    with pytest.raises(InputError) as e:
        aero.load_table(path)
    assert f"{path}, line {line}, column {column!r}" in str(e.value)


def test_hysteresis_refuses_a_signed_table():
    t = D.cambered_table()
    with pytest.raises(InputError, match="signed table"):
        aero.AeroModel(table=t, falling=t, hysteresis=True).check()


def test_native_kernel_refuses_a_signed_table_and_auto_runs_xla():
    model = D.cambered_model()
    why = native.unsupported_reason(model, dtype=jnp.float64)
    assert why is not None and "signed" in why
    assert native.unsupported_reason(aero.default_model(), dtype=jnp.float64) is None
    sim = make_batch_simulator(D.driver_conditions(), model, dtype=jnp.float64, backend=Auto())
    assert sim.backend.name == "xla"
    with pytest.raises(ValueError, match="signed"):
        make_batch_simulator(D.driver_conditions(), model, dtype=jnp.float64, backend=Native())


def test_cli_runs_a_signed_table(tmp_path, capsys):
    from discus_jax.cli import main

    path = _write(tmp_path / "cambered.csv", D.cambered_table())
    flags = [f"--{k}={v:g}" for k, v in zip(("gamma", "chi", "yaw", "pitch", "roll", "p", "q", "r", "it", "mass", "dfca", "rmr", "thk", "w"), D.driver_design())]  # fmt: skip
    assert main(["simulate", *flags, "--speed", "24", "--release", "0", "0", "-1.5", "--il", str(D.I_L), "--aero-table", str(path), "--strict", "--json"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    import json

    got = json.loads(out)
    want = dj.simulate(jnp.asarray(D.driver_design()), D.driver_conditions(), D.cambered_model())
    assert got["landed"] and abs(got["distance_m"] - float(want.distance)) < 1e-6
    assert main(["aero", "--aero-table", str(path), "--aoa", "-30", "0", "30", "--json"]) == 0
    coeffs = json.loads(capsys.readouterr().out)["coefficients"]
    np.testing.assert_allclose([c["cl"] for c in coeffs], D.cambered_curves([-30.0, 0.0, 30.0])[:, 1], atol=1e-6)
