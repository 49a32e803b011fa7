"""Multi-host run on one machine: two processes joined by ``jax.distributed.initialize``.

Each process owns 2 CPU devices; the batch simulator's mesh spans all 4 global
devices, each process feeds its devices' rows and gathers the whole result. The
distances must equal a single-process run of the same batch.
"""

import json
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


def test_two_process_sweep_cli(tmp_path):
    """`discus-jax sweep --coordinator ...` in two processes: process 0 alone reports and writes."""
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE.parent), os.environ.get("PYTHONPATH", "")]))
    env.pop("XLA_FLAGS", None)
    csvs = [tmp_path / f"s{i}.csv" for i in range(2)]
    procs = [
        subprocess.Popen([sys.executable, "-m", "discus_jax.cli", "sweep", "--random", "30", "--seed", "5", "--json",
                          "--no-repeat", "--out", str(csvs[i]), "--coordinator", f"127.0.0.1:{port}",
                          "--num-processes", "2", "--process-id", str(i)],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for i in range(2)
    ]
    res = []
    for p in procs:
        try:
            res.append(p.communicate(timeout=240))
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            pytest.fail("multi-host sweep timed out")
    for p, (out, err) in zip(procs, res):
        assert p.returncode == 0, err[-3000:]
    def ours(text):  # gloo's C++ side prints "[Gloo] Rank i is connected..." to stdout
        return [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("[Gloo]")]

    lines = ours(res[0][0])
    assert len(lines) == 1, res[0][0]
    s = json.loads(lines[0])
    assert s["processes"] == 2 and s["devices"] == 4 and s["throws"] == 30
    assert ours(res[1][0]) == [] and not csvs[1].exists()
    rows = np.genfromtxt(csvs[0], delimiter=",", names=True)
    from discus_jax.sweep import random_designs

    want = np.asarray(make_batch_simulator(dtype=jnp.float32)(random_designs(30, 5)).distance)
    np.testing.assert_allclose(rows["distance_m"], want, rtol=0, atol=1e-4)


def test_two_process_optimize_equals_single_process(tmp_path):
    """`discus-jax optimize` in two processes follows the single-process run (process 0 writes)."""
    args = ["optimize", "--pop", "16", "--generations", "2", "--mc-samples", "4", "--seed", "3", "--quiet"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE.parent), os.environ.get("PYTHONPATH", "")]))
    env.pop("XLA_FLAGS", None)
    port = _free_port()
    outs = [tmp_path / f"run{i}" for i in range(2)]
    procs = [
        subprocess.Popen([sys.executable, "-m", "discus_jax.cli", *args, "--out", str(outs[i]),
                          "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2", "--process-id", str(i)],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for i in range(2)
    ]
    res = []
    for p in procs:
        try:
            res.append(p.communicate(timeout=300))
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            pytest.fail("multi-host optimize timed out")
    for p, (out, err) in zip(procs, res):
        assert p.returncode == 0, err[-3000:]
    assert not outs[1].exists(), "only process 0 writes"
    dev = json.loads((outs[0] / "run.json").read_text())["device"]
    assert dev["processes"] == 2 and dev["count"] == 4
    single = tmp_path / "single"
    r = subprocess.run([sys.executable, "-m", "discus_jax.cli", *args, "--out", str(single)], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    a = np.genfromtxt(outs[0] / "pareto.csv", delimiter=",", skip_header=1)
    b = np.genfromtxt(single / "pareto.csv", delimiter=",", skip_header=1)
    assert a.shape == b.shape and a.shape[0] >= 1
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-4)
