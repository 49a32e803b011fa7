"""Multi-host run on one machine: two processes joined by ``jax.distributed.initialize``.

Each process owns 2 CPU devices; the batch simulator's mesh spans all 4 global
devices, each process feeds its devices' rows and gathers the whole result. The
distances must equal a single-process run of the same batch.
"""

import os
import socket
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax.batch import make_batch_simulator

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from multihost_releases import releases  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_process_run_equals_single_process(tmp_path):
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), str(HERE.parent), os.environ.get("PYTHONPATH", "")]))
    env.pop("XLA_FLAGS", None)
    outs = [tmp_path / f"p{i}.npz" for i in range(2)]
    procs = [
        subprocess.Popen([sys.executable, str(HERE / "multihost_worker.py"), str(i), "2", str(port), str(outs[i])],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for i in range(2)
    ]
    logs = []
    for p in procs:
        try:
            logs.append(p.communicate(timeout=240)[0])
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            pytest.fail("multi-host worker timed out")
    for p, log in zip(procs, logs):
        assert p.returncode == 0, log[-3000:]
    single = make_batch_simulator(dtype=jnp.float64)(releases())
    want = np.asarray(single.distance)
    for out in outs:
        r = np.load(out)
        assert int(r["process_count"]) == 2 and int(r["global_devices"]) == 4 and int(r["local_devices"]) == 2
        assert int(r["mesh_devices"]) == 4
        np.testing.assert_allclose(r["distance"], want, rtol=0, atol=1e-9)
        np.testing.assert_allclose(r["flight_time"], np.asarray(single.flight_time), rtol=0, atol=1e-9)
