"""The long fuzz of the command line: generated invocations of every command, each a fresh process.

Usage::

    python benchmarks/fuzz.py [--n 240] [--jobs 2] [--seed S] [--timeout 150] [--out PATH]

Every case is a command's cheap valid invocation with one to three mutations drawn (seeded) from
that command's own flags, read from the parser (``discus_jax.cli.build_parser``), so a new flag
is fuzzed without editing this file:

* a number flag gets a non-number, NaN, an infinity, a huge or tiny value, an integer past 2^64,
  a size the machine cannot hold (3e8, 1e12), an empty string, or a value at or past its range;
* a three-number flag gets two values or a NaN; a choice gets an unknown name or another choice;
* a switch is added (flags that have no effect together: ``--no-aero --hysteresis``, ...);
* an input file flag gets a malformed file: binary, Latin-1, empty, truncated, a JSON nested
  100,000 deep, a JSON of strings and booleans or with unknown keys, a CSV missing columns, a
  directory, a missing path, ``/dev/null``, a run folder whose ``run.json`` or checkpoint is damaged;
* an output flag gets another flag's input file, a hard or symbolic link to it, ``/dev/full``,
  ``/dev/null``, a FIFO, a directory, a path below a file or a missing folder, ``''``, ``/proc``.

Each case runs in its own folder with its own copies of the input files. A case passes when it
exits 0 or 2 without a Python traceback, leaves every input file's bytes as they were, and, when
it exits other than 0, leaves nothing new behind (no partial output). A case still running at
``--timeout`` is killed and listed (``explore``'s valid cases serve until killed: those are
expected). Writes ``benchmarks/results/fuzz.json`` and its table ``fuzz.md``; exits 1 if any
case failed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import machine

from discus_jax import variables as V
from discus_jax.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
TABLE = ROOT / "aero_data" / "seo2014_model.csv"
THROWS = ROOT / "experiments" / "results" / "calibration" / "synthetic" / "data" / "throws.csv"
TRACK = THROWS.with_name("track.csv")

#: Each command's cheap valid invocation ({w}: the case's folder).
BASES = {
    "simulate": ["simulate", "--json"],
    "aero": ["aero", "--json"],
    "robustness": ["robustness", "--mc-samples", "16", "--json"],
    "sweep": ["sweep", "--random", "20", "--out", "{w}/sweep.csv"],
    "sensitivity": ["sensitivity", "--mc-samples", "8", "--oat-samples", "2", "--json"],
    "optimize": [
        "optimize",
        "--pop",
        "8",
        "--generations",
        "1",
        "--mc-samples",
        "2",
        "--final-samples",
        "4",
        "--out",
        "{w}/run",
        "--quiet",
    ],  # fmt: skip
    "refine": ["refine", "--steps", "1", "--mc-samples", "2", "--fresh-samples", "4", "--out", "{w}/ref", "--quiet"],
    "explore": ["explore", "--no-browser", "--port", "0"],
    "calibrate": ["calibrate", "--throws", "{w}/in/throws.csv", "--holdout", "1", "--out", "{w}/cal", "--quiet"],
}
NUMBERS = ["-1", "0", "nan", "inf", "-inf", "1e308", "1e-300", "abc", "", "300000000", "1000000000000",
           "99999999999999999999999", "0x10", "\u00bd", "-0", "1e9"]  # fmt: skip
INPUT_FLAGS = {"--aero-table", "--falling-table", "--from", "--front", "--resume", "--run", "--throws", "--track"}
OUTPUT_FLAGS = {"--out", "--plot"}
COMBINATIONS = [
    ["--no-aero", "--hysteresis"],
    ["--no-aero", "--aero-table", "{w}/in/table.csv"],
    ["--falling-table", "{w}/in/table.csv"],
    ["--rmr", "200"],
    ["--w", "10"],
    ["--dfca", "500", "--w", "181"],
    ["--thk", "5", "--rmr", "4"],
    ["--dt", "1e-7", "--formulation", "body"],
    ["--t-max", "0.5"],
]


def fixtures(folder: Path, run: Path | None) -> dict[str, Path]:
    """The input files a case may be given (in ``folder``), by kind."""
    folder.mkdir(parents=True)
    f = {}

    def put(name, data):
        p = folder / name
        p.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
        f[name] = p

    put("table.csv", TABLE.read_bytes())
    put("throws.csv", "\n".join(THROWS.read_text().splitlines()[:5]) + "\n")  # four observed throws
    put("track.csv", "".join(TRACK.read_text().splitlines(keepends=True)[:40]))
    put("table.png", TABLE.read_bytes())  # a table whose name ends in .png
    put("truncated.csv", TABLE.read_bytes()[: len(TABLE.read_bytes()) // 3])
    put("binary.bin", bytes(range(256)) * 8)
    put("latin1.csv", "aoa_deg,caf\u00e9\n1,2\n".encode("latin-1"))
    put("empty.csv", b"")
    put("design.json", json.dumps(V.as_dict(V.design())))
    put("deep.json", "[" * 100_000 + "]" * 100_000)
    put("typed.json", json.dumps({k: ("x" if i % 2 else True) for i, k in enumerate(V.NAMES)}))
    put("unknown.json", json.dumps({**V.as_dict(V.design()), "colour": 3}))
    put("columns.csv", "gamma_deg,chi_deg\n35,-5\n")
    put("nan.csv", ",".join(f"{n}" for n in V.NAMES) + "\n" + ",".join("nan" for _ in V.NAMES) + "\n")
    (folder / "dir").mkdir()
    f["dir"] = folder / "dir"
    if run is not None:
        for name, damage in (("run_ok", None), ("run_pop", "pop"), ("run_deep", "deep"), ("run_ckpt", "ckpt")):
            dst = folder / name
            shutil.copytree(run, dst)
            if damage == "pop":
                d = json.loads((dst / "run.json").read_text())
                d.setdefault("config", d)["pop"] = "eight"
                (dst / "run.json").write_text(json.dumps(d))
            elif damage == "deep":
                (dst / "run.json").write_text("{" * 50_000)
            elif damage == "ckpt":
                ck = dst / "checkpoint.npz"
                ck.write_bytes(ck.read_bytes()[:200])
            f[name] = dst
    return f


def mutations(action: argparse.Action, rng: random.Random, inputs: list[str], w: str) -> list[list[str]]:
    """The faults of one flag (an argument list each)."""
    flag = action.option_strings[-1]
    if action.nargs == 0:
        return [[flag]]
    if flag in INPUT_FLAGS:
        names = ["table.png", "truncated.csv", "binary.bin", "latin1.csv", "empty.csv", "deep.json", "typed.json",
                 "unknown.json", "columns.csv", "nan.csv", "dir", "run_pop", "run_deep", "run_ckpt", "missing.csv",
                 "design.json", "run_ok", "throws.csv", "track.csv"]  # fmt: skip
        return [[flag, f"{w}/in/{n}"] for n in names] + [[flag, "/dev/null"], [flag, ""]]
    if flag in OUTPUT_FLAGS:
        ext = ".png" if flag == "--plot" else ""
        outs = [*inputs, f"{w}/hard{ext}", f"{w}/soft{ext}", "/dev/full", "/dev/null", f"{w}/fifo", f"{w}/in/dir",
                f"{w}/in/table.csv/x{ext}", f"{w}/missing/x{ext}", "", f"/proc/dj{ext}", f"{w}/in/table.csv"]  # fmt: skip
        return [[flag, o] for o in outs]
    if action.choices:
        return [[flag, "bogus"], *[[flag, str(c)] for c in action.choices]]
    if action.nargs == 3:
        return [[flag, "1", "2"], [flag, "nan", "0", "0"], [flag, "1e308", "0", "-1e308"]]
    values = NUMBERS + [str(rng.uniform(-1e3, 1e3))]
    var = next((v for v in V.VARIABLES if v.flag == flag), None)
    if var is not None:  # at and past the GA range
        values += [repr(var.ga_low), repr(var.ga_high), repr(2 * var.ga_high + 1), repr(var.ga_low - 1)]
    return [[flag, v] for v in values]


def cases(n: int, seed: int) -> list[dict]:
    """``n`` generated cases, the commands in turn."""
    rng = random.Random(seed)
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    commands = list(BASES)
    for i in range(n):
        cmd = commands[i % len(commands)]
        actions = [a for a in sub.choices[cmd]._actions if a.option_strings and a.option_strings[0] != "-h"]
        argv = list(BASES[cmd])
        inputs = []
        for _ in range(rng.choice([1, 1, 2, 3])):
            if cmd != "explore" and cmd != "aero" and rng.random() < 0.12:
                argv += rng.choice(COMBINATIONS)
                continue
            action = rng.choice(actions)
            if action.option_strings[-1] in OUTPUT_FLAGS and "{w}/in/table.csv" not in inputs:
                # the table an input, so that the links and the table itself are outputs onto an input
                argv += ["--aero-table", "{w}/in/table.csv"]
                inputs.append("{w}/in/table.csv")
            m = rng.choice(mutations(action, rng, inputs, "{w}"))
            if m[0] in INPUT_FLAGS and len(m) > 1:
                inputs.append(m[1])
            argv += m
        out.append({"id": i, "command": cmd, "argv": argv})
    return out


def snapshot(folder: Path) -> dict[str, str]:
    """Every regular file below ``folder`` and its bytes' hash (links and FIFOs by their kind)."""
    res = {}
    for p in sorted(folder.rglob("*")):
        if p.is_symlink():
            res[str(p)] = "link:" + os.readlink(p)
        elif p.is_fifo():
            res[str(p)] = "fifo"
        elif p.is_file():
            res[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
        elif p.is_dir():
            res[str(p)] = "dir"
    return res


def run_case(case: dict, root: Path, run: Path | None, timeout: float, cache: str) -> dict:
    w = root / f"case{case['id']:04d}"
    fx = fixtures(w / "in", run)
    os.link(fx["table.csv"], w / "hard")
    os.link(fx["table.csv"], w / "hard.png")
    os.symlink(fx["table.csv"], w / "soft")
    os.symlink(fx["table.csv"], w / "soft.png")
    os.mkfifo(w / "fifo")
    argv = [a.replace("{w}", str(w)) for a in case["argv"]]
    before = snapshot(w)
    env = {**os.environ, "DISCUS_JAX_COMPILATION_CACHE": cache, "JAX_PLATFORMS": "cpu"}
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "discus_jax.cli", *argv], capture_output=True, text=True,
                           timeout=timeout, env=env, stdin=subprocess.DEVNULL, cwd=w)  # fmt: skip
        rc, err = p.returncode, p.stderr
    except subprocess.TimeoutExpired as e:
        rc, err = (
            None,
            (e.stderr or b"").decode("utf-8", "replace") if isinstance(e.stderr, bytes) else (e.stderr or ""),
        )
    wall = time.perf_counter() - t0
    after = snapshot(w)
    changed = [k for k, v in before.items() if k.startswith(str(w / "in")) and after.get(k) != v]
    changed += [
        k for k in ("hard", "hard.png", "soft", "soft.png", "fifo") if after.get(str(w / k)) != before[str(w / k)]
    ]
    new = sorted(set(after) - set(before))
    res = {**case, "argv": argv, "rc": rc, "wall_s": round(wall, 2), "stderr_tail": err[-600:]}
    res["traceback"] = "Traceback (most recent call last)" in err
    res["abort"] = rc is not None and (rc < 0 or rc >= 128)
    res["unexpected_exit"] = rc not in (None, 0, 2) and not res["abort"]
    res["inputs_changed"] = changed
    res["partial_outputs"] = new if rc not in (0, None) else []
    res["timed_out"] = rc is None
    res["failed"] = bool(
        res["traceback"] or res["abort"] or res["unexpected_exit"] or changed or res["partial_outputs"]
    )
    shutil.rmtree(w, ignore_errors=True)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=240, help="cases (default 240, the commands in turn)")
    ap.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    ap.add_argument("--seed", type=int, default=20261218)
    ap.add_argument("--timeout", type=float, default=150.0, help="seconds before a case is killed (default 150)")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "fuzz.json")
    a = ap.parse_args(argv)
    all_cases = cases(a.n, a.seed)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="dj_fuzz_") as tmp:
        root = Path(tmp)
        run = root / "base_run"
        subprocess.run([sys.executable, "-m", "discus_jax.cli", *[s.replace("{w}/run", str(run)) for s in BASES["optimize"]]],
                       check=True, capture_output=True)  # fmt: skip
        with ThreadPoolExecutor(a.jobs) as ex:
            results = []

            # explore's valid cases serve until killed: a short limit for them
            def one(c):
                return run_case(c, root, run, min(a.timeout, 20.0) if c["command"] == "explore" else a.timeout, "1")

            for r in ex.map(one, all_cases):
                results.append(r)
                mark = "FAIL" if r["failed"] else ("timeout" if r["timed_out"] else "ok")
                print(f"[{len(results):4d}/{a.n}] {mark:7s} rc={r['rc']} {r['wall_s']:6.1f}s {' '.join(r['argv'])[:150]}",
                      flush=True)  # fmt: skip
    counts = {
        "invocations": len(results),
        "exit_0": sum(r["rc"] == 0 for r in results),
        "exit_2": sum(r["rc"] == 2 for r in results),
        "tracebacks": sum(r["traceback"] for r in results),
        "aborts": sum(r["abort"] for r in results),
        "other_exits": sum(r["unexpected_exit"] for r in results),
        "inputs_changed": sum(bool(r["inputs_changed"]) for r in results),
        "partial_outputs": sum(bool(r["partial_outputs"]) for r in results),
        "timed_out": sum(r["timed_out"] for r in results),
        "timed_out_not_explore": sum(r["timed_out"] and r["command"] != "explore" for r in results),
    }
    res = {
        "machine": machine.machine_info(),
        "command": "python benchmarks/fuzz.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "seed": a.seed,
        "timeout_s": a.timeout,
        "wall_s": round(time.perf_counter() - t0, 1),
        "counts": counts,
        "per_command": {c: sum(r["command"] == c for r in results) for c in BASES},
        "failures": [r for r in results if r["failed"]],
        "timeouts": [{k: r[k] for k in ("command", "argv", "wall_s")} for r in results if r["timed_out"]],
    }
    machine.write_json(a.out, res)
    print(json.dumps(counts))
    return 1 if res["failures"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
