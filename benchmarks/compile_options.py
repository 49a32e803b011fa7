"""XLA:CPU compile options on the batch path: time and distances against XLA's defaults.

The same sharded batch function (default solver and model, float32, 2 CPU devices) compiled
with XLA's defaults and with each option set, timed in interleaved calls (best of 5), on the
sweet-spot set (8,192 releases) and the GA box (2,048). Prints the time ratio and the largest
distance difference against the defaults. ``discus_jax.sharding.XLA_CPU_OPTIONS`` is the set the
package uses; fast math is measured to show why it is not.

Usage::

    python benchmarks/compile_options.py [--sweet 8192] [--ga 2048] [--reps 5]
"""

import argparse
import time

from discus_jax.sharding import use_cpu_devices

use_cpu_devices(2)

import baselines as B  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from discus_jax import sharding as bt  # noqa: E402
from discus_jax.throw import default_aero  # noqa: E402
from discus_jax.variables import Conditions  # noqa: E402

OPTION_SETS = {
    "vector width 512 (the package's)": dict(bt.XLA_CPU_OPTIONS),
    "fast math + vector width 512": {"xla_cpu_enable_fast_math": True, "xla_cpu_prefer_vector_width": 512},
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sweet", type=int, default=8192, help="sweet-spot MC releases (default 8192)")
    ap.add_argument("--ga", type=int, default=2048, help="GA-box releases (default 2048)")
    ap.add_argument("--reps", type=int, default=5, help="interleaved timed calls, best of (default 5)")
    a = ap.parse_args(argv)
    sets = {"sweet": B.sweet_spot_releases(a.sweet, seed=0), "ga": B.ga_box_releases(a.ga, seed=1)}
    mesh = bt.batch_mesh()

    def f(x):
        return bt.sharded_simulate(x, Conditions(), default_aero(), mesh=mesh).distance

    for name, X in sets.items():
        x = jnp.asarray(X, jnp.float32)
        base = jax.jit(f).lower(x).compile()
        d0 = np.asarray(base(x))
        for label, opts in OPTION_SETS.items():
            c = jax.jit(f).lower(x).compile(compiler_options=opts)
            d1 = np.asarray(c(x))
            ts = {0: [], 1: []}
            for _ in range(a.reps):
                for k, g in ((0, base), (1, c)):
                    t = time.perf_counter()
                    jax.block_until_ready(g(x))
                    ts[k].append(time.perf_counter() - t)
            print(
                f"{name:5s} {label:34s} default {min(ts[0]):.3f} s  with {min(ts[1]):.3f} s  "
                f"ratio {min(ts[1]) / min(ts[0]):.3f}  max |distance diff| {np.nanmax(np.abs(d0 - d1)) * 1e3:.3g} mm",
                flush=True,
            )


if __name__ == "__main__":
    main()
