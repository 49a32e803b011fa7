"""discus-jax: discus flight simulation and robust multi-objective optimization in JAX.

Implements (and extends) Seo & Takaoka (2014), "Concurrent Optimization of Flight
Distance and Robustness of Equipment and Skills in Discus Throwing".

Flat public API, re-exported from focused modules:

* :mod:`~discus_jax.variables` – the 14 design variables (Table 1) and fixed conditions
* :mod:`~discus_jax.rotations` – Euler angles, quaternions, DCM (eqs 1-4, 11-15)
* :mod:`~discus_jax.vec3` – 3-vectors as separate scalars (the batch kernel's form)
* :mod:`~discus_jax.aero` – coefficient tables and interpolation (eq 16), forces
* :mod:`~discus_jax.dynamics` – equations of motion (eqs 5-15)
* :mod:`~discus_jax.step_rule` – the per-throw step chosen at release
* :mod:`~discus_jax.solvers` – solver objects: ``BodyRK4``, ``InertialLawsonRK4`` (default)
* :mod:`~discus_jax.contact` – ground contact inside a step (cubic Hermite)
* :mod:`~discus_jax.flight` – outputs of a throw (eqs 17, 19-20)
* :mod:`~discus_jax.throw` – one throw: ``throw_program``, ``simulate``
* :mod:`~discus_jax.batch` – batched, sharded simulation (``backend="native"``: :mod:`~discus_jax.native`)
* :mod:`~discus_jax.reference` – adaptive diffrax reference solution
* :mod:`~discus_jax.robustness` – F2 by Monte-Carlo / Sobol' / LHS perturbation (eq 18)
* :mod:`~discus_jax.objectives` – F1, g1, F2 statistics, scalarizations, the sweet-spot rule
* :mod:`~discus_jax.optimize` – NSGA-II, ARGA, scalarized CMA-ES; checkpointed runs
* :mod:`~discus_jax.refine` – gradient refinement through the trajectory (optax)
* :mod:`~discus_jax.sensitivity` – per-variable gradient, error losses and variance shares
* :mod:`discus_jax.calibrate` – aerodynamic corrections identified from observed throws (:func:`calibrate`)
* :mod:`~discus_jax.implements` – the World Athletics discus classes
* :mod:`~discus_jax.cli` – the ``discus-jax`` command line
"""

from . import (
    calibrate,  # the package, callable as calibrate(...) (discus_jax.calibrate.api.calibrate)
    refine,
    sensitivity,
)
from .aero import (
    INTERPOLANTS,
    RBF,
    AeroModel,
    AeroTable,
    Blended,
    LinearAoA,
    NaturalSplineAoA,
    Seo2014,
    Shepard,
    default_model,
    load_table,
)
from .batch import init_distributed, make_batch_simulator, use_cpu_devices
from .flight import Flight, Trajectory
from .implements import IMPLEMENTS, implement
from .native import native_available
from .objectives import Robustness
from .optimize.config import AeroSpec, OptimizeConfig
from .optimize.runner import run_optimization
from .reference import reference_flight
from .refine import Distance, ExpectedLegal, RefineConfig, Robust
from .robustness import make_robust_evaluator
from .solvers import DEFAULT_SOLVER, BodyRK4, InertialLawsonRK4, solver_from_spec
from .step_rule import AUTO_STEP, StepRule, step_for
from .throw import DEFAULT_T_MAX, simulate
from .variables import (
    GA_HIGH,
    GA_LOW,
    MC_HALF_WIDTH,
    N_VARS,
    NAMES,
    SWEET_SPOT,
    VARIABLES,
    Conditions,
    InputError,
    as_dict,
    design,
    from_si,
    to_si,
    validate_design,
)

__version__ = "0.1.0"

__all__ = [
    "AeroModel",
    "AeroSpec",
    "AeroTable",
    "as_dict",
    "AUTO_STEP",
    "Blended",
    "BodyRK4",
    "calibrate",
    "Conditions",
    "default_model",
    "DEFAULT_SOLVER",
    "DEFAULT_T_MAX",
    "design",
    "Distance",
    "ExpectedLegal",
    "Flight",
    "from_si",
    "GA_HIGH",
    "GA_LOW",
    "implement",
    "IMPLEMENTS",
    "InertialLawsonRK4",
    "init_distributed",
    "InputError",
    "INTERPOLANTS",
    "LinearAoA",
    "load_table",
    "make_batch_simulator",
    "make_robust_evaluator",
    "MC_HALF_WIDTH",
    "N_VARS",
    "NAMES",
    "native_available",
    "NaturalSplineAoA",
    "OptimizeConfig",
    "RBF",
    "reference_flight",
    "refine",
    "RefineConfig",
    "Robust",
    "Robustness",
    "run_optimization",
    "sensitivity",
    "Seo2014",
    "Shepard",
    "simulate",
    "solver_from_spec",
    "step_for",
    "StepRule",
    "SWEET_SPOT",
    "to_si",
    "Trajectory",
    "use_cpu_devices",
    "validate_design",
    "VARIABLES",
]
