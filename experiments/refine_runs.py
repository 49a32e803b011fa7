"""The refine results table: single-design refinements from three starts, each flown by the command
line, on the native kernel's tangents and on the XLA reference, compared on the same fresh throws.

Each run is ``discus-jax refine --from START --objective O --steps 40 --out DIR`` in a fresh process
(timed from outside: start-up, compilation and files included; the JAX compilation cache a folder of
this run's own, empty at the start, so the first run of each shape compiles), once with
``--backend auto`` (on a CPU: the native kernel, differentiated by its forward-mode tangents) and
once with ``--backend xla`` (reverse mode through XLA's scan loop: the reference). Settings: Adam lr
0.05, clip 1, SAA n = 64 (common random numbers), seed 0, a fixed 10 ms step while refining; start
and end re-estimated on 2000 fresh perturbed throws at the default step (keys independent of the
SAA set), hard sector, ± one standard error (paired bootstrap for the gain). Both backends see the
same SAA set and the same fresh throws, so their difference is the backends' alone; it is given in
units of the gain's standard error.

Starts: the sweet spot of the seed-estimator paper study (``experiments/results/paper_study_mc50``,
chosen by the seed-style knee rule), that of the default paper study
(``experiments/results/paper_study``, chosen by the legal rule), Table 2's design, and a stored quick
preset's sweet spot (``experiments/results/refine/quick_sweet_spot.json``, an input of this table).
Then ``discus-jax sensitivity`` of the seed-estimator study's sweet spot (its text and bar chart).

Usage::

    python experiments/refine_runs.py [--steps 40] [--backends auto,xla] [--out experiments/results/refine]
        [--quick] [--tables]

writes ``summary.json``, its table ``summary.md``, each run's ``refine.json`` as
``<start>_<objective>.json`` (and ``xla/<start>_<objective>.json``), the expected-legal runs' plots
and ``sensitivity_paper.{txt,png}`` into ``--out``. ``--quick``: one start, 2 steps, SAA n = 4, 20 fresh
throws (a smoke test).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import TABLES_HELP, command, machine, md_table, num, pct, pm, rel, stored, table_line, write_markdown

HERE = Path(__file__).resolve().parent

#: (label, start file or None for Table 2's design, its words in the table)
STARTS = (
    ("paper", HERE / "results" / "paper_study_mc50" / "sweet_spot.json", "seed-estimator paper study's sweet spot"),
    ("default", HERE / "results" / "paper_study" / "sweet_spot.json", "default paper study's sweet spot"),
    ("table2", None, "Table 2 design"),
    ("quick", HERE / "results" / "refine" / "quick_sweet_spot.json", "quick sweet spot"),
)
#: (start label, objective name, extra flags): the refinements of the table
RUNS = (
    ("paper", "expected-legal", []),
    ("paper", "distance", []),
    ("paper", "robust", ["--lambda", "1"]),
    ("default", "expected-legal", []),
    ("table2", "expected-legal", []),
    ("quick", "expected-legal", []),
    ("quick", "distance", []),
    ("quick", "robust", ["--lambda", "1"]),
)
OBJECTIVE_WORDS = {"expected-legal": "expected legal", "distance": "distance alone", "robust": "robust, −FD + 1·F2"}


def discus(argv: list[str], env: dict) -> tuple[float, str]:
    """``discus-jax ARGV`` in a fresh process: (wall s from outside, stdout); exits on failure."""
    exe = Path(sys.executable).with_name("discus-jax")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "discus_jax.cli"]
    t0 = time.perf_counter()
    r = subprocess.run([*cmd, *argv], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode:
        raise SystemExit(f"discus-jax {' '.join(argv)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return wall, r.stdout


def _est(e: dict) -> dict:
    return {"value": e["value"], "se": e["se"]}


def run_row(doc: dict, wall: float) -> dict:
    """The table's figures of one refine.json (and its wall time from outside)."""

    def state(s):
        o = s["out_of_sample"]
        return {
            "distance_m": o["distance"]["value"],
            "expected_legal_m": _est(o["expected_legal"]),
            "f2_m": _est(o["f2"]),
            "foul_fraction": _est(o["foul_fraction"]),
            "objective_m": _est(o["objective_m"]),
        }

    c = doc["cost"]
    return {
        "backend": doc["settings"].get("backend"),
        "start": state(doc["start"]),
        "end": state(doc["end"]),
        "end_design": doc["end"]["design"],
        "gain_in_sample_m": doc["gain"]["in_sample_m"],
        "gain_out_of_sample_m": _est(doc["gain"]["out_of_sample_m"]),
        "verdict": doc["gain"]["verdict"],
        "trajectories": {"refine": c["refine_trajectories"], "fresh": c["fresh_trajectories"]},
        "refine_wall_s": c["refine_wall_s"],
        "refine_compile_s": c["refine_compile_s"],
        "wall_s": wall,
    }


def compare(a: dict, b: dict) -> dict:
    """Native against XLA for one refinement: the end designs' largest difference (Table 1 units) and
    the out-of-sample gains' difference, also in units of the (native) gain's standard error (None for
    a gain without one: distance alone, the nominal throw's)."""
    names = list(a["end_design"])
    dx = max(abs(a["end_design"][n] - b["end_design"][n]) for n in names)
    g_a, g_b = a["gain_out_of_sample_m"], b["gain_out_of_sample_m"]
    d = g_a["value"] - g_b["value"]
    return {
        "end_design_max_abs_diff": dx,
        "gain_diff_m": d,
        "gain_diff_in_se": abs(d) / g_a["se"] if g_a["se"] > 1e-9 else None,
        "speedup_wall": b["wall_s"] / a["wall_s"],
    }


def _worst_se(summary: dict) -> str:
    r = [c["gain_diff_in_se"] for c in (x.get("comparison") for x in summary["runs"]) if c and c["gain_diff_in_se"]]
    return f" The largest gain difference is {max(r):.0e} of its standard error." if r else ""


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as the refine results table."""
    rows = []
    seen = set()
    words = {s: w for s, _, w in STARTS}
    for r in summary["runs"]:
        n = r.get("auto") or r.get("xla")
        if r["start"] not in seen:
            seen.add(r["start"])
            s = n["start"]
            rows.append([f"{words[r['start']]} (start)", num(s["distance_m"]), pm(s["expected_legal_m"]["value"],
                         s["expected_legal_m"]["se"]), pm(s["f2_m"]["value"], s["f2_m"]["se"], ".3f"),
                         pct(s["foul_fraction"]["value"]), "", "", "", ""])  # fmt: skip
        e = n["end"]
        g = n["gain_out_of_sample_m"]
        traj = f"{n['trajectories']['refine']:,} + {n['trajectories']['fresh']:,}"
        walls = []
        for b in ("auto", "xla"):
            if r.get(b):
                walls.append(f"{r[b]['wall_s']:.0f} s ({r[b]['refine_compile_s']:.0f} s)")
            else:
                walls.append("–")
        cmp_ = r.get("comparison")
        agree = (
            "–" if cmp_ is None else f"gain {cmp_['gain_diff_m']:+.0e} m, design {cmp_['end_design_max_abs_diff']:.0e}"
        )
        rows.append([f"→ {OBJECTIVE_WORDS[r['objective']]}", num(e["distance_m"]), pm(e["expected_legal_m"]["value"],
                     e["expected_legal_m"]["se"]), pm(e["f2_m"]["value"], e["f2_m"]["se"], ".3f"),
                     pct(e["foul_fraction"]["value"]), f"{n['gain_in_sample_m']:+.2f} / {pm(g['value'], g['se'], '+.2f')}",
                     traj, " / ".join(walls), agree])  # fmt: skip
    st = summary["settings"]
    sens = summary.get("sensitivity")
    lines = [
        f"Each refinement: `discus-jax refine --from START --objective O --steps {st['steps']}` (Adam lr 0.05, clip 1, "
        f"SAA n = {st['mc_samples']}, seed 0, fixed 10 ms step), start and end re-estimated on "
        f"{st['fresh_samples']:,} fresh perturbed throws at the default step (hard sector, ± one standard error). "
        "Gain: the objective's, in sample (the SAA set the gradient saw; distance alone: the nominal throw) / out "
        "of sample (the fresh throws, paired). Figures from the native-tangent run (`--backend auto` on this CPU). "
        "Wall: the command from outside, a fresh process each (compilation inside it in brackets; one compilation "
        "cache for the whole table, empty at its start), native / XLA. Native vs XLA (`--backend xla`, the same "
        "SAA and fresh throws): the difference of the out-of-sample gains and the end designs' largest "
        "difference (Table 1 units)." + _worst_se(summary),
        "",
        *md_table(
            [
                "start → objective",
                "nominal distance [m]",
                "expected legal (fresh) [m]",
                "F2 (fresh) [m]",
                "fouls (fresh)",
                "gain in / out of sample [m]",
                "trajectories (refine + fresh)",
                "wall (compile), native / XLA",
                "native vs XLA",
            ],
            rows,
        ),  # fmt: skip
        "",
    ]
    if sens:
        lines += [
            f"`discus-jax sensitivity --from {rel(sens['from'])}` took {sens['wall_s']:.1f} s from outside "
            f"(`sensitivity_paper.txt`, `sensitivity_paper.png`).",
            "",
        ]
    lines.append(table_line(summary, "python experiments/refine_runs.py"))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=40, help="refine steps")
    ap.add_argument("--backends", default="auto,xla", help="comma-separated: auto (native on a CPU), xla")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "refine")
    ap.add_argument("--quick", action="store_true", help="one start, 2 steps, tiny samples (smoke test)")
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = ap.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "refine_runs.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    backends = [b.strip() for b in a.backends.split(",") if b.strip()]
    bad = [b for b in backends if b not in ("auto", "xla")]
    if bad or not backends:
        raise SystemExit(f"--backends {a.backends}: valid values are auto, xla (comma-separated)")
    steps, n_saa, n_fresh = (2, 4, 20) if a.quick else (a.steps, 64, 2000)
    runs = [r for r in RUNS if r[0] == "table2"] if a.quick else list(RUNS)
    starts = {s: p for s, p, _ in STARTS}
    a.out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    summary: dict = {
        "settings": {"steps": steps, "mc_samples": n_saa, "fresh_samples": n_fresh, "backends": backends},
        "runs": [],
    }
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(Path(tmp) / "jax_cache"))
        for start, objective, extra in runs:
            row: dict = {"start": start, "objective": objective}
            src = starts[start]
            for b in backends:
                d = Path(tmp) / f"{start}_{objective}_{b}"
                argv_ = ["refine", "--objective", objective, *extra, "--steps", str(steps), "--mc-samples",
                         str(n_saa), "--fresh-samples", str(n_fresh), "--backend", b, "--quiet", "--out", str(d)]  # fmt: skip
                if src is not None:
                    argv_ += ["--from", str(src)]
                wall, _ = discus(argv_, env)
                doc = json.loads((d / "refine.json").read_text())
                row[b] = run_row(doc, wall)
                dst = a.out / ("" if b == "auto" else "xla") / f"{start}_{objective}.json"
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(d / "refine.json", dst)
                if b == "auto" and objective == "expected-legal":
                    shutil.copyfile(d / "refine.png", a.out / f"{start}_{objective}.png")
                g = row[b]["gain_out_of_sample_m"]
                print(f"{start} -> {objective} ({b} = {row[b]['backend']}): gain out of sample "
                      f"{g['value']:+.3f} ± {g['se']:.3f} m, {wall:.1f} s from outside "
                      f"({row[b]['refine_compile_s']:.1f} s compiling)", flush=True)  # fmt: skip
            if "auto" in row and "xla" in row:
                row["comparison"] = compare(row["auto"], row["xla"])
            summary["runs"].append(row)
        if not a.quick:
            src = starts["paper"]
            png = Path(tmp) / "sensitivity_paper.png"
            wall, text = discus(["sensitivity", "--from", str(src), "--plot", str(png)], env)
            (a.out / "sensitivity_paper.txt").write_text(text.replace(str(png), rel(a.out / png.name)))
            shutil.copyfile(png, a.out / "sensitivity_paper.png")
            summary["sensitivity"] = {"from": str(src), "wall_s": wall}
            print(f"sensitivity: {wall:.1f} s from outside", flush=True)
    summary["wall_s"] = time.perf_counter() - t_start
    summary["command"] = command(__file__, argv)
    summary["machine"] = machine() | {"host": platform.node()}
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    print(f"wrote {a.out / 'summary.json'}, {a.out / 'summary.md'}")
    return summary


if __name__ == "__main__":
    main()
