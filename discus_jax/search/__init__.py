"""The searches for the front of distance against robustness (maths: docs/search.md).

One base, :class:`~discus_jax.search.base.Search` (jit, keys, generation count, survival),
and the algorithms on it, each a frozen dataclass of its settings:

* :class:`NSGA2` (:mod:`~discus_jax.search.nsga2`): tournament, SBX, polynomial mutation;
* :class:`ARGA` (:mod:`~discus_jax.search.arga`): the seed's adaptive-range GA;
* :class:`ScalarizedCMAES` (:mod:`~discus_jax.search.cmaes`): K Chebyshev-scalarized evosax
  CMA-ES instances with a non-dominated archive.

:mod:`~discus_jax.pareto` holds the Pareto utilities (domination, sorting, crowding,
hypervolume, knee point). :data:`ALGORITHMS` maps the command line's and ``run.json``'s
names to the classes.
"""

from .arga import ARGA
from .base import Population, Search, SearchState, survive
from .cmaes import ScalarizedCMAES
from .nsga2 import NSGA2

__all__ = ["ALGORITHMS", "ARGA", "NSGA2", "Population", "ScalarizedCMAES", "Search", "SearchState", "survive"]

#: Algorithm name (``OptimizeConfig.algorithm``, ``--algorithm``) -> class.
ALGORITHMS: dict[str, type[Search]] = {cls.name: cls for cls in (NSGA2, ARGA, ScalarizedCMAES)}
