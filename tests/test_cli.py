"""The command line: outputs, plots, and bad input (exit 2, message names flag/value/range, nothing written)."""

import json

import numpy as np
import pytest

from discus_jax import variables as V
from discus_jax.cli import main


def run(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_simulate_json_and_plot(capsys, tmp_path):
    png = tmp_path / "throw.png"
    rc, out, _ = run(capsys, "simulate", "--json", "--plot", str(png))
    assert rc == 0
    d = json.loads(out)
    assert set(d) == {
        "distance_m",
        "x_m",
        "y_m",
        "flight_time_s",
        "in_sector",
        "landed",
        "resolved",
        "max_height_m",
        "release_aoa_deg",
    }
    assert d["landed"] and d["in_sector"]
    assert 60 < d["distance_m"] < 90
    assert abs(d["distance_m"] - np.hypot(d["x_m"], d["y_m"])) < 1e-9
    assert png.stat().st_size > 10_000


def test_simulate_vacuum_left_handed_and_low_release(capsys):
    rc, out, _ = run(capsys, "simulate", "--json", "--no-aero")
    assert rc == 0 and json.loads(out)["landed"]
    # outside the GA box but physical: left-handed spin, 10 degree release
    rc, out, _ = run(capsys, "simulate", "--json", "--r", "-6", "--gamma", "10")
    assert rc == 0 and json.loads(out)["landed"]


def test_simulate_not_landed_is_not_a_distance(capsys):
    rc, out, _ = run(capsys, "simulate", "--json", "--t-max", "1")
    d = json.loads(out)
    assert rc == 0 and d["landed"] is False and d["distance_m"] is None


@pytest.mark.parametrize(
    "argv, flag, text",
    [
        (["--mass", "0"], "--mass", "(0, inf)"),
        (["--mass", "nan"], "--mass", "finite"),
        (["--it", "-0.1"], "--it", "(0, inf)"),
        (["--w", "0"], "--w", "(0, inf)"),
        (["--thk", "inf"], "--thk", "finite"),
        (["--gamma", "90"], "--gamma", "(-90, 90)"),
        (["--gamma", "-95"], "--gamma", "(-90, 90)"),
        (["--rho", "0"], "--rho", "(0, 2]"),
        (["--speed", "-3"], "--speed", "(0, 40]"),
        (["--release", "1", "1", "0.2"], "--release", "[-3, 0)"),
        (["--rho", "1e6"], "--rho", "(0, 2]"),
        (["--speed", "1e6"], "--speed", "(0, 40]"),
        (["--r", "1e6"], "--r", "[-30, 30]"),
        (["--r", "200"], "--r", "[-30, 30]"),
        (["--p", "1e4"], "--p", "[-10, 10]"),
        (["--dt", "0"], "--dt", "(0, 0.1]"),
        (["--dt", "auto", "--formulation", "body"], "--dt auto", "--formulation inertial"),
        (["--wind", "nan", "0", "0"], "--wind", "finite"),
    ],
)
def test_simulate_bad_input(capsys, tmp_path, argv, flag, text):
    png = tmp_path / "never.png"
    rc, out, err = run(capsys, "simulate", *argv, "--plot", str(png))
    assert rc == 2
    assert flag in err and text in err, err
    assert not png.exists()


def test_simulate_non_number_exits_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--mass", "heavy"])
    assert e.value.code == 2


def test_bad_table_exits_2(capsys, tmp_path):
    bad = tmp_path / "t.csv"
    bad.write_text("d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl\n50,6,38,181,0,0.1,0\n")
    rc, _, err = run(capsys, "simulate", "--aero-table", str(bad))
    assert rc == 2 and "column 'cm'" in err and str(bad) in err


def test_aero_json_and_plot(capsys, tmp_path):
    png = tmp_path / "aero.png"
    rc, out, _ = run(capsys, "aero", "--aoa", "-25", "0", "25", "--json", "--plot", str(png))
    assert rc == 0
    d = json.loads(out)
    c = {r["aoa_deg"]: r for r in d["coefficients"]}
    assert c[25.0]["cl"] > 0.5 and c[-25.0]["cl"] == pytest.approx(-c[25.0]["cl"])
    assert c[-25.0]["cd"] == pytest.approx(c[25.0]["cd"]) and abs(c[0.0]["cl"]) < 1e-12
    assert png.exists()
    rc, _, err = run(capsys, "aero", "--aoa", "100")
    assert rc == 2 and "--aoa" in err and "[-90, 90]" in err


def test_sweep_grid_csv_heatmap_json(capsys, tmp_path):
    csv, png = tmp_path / "s.csv", tmp_path / "s.png"
    rc, out, _ = run(
        capsys,
        "sweep",
        "--grid",
        "gamma=30:40:3",
        "--grid",
        "pitch=20:40:2",
        "--out",
        str(csv),
        "--plot",
        str(png),
        "--json",
        "--chunk",
        "4",
        "--backend",
        "xla",
    )
    assert rc == 0
    s = json.loads(out)
    assert s["throws"] == 6 and s["devices"] == 2 and s["backend"] == "xla"
    rows = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(rows) == 6 and np.allclose(rows["gamma"], [30, 30, 35, 35, 40, 40])
    assert png.exists()


def test_sweep_bad_input(capsys, tmp_path):
    rc, _, err = run(capsys, "sweep", "--grid", "gamma=30:40:3", "--plot", str(tmp_path / "x.png"))
    assert rc == 2 and "two-variable" in err and not (tmp_path / "x.png").exists()
    rc, _, err = run(capsys, "sweep")
    assert rc == 2 and "--grid" in err


def test_sweep_devices_flag(capsys):
    rc, out, _ = run(capsys, "sweep", "--random", "6", "--devices", "1", "--json")
    assert rc == 0 and json.loads(out)["devices"] == 1
    rc, _, err = run(capsys, "sweep", "--random", "6", "--devices", "5")
    assert rc == 2 and "--devices = 5" in err


def test_auto_step_in_simulate_and_sweep_text(capsys):
    """The inertial default is the per-throw step; the text outputs say which step ran."""
    rc, out, _ = run(capsys, "simulate", "--formulation", "inertial")
    assert rc == 0 and "dt auto (20 ms for this throw)" in out, out
    rc, out, _ = run(capsys, "simulate", "--formulation", "inertial", "--dt", "0.0025")
    assert rc == 0 and "dt 2.5 ms" in out
    rc, out, _ = run(capsys, "sweep", "--random", "6")
    assert rc == 0 and "inertial dt auto (per throw)" in out, out


def test_output_into_a_closed_pipe_is_not_an_error():
    """`discus-jax simulate | head -1` ends quietly instead of with a BrokenPipeError traceback."""
    import subprocess
    import sys

    r = subprocess.run(
        f"{sys.executable} -m discus_jax.cli simulate | head -1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.stdout.startswith("distance"), r.stdout
    assert "Traceback" not in r.stderr and "BrokenPipe" not in r.stderr, r.stderr


# --------------------------------------------------------------------------- issue 13: every bad input an exit 2


def files_under(folder):
    """Every file and folder below ``folder`` (hidden temporary files included)."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def refused(capsys, tmp_path, argv, *needles):
    """Run ``argv`` in ``tmp_path``; assert exit 2, each needle in the message, nothing written."""
    before = files_under(tmp_path)
    rc, out, err = run(capsys, *argv)
    assert rc == 2, (rc, out, err)
    for n in needles:
        assert str(n) in err, (n, err)
    assert "Traceback" not in err
    assert files_under(tmp_path) == before
    return err


@pytest.fixture
def odd_paths(tmp_path):
    """A folder, a file and a path below that file."""
    (tmp_path / "adir").mkdir()
    (tmp_path / "f.txt").write_text("a file\n")
    return {"dir": tmp_path / "adir", "file": tmp_path / "f.txt", "below_file": tmp_path / "f.txt" / "x.png"}


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["simulate", "--plot"], "--plot"),
        (["aero", "--plot"], "--plot"),
        (["sweep", "--random", "10", "--out"], "--out"),
        (["sweep", "--grid", "gamma=25:50:3", "--grid", "pitch=10:50:3", "--out", "{tmp}/h.csv", "--plot"], "--plot"),
    ],
)
@pytest.mark.parametrize("where", ["/proc/x.png", "dir", "below_file", "missing/x.png"])
def test_output_paths_checked_before_computing(capsys, tmp_path, odd_paths, argv, flag, where):
    """Unwritable folders, a folder where a file goes, a file where a folder goes, a missing folder."""
    target = {"dir": odd_paths["dir"], "below_file": odd_paths["below_file"]}.get(where, where)
    if where == "missing/x.png":
        target = tmp_path / "missing" / "x.png"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv] + [str(target)]
    why = {
        "/proc/x.png": "cannot write in folder /proc",
        "dir": "is a folder",
        "below_file": "is a file, not a folder",
        "missing/x.png": "does not exist",
    }[where]
    refused(capsys, tmp_path, argv, flag, target, why)


def test_optimize_out_paths(capsys, tmp_path, odd_paths):
    base = ["optimize", "--preset", "quick", "--out"]
    refused(capsys, tmp_path, base + ["/proc/dj_out"], "--out", "/proc/dj_out", "cannot create a folder in /proc")
    err = refused(capsys, tmp_path, base + [odd_paths["file"]], "--out", "is a file, not a folder")
    assert "--resume" not in err
    refused(capsys, tmp_path, base + [odd_paths["below_file"]], "--out", "is a file, not a folder")


def test_resume_and_out_together_refused(capsys, tmp_path):
    (tmp_path / "d").mkdir()
    refused(capsys, tmp_path, ["optimize", "--resume", tmp_path / "d", "--out", tmp_path / "e"], "--resume", "--out")


@pytest.mark.parametrize("chunk", ["0", "-1"])
def test_sweep_chunk_must_be_positive(capsys, tmp_path, chunk):
    refused(capsys, tmp_path, ["sweep", "--random", "10", "--chunk", chunk, "--out", tmp_path / "s.csv"], "--chunk")


def test_sweep_grid_axis_of_length_one_plots_a_profile(capsys, tmp_path):
    csv, png = tmp_path / "h.csv", tmp_path / "h.png"
    argv = ["sweep", "--grid", "gamma=30:30:1", "--grid", "pitch=10:50:5", "--plot", png, "--out", csv]
    rc, out, err = run(capsys, *argv, "--chunk", "8")
    assert rc == 0, err
    assert png.stat().st_size > 10_000 and len(np.genfromtxt(csv, delimiter=",", names=True)) == 5
    assert f"plot {png}" in out and f"out  {csv}" in out
    assert files_under(tmp_path) == ["h.csv", "h.png"]  # no temporary file left


def write_bad_tables(tmp_path):
    binary = tmp_path / "binary.csv"
    binary.write_bytes(bytes(range(256)) * 8)
    latin1 = tmp_path / "latin1.csv"
    latin1.write_bytes("d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm # Größe\n".encode("latin-1"))
    return binary, latin1


@pytest.mark.parametrize("command", ["simulate", "aero"])
def test_aero_table_not_text(capsys, tmp_path, command):
    for table in write_bad_tables(tmp_path):
        refused(capsys, tmp_path, [command, "--aero-table", table, "--plot", tmp_path / "p.png"], table, "UTF-8")


def test_table_messages_print_plain_numbers(capsys, tmp_path):
    t = tmp_path / "t.csv"
    t.write_text("d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl,cm\n50,6,38,181,0,0.1,0,0\n50,6,38,181,45,0.5,0.5,0.1\n")
    err = refused(capsys, tmp_path, ["aero", "--aero-table", t], t, "(50, 6, 38, 181) mm")
    assert "np." not in err and "float64" not in err


@pytest.mark.parametrize("argv", [["--r", "1e6"], ["--p", "1e4"], ["--r", "1e6", "--json", "--plot", "rr.png"]])
def test_simulate_unresolved_throw_is_a_clear_error(capsys, tmp_path, argv):
    argv = [str(tmp_path / a) if a.endswith(".png") else a for a in argv]
    err = refused(capsys, tmp_path, ["simulate", *argv], argv[0])
    assert "resolved" in err or "valid range" in err


def test_simulate_plot_without_suffix_prints_the_path_written(capsys, tmp_path):
    rc, out, err = run(capsys, "simulate", "--no-aero", "--plot", tmp_path / "adir")
    assert rc == 0, err
    assert files_under(tmp_path) == ["adir.png"] and f"plot          {tmp_path / 'adir.png'}" in out
    refused(capsys, tmp_path, ["simulate", "--plot", tmp_path / "x.txt"], "--plot", "unknown figure format")


def test_robustness_from_json_nan_names_file_and_key(capsys, tmp_path):
    design = {n: float(v) for n, v in zip(V.NAMES, V.SWEET_SPOT)}
    bad = tmp_path / "nan.json"
    bad.write_text(json.dumps({"design": dict(design, mass=float("nan"))}))  # json writes NaN
    refused(capsys, tmp_path, ["robustness", "--from", bad], bad, "mass", "nan")
    missing = tmp_path / "missing.json"
    missing.write_text(json.dumps({k: v for k, v in design.items() if k != "w"}))
    refused(capsys, tmp_path, ["robustness", "--from", missing], missing, "'w' missing")
    both = tmp_path / "both.json"
    both.write_text(json.dumps(dict(design, it=0.0058)))
    refused(capsys, tmp_path, ["robustness", "--from", both], both, "'i_t' and 'it'")
    latin = tmp_path / "latin.json"
    latin.write_bytes('{"gr\xf6\xdfe": 1}'.encode("latin-1"))
    refused(capsys, tmp_path, ["robustness", "--from", latin], latin, "cannot read")


def test_robustness_from_json_flag_spellings(tmp_path):
    from discus_jax.cli.flags import design_from_file

    spelled = {v.flag[2:]: float(x) for v, x in zip(V.VARIABLES, V.SWEET_SPOT)}  # it, dfca, rmr ...
    p = tmp_path / "flags.json"
    p.write_text(json.dumps(spelled))
    assert np.array_equal(design_from_file(p), V.SWEET_SPOT)
    assert design_from_file(p, {"mass": 1.02})[V.index("mass")] == 1.02


def test_grid_names_accept_both_spellings():
    from discus_jax.sweep import grid_designs, parse_grid

    for name, flag in (("i_t", "it"), ("d_fca", "dfca"), ("r_mr", "rmr")):
        assert parse_grid(f"{flag}=1:2:3")[0] == name == parse_grid(f"{name}=1:2:3")[0]
    with pytest.raises(V.InputError, match="given twice"):
        grid_designs(V.SWEET_SPOT, [parse_grid("it=0.0055:0.006:2"), parse_grid("i_t=0.0055:0.006:2")])
    with pytest.raises(V.InputError, match="unknown variable 'spin'"):
        parse_grid("spin=1:2:3")


def test_top_view_is_seen_from_above(tmp_path, monkeypatch):
    """Z_E points down, so seen from above with X_E to the right, +Y_E (the thrower's right) points down the page."""
    import matplotlib.pyplot as plt

    from discus_jax import plots

    figs = []
    monkeypatch.setattr(plots.plt, "close", lambda fig: figs.append(fig))
    pos = np.array([[1.0, 1.0, -1.6], [40.0, 8.0, -14.0], [70.0, 13.0, -0.5]])
    plots.plot_trajectory(pos, (75.0, 13.6), tmp_path / "t.png")
    ax3, top, side = figs[0].axes[:3]
    assert top.yaxis_inverted() and not top.xaxis_inverted()
    assert "thrower's right" in top.get_ylabel() and "from above" in top.get_title()
    assert ax3.yaxis_inverted()  # (X, Y, height) is left-handed: the 3-D view is not mirrored
    assert not side.yaxis_inverted()
    plt.close(figs[0])


def test_optimize_start_line_counts_what_history_counts(capsys, tmp_path):
    """Generation 0 (the initial population) is evaluated too: the start-up line includes it."""
    out = tmp_path / "run"
    argv = ["optimize", "--pop", "4", "--generations", "1", "--mc-samples", "2", "--quiet", "--out", out]
    rc, so, se = run(capsys, *argv)
    assert rc == 0, se
    announced = int(so.splitlines()[0].split("n = 2: ")[1].split(" trajectories")[0].replace(",", ""))
    rows = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
    # generation 0 (4 x 3) + generation 1: 4 offspring and the 4 resampled survivors, x (1 + 2) each
    assert announced == int(np.atleast_1d(rows["evaluations"])[-1]) == 4 * 3 + 2 * 4 * 3


def run_folder(tmp_path, checkpoint: bytes):
    """A run folder as ``optimize --out`` leaves it, with ``checkpoint.npz`` replaced by ``checkpoint``."""
    from discus_jax.optimization.checkpoint import CHECKPOINT
    from discus_jax.optimization.config import OptimizeConfig

    d = tmp_path / "run"
    d.mkdir()
    cfg = OptimizeConfig(pop=4, generations=1, mc_samples=2)
    (d / "run.json").write_text(json.dumps({"config": cfg.to_json()}))
    (d / CHECKPOINT).write_bytes(checkpoint)
    return d


@pytest.mark.parametrize("kind", ["truncated", "empty", "random"])
def test_resume_corrupt_checkpoint_is_exit_2_naming_the_file(capsys, tmp_path, kind):
    import io

    buf = io.BytesIO()
    np.savez(buf, leaf0=np.arange(1000.0), generation=np.asarray(1))
    good = buf.getvalue()
    data = {"truncated": good[: len(good) // 2], "empty": b"", "random": np.random.default_rng(0).bytes(4096)}[kind]
    d = run_folder(tmp_path, data)
    err = refused(capsys, tmp_path, ["optimize", "--resume", d], "--resume", "checkpoint.npz")
    assert "allow_pickle" not in err


@pytest.mark.parametrize("command", ["simulate", "aero", "robustness", "optimize", "sweep", "refine", "sensitivity"])
def test_every_command_is_registered_with_its_help(capsys, command):
    with pytest.raises(SystemExit) as e:
        main([command, "--help"])
    assert e.value.code == 0 and f"usage: discus-jax {command}" in capsys.readouterr().out
