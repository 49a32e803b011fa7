"""The prepared GPU script runs (here on CPU, tiny sizes), so it works when a GPU is lent."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_gpu_script_smoke(tmp_path):
    out = tmp_path / "gpu.json"
    env = dict(os.environ)
    env.pop("XLA_FLAGS", None)
    r = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "gpu.py"), "--sizes", "40,80", "--chunks-per-device", "2",
         "--n-ref", "40", "--out", str(out)],
        env=env, capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    runs = res["runs"]
    assert {(x["variant"], x["batch"], x["set"]) for x in runs} == {
        (v, n, s) for v in ("inertial", "inertial-2.5ms") for n in (40, 80) for s in ("sweet", "ga")
    }
    assert all(x["traj_per_s"] > 0 for x in runs)
    errs = [x["worst_err_m"] for x in runs if x["worst_err_m"] is not None]
    assert errs and max(errs) < 0.01, errs  # the cached diffrax reference, <= 1 cm
    assert res["best_traj_per_s"] == max(x["traj_per_s"] for x in runs)
