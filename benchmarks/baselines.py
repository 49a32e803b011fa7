"""Independent NumPy / SciPy implementations of the paper model, for comparison.

The model is the paper-faithful body-frame formulation of Seo & Takaoka (2014),
eqs (5)-(15), with the same conventions and aerodynamics as ``discus_jax``
(documented in ``discus_jax/aero.py`` and ``discus_jax/dynamics.py``), written
again here in plain NumPy / Python floats. Only the *table data* is taken from
the package (:func:`discus_jax.aero.load_table`) and the Table 1 constants from
:mod:`discus_jax.variables`; the blend, the interpolation, the forces, the
equations of motion, the integrators and the ground contact are re-implemented.

State (13): ``(X_E, Y_E, Z_E, U, V, W, P, Q, R, q0, q1, q2, q3)``.

Aerodynamics ("smooth" interpolation of the package):

* per throw, the package's default cross-geometry blend (``rbf``): with ``z`` the
  sizes (D_FCA, R_MR, THK, w) normalized by the Table 1 GA ranges and ``z_g`` the
  table's G geometries, the cubic polyharmonic interpolant with a linear tail,
  ``s(z) = Σ_g λ_g |z - z_g|³ + c_0 + c · (z - z̄)``, ``s(z_g) = f_g``,
  ``Σ λ_g = 0``, ``Σ λ_g (z_g - z̄) = 0``, solved once per table (pseudo-inverse of
  the (G+5) system) as cardinal weights ``w(z)``; the blended (CD, CL, CM) curve on
  the table's AoA grid is ``Σ_g w_g(z) f_g``;
* linear interpolation in |AoA| on that grid; ``CD(-a) = CD(a)``,
  ``CL(-a) = -CL(a)``, ``CM(-a) = -CM(a)``;
* with ``n = z_b``, ``W = n.v``, ``v_p = v - W n``, ``h = |v_p|``, ``a = atan2(W, h)``:
  drag ``-q S CD v_hat``, lift ``q S CL (sin a e - cos a n)`` (``e = v_p/h``),
  moment ``q S w CM (n x e)``; ``S = pi (w/2)^2``, ``q = rho |v|^2 / 2``; norms
  regularized by ``sqrt(x^2 + 1e-18)``.

Drivers:

* :func:`scipy_solve_ivp_throw`: one throw with ``scipy.integrate.solve_ivp``
  (RK45, ``rtol = atol = 1e-7`` by default, the loosest decade within 1 cm
  with margin: 0.06 cm on 20 releases; see :data:`SCIPY_RTOL`), terminal
  event Z_E = 0 (direction +1). Peer codes (FrisPy, shotshaper) call
  ``solve_ivp`` at its defaults (``rtol=1e-3, atol=1e-6``), which are far from
  1 cm on this problem (see ``--validate``).
* :func:`numpy_rk4_batch`: all throws at once, structure-of-arrays (each state
  component a contiguous ``float[B]`` row), classical RK4 at a fixed step (2 ms,
  the JAX ``body`` default), the derivative at a step's end reused as the next
  step's first stage, landed throws removed from the working set, ground contact
  by cubic Hermite interpolation of Z inside the last step (Newton), as the
  package does.

Run ``python benchmarks/baselines.py --validate [--n 20]`` to compare both with
:func:`discus_jax.reference.reference_flight` (diffrax Dopri8, float64).
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from discus_jax.aero import DEFAULT_TABLE, load_table
from discus_jax.variables import GA_HIGH, GA_LOW, MC_HALF_WIDTH, SI_SCALE, SWEET_SPOT, index

__all__ = [
    "BodyModel",
    "SCIPY_RTOL",
    "SCIPY_ATOL",
    "RK4_DT",
    "scipy_solve_ivp_throw",
    "numpy_rk4_batch",
    "sweet_spot_releases",
    "ga_box_releases",
    "reference_distances",
]

#: solve_ivp tolerances of :func:`scipy_solve_ivp_throw` (<= 1 cm against the diffrax reference).
SCIPY_RTOL = 1e-7
SCIPY_ATOL = 1e-7
#: Fixed step of :func:`numpy_rk4_batch` [s] (``discus_jax.integrate.DEFAULT_DT["body"]``).
RK4_DT = 0.002
T_MAX = 12.0

_SIZE_IDX = [index(n) for n in ("d_fca", "r_mr", "thk", "w")]
_EPS2 = 1e-9**2
_I = {n: index(n) for n in ("gamma", "chi", "yaw", "pitch", "roll", "p", "q", "r", "i_t", "mass", "thk", "w")}


# ----------------------------------------------------------------------------- model


class BodyModel:
    """Conditions + aerodynamic table in NumPy form (defaults: seed section 4.2)."""

    def __init__(
        self,
        table_path=DEFAULT_TABLE,
        *,
        speed=26.0,
        release=(1.0, 1.0, -1.6),
        rho=1.225,
        g=9.80665,
        wind=(0.0, 0.0, 0.0),
        i_l=float("nan"),
        t_max=T_MAX,
    ):
        tab = load_table(table_path)
        self.aoa = np.asarray(tab.aoa_deg, float)  # [A]
        self.coeffs = np.asarray(tab.coeffs, float)  # [G, A, 3]
        self.geometry = np.asarray(tab.geometry, float)  # [G, 4] mm
        d = np.diff(self.aoa)
        if not np.allclose(d, d[0]):
            raise ValueError("baselines assume a uniform AoA grid")
        self.da = float(d[0])
        self.lo = GA_LOW[_SIZE_IDX]
        self.span = GA_HIGH[_SIZE_IDX] - GA_LOW[_SIZE_IDX]
        # cubic RBF with a linear tail over the normalized geometries: [Φ P; Pᵀ 0] [λ; c] = [f; 0]
        zg = (self.geometry - self.lo) / self.span  # [G, 4]
        ng = zg.shape[0]
        self._zg, self._zbar = zg, zg.mean(axis=0)
        r = np.sqrt(np.sum((zg[:, None, :] - zg[None, :, :]) ** 2, axis=-1))
        tail = np.hstack([np.ones((ng, 1)), zg - self._zbar])
        system = np.block([[r**3, tail], [tail.T, np.zeros((5, 5))]])
        self._cardinal = np.linalg.pinv(system, rcond=1e-10)[:ng]  # [G, G+5]: w(z) = K [φ(z), 1, z - z̄]
        self.speed, self.release, self.rho, self.g = float(speed), np.asarray(release, float), float(rho), float(g)
        self.wind = np.asarray(wind, float)
        self.i_l = float(i_l)
        self.t_max = float(t_max)

    # -- per-throw constants ------------------------------------------------------
    def blend(self, X):
        """RBF blend across geometries: ``X float[B, 14]`` (Table 1 units) -> curves ``float[B, A, 3]``."""
        z = (X[:, _SIZE_IDX] - self.lo) / self.span  # [B, 4]
        r = np.sqrt(np.sum((z[:, None, :] - self._zg[None, :, :]) ** 2, axis=-1))  # [B, G]
        basis = np.hstack([r**3, np.ones((z.shape[0], 1)), z - self._zbar])  # [B, G+5]
        w = basis @ self._cardinal.T  # [B, G], each row sums to 1
        return np.einsum("bg,gac->bac", w, self.coeffs)

    def params(self, X):
        """SI constants per throw (dict of ``float[B]``) and the blended curves."""
        X = np.atleast_2d(np.asarray(X, float))
        xs = X * SI_SCALE
        i_t, m, thk, w = xs[:, _I["i_t"]], xs[:, _I["mass"]], xs[:, _I["thk"]], xs[:, _I["w"]]
        i_l = 0.5 * i_t + m * thk**2 / 12.0 if math.isnan(self.i_l) else np.full_like(i_t, self.i_l)
        return dict(mass=m, i_t=i_t, i_l=i_l, w=w, qs=0.5 * self.rho * math.pi * (0.5 * w) ** 2), self.blend(X)

    def initial_state(self, X):
        """Release states, structure-of-arrays ``float[13, B]``."""
        X = np.atleast_2d(np.asarray(X, float))
        xs = X * SI_SCALE
        gam, chi = xs[:, _I["gamma"]], xs[:, _I["chi"]]
        ve = self.speed * np.stack([np.cos(gam) * np.cos(chi), np.cos(gam) * np.sin(chi), -np.sin(gam)])
        yaw, pitch, roll = xs[:, _I["yaw"]] / 2, xs[:, _I["pitch"]] / 2, xs[:, _I["roll"]] / 2
        cf, sf, ct, st, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
        q = np.stack(  # eqs (1)-(4)
            [
                cf * ct * cp + sf * st * sp,
                sf * ct * cp - cf * st * sp,
                cf * st * cp + sf * ct * sp,
                cf * ct * sp - sf * st * cp,
            ]
        )
        c = np.array(dcm(*q)).reshape(3, 3, -1)  # [3, 3, B] body -> inertial
        vb = np.einsum("jib,jb->ib", c, ve)  # C^T v_E
        pos = np.broadcast_to(self.release[:, None], (3, X.shape[0]))
        om = np.stack([xs[:, _I["p"]], xs[:, _I["q"]], xs[:, _I["r"]]])
        return np.concatenate([pos, vb, om, q], axis=0)


def dcm(q0, q1, q2, q3):
    """Body -> inertial direction cosines (eq 15), row by row; floats or arrays."""
    return (
        q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
        2 * (q1 * q2 - q0 * q3),
        2 * (q1 * q3 + q0 * q2),
        2 * (q1 * q2 + q0 * q3),
        q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
        2 * (q2 * q3 - q0 * q1),
        2 * (q1 * q3 - q0 * q2),
        2 * (q2 * q3 + q0 * q1),
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    )


def rhs_soa(y, prm, curves, model: BodyModel):
    """Eqs (5)-(15), structure of arrays: ``y float[13, B]`` -> ``dy/dt float[13, B]``."""
    _, _, _, u, v, w, p, q, r, q0, q1, q2, q3 = y
    # Direction cosines (eq 15), body -> inertial.
    m11, m12, m13, m21, m22, m23, m31, m32, m33 = dcm(q0, q1, q2, q3)
    wx, wy, wz = model.wind
    if wx or wy or wz:
        ur = u - (m11 * wx + m21 * wy + m31 * wz)
        vr = v - (m12 * wx + m22 * wy + m32 * wz)
        wr = w - (m13 * wx + m23 * wy + m33 * wz)
    else:
        ur, vr, wr = u, v, w
    # Aerodynamics, n = z_b = (0, 0, 1) in the body frame.
    hp2 = ur * ur + vr * vr
    h = np.sqrt(hp2 + _EPS2)
    speed2 = hp2 + wr * wr
    speed = np.sqrt(speed2 + _EPS2)
    alpha = np.degrees(np.arctan2(wr, h))
    a = np.abs(alpha)
    s = np.clip(a / model.da, 0.0, model.aoa.size - 1.0)
    i = np.minimum(s.astype(np.intp), model.aoa.size - 2)
    t = (s - i)[:, None]
    rows = np.arange(curves.shape[0])
    c = curves[rows, i] * (1.0 - t) + curves[rows, i + 1] * t  # [B, 3]
    sgn = np.where(alpha < 0, -1.0, 1.0)
    cd, cl, cm = c[:, 0], c[:, 1] * sgn, c[:, 2] * sgn
    qs = prm["qs"]
    ex, ey = ur / h, vr / h
    fd = -qs * cd * speed
    fl = qs * cl * speed2
    sin_a, cos_a = wr / speed, h / speed
    mass = prm["mass"]
    fx = fd * ur + fl * sin_a * ex
    fy = fd * vr + fl * sin_a * ey
    fz = fd * wr - fl * cos_a
    mq = qs * prm["w"] * cm * speed2  # moment along n x e = (-e_y, e_x, 0)
    g = model.g
    du = fx / mass + g * m31 - q * w + r * v  # (5)
    dv = fy / mass + g * m32 - r * u + p * w  # (6)
    dw = fz / mass + g * m33 - p * v + q * u  # (7)
    i_l, i_t = prm["i_l"], prm["i_t"]
    ratio = i_t / i_l
    dp = -mq * ey / i_l - q * r * (ratio - 1.0)  # (8)
    dq = mq * ex / i_l - r * p * (1.0 - ratio)  # (9)
    dr = np.zeros_like(r)  # (10): no moment about n
    return np.stack(
        [
            m11 * u + m12 * v + m13 * w,  # (15)
            m21 * u + m22 * v + m23 * w,
            m31 * u + m32 * v + m33 * w,
            du,
            dv,
            dw,
            dp,
            dq,
            dr,
            0.5 * (-p * q1 - q * q2 - r * q3),  # (11)
            0.5 * (p * q0 - q * q3 + r * q2),  # (12)
            0.5 * (p * q3 + q * q0 - r * q1),  # (13)
            0.5 * (-p * q2 + q * q1 + r * q0),  # (14)
        ]
    )


# ----------------------------------------------------------------------------- SciPy


def _scalar_rhs_factory(x, model: BodyModel):
    """Eqs (5)-(15) for one throw on Python floats (the fastest plain-Python form for solve_ivp)."""
    prm, curves = model.params(x[None])
    mass, i_t, i_l, w_ = (float(prm[k][0]) for k in ("mass", "i_t", "i_l", "w"))
    qs = float(prm["qs"][0])
    curve = curves[0].tolist()  # [A][3]
    na = len(curve)
    da = model.da
    g = model.g
    wx, wy, wz = (float(v) for v in model.wind)
    ratio = i_t / i_l
    sqrt, atan2, deg = math.sqrt, math.atan2, 180.0 / math.pi

    def f(t, y):
        _, _, _, u, v, w, p, q, r, q0, q1, q2, q3 = y.tolist()
        m11, m12, m13, m21, m22, m23, m31, m32, m33 = dcm(q0, q1, q2, q3)
        ur = u - (m11 * wx + m21 * wy + m31 * wz)
        vr = v - (m12 * wx + m22 * wy + m32 * wz)
        wr = w - (m13 * wx + m23 * wy + m33 * wz)
        hp2 = ur * ur + vr * vr
        h = sqrt(hp2 + _EPS2)
        speed2 = hp2 + wr * wr
        speed = sqrt(speed2 + _EPS2)
        alpha = atan2(wr, h) * deg
        s = min(max(abs(alpha) / da, 0.0), na - 1.0)
        i = min(int(s), na - 2)
        tt = s - i
        c0, c1 = curve[i], curve[i + 1]
        sgn = -1.0 if alpha < 0 else 1.0
        cd = c0[0] + (c1[0] - c0[0]) * tt
        cl = (c0[1] + (c1[1] - c0[1]) * tt) * sgn
        cm = (c0[2] + (c1[2] - c0[2]) * tt) * sgn
        ex, ey = ur / h, vr / h
        fd = -qs * cd * speed
        fl = qs * cl * speed2
        sin_a, cos_a = wr / speed, h / speed
        mq = qs * w_ * cm * speed2
        return np.array(
            [
                m11 * u + m12 * v + m13 * w,
                m21 * u + m22 * v + m23 * w,
                m31 * u + m32 * v + m33 * w,
                (fd * ur + fl * sin_a * ex) / mass + g * m31 - q * w + r * v,
                (fd * vr + fl * sin_a * ey) / mass + g * m32 - r * u + p * w,
                (fd * wr - fl * cos_a) / mass + g * m33 - p * v + q * u,
                -mq * ey / i_l - q * r * (ratio - 1.0),
                mq * ex / i_l - r * p * (1.0 - ratio),
                0.0,
                0.5 * (-p * q1 - q * q2 - r * q3),
                0.5 * (p * q0 - q * q3 + r * q2),
                0.5 * (p * q3 + q * q0 - r * q1),
                0.5 * (-p * q2 + q * q1 + r * q0),
            ]
        )

    return f


def scipy_solve_ivp_throw(
    x, model: BodyModel | None = None, *, rtol=SCIPY_RTOL, atol=SCIPY_ATOL, method="RK45", info=False
):
    """Distance [m] of one throw ``x float[14]`` (Table 1 units) by ``scipy.integrate.solve_ivp``.

    Terminal event Z_E = 0 with direction +1 (Z_E points down). NaN if the throw
    has not landed by ``model.t_max``. With ``info`` returns ``(distance, nfev)``.
    """
    from scipy.integrate import solve_ivp

    model = model or _default_model()
    x = np.asarray(x, float)
    f = _scalar_rhs_factory(x, model)
    y0 = model.initial_state(x[None])[:, 0]

    def ground(t, y):
        return y[2]

    ground.terminal = True
    ground.direction = 1.0
    sol = solve_ivp(f, (0.0, model.t_max), y0, method=method, rtol=rtol, atol=atol, events=ground)
    if sol.status == 1 and len(sol.y_events[0]):
        ye = sol.y_events[0][0]
        d = math.hypot(ye[0], ye[1])
    else:
        d = float("nan")
    return (d, int(sol.nfev)) if info else d


# ----------------------------------------------------------------------------- NumPy RK4


def _hermite_ground(p0, dp0, p1, dp1, h, iters=8):
    """Cubic Hermite root of Z in the step ``[p0, p1]`` (``float[3, B]`` each). Returns the point ``float[3, B]``."""
    z0, z1, m0, m1 = p0[2], p1[2], h * dp0[2], h * dp1[2]
    dz = z1 - z0
    s = np.clip(-z0 / np.where(dz != 0, dz, 1.0), 0.0, 1.0)
    for _ in range(iters):
        s2, s3 = s * s, s * s * s
        z = (2 * s3 - 3 * s2 + 1) * z0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * z1 + (s3 - s2) * m1
        dzds = (6 * s2 - 6 * s) * z0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * z1 + (3 * s2 - 2 * s) * m1
        dzds = np.where(np.abs(dzds) > 1e-12, dzds, 1e-12)
        s = np.clip(s - z / dzds, 0.0, 1.0)
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * dp0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * dp1


def numpy_rk4_batch(X, dt=RK4_DT, model: BodyModel | None = None, *, info=False):
    """Distances [m] ``float[B]`` of throws ``X float[B, 14]`` (Table 1 units), all at once.

    Classical RK4 at the fixed step ``dt`` [s], structure of arrays; landed throws
    leave the working set; ground contact by cubic Hermite interpolation of the
    last step. NaN for a throw not landed by ``model.t_max``. With ``info``
    returns ``(distances, steps taken)``.
    """
    model = model or _default_model()
    X = np.atleast_2d(np.asarray(X, float))
    b = X.shape[0]
    prm, curves = model.params(X)
    y = model.initial_state(X)
    k1 = rhs_soa(y, prm, curves, model)
    out = np.full(b, np.nan)
    alive = np.arange(b)
    n_steps = int(math.ceil(model.t_max / dt))
    step = 0
    while alive.size and step < n_steps:
        f = lambda yy: rhs_soa(yy, prm, curves, model)  # noqa: E731
        k2 = f(y + (0.5 * dt) * k1)
        k3 = f(y + (0.5 * dt) * k2)
        k4 = f(y + dt * k3)
        y1 = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        k1n = f(y1)
        step += 1
        hit = y1[2] >= 0.0
        if hit.any():
            pt = _hermite_ground(y[0:3, hit], k1[0:3, hit], y1[0:3, hit], k1n[0:3, hit], dt)
            out[alive[hit]] = np.hypot(pt[0], pt[1])
            keep = ~hit
            alive = alive[keep]
            y1, k1n, curves = y1[:, keep], k1n[:, keep], curves[keep]
            prm = {k: v[keep] for k, v in prm.items()}
        y, k1 = y1, k1n
    return (out, step) if info else out


_MODEL = None


def _default_model() -> BodyModel:
    global _MODEL
    if _MODEL is None:
        _MODEL = BodyModel()
    return _MODEL


# ----------------------------------------------------------------------------- releases


def sweet_spot_releases(n: int, seed: int = 0) -> np.ndarray:
    """Table 2 sweet spot perturbed uniformly within the Table 1 MC ranges: ``float[n, 14]``."""
    rng = np.random.default_rng(seed)
    return SWEET_SPOT + rng.uniform(-1.0, 1.0, (n, SWEET_SPOT.size)) * MC_HALF_WIDTH


def ga_box_releases(n: int, seed: int = 1) -> np.ndarray:
    """Uniform in the Table 1 GA box: ``float[n, 14]``."""
    rng = np.random.default_rng(seed)
    return GA_LOW + rng.uniform(0.0, 1.0, (n, GA_LOW.size)) * (GA_HIGH - GA_LOW)


# ----------------------------------------------------------------------------- diffrax reference


@functools.cache
def _model_tag() -> bytes:
    """What the reference depends on besides the release: the default aerodynamic model
    (its table's bytes and interpolant), so a changed default recomputes the cache."""
    from discus_jax.aero import default_model

    m = default_model()
    return Path(m.table.source).read_bytes() + repr(m.interp).encode()


def _row_key(row) -> str:
    """Cache key of one release: sha1 of its float64 bytes and the default model."""
    return hashlib.sha1(np.ascontiguousarray(row, dtype=np.float64).tobytes() + _model_tag()).hexdigest()


def _reference_in_process(X, chunk=50):
    """diffrax float64 reference distances (this process must have x64 enabled)."""
    import jax
    import jax.numpy as jnp

    from discus_jax.reference import reference_flight

    if not jax.config.read("jax_enable_x64"):
        raise RuntimeError("the reference needs jax_enable_x64")
    fn = jax.jit(jax.vmap(lambda x: reference_flight(x).distance))
    out = []
    for i in range(0, X.shape[0], chunk):
        xb = X[i : i + chunk]
        pad = chunk - xb.shape[0]
        xp = np.concatenate([xb, np.repeat(xb[:1], pad, axis=0)]) if pad else xb
        out.append(np.asarray(fn(jnp.asarray(xp, jnp.float64)))[: xb.shape[0]])
    return np.concatenate(out)


def reference_distances(X, cache: str | Path | None = None, *, verbose=True) -> np.ndarray:
    """diffrax Dopri8 float64 distances of ``X float[B, 14]``, cached per release.

    The cache (npz: ``keys`` = sha1 of each release's float64 bytes and the default
    aerodynamic model, ``X``, ``distance``)
    is read, the missing releases are computed in a separate Python process with
    ``JAX_ENABLE_X64=1`` (so the caller's float32 JAX is untouched) and appended.
    """
    X = np.atleast_2d(np.asarray(X, float))
    keys = [_row_key(r) for r in X]
    known: dict[str, float] = {}
    cache = Path(cache) if cache else None
    if cache and cache.exists():
        z = np.load(cache)
        known = dict(zip(z["keys"].tolist(), z["distance"].tolist()))
    missing = [i for i, k in enumerate(keys) if k not in known]
    if missing:
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as td:
            inp, outp = Path(td) / "x.npy", Path(td) / "d.npy"
            np.save(inp, X[missing])
            env = dict(os.environ, JAX_ENABLE_X64="1", JAX_PLATFORMS="cpu")
            env.pop("XLA_FLAGS", None)
            subprocess.run(
                [sys.executable, os.path.abspath(__file__), "--reference-worker", str(inp), str(outp)],
                check=True,
                env=env,
            )
            d = np.load(outp)
        for i, v in zip(missing, d):
            known[keys[i]] = float(v)
        if verbose:
            print(
                f"  reference: {len(missing)} new diffrax float64 throws in {time.perf_counter() - t0:.1f} s",
                flush=True,
            )
        if cache:
            cache.parent.mkdir(parents=True, exist_ok=True)
            allk = list(known)
            old = {}
            if cache.exists():
                z = np.load(cache)
                old = dict(zip(z["keys"].tolist(), z["X"]))
            xs = np.array([old[k] if k in old else X[keys.index(k)] for k in allk])
            np.savez(cache, keys=np.array(allk), X=xs, distance=np.array([known[k] for k in allk]))
    return np.array([known[k] for k in keys])


# ----------------------------------------------------------------------------- validation


def validate(n=20, seed=0, peer_tolerances=True):
    """Both baselines against the diffrax reference on n releases (half sweet-spot MC, half GA box)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    X = np.concatenate([sweet_spot_releases(n - n // 2, seed), ga_box_releases(n // 2, seed + 1)])
    t0 = time.perf_counter()
    ref = _reference_in_process(X, chunk=n)
    print(f"reference (diffrax Dopri8 float64): {n} throws in {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    d_np, steps = numpy_rk4_batch(X, info=True)
    t_np = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = [scipy_solve_ivp_throw(x, info=True) for x in X]
    t_sp = time.perf_counter() - t0
    d_sp = np.array([r[0] for r in res])
    nfev = np.array([r[1] for r in res])
    e_np, e_sp = np.abs(d_np - ref), np.abs(d_sp - ref)
    print(f"distances {np.nanmin(ref):.2f} .. {np.nanmax(ref):.2f} m, landed {np.isfinite(ref).sum()}/{n}")
    print(f"numpy RK4 dt={RK4_DT}: max |err| {np.nanmax(e_np) * 100:.4f} cm  ({t_np:.2f} s, {steps} steps)")
    print(
        f"scipy RK45 rtol={SCIPY_RTOL:g} atol={SCIPY_ATOL:g}: max |err| {np.nanmax(e_sp) * 100:.4f} cm  "
        f"({t_sp:.2f} s, {t_sp / n * 1e3:.0f} ms/throw, mean nfev {nfev.mean():.0f})"
    )
    ok = bool(np.nanmax(e_np) < 0.01 and np.nanmax(e_sp) < 0.01 and np.array_equal(np.isnan(d_np), np.isnan(ref)))
    out = dict(n=n, numpy_max_err_m=float(np.nanmax(e_np)), scipy_max_err_m=float(np.nanmax(e_sp)), ok=ok)
    if peer_tolerances:
        m = min(n, 6)
        t0 = time.perf_counter()
        d_def = np.array([scipy_solve_ivp_throw(x, rtol=1e-3, atol=1e-6) for x in X[:m]])
        e_def = np.abs(d_def - ref[:m])
        print(
            f"scipy RK45 at solve_ivp defaults (rtol=1e-3, atol=1e-6; FrisPy/shotshaper): max |err| "
            f"{np.nanmax(e_def) * 100:.2f} cm on {m} throws ({(time.perf_counter() - t0) / m * 1e3:.0f} ms/throw)"
        )
        out["scipy_default_tol_max_err_m"] = float(np.nanmax(e_def))
    print("PASS (< 1 cm)" if ok else "FAIL (>= 1 cm or landing mismatch)")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--validate", action="store_true", help="compare both baselines with the diffrax reference")
    ap.add_argument("--n", type=int, default=20, help="releases for --validate")
    ap.add_argument("--reference-worker", nargs=2, metavar=("IN_NPY", "OUT_NPY"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.reference_worker:
        import jax

        jax.config.update("jax_enable_x64", True)
        np.save(a.reference_worker[1], _reference_in_process(np.load(a.reference_worker[0])))
        return 0
    if a.validate:
        return 0 if validate(a.n)["ok"] else 1
    ap.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
