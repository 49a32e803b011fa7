"""Real measured flights: three video-tracked disc-golf drives (kegiljarhus/shotshaper, GPL-3) and that
disc's CFD coefficient table, uncalibrated vs calibrated (held out) vs shotshaper's own model.

Data: ``experiments/data/shotshaper_disc_flights.json`` holds only the numbers this study needs,
transcribed from the repository (source, commits and licence in the file; none of its code or
files is used): the disc ``dd2`` (diameter 0.211 m, 175 g, I_T = m J_z, I_L = m J_xy, CD, CL, CM over
AoA -90..90: a cambered disc, CL(0) = 0.11, CM(0) = -0.018, so a *signed* table), each throw's
launch conditions and its 30 Hz track (t, x, y; no height) up to the frame where the disc hits
the ground.

Mapping to discus-jax (the seed's frame: X along the field, Y to the right, Z down):

* release at (0, 0, -1.5) m at the first tracked frame (t_s = t - t_0); speed as given;
* the velocity's elevation γ = the given pitch (launch angle), its azimuth χ = -yaw (the
  track's y points left);
* the attitude: shotshaper's Euler angles (roll φ = roll, θ = nose + the launch angle carried
  into the body frame, as its ``initialize_shot``) give its body z axis
  ``n = (-sin θ, sin φ cos θ, cos φ cos θ)`` (z up, y left) in the throw's frame; discus-jax's
  symmetry axis z_b points down through the disc, so ``z_b = (sin θ, sin φ cos θ, -cos φ cos θ)``
  after the heading; Θ, Φ (with Ψ = 0) are solved from ``z_b = C e_z``, eqs (1)-(4);
* spin R = ω / 2π (rev/s; positive: clockwise seen from above, a right-hand backhand), P = Q = 0;
* wind 4.8 m/s along the field's +X (a tail wind), logarithmic: shotshaper's is
  ``ln((z + z0)/z0) / ln((1.5 + z0)/z0)`` with z0 = 0.1 m; discus-jax's ``ln(h/z0)/ln(H/z0)`` with
  H = 1.5 m, z0 = 0.1 m agrees at 1.5 m, is 5 % weaker at 5 m and reaches zero at 0.1 m.

Three models, each against the tracks (RMS of the horizontal position error over the tracked
frames, at equal times) and the landing frame:

1. **uncalibrated**: discus-jax with the dd2 table as published (``simulate``, per-throw step rule);
2. **calibrated, held out**: ``discus-jax calibrate --folds 3`` (leave one throw out: each throw
   predicted by the fit to the other two) with the dd2 table as the base;
3. **shotshaper's model, reconstructed**: its published equations (no wobble; the disc's roll
   rate is ``-M / (ω (I_xy - I_z))``, i.e. ``M / (ω (I_z - I_xy))``; lift and drag in the
   zero-side-slip wind axes; its wind profile), written here from their description and
   integrated by SciPy's RK45 with a ground event. It is a reconstruction, not their code: the
   references file reports their own example landing "about 11-17 % short of the last tracked
   points", which the reconstruction is checked against.

Usage::

    python experiments/calibration_discgolf.py [--out DIR] [--quick] [--nuisance NAME=SD ...]
    python experiments/calibration_discgolf.py --tables   # summary.md again from the stored summary.json

writes ``summary.json``, its table ``summary.md``, ``discgolf.png``, the calibration's inputs
(``inputs/``) and its folder (``run/``) into ``--out`` (default
``experiments/results/calibration/discgolf/``; ``discgolf_nuisance/`` holds the run with
``--nuisance pitch=3 --nuisance roll=3``). ``--quick``: one LM step per fit, a smoke run.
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
from discus_jax.calibration.data import THROW_DESIGN_COLUMNS  # noqa: E402
from discus_jax.rotations import euler_to_quat, quat_to_dcm  # noqa: E402

DATA = ROOT / "experiments" / "data" / "shotshaper_disc_flights.json"
SIZES = (50.0, 6.0, 20.0)  # D_FCA, R_MR, THK placeholders [mm]: a single-geometry table ignores them; I_L is given


def load():
    return json.loads(DATA.read_text())


def dd2_table(d) -> aero.AeroTable:
    disc = d["disc"]
    c = np.stack([disc["cd"], disc["cl"], disc["cm"]], -1)[None]
    return aero.table_from_curves(
        [[*SIZES, 1e3 * disc["diameter_m"]]], disc["alpha_deg"], c, source="dd2 (shotshaper CFD)"
    )


def _normal(th) -> np.ndarray:
    """shotshaper's body z axis (z up, y left) in the throw's heading frame, at release."""
    phi0, nose, pitch = np.radians([th["roll_deg"], th["nose_deg"], th["pitch_deg"]])
    # its initial attitude: (phi, theta, psi) = (roll, nose, 0) + T(roll, nose, 0) (0, pitch, 0)
    phi = phi0 + pitch * np.sin(phi0) * np.sin(nose)
    theta = nose + pitch * np.cos(phi0)
    return np.array([-np.sin(theta), np.sin(phi) * np.cos(theta), np.cos(phi) * np.cos(theta)])


def release(d, th) -> tuple[np.ndarray, dj.Conditions]:
    """The 14 variables (Table 1 units) and the conditions of one throw (module docstring)."""
    disc = d["disc"]
    n_up = _normal(th)
    yaw = np.radians(th["yaw_deg"])
    rot = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    n_field = rot @ n_up  # z up, y left, in the field frame
    zb = -np.array([n_field[0], -n_field[1], -n_field[2]])  # minus the top normal, in X forward, Y right, Z down
    # z_b = C e_z with Ψ = 0: (cosΦ sinΘ, -sinΦ, cosΦ cosΘ)
    roll = -np.degrees(np.arcsin(np.clip(zb[1], -1, 1)))
    pitch = np.degrees(np.arctan2(zb[0], zb[2]))
    m = disc["mass_kg"]
    x = dj.design(
        gamma=th["pitch_deg"], chi=-th["yaw_deg"], yaw=0.0, pitch=pitch, roll=roll, p=0.0, q=0.0,
        r=th["spin_radps"] / (2 * np.pi), i_t=m * disc["J_z_m2"], mass=m,
        d_fca=SIZES[0], r_mr=SIZES[1], thk=SIZES[2], w=1e3 * disc["diameter_m"],
    )  # fmt: skip
    c = quat_to_dcm(euler_to_quat(*np.radians([0.0, pitch, roll])))
    assert np.allclose(np.asarray(c)[:, 2], zb, atol=1e-9)
    w = d["wind"]
    cond = dj.Conditions(
        speed=th["speed_mps"], release=(0.0, 0.0, -d["release_height_m"]), rho=d["air"]["rho_kgm3"], g=d["air"]["g_mps2"],
        wind=(th["wind_mps"], 0.0, 0.0), i_l=m * disc["J_xy_m2"], wind_profile="log", wind_height=w["zref_m"], roughness=w["z0_m"],
    )  # fmt: skip
    return x, cond


def observed(d, th):
    """``(t_s, X, Y)`` of the tracked frames in flight and the landing point (seed frame)."""
    t, x, y = (np.asarray(th[k], float) for k in ("t_s", "x_m", "y_m"))
    k = th["landing_frame"]
    keep = np.arange(len(t)) < k
    bad = set(d["suspect_frames"].get(th["throw"], []))
    keep &= np.array([round(v, 3) not in bad for v in t])
    keep[0] = False  # the release frame itself (the model starts there)
    ts = t - t[0]
    return ts[keep], x[keep], -y[keep], np.array([x[k], -y[k]]), ts[k]


def write_inputs(d, folder: Path):
    folder.mkdir(parents=True, exist_ok=True)
    head = ["throw", *THROW_DESIGN_COLUMNS, "speed_mps", "release_x_m", "release_y_m", "release_z_m",
            "wind_x_mps", "wind_y_mps", "wind_z_mps", "landing_x_m", "landing_y_m"]  # fmt: skip
    rows, trows = [], []
    for th in d["throws"]:
        x, cond = release(d, th)
        t, X, Y, land, _ = observed(d, th)
        rows.append([th["throw"], *(f"{v:.10g}" for v in x), f"{cond.speed:g}", *(f"{v:g}" for v in cond.release),
                     *(f"{v:g}" for v in cond.wind), f"{land[0]:.4f}", f"{land[1]:.4f}"])  # fmt: skip
        trows += [[th["throw"], f"{ti:.3f}", f"{xi:.4f}", f"{yi:.4f}", ""] for ti, xi, yi in zip(t, X, Y)]
    with open(folder / "throws.csv", "w", newline="") as f:
        csv.writer(f).writerows([head, *rows])
    with open(folder / "track.csv", "w", newline="") as f:
        csv.writer(f).writerows([["throw", "t_s", "x_m", "y_m", "z_m"], *trows])
    aero.save_table(dd2_table(d), folder / "dd2_table.csv")
    _, cond = release(d, d["throws"][0])
    return cond


def errors(tp, Xp, Yp, landp, t, X, Y, land):
    """(landing error, track RMS) [m] of a predicted path (tp, Xp, Yp) and landing point."""
    xs = np.interp(t, tp, Xp, right=landp[0])
    ys = np.interp(t, tp, Yp, right=landp[1])
    return float(np.hypot(*(landp - land))), float(np.sqrt(np.mean((xs - X) ** 2 + (ys - Y) ** 2)))


def uncalibrated(d, model):
    out = {}
    for th in d["throws"]:
        x, cond = release(d, th)
        fl = jax.jit(lambda x, c=cond: dj.simulate(x, c, model, t_max=12.0, record=True))(jnp.asarray(x))
        tr = fl.trajectory
        v = np.asarray(tr.valid)
        tp, P = np.asarray(tr.t)[v], np.asarray(tr.y)[v]
        land = np.array([float(fl.x), float(fl.y)])
        t, X, Y, lobs, tl = observed(d, th)
        le, te = errors(
            np.append(tp, float(fl.flight_time)),
            np.append(P[:, 0], land[0]),
            np.append(P[:, 1], land[1]),
            land,
            t,
            X,
            Y,
            lobs,
        )
        out[th["throw"]] = {"landing_error_m": le, "track_rms_m": te, "landing_m": land.tolist(), "flight_time_s": float(fl.flight_time),
                            "observed_landing_m": lobs.tolist(), "observed_landing_time_s": float(tl), "path": (tp, P[:, 0], P[:, 1])}  # fmt: skip
    return out


# ----------------------------------------------------------------------------- shotshaper's model, reconstructed


def _rot(phi, theta, psi):
    """Its body-from-earth matrix (z up): R = Rz(psi) Ry(theta) Rx(phi) read as earth -> body rows."""
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.array([
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ])  # fmt: skip


def shotshaper_model(d, th):
    """Integrate the reduced disc model of shotshaper (module docstring) for one throw; its path in
    the field frame, seed orientation (X, Y right), and its landing point."""
    from scipy.integrate import solve_ivp

    disc = d["disc"]
    a = np.asarray(disc["alpha_deg"], float)
    cd, cl, cm = (np.asarray(disc[k], float) for k in ("cd", "cl", "cm"))
    m, dia = disc["mass_kg"], disc["diameter_m"]
    area = np.pi * dia**2 / 4
    ixy, iz = m * disc["J_xy_m2"], m * disc["J_z_m2"]
    rho, g = d["air"]["rho_kgm3"], d["air"]["g_mps2"]
    omega = th["spin_radps"]
    yaw = np.radians(th["yaw_deg"])
    z0, zr = d["wind"]["z0_m"], d["wind"]["zref_m"]
    wdir = np.array([np.cos(-yaw), np.sin(-yaw), 0.0])  # the field's +x seen in the throw frame
    u_ref = th["wind_mps"]

    def wind(z):
        z = max(z, 0.0)
        return u_ref * np.log((z + z0) / z0) / np.log((zr + z0) / z0) * wdir

    pitch = np.radians(th["pitch_deg"])
    phi0, nose = np.radians([th["roll_deg"], th["nose_deg"]])
    att = np.array([phi0, nose, 0.0])
    att = att + _rot(*att) @ np.array([0.0, pitch, 0.0])
    y0 = np.array(
        [0, 0, d["release_height_m"], th["speed_mps"] * np.cos(pitch), 0, th["speed_mps"] * np.sin(pitch), *att]
    )

    def rhs(t, s):
        pos, vel, an = s[:3], s[3:6], s[6:9]
        rb = _rot(*an)
        u2 = rb @ (vel - wind(pos[2]))
        beta = -np.arctan2(u2[1], u2[0])
        cb, sb = np.cos(beta), np.sin(beta)
        t23 = np.array([[cb, -sb, 0], [sb, cb, 0], [0, 0, 1]])
        u3 = t23 @ u2
        alpha = -np.arctan2(u3[2], u3[0])
        ca, sa = np.cos(alpha), np.sin(alpha)
        t34 = np.array([[ca, 0, -sa], [0, 1, 0], [sa, 0, ca]])
        u4 = t34 @ u3
        ad = np.degrees(np.arctan2(np.sin(alpha), np.cos(alpha)))
        q = 0.5 * rho * u4[0] ** 2
        fd, fl, mom = (
            q * area * np.interp(ad, a, cd),
            q * area * np.interp(ad, a, cl),
            q * area * dia * np.interp(ad, a, cm),
        )
        g4 = t34 @ (t23 @ (rb @ np.array([0, 0, -m * g])))
        acc4 = np.array([(-fd + g4[0]) / m, g4[1] / m, (fl + g4[2]) / m])
        acc = rb.T @ (t23.T @ (t34.T @ acc4))
        dphi = -mom / (omega * (ixy - iz))
        ang = rb.T @ (t23.T @ np.array([dphi, 0.0, 0.0]))
        return np.concatenate([vel, acc, ang])

    def ground(t, s):
        return s[2]

    ground.terminal, ground.direction = True, -1
    sol = solve_ivp(rhs, (0, 20), y0, events=ground, dense_output=True, rtol=1e-8, atol=1e-8, max_step=0.02)
    tp = np.linspace(0, sol.t[-1], 600)
    p = sol.sol(tp)[:3]
    c, s = np.cos(yaw), np.sin(yaw)
    xf, yf = c * p[0] - s * p[1], s * p[0] + c * p[1]  # rotate by +yaw into the field frame (y left)
    return tp, xf, -yf, np.array([xf[-1], -yf[-1]])


def run_calibrate(folder: Path, out: Path, cond: dj.Conditions, extra=()) -> dict:
    """``discus-jax calibrate --folds 3`` (leave one throw out) on the written inputs, in a subprocess."""
    if out.exists():
        shutil.rmtree(out)  # this script's own earlier run
    cmd = [
        sys.executable, "-m", "discus_jax.cli", "calibrate",
        "--throws", rel(folder / "throws.csv"), "--track", rel(folder / "track.csv"), "--aero-table", rel(folder / "dd2_table.csv"),
        "--folds", "3", "--il", f"{cond.i_l:.6g}", "--rho", f"{cond.rho:g}", "--g", f"{cond.g:g}",
        "--wind-profile", "log", "--wind-height", f"{cond.wind_height:g}", "--roughness", f"{cond.roughness:g}",
        "--sigma-track", "0.3", "--sigma-landing", "0.5", "--out", rel(out), *extra,
    ]  # fmt: skip
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    if p.returncode != 0:
        raise SystemExit(f"calibrate failed:\n{p.stdout}\n{p.stderr}")
    return {
        "command": "discus-jax " + " ".join(cmd[3:]),
        "wall_s": time.perf_counter() - t0,
        "stdout": p.stdout.splitlines(),
    }


def figure(path, d, unc, ss, held):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 1, figsize=(9, 5))
    for k, th in enumerate(d["throws"]):
        col = f"C{k}"
        t, X, Y, land, _ = observed(d, th)
        ax.plot(X, Y, ".", ms=2, color=col, label=f"{th['throw']} tracked")
        tp, xp, yp = unc[th["throw"]]["path"]
        ax.plot(xp, yp, ":", color=col, lw=1)
        ax.plot(ss[th["throw"]]["path"][1], ss[th["throw"]]["path"][2], "--", color=col, lw=0.8)
        ht = np.asarray(held[th["throw"]]["track"])
        ax.plot(ht[:, 0], ht[:, 1], "-", color=col, lw=1.2)
        ax.plot(*land, "o", mfc="none", color=col)
    ax.set_xlabel("X [m] (along the field)")
    ax.set_ylabel("Y [m] (right)")
    ax.set_title("dotted: discus-jax with dd2 as published; dashed: shotshaper's model (reconstructed);\n"
                 "solid: calibrated on the other two throws (held out); o: landing", fontsize=9)  # fmt: skip
    ax.grid(alpha=0.3)
    ax.set_aspect("equal")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: per throw and median, the landing error and the
    track RMS of the three models."""
    models = (("uncalibrated", "dd2 as published"), ("calibrated_held_out", "calibrated, held out"),
              ("shotshaper_reconstructed", "shotshaper's model (reconstructed)"))  # fmt: skip
    rows = []
    for tid, v in summary["per_throw"].items():
        rows.append([tid, *(f"{v[k]['landing_error_m']:.2f} / {v[k]['track_rms_m']:.2f}" for k, _ in models)])
    m = summary["median"]
    rows.append(["**median**", *(f"**{m[k + '_landing_m']:.2f} / {m[k + '_track_rms_m']:.2f}**"
                                  for k in ("uncalibrated", "calibrated_held_out", "shotshaper"))])  # fmt: skip
    cal = summary["calibration"]
    nc = cal.get("not_constrained_by_the_data") or []
    short = [v["shotshaper_reconstructed"]["short_of_last_tracked_pct"] for v in summary["per_throw"].values()]
    nuis = summary.get("nuisance") or re.findall(r"--nuisance=(\S+)", cal["command"])
    lines = [
        f"Three video-tracked disc-golf drives and the disc's CFD table (`{summary['data']}`; {summary['source']}; "
        f"licence {summary['licence'].split('.')[0]}). Landing error / RMS of the horizontal track error [m], each model "
        "against the tracked frames up to the landing frame; *calibrated, held out*: each throw predicted by the "
        "calibration on the other two (`--folds 3`)"
        + (f", with per-throw nuisance unknowns {', '.join(nuis)}" if nuis else "")
        + ".",
        "",
        *md_table(["throw", *(label for _, label in models)], rows),
        "",
        f"The reconstruction of shotshaper's model lands {min(short):.0f}-{max(short):.0f} % short of the last "
        "tracked points (its own example reports about 11-17 %). The calibration of all three throws: "
        f"{cal['fit']['steps']} LM steps, {num(cal['wall_s'], '.0f')} s wall with the folds; "
        f"{len(nc)} correction directions not constrained by the data.",
        "",
        table_line(
            summary,
            "python experiments/calibration_discgolf.py"
            + (" --out experiments/results/calibration/discgolf_nuisance" if nuis else "")
            + "".join(f" --nuisance {v}" for v in nuis),
            None if summary.get("machine") else "made before the merge with the restructured package",
        ),
    ]
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "experiments" / "results" / "calibration" / "discgolf")
    ap.add_argument("--quick", action="store_true", help="one LM step per fit (a smoke run)")
    ap.add_argument(
        "--nuisance", action="append", default=[], metavar="NAME=SD", help="passed to calibrate (per-throw unknowns)"
    )
    ap.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = ap.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "calibration_discgolf.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    d = load()
    a.out.mkdir(parents=True, exist_ok=True)
    cond = write_inputs(d, a.out / "inputs")
    model = aero.AeroModel(table=dd2_table(d))
    unc = uncalibrated(d, model)
    ss = {}
    for th in d["throws"]:
        tp, xp, yp, land = shotshaper_model(d, th)
        t, X, Y, lobs, _ = observed(d, th)
        le, te = errors(tp, xp, yp, land, t, X, Y, lobs)
        last = np.array([X[-1], Y[-1]])
        ss[th["throw"]] = {"landing_error_m": le, "track_rms_m": te, "landing_m": land.tolist(),
                           "short_of_landing_pct": float(100 * (1 - np.hypot(*land) / np.hypot(*lobs))),
                           "short_of_last_tracked_pct": float(100 * (1 - np.hypot(*land) / np.hypot(*last))), "path": (tp, xp, yp)}  # fmt: skip
    extra = [*(("--max-steps", "1") if a.quick else ()), *(f"--nuisance={v}" for v in a.nuisance)]
    run = run_calibrate(a.out / "inputs", a.out / "run", cond, extra)
    doc = json.loads((a.out / "run" / "calibration.json").read_text())
    held = {}
    for row in doc["throws"]:
        held[row["throw"]] = {
            "landing_error_m": row["landing_error_held_out_m"],
            "track_rms_m": row["track_rms_held_out_m"],
            "landing_m": row["landing_held_out_m"],
            "track": np.asarray(row["track_predicted_m"]["held_out"]),
        }
    table = {
        th["throw"]: {
            "uncalibrated": {k: unc[th["throw"]][k] for k in ("landing_error_m", "track_rms_m")},
            "calibrated_held_out": {k: held[th["throw"]][k] for k in ("landing_error_m", "track_rms_m", "landing_m")},
            "shotshaper_reconstructed": {
                k: ss[th["throw"]][k]
                for k in ("landing_error_m", "track_rms_m", "short_of_landing_pct", "short_of_last_tracked_pct")
            },
            "observed_landing_m": unc[th["throw"]]["observed_landing_m"],
        }
        for th in d["throws"]
    }
    med = lambda f: float(np.median([f(v) for v in table.values()]))  # noqa: E731
    result = {
        "data": str(DATA.relative_to(ROOT)),
        "source": d["source"],
        "licence": d["licence"],
        "per_throw": table,
        "median": {
            "uncalibrated_landing_m": med(lambda v: v["uncalibrated"]["landing_error_m"]),
            "calibrated_held_out_landing_m": med(lambda v: v["calibrated_held_out"]["landing_error_m"]),
            "shotshaper_landing_m": med(lambda v: v["shotshaper_reconstructed"]["landing_error_m"]),
            "uncalibrated_track_rms_m": med(lambda v: v["uncalibrated"]["track_rms_m"]),
            "calibrated_held_out_track_rms_m": med(lambda v: v["calibrated_held_out"]["track_rms_m"]),
            "shotshaper_track_rms_m": med(lambda v: v["shotshaper_reconstructed"]["track_rms_m"]),
        },
        "calibration": {
            "command": run["command"],
            "wall_s": run["wall_s"],
            "output": run["stdout"],
            "fit": doc["fit"],
            "not_constrained_by_the_data": doc["posterior"]["not_constrained_by_the_data"],
        },  # fmt: skip
        "nuisance": list(a.nuisance),
        "load_1min": os.getloadavg()[0],
        "command": command(__file__, argv),
        "machine": machine(),
    }
    (a.out / "summary.json").write_text(json.dumps(result, indent=1) + "\n")
    write_markdown(a.out / "summary.md", markdown(result))
    figure(a.out / "discgolf.png", d, unc, ss, held)
    print(json.dumps(result["median"], indent=1))
    return result


if __name__ == "__main__":
    main()
