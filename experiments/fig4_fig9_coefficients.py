"""The seed's Fig. 4 (CD, CL, CM against AoA) and Fig. 9 (CL of three geometries, stall angles).

Fig. 4 of Seo & Takaoka (2014) shows CD, CL and CM of the reference discus (Super HM: D_FCA 50,
R_MR 6.15, THK 37, w 181.5 mm) against AoA: EFD rising and falling (hysteresis in CL and CM) and
CFD. Its published anchors are the values at AoA 25° and 30 m/s: CD 0.23, CL 0.74, CM 0.18
(fine mesh; CL 0.71 on the coarse mesh) (seed section 3.1). Fig. 9 shows CL of the all-minimum
(50, 5.85, 37, 180), all-maximum (57, 6.45, 39, 182) and sweet-spot (55, 6.3, 38, 181.5)
geometries: the sweet spot stalls at 34°, the other two below 29° (seed section 5).

Here the curves are the model table of `aero_data/` (a model anchored to those numbers, not the
seed's CFD, see `aero_data/README.md`) through the package's coefficient interpolation
(`aero.default_model`, `aero.prepare`, `aero.coefficients`, all called in
:func:`coefficient_curves`), by default the package's interpolant (`aero.DEFAULT_INTERPOLANT`:
an RBF blend across geometries, piecewise linear in AoA; `--method` names another of
`aero.INTERPOLANTS`). The stall angle is the AoA of the maximum CL of the rising branch, found on
a fine AoA grid (a) with that interpolant (piecewise linear in AoA, so the maximum is a table
node, 5° apart) and (b) with the `spline` interpolant (the default blend, C2 in AoA through the
same nodes, so the maximum can fall between nodes). `--hysteresis` adds the falling-AoA branch
(`aero_data/seo2014_model_falling.csv`), which the flight model uses while the flow is separated
(from the stall until AoA falls below 25°).

Usage::

    python experiments/fig4_fig9_coefficients.py [--method NAME] [--hysteresis] [--quick] [--out DIR] [--tables]

writes ``fig4_coefficients.png``, ``fig9_cl_geometries.png``, ``coefficients.csv`` (every 0.5°),
``summary.json`` and its table ``summary.md`` into ``experiments/results/fig4_fig9_coefficients/``
(or DIR); ``--tables`` writes ``summary.md`` again from the stored ``summary.json``.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from common import TABLES_HELP, command, machine, md_table, stored, table_line, write_markdown

from discus_jax import aero
from discus_jax.variables import design, to_si


def coefficient_curves(geometry_mm, aoa_deg, *, method=None, hysteresis: bool = False):
    """CD, CL, CM of one discus geometry on an AoA grid, through the package's public aero API.

    **Arguments:** `geometry_mm`: (D_FCA, R_MR, THK, w) [mm]; `aoa_deg`: `float[A]`;
    `method`: interpolant (a name of `aero.INTERPOLANTS`; None: the package's default);
    `hysteresis`: also the falling (separated-flow) branch.

    **Returns:** `(rising float[A, 3], falling float[A, 3] | None)`, columns (CD, CL, CM).
    """
    model = aero.default_model(method=method, hysteresis=hysteresis)
    d_fca, r_mr, thk, w = (float(v) for v in geometry_mm)
    x_si = to_si(jnp.asarray(design(d_fca=d_fca, r_mr=r_mr, thk=thk, w=w), jnp.float32))
    curve = aero.prepare(model, x_si)
    a = jnp.asarray(aoa_deg, jnp.float32)
    rising = np.asarray(jax.vmap(lambda t: aero.coefficients(model, curve, t, False))(a))
    falling = np.asarray(jax.vmap(lambda t: aero.coefficients(model, curve, t, True))(a)) if hysteresis else None
    return rising, falling


GEOMETRIES = {  # (D_FCA, R_MR, THK, w) [mm]
    "reference": (50.0, 6.15, 37.0, 181.5),
    "minimum": (50.0, 5.85, 37.0, 180.0),
    "maximum": (57.0, 6.45, 39.0, 182.0),
    "sweet_spot": (55.0, 6.3, 38.0, 181.5),
}
SEED = {
    "anchor_aoa_deg": 25.0,
    "anchor_fine_mesh": {"cd": 0.23, "cl": 0.74, "cm": 0.18},
    "anchor_coarse_mesh": {"cd": 0.23, "cl": 0.71, "cm": 0.18},
    "stall_deg": {"sweet_spot": 34.0, "minimum": "< 29", "maximum": "< 29"},
}
STALL_BELOW = 29.0  # seed: "less than 29 deg" for the minimum and maximum geometries


def stall_angle(aoa, cl):
    """AoA of the maximum of CL (first one on ties) [deg]."""
    return float(aoa[int(np.argmax(cl))])


def markdown(summary: dict) -> str:
    """The figures of ``summary.json`` as markdown: the 25° anchors of Fig. 4, the stall angles of
    Fig. 9 and, with ``--hysteresis``, where the two branches differ (the seed's values beside ours)."""
    seed, ours = summary["seed"], summary["ours"]
    # a summary stored by the script's first version names the flown interpolant "smooth" (the Shepard blend)
    stored_method = summary.get("method", "smooth")
    method = {"smooth": "shepard"}.get(stored_method, stored_method)  # "smooth" is the Shepard blend's older name
    anchors = [
        [k.upper(), f"{ours['anchor_reference_25deg'][k]:.3f}", f"{seed['anchor_fine_mesh'][k]:.2f}",
         f"{seed['anchor_coarse_mesh'][k]:.2f}"]
        for k in ("cd", "cl", "cm")
    ]  # fmt: skip
    stall = []
    for name in ("minimum", "maximum", "sweet_spot", "reference"):
        st = ours["stall"][name]
        node = st.get("node_deg", st.get("smooth_node_deg"))
        cl_max = st.get("cl_max", st.get("cl_max_smooth"))
        geo = ", ".join(f"{v:g}" for v in summary["geometries_mm"][name])
        stall.append(
            [f"{name.replace('_', ' ')} ({geo})", f"{node:.1f}", f"{st['spline_deg']:.2f}", f"{cl_max:.3f}",
             str(seed["stall_deg"].get(name, "not given"))]
        )  # fmt: skip
    lines = [
        f"Reference discus (D_FCA, R_MR, THK, w) = {', '.join(f'{v:g}' for v in summary['geometries_mm']['reference'])} "
        f"mm at AoA {seed['anchor_aoa_deg']:g}°, rising branch, `{method}` interpolant:",
        "",
        *md_table(["Fig. 4, coefficient at 25°", "ours", "seed, fine mesh", "seed, coarse mesh"], anchors),
        "",
        *md_table(
            [
                "Fig. 9, geometry (D_FCA, R_MR, THK, w) [mm]",
                f"stall angle, `{method}` [deg]",
                "stall angle, `spline` [deg]",
                f"max CL, `{method}`",
                "seed's stall angle [deg]",
            ],
            stall,
        ),  # fmt: skip
        "",
        f"Stall angle: the AoA of the maximum CL of the rising branch on a {summary['aoa_step_deg']:g}° grid; "
        f"`{method}` is piecewise linear in the AoA (its maximum is a table node, 5° apart), `spline` is C2 "
        "through the same nodes.",
    ]
    h = ours.get("hysteresis")
    if h:
        lo, hi = h["cl_cm_branches_differ_deg"] or (None, None)
        rise, fall = h["cl_at_30_rising_falling"]
        lines += [
            "",
            *md_table(
                ["hysteresis (reference discus)", "ours", "seed (EFD, Fig. 4)"],
                [
                    [
                        "AoA where the CL and CM branches differ [deg]",
                        f"{lo:.2f}-{hi:.2f}" if lo is not None else "none",
                        "hysteresis in CL and CM",
                    ],
                    ["CL at 30°, rising / falling", f"{rise:.3f} / {fall:.3f}", "not given"],
                    ["largest difference of CD between the branches", f"{h['cd_max_abs_difference']:.2g}", "none"],
                ],
            ),  # fmt: skip
        ]
    cmd = "python experiments/fig4_fig9_coefficients.py" + (" --hysteresis" if h else "")
    note = None
    if stored_method == "smooth":
        note = (
            "made with an earlier version of the script, which drew the piecewise-linear curves with the Shepard "
            "blend across geometries (then named `smooth`; the default is now `rbf`)"
        )
    lines += ["", table_line(summary, cmd, note)]
    return "\n".join(lines)


def main(argv=None):
    here = Path(__file__).resolve().parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=here / "results" / "fig4_fig9_coefficients")
    p.add_argument(
        "--method",
        default=aero.interpolant_name(aero.DEFAULT_INTERPOLANT),
        choices=aero.METHODS,
        help="interpolant of the curves (default: the package's, aero.DEFAULT_INTERPOLANT)",
    )
    p.add_argument("--hysteresis", action="store_true", help="draw the falling-AoA branch too")
    p.add_argument("--quick", action="store_true", help="coarse AoA grid (1 deg) for a smoke run")
    p.add_argument("--tables", action="store_true", help=TABLES_HELP)
    a = p.parse_args(argv)
    if a.tables:
        summary = stored(a.out / "summary.json", "fig4_fig9_coefficients.py")
        print(f"wrote {write_markdown(a.out / 'summary.md', markdown(summary))}")
        return summary
    t0 = time.perf_counter()
    step = 1.0 if a.quick else 0.05
    aoa = np.round(np.arange(0.0, 90.0 + step / 2, step), 6)
    curves, spline_cl, nodes = {}, {}, {}
    node_aoa = np.arange(0.0, 90.1, 5.0)
    for name, geo in GEOMETRIES.items():
        curves[name] = coefficient_curves(geo, aoa, method=a.method, hysteresis=a.hysteresis)
        spline_cl[name] = coefficient_curves(geo, aoa, method="spline")[0][:, 1]
        nodes[name] = coefficient_curves(geo, node_aoa, method=a.method)[0]

    # --- numbers
    i25 = int(np.argmin(np.abs(aoa - 25.0)))
    ref_rise = curves["reference"][0]
    anchors = {k: float(ref_rise[i25, j]) for j, k in enumerate(("cd", "cl", "cm"))}
    stall = {}
    for name in GEOMETRIES:
        rise = curves[name][0]
        stall[name] = {
            "node_deg": stall_angle(aoa, rise[:, 1]),
            "spline_deg": stall_angle(aoa, spline_cl[name]),
            "cl_max": float(rise[:, 1].max()),
        }
    hyst = None
    if a.hysteresis:
        fall = curves["reference"][1]
        diff = np.abs(fall - ref_rise)
        differs = aoa[(diff[:, 1] > 1e-9) | (diff[:, 2] > 1e-9)]
        hyst = {
            "cl_cm_branches_differ_deg": [float(differs.min()), float(differs.max())] if differs.size else None,
            "cd_max_abs_difference": float(diff[:, 0].max()),
            "cl_at_30_rising_falling": [
                float(ref_rise[np.argmin(np.abs(aoa - 30)), 1]),
                float(fall[np.argmin(np.abs(aoa - 30)), 1]),
            ],
        }

    # --- files
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "coefficients.csv", "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["geometry", "d_fca_mm", "r_mr_mm", "thk_mm", "w_mm", "branch", "aoa_deg", "cd", "cl", "cm"])
        for name, geo in GEOMETRIES.items():
            for branch, arr in zip(("rising", "falling"), curves[name]):
                if arr is None:
                    continue
                for t, (cd, cl, cm) in zip(aoa, arr):
                    if abs(t * 2 - round(t * 2)) > 1e-6:  # the CSV every 0.5 deg
                        continue
                    wr.writerow([name, *geo, branch, f"{t:g}", f"{cd:.6f}", f"{cl:.6f}", f"{cm:.6f}"])
    summary = {
        "seed": SEED,
        "ours": {"anchor_reference_25deg": anchors, "stall": stall, "hysteresis": hyst},
        "geometries_mm": GEOMETRIES,
        "table": "aero_data/seo2014_model.csv (a model anchored to the seed, not its CFD)",
        "method": a.method,
        "aoa_step_deg": step,
        "stall_definition": f"AoA of max CL of the rising branch: node_deg with the {a.method} interpolant "
        "(piecewise linear in AoA: a 5-deg table node) and spline_deg with the spline one (C2 through the same nodes)",
        "command": command(__file__, argv),
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t0,
    }
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_markdown(a.out / "summary.md", markdown(summary))
    _plot_fig4(
        a.out / "fig4_coefficients.png", aoa, curves["reference"], nodes["reference"], node_aoa, anchors, a.method
    )
    _plot_fig9(a.out / "fig9_cl_geometries.png", aoa, curves, spline_cl, stall, a.method)

    # --- report
    print("Fig. 4, reference discus (50, 6.15, 37, 181.5 mm) at AoA 25 deg:   ours   seed (fine / coarse mesh)")
    for k in ("cd", "cl", "cm"):
        print(
            f"  {k.upper()}  {anchors[k]:6.3f}   {SEED['anchor_fine_mesh'][k]:.2f} / {SEED['anchor_coarse_mesh'][k]:.2f}"
        )
    print(f"Fig. 9, stall angle (max CL) [deg]:  {a.method + ' node':>19}  spline   CL_max   seed")
    for name in ("minimum", "maximum", "sweet_spot", "reference"):
        s = stall[name]
        seed = SEED["stall_deg"].get(name, "29-30 (PIV13)")
        print(
            f"  {name:<11} {GEOMETRIES[name]}  {s['node_deg']:6.1f}  {s['spline_deg']:7.2f}"
            f"  {s['cl_max']:6.3f}   {seed}"
        )
    if hyst:
        print(
            f"hysteresis (reference): CL/CM branches differ for AoA in {hyst['cl_cm_branches_differ_deg']} deg; "
            f"CL at 30 deg rising {hyst['cl_at_30_rising_falling'][0]:.3f}, falling {hyst['cl_at_30_rising_falling'][1]:.3f}; "
            f"max |dCD| {hyst['cd_max_abs_difference']:.1e} (seed EFD: hysteresis in CL and CM, not CD)"
        )
    print(f"wrote {a.out} ({summary['wall_time_s']:.1f} s)")
    return summary


def _plot_fig4(path, aoa, ref_curves, nodes, node_aoa, anchors, method):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rising, falling = ref_curves
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4))
    labels = ("$C_D$", "$C_L$", "$C_M$")
    keys = ("cd", "cl", "cm")
    for j, ax in enumerate(axes):
        ax.plot(aoa, rising[:, j], "C0-", lw=1.6, label=f"rising AoA (CFD-like), {method}")
        ax.plot(node_aoa, nodes[:, j], "C0o", ms=3.5, mfc="white", label="table nodes")
        if falling is not None:
            ax.plot(aoa, falling[:, j], "C3--", lw=1.4, label="falling AoA (hysteresis)")
        ax.plot([25.0], [SEED["anchor_fine_mesh"][keys[j]]], "k*", ms=12, label="seed at 25° (fine mesh)", zorder=5)
        if keys[j] == "cl":
            ax.plot([25.0], [SEED["anchor_coarse_mesh"]["cl"]], "kx", ms=8, label="seed at 25° (coarse mesh)")
        ax.set_xlabel("AoA [deg]")
        ax.set_ylabel(labels[j])
        ax.set_xlim(0, 90)
        ax.grid(alpha=0.3)
        ax.set_title(f"{labels[j]}: ours {anchors[keys[j]]:.3f} at 25°")
    axes[0].legend(fontsize=7.5, loc="upper left")
    fig.suptitle("Fig. 4: reference discus (D_FCA 50, R_MR 6.15, THK 37, w 181.5 mm), model table aero_data/")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_fig9(path, aoa, curves, spline_cl, stall, method):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    styles = {"minimum": ("C0", "o"), "maximum": ("C1", "^"), "sweet_spot": ("C3", "v")}
    for name, (c, m) in styles.items():
        geo = GEOMETRIES[name]
        cl = curves[name][0][:, 1]
        lab = f"{name} {geo}: stall {stall[name]['node_deg']:.0f}° node, {stall[name]['spline_deg']:.1f}° spline"
        ax.plot(aoa, cl, color=c, lw=1.6, label=lab)
        ax.plot(aoa, spline_cl[name], color=c, lw=0.8, ls=":")
        k = int(np.argmax(spline_cl[name]))
        ax.plot(aoa[k], spline_cl[name][k], marker=m, color=c, ms=9, mec="k")
        ax.axvline(stall[name]["spline_deg"], color=c, lw=0.8, ls="--")
    ax.axvline(34.0, color="k", lw=1.2, ls="-", alpha=0.6)
    ax.text(34.3, 0.05, "seed: sweet spot 34°", rotation=90, fontsize=8)
    ax.axvspan(24.0, STALL_BELOW, color="0.85", alpha=0.5, zorder=0)
    ax.text(24.3, 0.05, "seed: min, max stall < 29°", rotation=90, fontsize=8)
    ax.set_xlim(0, 90)
    ax.set_xlabel("AoA [deg]")
    ax.set_ylabel("$C_L$ (rising AoA)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right", title=f"solid: {method}, dotted: spline", title_fontsize=8)
    ax.set_title("Fig. 9: lift of the minimum, maximum and sweet-spot geometries (model table)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
