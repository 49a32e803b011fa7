"""Checks of the shipped default aerodynamic tables (aero_data/) against their anchors.

The tables are a documented model (see aero_data/README.md), not CFD; these tests
read the CSV files as shipped and check the published facts they are anchored to.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parents[1] / "aero_data"
RISING = DATA / "seo2014_model.csv"
FALLING = DATA / "seo2014_model_falling.csv"
HEADER = "d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm"
AOA = np.arange(0.0, 91.0, 5.0)
LOW = np.array([50.0, 5.85, 37.0, 180.0])  # seed Table 1, GA ranges
HIGH = np.array([57.0, 6.45, 39.0, 182.0])
REF = (50.0, 6.15, 37.0, 181.5)  # Super HM, seed sec. 3.1
SWEET = (55.0, 6.3, 38.0, 181.5)  # seed Table 2 / Fig. 9
MIN = tuple(LOW)
MAX = tuple(HIGH)
CENTRE = (53.5, 6.15, 38.0, 181.0)
CD, CL, CM = 5, 6, 7  # column indices


def _load(path):
    text = path.read_text()
    lines = text.splitlines()
    assert lines[0] == HEADER
    return np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


@pytest.fixture(scope="module")
def rising():
    return _load(RISING)


@pytest.fixture(scope="module")
def falling():
    return _load(FALLING)


def _curves(data):
    """{geometry tuple: float[19, 8] rows of that geometry}."""
    out = {}
    for g in np.unique(data[:, :4], axis=0):
        out[tuple(float(v) for v in g)] = data[np.all(data[:, :4] == g, axis=1)]
    return out


def _curve(data, g):
    rows = data[np.all(np.isclose(data[:, :4], g), axis=1)]
    assert rows.shape == (19, 8), f"geometry {g} missing or incomplete"
    return rows


def _stall(rows):
    return rows[np.argmax(rows[:, CL]), 4]


@pytest.mark.parametrize("path", [RISING, FALLING])
def test_shape_and_order(path):
    data = _load(path)
    assert data.shape == (247, 8)
    geoms = _curves(data)
    assert len(geoms) == 13
    for rows in geoms.values():
        np.testing.assert_array_equal(rows[:, 4], AOA)
    # rows are sorted by geometry (lexicographic), then ascending AoA
    keys = [tuple(r[:5]) for r in data]
    assert keys == sorted(keys)
    assert np.all(np.isfinite(data))


def test_geometries_span_table1(rising):
    g = rising[:, :4]
    assert np.all(g >= LOW - 1e-9) and np.all(g <= HIGH + 1e-9)
    np.testing.assert_allclose(g.min(axis=0), LOW)
    np.testing.assert_allclose(g.max(axis=0), HIGH)
    geoms = _curves(rising)
    for named in (REF, SWEET, MIN, MAX, CENTRE):
        assert any(np.allclose(k, named) for k in geoms), named
    # the 8 one-at-a-time points: each size at its range end, others at the centre
    for j in range(4):
        for v in (LOW[j], HIGH[j]):
            p = np.array(CENTRE)
            p[j] = v
            assert any(np.allclose(k, p) for k in geoms), p


def test_reference_anchor_at_25(rising):
    row = _curve(rising, REF)[5]
    assert row[4] == 25.0
    assert abs(row[CD] - 0.23) < 0.005
    assert abs(row[CL] - 0.74) < 0.005
    assert abs(row[CM] - 0.18) < 0.005


def test_reference_stall_and_lift_to_drag(rising):
    rows = _curve(rising, REF)
    assert _stall(rows) == 30.0  # PIV13: stall at 29-30 deg
    for i in (5, 6):  # AoA 25 and 30: L/D ~ 3 (Johnson)
        assert 2.5 <= rows[i, CL] / rows[i, CD] <= 3.5


def test_cl_max_every_geometry(rising):
    for g, rows in _curves(rising).items():
        assert 0.9 <= rows[:, CL].max() <= 1.1, g


def test_sweet_spot_stalls_later(rising):
    sweet, lo, hi = (_curve(rising, g) for g in (SWEET, MIN, MAX))
    assert _stall(sweet) > _stall(lo) and _stall(sweet) > _stall(hi)
    i35 = 7
    assert sweet[i35, CL] >= 0.95  # still attached at 35 deg (stall at 34)
    for rows in (lo, hi):  # stalled below 29 deg: dropped by 35 deg
        assert rows[i35, CL] <= 0.75 * rows[:, CL].max()
        assert rows[i35, CL] < sweet[i35, CL] - 0.2
    # away from the stall the three curves are close (seed Fig. 9)
    for i in range(0, 6):
        assert abs(sweet[i, CL] - lo[i, CL]) < 0.03 and abs(sweet[i, CL] - hi[i, CL]) < 0.03


def test_abrupt_drop_after_stall(rising):
    for g, rows in _curves(rising).items():
        i = int(np.argmax(rows[:, CL]))
        assert i + 2 < 19, g
        after = rows[i + 1 : i + 3]  # 5 and 10 deg after the stall
        assert after[:, CL].min() <= 0.75 * rows[i, CL], g
        assert after[:, CM].min() <= 0.75 * rows[:, CM].max(), g


def test_normal_flat_disc_at_90(rising):
    for g, rows in _curves(rising).items():
        assert 1.1 <= rows[-1, CD] <= 1.2, g
        assert abs(rows[-1, CL]) < 0.05 and abs(rows[-1, CM]) < 0.05, g


@pytest.mark.parametrize("path", [RISING, FALLING])
def test_symmetry_and_positive_drag(path):
    data = _load(path)
    at0 = data[data[:, 4] == 0.0]
    assert at0.shape[0] == 13
    assert np.all(at0[:, CL] == 0.0) and np.all(at0[:, CM] == 0.0)
    assert np.all(data[:, CD] > 0.0)
    for g, rows in _curves(data).items():
        assert np.all(np.diff(rows[:, CD]) > 0), g  # CD grows smoothly with AoA


def test_falling_branch(rising, falling):
    np.testing.assert_array_equal(falling[:, :5], rising[:, :5])
    np.testing.assert_array_equal(falling[:, CD], rising[:, CD])  # no hysteresis in CD
    low = rising[:, 4] <= 25.0
    np.testing.assert_array_equal(falling[low], rising[low])
    assert np.all(falling[~low, CL] <= rising[~low, CL])
    assert np.all(falling[~low, CM] <= rising[~low, CM])
    # a real hysteresis loop: lower CL on the falling branch between 25 deg and the stall
    for g in (REF, SWEET, MIN, MAX):
        f, r = _curve(falling, g), _curve(rising, g)
        assert f[6, CL] < r[6, CL] - 0.2, g  # AoA 30
        np.testing.assert_array_equal(f[-4:], r[-4:])  # well past the stall: same
    sweet_f, sweet_r = _curve(falling, SWEET), _curve(rising, SWEET)
    assert sweet_f[7, CL] < sweet_r[7, CL] - 0.2  # AoA 35, before the sweet spot's drop ends


def test_generator_reproduces_shipped_files(tmp_path):
    script = DATA / "generate_default.py"
    subprocess.run(
        [sys.executable, str(script), "--out-dir", str(tmp_path), "--quiet"],
        check=True,
        capture_output=True,
        timeout=120,
    )
    for name in ("seo2014_model.csv", "seo2014_model_falling.csv"):
        assert (tmp_path / name).read_bytes() == (DATA / name).read_bytes(), name
