"""discus-jax: discus flight simulation and robust multi-objective optimization in JAX.

Implements (and extends) Seo & Takaoka (2014), "Concurrent Optimization of Flight
Distance and Robustness of Equipment and Skills in Discus Throwing".

Flat public API (every name in ``docs/api.md``), re-exported from focused modules, data
flowing one way from a release to a front:

* :mod:`~discus_jax.defaults` – the package's defaults, read by the library and the command line
* :mod:`~discus_jax.variables` – the 14 design variables (Table 1) and fixed conditions
* :mod:`~discus_jax.rotations` – Euler angles, quaternions, DCM (eqs 1-4, 11-15)
* :mod:`~discus_jax.vec3` – 3-vectors as separate scalars (the batch kernel's form)
* :mod:`~discus_jax.aero` – coefficient tables and interpolation (eq 16), forces
* :mod:`~discus_jax.dynamics` – equations of motion (eqs 5-15)
* :mod:`~discus_jax.step_rule` – the per-throw step chosen at release
* :mod:`~discus_jax.solvers` – solver objects: ``BodyRK4``, ``InertialLawsonRK4`` (default)
* :mod:`~discus_jax.contact` – ground contact inside a step (cubic Hermite)
* :mod:`~discus_jax.flight` – outputs of a throw (eqs 17, 19-20)
* :mod:`~discus_jax.throw` – one throw: ``simulate`` with a loop object (``Scan``, ``While``)
* :mod:`~discus_jax.reference` – adaptive diffrax reference solution
* :mod:`~discus_jax.batch` – many throws: ``make_batch_simulator`` and the backends ``XLA``,
  ``Native``, ``Auto`` (:mod:`~discus_jax.sharding`: XLA's multi-device drivers;
  :mod:`~discus_jax.native`: the C kernel)
* :mod:`~discus_jax.robustness` – perturb, fly, take statistics: F2 (eq 18) and its companions
* :mod:`~discus_jax.objectives` – F1, g1, eq 18's formula, scalarizations, the sweet-spot rule
* :mod:`~discus_jax.search` – the searches (NSGA-II, ARGA, scalarized CMA-ES) on one base
* :mod:`~discus_jax.optimization` – runs: ``optimize`` (in memory), ``run_optimization`` (a folder)
* :mod:`~discus_jax.refinement` – gradient refinement through the trajectory (optax)
* :mod:`~discus_jax.sensitivities` – per-variable gradient, error losses and variance shares
* :mod:`~discus_jax.calibration` – aerodynamic corrections identified from observed throws (``calibrate``)
* :mod:`~discus_jax.implements` – the World Athletics discus classes
* :mod:`~discus_jax.cli` – the ``discus-jax`` command line
"""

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
from .batch import XLA, Auto, Backend, BatchSimulator, Native, make_batch_simulator
from .calibration import calibrate
from .flight import Flight, Trajectory
from .implements import IMPLEMENTS, implement
from .native import native_available
from .objectives import sweet_spot_index
from .optimization import AeroSpec, Front, OptimizeConfig, optimize, run_optimization
from .reference import reference_flight
from .refinement import (
    LBFGS,
    Adam,
    Chebyshev,
    Distance,
    ExpectedLegal,
    RefineConfig,
    Robust,
    polish_front,
    refine,
)
from .robustness import (
    Bootstrap,
    DeltaMethod,
    LatinHypercube,
    MonteCarlo,
    Robustness,
    SobolShift,
    evaluate,
    make_robust_evaluator,
)
from .search import ARGA, NSGA2, ScalarizedCMAES
from .sensitivities import Sensitivity, sensitivity
from .sharding import init_distributed, use_cpu_devices
from .solvers import DEFAULT_SOLVER, BodyRK4, InertialLawsonRK4, solver_from_spec
from .step_rule import AUTO_STEP, StepRule, step_for
from .throw import DEFAULT_T_MAX, Scan, While, simulate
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
    "Adam",
    "AeroModel",
    "AeroSpec",
    "AeroTable",
    "ARGA",
    "as_dict",
    "Auto",
    "AUTO_STEP",
    "Backend",
    "BatchSimulator",
    "Blended",
    "BodyRK4",
    "Bootstrap",
    "calibrate",
    "Chebyshev",
    "Conditions",
    "default_model",
    "DEFAULT_SOLVER",
    "DEFAULT_T_MAX",
    "DeltaMethod",
    "design",
    "Distance",
    "evaluate",
    "ExpectedLegal",
    "Flight",
    "from_si",
    "Front",
    "GA_HIGH",
    "GA_LOW",
    "implement",
    "IMPLEMENTS",
    "InertialLawsonRK4",
    "init_distributed",
    "InputError",
    "INTERPOLANTS",
    "LatinHypercube",
    "LBFGS",
    "LinearAoA",
    "load_table",
    "make_batch_simulator",
    "make_robust_evaluator",
    "MC_HALF_WIDTH",
    "MonteCarlo",
    "N_VARS",
    "NAMES",
    "Native",
    "native_available",
    "NaturalSplineAoA",
    "NSGA2",
    "optimize",
    "OptimizeConfig",
    "polish_front",
    "RBF",
    "reference_flight",
    "refine",
    "RefineConfig",
    "Robust",
    "Robustness",
    "run_optimization",
    "ScalarizedCMAES",
    "Scan",
    "sensitivity",
    "Sensitivity",
    "Seo2014",
    "Shepard",
    "simulate",
    "SobolShift",
    "solver_from_spec",
    "step_for",
    "StepRule",
    "SWEET_SPOT",
    "sweet_spot_index",
    "to_si",
    "Trajectory",
    "use_cpu_devices",
    "validate_design",
    "VARIABLES",
    "While",
    "XLA",
]
