"""Smoke tests of the figure scripts: each runs with ``--quick`` into a temporary folder; the
outputs must exist and hold sane numbers (finite values, the published anchors met, stall angles
in plausible ranges, a distance map with a real optimum)."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(script, out, *args):
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    env.pop("XLA_FLAGS", None)
    r = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / script), "--quick", "--out", str(out), *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def _png_ok(path):
    assert path.stat().st_size > 10_000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fig4_fig9_quick(tmp_path):
    out = tmp_path / "fig4"
    stdout = _run("fig4_fig9_coefficients.py", out, "--hysteresis")
    assert "seed" in stdout and "stall" in stdout
    for name in ("fig4_coefficients.png", "fig9_cl_geometries.png"):
        _png_ok(out / name)
    s = json.loads((out / "summary.json").read_text())
    ours = s["ours"]
    anchors = ours["anchor_reference_25deg"]
    for k, v in s["seed"]["anchor_fine_mesh"].items():
        assert abs(anchors[k] - v) < 0.01, (k, anchors[k], v)
    stall = ours["stall"]
    for name in ("minimum", "maximum", "sweet_spot", "reference"):
        for key in ("node_deg", "spline_deg"):
            assert 20.0 <= stall[name][key] <= 40.0, (name, key, stall[name][key])
        assert 0.7 < stall[name]["cl_max"] < 1.3
    # the sweet spot stalls later than the all-min and all-max discs (seed: 34 vs < 29 deg)
    for key in ("node_deg", "spline_deg"):
        assert stall["sweet_spot"][key] > max(stall["minimum"][key], stall["maximum"][key]) + 2.0
    assert 32.0 <= stall["sweet_spot"]["spline_deg"] <= 36.0
    h = ours["hysteresis"]
    assert h["cd_max_abs_difference"] < 1e-6  # no hysteresis in CD
    lo, hi = h["cl_cm_branches_differ_deg"]
    assert 24.0 <= lo <= 26.0 and 30.0 <= hi <= 45.0
    assert h["cl_at_30_rising_falling"][1] < h["cl_at_30_rising_falling"][0]
    with open(out / "coefficients.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["branch"] for r in rows} == {"rising", "falling"}
    vals = np.array([[float(r[c]) for c in ("cd", "cl", "cm")] for r in rows])
    assert np.isfinite(vals).all() and (vals[:, 0] > 0).all()


def test_fig6_quick(tmp_path):
    out = tmp_path / "fig6"
    stdout = _run("fig6_contour.py", out)
    assert "seed" in stdout and "F2" in stdout
    _png_ok(out / "fig6_contour.png")
    s = json.loads((out / "summary.json").read_text())
    o = s["ours"]
    assert s["vars"] == ["gamma", "pitch"]
    assert 60.0 < o["distance_table2_m"] < 90.0
    for k in ("f2_two_vars_m", "f2_all14_m", "f2_all14_converged_m", "grid_best_f2_all14_converged_m"):
        assert np.isfinite(o[k]) and 0.0 < o[k] < 10.0, (k, o[k])
    best = o["grid_best_in_sector"]
    assert best["distance_m"] >= o["distance_table2_m"] - 1e-3  # the grid holds Table 2's design... or better
    with open(out / "grid.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 15 * 15
    d = np.array([float(r["distance_m"]) for r in rows])
    assert np.isfinite(d).all() and d.max() - d.min() > 1.0  # a real map, not a constant
    with open(out / "mc_points.csv") as f:
        mc = list(csv.DictReader(f))
    assert {r["set"] for r in mc} == {"two_vars", "all_14"} and len(mc) == 2 * 20
    # the two-variable samples stay inside the MC box (± 5 deg) around Table 2's values
    g = np.array([float(r["gamma"]) for r in mc if r["set"] == "two_vars"])
    assert np.all(np.abs(g - 37.70) <= 5.0 + 1e-6)


def test_wind_quick(tmp_path):
    out = tmp_path / "wind"
    stdout = _run("wind.py", out)
    assert "head wind" in stdout
    _png_ok(out / "wind.png")
    s = json.loads((out / "summary.json").read_text())
    rows = s["rows"]
    assert {r["kind"] for r in rows} == {"head", "cross"} and len(rows) == 2 * 5
    calm = s["calm"]
    assert calm["speed_m_s"] == 0.0 and 60.0 < calm["distance_m"] < 90.0 and calm["in_sector"]
    for r in rows:
        assert np.isfinite(r["distance_m"]) and 0.0 < r["distance_m"] < 120.0
        assert 0.0 < r["f2_m"] < 20.0 and 0.0 <= r["foul_fraction"] <= 1.0
        assert 0.0 <= r["expected_legal_m"] <= 120.0
        if r["speed_m_s"] == 0.0:  # no wind: head and cross rows are the same throws
            assert r["distance_m"] == calm["distance_m"] and r["f2_m"] == calm["f2_m"]
        else:  # the wind changes the flight
            assert abs(r["distance_m"] - calm["distance_m"]) > 0.1
        if r["kind"] == "head":  # re-tuning the release angles never loses (the grid holds Table 2's angles)
            assert r["retuned_distance_m"] >= r["distance_m"] - 1e-3 or not r["in_sector"]
    with open(out / "wind.csv") as f:
        assert len(list(csv.DictReader(f))) == len(rows)


def test_table2_quick(tmp_path):
    out = tmp_path / "table2"
    stdout = _run("table2.py", out)
    assert "seed" in stdout and "0.72" in stdout and "0.48" in stdout
    _png_ok(out / "table2.png")
    s = json.loads((out / "table2.json").read_text())
    o = s["ours"]
    assert 60.0 < o["distance_m"] < 90.0 and o["landed"] and o["in_sector"] and o["g1_m"] > 0
    assert np.hypot(o["landing_x_m"], o["landing_y_m"]) == pytest.approx(o["distance_m"], rel=1e-4)
    assert 2.0 < o["flight_time_s"] < 6.0
    fr = o["fresh"]
    assert len(fr) == 2 and fr[0]["seed"] != fr[1]["seed"]
    for st in fr:
        assert st["n"] == 200
        assert 0.0 < st["f2_m"] < 10.0 and 0.0 < st["f2_se_m"] < st["f2_m"]
        assert 0.0 <= st["foul_fraction"] <= 1.0
        assert st["expected_legal_m"] <= st["mean_distance_m"] + 1e-6  # fouls score 0 m
        assert abs(st["mean_distance_m"] - o["distance_m"]) < 5.0
    # two independent keys agree within a few standard errors
    assert abs(o["f2_keys_difference_m"]) < 4.0 * o["f2_keys_difference_se_m"]


def test_coach_quick(tmp_path):
    from discus_jax.variables import GA_HIGH, GA_LOW, NAMES, SWEET_SPOT

    out = tmp_path / "coach"
    stdout = _run("coach.py", out)
    assert "seed" in stdout and "metres lost" in stdout
    _png_ok(out / "coach.png")
    s = json.loads((out / "coach.json").read_text())
    assert list(s["equipment"].values()) == pytest.approx(SWEET_SPOT[8:].tolist())
    assert s["scale"] == {"pop": 16, "generations": 3, "n": 4, "n_fresh": 64, "seed": 0}
    (r,) = s["rows"]
    assert r["speed_m_s"] == 26.0
    x = np.array([r["release"][nm] for nm in NAMES[:8]])
    assert np.all(x >= GA_LOW[:8] - 1e-4) and np.all(x <= GA_HIGH[:8] + 1e-4)
    fr = r["fresh"]
    # the same design and conditions: the fresh nominal distance is the search's F1 (or Table 2's)
    assert r["release_source"] in ("front", "table2")
    if r["release_source"] == "front":
        assert fr["distance_m"] == pytest.approx(-r["search_f1_m"], abs=1e-3)
    else:
        assert r["search_f1_m"] is None and fr["distance_m"] == pytest.approx(r["table2_release_distance_m"], abs=1e-6)
    assert 0.0 < fr["f2_m"] < 30.0 and 0.0 <= fr["foul_fraction"] <= 1.0
    assert 0.0 <= fr["expected_legal_m"] <= fr["mean_distance_m"] + 1e-6
    assert 60.0 < r["table2_release_distance_m"] < 90.0  # Table 2's release with Table 2's discus at 26 m/s
    t2 = r["table2_release_fresh"]
    assert t2["distance_m"] == pytest.approx(r["table2_release_distance_m"], abs=1e-6)
    assert 0.0 <= t2["expected_legal_m"] <= t2["mean_distance_m"] + 1e-6 and 0.0 <= t2["foul_fraction"] <= 1.0
    # the release is the front member of the best expected legal distance, re-estimated on fresh throws
    assert r["front_size"] >= 1 and 0.0 <= r["selection_expected_legal_m"] < 100.0
    kf = r["knee_sweet_spot"]["fresh"]
    assert 0.0 <= kf["expected_legal_m"] <= kf["mean_distance_m"] + 1e-6 and 0.0 <= kf["foul_fraction"] <= 1.0
    sens = dict(r["sensitivity"])
    total = sens.pop("_total")
    assert set(sens) == {"gamma", "pitch", "roll", "yaw", "chi", "p", "q", "r"}
    for nm, v in sens.items():  # from discus_jax.sensitivity: gradient, simulated ± half-width losses, shares
        assert np.isfinite([v["gradient_m_per_unit"], v["loss_plus_m"], v["loss_minus_m"]]).all()
        assert v["half_width"] == (5.0 if nm in ("gamma", "pitch", "roll", "yaw", "chi") else 0.1)
        assert v["loss_per_unit_m"] == pytest.approx(max(v["loss_plus_m"], v["loss_minus_m"]) / v["half_width"])
        assert 0.0 <= v["variance_share_first_order"] <= 1.0
    assert any(abs(v["gradient_m_per_unit"]) > 1e-3 for v in sens.values())  # the release matters
    assert total["distance_m"] == pytest.approx(fr["distance_m"], abs=0.05)  # float64 vs the float32 search
    assert sum(v["variance_share_first_order"] for v in sens.values()) + total["equipment_share_first_order"] == (
        pytest.approx(1.0)
    )
    assert total["sd_first_order_m"] > 0 and total["sd_sampled_m"] > 0
    with open(out / "coach.csv") as f:
        assert len(list(csv.DictReader(f))) == 1


def test_designer_quick(tmp_path):
    from discus_jax.variables import GA_HIGH, GA_LOW, NAMES, SWEET_SPOT

    out = tmp_path / "designer"
    stdout = _run("designer.py", out)
    assert "seed" in stdout and "sweep" in stdout
    _png_ok(out / "designer.png")
    s = json.loads((out / "designer.json").read_text())
    assert list(s["skill"].values()) == pytest.approx(SWEET_SPOT[:8].tolist())
    e = np.array([s["sweet_spot"]["equipment"][nm] for nm in NAMES[8:]])
    assert np.all(e >= GA_LOW[8:] - 1e-6) and np.all(e <= GA_HIGH[8:] + 1e-6)
    assert s["sweet_spot"]["fresh"]["distance_m"] == pytest.approx(-s["sweet_spot"]["search_f1_m"], abs=1e-3)
    assert 60.0 < s["table2_fresh"]["distance_m"] < 90.0 and 0.0 < s["table2_fresh"]["f2_m"] < 10.0
    fr = s["front"]
    assert fr["size"] >= 1 and fr["distance_range_m"][0] <= fr["distance_range_m"][1]
    for v in fr["per_variable"].values():
        assert -1e-6 <= v["normalized_min"] <= v["normalized_max"] <= 1.0 + 1e-6
    with open(out / "sweep.csv") as f:
        sw = list(csv.DictReader(f))
    assert len(sw) == 6 * 3 and {r["variable"] for r in sw} == set(NAMES[8:])
    d = np.array([float(r["distance_m"]) for r in sw])
    assert np.isfinite(d).all() and (d > 40).all()
    assert sorted(s["sweep_order"]) == sorted(NAMES[8:])
    assert max(v["range_m"] for v in s["sweep_distance_range"].values()) > 0.01  # the equipment matters somewhat


def test_algorithms_quick(tmp_path):
    out = tmp_path / "algorithms"
    stdout = _run("algorithms.py", out)
    assert "final fresh-sample hypervolume" in stdout
    _png_ok(out / "algorithms.png")
    s = json.loads((out / "summary.json").read_text())
    assert s["hv_reference_point"]["f1_m"] == 0.0 and s["hv_reference_point"]["f2_m"] == 5.0
    assert s["scale"]["quick"] and s["scale"]["seeds"] == [0, 1]
    algs = ("nsga2", "arga", "cmaes-scalarized")
    assert set(s["per_algorithm"]) == set(algs)
    with open(out / "algorithms.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["algorithm"], int(r["seed"])) for r in rows) == sorted((a, k) for a in algs for k in (0, 1))
    b = s["budget"]
    assert b["tolerance"] <= 0.05
    for r in rows:
        hv, hv_sel = float(r["hv_fresh"]), float(r["hv_selection"])
        assert np.isfinite([hv, hv_sel]).all() and hv > 0 and hv_sel > 0
        assert hv < 5.0 * 120.0  # below the box (distance < 120 m) x (F2 range 5 m)
        assert abs(int(r["trajectories"]) - b["target"]) <= b["tolerance"] * b["target"]
        assert 0.0 < float(r["min_f2_fresh_m"]) < 5.0 and 30.0 < float(r["best_distance_m"]) < 120.0
        assert int(r["front_size"]) >= 1
    assert s["hv_fresh_max_abs_difference_moocore"] < 1e-3  # the package's HV agrees with moocore
    st = s["per_algorithm"]["arga"]["hv_fresh"]
    assert st["min"] <= st["median"] <= st["max"]
    with open(out / "fronts.csv") as f:
        fr = list(csv.DictReader(f))
    assert len(fr) == sum(int(r["front_size"]) for r in rows)


def test_paper_seeds_quick(tmp_path):
    out = tmp_path / "paper_seeds"
    stdout = _run("paper_seeds.py", out, "--algorithms", "nsga2")  # ARGA takes the same path
    assert "fresh HV median" in stdout
    _png_ok(out / "paper_seeds.png")
    s = json.loads((out / "summary.json").read_text())
    assert s["scale"]["pop"] == 16 and s["hv_ref"] == [0.0, 5.0]
    with open(out / "paper_seeds.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["algorithm"], int(r["seed"])) for r in rows] == [("nsga2", 0), ("nsga2", 1)]
    for r in rows:
        hv, hv_s = float(r["hv_fresh"]), float(r["hv_search"])
        assert 0.0 < hv < 5.0 * 120.0 and 0.0 < hv_s < 5.0 * 120.0
        assert float(r["most_robust_m"]) <= float(r["sweet_m"]) <= float(r["longest_m"])
        assert 0.0 <= float(r["sweet_fouls"]) <= 1.0 and float(r["search_wall_s"]) > 0
        assert float(r["search_traj_per_s"]) * float(r["search_wall_s"]) > 16 * 5 * 3  # the generations' throws
        assert 0 <= int(float(r["front_tumbling"])) <= int(r["members"])
        assert (out / "runs" / f"nsga2_s{r['seed']}" / "pareto.csv").exists()
    st = s["per_algorithm"]["nsga2"]
    assert st["seeds"] == 2 and st["hv_fresh_range"][0] <= st["hv_fresh_median"] <= st["hv_fresh_range"][1]
    # a second call reads the finished runs instead of running them again
    again = _run("paper_seeds.py", out, "--algorithms", "nsga2")
    assert "running" not in again
    assert json.loads((out / "summary.json").read_text())["runs"] == s["runs"]


def _in_ga_box(design: dict):
    from discus_jax.variables import GA_HIGH, GA_LOW, NAMES

    x = np.array([design[nm] for nm in NAMES])
    return bool(np.all(x >= GA_LOW - 1e-4) and np.all(x <= GA_HIGH + 1e-4))


def test_headwind_quick(tmp_path):
    out = tmp_path / "headwind"
    stdout = _run("headwind.py", out)
    assert "head wind" in stdout and "Verdict" in stdout
    _png_ok(out / "headwind.png")
    s = json.loads((out / "summary.json").read_text())
    assert set(s["runs"]) == {"still_seed0", "head_seed0"}
    assert s["runs"]["head_seed0"]["wind"] == [-5.0, 0.0, 0.0] and s["runs"]["still_seed0"]["wind"] == [0.0] * 3
    for name, r in s["runs"].items():
        label = name.split("_")[0]
        assert (out / name / "pareto.csv").exists() and not (out / name / "checkpoint.npz").exists()
        sw = r["sweet_spot"]
        assert _in_ga_box(sw["design"])
        own = sw["in_both_winds"][label]
        other = sw["in_both_winds"]["head" if label == "still" else "still"]
        # the same design and conditions as the run's front: the nominal distance is the front's
        with open(out / name / "pareto.csv") as f:
            front = [float(row["distance_m"]) for row in csv.DictReader(f)]
        assert min(abs(own["distance_m"] - d) for d in front) < 1e-3
        assert abs(own["distance_m"] - other["distance_m"]) > 0.1  # the wind changes the flight
        for fr in (own, other):
            assert 0.0 < fr["f2_m"] < 30.0 and 0.0 <= fr["foul_fraction"] <= 1.0
            assert fr["expected_legal_m"] <= fr["mean_distance_m"] + 1e-3  # float32 mean
        b = r["best_expected_legal_on_front"]
        assert (
            b["expected_legal_m"]
            >= own["expected_legal_m"] - 6 * own["expected_legal_se_m"] - 6 * b["expected_legal_se_m"]
        )
        g = sw["angles_own_wind"]
        assert 0.0 < g["max_abs_aoa_deg"] < 90.0 and abs(g["release_aoa_deg"]) <= g["max_abs_aoa_deg"] + 1e-3
        assert 25.0 < g["stall_deg"] < 40.0
    assert s["verdict"] in (
        "a head wind helps (every seed)",
        "a head wind costs distance (every seed)",
        "mixed or within noise",
    )
    with open(out / "sweet_spots.csv") as f:
        assert len(list(csv.DictReader(f))) == 4


def test_hysteresis_front_quick(tmp_path):
    out = tmp_path / "hyst"
    stdout = _run("hysteresis_front.py", out)
    assert "hysteresis" in stdout
    _png_ok(out / "hysteresis_front.png")
    _png_ok(out / "hysteresis_members.png")
    s = json.loads((out / "summary.json").read_text())
    assert set(s["runs"]) == {"off", "on"} and set(s["fronts"]) == {"off_seed0", "on_seed0"}
    for m, r in s["runs"].items():
        sw = r["sweet_spot"]
        assert _in_ga_box(sw["design"])
        with open(out / f"{m}_seed0" / "pareto.csv") as f:
            front = [float(row["distance_m"]) for row in csv.DictReader(f)]
        # the sweet spot flown in its own run's model has the front's nominal distance
        assert min(abs(sw["in_both_models"][m]["distance_m"] - d) for d in front) < 1e-3
        for fr in sw["in_both_models"].values():
            assert 0.0 < fr["f2_m"] < 30.0 and fr["expected_legal_m"] <= fr["mean_distance_m"] + 1e-3
    with open(out / "members.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(fs["members"] for fs in s["fronts"].values())
    for row in rows:
        stalls = float(row["stalls"]) > 0.5
        assert stalls == (float(row["max_aoa_off_deg"]) > float(row["stall_deg"]))
        if not stalls and float(row["in_sector_off"]) > 0.5:
            # below its stall angle the flow never separates: hysteresis changes nothing
            assert abs(float(row["distance_change_m"])) < 1e-3, row
    for fs in s["fronts"].values():
        other = fs["max_abs_distance_change_not_stalling_m"]
        assert other is None or other < 1e-3


def test_f2_sampling_quick(tmp_path):
    out = tmp_path / "f2"
    _run("f2_sampling.py", out)
    _png_ok(out / "f2_sampling.png")
    res = json.loads((out / "f2_sampling.json").read_text())
    assert {(r["sampler"], r["n"]) for r in res["results"]} == {
        (s, n) for s in ("mc", "sobol", "lhs") for n in (16, 64)
    }
    m = res["samples_to_match"]
    mc64 = next(r for r in res["results"] if r["sampler"] == "mc" and r["n"] == 64)
    assert m["target_sd_m"] == mc64["sd_f2_m"] and m["reference"] == "mc at n = 64"
    assert set(m["samplers"]) == {"mc", "sobol", "lhs"}
    for v in m["samplers"].values():
        assert len(v["ladder"]) == 2
        if v["slope_log_sd_per_log_n"] < 0:
            assert np.isfinite(v["n_to_match_fit"]) and v["n_to_match_fit"] > 0
    assert "Samples to match" in (out / "f2_sampling.md").read_text()


def test_f2_estimators_quick(tmp_path):
    out = tmp_path / "est"
    _run("f2_estimators.py", out)
    res = json.loads((out / "summary.json").read_text())
    est = res["estimators"]
    assert set(est) == {"mc", "lhs", "sobol", "antithetic", "cv (mc)", "cv (lhs)", "cv2 (mc)"}
    ref = res["reference"]["f2_m"]
    for name, r in est.items():
        assert abs(r["mean_m"] - ref) < 0.25 * ref, name  # every estimator is unbiased
        assert 0 < r["sd_m"] < ref and r["trajectories"] >= res["n"] + 1
    assert est["mc"]["efficiency_vs_mc"] == 1.0 and res["gradient_in_forward_throws"] > 0
    assert 0.5 < res["limit"]["r2_distance"] <= 1 and 0 < res["limit"]["var_ratio"] < 1
    assert "The limit of control variates" in (out / "summary.md").read_text()


def test_refine_runs_quick(tmp_path):
    """The refine results table's script: a refinement by the command line, its row and table."""
    out = tmp_path / "ref"
    _run("refine_runs.py", out, "--backends", "auto")
    s = json.loads((out / "summary.json").read_text())
    (row,) = s["runs"]
    assert (row["start"], row["objective"]) == ("table2", "expected-legal")
    r = row["auto"]
    assert r["backend"] == "native" and r["trajectories"]["refine"] == 3 * (1 + 4)
    assert r["wall_s"] > r["refine_wall_s"] > 0 and np.isfinite(r["end"]["expected_legal_m"]["value"])
    assert (out / "table2_expected-legal.json").exists()
    _png_ok(out / "table2_expected-legal.png")
    table = (out / "summary.md").read_text()
    assert "Table 2 design (start)" in table and "→ expected legal" in table
