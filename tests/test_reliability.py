"""Inputs nobody tried yet (issue 27's classes): each exits with status 2 and a message naming the
flag or file, before anything is computed, and leaves every file as it was.

* an output that would replace an input (the same name, a hard link, a table named like a figure);
* an output onto a device or a FIFO;
* malformed input files (deeply nested JSON, typed fields of run.json, a checkpoint's contents);
* impossible or meaningless inputs (sizes that make no discus, flags without effect together, a
  design file with strings, booleans or unknown keys, an empty path, a seed no generator takes, a
  step count of minutes, the sensitivity of a throw that never lands);
* a resume that pretends (NaN in a checkpoint; other package versions: said and recorded);
* Ctrl-C in a long sweep acts within seconds.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from discus_jax.cli import main
from discus_jax.variables import SWEET_SPOT, as_dict

TABLE = Path(__file__).resolve().parent.parent / "aero_data" / "seo2014_model.csv"


def snapshot(folder: Path) -> dict:
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(folder))] = (st.st_mode, p.read_bytes() if p.is_file() and not p.is_symlink() else None)
    return out


def refused(capsys, folder: Path, argv, *needles) -> str:
    before = snapshot(folder)
    capsys.readouterr()
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:  # argparse
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)
    assert snapshot(folder) == before
    return err


# ----------------------------------------------------------------------------- outputs onto inputs


def test_an_output_never_replaces_an_input(tmp_path, capsys):
    t = tmp_path / "T.csv"
    shutil.copy(TABLE, t)
    os.link(t, tmp_path / "hard.csv")
    os.symlink(t, tmp_path / "soft.csv")
    for out in ("T.csv", "hard.csv", "soft.csv"):
        refused(
            capsys,
            tmp_path,
            ["sweep", "--random", "4", "--aero-table", t, "--out", tmp_path / out],
            "--out",
            "--aero-table",
        )
    png = tmp_path / "T.png"
    shutil.copy(TABLE, png)
    for cmd in (["simulate"], ["aero"], ["sensitivity", "--mc-samples", "4", "--oat-samples", "2"]):
        refused(
            capsys, tmp_path, [*cmd, "--aero-table", png, "--plot", png], "--plot", "an output never replaces an input"
        )
    d = tmp_path / "d.json"
    d.write_text(json.dumps({"design": as_dict(SWEET_SPOT)}))
    refused(capsys, tmp_path, ["refine", "--from", tmp_path / "refine.json", "--out", tmp_path], "--from")  # missing
    (tmp_path / "refine.json").write_text(d.read_text())
    refused(capsys, tmp_path, ["refine", "--from", tmp_path / "refine.json", "--out", tmp_path], "--out", "--from")
    # calibrate writes into a new (or empty) folder: one holding its observations is refused
    throws = tmp_path / "throws.csv"
    throws.write_text("throw\n")
    refused(capsys, tmp_path, ["calibrate", "--throws", throws, "--out", tmp_path], "--out", "not empty")


def test_an_output_onto_a_device_or_fifo_is_refused(tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    refused(capsys, tmp_path, ["sweep", "--random", "4", "--out", fifo], "--out", "not a regular file")
    assert fifo.is_fifo()
    if Path("/dev/full").exists():
        refused(capsys, tmp_path, ["sweep", "--random", "4", "--out", "/dev/full"], "--out = /dev/full")
        assert Path("/dev/full").is_char_device()


# ----------------------------------------------------------------------------- malformed files


def test_malformed_design_files_name_file_and_key(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    for cmd in ("robustness", "refine"):
        refused(
            capsys,
            tmp_path,
            [cmd, "--from", deep, "--out", tmp_path / "o"] if cmd == "refine" else [cmd, "--from", deep],
            str(deep),
            "nested",
        )
    for name, design, needle in [
        ("str.json", as_dict(SWEET_SPOT) | {"gamma": "35"}, "'gamma' = \"35\" is not a number"),
        ("bool.json", as_dict(SWEET_SPOT) | {"chi": True}, "'chi' = true is not a number"),
        ("extra.json", as_dict(SWEET_SPOT) | {"speed": 25.0}, "unknown key 'speed'"),
        ("nested.json", {"design": as_dict(SWEET_SPOT) | {"bogus": 1}}, "unknown key 'bogus'"),
    ]:
        p = tmp_path / name
        p.write_text(json.dumps(design))
        refused(capsys, tmp_path, ["robustness", "--from", p], str(p), needle)


def test_big_seed_is_refused(tmp_path, capsys):
    refused(capsys, tmp_path, ["robustness", "--seed", "99999999999999999999999"], "--seed", "4294967295")


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run") / "r"
    argv = ["optimize", "--pop", "4", "--generations", "2", "--mc-samples", "2", "--final-samples", "2", "--quiet"]
    assert main([*argv, "--checkpoint-every", "1", "--out", str(d)]) == 0
    return d


@pytest.mark.parametrize(
    "field, value, needle",
    [("pop", "eight", "pop = 'eight': expected an integer"), ("crn", 1, "crn = 1: expected true or false"),
     ("seed", 1.5, "seed = 1.5: expected an integer"), ("conditions", [], "conditions = []: expected an object")],
)  # fmt: skip
def test_run_json_fields_are_typed(finished_run, tmp_path, capsys, field, value, needle):
    d = tmp_path / "r"
    shutil.copytree(finished_run, d)
    meta = json.loads((d / "run.json").read_text())
    meta["config"][field] = value
    (d / "run.json").write_text(json.dumps(meta))
    refused(capsys, tmp_path, ["optimize", "--resume", d], "--resume", "run.json", needle)


@pytest.mark.parametrize("damage", ["negative generation", "nan designs", "nan objectives"])
def test_checkpoint_contents_are_checked(finished_run, tmp_path, capsys, damage):
    d = tmp_path / "r"
    shutil.copytree(finished_run, d)
    z = dict(np.load(d / "checkpoint.npz"))
    if damage == "negative generation":
        z["generation"] = np.asarray(-4)
    else:
        k = "leaf:.population.X" if "designs" in damage else "leaf:.population.F"
        z[k] = z[k] * np.nan
    np.savez(d / "checkpoint.npz", **z)
    err = refused(capsys, tmp_path, ["optimize", "--resume", d], "checkpoint.npz", "holds")
    assert "checkpoint.prev.npz" in err  # how to recover


def test_resume_with_other_versions_is_said_and_recorded(finished_run, tmp_path, capsys):
    d = tmp_path / "r"
    shutil.copytree(finished_run, d)
    meta = json.loads((d / "run.json").read_text())
    meta["versions"]["jax"] = "0.0.1"
    (d / "run.json").write_text(json.dumps(meta))
    capsys.readouterr()
    assert main(["optimize", "--resume", str(d), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "jax 0.0.1" in err
    meta = json.loads((d / "run.json").read_text())
    assert meta["versions"]["jax"] == "0.0.1" and meta["resumed"][-1]["versions"]["jax"] != "0.0.1"


# ----------------------------------------------------------------------------- impossible or meaningless inputs


@pytest.mark.parametrize(
    "argv, needles",
    [
        (["simulate", "--rmr", "200"], ("--rmr = 200 mm", "D_FCA + 2 R_MR < w")),
        (["simulate", "--w", "10"], ("--w = 10 mm",)),
        (["aero", "--dfca", "500", "--w", "181"], ("--dfca = 500 mm", "--w = 181 mm")),
        (["simulate", "--thk", "5"], ("--thk = 5 mm", "2 R_MR <= THK")),
        (["simulate", "--no-aero", "--hysteresis"], ("--no-aero with --hysteresis",)),
        (["simulate", "--falling-table", str(TABLE)], ("--falling-table", "--hysteresis")),
        (["optimize", "--out", ""], ("--out", "empty path")),
        (["simulate", "--dt", "1e-7", "--formulation", "body"], ("--dt 1e-07", "steps")),
        (["sensitivity", "--t-max", "0.5", "--mc-samples", "4", "--oat-samples", "2"], ("does not land", "--t-max")),
    ],
)
def test_impossible_or_meaningless_inputs_are_refused(tmp_path, capsys, argv, needles):
    refused(capsys, tmp_path, argv, *needles)


# ----------------------------------------------------------------------------- sizes the machine cannot hold


@pytest.mark.parametrize(
    "argv, needles",
    [
        (["optimize", "--pop", "100000", "--generations", "1", "--mc-samples", "50"], ("--pop = 100000", "memory", "1.0 GB available")),
        (["optimize", "--pop", "8", "--mc-samples", "10000000"], ("--mc-samples = 10000000", "memory")),
        (["optimize", "--pop", "8", "--final-samples", "100000000"], ("--final-samples = 100000000", "memory")),
        (["refine", "--mc-samples", "10000"], ("--mc-samples = 10000", "steps", "memory")),
        (["refine", "--fresh-samples", "100000000"], ("--fresh-samples = 100000000", "memory")),
        (["sensitivity", "--mc-samples", "10000000"], ("--mc-samples = 10000000", "memory")),
        (["sweep", "--random", "20000000"], ("20,000,000 throws", "memory")),
        (["robustness", "--mc-samples", "300000000"], ("--mc-samples = 300000000", "100,000,000")),
        (["robustness", "--mc-samples", "300000", "--sampler", "sobol"], ("--sampler sobol", "262,144")),
    ],
)  # fmt: skip
def test_sizes_the_machine_cannot_hold_are_refused_with_the_estimate(tmp_path, capsys, monkeypatch, argv, needles):
    """On a machine with 1 GB available (patched), sizes beyond it are refused before any allocation,
    naming the flag, the estimate and the memory available; no run folder is made."""
    from discus_jax import resources

    monkeypatch.setattr(resources, "available_bytes", lambda: 10**9)
    if argv[0] in ("optimize", "refine"):
        argv = [*argv, "--out", str(tmp_path / "new")]
    refused(capsys, tmp_path, argv, *needles)
    assert not (tmp_path / "new").exists()


def test_a_long_robustness_run_is_streamed_in_parts(capsys):
    """More perturbed throws than one call holds are evaluated in parts and pooled (the same
    statistics as one call of all of them, within their standard errors)."""
    from discus_jax.cli import robustness as cmd

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cmd, "STREAM", 64)
        capsys.readouterr()
        assert main(["robustness", "--mc-samples", "257", "--json"]) == 0
        parts = json.loads(capsys.readouterr().out)
    assert main(["robustness", "--mc-samples", "257", "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert parts["n"] == one["n"] == 257
    for k in ("f2_m", "mean_distance_m", "expected_legal_m"):
        assert abs(parts[k] - one[k]) < 4 * (parts[k.replace("_m", "_se_m")] + one[k.replace("_m", "_se_m")]), k


# ----------------------------------------------------------------------------- interruption


def test_ctrl_c_inside_the_native_callback_exits_130(monkeypatch, capsys):
    """A Ctrl-C that lands inside a host callback (the native kernel's pure_callback runs on the main
    thread) reaches the command as JAX's runtime error, not as KeyboardInterrupt: still exit status 130
    (the sweep test below met it once in four suite runs as exit status 1)."""
    import jax
    import jax.numpy as jnp

    import discus_jax.cli.simulate as cli_simulate

    def body(x):
        raise KeyboardInterrupt

    f = jax.jit(lambda x: jax.pure_callback(body, jax.ShapeDtypeStruct(x.shape, x.dtype), x))

    def run(args):
        return f(jnp.ones(2)).block_until_ready()

    monkeypatch.setattr(cli_simulate, "run", run)
    assert main(["simulate"]) == 130
    assert "discus-jax simulate: interrupted" in capsys.readouterr().err

    def fails(x):
        raise ValueError("not an interrupt")

    g = jax.jit(lambda x: jax.pure_callback(fails, jax.ShapeDtypeStruct(x.shape, x.dtype), x))
    monkeypatch.setattr(cli_simulate, "run", lambda args: g(jnp.ones(2)).block_until_ready())
    with pytest.raises(Exception, match="not an interrupt"):
        main(["simulate"])


def test_ctrl_c_stops_a_long_sweep_within_seconds(tmp_path):
    """SIGINT to a 2-million-throw sweep (minutes of work) ends it within a few seconds of its first
    progress, exit status 130, no output file."""
    out = tmp_path / "s.csv"
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    p = subprocess.Popen(
        [sys.executable, "-m", "discus_jax.cli", "sweep", "--random", "2000000", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert p.stderr is not None
        line = p.stderr.readline()  # the first progress line: the sweep is under way
        assert line.startswith("sweep:"), line
        t0 = time.perf_counter()
        p.send_signal(signal.SIGINT)
        rc = p.wait(timeout=60)
        took = time.perf_counter() - t0
    finally:
        p.kill()
    print(f"\nCtrl-C to exit: {took:.2f} s")
    assert rc == 130 and took < 10.0
    assert not out.exists() and not [f for f in tmp_path.iterdir() if f.name.startswith(".")]
