"""Synthetic validation of ``discus-jax calibrate``: throws flown by the diffrax reference through a
table the calibration never sees, calibrated on 30, predicted on 10.

The truth ("EFD-like") table is the shipped model (``aero_data/seo2014_model.csv``, resampled
onto a 1° grid) with the seed's own CFD/EFD statements made true: CFD under-predicts CD and CL
(CFD/EFD < 1) and over-predicts CM by about 20 % (section 3), so::

    CD_true = CD / 0.92,   CL_true = CL / 0.94,   CM_true = CM / 1.2      (every geometry, every AoA)

(a proportional change, not of the calibration's B-spline form). 40 releases around Table 2's
sweet spot (speed 22-27 m/s, γ 30-42°, χ -5..15°, Ψ -5..5°, Θ 25-40°, Φ 20-45°, P, Q ±0.2 rev/s,
R 5-7 rev/s; the sweet spot's equipment) are flown by :func:`discus_jax.reference_flight`
(adaptive Dopri8, rtol = atol = 1e-11) through the truth; each gives its landing point and a
10 Hz track (x, y, z from 0.1 s to landing), all with 5 cm Gaussian noise per coordinate.
``discus-jax calibrate --holdout 10`` then fits the shipped table to 30 of them (drawn with
``--seed 0``) and predicts the other 10; it runs in a subprocess under ``/usr/bin/time -v``, so the
wall time is measured from outside and includes the start, the compilation and the outputs.

Reported (``results/calibration/synthetic/``): the held-out median landing error before and
after (targets: <= 0.25 m and <= 1/4 of the uncalibrated), the calibration's wall time
(target: <= 2 min on 2 cores; the machine's load is recorded), and the recovered CD, CL, CM
against the truth over the AoA the flights visit, at the sweet-spot geometry.

Usage::

    python experiments/calibration_synthetic.py [--quick] [--out DIR] [--regenerate]
    python experiments/calibration_synthetic.py --tables   # summary.md again from the stored summary.json

writes ``summary.json``, its table ``summary.md``, ``coefficients.png``, the generated throws
(``data/``, reused unless ``--regenerate``) and the calibration's folder (``run/``) into ``--out``
(default ``experiments/results/calibration/synthetic/``). ``--quick``: 6 throws (4 + 2 held out),
at most 3 LM steps, a smoke run.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import ROOT, TABLES_HELP, command, machine, md_table, num, rel, stored, table_line, write_markdown  # noqa: E402

import discus_jax as dj  # noqa: E402
from discus_jax import aero  # noqa: E402
from discus_jax.calibration.correction import fine_table  # noqa: E402
from discus_jax.calibration.data import THROW_DESIGN_COLUMNS  # noqa: E402

RATIO = np.array([1 / 0.92, 1 / 0.94, 1 / 1.2])  # CD, CL, CM truth / shipped
NOISE = 0.05  # m


def truth_model() -> aero.AeroModel:
    fine = fine_table(aero.default_model().table)
    t = aero.table_from_curves(
        fine.geometry, fine.aoa_deg, fine.coeffs * RATIO, source="truth: CD/0.92, CL/0.94, CM/1.2"
    )
    return aero.AeroModel(table=t)


def releases(n: int, seed: int):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = dj.design(
            gamma=rng.uniform(30, 42), chi=rng.uniform(-5, 15), yaw=rng.uniform(-5, 5), pitch=rng.uniform(25, 40),
            roll=rng.uniform(20, 45), p=rng.uniform(-0.2, 0.2), q=rng.uniform(-0.2, 0.2), r=rng.uniform(5, 7),
        )  # fmt: skip
        out.append((x, float(rng.uniform(22, 27))))
    return out


def generate(folder: Path, n: int, seed: int) -> dict:
    """Fly ``n`` throws by the reference through the truth; write ``throws.csv``, ``track.csv``."""
    folder.mkdir(parents=True, exist_ok=True)
    truth = truth_model()
    rng = np.random.default_rng(seed + 1000)
    rows, trows = [], []
    ts = np.arange(0.1, 10.0, 0.1)
    t0 = time.perf_counter()
    for k, (x, speed) in enumerate(releases(n, seed)):
        ref = dj.reference_flight(jnp.asarray(x), dj.Conditions(speed=speed), truth, ts=jnp.asarray(ts))
        assert bool(ref.landed)
        tr = ref.trajectory
        valid = np.asarray(tr.valid)
        pos = np.asarray(tr.y)[valid, :3] + rng.normal(0, NOISE, (int(valid.sum()), 3))
        land = np.array([float(ref.x), float(ref.y)]) + rng.normal(0, NOISE, 2)
        tid = f"S{k:02d}"
        rows.append([tid, *(f"{v:.10g}" for v in x), f"{speed:.10g}", "1", "1", "-1.6", *(f"{v:.4f}" for v in land)])
        trows += [[tid, f"{t:.1f}", *(f"{v:.4f}" for v in p)] for t, p in zip(ts[valid], pos)]
    head = [
        "throw",
        *THROW_DESIGN_COLUMNS,
        "speed_mps",
        "release_x_m",
        "release_y_m",
        "release_z_m",
        "landing_x_m",
        "landing_y_m",
    ]
    with open(folder / "throws.csv", "w", newline="") as f:
        csv.writer(f).writerows([head, *rows])
    with open(folder / "track.csv", "w", newline="") as f:
        csv.writer(f).writerows([["throw", "t_s", "x_m", "y_m", "z_m"], *trows])
    return {"throws": n, "track_points": len(trows), "generate_s": time.perf_counter() - t0}


def run_cli(data: Path, out: Path, holdout: int, extra=()) -> dict:
    """``discus-jax calibrate`` on the generated throws, in a subprocess under ``/usr/bin/time -v`` (the
    wall time from outside: start, compilation, fit, outputs), the 1-minute load before and after."""
    cmd = [
        "/usr/bin/time", "-v", sys.executable, "-m", "discus_jax.cli", "calibrate",
        "--throws", rel(data / "throws.csv"), "--track", rel(data / "track.csv"),
        "--holdout", str(holdout), "--seed", "0", "--out", rel(out), *extra,
    ]  # fmt: skip
    load0 = os.getloadavg()[0]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    if p.returncode != 0:
        raise SystemExit(f"calibrate failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (?:(\d+):)?(\d+):([\d.]+)", p.stderr)
    assert m is not None, p.stderr
    wall = 3600 * int(m.group(1) or 0) + 60 * int(m.group(2)) + float(m.group(3))
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", p.stderr).group(1))  # pyright: ignore[reportOptionalMemberAccess]
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))  # pyright: ignore[reportOptionalMemberAccess]
    return {"command": "discus-jax " + " ".join(cmd[6:]), "wall_s": wall, "user_s": user, "max_rss_mb": rss / 1024, "load_1min_before": load0,
            "load_1min_after": os.getloadavg()[0], "stdout": p.stdout.splitlines()}  # fmt: skip


def coefficient_errors(cal_dir: Path, visited) -> dict:
    """Max |C - C_true| over the visited |AoA| at the sweet-spot geometry: shipped vs calibrated."""
    x_si = dj.to_si(jnp.asarray(dj.SWEET_SPOT))
    models = {
        "truth": truth_model(),
        "shipped": aero.default_model(),
        "calibrated": aero.default_model(table=cal_dir / "calibrated_table.csv"),
    }
    a = np.linspace(visited[0], visited[1], 200)
    c = {
        k: np.asarray(jax.vmap(lambda t, m=m: aero.coefficients(m, aero.prepare(m, x_si), t))(jnp.asarray(a)))
        for k, m in models.items()
    }
    out = {}
    for j, name in enumerate(("cd", "cl", "cm")):
        out[name] = {
            "shipped_max_abs_error": float(np.max(np.abs(c["shipped"][:, j] - c["truth"][:, j]))),
            "calibrated_max_abs_error": float(np.max(np.abs(c["calibrated"][:, j] - c["truth"][:, j]))),
            "shipped_rms_error": float(np.sqrt(np.mean((c["shipped"][:, j] - c["truth"][:, j]) ** 2))),
            "calibrated_rms_error": float(np.sqrt(np.mean((c["calibrated"][:, j] - c["truth"][:, j]) ** 2))),
        }
    return out, a, c


def figure(path: Path, a, c, doc) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = doc["curves"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for j, name in enumerate(("cd", "cl", "cm")):
        ax = axes[j]
        ax.plot(a, c["truth"][:, j], "k", lw=2, label="truth (never seen)")
        ax.plot(a, c["shipped"][:, j], "C0--", label="shipped (base)")
        ax.plot(a, c["calibrated"][:, j], "C3", label="calibrated")
        g = np.asarray(curves["aoa_deg"])
        sel = (g >= a[0]) & (g <= a[-1])
        mid = np.asarray(curves[f"{name}_calibrated"])[sel]
        sd = np.asarray(curves[f"{name}_sd"])[sel]
        ax.fill_between(g[sel], mid - 2 * sd, mid + 2 * sd, color="C3", alpha=0.2, lw=0, label="±2 sd")
        ax.set_xlabel("|AoA| [deg] (visited range)")
        ax.set_ylabel(name.upper())
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    s = doc["summary"]["landing"]
    fig.suptitle(
        f"synthetic calibration: held-out median landing error {s['uncalibrated_on_held_out_m']:.2f} m -> {s['held_out_m']:.3f} m",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: held-out errors before and after against the
    issue's targets, the wall time, the recovered coefficients."""
    th, cal, land, trk = (
        summary["throws"],
        summary["calibration"],
        summary["held_out_landing_m"],
        summary["held_out_track_rms_m"],
    )
    tg = summary["targets"]
    ok = lambda b: "met" if b else "**missed**"  # noqa: E731
    rows = [
        ["held-out median landing error [m]", num(land["uncalibrated_median"], ".3f"), num(land["calibrated_median"], ".3f"),
         f"<= 0.25 m: {ok(tg['held_out_median_le_0.25_m'])}; <= 1/4 of uncalibrated (x{land['ratio']:.2f}): "
         f"{ok(tg['held_out_le_quarter_of_uncalibrated'])}"],
        ["held-out median track RMS [m]", num(trk["uncalibrated_on_held_out_m"], ".3f"), num(trk["held_out_m"], ".3f"), ""],
        ["in-sample median track RMS [m]", num(trk["uncalibrated_on_calibrating_m"], ".3f"), num(trk["in_sample_m"], ".3f"), ""],
    ]  # fmt: skip
    coef = [
        [c.upper(), f"{v['shipped_rms_error']:.4f} / {v['shipped_max_abs_error']:.4f}",
         f"{v['calibrated_rms_error']:.4f} / {v['calibrated_max_abs_error']:.4f}"]
        for c, v in summary["coefficients_over_visited_aoa"].items()
    ]  # fmt: skip
    lo, hi = summary["aoa_visited_deg"]
    fit = summary["fit"]
    load = f"{cal['load_1min_before']:.1f}" + (f" / {cal['load_1min_after']:.1f}" if "load_1min_after" in cal else "")
    nc = summary["not_constrained_by_the_data"]
    lines = [
        f"{th['calibrating']} calibrating and {th['held_out']} held-out throws flown by the diffrax reference through "
        f"a truth the calibration never sees ({summary['truth']}); landing points and {th['track_hz']} Hz tracks "
        f"with {100 * th['noise_m']:g} cm noise; the shipped table calibrated (`--holdout {th['held_out']}`).",
        "",
        *md_table(["", "uncalibrated (shipped)", "calibrated", "target"], rows),
        "",
        f"Recovered coefficients against the truth at the sweet-spot geometry over the |AoA| the flights visit "
        f"({lo:.1f}-{hi:.1f}°), RMS / max |error|:",
        "",
        *md_table(["coefficient", "shipped", "calibrated"], coef),
        "",
        f"The calibration: {fit['steps']} Levenberg-Marquardt steps at a fixed {1e3 * fit['step_s']:g} ms step, "
        f"{cal['wall_s']:.1f} s wall from outside (`time`, start and compilation included; target <= 120 s: "
        f"{ok(tg['wall_le_120_s'])}), {cal['user_s']:.1f} s user, {cal['max_rss_mb']:.0f} MB; 1-minute load "
        f"{load} (before / after; the machine is shared). "
        + (f"{len(nc)} correction directions not constrained by the data." if nc else "Every correction direction is constrained by the data."),
        "",
        table_line(summary, "python experiments/calibration_synthetic.py"),
    ]  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="6 throws (4 + 2 held out), at most 3 LM steps")
    ap.add_argument("--out", type=Path, default=ROOT / "experiments" / "results" / "calibration" / "synthetic")
    ap.add_argument("--regenerate", action="store_true", help="fly the throws again (default: reuse DIR/data)")
    ap.add_argument("--seed", type=int, default=1, help="the releases' and the noise's seed (1)")
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = ap.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "calibration_synthetic.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    n, held = (6, 2) if a.quick else (40, 10)
    data = a.out / "data"
    gen = None
    if a.regenerate or not (data / "throws.csv").exists():
        gen = generate(data, n, a.seed)
    run_dir = a.out / "run"
    if run_dir.exists():
        shutil.rmtree(run_dir)  # this script's own earlier run
    timing = run_cli(data, run_dir, held, ("--max-steps", "3") if a.quick else ())
    doc = json.loads((run_dir / "calibration.json").read_text())
    coef, grid, curves = coefficient_errors(run_dir, doc["aoa_visited_deg"])
    s = doc["summary"]["landing"]
    summary = {
        "truth": "the shipped table resampled to 1°, CD/0.92, CL/0.94, CM/1.2 (the seed's CFD/EFD statements)",
        "throws": {"calibrating": n - held, "held_out": held, "track_hz": 10, "noise_m": NOISE},
        "generation": gen,
        "calibration": {k: v for k, v in timing.items() if k != "stdout"},
        "calibrate_output": timing["stdout"],
        "held_out_landing_m": {
            "uncalibrated_median": s["uncalibrated_on_held_out_m"],
            "calibrated_median": s["held_out_m"],
            "ratio": s["held_out_ratio"],
        },
        "held_out_track_rms_m": doc["summary"]["track_rms"],
        "targets": {
            "held_out_median_le_0.25_m": s["held_out_m"] <= 0.25,
            "held_out_le_quarter_of_uncalibrated": s["held_out_m"] <= 0.25 * s["uncalibrated_on_held_out_m"],
            "wall_le_120_s": timing["wall_s"] <= 120,
        },
        "coefficients_over_visited_aoa": coef,
        "aoa_visited_deg": doc["aoa_visited_deg"],
        "not_constrained_by_the_data": doc["posterior"]["not_constrained_by_the_data"],
        "fit": doc["fit"],
        "command": command(__file__, argv),
        "machine": machine(),
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    figure(a.out / "coefficients.png", grid, curves, doc)
    print(json.dumps({k: summary[k] for k in ("held_out_landing_m", "targets")}, indent=1))
    print(
        f"calibrate: {timing['wall_s']:.1f} s wall, {timing['user_s']:.1f} s user, load {timing['load_1min_before']:.1f}"
    )
    return summary


if __name__ == "__main__":
    main()
