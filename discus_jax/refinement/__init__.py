"""Gradient refinement of a design, or of a whole front, through the trajectory (optax).

* :mod:`~discus_jax.refinement.box`: the GA box and the free coordinates' latent;
* :mod:`~discus_jax.refinement.objectives`: the sample-average objectives (:class:`Distance`,
  :class:`ExpectedLegal`, :class:`Robust`, :class:`Chebyshev`);
* :mod:`~discus_jax.refinement.loop`: :func:`refine` (one design) and :func:`polish_front` (its
  step vmapped over a front's members), optimizers :class:`Adam` and :class:`LBFGS`;
* :mod:`~discus_jax.refinement.evaluation`: the out-of-sample estimates, on the one evaluation
  path of :mod:`discus_jax.robustness` with paired bootstrap errors.
"""

from .box import EDGE, GA_BOX, Box, Free, fixed_mask, from_latent, to_latent
from .evaluation import Estimate, FreshEvaluation, FrontEvaluation, fresh_evaluation, fresh_front_evaluation
from .loop import (
    LBFGS,
    Adam,
    PolishResult,
    RefineConfig,
    RefineHistory,
    RefineResult,
    polish_front,
    refine,
    refine_keys,
    saa_perturbations,
)
from .objectives import (
    Chebyshev,
    Distance,
    ExpectedLegal,
    Objective,
    Robust,
    chebyshev_weight,
    make_saa_objective,
    saa_throws,
)

__all__ = [
    "EDGE",
    "GA_BOX",
    "LBFGS",
    "Adam",
    "Box",
    "Chebyshev",
    "Distance",
    "Estimate",
    "ExpectedLegal",
    "Free",
    "FreshEvaluation",
    "FrontEvaluation",
    "Objective",
    "PolishResult",
    "RefineConfig",
    "RefineHistory",
    "RefineResult",
    "Robust",
    "chebyshev_weight",
    "fixed_mask",
    "fresh_evaluation",
    "fresh_front_evaluation",
    "from_latent",
    "make_saa_objective",
    "polish_front",
    "refine",
    "refine_keys",
    "saa_perturbations",
    "saa_throws",
    "to_latent",
]
