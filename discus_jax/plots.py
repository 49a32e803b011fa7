"""Figures: trajectory (3-D, top, side), aerodynamic coefficients, Pareto front, sweep heatmap and profile,
refinement path, front polish, per-variable sensitivity.

Every function writes one PNG and returns its path; matplotlib runs headless (Agg).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = [
    "plot_trajectory",
    "plot_coefficients",
    "plot_pareto",
    "plot_heatmap",
    "plot_profile",
    "plot_refine",
    "plot_polish",
    "plot_sensitivity",
]


def _save(fig, path, dpi: int = 120) -> Path:
    """Lay out, write and close ``fig``; returns the path written."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def _sector_lines(ax, xmax, sector_deg, origin=(0.0, 0.0)):
    half = math.radians(sector_deg / 2)
    r = np.array([0.0, xmax / math.cos(half)])
    for s in (+1, -1):
        ax.plot(origin[0] + r * math.cos(half), origin[1] + s * r * math.sin(half), "k--", lw=0.8)


def plot_trajectory(positions, landing, path, *, title: str = "", sector_deg: float = 34.92, info: str = ""):
    """Trajectory figure: 3-D view, top view with the landing sector, side view.

    The inertial frame is right-handed with Z_E down, so seen from above, with X_E
    (down range) to the right, Y_E (the thrower's right) points down the page: the
    top view's Y axis runs downward.

    Args:
        positions: ``float[N, 3]`` inertial positions (X_E, Y_E, Z_E; Z down) before landing.
        landing: ``(x, y)`` ground-contact point, or None.
        path: output PNG.
    """
    p = np.asarray(positions, dtype=float)
    if landing is not None and np.all(np.isfinite(landing)):
        p = np.vstack([p, [landing[0], landing[1], 0.0]])
    x, y, hgt = p[:, 0], p[:, 1], -p[:, 2]
    fig = plt.figure(figsize=(13, 4.6))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    ax3.plot(x, y, hgt, "C0")
    ax3.invert_yaxis()  # (X_E, Y_E, height) is left-handed: a reversed Y keeps the view unmirrored
    ax3.set_xlabel("X_E [m]")
    ax3.set_ylabel("Y_E [m] (thrower's right)")
    ax3.set_zlabel("height [m]")
    ax3.set_title("3-D")
    axt = fig.add_subplot(1, 3, 2)
    axt.plot(x, y, "C0")
    _sector_lines(axt, max(x.max(), 10.0) * 1.05, sector_deg)
    if landing is not None:
        axt.plot([landing[0]], [landing[1]], "rx", ms=9)
    axt.set_aspect("equal", adjustable="datalim")
    axt.invert_yaxis()  # seen from above (Z_E down): +Y_E, the thrower's right, points down the page
    axt.set_xlabel("X_E [m] (down range)")
    axt.set_ylabel("Y_E [m] (thrower's right, downward)")
    axt.set_title(f"top view from above (sector {sector_deg:g}°)")
    axs = fig.add_subplot(1, 3, 3)
    axs.plot(x, hgt, "C0")
    axs.axhline(0, color="k", lw=0.8)
    axs.set_xlabel("X_E [m]")
    axs.set_ylabel("height [m]")
    axs.set_title("side view")
    axs.set_ylim(0, max(hgt.max() * 1.15, 1.0))
    fig.suptitle(title + (("\n" + info) if info else ""), fontsize=10)
    return _save(fig, path)


def plot_coefficients(aoa_deg, coeffs, path, *, title: str = "", table_points=None):
    """CD, CL, CM against AoA. ``coeffs: float[A, 3]``; ``table_points``: optional (aoa, float[K,3])."""
    a = np.asarray(aoa_deg, dtype=float)
    c = np.asarray(coeffs, dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for k, (lab, col) in enumerate(zip(("CD", "CL", "CM"), ("C3", "C0", "C2"))):
        ax.plot(a, c[:, k], color=col, label=lab)
        if table_points is not None:
            ax.plot(table_points[0], np.asarray(table_points[1])[:, k], "o", color=col, ms=3)
    ax.set_xlabel("angle of attack [deg]")
    ax.set_ylabel("coefficient")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_pareto(distance, f2, path, *, sweet=None, others=None, title: str = ""):
    """Pareto front F2 against flight distance (seed Fig. 8), sweet spot marked with ×.

    Args:
        distance, f2: front points [m].
        sweet: ``(distance, f2)`` of the sweet spot.
        others: optional ``(distance, f2)`` of dominated/final population points (grey).
    """
    fig, ax = plt.subplots(figsize=(7, 4.8))
    if others is not None:
        ax.plot(others[0], others[1], ".", color="0.75", ms=3, label="population")
    order = np.argsort(distance)
    ax.plot(np.asarray(distance)[order], np.asarray(f2)[order], "o-", color="C0", ms=3, lw=0.8, label="Pareto front")
    if sweet is not None:
        ax.plot([sweet[0]], [sweet[1]], "x", color="C3", ms=12, mew=2.5, label="sweet spot")
    ax.set_xlabel("flight distance [m]")
    ax.set_ylabel("robustness F2 [m] (spread of imperfect throws; lower is more robust)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_heatmap(xv, yv, z, path, *, xlabel: str, ylabel: str, zlabel: str = "distance [m]", title: str = ""):
    """Heatmap of ``z: float[len(yv), len(xv)]`` over a two-variable grid."""
    fig, ax = plt.subplots(figsize=(7, 5))
    z = np.ma.masked_invalid(np.asarray(z, dtype=float))
    mesh = ax.pcolormesh(np.asarray(xv), np.asarray(yv), z, shading="auto", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=zlabel)
    if z.count() > 0 and min(z.shape) >= 2:
        cs = ax.contour(np.asarray(xv), np.asarray(yv), z, colors="w", linewidths=0.6)
        ax.clabel(cs, fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_profile(xv, z, path, *, xlabel: str, zlabel: str = "distance [m]", title: str = ""):
    """``z: float[len(xv)]`` against one grid variable (a two-variable grid with a single value on one axis)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(np.asarray(xv, dtype=float), np.asarray(z, dtype=float), "o-", color="C0", ms=4)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(zlabel)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_refine(res, fe, fixed, path, *, title: str = "", objective=None):
    """What a refinement gained, in distances and Table 1 units: left, the objective as a distance
    against step (in sample) with the fresh before/after estimates and a before/after table of
    distance, expected legal distance, F2 and fouls; right, each variable that changed, its bar the
    change in units of its Table 1 tolerance (MC half-width), labelled from -> to in its unit.

    Args:
        res: :class:`~discus_jax.refinement.RefineResult`.
        fe: :class:`~discus_jax.refinement.FreshEvaluation` of ``[start, end]``.
        fixed: ``bool[14]`` (kept variables are named as kept).
        objective: the refinement's objective (its ``name``); ``distance`` and ``expected-legal``
            are drawn as distances (minus J), the others as J with its meaning.
    """
    from .labels import OUTPUT_LABELS, variable_label
    from .variables import VARIABLES

    name = str(getattr(objective, "name", ""))
    sign, ylabel = {
        "distance": (-1.0, "distance in the sector [m]"),
        "expected-legal": (-1.0, OUTPUT_LABELS["expected_legal"] + " (a foul scores 0)"),
        "robust": (1.0, "robust objective: −mean distance + λ F2 [m] (lower is better)"),
        "chebyshev": (1.0, "weighted distance/F2 objective (normalized; lower is better)"),
    }.get(name, (1.0, "objective (lower is better)"))
    h = res.history
    steps = np.arange(len(h.value))
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [1, 1.15]})
    a.plot(steps, sign * np.asarray(h.value), color="C0", label="on the optimizer's perturbed throws")
    a.errorbar(
        [0, res.best_step],
        [sign * fe.objective[0].value, sign * fe.objective[1].value],
        yerr=[2 * fe.objective[0].se, 2 * fe.objective[1].se],
        fmt="o",
        color="C3",
        capsize=4,
        label=f"on {fe.n} fresh throws (± 2 standard errors)",
    )
    a.set_xlabel("optimizer step")
    a.set_ylabel(ylabel)
    a.legend(fontsize=8, loc="lower right" if sign < 0 else "upper right")
    a.grid(alpha=0.3)
    rows = [("distance", 1.0, "{:.2f}"), ("expected_legal", 1.0, "{:.2f}"), ("f2", 1.0, "{:.3f}"),
            ("foul_fraction", 100.0, "{:.1f}")]  # fmt: skip
    lines = ["fresh throws        before → after"]
    for key, k, fmt in rows:
        st = [fe.stats[j].get(key) for j in (0, 1)]
        if st[0] is None:
            continue
        lines.append(f"{OUTPUT_LABELS[key]:<32s} {fmt.format(k * st[0].value)} → {fmt.format(k * st[1].value)}")
    a.text(0.02, 0.02 if sign > 0 else 0.98, "\n".join(lines), transform=a.transAxes, fontsize=7,
           family="monospace", va="bottom" if sign > 0 else "top",
           bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))  # fmt: skip
    x0, x1 = np.asarray(res.x_start, float), np.asarray(res.x_end, float)
    moved = [i for i in range(len(VARIABLES)) if x1[i] != x0[i] and not fixed[i]]
    kept = [VARIABLES[i].name for i in range(len(VARIABLES)) if fixed[i]]
    if moved:
        y = np.arange(len(moved))
        change = [(x1[i] - x0[i]) / VARIABLES[i].mc_half_width for i in moved]
        b.barh(y, change, 0.6, color=["C2" if c > 0 else "C1" for c in change])
        b.set_yticks(y, [variable_label(VARIABLES[i]) for i in moved], fontsize=8)
        b.invert_yaxis()
        lim = max(1.0, 1.25 * max(abs(c) for c in change))
        b.set_xlim(-lim, lim)
        for j, i in enumerate(moved):
            b.text(-lim * 0.98 if change[j] > 0 else lim * 0.98, j, f"{x0[i]:.5g} → {x1[i]:.5g}",
                   va="center", ha="left" if change[j] > 0 else "right", fontsize=7, color="0.3")  # fmt: skip
    else:
        b.text(0.5, 0.5, "no variable changed", transform=b.transAxes, ha="center")
    b.axvline(0, color="k", lw=0.8)
    b.set_xlabel("change, in units of the variable's throwing tolerance (Table 1 MC half-width)")
    b.set_title("what changed" + (f" (kept: {', '.join(kept)})" if kept else ""), fontsize=9)
    b.grid(alpha=0.3, axis="x")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_polish(distance, f2, feasible, path, *, title: str = ""):
    """A front before and after polishing, F2 against distance on fresh throws, each member's move an arrow.

    Args:
        distance, f2: ``float[2, k]`` [m], row 0 before, row 1 after.
        feasible: ``bool[2, k]`` (nominal throw in the sector); infeasible points are hollow.
    """
    d, f, ok = (np.asarray(v) for v in (distance, f2, feasible))
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for j in range(d.shape[1]):
        if (d[1, j], f[1, j]) != (d[0, j], f[0, j]):  # members left as they were get no arrow
            ax.annotate(
                "", (d[1, j], f[1, j]), (d[0, j], f[0, j]), arrowprops=dict(arrowstyle="->", color="0.6", lw=0.8)
            )
    for r, (lab, col) in enumerate((("before", "C0"), ("after polish", "C3"))):
        ax.plot(d[r, ok[r]], f[r, ok[r]], "o", color=col, ms=4, label=lab)
        if (~ok[r]).any():
            ax.plot(d[r, ~ok[r]], f[r, ~ok[r]], "o", mfc="none", color=col, ms=4, label=f"{lab}, outside the sector")
    ax.set_xlabel("flight distance [m]")
    ax.set_ylabel("F2 on fresh throws [m] (lower is more robust)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_sensitivity(rows, path, *, title: str = ""):
    """Bar chart, variables ranked and named in words with their Table 1 units: the share of the
    spread of distance each variable's error explains, and the distance a one-variable error of
    the variable's throwing tolerance (Table 1 MC half-width) costs (negative: it gains).

    ``rows``: dicts with ``name``, ``share_linear``, ``share_sampled_alone``, ``loss_minus_m``,
    ``loss_plus_m`` (None plots as 0), in rank order.
    """
    from .labels import variable_label
    from .variables import VARIABLES

    by_name = {v.name: v for v in VARIABLES}
    names = [f"{variable_label(by_name[r['name']])} ± {by_name[r['name']].mc_half_width:g}" for r in rows]
    y = np.arange(len(rows))
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5.2), sharey=True)
    a.barh(y - 0.2, [100 * (r["share_linear"] or 0) for r in rows], 0.4, label="from the gradient (first order)")
    a.barh(y + 0.2, [100 * (r["share_sampled_alone"] or 0) for r in rows], 0.4, label="sampled, this error alone")
    a.set_yticks(y, names, fontsize=8)
    a.invert_yaxis()
    a.set_xlabel("share of the spread of distance [%]")
    a.legend(fontsize=8)
    a.grid(alpha=0.3, axis="x")
    # the rows hold losses D(x) - D(x -+ h): drawn as the change of distance, -loss
    b.barh(y - 0.2, [-(r["loss_minus_m"] or 0) for r in rows], 0.4, label="error downward (value − tolerance)")
    b.barh(y + 0.2, [-(r["loss_plus_m"] or 0) for r in rows], 0.4, label="error upward (value + tolerance)")
    b.axvline(0, color="k", lw=0.8)
    b.set_xlabel("distance change for this error alone [m] (< 0: shorter)")
    b.legend(fontsize=8)
    b.grid(alpha=0.3, axis="x")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
