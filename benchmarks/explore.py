"""The compute behind one answer of ``discus-jax explore``, by part (no browser, no HTTP).

For ``--n`` release angles from 32 to 44 deg (Table 2's design otherwise, or a run's member): the
``while`` flight that picks the recording length, the recorded flight at each
``t_max`` of :data:`discus_jax.explore.engine.RECORD_T_MAX` and at the default, the
whole :meth:`Engine.throw` and :meth:`Engine.robustness` (1,000 fresh throws through
the evaluator and again through the batch simulator). Prints median and 95th
percentile [ms] with the machine and its load average; the page's end-to-end times
are the browser test's (``pytest -s tests/test_explore_browser.py``).

    python benchmarks/explore.py --n 30
    python benchmarks/explore.py --run tests/data/explore_run --member 0
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import jax

jax.config.update("jax_num_cpu_devices", os.cpu_count() or 1)
jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import discus_jax as dj  # noqa: E402
from discus_jax.explore.engine import Engine  # noqa: E402


def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def timed(fn, xs) -> np.ndarray:
    out = []
    for x in xs:
        t = time.perf_counter()
        jax.block_until_ready(fn(x))
        out.append((time.perf_counter() - t) * 1e3)
    return np.asarray(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=30, help="release angles (default 30)")
    p.add_argument("--run", default=None, help="a run folder: start from its member --member instead of Table 2")
    p.add_argument("--member", type=int, default=0, help="row of the run's pareto.csv (default 0)")
    args = p.parse_args()
    eng, cond = Engine(), dj.Conditions()
    base = dj.design()
    if args.run:
        from discus_jax.explore.runfolder import load_run

        base = load_run(args.run).designs[args.member]
    xs = [np.where(np.arange(14) == 0, g, base) for g in np.linspace(32.0, 44.0, args.n)]
    xj = [jnp.asarray(x, jnp.float64) for x in xs]
    t0 = time.perf_counter()
    eng.warm(sensitivity=False)
    print(f"warm-up (without the sensitivity): {time.perf_counter() - t0:.1f} s")
    flights = [eng._fly(x, cond) for x in xj]
    ft = np.array([float(f.flight_time) for f in flights])
    rows = [("while flight (picks the recording)", timed(lambda x: eng._fly(x, cond), xj))]
    for t in eng._rec:
        rows.append((f"recorded flight, t_max {t or 'default'} s", timed(lambda x, t=t: eng._rec[t](x, cond), xj)))
    rows.append(("Engine.throw (answer of POST /api/throw)", timed(lambda x: eng.throw(x, cond), xs)))
    rows.append(("Engine.robustness (POST /api/robustness)", timed(lambda x: eng.robustness(x, cond), xs)))
    load = os.getloadavg()
    print(f"{cpu_model()}, {os.cpu_count()} cores; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(
        f"{args.n} designs ({'member ' + str(args.member) + ' of ' + args.run if args.run else 'Table 2'}, gamma 32-44 deg), flight times {ft.min():.2f}-{ft.max():.2f} s"
    )
    print(f"{'part':45s} {'median':>9s} {'95th pct':>9s}")
    for name, ms in rows:
        print(f"{name:45s} {np.median(ms):7.1f} ms {np.percentile(ms, 95):7.1f} ms")


if __name__ == "__main__":
    main()
