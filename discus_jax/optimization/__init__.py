"""Robust multi-objective optimization runs (seed section 4): configuration, the generation loop,
checkpoints and output files.

* :func:`~discus_jax.optimization.runner.optimize` — one search in memory, returning its
  :class:`~discus_jax.optimization.runner.Front` (re-estimated on fresh samples);
* :func:`~discus_jax.optimization.runner.run_optimization` — the same into a run folder,
  checkpointed and resumable (``run.json``, ``pareto.csv``, ``history.csv``,
  ``sweet_spot.json``, ``pareto.png``);
* :class:`~discus_jax.optimization.config.OptimizeConfig` — everything that defines a run.

The searches themselves are :mod:`discus_jax.search`.
"""

from .config import PRESETS, AeroSpec, OptimizeConfig
from .runner import Front, Optimizer, optimize, run_optimization

__all__ = ["PRESETS", "AeroSpec", "Front", "OptimizeConfig", "Optimizer", "optimize", "run_optimization"]
