"""World Athletics discus classes (:mod:`discus_jax.implements`) and ``--implement``."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

import discus_jax as dj
from discus_jax import aero
from discus_jax import implements as I
from discus_jax.cli import main
from discus_jax.variables import index

RULE = {  # class: (minimum mass kg, rim diameter mm, thickness mm): World Athletics TR 32
    "women": (1.0, (180, 182), (37, 39)),
    "men": (2.0, (219, 221), (44, 46)),
    "u20-men": (1.75, (210, 212), (41, 43)),
    "u18-men": (1.5, (200, 202), (38, 40)),
}


@pytest.mark.parametrize("name", list(RULE))
def test_classes_follow_the_rule(name):
    imp = I.implement(name)
    m, w, thk = RULE[name]
    eq = imp.equipment()
    assert imp.mass_min == m and m < eq["mass"] <= m + 0.025
    assert w[0] <= eq["w"] <= w[1] and thk[0] <= eq["thk"] <= thk[1] and 50 <= eq["d_fca"] <= 57
    k = eq["i_t"] / (eq["mass"] * (eq["w"] * 0.5e-3) ** 2)
    assert abs(k - I.K_GYRATION) < 1e-4 and 0.5 < k < 1.0  # rim-weighted, between a disc and a ring
    lo, hi = imp.ga_box()
    x = imp.design()
    assert np.all(lo <= x) and np.all(x <= hi)
    assert (lo[index("w")], hi[index("w")]) == w and (lo[index("mass")], hi[index("mass")]) == (m + 0.005, m + 0.025)
    dj.validate_design(x)


def test_women_is_todays_default():
    imp = I.implement("women")
    np.testing.assert_array_equal(imp.design(), dj.SWEET_SPOT)
    lo, hi = imp.ga_box()
    np.testing.assert_array_equal(lo, dj.GA_LOW)
    np.testing.assert_array_equal(hi, dj.GA_HIGH)
    assert I.implement("u18-women") is imp and I.implement("u20-women") is imp
    assert I.implement_table_path(imp) == aero.DEFAULT_TABLE
    with pytest.raises(dj.InputError, match="valid values are women, men"):
        I.implement("masters")


def test_shipped_implement_tables_are_their_generator_output(tmp_path):
    for path in I.write_implement_tables(tmp_path):
        assert path.read_text() == (aero.DEFAULT_TABLE.parent / path.name).read_text(), path.name


def test_implement_table_is_sane_where_the_shipped_one_extrapolates():
    men = I.implement("men")
    x_si = dj.to_si(jnp.asarray(men.design()))
    shipped = np.asarray(aero.prepare(aero.default_model(), x_si).rising)
    own = np.asarray(aero.prepare(aero.default_model(table=I.implement_table_path(men)), x_si).rising)
    assert shipped[:, 1].min() < -1.0  # the 1 kg interpolant far outside its sizes
    assert 0.9 < own[:, 1].max() < 1.1 and own[:, 1].min() >= 0.0


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_implement(capsys):
    men = I.implement("men")
    got = _json(capsys, ["simulate", "--implement", "men", "--speed", "24", "--json"])
    model = aero.default_model(table=I.implement_table_path(men))
    want = dj.simulate(jnp.asarray(men.design()), dj.Conditions(speed=24.0), model)
    assert abs(got["distance_m"] - float(want.distance)) < 1e-9
    # an explicit flag wins over the class
    got2 = _json(capsys, ["simulate", "--implement", "men", "--speed", "24", "--mass", "2.02", "--json"])
    want2 = dj.simulate(jnp.asarray(_with(men.design(), mass=2.02)), dj.Conditions(speed=24.0), model)
    assert abs(got2["distance_m"] - float(want2.distance)) < 1e-9
    # women is the default
    assert _json(capsys, ["simulate", "--implement", "women", "--json"]) == _json(capsys, ["simulate", "--json"])


def _with(x, **kw):
    x = np.array(x, dtype=float)
    for k, v in kw.items():
        x[index(k)] = v
    return x


def test_cli_implement_with_from_is_refused(tmp_path, capsys):
    f = tmp_path / "d.json"
    f.write_text(json.dumps(dj.as_dict(dj.SWEET_SPOT)))
    assert main(["robustness", "--from", str(f), "--implement", "men", "--mc-samples", "4"]) == 2
    assert "--implement men with --from" in capsys.readouterr().err
