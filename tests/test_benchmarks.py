"""The prepared GPU script runs (here on CPU, tiny sizes), so it works when a GPU is lent."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.benchmark

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow  # about a minute of compiling: run with -m slow
def test_gpu_script_smoke(tmp_path):
    out = tmp_path / "gpu.json"
    env = dict(os.environ)
    env.pop("XLA_FLAGS", None)
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "gpu.py"),
            "--sizes",
            "40",
            "--chunks-per-device",
            "2",
            "--n-ref",
            "40",
            "--out",
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    runs = res["runs"]
    assert {(x["variant"], x["batch"], x["set"]) for x in runs} == {
        (v, n, s) for v in ("inertial", "inertial-2.5ms") for n in (40,) for s in ("sweet", "ga")
    }
    assert all(x["traj_per_s"] > 0 for x in runs)
    errs = [x["worst_err_m"] for x in runs if x["worst_err_m"] is not None]
    assert errs and max(errs) < 0.01, errs  # the cached diffrax reference, <= 1 cm
    assert res["best_traj_per_s"] == max(x["traj_per_s"] for x in runs)


@pytest.mark.slow  # about a minute of compiling: run with -m slow
def test_scaling_script_smoke(tmp_path):
    out = tmp_path / "scaling.json"
    env = dict(os.environ)
    env.pop("XLA_FLAGS", None)
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "scaling.py"),
            "--quick",
            "--parts",
            "mc,floor",
            "--out",
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    assert set(res["mc"]) == {"sweet", "ga"} and res["mc_pop"] == 64
    for rows in res["mc"].values():
        assert set(rows) == {"2", "10"}
        for n, row in rows.items():
            assert row["trajectories"] == 64 * (1 + int(n)) and row["seconds"] > 0
            assert abs(row["traj_per_s"] * row["seconds"] - row["trajectories"]) < 1e-6 * row["trajectories"]
    fl = res["floor"]
    assert set(fl["core_ns_per_step"]) == {"full", "vacuum"} and fl["devices"] == 2
    assert fl["useful_steps"]["full"] > 50 and fl["useful_steps"]["vacuum"] > 50
    # cost per throw-step = devices x time / (throws x useful steps); the ceiling is the
    # throughput that cost allows at the full model's step count
    for k, ns in fl["core_ns_per_step"].items():
        assert abs(ns * 1e-9 * fl["traj_per_s"][k] * fl["useful_steps"][k] - 2) < 1e-6
        assert abs(fl["ceiling_traj_per_s"][k] * ns * 1e-9 * fl["useful_steps"]["full"] - 2) < 1e-6
    assert abs(fl["budget_ns_per_step_for_1e5"] * 1e-9 * 1e5 * fl["useful_steps"]["full"] - 2) < 1e-6
    bad = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "scaling.py"), "--parts", "flight"],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert bad.returncode == 2 and "valid parts are" in bad.stderr


def test_baselines_agree_with_the_reference():
    """The independent NumPy RK4 and SciPy solve_ivp implementations of the body model (the
    throughput baselines, same aerodynamic model as the package's default) land within 1 cm of
    the diffrax reference on sweet-spot and GA-box releases."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import baselines
    finally:
        sys.path.pop(0)
    out = baselines.validate(n=6, peer_tolerances=False)
    assert out["ok"], out
    assert out["numpy_max_err_m"] < 0.01 and out["scipy_max_err_m"] < 0.01
