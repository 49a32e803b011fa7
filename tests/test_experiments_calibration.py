"""The calibration studies (experiments/calibration_synthetic.py, calibration_discgolf.py): their
tables are what the stored results give (``--tables``), and (``-m slow``, minutes each) their
``--quick`` smoke runs write a summary, its table and the figure."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "experiments" / "results" / "calibration"
STUDIES = [
    ("calibration_synthetic.py", "synthetic"),
    ("calibration_discgolf.py", "discgolf"),
    ("calibration_discgolf.py", "discgolf_nuisance"),
]


def _run(script, *args, timeout=120):
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    env.pop("XLA_FLAGS", None)
    r = subprocess.run([sys.executable, str(ROOT / "experiments" / script), *map(str, args)], env=env,
                       capture_output=True, text=True, timeout=timeout)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


@pytest.mark.parametrize("script, folder", STUDIES)
def test_tables_are_the_stored_results(tmp_path, script, folder):
    shutil.copy(RESULTS / folder / "summary.json", tmp_path / "summary.json")
    _run(script, "--tables", "--out", tmp_path)
    assert (tmp_path / "summary.md").read_text() == (RESULTS / folder / "summary.md").read_text()


def test_synthetic_study_meets_the_issue_targets():
    """The stored synthetic study: held-out median landing error <= 0.25 m and <= 1/4 of the uncalibrated."""
    s = json.loads((RESULTS / "synthetic" / "summary.json").read_text())
    assert s["throws"] == {"calibrating": 30, "held_out": 10, "track_hz": 10, "noise_m": 0.05}
    land = s["held_out_landing_m"]
    assert land["calibrated_median"] <= 0.25 and land["calibrated_median"] <= 0.25 * land["uncalibrated_median"]


@pytest.mark.slow
def test_synthetic_quick(tmp_path):
    _run("calibration_synthetic.py", "--quick", "--out", tmp_path, timeout=900)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["throws"]["calibrating"] == 4 and s["fit"]["steps"] <= 3
    assert s["held_out_landing_m"]["calibrated_median"] < s["held_out_landing_m"]["uncalibrated_median"]
    assert "held-out median landing error" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "coefficients.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_discgolf_quick(tmp_path):
    _run("calibration_discgolf.py", "--quick", "--out", tmp_path, timeout=900)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert set(s["per_throw"]) == {"throw1", "throw6", "throw15"}
    for v in s["per_throw"].values():
        assert 0 < v["uncalibrated"]["landing_error_m"] < 50 and 0 < v["shotshaper_reconstructed"]["track_rms_m"] < 20
    assert "**median**" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "discgolf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
