"""Tests for `discus_jax.optimization.runner` and the ``optimize`` / ``robustness`` commands.

Tiny runs (pop 8, a few generations, n = 3, final re-evaluation n = 6). In this process the robust
evaluator of one configuration is built once and shared between runs
(``shared_evaluators``): a pure function, so this only saves compilations. The
command-line runs are subprocesses with a persistent compilation cache in a
temporary folder, so that only the first of them compiles.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import cli, pareto
from discus_jax.objectives import HV_REF
from discus_jax.optimization import checkpoint, outputs, runner
from discus_jax.optimization.config import AeroSpec
from discus_jax.optimization.runner import HISTORY_COLUMNS, OptimizeConfig, Optimizer, optimize, run_optimization
from discus_jax.robustness import Throws, robustness_stats
from discus_jax.variables import GA_HIGH, GA_LOW, NAMES, Conditions

TINY = dict(pop=8, generations=4, mc_samples=3, checkpoint_every=1, seed=1, final_samples=6)
VAR_COLUMNS = [
    "gamma_deg",
    "chi_deg",
    "yaw_deg",
    "pitch_deg",
    "roll_deg",
    "p_revpers",
    "q_revpers",
    "r_revpers",
    "i_t_kgm2",
    "mass_kg",
    "d_fca_mm",
    "r_mr_mm",
    "thk_mm",
    "w_mm",
]
OUT_COLUMNS = [
    "distance_m",
    "f2_m",
    "f2_se_m",
    "mean_distance_m",
    "mean_distance_se_m",
    "foul_fraction",
    "foul_fraction_se",
    "f2_search_m",
    "mean_distance_search_m",
    "foul_fraction_search",
    "samples_search",
    "fresh_front",
    "expected_legal_m",
    "expected_legal_se_m",
    "expected_legal_search_m",
]
COL = {name: 14 + i for i, name in enumerate(OUT_COLUMNS)}


# ----------------------------------------------------------------------------- helpers


@pytest.fixture(scope="module")
def shared_evaluators():
    """Memoize ``make_robust_evaluator`` for the runs of this module (same configuration, same jitted function)."""
    real = runner.make_robust_evaluator
    cache = {}

    def cached(conditions, aero, **kw):
        # all configurations here use the default aerodynamic model
        key = (repr(conditions), tuple(sorted((k, repr(v)) for k, v in kw.items())))
        if key not in cache:
            cache[key] = real(conditions, aero, **kw)
        return cache[key]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "make_robust_evaluator", cached)
        yield cache


def leaves(state):
    out = []
    for leaf in jax.tree_util.tree_leaves(state):
        if jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key):
            leaf = jax.random.key_data(leaf)
        out.append(np.asarray(leaf))
    return out


def assert_states_equal(a, b):
    la, lb = leaves(a), leaves(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb):
        np.testing.assert_array_equal(x, y)


def read_csv(path: Path):
    lines = path.read_text().strip().split("\n")
    head = lines[0].split(",")
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]], dtype=float).reshape(-1, len(head))
    return head, rows


def find_row(X, x):
    """Index of the row of ``X`` that ``x`` (printed with 6 significant digits) is, or None."""
    close = np.all(np.isclose(X, x, rtol=1e-5, atol=1e-12), axis=1)
    return int(np.argmax(close)) if close.any() else None


def snapshot(folder: Path) -> dict:
    """{relative path: bytes} of every file below ``folder``."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def run_main(argv, capsys):
    """``discus_jax.cli.main(argv)`` in this process; restores the x64 flag it sets."""
    jax.devices()  # backend already up: main's request for one CPU device per core is then a no-op
    x64 = jax.config.jax_enable_x64
    capsys.readouterr()
    try:
        rc = cli.main([str(a) for a in argv])
    finally:
        jax.config.update("jax_enable_x64", x64)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def checkpoint_generation(folder: Path):
    try:
        with np.load(folder / checkpoint.CHECKPOINT) as z:
            return int(z["generation"])
    except (OSError, ValueError, KeyError, EOFError):
        return None


def two_runs(tmp: Path, cfg: OptimizeConfig, stop: int = 2):
    """An uninterrupted run into A; a run stopped after ``stop`` generations and resumed, in B."""
    a, b = tmp / "A", tmp / "B"
    state_a, hist_a, sweet_a = run_optimization(cfg, a, progress=None)
    state_s, hist_s, sweet_s = run_optimization(cfg, b, progress=None, stop_after=stop)
    stopped = {
        "sweet": sweet_s,
        "generation": checkpoint_generation(b),
        "files": sorted(p.name for p in b.iterdir()),
        "history_len": len(hist_s),
    }
    state_b, hist_b, sweet_b = run_optimization(cfg, b, resume=True, progress=None)
    return dict(
        cfg=cfg,
        A=a,
        B=b,
        state_a=state_a,
        hist_a=hist_a,
        sweet_a=sweet_a,
        state_b=state_b,
        hist_b=hist_b,
        sweet_b=sweet_b,
        stopped=stopped,
    )


@pytest.fixture(scope="module")
def nsga_runs(tmp_path_factory, shared_evaluators):
    return two_runs(tmp_path_factory.mktemp("nsga2"), OptimizeConfig(algorithm="nsga2", **TINY))


@pytest.fixture(scope="module")
def arga_runs(tmp_path_factory, shared_evaluators):
    return two_runs(tmp_path_factory.mktemp("arga"), OptimizeConfig(algorithm="arga", **TINY))


@pytest.fixture(scope="module")
def cmaes_runs(tmp_path_factory, shared_evaluators):
    return two_runs(tmp_path_factory.mktemp("cmaes"), OptimizeConfig(algorithm="cmaes-scalarized", cmaes_k=2, **TINY))


# ----------------------------------------------------------------------------- resume


@pytest.mark.parametrize("runs", ["nsga_runs", "arga_runs", "cmaes_runs"])
def test_resume_gives_the_uninterrupted_front(runs, request):
    r = request.getfixturevalue(runs)
    s = r["stopped"]
    # the stopped run really stopped mid-way: checkpoint at generation 2, no outputs yet
    assert s["sweet"] is None and s["generation"] == 2 and s["history_len"] == 3
    assert "pareto.csv" not in s["files"] and checkpoint.CHECKPOINT in s["files"]
    assert (r["A"] / "pareto.csv").read_bytes() == (r["B"] / "pareto.csv").read_bytes()
    assert (r["A"] / "sweet_spot.json").read_bytes() == (r["B"] / "sweet_spot.json").read_bytes()
    assert_states_equal(r["state_a"], r["state_b"])
    ha, hb = np.asarray(r["hist_a"]), np.asarray(r["hist_b"])
    np.testing.assert_array_equal(ha[:, :6], hb[:, :6])  # all but wall time
    assert checkpoint_generation(r["B"]) == r["cfg"].generations


@pytest.mark.parametrize("algorithm", ["nsga2", "arga", "cmaes-scalarized"])
def test_a_checkpoint_of_the_earlier_layout_resumes_to_its_front(algorithm, tmp_path):
    """tests/data/legacy_runs: run folders written by discus-jax e66f626 (checkpoint leaves by position,
    the algorithms' own state types), stopped after generation 2, with the uninterrupted run's outputs.
    Resumed now, they end with exactly those outputs."""
    d = tmp_path / algorithm
    shutil.copytree(Path(__file__).parent / "data" / "legacy_runs" / algorithm, d)
    cfg = checkpoint.read_run_config(d)
    with np.load(d / checkpoint.CHECKPOINT) as z:
        assert "format" not in z.files and int(z["generation"]) == 2  # the earlier layout
    assert cfg.sweet_spot == "knee"  # the rule it was started with (run.json predates the rule's field)
    run_optimization(cfg, d, resume=True, progress=None)
    # the columns it had (later versions add some) and its sweet spot, exactly
    old = [r.split(",") for r in (d / "expected_pareto.csv").read_text().splitlines()]
    new = [r.split(",") for r in (d / "pareto.csv").read_text().splitlines()]
    new = [r[: len(old[0])] for r in new]
    assert new[0] == old[0] and len(new) == len(old)
    # the 14 variables (the search's own float32 values) exactly; the statistics (float32 sums over
    # 1,000 throws, whose reduction order XLA chooses per CPU: 3e-6 relative apart on an AVX-512 AMD
    # Zen 5 VM) to 1e-5 relative or one unit of the last digit written (6 significant digits)
    for a, b in zip(new[1:], old[1:], strict=True):
        assert a[: len(NAMES)] == b[: len(NAMES)]
        for x, y in zip(a[len(NAMES) :], b[len(NAMES) :], strict=True):
            fx, fy = float(x), float(y)
            unit = 10.0 ** (np.floor(np.log10(abs(fy))) - 5) if fy != 0.0 and np.isfinite(fy) else 0.0
            assert fx == fy or abs(fx - fy) <= max(1.0000001 * unit, 1e-5 * abs(fy)), (x, y)
    was, now = (json.loads((d / f).read_text()) for f in ("expected_sweet_spot.json", "sweet_spot.json"))
    assert now["design"] == was["design"]

    # its statistics: float32 means whose reduction order XLA may choose anew when the compiled statistics gain
    # outputs (the expected legal distance moved the mean distance by 2 ulps) or per CPU (1.7e-6 relative in
    # F2's standard error on an AVX-512 AMD Zen 5 VM): equal within 1e-5 relative
    def close(a, b, where):
        if isinstance(b, dict):
            assert isinstance(a, dict) and set(a) >= set(b), where
            for k in b:
                close(a[k], b[k], f"{where}.{k}")
        elif isinstance(b, float):
            assert a == pytest.approx(b, rel=1e-5, abs=1e-9), where
        else:
            assert a == b, where

    close({k: v for k, v in now.items() if k != "rule"}, {k: v for k, v in was.items() if k != "rule"}, "sweet_spot")


def test_optimize_in_memory_is_the_run_folders_front(nsga_runs):
    """``optimize(cfg)`` (no files) returns the front ``run_optimization`` writes."""
    front = optimize(nsga_runs["cfg"])
    _, rows = read_csv(nsga_runs["A"] / "pareto.csv")
    np.testing.assert_allclose(front.X, rows[:, :14], rtol=1e-5)
    np.testing.assert_allclose(np.asarray(front.reported.f2, float), rows[:, COL["f2_m"]], rtol=1e-5)
    assert front.sweet_spot is not None and len(front.history) == nsga_runs["cfg"].generations + 1
    assert_states_equal(front.population, nsga_runs["state_a"].population)


def test_expected_legal_objective_charges_fouls(shared_evaluators, tmp_path):
    """``objective="expected-legal"``: F1 is minus the expected legal distance of the perturbed throws
    (a foul scores 0 m), survivors' pooled statistics included; the runs differ from the seed's
    objective's on the same seed."""
    cfg = OptimizeConfig(algorithm="nsga2", objective="expected-legal", **TINY)
    state, _, sweet = run_optimization(cfg, tmp_path / "el", progress=None)
    pop = state.population
    np.testing.assert_allclose(np.asarray(pop.F[:, 0]), -np.asarray(pop.aux.expected_legal), rtol=0, atol=1e-5)
    assert sweet is not None and sweet["objective"] == "expected-legal"
    seeds = run_optimization(OptimizeConfig(algorithm="nsga2", **TINY), tmp_path / "d", progress=None)[0]
    assert not np.array_equal(np.asarray(seeds.population.F[:, 0]), np.asarray(pop.F[:, 0]))


def test_same_seed_same_front(nsga_runs, tmp_path):
    state, _, _ = run_optimization(nsga_runs["cfg"], tmp_path / "C", progress=None)
    assert (tmp_path / "C" / "pareto.csv").read_bytes() == (nsga_runs["A"] / "pareto.csv").read_bytes()
    assert_states_equal(state, nsga_runs["state_a"])


# ----------------------------------------------------------------------------- outputs


@pytest.mark.parametrize("runs", ["nsga_runs", "arga_runs", "cmaes_runs"])
def test_pareto_csv_is_the_feasible_nondominated_front(runs, request):
    r = request.getfixturevalue(runs)
    head, rows = read_csv(r["A"] / "pareto.csv")
    assert head == VAR_COLUMNS + OUT_COLUMNS
    assert len(rows) >= 1
    pop = r["state_a"].population
    X, F, cv = np.asarray(pop.X, float), np.asarray(pop.F, float), np.asarray(pop.cv, float)
    n_search = np.asarray(pop.aux.n, float)
    mask = np.asarray(pareto.pareto_mask(jnp.asarray(F), jnp.asarray(cv)))
    assert len(rows) == mask.sum()
    idx = []
    for row in rows:
        i = find_row(X, row[:14])
        assert i is not None, "a pareto.csv row is not a member of the final population"
        idx.append(i)
        assert cv[i] <= 0  # feasible
        np.testing.assert_allclose(row[COL["distance_m"]], -F[i, 0], rtol=1e-5)
        # the search's estimate (what the member was selected with) and its sample count
        np.testing.assert_allclose(row[COL["f2_search_m"]], F[i, 1], rtol=1e-5)
        assert row[COL["samples_search"]] == n_search[i] >= r["cfg"].mc_samples
        assert 0 <= row[COL["foul_fraction"]] <= 1 and 0 <= row[COL["foul_fraction_search"]] <= 1
        assert row[COL["f2_se_m"]] >= 0 and row[COL["mean_distance_se_m"]] >= 0
    # the fresh F2 is another estimate (independent samples), not the search's copied
    assert not np.allclose(rows[:, COL["f2_m"]], rows[:, COL["f2_search_m"]])
    Ff = F[idx]
    for i in range(len(Ff)):
        dominated = np.all(Ff <= Ff[i], axis=1) & np.any(Ff < Ff[i], axis=1)
        assert not dominated.any()
    # rows sorted by distance, longest first
    assert np.all(np.diff(rows[:, COL["distance_m"]]) <= 0)
    # all inside the GA box
    assert np.all(rows[:, :14] >= runner.GA_LOW - 1e-6) and np.all(rows[:, :14] <= runner.GA_HIGH + 1e-6)


@pytest.mark.parametrize("runs", ["nsga_runs", "arga_runs", "cmaes_runs"])
def test_history_csv(runs, request):
    r = request.getfixturevalue(runs)
    cfg = r["cfg"]
    head, rows = read_csv(r["A"] / "history.csv")
    assert (
        tuple(head)
        == HISTORY_COLUMNS
        == (
            "generation",
            "hypervolume",
            "best_distance_m",
            "best_f1_m",
            "best_f2_m",
            "evaluations",
            "wall_time_s",
        )
    )
    assert len(rows) == cfg.generations + 1
    np.testing.assert_array_equal(rows[:, 0], np.arange(cfg.generations + 1))
    # initial population + per generation offspring and the resampled survivors, each 1 + n throws
    np.testing.assert_array_equal(rows[:, 5], cfg.pop * (1 + cfg.mc_samples) * (2 * rows[:, 0] + 1))
    # the start-up line's figure (planned_trajectories) is the last row's
    assert runner.planned_trajectories(cfg)[0] == rows[-1, 5]
    np.testing.assert_allclose(rows[:, 3], -rows[:, 2])
    assert np.all(np.diff(rows[:, 6]) >= 0)
    assert np.all(rows[:, 1] > 0)
    # the last row is the final front's hypervolume (on the search's estimates)
    head_p, front = read_csv(r["A"] / "pareto.csv")
    F_search = np.stack([-front[:, COL["distance_m"]], front[:, COL["f2_search_m"]]], 1)
    hv = float(pareto.hypervolume_2d(jnp.asarray(F_search), jnp.asarray(HV_REF)))
    assert rows[-1, 1] == pytest.approx(hv, rel=1e-4)


def test_run_json(nsga_runs):
    meta = json.loads((nsga_runs["A"] / "run.json").read_text())
    assert meta["config"] == nsga_runs["cfg"].to_json()
    assert OptimizeConfig.from_json(meta["config"]) == nsga_runs["cfg"]
    assert meta["versions"]["jax"] == jax.__version__ and "python" in meta["versions"]
    assert meta["device"]["platform"] == jax.devices()[0].platform and meta["device"]["count"] >= 1
    assert "started" in meta and "finished" in meta and meta["wall_time_s"] > 0
    fr = meta["final_reevaluation"]
    assert fr["samples"] == 6 and fr["members"] >= 1 and fr["trajectories"] >= fr["members"] * 7
    assert (nsga_runs["A"] / "pareto.png").stat().st_size > 1000


def _knee(F: np.ndarray) -> int:
    """Of the rows non-dominated on ``F`` (minimized), normalized to [0, 1] over them, the nearest to (0, 0)."""
    nd = np.array([not np.any(np.all(F <= f, 1) & np.any(F < f, 1)) for f in F])
    Fn = F[nd]
    span = Fn.max(0) - Fn.min(0)
    z = np.where(span > 0, (Fn - Fn.min(0)) / np.where(span > 0, span, 1), 0.0)
    return int(np.nonzero(nd)[0][int(np.argmin(np.sum(z * z, axis=1)))])


@pytest.mark.parametrize("runs", ["nsga_runs", "arga_runs", "cmaes_runs"])
def test_sweet_spot_rules_recomputed_from_pareto_csv(runs, request):
    """The sweet spot (default rule ``legal``) and the other rules' picks, recomputed on the FRESH
    estimates of pareto.csv: ``knee``, of the members non-dominated on (distance, fresh F2), normalized
    to [0, 1] over them, the nearest to (0, 0); ``legal``, the same among the members fouling at most
    2 % (none that clean: the one fouling least); ``expected-legal``, the knee of (expected legal, F2)."""
    r = request.getfixturevalue(runs)
    sweet = json.loads((r["A"] / "sweet_spot.json").read_text())
    assert list(sweet["design"]) == list(NAMES)
    head, rows = read_csv(r["A"] / "pareto.csv")
    x = np.array([sweet["design"][n] for n in NAMES])
    assert find_row(rows[:, :14], x) is not None, "the sweet spot is not a row of pareto.csv"
    F = np.stack([-rows[:, COL["distance_m"]], rows[:, COL["f2_m"]]], axis=1)
    nd = np.array([not np.any(np.all(F <= f, 1) & np.any(F < f, 1)) for f in F])
    np.testing.assert_array_equal(nd, rows[:, COL["fresh_front"]] == 1)
    fouls = rows[:, COL["foul_fraction"]]
    clean = np.flatnonzero(fouls <= 0.02)
    legal = int(clean[_knee(F[clean])]) if len(clean) else int(np.argmin(fouls))
    knee = _knee(F)
    el = _knee(np.stack([-rows[:, COL["expected_legal_m"]], rows[:, COL["f2_m"]]], axis=1))
    assert sweet["rule"].startswith("legal:")
    np.testing.assert_allclose(rows[legal, :14], x, rtol=1e-5)
    for name, k in (("knee", knee), ("expected-legal", el)):
        np.testing.assert_allclose(list(sweet["other_rules"][name]["design"].values()), rows[k, :14], rtol=1e-5)
    assert sweet["distance_m"] == pytest.approx(rows[legal, COL["distance_m"]], rel=1e-5)
    assert sweet["f2_m"] == pytest.approx(rows[legal, COL["f2_m"]], rel=1e-5)
    assert sweet["f2_se_m"] == pytest.approx(rows[legal, COL["f2_se_m"]], rel=1e-5)
    assert sweet["f2_search_m"] == pytest.approx(rows[legal, COL["f2_search_m"]], rel=1e-5)
    assert sweet["expected_legal_m"] == pytest.approx(rows[legal, COL["expected_legal_m"]], rel=1e-5, abs=1e-9)
    assert sweet["foul_fraction"] == pytest.approx(fouls[legal], abs=1e-9)
    assert sweet["mc_samples"] == r["cfg"].mc_samples and sweet["sampler"] == r["cfg"].sampler
    assert sweet["final_samples"] == r["cfg"].final_samples and "fresh" in sweet["estimates"]
    assert sweet["objective"] == "distance"


# ----------------------------------------------------------------------------- the command line


def discus_cmd():
    exe = Path(sys.executable).with_name("discus-jax")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "discus_jax.cli"]


@pytest.fixture(scope="module")
def cli_env(tmp_path_factory):
    env = dict(os.environ)
    env.update(
        JAX_COMPILATION_CACHE_DIR=str(tmp_path_factory.mktemp("jax_cache")),
        JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
        JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="-1",
        PYTHONUNBUFFERED="1",
    )
    return env


CLI_TINY = [
    "--pop",
    "8",
    "--generations",
    "60",
    "--mc-samples",
    "3",
    "--seed",
    "5",
    "--checkpoint-every",
    "1",
    "--final-samples",
    "6",
]


def test_kill9_then_resume_matches_uninterrupted(tmp_path, cli_env):
    full = tmp_path / "full"
    p = subprocess.run(
        discus_cmd() + ["optimize", *CLI_TINY, "--quiet", "--out", str(full)],
        env=cli_env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert (full / "pareto.csv").exists()
    # the start-up line's trajectory count is history.csv's (initial population included)
    planned = int(p.stdout.split(" trajectories")[0].rsplit(" ", 1)[1].replace(",", ""))
    assert planned == read_csv(full / "history.csv")[1][-1, 5]

    killed = tmp_path / "killed"
    log = tmp_path / "killed.log"
    with open(log, "w") as f:
        proc = subprocess.Popen(
            discus_cmd() + ["optimize", *CLI_TINY, "--out", str(killed)],
            env=cli_env,
            stdout=f,
            stderr=subprocess.STDOUT,
        )
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 240:
            g = checkpoint_generation(killed)
            if g is not None and g >= 1 and "gen " in log.read_text():
                break
            if proc.poll() is not None:
                break
            time.sleep(0.01)
        assert proc.poll() is None, f"the run ended before it could be killed:\n{log.read_text()}"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    g = checkpoint_generation(killed)
    assert g is not None and 1 <= g < 60, g
    assert not (killed / "pareto.csv").exists()  # killed mid-run

    p = subprocess.run(
        discus_cmd() + ["optimize", "--resume", str(killed), "--quiet"],
        env=cli_env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "resuming" in p.stdout
    assert (killed / "pareto.csv").read_bytes() == (full / "pareto.csv").read_bytes()
    assert (killed / "sweet_spot.json").read_bytes() == (full / "sweet_spot.json").read_bytes()
    ha, hb = read_csv(full / "history.csv")[1], read_csv(killed / "history.csv")[1]
    np.testing.assert_array_equal(ha[:, :6], hb[:, :6])


BASE = ["optimize", "--pop", "8", "--generations", "2", "--mc-samples", "3"]


@pytest.mark.parametrize(
    "extra, flag",
    [
        (["--pop", "3"], "--pop"),
        (["--mc-samples", "1"], "--mc-samples"),
        (["--sampler", "foo"], "--sampler"),
        (["--algorithm", "cmaes-scalarized", "--cmaes-k", "4"], "--pop"),  # 8 // 4 < 4 samples per CMA-ES
        (["--checkpoint-every", "0"], "--checkpoint-every"),
        (["--final-samples", "1"], "--final-samples"),
    ],
)
def test_bad_flags_exit_2_and_write_nothing(extra, flag, tmp_path, capsys):
    out = tmp_path / "run"
    rc, so, se = run_main(BASE + extra + ["--out", out], capsys)
    assert rc == 2
    assert flag in se
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_resume_nonexistent(tmp_path, capsys):
    rc, so, se = run_main(["optimize", "--resume", tmp_path / "nonexistent"], capsys)
    assert rc == 2 and "--resume" in se
    assert list(tmp_path.iterdir()) == []


def test_resume_a_folder_that_is_not_a_run(tmp_path, capsys):
    d = tmp_path / "notes"
    d.mkdir()
    (d / "readme.txt").write_text("not a run\n")
    before = snapshot(d)
    rc, so, se = run_main(["optimize", "--resume", d], capsys)
    assert rc == 2 and "--resume" in se and "not a discus-jax run" in se
    assert snapshot(d) == before
    # an empty folder neither
    e = tmp_path / "empty"
    e.mkdir()
    rc, so, se = run_main(["optimize", "--resume", e], capsys)
    assert rc == 2 and "--resume" in se
    assert list(e.iterdir()) == []


def test_resume_with_a_changed_configuration(nsga_runs, tmp_path, capsys):
    d = tmp_path / "run"
    shutil.copytree(nsga_runs["A"], d)
    before = snapshot(d)
    rc, so, se = run_main(["optimize", "--resume", d, "--pop", "16"], capsys)
    assert rc == 2 and "--pop" in se and "16" in se and "8" in se
    rc, so, se = run_main(["optimize", "--resume", d, "--sampler", "lhs", "--seed", "1"], capsys)
    assert rc == 2 and "--sampler" in se and "--seed" not in se  # only what differs is named
    assert snapshot(d) == before
    # a run folder that went past its first checkpoint cannot be resumed without one; the message
    # points to the previous checkpoint
    (d / checkpoint.CHECKPOINT).unlink()
    before = snapshot(d)
    rc, so, se = run_main(["optimize", "--resume", d], capsys)
    assert rc == 2 and "checkpoint.npz" in se and checkpoint.PREVIOUS in se and "Traceback" not in se
    assert snapshot(d) == before


def test_out_existing_nonempty_folder_is_not_overwritten(tmp_path, capsys):
    d = tmp_path / "busy"
    d.mkdir()
    (d / "pareto.csv").write_text("precious\n")
    (d / "other.txt").write_text("keep\n")
    before = snapshot(d)
    rc, so, se = run_main(BASE + ["--out", d], capsys)
    assert rc == 2 and "--out" in se
    assert snapshot(d) == before
    # a missing parent folder is refused too
    rc, so, se = run_main(BASE + ["--out", tmp_path / "no" / "such"], capsys)
    assert rc == 2 and "--out" in se
    assert not (tmp_path / "no").exists()


def test_robustness_from_sweet_spot_json(nsga_runs, capsys):
    sweet_path = nsga_runs["A"] / "sweet_spot.json"
    rc, so, se = run_main(["robustness", "--from", sweet_path, "--json", "--mc-samples", "20"], capsys)
    assert rc == 0, se
    res = json.loads(so.strip().splitlines()[-1])
    assert {"distance_m", "f2_m", "mean_distance_m", "expected_legal_m", "foul_fraction"} <= set(res)
    sweet = json.loads(sweet_path.read_text())
    # float64 re-evaluation of the float32 optimizer's nominal distance
    assert res["distance_m"] == pytest.approx(sweet["distance_m"], abs=0.05)
    assert res["f2_m"] >= 0 and 0 <= res["foul_fraction"] <= 1
    assert res["mean_distance_m"] > 0


def test_robustness_default_design(capsys):
    rc, so, se = run_main(["robustness", "--json"], capsys)
    assert rc == 0, se
    res = json.loads(so.strip().splitlines()[-1])
    assert set(res) == {
        "distance_m", "n", "f2_m", "f2_se_m", "mean_distance_m", "mean_distance_se_m", "expected_legal_m",
        "expected_legal_se_m", "foul_fraction", "foul_fraction_se",
    }  # fmt: skip
    # default design: the seed's Table 2 sweet spot (about 76.4 m in this model), n = 1000
    assert 70 < res["distance_m"] < 85 and res["n"] == 1000
    assert 0 < res["f2_se_m"] < res["f2_m"] < 10
    assert abs(res["mean_distance_m"] - res["distance_m"]) < 5
    assert 0 <= res["foul_fraction"] <= 1
    assert res["expected_legal_m"] <= res["mean_distance_m"] + 1e-9  # a foul scores 0 m


def test_robustness_bad_input(tmp_path, capsys):
    rc, _, se = run_main(["robustness", "--mc-samples", "1"], capsys)
    assert rc == 2 and "--mc-samples" in se
    rc, _, se = run_main(["robustness", "--sampler", "foo"], capsys)
    assert rc == 2 and "--sampler" in se
    rc, _, se = run_main(["robustness", "--from", tmp_path / "missing.json"], capsys)
    assert rc == 2 and "--from" in se


# ----------------------------------------------------------------------------- damaged and early-killed run folders


def _corrupt(path: Path, how: str):
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "empty":
        path.write_bytes(b"")
    else:
        path.write_bytes(np.random.default_rng(0).bytes(len(data)))


@pytest.mark.parametrize("how", ["truncated", "empty", "random"])
def test_corrupt_checkpoint_is_a_clear_error_naming_the_file(how, nsga_runs, tmp_path, capsys):
    d = tmp_path / "run"
    shutil.copytree(nsga_runs["A"], d)
    assert (d / checkpoint.PREVIOUS).exists()  # the previous generation's checkpoint is kept
    _corrupt(d / checkpoint.CHECKPOINT, how)
    opt = Optimizer(nsga_runs["cfg"])
    with pytest.raises(checkpoint.CheckpointError, match="checkpoint.npz"):
        checkpoint.load_checkpoint(d, opt.state_template())
    before = snapshot(d)
    rc, so, se = run_main(["optimize", "--resume", d], capsys)
    assert rc == 2, se
    assert str(d / checkpoint.CHECKPOINT) in se and "damaged" in se
    assert checkpoint.PREVIOUS in se and "generation 3" in se  # how to recover, and to which generation
    assert "Traceback" not in se and "allow_pickle" not in se
    assert snapshot(d) == before
    if how == "truncated":
        # the advice works: the previous checkpoint resumes and ends with the uninterrupted run's front
        os.replace(d / checkpoint.PREVIOUS, d / checkpoint.CHECKPOINT)
        run_optimization(nsga_runs["cfg"], d, resume=True, progress=None)
        assert (d / "pareto.csv").read_bytes() == (nsga_runs["A"] / "pareto.csv").read_bytes()


class _Killed(BaseException):
    pass


@pytest.mark.parametrize("kill_at", [0, 1])
def test_a_kill_during_a_checkpoint_write_leaves_an_intact_checkpoint(kill_at, tmp_path, monkeypatch):
    # kill -9 may land between any two file operations of save_checkpoint: stop it at each of
    # its two renames in turn; checkpoint.npz must still hold the old generation, never be absent
    state = {"x": jnp.arange(3.0)}
    d = tmp_path / "run"
    d.mkdir()
    checkpoint.save_checkpoint(d, state, 1, [[0.0] * 2], 1.0, 2)
    real_replace, calls = os.replace, []

    def replace(src, dst):
        calls.append(1)
        if len(calls) > kill_at:
            raise _Killed
        real_replace(src, dst)

    monkeypatch.setattr(checkpoint.os, "replace", replace)
    with pytest.raises(_Killed):
        checkpoint.save_checkpoint(d, state, 2, [[0.0] * 2] * 2, 2.0, 2)
    monkeypatch.setattr(checkpoint.os, "replace", real_replace)
    assert checkpoint.has_checkpoint(d)
    assert len(calls) == kill_at + 1
    assert checkpoint_generation(d) == 1


def test_resume_of_a_folder_killed_before_its_first_checkpoint_starts_at_generation_0(nsga_runs, tmp_path):
    # the state kill -9 leaves between writing run.json and the first checkpoint: run.json alone
    cfg = nsga_runs["cfg"]
    d = tmp_path / "early"
    d.mkdir()
    outputs.write_run_json(d, cfg)
    assert checkpoint.read_run_config(d) == cfg
    assert checkpoint.has_checkpoint(d) is False
    _, hist, sweet = run_optimization(cfg, d, resume=True, progress=None)
    assert sweet is not None and len(hist) == cfg.generations + 1
    assert (d / "pareto.csv").read_bytes() == (nsga_runs["A"] / "pareto.csv").read_bytes()
    assert (d / "sweet_spot.json").read_bytes() == (nsga_runs["A"] / "sweet_spot.json").read_bytes()
    # a folder that went further but lost every checkpoint is refused, not silently restarted
    e = tmp_path / "lost"
    shutil.copytree(nsga_runs["A"], e)
    for f in (checkpoint.CHECKPOINT, checkpoint.PREVIOUS):
        (e / f).unlink()
    with pytest.raises(checkpoint.CheckpointError, match="no checkpoint.npz"):
        checkpoint.has_checkpoint(e)


def test_config_json_round_trip_and_the_earlier_flat_layout():
    cfg = OptimizeConfig(
        pop=12,
        conditions=Conditions(speed=24.0, wind=(-2.0, 0.0, 0.0), i_l=0.003),
        aero=AeroSpec(method="seo2014", hysteresis=True),
        final_samples=200,
        resample_survivors=False,
    )
    assert OptimizeConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    flat = {  # run.json of earlier versions
        "algorithm": "nsga2",
        "pop": 12,
        "speed": 24.0,
        "release": [1.0, 1.0, -1.6],
        "wind": [-2.0, 0.0, 0.0],
        "i_l": None,
        "interp": "seo2014",
        "hysteresis": True,
        "no_aero": False,
        "aero_table": None,
    }
    old = OptimizeConfig.from_json(flat)
    assert old.conditions == Conditions(speed=24.0, wind=(-2.0, 0.0, 0.0))
    assert old.aero == AeroSpec(method="seo2014", hysteresis=True)


# ----------------------------------------------------------------------------- fresh estimates, bias (fast: synthetic)


def fake_evaluator(n: int, calls: list | None = None):
    """A robust evaluator of a synthetic problem with known truth: distance 50 + 30 u_0 and
    perturbed distances distance + σ z with σ = 0.2 + 2 u_1 (u: position in the GA box), so the
    true F2 is about σ and an n-sample estimate is noisy like eq (18)'s. Records the keys it is called with."""
    low, high = jnp.asarray(GA_LOW, jnp.float32), jnp.asarray(GA_HIGH, jnp.float32)

    @jax.jit
    def ev(X, key):
        u = (jnp.asarray(X, jnp.float32) - low) / (high - low)
        d = 50.0 + 30.0 * u[:, 0]
        sigma = 0.2 + 2.0 * u[:, 1]
        pert = d[:, None] + sigma[:, None] * jax.random.normal(key, (X.shape[0], n))
        dist = jnp.concatenate([d[:, None], pert], axis=1)
        return robustness_stats(Throws(dist, dist, jnp.ones(dist.shape, bool), jnp.ones_like(dist)))

    def evaluate(X, key):
        if calls is not None:
            calls.append(np.asarray(jax.random.key_data(key)).tobytes())
        return ev(X, key)

    return evaluate


def fake_run(tmp: Path, **kw):
    cfg = OptimizeConfig(**{**dict(pop=32, generations=12, mc_samples=4, final_samples=400, seed=2), **kw})
    search, final = [], []
    opt = Optimizer(cfg, evaluate=fake_evaluator(cfg.mc_samples, search), final_evaluate=fake_evaluator(400, final))
    _, hist, sweet = run_optimization(cfg, tmp, progress=None, optimizer=opt)
    return cfg, opt, hist, sweet, search, final


@pytest.mark.parametrize("algorithm", ["nsga2", "cmaes-scalarized"])
def test_final_reevaluation_keys_are_independent_of_the_search(algorithm, tmp_path):
    cfg, opt, hist, sweet, search, final = fake_run(tmp_path / "r", algorithm=algorithm, cmaes_k=4, generations=3)
    n_front = len(read_csv(tmp_path / "r" / "pareto.csv")[1])
    assert len(final) == -(-n_front // runner.FINAL_BATCH) >= 1
    assert len(search) == 1 + 2 * cfg.generations  # initial, then offspring + survivors per generation
    assert not set(final) & set(search)
    assert len(set(search)) == len(search)  # every search call its own key too
    # nor any key the search would use in a longer run
    more = {
        np.asarray(jax.random.key_data(k)).tobytes()
        for g in range(200)
        for k in (opt.search_key(g), opt.resample_key(g))
    }
    assert not set(final) & more
    assert sweet["final_samples"] == 400


def test_survivor_resampling_reduces_the_selection_bias(tmp_path):
    """On the synthetic problem the front's fresh F2 exceeds the selection-time F2 (winner's curse);
    re-evaluating the survivors each generation and pooling shrinks the gap."""
    gaps = {}
    for on in (False, True):
        _, _, hist, sweet, _, _ = fake_run(tmp_path / str(on), resample_survivors=on)
        gaps[on] = sweet["front_f2_gap"]["f2_fresh_over_search_mean"]
    assert gaps[False] > 1.15
    assert 1.0 <= gaps[True] < gaps[False] - 0.05, gaps


@pytest.mark.parametrize("algorithm", ["nsga2", "cmaes-scalarized"])
def test_elitist_hypervolume_never_drops_without_resampling(algorithm, tmp_path):
    # (with resampling the survivors' estimates change, so the hypervolume of the estimates may drop)
    _, _, hist, _, _, _ = fake_run(tmp_path / "r", algorithm=algorithm, cmaes_k=4, resample_survivors=False)
    hv = np.asarray(hist)[:, 1]
    assert np.all(np.diff(hv) >= -1e-9 * hv.max())
