"""The package's defaults, in one place: the library and the command line both read them.

Numbers and precisions only (this module imports nothing of the package). The default
*objects* live beside their classes and are built from these values:
:data:`discus_jax.solvers.DEFAULT_SOLVER` (``InertialLawsonRK4`` with the per-throw step of
:mod:`discus_jax.step_rule`), :data:`discus_jax.aero.DEFAULT_INTERPOLANT` (``RBF()``),
:class:`discus_jax.batch.Auto` (the native CPU kernel where it builds and supports the
model, else XLA), :class:`discus_jax.robustness.MonteCarlo` (the seed's sampler) and
:class:`discus_jax.robustness.DeltaMethod` (standard errors).

Precision: a single throw (:func:`discus_jax.simulate`) runs in the dtype of its design;
the batch paths default to :data:`BATCH_DTYPE`. The command line enables float64 and runs
each command in :data:`COMMAND_PRECISION` (its ``--help`` says which).
"""

from __future__ import annotations

__all__ = [
    "BATCH_DTYPE",
    "CHUNK",
    "COMMAND_PRECISION",
    "FINAL_SAMPLES",
    "FRESH_SAMPLES",
    "MAX_STEPS",
    "MC_SAMPLES",
    "OAT_SAMPLES",
    "REFINE_DT",
    "REFINE_MC_SAMPLES",
    "REFINE_STEPS",
    "REFINE_T_MAX",
    "ROBUSTNESS_SAMPLES",
    "SEARCH_SAMPLER",
    "SEARCH_SAMPLES",
    "SECTOR_TAU",
    "T_MAX",
]

#: Flight-time bound of a throw [s]; a throw not landed by then counts as not landed.
T_MAX = 12.0
#: Batch precision of :func:`~discus_jax.batch.make_batch_simulator` and the robust evaluator
#: (the optimizer's, 17.9 M throws in the seed's study); a name NumPy and JAX both read.
BATCH_DTYPE = "float32"
#: The most steps a throw may take (``t_max`` over the smallest step): a step below ``t_max / MAX_STEPS``
#: (6 µs for 12 s) is refused; it resolves nothing a 0.3 ms step does not and would run for minutes.
MAX_STEPS = 2_000_000
#: Throws per vmapped chunk on one XLA device (fits the CPU caches; larger on GPUs).
CHUNK = 256

#: n of eq (18) in the seed's search (section 4.4, plain Monte Carlo): the robust evaluator's default.
MC_SAMPLES = 50
#: Eq (18)'s estimator during a search (``discus-jax optimize`` and its presets): scrambled Sobol'
#: points, n = 24, half the seed's trajectories for the same fresh hypervolume of the front
#: (``experiments/objectives.py``); ``--sampler mc --mc-samples 50`` is the seed's.
SEARCH_SAMPLER = "sobol"
SEARCH_SAMPLES = 24
#: Fresh perturbations per member when a search's final front is re-estimated.
FINAL_SAMPLES = 1000
#: Perturbed throws of ``discus-jax robustness``.
ROBUSTNESS_SAMPLES = 1000
#: Fresh perturbed throws behind an out-of-sample estimate (refine, sensitivity's total variance).
FRESH_SAMPLES = 2000
#: Throws per variable perturbed alone (sensitivity).
OAT_SAMPLES = 200

#: Gradient refinement: optimizer steps, SAA sample size, fixed step [s], flight-time bound [s]
#: (shorter than :data:`T_MAX`: the refined throws land in 3-5 s) and the smoothing width of
#: the sector indicator [m].
REFINE_STEPS = 100
REFINE_MC_SAMPLES = 64
REFINE_DT = 0.01
REFINE_T_MAX = 8.0
SECTOR_TAU = 0.25

#: The precision each command runs in (``--help`` of each states it). Single throws, tables
#: and statistics in float64; the searches and large sweeps in float32 (their sampling error
#: is far above float32 rounding; ``sweep --float64`` for double).
COMMAND_PRECISION = {
    "simulate": "float64",
    "aero": "float64",
    "robustness": "float64",
    "sensitivity": "float64",
    "refine": "float64",
    "sweep": "float32",
    "optimize": "float32",
}
