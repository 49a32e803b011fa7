"""One process of the multi-host test (tests/test_multihost.py); not a test module itself.

    python tests/multihost_worker.py PROCESS_ID NUM_PROCESSES PORT OUT.npz

Starts JAX's distributed runtime on 127.0.0.1:PORT with 2 CPU devices per process,
runs the same batch as every other process through ``make_batch_simulator`` and
writes its (whole, gathered) result.
"""

import sys

import jax
import numpy as np

pid, nproc, port, out = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
jax.config.update("jax_platforms", "cpu")
jax.config.update("jax_num_cpu_devices", 2)
jax.config.update("jax_enable_x64", True)

from discus_jax.batch import make_batch_simulator  # noqa: E402
from discus_jax.sharding import init_distributed  # noqa: E402

init_distributed(coordinator_address=f"127.0.0.1:{port}", num_processes=nproc, process_id=pid)

from multihost_releases import releases  # noqa: E402

sim = make_batch_simulator(dtype=np.float64)
fl = sim(releases())
np.savez(
    out,
    distance=np.asarray(fl.distance),
    flight_time=np.asarray(fl.flight_time),
    process_count=jax.process_count(),
    global_devices=len(jax.devices()),
    local_devices=len(jax.local_devices()),
    mesh_devices=sim.n_devices,
)
jax.distributed.shutdown()
