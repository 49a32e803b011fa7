"""The releases shared by tests/test_multihost.py and tests/multihost_worker.py."""

import numpy as np

from discus_jax import variables


def releases(n: int = 37) -> np.ndarray:
    """``n`` GA-box releases (an odd count, so the batch needs padding over the devices)."""
    rng = np.random.default_rng(424242)
    return rng.uniform(variables.GA_LOW, variables.GA_HIGH, size=(n, variables.N_VARS))
