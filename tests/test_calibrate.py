"""``discus-jax calibrate`` / ``dj.calibrate``: input checks (exit 2 naming file, line, column; nothing
written), the correction's basis, and one end-to-end calibration whose truth lies in the model class.

End to end: six throws flown by the simulator (fixed step) through the shipped table plus a
known correction of the calibration's own form (B-splines over the visited AoA), observed
as landing points and 10 Hz tracks without noise; the calibration recovers the correction
and cuts the held-out error, and writes a table every command accepts.
"""

import csv
import json

import jax.numpy as jnp
import numpy as np
import pytest

import discus_jax as dj
from discus_jax import aero
from discus_jax.calibration import Correction, bspline_basis, corrected_table, fine_table
from discus_jax.calibration.data import THROW_DESIGN_COLUMNS, read_throws, read_track
from discus_jax.cli import main

HEAD = ["throw", *THROW_DESIGN_COLUMNS, "speed_mps", "release_x_m", "release_y_m", "release_z_m"]


def _row(tid, x=None, speed=25.0, release=(1.0, 1.0, -1.6)):
    x = dj.SWEET_SPOT if x is None else x
    return [tid, *(f"{v:g}" for v in x), f"{speed:g}", *(f"{v:g}" for v in release)]


def _write(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


def _throws(tmp_path, extra_cols=(), extra=None, rows=None):
    rows = rows or [_row("A"), _row("B", dj.design(gamma=30.0))]
    if extra is not None:
        rows = [r + e for r, e in zip(rows, extra)]
    return _write(tmp_path / "throws.csv", HEAD + list(extra_cols), rows)


def _track(tmp_path, rows):
    return _write(tmp_path / "track.csv", ["throw", "t_s", "x_m", "y_m", "z_m"], rows)


GOOD_TRACK = [["A", "0.1", "3.5", "1.5", "-3"], ["A", "0.2", "6", "", ""], ["B", "0.1", "3.4", "1.4", "-2.5"]]


@pytest.mark.parametrize(
    "case, which, line, column",
    [
        ("missing column", "throws", 1, "speed_mps"),
        ("unknown column", "throws", 1, "colour"),
        ("NaN", "throws", 3, "gamma_deg"),
        ("empty required cell", "throws", 2, "mass_kg"),
        ("design out of range", "throws", 2, "r_revpers"),
        ("duplicated id", "throws", 3, "throw"),
        ("landing half given", "throws", 2, "landing_y_m"),
        ("unknown throw id", "track", 3, "throw"),
        ("t not increasing", "track", 3, "t_s"),
        ("track NaN", "track", 2, "x_m"),
        ("track missing column", "track", 1, "z_m"),
        ("track unknown column", "track", 1, "speed"),
        ("track row without coordinates", "track", 2, "x_m"),
    ],
)
def test_bad_input_exit_2_naming_file_line_column(tmp_path, capsys, case, which, line, column):
    throws, track = _throws(tmp_path), _track(tmp_path, GOOD_TRACK)
    if case == "missing column":
        _write(
            throws,
            [h for h in HEAD if h != "speed_mps"],
            [[c for h, c in zip(HEAD, r) if h != "speed_mps"] for r in (_row("A"), _row("B"))],
        )
    elif case == "unknown column":
        _throws(tmp_path, ["colour"], [["red"], ["blue"]])
    elif case == "NaN":
        r = _row("B")
        r[1] = "nan"
        _throws(tmp_path, rows=[_row("A"), r])
    elif case == "empty required cell":
        r = _row("A")
        r[HEAD.index("mass_kg")] = ""
        _throws(tmp_path, rows=[r, _row("B")])
    elif case == "design out of range":
        _throws(tmp_path, rows=[_row("A", dj.design(r=45.0)), _row("B")])
    elif case == "duplicated id":
        _throws(tmp_path, rows=[_row("A"), _row("A")])
    elif case == "landing half given":
        _throws(tmp_path, ["landing_x_m", "landing_y_m"], [["70", ""], ["", ""]])
    elif case == "unknown throw id":
        _track(tmp_path, [*GOOD_TRACK[:1], ["Z", "0.1", "1", "1", "1"]])
    elif case == "t not increasing":
        _track(tmp_path, [GOOD_TRACK[0], ["A", "0.1", "4", "1", "-3"]])
    elif case == "track NaN":
        _track(tmp_path, [["A", "0.1", "nan", "1", "-3"]])
    elif case == "track missing column":
        _write(track, ["throw", "t_s", "x_m", "y_m"], [r[:4] for r in GOOD_TRACK])
    elif case == "track unknown column":
        _write(track, ["throw", "t_s", "x_m", "y_m", "z_m", "speed"], [r + ["1"] for r in GOOD_TRACK])
    elif case == "track row without coordinates":
        _track(tmp_path, [["A", "0.1", "", "", ""]])
    out = tmp_path / "out"
    rc = main(["calibrate", "--throws", str(throws), "--track", str(track), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    path = throws if which == "throws" else track
    assert f"{path}, line {line}, column {column!r}" in err, err
    assert not out.exists()


def test_a_throw_the_model_cannot_land(tmp_path, capsys):
    # straight up, from 1.6 m, in a 10 m/s updraft: it never comes down within 12 s
    throws = _throws(tmp_path, ["wind_x_mps", "wind_y_mps", "wind_z_mps", "landing_x_m", "landing_y_m"],
                     [["0", "0", "0", "70", "10"], ["0", "0", "-25", "", ""]],
                     rows=[_row("A"), _row("B", dj.design(gamma=85.0, pitch=0.0, roll=0.0), speed=5.0)])  # fmt: skip
    out = tmp_path / "out"
    assert main(["calibrate", "--throws", str(throws), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{throws}, line 3, column 'throw'" in err and "does not land" in err
    assert not out.exists()


def test_out_folder_rules(tmp_path, capsys):
    throws = _throws(tmp_path, ["landing_x_m", "landing_y_m"], [["70", "10"], ["60", "5"]])
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("keep")
    assert main(["calibrate", "--throws", str(throws), "--out", str(full)]) == 2
    assert "not empty" in capsys.readouterr().err and (full / "x").read_text() == "keep"
    assert (
        main(["calibrate", "--throws", str(throws), "--out", str(tmp_path / "o"), "--holdout", "1", "--folds", "2"])
        == 2
    )
    assert "give one of them" in capsys.readouterr().err
    assert main(["calibrate", "--throws", str(throws), "--out", str(tmp_path / "o"), "--holdout", "2"]) == 2
    assert "--holdout = 2: valid range is [1, 1]" in capsys.readouterr().err
    assert main(["calibrate", "--throws", str(throws), "--out", str(tmp_path / "o"), "--nuisance", "spin=2"]) == 2
    assert "unknown design variable" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_readers(tmp_path):
    th = read_throws(_throws(tmp_path, ["landing_x_m", "landing_y_m"], [["70", "10"], ["", ""]]))
    assert th.ids == ("A", "B") and th.lines == (2, 3)
    np.testing.assert_array_equal(th.x[0], dj.SWEET_SPOT)
    assert np.isnan(th.landing[1]).all() and th.landing[0].tolist() == [70.0, 10.0]
    tr = read_track(_track(tmp_path, GOOD_TRACK), th)
    assert tr.t.shape == (2, 2) and np.isnan(tr.t[1, 1]) and np.isnan(tr.pos[0, 1, 1]) and tr.pos[0, 1, 0] == 6.0
    assert tr.count() == 7


def test_basis_partition_and_support():
    a = np.linspace(10.0, 50.0, 401)
    b = bspline_basis(a, 10.0, 50.0, 5)
    assert b.shape == (401, 5) and np.all(b >= 0)
    assert np.all(b[0] == 0) and np.all(b[-1] == 0)  # vanishes at the ends
    assert np.all(bspline_basis(np.array([5.0, 55.0]), 10.0, 50.0, 5) == 0)
    # C2: second differences are smooth (no kink) across the knots
    d2 = np.diff(b, 2, axis=0) / (a[1] - a[0]) ** 2
    assert np.max(np.abs(np.diff(d2, axis=0))) < 0.01
    corr = Correction(10.0, 50.0, 5)
    np.testing.assert_allclose(corr.centres, 10 + 5 * np.arange(2, 7))
    fine = fine_table(aero.default_model().table)
    np.testing.assert_allclose(fine.coeffs[:, ::5], aero.default_model().table.coeffs, atol=1e-15)
    theta = np.arange(15) / 100
    t = corrected_table(fine, corr, theta, np)
    np.testing.assert_allclose(
        t.coeffs - fine.coeffs, np.broadcast_to(corr.delta(theta, fine.aoa_deg, np), t.coeffs.shape), atol=1e-15
    )


# --------------------------------------------------------------------------- end to end

TRUE_THETA = np.array([0.0, 0.02, 0.03, 0.02, 0.0, 0.0, -0.05, -0.08, -0.05, 0.0, 0.0, 0.01, 0.015, 0.01, 0.0])


def _synthetic(tmp_path, n=6):
    """n throws through base + a correction on 0..50 deg, flown at 10 ms (the fit's own step)."""
    base = aero.default_model()
    fine = fine_table(base.table)
    truth = aero.AeroModel(table=corrected_table(fine, Correction(0.0, 50.0, 5), TRUE_THETA, np))
    rng = np.random.default_rng(5)
    rows, trows = [], []
    for k in range(n):
        x = dj.design(
            gamma=rng.uniform(30, 42), pitch=rng.uniform(25, 40), roll=rng.uniform(20, 45), r=rng.uniform(5, 7)
        )
        sp = rng.uniform(23, 27)
        fl = dj.simulate(
            jnp.asarray(x),
            dj.Conditions(speed=sp),
            truth,
            solver=dj.InertialLawsonRK4(step=0.01),
            t_max=6.0,
            record=True,
        )
        tr = fl.trajectory
        for t in np.arange(0.1, float(fl.flight_time), 0.1):
            p = [float(np.interp(t, np.asarray(tr.t), np.asarray(tr.y[:, j]))) for j in range(3)]
            trows.append([f"T{k}", f"{t:.1f}", *(f"{v:.6f}" for v in p)])
        rows.append(_row(f"T{k}", x, sp) + [f"{float(fl.x):.6f}", f"{float(fl.y):.6f}"])
    throws = _write(tmp_path / "throws.csv", HEAD + ["landing_x_m", "landing_y_m"], rows)
    return throws, _track(tmp_path, trows)


def test_calibration_end_to_end(tmp_path, capsys):
    throws, track = _synthetic(tmp_path)
    out = tmp_path / "cal"
    argv = ["calibrate", "--throws", str(throws), "--track", str(track), "--out", str(out), "--holdout", "2",
            "--dt", "0.01", "--aoa-support", "0", "50", "--sigma-track", "0.1", "--sigma-landing", "0.1"]  # fmt: skip
    assert main([*argv, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["summary"]
    assert sorted(p.name for p in out.iterdir()) == ["calibrated_table.csv", "calibration.json", "calibration.png"]
    doc = json.loads((out / "calibration.json").read_text())
    land = summary["landing"]
    assert land["uncalibrated_on_held_out_m"] > 1.0  # the correction matters
    assert land["held_out_m"] < 0.25 * land["uncalibrated_on_held_out_m"]
    theta = np.concatenate([doc["parameters"][c]["theta"] for c in ("cd", "cl", "cm")])
    sd = np.concatenate([doc["parameters"][c]["sd"] for c in ("cd", "cl", "cm")])
    assert np.all(np.abs(theta - TRUE_THETA) < np.maximum(3 * sd, 0.01)), (theta, TRUE_THETA, sd)
    assert doc["posterior"]["directions"][0]["eigenvalue"] >= 1.0
    # the written table is a table every command accepts, and flies the calibrated model
    assert main(["simulate", "--aero-table", str(out / "calibrated_table.csv"), "--strict", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["landed"]
    assert main(["aero", "--aero-table", str(out / "calibrated_table.csv"), "--json"]) == 0
    capsys.readouterr()
    assert main(["robustness", "--aero-table", str(out / "calibrated_table.csv"), "--mc-samples", "8", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)
    # an existing non-empty folder is refused and left alone
    assert main([*argv]) == 2
    assert "not empty" in capsys.readouterr().err
