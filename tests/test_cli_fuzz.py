"""Fuzz: random malformed invocations of every subcommand end with exit 2, a message and nothing written.

Each case is a command's valid (fast to refuse) base plus one or two faults drawn with
a fixed seed from the command's own flags: a non-number, an out-of-range or NaN value,
a missing value, an unknown flag or choice, an unwritable or odd output path, a binary,
Latin-1 or missing input file, a malformed grid or flag combination. Every fault is
refused before any throw is computed, so the cases run in-process in seconds. No two
faults of a command repair each other (a later flag overrides an earlier one), so
every case stays malformed.
"""

import json
import random

import pytest

from discus_jax import variables as V
from discus_jax.cli import main

N_CASES = 99  # 11 per command
SEED = 20141215

# Faults every command with the design / conditions / integrator / aero groups takes.
PHYSICS = [
    ["--mass", "heavy"],
    ["--mass", "-1"],
    ["--mass", "nan"],
    ["--gamma", "95"],
    ["--thk", "inf"],
    ["--w", "0"],
    ["--it", "-0.1"],
    ["--rho", "0"],
    ["--speed", "-3"],
    ["--g", "0"],
    ["--sector", "200"],
    ["--il", "-1"],
    ["--il", "nan"],
    ["--release", "1", "1", "2"],
    ["--release", "1", "1"],
    ["--wind", "nan", "0", "0"],
    ["--dt", "0"],
    ["--dt", "1"],
    ["--dt", "nan"],
    ["--dt", "soon"],
    ["--t-max", "0"],
    ["--t-max", "1e9"],
    ["--formulation", "euler"],
    ["--interp", "cubic"],
    ["--aero-table", "{binary}"],
    ["--aero-table", "{latin1}"],
    ["--aero-table", "{tmp}/nope.csv"],
    ["--aero-table", "{dir}"],
    ["--aero-table", "{nocm}"],
    ["--hysteresis", "--aero-table", "{nocm}"],
    ["--bogus"],
    ["--mass"],
]
PLOT = [
    ["--plot", "/proc/x.png"],
    ["--plot", "{dir}"],
    ["--plot", "{file}/x.png"],
    ["--plot", "{tmp}/missing/x.png"],
    ["--plot", "{tmp}/x.txt"],
]
COMMANDS = {
    "simulate": (["simulate", "--plot", "{tmp}/ok.png"], PHYSICS + PLOT + [["--dt", "auto", "--formulation", "body"]]),
    "aero": (
        ["aero", "--plot", "{tmp}/ok.png"],
        PLOT
        + [
            ["--aoa", "100"],
            ["--aoa", "nan"],
            ["--aoa"],
            ["--dfca", "0"],
            ["--rmr", "-1"],
            ["--w", "wide"],
            ["--interp", "cubic"],
            ["--aero-table", "{binary}"],
            ["--aero-table", "{latin1}"],
            ["--aero-table", "{dir}"],
        ],
    ),
    "sweep": (
        ["sweep", "--grid", "gamma=30:40:3", "--grid", "pitch=20:40:2", "--out", "{tmp}/ok.csv"],
        PHYSICS
        + PLOT
        + [
            ["--grid", "gamma"],
            ["--grid", "gamma=1:2"],
            ["--grid", "spin=1:2:3"],
            ["--grid", "gamma=1:2:0"],
            ["--grid", "gamma=nan:1:3"],
            ["--grid", "gamma=1:2:x"],
            ["--grid", "it=0.0055:0.006:2", "--grid", "i_t=0.0055:0.006:2"],
            ["--grid", "mass=-1:1:3"],
            ["--random", "5"],
            ["--seed", "-1"],
            ["--chunk", "0"],
            ["--chunk", "-1"],
            ["--chunk", "many"],
            ["--devices", "0"],
            ["--devices", "99"],
            ["--out", "/proc/x.csv"],
            ["--out", "{dir}"],
            ["--out", "{file}/x.csv"],
            ["--out", "{tmp}/ok.png", "--plot", "{tmp}/ok.png"],
            ["--coordinator", "localhost:1234"],
            ["--num-processes", "2"],
        ],
    ),
    "robustness": (
        ["robustness", "--mc-samples", "8"],
        PHYSICS
        + [
            ["--mc-samples", "1"],
            ["--mc-samples", "few"],
            ["--sampler", "halton"],
            ["--seed", "-1"],
            ["--from", "{tmp}/nope.json"],
            ["--from", "{binary}"],
            ["--from", "{latin1}"],
            ["--from", "{nan_json}"],
            ["--from", "{list_json}"],
            ["--from", "{short_json}"],
            ["--from", "{dir}"],
            ["--from", "{bad_csv}"],
            ["--from", "{front_csv}", "--row", "5"],
            ["--from", "{short_json}", "--row", "0"],
            ["--plot", "{tmp}/x.png"],
        ],
    ),
    "refine": (
        ["refine", "--steps", "1", "--mc-samples", "2", "--fresh-samples", "2", "--out", "{tmp}/ref"],
        PHYSICS
        + [
            ["--fix", "bogus"],
            ["--fix", *V.NAMES],
            ["--objective", "robust"],
            ["--objective", "best"],
            ["--lambda", "nan"],
            ["--objective", "robust", "--lambda", "-1"],
            ["--optimizer", "newton"],
            ["--steps", "0"],
            ["--steps", "few"],
            ["--mc-samples", "1"],
            ["--fresh-samples", "1"],
            ["--lr", "0"],
            ["--clip", "nan"],
            ["--sector-tau", "0"],
            ["--refine-dt", "1"],
            ["--refine-t-max", "-1"],
            ["--seed", "-1"],
            ["--roll", "50"],
            ["--row", "3"],
            ["--backend", "native", "--hysteresis"],
            ["--from", "{nan_json}"],
            ["--from", "{bad_csv}"],
            ["--from", "{front_csv}", "--row", "9"],
            ["--front", "{tmp}/nope.csv"],
            ["--front", "{binary}"],
            ["--front", "{bad_csv}"],
            ["--front", "{front_csv}", "--gamma", "30"],
            ["--front", "{front_csv}", "--optimizer", "lbfgs"],
            ["--front", "{front_csv}", "--from", "{short_json}"],
            ["--out", "{file}"],
            ["--out", "{file}/sub"],
            ["--out", "{tmp}/missing/sub"],
            ["--out", "/proc/dj_out"],
        ],
    ),
    "explore": (
        ["explore", "--no-browser", "--port", "0"],
        [
            ["--port", "-1"],
            ["--port", "65536"],
            ["--port", "http"],
            ["--run", "{tmp}/missing"],
            ["--run", "{file}"],
            ["--run", "{tmp}"],
            ["--run", ""],
            ["--host", ""],
        ],
    ),
    "sensitivity": (
        ["sensitivity", "--mc-samples", "4", "--oat-samples", "2", "--plot", "{tmp}/ok.png"],
        PHYSICS
        + PLOT
        + [
            ["--mc-samples", "1"],
            ["--oat-samples", "1"],
            ["--oat-samples", "x"],
            ["--seed", "-1"],
            ["--from", "{nan_json}"],
            ["--from", "{list_json}"],
            ["--from", "{bad_csv}"],
            ["--from", "{front_csv}", "--row", "-1"],
            ["--backend", "native", "--hysteresis"],
            ["--backend", "gpu"],
        ],
    ),
    "optimize": (
        ["optimize", "--pop", "8", "--generations", "2", "--mc-samples", "3", "--out", "{tmp}/run"],
        PHYSICS
        + [
            ["--pop", "3"],
            ["--pop", "many"],
            ["--generations", "0"],
            ["--mc-samples", "1"],
            ["--sampler", "halton"],
            ["--checkpoint-every", "0"],
            ["--algorithm", "cmaes-scalarized", "--cmaes-k", "4"],
            ["--algorithm", "bfgs"],
            ["--sampler", "sobol", "--seed", "-2"],
            ["--preset", "huge"],
            ["--out", "/proc/dj_out"],
            ["--out", "{file}"],
            ["--out", "{file}/run"],
            ["--out", "{busy}"],
            ["--resume", "{tmp}/none"],
            ["--resume", "{dir}"],
            ["--resume", "{file}"],
        ],
    ),
    "calibrate": (
        ["calibrate", "--throws", "{throws_csv}", "--track", "{track_csv}", "--out", "{tmp}/cal"],
        [
            ["--throws", "{tmp}/nope.csv"],
            ["--throws", "{binary}"],
            ["--throws", "{latin1}"],
            ["--throws", "{dir}"],
            ["--throws", "{front_csv}"],
            ["--throws", ""],
            ["--track", "{back_track}"],
            ["--track", "{ghost_track}"],
            ["--track", "{binary}"],
            ["--holdout", "0"],
            ["--holdout", "5"],
            ["--folds", "1"],
            ["--holdout", "1", "--folds", "2"],
            ["--basis", "0"],
            ["--basis", "x"],
            ["--coefficients", "cx"],
            ["--prior-sd", "nan"],
            ["--prior-sd", "0.1", "0.2"],
            ["--sigma-track", "0"],
            ["--sigma-landing", "-1"],
            ["--nuisance", "spin=2"],
            ["--nuisance", "r"],
            ["--nuisance", "r=-1"],
            ["--aoa-support", "50", "10"],
            ["--dt", "nan"],
            ["--max-steps", "0"],
            ["--rho", "0"],
            ["--il", "-1"],
            ["--wind", "nan", "0", "0"],
            ["--wind-profile", "log", "--roughness", "20"],
            ["--aero-table", "{binary}"],
            ["--aero-table", "{nocm}"],
            ["--interp", "seo2014"],
            ["--out", "{file}"],
            ["--out", "{busy}"],
            ["--out", "/proc/dj_out"],
            ["--out", "{tmp}/missing/sub"],
            ["--out", "{throws_csv}"],
            ["--seed", "-1"],
        ],
    ),
}


def _throws_csv() -> str:
    """calibrate's observations: two throws with landing points (the fixtures add their track, a track
    whose t goes back and one of a throw the throws file lacks)."""
    from discus_jax.calibration.data import THROW_DESIGN_COLUMNS

    head = ["throw", *THROW_DESIGN_COLUMNS, "speed_mps", "release_x_m", "release_y_m", "release_z_m"]
    rows = [
        ["A", *(f"{v:g}" for v in V.SWEET_SPOT), "25", "1", "1", "-1.6", "70", "10"],
        ["B", *(f"{v:g}" for v in V.design(gamma=30.0)), "25", "1", "1", "-1.6", "60", "5"],
    ]
    return "\n".join(",".join(r) for r in [[*head, "landing_x_m", "landing_y_m"], *rows]) + "\n"


def fixtures(tmp):
    """The input files and folders the faults name."""
    (tmp / "adir").mkdir()
    (tmp / "busy").mkdir()
    (tmp / "busy" / "keep.txt").write_text("keep\n")
    (tmp / "f.txt").write_text("a file\n")
    (tmp / "binary.bin").write_bytes(bytes(range(256)) * 4)
    (tmp / "latin1.txt").write_bytes("d_fca_mm,Größe\n".encode("latin-1"))
    (tmp / "nocm.csv").write_text("d_fca_mm,r_mr_mm,thk_mm,w_mm,aoa_deg,cd,cl\n50,6,38,181,0,0.1,0\n")
    design = {n: float(v) for n, v in zip(V.NAMES, V.SWEET_SPOT)}
    (tmp / "nan.json").write_text(json.dumps({"design": dict(design, r=float("nan"))}))
    (tmp / "list.json").write_text(json.dumps(list(design.values())))
    (tmp / "short.json").write_text(json.dumps({"gamma": 30.0}))
    (tmp / "front.csv").write_text(",".join(V.NAMES) + "\n" + ",".join(str(v) for v in V.SWEET_SPOT) + "\n")
    (tmp / "bad.csv").write_text(",".join(V.NAMES[:-1]) + "\n" + ",".join(str(v) for v in V.SWEET_SPOT[:-1]) + "\n")
    (tmp / "throws.csv").write_text(_throws_csv())
    track = "throw,t_s,x_m,y_m,z_m\n"
    (tmp / "track.csv").write_text(track + "A,0.1,3.5,1.5,-3\nA,0.2,6,,\nB,0.1,3.4,1.4,-2.5\n")
    (tmp / "back.csv").write_text(track + "A,0.2,3.5,1.5,-3\nA,0.1,6,,\n")
    (tmp / "ghost.csv").write_text(track + "Z,0.2,3.5,1.5,-3\n")
    return {
        "throws_csv": str(tmp / "throws.csv"),
        "track_csv": str(tmp / "track.csv"),
        "back_track": str(tmp / "back.csv"),
        "ghost_track": str(tmp / "ghost.csv"),
        "tmp": str(tmp),
        "dir": str(tmp / "adir"),
        "busy": str(tmp / "busy"),
        "file": str(tmp / "f.txt"),
        "binary": str(tmp / "binary.bin"),
        "latin1": str(tmp / "latin1.txt"),
        "nocm": str(tmp / "nocm.csv"),
        "nan_json": str(tmp / "nan.json"),
        "list_json": str(tmp / "list.json"),
        "short_json": str(tmp / "short.json"),
        "front_csv": str(tmp / "front.csv"),
        "bad_csv": str(tmp / "bad.csv"),
    }


def cases():
    rng = random.Random(SEED)
    names = sorted(COMMANDS)
    out = []
    for i in range(N_CASES):
        cmd = names[i % len(names)]  # every command about equally often
        base, faults = COMMANDS[cmd]
        picked = rng.sample(faults, rng.choice((1, 1, 2)))
        # after the base: a fault on a flag the base sets too overrides it (argparse keeps the last)
        out.append(list(base) + [tok for f in picked for tok in f])
    return out


CASES = cases()


def snapshot(folder):
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


def test_every_command_of_the_command_line_is_fuzzed():
    """The cases cover the command line's own list of commands: a new command without fuzz cases fails."""
    from discus_jax.cli import COMMANDS as CLI_COMMANDS

    assert {c[0] for c in CASES} == {m.__name__.rsplit(".", 1)[-1] for m in CLI_COMMANDS}


@pytest.mark.parametrize("argv", CASES, ids=[" ".join(c)[:70] for c in CASES])
def test_malformed_invocation_exits_2_and_writes_nothing(argv, tmp_path, capsys):
    subs = fixtures(tmp_path)
    argv = [a.format(**subs) for a in argv]
    before = snapshot(tmp_path)
    capsys.readouterr()
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse: a malformed flag
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2, (rc, err)
    assert err.strip().splitlines()[-1].startswith(("discus-jax", "usage")) or "error:" in err, err
    assert "Traceback" not in err
    assert snapshot(tmp_path) == before
