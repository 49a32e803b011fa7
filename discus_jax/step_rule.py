"""The per-throw step of :class:`~discus_jax.solvers.InertialLawsonRK4`, chosen at release.

:class:`StepRule` maps a throw's design (and the fixed conditions) to one RK4 step,
kept for the whole flight. The rule is a-priori: it reads rates known at release,
so a batch can sort its throws by cost (:func:`expected_steps`) and a compiled
kernel can take each throw's step as an input.
"""

import math
from typing import NamedTuple

import jax.numpy as jnp
from jaxtyping import Array, Float

from . import aero as _aero
from .variables import Conditions, index, longitudinal_inertia

__all__ = [
    "StepRule",
    "AUTO_STEP",
    "check_step",
    "table_severity",
    "ReleaseRates",
    "release_rates",
    "RESOLVE_TURN_RAD",
    "RESOLVE_DRAG",
    "SHIPPED_KINK",
    "SHIPPED_CM_MAX",
    "step_for",
    "vacuum_flight_time",
    "expected_steps",
]


#: The shipped table's severity (:func:`table_severity` of ``aero.default_model()``; a test checks it).
SHIPPED_KINK = 5.970736
SHIPPED_CM_MAX = 0.254946


class StepRule(NamedTuple):
    """Per-throw step of the inertial formulation, chosen at release from the design and the table.

    With the spin phase gone and the torque-free coning taken exactly (Lawson RK4),
    what limits the step is how fast the symmetry axis n turns relative to the
    velocity, since CD, CL and CM follow the AoA, and how sharply the coefficients
    bend where the AoA sweeps them. Two rates set the first (rad/s):

    * the wobble, the transverse rate at release ``ω⊥ = sqrt(P² + Q²)``;
    * the response to the aerodynamic moment ``M = ½ ρ V² S w cm_moment CM_max / cm_ref``
      (release speed; ``CM_max`` the table's largest |CM|, ``cm_ref`` the shipped
      table's): ``ω_M = M / max(I_T |R|, sqrt(I_L M))``, the gyroscopic precession
      ``M / (I_T |R|)`` of a spinning discus, bounded by the tumbling rate
      ``sqrt(M / I_L)`` of one that barely spins.

    With ``ω_eff = ω⊥ + ω_M`` the base step is the largest rung of the ladder
    ``h_base · 2^k <= h_max`` with ``ω_eff · h <= turn_rad``. The table's severity
    ``σ = max(κ / kink_ref, CM_max / cm_ref)``, with ``κ`` its largest change of slope
    ``|dC/dα|`` between neighbouring AoA intervals (per rad, over CD, CL, CM, both
    branches, and CD's even extension at 0°), halves that step ``ceil(log2(σ) / 2)``
    times (the error of the kinks grows as κ h²), and a discus that barely spins, whose
    attitude the moment rather than the spin governs (``τ = sqrt(I_L M) / (I_T |R|) > 1``),
    has it halved ``min(ceil(log2 τ), tumble_halvings)`` more times (it tumbles, and its
    flight is sensitive to the attitude's history), down to ``h_min``. Two such halvings
    bring the slowly spinning releases of every test table within 0.09 cm of the reference
    (none: 4.0 cm on the soft-stall table; one: 0.70 cm), and a third gains at most 0.004 cm
    there for twice those throws' steps (``tests/test_step_rule_tables.py``,
    ``experiments/step_rule.py``), so a non-spinning discus (τ → ∞) from the
    base step ``h_base`` flies at ``h_base / 4``. Below that a few non-spinning throws no
    longer converge with the step: they are chaotic at the centimetre level (a 1e-7 relative
    change of the release moves the landing by ~1 cm; ``docs/accuracy.md``).
    ``kink_ref`` and ``cm_ref`` are the shipped table's own values, so on it σ = 1 and,
    for a spinning discus (τ <= 1), the rule is the one calibrated there (``turn_rad``,
    ``cm_moment``, ``h_base``: ``experiments/step_rule.py``, ``tests/test_reference.py``);
    ``tests/test_step_rule_tables.py`` checks it on other tables (worst error <= 1 cm).

    Fast spin: the integrator takes the coning of n about the step's initial H exactly,
    but the slow remainder ``((H - H0) × n) / I_L`` is carried in the frame that cones
    with it, so RK4 sees it oscillate at the coning rate ``ω_c = |H| / I_L ≈ (I_T / I_L) R``.
    Its local error per step grows as ``(ω_c h)^5`` and a flight takes ``T / h`` steps, so
    the landing error grows as ``T ω_c (ω_c h)^4``: to hold it at the level of the GA box's
    fastest coning ``ω_ref = coning_ref`` at ``ω_ref h = coning_rad``, the step is halved
    until ``ω_c h <= coning_rad · min(1, ω_ref / ω_c)^(1/4)``. On the GA box (R <= 7 rev/s,
    |P|, |Q| <= 3 rev/s) ω_c stays below about 90 rad/s, the 20 ms step turns by at most
    1.8 rad and the cap never acts; above about 7.5 rev/s it does, where without it a
    30 rev/s disc-golf disc landed up to 27 cm from the reference (``tests/test_spin.py``).
    The static scan bound of :func:`~discus_jax.throw.simulate` is ``t_max / h_min``.
    """

    h_min: float = 0.0003125
    h_base: float = 0.0025
    h_max: float = 0.02
    turn_rad: float = 0.05
    cm_moment: float = 0.2
    cm_ref: float = SHIPPED_CM_MAX
    kink_ref: float = SHIPPED_KINK
    tumble_halvings: int = 2
    coning_rad: float = 2.0
    coning_ref: float = 90.0


#: The default per-throw step rule (``InertialLawsonRK4(step=AUTO_STEP)``, the default solver's).
AUTO_STEP = StepRule()

#: A step resolves a throw when, at release, the attitude turns by at most this much per
#: step [rad] (the default rule keeps it below 0.1 on the GA box) ...
RESOLVE_TURN_RAD = 1.0
#: ... and the table's largest force changes the air speed by at most this fraction per step.
RESOLVE_DRAG = 0.5


def check_step(step) -> None:
    """Raise ``ValueError`` unless ``step`` is a :class:`StepRule` with power-of-2 ladders
    or a fixed step in (0, 0.1] s."""
    if isinstance(step, StepRule):
        if not (
            0 < step.h_min <= step.h_base <= step.h_max <= 0.1
            and step.turn_rad > 0
            and step.coning_rad > 0
            and step.coning_ref > 0
            and step.cm_moment >= 0
            and step.cm_ref > 0
            and step.kink_ref > 0
            and isinstance(step.tumble_halvings, int)
            and 0 <= step.tumble_halvings
        ):
            raise ValueError(
                f"step rule {step}: need 0 < h_min <= h_base <= h_max <= 0.1 s, turn_rad, coning_rad, coning_ref, cm_ref, kink_ref > 0, "
                "cm_moment >= 0, tumble_halvings an integer >= 0"
            )
        for lo, hi in ((step.h_min, step.h_base), (step.h_base, step.h_max)):
            r = math.log2(hi / lo)
            if abs(r - round(r)) > 1e-9:
                raise ValueError(f"step rule {step}: h_max / h_base and h_base / h_min must each be a power of 2")
    elif isinstance(step, bool) or not (isinstance(step, (int, float)) and 0 < step <= 0.1):
        raise ValueError(f"step = {step!r} s: valid values are a step in (0, 0.1] s or a StepRule")


def table_severity(aero: _aero.AeroModel) -> tuple[Float[Array, ""], Float[Array, ""]]:
    """``(κ, CM_max)`` of the coefficient table of ``aero`` (traceable; see :class:`StepRule`).

    ``κ = max |s_{i+1} - s_i|`` over the table's geometries, CD, CL and CM and (with
    hysteresis) both branches, with ``s_i`` the slope [1/rad] of the i-th AoA interval;
    CD's even extension of a symmetric table adds ``2 |s_0|`` at 0° (CL and CM, odd, have
    no kink there; a signed table's 0° is an inner node, counted with the others).
    ``CM_max = max |CM|``.
    """
    tables = [aero.table] + ([aero.falling] if aero.hysteresis and aero.falling is not None else [])
    kappa, cm = jnp.asarray(0.0), jnp.asarray(0.0)
    for t in tables:
        c = jnp.asarray(t.coeffs)  # [G, A, 3]
        a = jnp.deg2rad(jnp.asarray(t.aoa_deg))
        s = jnp.diff(c, axis=1) / jnp.diff(a)[None, :, None]
        kappa = jnp.maximum(kappa, jnp.max(jnp.abs(jnp.diff(s, axis=1)), initial=0.0))
        if not t.signed:  # CD's even extension at 0 (a signed table holds 0 as an inner node)
            kappa = jnp.maximum(kappa, jnp.max(2 * jnp.abs(s[:, 0, 0])))
        cm = jnp.maximum(cm, jnp.max(jnp.abs(c[:, :, 2])))
    return kappa, cm


class ReleaseRates(NamedTuple):
    """Rates of one throw at release that set and bound its step [1/s] (see :class:`StepRule`).

    Attributes:
        wobble: ``ω⊥ = sqrt(P² + Q²)``.
        moment: ``ω_M``, the attitude's response to the aerodynamic moment.
        spin: ``|R|``.
        coning: ``|H| / I_L``, the rate at which n cones about H (taken exactly by Lawson RK4).
        drag: ``½ ρ |V_rel| S C_max / m``, the relative change of the air speed per second under
            the table's largest force coefficient.
        tumble: ``sqrt(I_L M) / (I_T |R|)`` (dimensionless): above 1 the moment, not the spin,
            governs the attitude.
    """

    wobble: Float[Array, ""]
    moment: Float[Array, ""]
    spin: Float[Array, ""]
    coning: Float[Array, ""]
    drag: Float[Array, ""]
    tumble: Float[Array, ""]


def _severity(x_si, rule: StepRule, aero: _aero.AeroModel | None):
    dtype = x_si.dtype
    if aero is None:
        return jnp.asarray(SHIPPED_KINK, dtype), jnp.asarray(SHIPPED_CM_MAX, dtype), jnp.asarray(1.15, dtype)
    if not aero.enabled:
        z = jnp.zeros((), dtype)
        return z, z, z
    kappa, cm = table_severity(aero)
    c = jnp.asarray(aero.table.coeffs)
    c_max = jnp.max(jnp.abs(c[..., :2]))
    if aero.hysteresis and aero.falling is not None:
        c_max = jnp.maximum(c_max, jnp.max(jnp.abs(jnp.asarray(aero.falling.coeffs)[..., :2])))
    return jnp.asarray(kappa, dtype), jnp.asarray(cm, dtype), jnp.asarray(c_max, dtype)


def release_rates(
    x_si: Float[Array, "14"],
    conditions: Conditions = Conditions(),
    rule: StepRule = AUTO_STEP,
    aero: _aero.AeroModel | None = None,
) -> ReleaseRates:
    """The :class:`ReleaseRates` of one throw (SI design vector) under ``aero`` (None: the shipped
    table's severity)."""
    _, cm, c_max = _severity(x_si, rule, aero)
    p, q, r = x_si[index("p")], x_si[index("q")], x_si[index("r")]
    wperp = jnp.sqrt(p**2 + q**2)
    w = x_si[index("w")]
    area = jnp.pi * 0.25 * w * w
    m_ref = 0.5 * conditions.rho * conditions.speed**2 * area * w * rule.cm_moment * cm / rule.cm_ref
    i_t = x_si[index("i_t")]
    spin_h = i_t * jnp.abs(r)
    i_l = longitudinal_inertia(x_si, conditions)
    w_m = m_ref / jnp.maximum(jnp.maximum(spin_h, jnp.sqrt(i_l * m_ref)), 1e-30)
    coning = jnp.sqrt((i_l * p) ** 2 + (i_l * q) ** 2 + spin_h**2) / i_l
    v_rel = conditions.speed + jnp.sqrt(jnp.sum(jnp.asarray(conditions.wind, x_si.dtype) ** 2))
    drag = 0.5 * conditions.rho * v_rel * area * c_max / x_si[index("mass")]
    tumble = jnp.sqrt(i_l * m_ref) / jnp.maximum(spin_h, 1e-30)
    return ReleaseRates(wperp, w_m, jnp.abs(r), coning, drag, tumble)


def step_for(
    x_si: Float[Array, "14"],
    conditions: Conditions = Conditions(),
    rule: StepRule = AUTO_STEP,
    aero: _aero.AeroModel | None = None,
) -> Float[Array, ""]:
    """The :class:`StepRule` step [s] of one throw from its SI design vector and the model
    ``aero`` (None: a table with the shipped one's severity, :data:`SHIPPED_KINK`, :data:`SHIPPED_CM_MAX`;
    vacuum: no moment, no kinks).

    Piecewise constant in the design: its derivative is zero, so gradients of the
    distance do not see the step choice.
    """
    dtype = x_si.dtype
    kappa, cm, _ = _severity(x_si, rule, aero)
    rates = release_rates(x_si, conditions, rule, aero)
    w_eff = rates.wobble + rates.moment
    h = jnp.asarray(rule.h_base, dtype)
    for _ in range(int(round(math.log2(rule.h_max / rule.h_base)))):
        h = jnp.where(w_eff * (2 * h) <= rule.turn_rad, 2 * h, h)
    sigma = jnp.maximum(kappa / rule.kink_ref, cm / rule.cm_ref)
    n_half = int(round(math.log2(rule.h_base / rule.h_min)))
    for k in range(n_half):  # halve while log2(σ) / 2 > k
        h = jnp.where(sigma > 4.0**k * (1 + 1e-6), 0.5 * h, h)
    # a discus that barely spins tumbles: halve while log2(sqrt(I_L M) / (I_T |R|)) > k, at most tumble_halvings times
    for k in range(min(n_half, rule.tumble_halvings)):
        h = jnp.where(rates.tumble > 2.0**k, 0.5 * h, h)
    # fast spin: halve while the coning turns n by more than its limit per step
    limit = rule.coning_rad * jnp.minimum(1.0, rule.coning_ref / jnp.maximum(rates.coning, 1e-30)) ** 0.25
    for _ in range(int(round(math.log2(rule.h_max / rule.h_min)))):
        h = jnp.where(rates.coning * h > limit, 0.5 * h, h)
    return jnp.maximum(h, jnp.asarray(rule.h_min, dtype))


def vacuum_flight_time(x_si: Float[Array, "14"], conditions: Conditions = Conditions()) -> Float[Array, ""]:
    """Time [s] for the release point to reach the ground in vacuum (no aerodynamic force)::

        Z(t) = Z_0 - V sinγ t + g t²/2 = 0   ->   t = (V sinγ + sqrt(V² sin²γ - 2 g Z_0)) / g

    (Z_E down, Z_0 < 0 above ground). A cheap estimate of the real flight time (lift
    stretches it) for ordering a batch by cost (:func:`expected_steps`).
    """
    vz = conditions.speed * jnp.sin(x_si[index("gamma")])
    return (vz + jnp.sqrt(vz * vz - 2 * conditions.g * min(conditions.release[2], 0.0))) / conditions.g


def expected_steps(
    x_si: Float[Array, "14"],
    conditions: Conditions = Conditions(),
    step: float | StepRule = AUTO_STEP,
    aero: _aero.AeroModel | None = None,
) -> Float[Array, ""]:
    """Estimated step count of one throw: :func:`vacuum_flight_time` over its step (fixed
    ``step`` [s] or :func:`step_for`). The batch simulator sorts each device's throws by it,
    so that a vmapped chunk's while loop, which runs to its longest throw, wastes little."""
    h = step_for(x_si, conditions, step, aero) if isinstance(step, StepRule) else step
    return vacuum_flight_time(x_si, conditions) / h
