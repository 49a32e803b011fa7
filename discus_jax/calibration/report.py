"""The outputs of a calibration: ``calibration.json``'s object, ``calibration.png`` and the summary lines.

Errors: a throw's *landing error* is the horizontal distance between the predicted and
the observed landing point [m]; its *track RMS* the root mean square over its tracked
points of the distance between predicted and observed position, over the coordinates
observed (3-D where x, y, z are tracked, horizontal where only x, y are) [m]. ``before`` is the base model, ``after`` the
calibration (in sample for a calibrating throw), ``held_out`` the fit that did not see the
throw (``--holdout``: the calibration itself; ``--folds``: the fold's fit).
"""

from __future__ import annotations

import math

import numpy as np

from .. import aero as _aero
from .. import variables as V
from .api import Calibration
from .correction import COEFFICIENTS

__all__ = ["errors", "summary", "to_json", "describe_direction", "plot", "lines", "UNCONSTRAINED"]

#: A posterior-precision eigenvalue (prior = 1) below this: the data add less than the prior.
UNCONSTRAINED = 2.0


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def errors(cal: Calibration, pred) -> tuple[np.ndarray, np.ndarray]:
    """``(landing error float[N], track RMS float[N])`` [m] of predictions ``(landing, track)`` (NaN: none)."""
    land, track = pred
    obs_l, obs_t = cal.throws.landing, cal.track.pos
    le = np.hypot(*(land - obs_l).T)
    d = track - obs_t
    ok = np.isfinite(d)
    points = np.any(ok, axis=-1).sum(1)  # tracked points with at least one coordinate observed
    with np.errstate(invalid="ignore"):
        te = np.sqrt(np.where(ok, d * d, 0.0).reshape(len(le), -1).sum(1) / np.maximum(points, 1))
    te[points == 0] = np.nan
    return le, te


def _median(a, mask):
    a = np.asarray(a)[mask]
    a = a[np.isfinite(a)]
    return float(np.median(a)) if a.size else None


def summary(cal: Calibration) -> dict:
    """Median landing and track errors [m] before / after / held out, over the relevant throws."""
    b, a, h = errors(cal, cal.before), errors(cal, cal.after), errors(cal, cal.held_out)
    held = np.zeros(len(cal.throws), bool)
    for s in cal.held_out_sets:
        held[s] = True
    cal_m = cal.calibrating
    out = {}
    for k, name in enumerate(("landing", "track_rms")):
        out[name] = {
            "uncalibrated_on_held_out_m": _median(b[k], held),
            "held_out_m": _median(h[k], held),
            "uncalibrated_on_calibrating_m": _median(b[k], cal_m),
            "in_sample_m": _median(a[k], cal_m),
        }
        u, c = out[name]["uncalibrated_on_held_out_m"], out[name]["held_out_m"]
        out[name]["held_out_ratio"] = (c / u) if (u and c is not None) else None
    return out


def describe_direction(cal: Calibration, vec) -> list[dict]:
    """The largest components of a whitened-θ eigenvector: coefficient, B-spline centre AoA, weight."""
    corr = cal.problem.corr
    out = []
    for idx in np.argsort(-np.abs(vec))[:3]:
        c, k = divmod(int(idx), corr.n_basis)
        if abs(vec[idx]) < 0.2:
            break
        out.append({"coefficient": corr.coefficients[c], "aoa_deg": float(corr.centres[k]), "weight": float(vec[idx])})
    return out


def _curves(cal: Calibration):
    """AoA grid and the base / calibrated curves and ±1 sd at the first throw's geometry."""
    import jax.numpy as jnp

    pb = cal.problem
    lo = pb.fine.aoa_low
    a = np.linspace(lo, 90.0, 361 if lo == 0 else 721)
    x_si = V.to_si(jnp.asarray(cal.throws.x[0]))
    base = pb.base
    cb = _aero.prepare(base, x_si)
    calm = _aero.AeroModel(table=cal.table, interp=base.interp)
    cc = _aero.prepare(calm, x_si)
    import jax

    fb = np.asarray(jax.vmap(lambda t: _aero.coefficients(base, cb, t))(jnp.asarray(a)))
    fc = np.asarray(jax.vmap(lambda t: _aero.coefficients(calm, cc, t))(jnp.asarray(a)))
    sd = pb.corr.band(cal.posterior.theta_cov, np.abs(a) if not pb.fine.signed else a)
    return a, fb, fc, sd


def to_json(cal: Calibration, command: list[str] | None = None) -> dict:
    """``calibration.json``'s object."""
    pb, post, s = cal.problem, cal.posterior, cal.settings
    corr = pb.corr
    sd = np.sqrt(np.diag(post.theta_cov))
    params = {}
    for j, c in enumerate(corr.coefficients):
        sl = slice(j * corr.n_basis, (j + 1) * corr.n_basis)
        params[c] = {
            "theta": post.theta[sl].tolist(),
            "sd": sd[sl].tolist(),
            "prior_sd": float(corr.prior_sd[j]),
            "centres_deg": corr.centres.tolist(),
        }
    lam, vec = post.eigenvalues, post.eigenvectors
    directions = [
        {
            "eigenvalue": float(lam[i]),
            "posterior_over_prior_sd": float(1 / math.sqrt(lam[i])),
            "components": describe_direction(cal, vec[:, i]),
        }
        for i in range(len(lam))
    ]
    b, a, h = errors(cal, cal.before), errors(cal, cal.after), errors(cal, cal.held_out)
    held = np.zeros(len(cal.throws), bool)
    for t in cal.held_out_sets:
        held[t] = True
    per = []
    for k, tid in enumerate(cal.throws.ids):
        per.append(
            {
                "throw": tid,
                "line": cal.throws.lines[k],
                "role": "calibrating" if cal.calibrating[k] else "held out",
                "held_out_in": "holdout"
                if s.holdout is not None and not cal.calibrating[k]
                else ("fold" if held[k] and s.holdout is None else None),
                "landing_observed_m": [_num(v) for v in cal.throws.landing[k]],
                "landing_uncalibrated_m": [_num(v) for v in cal.before[0][k]],
                "landing_calibrated_m": [_num(v) for v in cal.after[0][k]],
                "landing_held_out_m": [_num(v) for v in cal.held_out[0][k]],
                "landing_error_uncalibrated_m": _num(b[0][k]),
                "landing_error_calibrated_m": _num(a[0][k]),
                "landing_error_held_out_m": _num(h[0][k]),
                "track_rms_uncalibrated_m": _num(b[1][k]),
                "track_rms_calibrated_m": _num(a[1][k]),
                "track_rms_held_out_m": _num(h[1][k]),
                "track_points": int(np.sum(np.any(np.isfinite(cal.track.pos[k]), axis=-1))),
                "track_predicted_m": {
                    name: np.round(pred[1][k][np.isfinite(cal.track.t[k])], 3).tolist()
                    for name, pred in (
                        ("uncalibrated", cal.before),
                        ("calibrated", cal.after),
                        ("held_out", cal.held_out),
                    )
                },
                "nuisance": {
                    V.NAMES[i]: {
                        "estimate": float(post.nu[k, j]),
                        "sd": float(post.nu_sd[k, j]),
                        "prior_sd": sdp,
                        "unit": V.VARIABLES[i].unit,
                    }
                    for j, (i, sdp) in enumerate(pb.nuisance)
                },
            }
        )
    a_grid, fb, fc, band = _curves(cal)
    return {
        "command": command,
        "summary": summary(cal),
        "held_out": {
            "method": f"holdout {s.holdout}"
            if s.holdout is not None
            else f"{len(cal.held_out_sets)}-fold cross-validation",
            "seed": s.seed,
            "sets": [[cal.throws.ids[i] for i in t] for t in cal.held_out_sets],
            "nuisance_of_held_out_throws": "prior mean (the release as given)",
        },
        "correction": corr.json(),
        "parameters": params,
        "nuisance_prior": {V.NAMES[i]: {"sd": sdp, "unit": V.VARIABLES[i].unit} for i, sdp in pb.nuisance},
        "observation_sd_m": {"landing": pb.sigma_landing, "track": pb.sigma_track},
        "posterior": {
            "method": "Gauss-Newton / Laplace at the LM solution; eigen-decomposition of the precision of the whitened correction (prior = identity)",
            "unconstrained_threshold": UNCONSTRAINED,
            "directions": directions,
            "not_constrained_by_the_data": [d for d in directions if d["eigenvalue"] < UNCONSTRAINED],
        },
        "fit": {
            "solver": "optimistix.LevenbergMarquardt, Jacobian by jax.jacfwd through the scan-loop flight",
            "steps": cal.fit.steps,
            "converged": cal.fit.converged,
            "cost": cal.fit.cost,
            "cv_steps": [f.steps for f in cal.cv_fits],
            "step_s": pb.h,
            "t_max_s": pb.t_max,
            "wall_s": cal.wall_s,
        },
        "aoa_visited_deg": list(cal.visited_aoa),
        "base_table": str(pb.base.table.source),
        "interp": pb.base.method,
        "conditions": {
            "rho": pb.conditions.rho,
            "g": pb.conditions.g,
            "i_l": _num(pb.conditions.i_l),
            "wind_profile": pb.conditions.wind_profile,
            "wind_height": pb.conditions.wind_height,
            "roughness": pb.conditions.roughness,
        },
        "throws_file": cal.throws.path,
        "track_file": cal.track.path,
        "throws": per,
        "curves": {
            "geometry_mm": cal.throws.x[0, 10:14].tolist(),
            "aoa_deg": a_grid[::4].tolist(),
            **{f"{c}_base": fb[::4, j].tolist() for j, c in enumerate(COEFFICIENTS)},
            **{f"{c}_calibrated": fc[::4, j].tolist() for j, c in enumerate(COEFFICIENTS)},
            **{f"{c}_sd": band[::4, j].tolist() for j, c in enumerate(COEFFICIENTS)},
        },
    }


def lines(cal: Calibration) -> list[str]:
    """The command's printed summary."""
    sm = summary(cal)
    out = []
    for name, label in (("landing", "landing error"), ("track_rms", "track RMS")):
        d = sm[name]
        if d["held_out_m"] is None:
            continue
        r = d["held_out_ratio"]
        out.append(
            f"held-out {label}: median {d['uncalibrated_on_held_out_m']:.3f} m uncalibrated -> {d['held_out_m']:.3f} m "
            f"calibrated ({'x' + format(r, '.2f') if r is not None else ''}); in sample {d['uncalibrated_on_calibrating_m']:.3f} -> {d['in_sample_m']:.3f} m"
        )
    post = cal.posterior
    weak = [i for i, lam in enumerate(post.eigenvalues) if lam < UNCONSTRAINED]
    out.append(
        f"{len(weak)} of {len(post.eigenvalues)} correction directions not constrained by the data (precision < {UNCONSTRAINED:g}x the prior's)"
    )
    for i in weak[:4]:
        comp = describe_direction(cal, post.eigenvectors[:, i])
        desc = ", ".join(f"{c['coefficient'].upper()} near {c['aoa_deg']:.0f} deg" for c in comp)
        out.append(f"  eigenvalue {post.eigenvalues[i]:.2f}: {desc}")
    return out


def plot(cal: Calibration, path) -> None:
    """``calibration.png``: CD, CL, CM before / after with ±2 sd bands over the AoA (visited range
    shaded), and the observed vs predicted tracks and landing points (top view)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, fb, fc, sd = _curves(cal)
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.4))
    lo, hi = cal.visited_aoa
    for j, c in enumerate(COEFFICIENTS):
        ax = axes[j]
        ax.axvspan(lo, hi, color="0.92", label="AoA visited")
        if cal.problem.fine.signed is False:
            ax.axvspan(-hi, -lo, color="0.92")
        ax.plot(a, fb[:, j], "k--", lw=1.2, label="base")
        ax.plot(a, fc[:, j], "C3", lw=1.5, label="calibrated")
        ax.fill_between(
            a, fc[:, j] - 2 * sd[:, j], fc[:, j] + 2 * sd[:, j], color="C3", alpha=0.25, lw=0, label="±2 sd"
        )
        ax.set_xlabel("AoA [deg]")
        ax.set_ylabel(c.upper())
        ax.set_xlim(max(a[0], lo - 25), min(90, hi + 25))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    ax = axes[3]
    obs = cal.track.pos
    for k in range(len(cal.throws)):
        col = f"C{k % 10}"
        ok = np.isfinite(obs[k, :, 0]) & np.isfinite(obs[k, :, 1])
        if ok.any():
            ax.plot(obs[k, ok, 0], obs[k, ok, 1], ".", ms=2, color=col)
        t = cal.track.t[k]
        okt = np.isfinite(t)
        if okt.any():
            ax.plot(cal.before[1][k, okt, 0], cal.before[1][k, okt, 1], ":", color=col, lw=0.8)
            pred = cal.after if cal.calibrating[k] else cal.held_out
            ax.plot(pred[1][k, okt, 0], pred[1][k, okt, 1], "-", color=col, lw=0.8)
        if np.all(np.isfinite(cal.throws.landing[k])):
            ax.plot(*cal.throws.landing[k], "o", mfc="none", color=col, ms=5)
        ax.plot(*cal.before[0][k], "x", color=col, ms=4)
        pred = cal.after if cal.calibrating[k] else cal.held_out
        ax.plot(*pred[0][k], "+", color=col, ms=6)
    ax.set_xlabel("X_E [m]")
    ax.set_ylabel("Y_E [m]")
    ax.set_title("top view: dots/o observed, x / dotted base, + / line calibrated", fontsize=8)
    ax.grid(alpha=0.3)
    sm = summary(cal)["landing"]
    if sm["held_out_m"] is not None:
        fig.suptitle(
            f"held-out median landing error {sm['uncalibrated_on_held_out_m']:.2f} m uncalibrated -> {sm['held_out_m']:.2f} m calibrated",
            fontsize=10,
        )
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
