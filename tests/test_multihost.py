"""Multi-host run on one machine: two processes joined by ``jax.distributed.initialize``.

Each process owns 2 CPU devices; the batch simulator's mesh spans all 4 global
devices, each process feeds its devices' rows and gathers the whole result. The
distances must equal a single-process run of the same batch.
"""

import json
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax.batch import XLA, make_batch_simulator

HERE = Path(__file__).resolve().parent
#: gloo's start-up message without digits and spaces (see test_two_process_sweep_cli).
_GLOO_MESSAGE = "[Gloo]Rankisconnectedtopeerranks.Expectednumberofconnectedpeerranksis:"
sys.path.insert(0, str(HERE))
from multihost_releases import releases  # noqa: E402

pytestmark = pytest.mark.multihost


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), str(HERE.parent), os.environ.get("PYTHONPATH", "")]))
    env.pop("XLA_FLAGS", None)  # each process sets its own device count
    return env


def _run_together(cmds, timeout=300):
    """Start one process per command at once (they wait for each other at the coordinator);
    return ``[(stdout, stderr)]`` after asserting that every one exited 0."""
    procs = [subprocess.Popen(c, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for c in cmds]
    res = []
    for p in procs:
        try:
            res.append(p.communicate(timeout=timeout))
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            pytest.fail(f"multi-host process timed out: {p.args}")
    for p, (_, err) in zip(procs, res):
        assert p.returncode == 0, err[-3000:]
    return res


def _cli(*args):
    return [sys.executable, "-m", "discus_jax.cli", *args]


def _hosts(port, i, n=2):
    return ["--coordinator", f"127.0.0.1:{port}", "--num-processes", str(n), "--process-id", str(i)]


def test_two_process_run_equals_single_process(tmp_path):
    port = _free_port()
    outs = [tmp_path / f"p{i}.npz" for i in range(2)]
    _run_together(
        [[sys.executable, str(HERE / "multihost_worker.py"), str(i), "2", str(port), str(outs[i])] for i in range(2)]
    )
    single = make_batch_simulator(dtype=jnp.float64, backend=XLA())(releases())
    want = np.asarray(single.distance)
    for out in outs:
        r = np.load(out)
        assert int(r["process_count"]) == 2 and int(r["global_devices"]) == 4 and int(r["local_devices"]) == 2
        assert int(r["mesh_devices"]) == 4
        np.testing.assert_allclose(r["distance"], want, rtol=0, atol=1e-9)
        np.testing.assert_allclose(r["flight_time"], np.asarray(single.flight_time), rtol=0, atol=1e-9)


def test_two_process_sweep_cli(tmp_path):
    """`discus-jax sweep --coordinator ...` in two processes: process 0 alone reports and writes."""
    port = _free_port()
    csvs = [tmp_path / f"s{i}.csv" for i in range(2)]
    res = _run_together(
        [
            _cli(
                "sweep",
                "--random",
                "30",
                "--seed",
                "5",
                "--json",
                "--out",
                str(csvs[i]),
                *_hosts(port, i),
            )
            for i in range(2)
        ]
    )

    def ours(text):
        # gloo's C++ side prints "[Gloo] Rank i is connected to ... peer ranks ..." to stdout at
        # start-up, one message per local device, and two of them can interleave mid-line, so a
        # line may hold any piece of one (e.g. a bare "3"): a line is gloo's if it names gloo or,
        # digits and spaces aside, is a piece of its message.
        def gloo(ln):
            return "[Gloo]" in ln or "peer ranks" in ln or re.sub(r"[\d\s]", "", ln) in _GLOO_MESSAGE

        return [ln for ln in text.splitlines() if ln.strip() and not gloo(ln)]

    lines = ours(res[0][0])
    assert len(lines) == 1, res[0][0]
    s = json.loads(lines[0])
    assert s["processes"] == 2 and s["devices"] == 4 and s["throws"] == 30
    assert ours(res[1][0]) == [] and not csvs[1].exists()
    rows = np.genfromtxt(csvs[0], delimiter=",", names=True)
    from discus_jax.sweep import random_designs

    want = np.asarray(make_batch_simulator(dtype=jnp.float32, backend=XLA())(random_designs(30, 5)).distance)
    np.testing.assert_allclose(rows["distance_m"], want, rtol=0, atol=1e-4)


def test_two_process_optimize_equals_single_process(tmp_path):
    """`discus-jax optimize` in two processes follows the single-process run (process 0 writes)."""
    args = ["optimize", "--pop", "16", "--generations", "2", "--mc-samples", "4", "--seed", "3", "--quiet"]
    port = _free_port()
    outs = [tmp_path / f"run{i}" for i in range(2)]
    _run_together([_cli(*args, "--out", str(outs[i]), *_hosts(port, i)) for i in range(2)])
    assert not outs[1].exists(), "only process 0 writes"
    dev = json.loads((outs[0] / "run.json").read_text())["device"]
    assert dev["processes"] == 2 and dev["count"] == 4
    single = tmp_path / "single"
    _run_together([_cli(*args, "--out", str(single))])
    a = np.genfromtxt(outs[0] / "pareto.csv", delimiter=",", skip_header=1)
    b = np.genfromtxt(single / "pareto.csv", delimiter=",", skip_header=1)
    assert a.shape == b.shape and a.shape[0] >= 1
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-4)
