"""The unknowns of a calibration: smooth corrections of CD, CL and CM over the AoA the throws visit.

For each corrected coefficient ``c`` (CD, CL, CM) and AoA α::

    C_c(α) = C_c^base(α) + ΔC_c(α),    ΔC_c(α) = Σ_k θ_{c,k} B_k(α)

with ``B_k`` the K cubic B-splines on the uniform knots ``t_j = lo + j (hi - lo) / (K + 3)``,
``j = 0 .. K + 3``, each supported by ``[t_k, t_{k+4}]``: ΔC is twice continuously
differentiable and vanishes, with its first two derivatives, at ``lo`` and ``hi`` and
outside (the base table stands where the flights do not go). ``B_k`` peaks at its centre
``t_{k+2}``, so ``θ_{c,k}`` is about the correction there.

For a symmetric base table (AoA 0..90) α is ``|AoA|`` and the model's odd/even
extension applies (ΔCL, ΔCM odd, ΔCD even); for a signed one (-90..90) α is the signed AoA.
The correction is the same for every geometry of the base table: the blend across
geometries sums its weights to one, so every geometry's curve moves by ΔC.

Prior (the pull toward the base)::

    θ_{c,k} ~ N(0, σ_c²)  independent,

so with ``u = θ / σ`` the posterior's negative log-density is ``½|r(u)|² + ½|u|²``
(``r`` the whitened data residuals) and the fit is the least-squares problem ``[r; u]``.

The corrected model is a table: the base table resampled (exactly, linear between its
nodes) onto the union of its grid and a 1° grid, plus ΔC at those nodes
(:func:`corrected_table`), the form ``calibrated_table.csv`` has.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from .. import aero as _aero

__all__ = ["COEFFICIENTS", "Correction", "bspline_basis", "fine_table", "corrected_table", "corrected_model"]

COEFFICIENTS = ("cd", "cl", "cm")


def bspline_basis(a, lo: float, hi: float, k: int, xp=np):
    """``float[..., K]``: the K cubic B-splines of the module docstring at ``a`` (deg).

    Evaluated by the uniform cubic B-spline's piecewise formula in ``s = (a - t_k) / dt``
    (0 outside ``[0, 4]``): ``s³/6``, ``(-3s³ + 12s² - 12s + 4)/6``, ``(3s³ - 24s² + 60s - 44)/6``,
    ``(4 - s)³/6`` on ``[0, 1), [1, 2), [2, 3), [3, 4]``.
    """
    dt = (hi - lo) / (k + 3)
    a = xp.asarray(a)[..., None]
    s = (a - (lo + dt * xp.arange(k))) / dt
    p0 = s**3 / 6
    p1 = (-3 * s**3 + 12 * s**2 - 12 * s + 4) / 6
    p2 = (3 * s**3 - 24 * s**2 + 60 * s - 44) / 6
    p3 = (4 - s) ** 3 / 6
    out = xp.where(s < 1, p0, xp.where(s < 2, p1, xp.where(s < 3, p2, p3)))
    return xp.where((s >= 0) & (s <= 4), out, 0.0)


@dataclasses.dataclass(frozen=True)
class Correction:
    """The correction's structure (static, hashable).

    Attributes:
        lo, hi: its AoA support [deg] (|AoA| for a symmetric table).
        n_basis: K, basis functions per coefficient.
        coefficients: which of ``cd``, ``cl``, ``cm`` are corrected.
        prior_sd: σ of each corrected coefficient's θ (same order).
    """

    lo: float
    hi: float
    n_basis: int = 5
    coefficients: tuple[str, ...] = COEFFICIENTS
    prior_sd: tuple[float, ...] = (0.05, 0.1, 0.03)

    @property
    def size(self) -> int:
        """Number of θ."""
        return self.n_basis * len(self.coefficients)

    @property
    def centres(self) -> np.ndarray:
        """``float[K]`` the AoA where each B-spline peaks [deg]."""
        dt = (self.hi - self.lo) / (self.n_basis + 3)
        return self.lo + dt * (np.arange(self.n_basis) + 2)

    def sd(self) -> np.ndarray:
        """``float[P]`` the prior σ of every θ (coefficient-major)."""
        return np.repeat(np.asarray(self.prior_sd, float), self.n_basis)

    def delta(self, theta, aoa, xp=jnp, support=None):
        """``float[A, 3]`` ΔC (CD, CL, CM; 0 where not corrected) at ``aoa: float[A]`` for ``theta: float[P]``
        (``support``: ``(lo, hi)`` replacing the attributes, traceable)."""
        lo, hi = (self.lo, self.hi) if support is None else (support[0], support[1])
        b = bspline_basis(aoa, lo, hi, self.n_basis, xp)  # [A, K]
        th = xp.reshape(xp.asarray(theta), (len(self.coefficients), self.n_basis))
        cols = []
        for c in COEFFICIENTS:
            if c in self.coefficients:
                cols.append(b @ th[self.coefficients.index(c)])
            else:
                cols.append(xp.zeros(b.shape[:-1], b.dtype))
        return xp.stack(cols, axis=-1)

    def band(self, cov, aoa) -> np.ndarray:
        """``float[A, 3]`` the posterior sd of ΔC at ``aoa`` from ``cov: float[P, P]`` of θ."""
        b = bspline_basis(aoa, self.lo, self.hi, self.n_basis)
        out = np.zeros((np.size(aoa), 3))
        for j, c in enumerate(self.coefficients):
            sl = slice(j * self.n_basis, (j + 1) * self.n_basis)
            out[:, COEFFICIENTS.index(c)] = np.sqrt(np.maximum(np.einsum("ak,kl,al->a", b, cov[sl, sl], b), 0.0))
        return out

    def json(self) -> dict:
        dt = (self.hi - self.lo) / (self.n_basis + 3)
        return {
            "basis": "cubic B-splines on uniform knots, vanishing (C2) at the ends of the support",
            "aoa_support_deg": [self.lo, self.hi],
            "aoa_is": "signed AoA" if self.lo < 0 else "|AoA| (symmetric table: CL, CM odd, CD even)",
            "knots_deg": [self.lo + dt * j for j in range(self.n_basis + 4)],
            "centres_deg": self.centres.tolist(),
            "n_basis": self.n_basis,
            "coefficients": list(self.coefficients),
            "prior": {c: {"mean": 0.0, "sd": float(s)} for c, s in zip(self.coefficients, self.prior_sd)},
        }


def fine_table(base: _aero.AeroTable, step_deg: float = 1.0) -> _aero.AeroTable:
    """``base`` resampled onto the union of its AoA grid and a ``step_deg`` grid (the same
    piecewise-linear curves: every base node is kept)."""
    fine = np.union1d(base.aoa_deg, np.arange(base.aoa_low, 90.0 + 1e-9, step_deg))
    coeffs = np.stack(
        [
            np.stack([np.interp(fine, base.aoa_deg, base.coeffs[g, :, c]) for c in range(3)], -1)
            for g in range(len(base.geometry))
        ]
    )
    return _aero.table_from_curves(base.geometry, fine, coeffs, signed=base.signed, source=base.source)


def corrected_table(fine: _aero.AeroTable, corr: Correction, theta, xp=jnp, support=None) -> _aero.AeroTable:
    """``fine`` (from :func:`fine_table`) plus ΔC(θ) at its nodes; traceable in ``theta``
    (``xp=np`` for a concrete table to write). Rows (``cases``) keep the base values
    (they serve only eq 16, which calibration does not use)."""
    a = np.abs(fine.aoa_deg) if not fine.signed else fine.aoa_deg
    d = corr.delta(theta, xp.asarray(a), xp, support)
    coeffs = xp.asarray(fine.coeffs) + d[None]
    if xp is np:
        return _aero.table_from_curves(fine.geometry, fine.aoa_deg, coeffs, signed=fine.signed, source="calibrated")
    return dataclasses.replace(fine, coeffs=coeffs)


def corrected_model(
    base: _aero.AeroModel, fine: _aero.AeroTable, corr: Correction, theta, support=None
) -> _aero.AeroModel:
    """The :class:`~discus_jax.aero.AeroModel` of ``base`` with the corrected table (traceable)."""
    return dataclasses.replace(base, table=corrected_table(fine, corr, theta, jnp, support))
