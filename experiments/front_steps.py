"""Per-generation cost and step sizes of an optimizer run folder.

    python experiments/front_steps.py RUN_DIR

Reads ``RUN_DIR/history.csv`` and ``RUN_DIR/pareto.csv`` (written by
``discus-jax optimize``) and prints the mean wall time per generation over the
run's tenths, and how many front members the per-throw step rule
(:func:`discus_jax.integrate.step_for`, default conditions and coefficient model)
gives each step. This is where ``benchmarks/README.md``'s figures on the paper-scale
30-generation run and the quick-preset front come from.
"""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from discus_jax import integrate, variables


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__)
        return 2
    run = Path(argv[0])
    hist = np.genfromtxt(run / "history.csv", delimiter=",", names=True)
    dt = np.diff(hist["wall_time_s"])  # generation g's wall time is dt[g - 1]
    gens = hist["generation"][1:].astype(int)
    print(f"{run}: {len(gens)} generations, {hist['wall_time_s'][-1]:.1f} s in all")
    for part in np.array_split(np.arange(len(gens)), min(len(gens), 10)):
        if part.size:
            print(f"  generations {gens[part[0]]:4d}-{gens[part[-1]]:4d}: {dt[part].mean():7.2f} s per generation")
    front = np.atleast_2d(np.genfromtxt(run / "pareto.csv", delimiter=",", skip_header=1))[:, : variables.N_VARS]
    h = np.asarray(jax.vmap(integrate.step_for)(jax.vmap(variables.to_si)(jnp.asarray(front))))
    counts = {f"{k * 1e3:g} ms": int(v) for k, v in zip(*np.unique(h, return_counts=True))}
    print(f"  front: {len(front)} members; steps of the default rule: {counts}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
