"""Aerodynamic tables and interpolators (discus_jax.aero), float64.

* every interpolator reproduces the shipped table at its own cases;
* eq (16) (``seo2014``) and the Shepard (``smooth``) interpolator on tiny hand-made tables,
  with the expected values computed by hand (normalisation: Table 1 GA ranges for
  the sizes, 90 deg for the AoA);
* top/bottom symmetry of the coefficients in the AoA;
* user tables in ``simulate`` (a single geometry; a copy of a shipped geometry);
* every malformed table is rejected with an InputError naming file, line and column.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import aero, throw, variables
from discus_jax.throw import While
from discus_jax.variables import InputError

HEADER = "d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm"
SWEET_GEOMETRY = (55.0, 6.3, 38.0, 181.5)  # a geometry of the shipped table (seed Table 2 / Fig. 9)


def _x_si(sizes_mm, base=None):
    """SI design vector with the four sizes (mm) replaced."""
    x = np.array(variables.SWEET_SPOT if base is None else base, dtype=float)
    for name, v in zip(("d_fca", "r_mr", "thk", "w"), sizes_mm):
        x[variables.index(name)] = v
    return variables.to_si(jnp.asarray(x, jnp.float64))


@jax.jit
def _coeffs_jit(model, x_si, aoa):
    curve = aero.prepare(model, x_si)
    return jax.vmap(lambda a: aero.coefficients(model, curve, a))(aoa)


def _coeffs(model, sizes_mm, aoa_deg):
    """(CD, CL, CM) for the given sizes at each AoA in ``aoa_deg`` -> float[n, 3]."""
    return np.asarray(_coeffs_jit(model, _x_si(sizes_mm), jnp.asarray(np.atleast_1d(aoa_deg), jnp.float64)))


def _write(tmp_path, name, rows, header=HEADER):
    p = tmp_path / name
    p.write_text("\n".join([header] + [",".join(str(v) for v in r) for r in rows]) + "\n")
    return p


def _model(path, method):
    return aero.default_model(method=method, table=path)


# --------------------------------------------------------------------------------------
# Shipped table: both interpolators reproduce its own cases.
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("method, tol", [("rbf", 1e-12), ("smooth", 1e-9), ("spline", 1e-12), ("seo2014", 1e-12)])
def test_interpolators_reproduce_table_points(method, tol):
    data = np.loadtxt(aero.DEFAULT_TABLE, delimiter=",", skiprows=1)
    geoms = np.unique(data[:, :4], axis=0)
    assert len(geoms) == 13 and len(data) == 247  # the seed's 13 x 19 = 247 cases
    model = aero.default_model(method=method)
    worst = 0.0
    for g in geoms:
        rows = data[np.all(data[:, :4] == g, axis=1)]
        got = _coeffs(model, g, rows[:, 4])
        worst = max(worst, float(np.max(np.abs(got - rows[:, 5:8]))))
    assert worst < tol, f"{method}: worst deviation from the table {worst:.3e}"


# --------------------------------------------------------------------------------------
# Hand-computed cases on a tiny three-geometry table.
# Normalised sizes: G1 = all GA lows -> z = (0,0,0,0); G2 = all GA highs -> (1,1,1,1);
# G3 = mid -> (0.5,0.5,0.5,0.5).
# --------------------------------------------------------------------------------------

G1 = (50.0, 5.85, 37.0, 180.0)
G2 = (57.0, 6.45, 39.0, 182.0)
G3 = (53.5, 6.15, 38.0, 181.0)
TINY = {  # geometry -> {aoa: (cd, cl, cm)}
    G1: {0.0: (0.10, 0.01, 0.002), 45.0: (0.50, 0.80, 0.20), 90.0: (1.10, 0.03, 0.004)},
    G2: {0.0: (0.20, 0.02, 0.001), 45.0: (0.70, 1.00, 0.30), 90.0: (1.30, 0.05, 0.006)},
    G3: {0.0: (0.15, 0.00, 0.000), 45.0: (0.60, 0.90, 0.25), 90.0: (1.20, 0.00, 0.000)},
}


def _tiny_rows():
    return [(*g, a, *c) for g, curve in TINY.items() for a, c in curve.items()]


# The tiny tables' CL, CM at AoA 0 are nonzero on purpose (hand-checkable numbers): the
# loader's TableWarning about it is expected there.
no_zero_aoa_warning = pytest.mark.filterwarnings("ignore::discus_jax.aero.TableWarning")


@pytest.fixture
def tiny(tmp_path):
    return _write(tmp_path, "tiny.csv", _tiny_rows())


def _sizes_at(z):
    """Sizes (mm) at normalised position z (4,) over the Table 1 GA ranges."""
    lo = np.array(G1)
    hi = np.array(G2)
    return tuple(lo + np.asarray(z, float) * (hi - lo))


@no_zero_aoa_warning
def test_eq16_two_geometries(tiny):
    # Query at z = (0.2, 0.2, 0.2, 0.2), AoA 45. Distances to the cases:
    #   G1@45: sqrt(4 * 0.2^2) = 0.4   (nearest, i)
    #   G3@45: sqrt(4 * 0.3^2) = 0.6   (second, j)
    #   G1@0, G1@90: sqrt(0.16 + 0.5^2) = 0.640;  G2@45: 1.6;  others farther.
    # C = (l_j C_i + l_i C_j)/(l_i + l_j) = (0.6 C(G1@45) + 0.4 C(G3@45)) / 1.0
    expected = np.array([0.6 * 0.50 + 0.4 * 0.60, 0.6 * 0.80 + 0.4 * 0.90, 0.6 * 0.20 + 0.4 * 0.25])
    np.testing.assert_allclose(expected, [0.54, 0.84, 0.22], atol=1e-15)  # the arithmetic by hand
    got = _coeffs(_model(tiny, "seo2014"), _sizes_at([0.2] * 4), 45.0)[0]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


@no_zero_aoa_warning
def test_eq16_same_geometry_neighbouring_aoa(tiny):
    # Query at z = (0.1, 0, 0, 0) (D_FCA = 50.7 mm, the rest at their lows), AoA 40:
    #   G1@45: l_i = sqrt(0.1^2 + (5/90)^2)  = 0.11440   (nearest)
    #   G1@0:  l_j = sqrt(0.1^2 + (40/90)^2) = 0.45556   (second)
    #   G1@90: sqrt(0.1^2 + (50/90)^2) = 0.5645; G3@45: sqrt(0.4^2 + 3*0.25 + (5/90)^2) = 0.955
    li = math.sqrt(0.1**2 + (5 / 90) ** 2)
    lj = math.sqrt(0.1**2 + (40 / 90) ** 2)
    assert abs(li - 0.114396) < 1e-6 and abs(lj - 0.455556) < 1e-6
    c45, c0 = np.array(TINY[G1][45.0]), np.array(TINY[G1][0.0])
    expected = (lj * c45 + li * c0) / (li + lj)
    model = _model(tiny, "seo2014")
    got = _coeffs(model, _sizes_at([0.1, 0, 0, 0]), [40.0, -40.0])
    np.testing.assert_allclose(got[0], expected, rtol=0, atol=1e-12)
    # negative AoA: CD even, CL and CM odd
    np.testing.assert_allclose(got[1], expected * np.array([1, -1, -1]), rtol=0, atol=1e-12)


@no_zero_aoa_warning
def test_eq16_exact_case_returns_that_case(tiny):
    got = _coeffs(_model(tiny, "seo2014"), G3, [0.0, 45.0, 90.0])
    np.testing.assert_allclose(got, [TINY[G3][a] for a in (0.0, 45.0, 90.0)], rtol=0, atol=1e-12)


@no_zero_aoa_warning
def test_smooth_idw_across_geometries_linear_in_aoa(tiny):
    # Query z = (0.2,)*4 at AoA 30. Squared normalised size distances:
    #   G1: 4 * 0.2^2 = 0.16, G3: 4 * 0.3^2 = 0.36, G2: 4 * 0.8^2 = 2.56
    # weights 1/d^2 (eps = 1e-12 negligible): 6.25, 2.7777..., 0.390625, normalised.
    # Within each geometry, linear in AoA between 0 and 45: C(30) = C(0) + (30/45)(C(45) - C(0)).
    w = {G1: 1 / 0.16, G3: 1 / 0.36, G2: 1 / 2.56}
    tot = sum(w.values())
    at30 = {g: np.array(TINY[g][0.0]) + (2 / 3) * (np.array(TINY[g][45.0]) - np.array(TINY[g][0.0])) for g in w}
    np.testing.assert_allclose(at30[G1], [0.1 + 2 / 3 * 0.4, 0.01 + 2 / 3 * 0.79, 0.002 + 2 / 3 * 0.198])
    expected = sum(w[g] * at30[g] for g in w) / tot
    got = _coeffs(_model(tiny, "smooth"), _sizes_at([0.2] * 4), [30.0, -30.0])
    np.testing.assert_allclose(got[0], expected, rtol=0, atol=1e-10)
    np.testing.assert_allclose(got[1], expected * np.array([1, -1, -1]), rtol=0, atol=1e-10)


def test_smooth_exact_resampling_on_nonuniform_grids(tmp_path):
    # G1 tabulated at 0, 30, 90 and G2 at 0, 45, 90: the union grid (0, 30, 45, 90) is
    # non-uniform; each curve must stay its own piecewise-linear curve.
    rows = [
        (*G1, 0.0, 0.1, 0.0, 0.0),
        (*G1, 30.0, 0.3, 0.9, 0.2),
        (*G1, 90.0, 1.2, 0.0, 0.0),
        (*G2, 0.0, 0.2, 0.0, 0.0),
        (*G2, 45.0, 0.6, 1.0, 0.3),
        (*G2, 90.0, 1.3, 0.0, 0.0),
    ]
    p = _write(tmp_path, "nonuniform.csv", rows)
    table = aero.load_table(p)
    assert not table.uniform
    np.testing.assert_array_equal(table.aoa_deg, [0.0, 30.0, 45.0, 90.0])
    model = _model(p, "smooth")
    # At G1 itself, AoA 40: between 30 and 90 of G1's own curve: C(30) + (10/60)(C(90) - C(30)).
    expected = np.array([0.3 + (1 / 6) * 0.9, 0.9 - (1 / 6) * 0.9, 0.2 - (1 / 6) * 0.2])
    got = _coeffs(model, G1, 40.0)[0]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10)
    # At G2, AoA 40: its own curve between 0 and 45.
    expected2 = np.array([0.2 + (40 / 45) * 0.4, (40 / 45) * 1.0, (40 / 45) * 0.3])
    np.testing.assert_allclose(_coeffs(model, G2, 40.0)[0], expected2, rtol=0, atol=1e-10)


# --------------------------------------------------------------------------------------
# Symmetry in the AoA.
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["rbf", "smooth", "spline", "seo2014"])
@pytest.mark.parametrize("sizes", [tuple(variables.SWEET_SPOT[10:14]), SWEET_GEOMETRY, (51.3, 6.4, 37.2, 180.7)])
def test_coefficient_symmetry(method, sizes):
    model = aero.default_model(method=method)
    a = np.concatenate([np.linspace(0.3, 89.7, 47), [5.0, 30.0, 34.0, 90.0]])
    pos = _coeffs(model, sizes, a)
    neg = _coeffs(model, sizes, -a)
    np.testing.assert_array_equal(neg[:, 0], pos[:, 0])  # CD(-a) = CD(a)
    np.testing.assert_array_equal(neg[:, 1], -pos[:, 1])  # CL odd
    np.testing.assert_array_equal(neg[:, 2], -pos[:, 2])  # CM odd
    assert np.all(pos[:, 0] > 0) and np.all(np.isfinite(pos))


@pytest.mark.parametrize("method", ["rbf", "smooth", "spline"])
def test_blended_no_lift_no_moment_at_0_and_90(method):
    model = aero.default_model(method=method)
    for sizes in [tuple(variables.SWEET_SPOT[10:14]), (51.3, 6.4, 37.2, 180.7)]:
        c = _coeffs(model, sizes, [0.0, 90.0])
        np.testing.assert_allclose(c[:, 1:], 0.0, atol=1e-15)


@pytest.mark.xfail(
    strict=True,
    reason="documented property of eq (16): off the table's geometries the two nearest cases can be AoA "
    "neighbours, so CL and CM are not zero at AoA 0 and 90 (kept for fidelity to the seed; the blended interpolants are exact)",
)
def test_seo2014_no_lift_no_moment_at_0_and_90():
    model = aero.default_model(method="seo2014")
    c = _coeffs(model, tuple(variables.SWEET_SPOT[10:14]), [0.0, 90.0])
    np.testing.assert_allclose(c[:, 1:], 0.0, atol=1e-6)


# --------------------------------------------------------------------------------------
# User tables in simulate.
# --------------------------------------------------------------------------------------


def _shipped_rows(geometry):
    data = np.loadtxt(aero.DEFAULT_TABLE, delimiter=",", skiprows=1)
    rows = data[np.all(np.isclose(data[:, :4], geometry), axis=1)]
    assert len(rows) == 19
    return rows


@pytest.fixture(scope="module")
def user_runs(tmp_path_factory):
    """Distances with a single-geometry user table (a copy of the shipped sweet-spot geometry)
    and with the shipped table, for both methods, at [design with that geometry, Table 2 sweet spot]."""
    p = tmp_path_factory.mktemp("user") / "single.csv"
    rows = _shipped_rows(SWEET_GEOMETRY)
    p.write_text(HEADER + "\n" + "\n".join(",".join(f"{v:.6f}" for v in r) for r in rows) + "\n")
    xs = jnp.stack([_design_with(SWEET_GEOMETRY), jnp.asarray(variables.SWEET_SPOT, jnp.float64)])
    out = {}
    for method in ("rbf", "smooth", "seo2014"):
        for which, model in (
            ("user", aero.default_model(method=method, table=p)),
            ("shipped", aero.default_model(method=method)),
        ):
            if which == "user":
                assert model.table.geometry.shape == (1, 4)
            f = jax.jit(lambda x, m=model: throw.simulate(x, aero=m, loop=While()))
            rs = [jax.tree_util.tree_map(np.asarray, f(x)) for x in xs]
            out[method, which] = jax.tree_util.tree_map(lambda *a: np.stack(a), *rs)
    return out


def _design_with(sizes):
    x = np.array(variables.SWEET_SPOT, dtype=float)
    x[10:14] = sizes
    return jnp.asarray(x, jnp.float64)


@pytest.mark.parametrize("method, tol", [("rbf", 1e-9), ("smooth", 1e-9), ("seo2014", 1e-9)])
def test_user_table_equal_to_shipped_geometry_reproduces_shipped(user_runs, method, tol):
    # measured: smooth 3.8e-12 m (IDW epsilon), rbf and seo2014 at rounding
    d_user = user_runs[method, "user"].distance[0]
    d_ship = user_runs[method, "shipped"].distance[0]
    assert np.isfinite(d_user) and 40 < d_user < 100
    assert abs(d_user - d_ship) <= tol, (d_user, d_ship)


def test_interpolators_agree_at_a_table_geometry(user_runs):
    # At a tabulated geometry (whose neighbours are farther than one AoA step in the
    # normalised space) eq (16) picks the two bracketing AoA of that geometry with inverse-
    # distance weights: linear interpolation in AoA, i.e. the smooth interpolator.
    d_smooth = user_runs["smooth", "shipped"].distance[0]
    d_eq16 = user_runs["seo2014", "shipped"].distance[0]
    assert abs(d_smooth - d_eq16) < 1e-9, (d_smooth, d_eq16)
    # ... while off the table geometries they differ (eq 16 is not IDW across geometries).
    assert abs(user_runs["smooth", "shipped"].distance[1] - user_runs["seo2014", "shipped"].distance[1]) > 1e-6


@pytest.mark.parametrize("method", ["rbf", "smooth", "seo2014"])
def test_single_geometry_user_table_in_simulate(user_runs, method):
    # One geometry: any discus size gets that curve (rbf, smooth) / its two nearest cases (eq 16).
    r = user_runs[method, "user"]
    assert np.all(r.landed)
    assert np.all(np.isfinite(r.distance)) and np.all((r.distance > 40) & (r.distance < 100)), r.distance
    # The sweet spot's sizes differ from the table's geometry by ~0.1 mm: a small change only.
    assert abs(r.distance[0] - r.distance[1]) < 1.0


# --------------------------------------------------------------------------------------
# Malformed tables.
# --------------------------------------------------------------------------------------

GOOD = [
    (*SWEET_GEOMETRY, 0.0, 0.06, 0.0, 0.0),
    (*SWEET_GEOMETRY, 45.0, 0.6, 0.5, 0.1),
    (*SWEET_GEOMETRY, 90.0, 1.15, 0.0, 0.0),
]


def _mutate(row_index, column, value):
    rows = [list(r) for r in GOOD]
    rows[row_index][HEADER.split(",").index(column)] = value
    return rows


def test_good_table_loads(tmp_path):
    t = aero.load_table(_write(tmp_path, "good.csv", GOOD))
    assert t.geometry.shape == (1, 4) and t.coeffs.shape == (1, 3, 3)


BAD_CASES = {
    # name: (rows, header, expected line, expected column)
    "missing column": (GOOD, "d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl", 1, "cm"),
    "NaN value": (_mutate(1, "cd", "nan"), HEADER, 3, "cd"),
    "inf value": (_mutate(2, "cm", "inf"), HEADER, 4, "cm"),
    "non-numeric": (_mutate(1, "cl", "abc"), HEADER, 3, "cl"),
    "empty value": (_mutate(0, "w_mm", ""), HEADER, 2, "w_mm"),
    "non-ascending AoA": (
        [GOOD[0], (*SWEET_GEOMETRY, 45.0, 0.6, 0.5, 0.1), (*SWEET_GEOMETRY, 30.0, 0.4, 0.4, 0.1), GOOD[2]],
        HEADER,
        4,
        "aoa_deg",
    ),
    "duplicated AoA": ([GOOD[0], GOOD[1], GOOD[1], GOOD[2]], HEADER, 4, "aoa_deg"),
    "AoA above 90": (_mutate(2, "aoa_deg", 95.0), HEADER, 4, "aoa_deg"),
    "AoA below 0": (_mutate(0, "aoa_deg", -5.0), HEADER, 2, "aoa_deg"),
    "CD negative": (_mutate(1, "cd", -0.1), HEADER, 3, "cd"),
    "not reaching 90": (_mutate(2, "aoa_deg", 80.0), HEADER, 4, "aoa_deg"),
    "not starting at 0": (_mutate(0, "aoa_deg", 5.0), HEADER, 2, "aoa_deg"),
    "second geometry incomplete": (
        GOOD + [(*G1, 0.0, 0.06, 0.0, 0.0), (*G1, 45.0, 0.6, 0.5, 0.1)],
        HEADER,
        6,
        "aoa_deg",
    ),
    "non-positive size": (_mutate(1, "thk_mm", 0.0), HEADER, 3, "thk_mm"),
}


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_malformed_table_rejected_with_file_line_column(tmp_path, case):
    rows, header, line, column = BAD_CASES[case]
    p = _write(tmp_path, "bad.csv", rows, header=header)
    for loader in (aero.load_table, lambda q: aero.default_model(table=q)):
        with pytest.raises(InputError) as e:
            loader(p)
        msg = str(e.value)
        assert str(p) in msg, msg
        assert f"line {line}" in msg, msg
        assert f"column '{column}'" in msg, msg


def test_empty_file_rejected(tmp_path):
    p = tmp_path / "empty.csv"
    p.write_text("")
    with pytest.raises(InputError) as e:
        aero.load_table(p)
    msg = str(e.value)
    assert str(p) in msg and "line 1" in msg, msg


def test_header_only_rejected(tmp_path):
    p = _write(tmp_path, "header_only.csv", [])
    with pytest.raises(InputError) as e:
        aero.load_table(p)
    msg = str(e.value)
    assert str(p) in msg and "line 2" in msg, msg


@pytest.mark.parametrize("kind", ["missing", "directory"])
def test_unreadable_path_rejected(tmp_path, kind):
    p = tmp_path / "does_not_exist.csv" if kind == "missing" else tmp_path
    with pytest.raises(InputError) as e:
        aero.load_table(p)
    assert str(p) in str(e.value)
    with pytest.raises(InputError):
        aero.default_model(table=p)


# --------------------------------------------------------------------------------------
# The C2 spline option.
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("sizes", [tuple(variables.SWEET_SPOT[10:14]), (51.3, 6.4, 37.2, 180.7)])
def test_spline_is_the_natural_cubic_spline_of_the_rbf_nodes(sizes):
    """Against scipy's natural CubicSpline through the blended (default, rbf) curve's nodes."""
    from scipy.interpolate import CubicSpline

    grid = aero.default_model().table.aoa_deg
    nodes = _coeffs(aero.default_model(method="rbf"), sizes, grid)
    a = np.linspace(0.0, 90.0, 901)
    got = _coeffs(aero.default_model(method="spline"), sizes, a)
    want = CubicSpline(grid, nodes, axis=0, bc_type="natural")(a)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_spline_is_c2_and_linear_is_not():
    """Second differences straddling a node equal those just left and right of it for the
    spline (continuous C''); for the linear interpolant they blow up as slope jump / eps."""
    sizes = tuple(variables.SWEET_SPOT[10:14])
    eps = 1e-3

    def d2(m, centre):
        c = _coeffs(aero.default_model(method=m), sizes, [centre - eps, centre, centre + eps])
        return (c[0] - 2 * c[1] + c[2]) / eps**2

    for node in (20.0, 35.0, 60.0):
        across, left, right = (d2("spline", node + k * 2 * eps) for k in (0, -1, 1))
        assert np.all(np.abs(across - left) < 1e-4) and np.all(np.abs(across - right) < 1e-4), (node, across, left)
        assert np.max(np.abs(d2("rbf", node))) > 1.0  # a kink: |slope jump| / eps


def test_spline_on_a_nonuniform_user_grid(tmp_path):
    from scipy.interpolate import CubicSpline

    grid = np.array([0.0, 10.0, 25.0, 30.0, 45.0, 70.0, 90.0])
    cd = 0.1 + grid / 90
    cl = np.sin(np.radians(2 * grid))
    cm = 0.2 * np.sin(np.radians(2 * grid)) ** 2
    p = tmp_path / "t.csv"
    p.write_text(
        "d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm\n"
        + "".join(f"54,6.1,38,181,{g:g},{d:.12g},{lf:.12g},{m:.12g}\n" for g, d, lf, m in zip(grid, cd, cl, cm))
    )
    model = aero.default_model(method="spline", table=p)
    assert not model.table.uniform
    a = np.linspace(0, 90, 181)
    got = _coeffs(model, (54, 6.1, 38, 181), a)
    want = CubicSpline(grid, np.stack([cd, cl, cm], 1), axis=0, bc_type="natural")(a)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------
# The default cross-geometry interpolant: polyharmonic RBF with a linear tail (issue 11).
# Each property is also shown to fail for Shepard's inverse-distance weights (the earlier
# default), so these tests can fail.
# --------------------------------------------------------------------------------------

LIN_AOA = (0.0, 30.0, 60.0, 90.0)
LIN_CD = (0.1, (0.02, -0.03, 0.01, 0.05))  # CD = a0 + b·z (+ AoA/90)
LIN_CL = (1.0, (0.1, -0.2, 0.05, 0.3))  # CL = sin(2 AoA) (a0 + b·z)
LIN_CM = (0.1, (0.02, 0.04, -0.03, 0.01))  # CM = 0.2 sin(2 AoA) (a0 + b·z)


def _shipped_geometries():
    return np.unique(np.loadtxt(aero.DEFAULT_TABLE, delimiter=",", skiprows=1)[:, :4], axis=0)


def _linear_field(z, aoa_deg):
    """(CD, CL, CM): float[..., 3], each linear in the normalized sizes ``z: float[..., 4]`` at every AoA."""
    z = np.asarray(z, float)
    s = np.sin(np.radians(2 * aoa_deg))
    s = np.where(np.abs(s) < 1e-12, 0.0, s)
    lin = [a0 + z @ np.array(b) for a0, b in (LIN_CD, LIN_CL, LIN_CM)]
    return np.stack([lin[0] + aoa_deg / 90, s * lin[1], 0.2 * s * lin[2]], -1)


@pytest.fixture(scope="module")
def linear_table(tmp_path_factory):
    """The 13 shipped geometries with coefficients linear in the normalized sizes."""
    p = tmp_path_factory.mktemp("linear") / "linear.csv"
    geoms = _shipped_geometries()
    z = np.asarray(aero.normalized_sizes(geoms, np))
    rows = [(*g, a, *_linear_field(zg, a)) for g, zg in zip(geoms, z) for a in LIN_AOA]
    p.write_text(HEADER + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
    return p


def _sizes_mm_of(z):
    return aero.sizes.SIZE_LOW + np.asarray(z) * aero.sizes.SIZE_SPAN


def _linear_precision_error(path, method, n=40):
    model = aero.default_model(method=method, table=path)
    z = np.random.default_rng(7).uniform(-0.2, 1.2, (n, 4))  # inside and outside the GA box
    return max(
        float(np.max(np.abs(_coeffs(model, _sizes_mm_of(zq), LIN_AOA) - _linear_field(zq, np.array(LIN_AOA)))))
        for zq in z
    )


@pytest.mark.parametrize("kernel", [aero.Cubic(), aero.ThinPlate()])
def test_rbf_linear_precision(linear_table, kernel):
    interp = aero.Blended(aero.RBF(kernel), aero.LinearAoA())
    err = _linear_precision_error(linear_table, interp)
    print(f"{kernel}: worst off-node error on a linear table {err:.2e}")
    assert err < 1e-12, err


def test_shepard_lacks_linear_precision(linear_table):
    err = _linear_precision_error(linear_table, "shepard", n=10)
    assert err > 1e-3, err  # the property above fails for inverse-distance weights


def _grad_sizes(model, sizes_mm, aoa_deg, coef):
    """d C_coef / d sizes [1/mm] at ``sizes_mm`` through prepare (jax.grad)."""
    base = jnp.asarray(variables.SWEET_SPOT, jnp.float64)
    idx = jnp.asarray(aero.sizes.SIZE_INDEX)

    def f(s):
        x = variables.to_si(base.at[idx].set(s))
        return aero.coefficients(model, aero.prepare(model, x), aoa_deg)[coef]

    return np.asarray(jax.grad(f)(jnp.asarray(sizes_mm, jnp.float64)))


@pytest.mark.parametrize("node", [0, 6, 12])
def test_rbf_gradient_at_a_node_is_the_linear_fields(linear_table, node):
    geoms = _shipped_geometries()
    model = aero.default_model(table=linear_table)
    b = np.array(LIN_CL[1]) * np.sin(np.radians(60.0))  # d CL / d z at AoA 30
    want = b / aero.sizes.SIZE_SPAN  # per mm
    got = _grad_sizes(model, geoms[node], 30.0, 1)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    # Shepard: every node is a stationary point (the defect)
    shep = _grad_sizes(aero.default_model(method="shepard", table=linear_table), geoms[node], 30.0, 1)
    assert np.max(np.abs(shep)) < 1e-6 * np.max(np.abs(want)), shep


def test_rbf_gradient_at_a_shipped_node_is_finite_and_nonzero():
    g = _grad_sizes(aero.default_model(), SWEET_GEOMETRY, 35.0, 1)
    assert np.all(np.isfinite(g)) and np.max(np.abs(g)) > 1e-3, g


def test_rbf_traced_table_equals_cached_fit():
    """The fit with jax.numpy (model passed traced into jit) equals the cached NumPy fit (model closed over)."""
    model = aero.default_model()
    sizes = (51.3, 6.4, 37.2, 180.7)
    a = jnp.linspace(0.0, 90.0, 37)
    traced = _coeffs(model, sizes, np.asarray(a))
    x = _x_si(sizes)
    closed = jax.jit(lambda: jax.vmap(lambda t: aero.coefficients(model, aero.prepare(model, x), t))(a))()
    np.testing.assert_allclose(traced, np.asarray(closed), rtol=0, atol=1e-12)


def test_rbf_single_geometry_is_constant_in_geometry(tmp_path):
    rows = _shipped_rows(SWEET_GEOMETRY)
    p = tmp_path / "single.csv"
    p.write_text(HEADER + "\n" + "\n".join(",".join(f"{v:.6f}" for v in r) for r in rows) + "\n")
    model = aero.default_model(table=p)
    for sizes in [SWEET_GEOMETRY, (50.0, 5.85, 37.0, 180.0), (57.0, 6.45, 39.0, 182.0)]:
        np.testing.assert_allclose(_coeffs(model, sizes, rows[:, 4]), rows[:, 5:8], rtol=0, atol=1e-12)
    g = _grad_sizes(model, (52.0, 6.0, 38.5, 181.0), 30.0, 1)
    np.testing.assert_allclose(g, 0.0, atol=1e-12)


def _generator():
    import importlib.util
    from pathlib import Path

    path = Path(aero.DEFAULT_TABLE).parent / "generate_default.py"
    spec = importlib.util.spec_from_file_location("generate_default", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def blended_curves():
    """``f(method, sizes_mm float[n, 4]) -> float[n, 19, 3]`` blended rising curves of the shipped table."""
    base = jnp.asarray(variables.SWEET_SPOT, jnp.float64)
    idx = jnp.asarray(aero.sizes.SIZE_INDEX)
    fns = {}

    def f(method, sizes):
        if method not in fns:
            model = aero.default_model(method=method)
            fns[method] = jax.jit(jax.vmap(lambda s: aero.prepare(model, variables.to_si(base.at[idx].set(s))).rising))
        return np.asarray(fns[method](jnp.asarray(sizes, jnp.float64)))

    return f


def _line(a, b, n=41):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return np.asarray(a, float) + t * (np.asarray(b, float) - np.asarray(a, float))


def _line_defects(curves, truth):
    """On a line of ``n`` points, for each (AoA, coefficient) where the generator is monotone and
    changes by > 0.005: the interpolant's largest drawdown against that direction / the change, and
    its smallest end slope / the mean slope. Returns (worst drawdown, smallest end-slope ratio)."""
    d_true = np.diff(truth, axis=0)
    change = truth[-1] - truth[0]
    sig = (np.abs(change) > 0.005) & (np.all(d_true * np.sign(change) >= 0, axis=0))
    assert sig.sum() >= 2
    s = (np.sign(change) * curves)[:, sig]
    scale = np.abs(change[sig])
    drawdown = np.max(np.maximum.accumulate(s, axis=0) - s, axis=0) / scale
    d = np.diff(s, axis=0)
    end = np.minimum(d[0], d[-1]) / (scale / (len(curves) - 1))
    return float(drawdown.max()), float(end.min())


@pytest.mark.parametrize("axis", [1, 3])  # R_MR and w from the centre node to their lower-end nodes
def test_shipped_table_varies_monotonically_and_smoothly_along_a_line(blended_curves, axis):
    gen = _generator()
    a = gen.CENTRE.copy()
    b = a.copy()
    b[axis] = gen.LOW[axis]
    pts = _line(a, b)
    truth = np.stack([gen.branches(p)[0] for p in pts])
    rbf = _line_defects(blended_curves("rbf", pts), truth)
    shep = _line_defects(blended_curves("shepard", pts), truth)
    print(f"axis {axis}: rbf drawdown {rbf[0]:.2e}, end slope {rbf[1]:.2f}; shepard {shep[0]:.2e}, {shep[1]:.3f}")
    assert rbf[0] < 1e-3 and rbf[1] > 0.25, rbf
    assert shep[1] < 0.1, shep  # flat at the nodes: the defect this test catches


def test_shipped_table_against_its_generator(blended_curves):
    """Off-node error of the blended curve (at the table's AoA nodes) against generate_default.py,
    along the 8 lines from the centre node to the one-at-a-time nodes and at random points of the GA box."""
    gen = _generator()
    lines = []
    for j in range(4):
        for end in (gen.LOW[j], gen.HIGH[j]):
            b = gen.CENTRE.copy()
            b[j] = end
            lines.append(_line(gen.CENTRE, b, 11)[1:-1])
    on_lines = np.concatenate(lines)
    rand = gen.LOW + np.random.default_rng(3).random((200, 4)) * (gen.HIGH - gen.LOW)
    out = {}
    for method in ("rbf", "shepard"):
        for name, pts in (("lines", on_lines), ("box", rand)):
            truth = np.stack([gen.branches(p)[0] for p in pts])
            err = np.abs(blended_curves(method, pts) - truth)
            out[method, name] = (err.max(axis=(0, 1)), err.mean(axis=(0, 1)))
            print(
                f"{method:8s} {name:5s} worst |error| CD {err[..., 0].max():.4f} CL {err[..., 1].max():.4f} "
                f"CM {err[..., 2].max():.4f}; mean CD {err[..., 0].mean():.5f} CL {err[..., 1].mean():.4f} "
                f"CM {err[..., 2].mean():.4f}"
            )
    assert np.all(out["rbf", "lines"][0] <= [1e-4, 0.06, 0.015]), out["rbf", "lines"]
    assert np.all(out["rbf", "box"][0] <= [1e-4, 0.4, 0.1]), out["rbf", "box"]
    for name in ("lines", "box"):  # closer to the generator than Shepard on average
        assert np.all(out["rbf", name][1] < out["shepard", name][1]), out


# --------------------------------------------------------------------------------------
# Interpolant objects, hashable models.
# --------------------------------------------------------------------------------------


def test_default_model_is_cached_hashable_and_static():
    m = aero.default_model()
    assert m is aero.default_model()
    assert m.interp == aero.DEFAULT_INTERPOLANT == aero.INTERPOLANTS["rbf"] and m.method == "rbf"
    assert aero.load_table(aero.DEFAULT_TABLE) == m.table and hash(aero.load_table(aero.DEFAULT_TABLE)) == hash(m.table)
    assert aero.default_model(method="spline") == aero.default_model(method="spline")
    assert aero.default_model(method="spline") != aero.default_model(method="rbf")
    x = _x_si(SWEET_GEOMETRY)
    f = jax.jit(lambda model, x: aero.coefficients(model, aero.prepare(model, x), 30.0), static_argnums=0)
    np.testing.assert_allclose(f(m, x), _coeffs(m, SWEET_GEOMETRY, 30.0)[0], rtol=0, atol=1e-14)


def test_interpolant_names_and_objects():
    assert aero.default_model(method=aero.INTERPOLANTS["seo2014"]).method == "seo2014"
    assert aero.INTERPOLANTS["smooth"] == aero.INTERPOLANTS["shepard"]
    assert aero.INTERPOLANTS["spline"].aoa_c2 and not aero.INTERPOLANTS["rbf"].aoa_c2
    with pytest.raises(InputError, match="'bogus'"):
        aero.default_model(method="bogus")
    with pytest.raises(InputError, match="interpolant object"):
        aero.AeroModel(table=aero.default_model().table, interp="rbf").check()


# --------------------------------------------------------------------------------------
# Table validation: CL and CM at AoA 0.
# --------------------------------------------------------------------------------------


def test_shipped_tables_have_no_warnings():
    assert aero.load_table(aero.DEFAULT_TABLE, strict=True).warnings == ()
    assert aero.load_table(aero.DEFAULT_FALLING_TABLE, strict=True).warnings == ()


@pytest.mark.parametrize("column", ["cl", "cm"])
def test_nonzero_lift_or_moment_at_zero_aoa_warns_or_is_rejected(tmp_path, column):
    p = _write(tmp_path, "lift0.csv", _mutate(0, column, 0.03))
    with pytest.warns(aero.TableWarning) as rec:
        t = aero.load_table(p)
    msg = str(rec[0].message)
    assert str(p) in msg and "line 2" in msg and f"column '{column}'" in msg and "0.03" in msg, msg
    assert t.warnings == (msg,)
    for loader in (lambda q: aero.load_table(q, strict=True), lambda q: aero.default_model(table=q, strict=True)):
        with pytest.raises(InputError) as e:
            loader(p)
        msg = str(e.value)
        assert str(p) in msg and "line 2" in msg and f"column '{column}'" in msg and "0.03" in msg, msg


def test_node_clustering_random_expectation():
    """experiments/node_clustering.py: the ball-in-box volume is π² r⁴ / 2 inside, / 16 at a corner."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "experiments" / "node_clustering.py"
    spec = importlib.util.spec_from_file_location("node_clustering", path)
    nc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(nc)
    r, vol = 0.02, np.pi**2 * 0.02**4 / 2
    assert nc.random_expectation(np.array([[0.5] * 4]), r) == pytest.approx(vol, rel=1e-12)
    assert nc.random_expectation(np.array([[0.0] * 4]), r) == pytest.approx(vol / 16, rel=0.03)
    assert nc.random_expectation(np.array([[0.0, 0.5, 0.5, 0.5]]), r) == pytest.approx(vol / 2, rel=0.01)
    d, i = nc.nearest_node(np.array([[0.5, 0.5, 0.5, 0.51]]), np.array([[0.0] * 4, [0.5] * 4]))
    assert i[0] == 1 and d[0] == pytest.approx(0.01)
