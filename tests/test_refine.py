"""Gradient refinement (discus_jax.refinement): reparametrization, keys, gradients of the SAA
objectives against central finite differences, a small refinement, --fix, the CLI."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from discus_jax import refinement as R
from discus_jax import variables as V
from discus_jax.aero import default_model
from discus_jax.solvers import InertialLawsonRK4
from discus_jax.variables import Conditions

# The paper-study sweet spot (experiments/results/paper_study_mc50/sweet_spot.json), rounded.
PAPER_SWEET = np.array(
    [41.5924, 15.6485, 25.1474, 20.481, 12.7933, 0.34869, -0.08692, 6.97638, 0.0058718, 1.02021, 52.5864, 6.41848,
     37.4077, 181.737]
)  # fmt: skip
DESIGNS = [V.SWEET_SPOT, PAPER_SWEET, V.design(gamma=33.0, chi=5.0, pitch=28.0, r=5.0, p=-0.3, mass=1.02, thk=38.5)]
SPAN = V.GA_HIGH - V.GA_LOW
T_MAX = 6.0  # every throw here lands within 4.5 s


def test_reparametrization_round_trips_and_keeps_the_box():
    rng = np.random.default_rng(1)
    u = rng.uniform(1e-6, 1 - 1e-6, (200, V.N_VARS))
    x = V.GA_LOW + u * SPAN
    z = R.to_latent(jnp.asarray(x))
    back = np.asarray(R.from_latent(z))
    np.testing.assert_allclose(back, x, rtol=0, atol=1e-9 * SPAN.max())
    assert np.all(np.abs(back - x) <= 1e-10 * SPAN)
    # z round-trips too (a bijection, not only a left inverse)
    np.testing.assert_allclose(np.asarray(R.to_latent(R.from_latent(z))), np.asarray(z), rtol=1e-9, atol=1e-9)
    # any z, however large, stays in the closed box
    zz = jnp.asarray(rng.normal(0, 50, (200, V.N_VARS)))
    xx = np.asarray(R.from_latent(zz))
    assert np.all(xx >= V.GA_LOW) and np.all(xx <= V.GA_HIGH)
    # a start on a bound is moved inside by EDGE of the span (finite z)
    zb = np.asarray(R.to_latent(jnp.asarray(V.GA_HIGH)))
    assert np.all(np.isfinite(zb))
    np.testing.assert_allclose(np.asarray(R.from_latent(jnp.asarray(zb))), V.GA_HIGH - R.EDGE * SPAN, rtol=1e-12)


def test_fresh_keys_are_independent_of_the_saa_keys():
    saa, fresh = R.refine_keys(0)
    assert not np.array_equal(jax.random.key_data(saa), jax.random.key_data(fresh))
    d_saa = np.asarray(R.saa_perturbations(saa, 64))
    d_fresh = np.asarray(R.saa_perturbations(fresh, 2000))
    # the fresh set does not depend on the SAA sample count, and shares no throw with it
    np.testing.assert_array_equal(np.asarray(R.saa_perturbations(R.refine_keys(0)[1], 2000)), d_fresh)
    assert not np.isin(d_saa.ravel(), d_fresh.ravel()).any()
    assert d_saa.min() >= -1 and d_saa.max() <= 1 and d_fresh.min() >= -1 and d_fresh.max() <= 1
    # no correlation between the two sets' first 64 throws (|r| < 4 / sqrt(64 * 14))
    r = np.corrcoef(d_saa.ravel(), d_fresh[:64].ravel())[0, 1]
    assert abs(r) < 4 / np.sqrt(d_saa.size)
    # another seed gives other keys for both
    saa1, fresh1 = R.refine_keys(1)
    assert not np.array_equal(np.asarray(R.saa_perturbations(saa1, 64)), d_saa)
    assert not np.array_equal(np.asarray(R.saa_perturbations(fresh1, 64)), d_fresh[:64])


@pytest.fixture(scope="module")
def objectives_and_jacobian():
    objs = (R.Distance(), R.ExpectedLegal(), R.Robust(lam=2.0))
    delta = R.saa_perturbations(R.refine_keys(3)[0], 4)
    model = default_model()

    def values(x):  # the three objectives on one set of flights
        t = R.saa_throws(x, delta, Conditions(), model, tau=0.25, dt=0.01, t_max=T_MAX)
        return jnp.stack([o.value(t) for o in objs])

    return objs, jax.jit(values), jax.jit(jax.jacrev(values))


@pytest.mark.parametrize("which", range(len(DESIGNS)))
def test_objective_gradients_match_central_differences(objectives_and_jacobian, which):
    objs, values, jac = objectives_and_jacobian
    x = jnp.asarray(DESIGNS[which], jnp.float64)
    G = np.asarray(jac(x))  # [3 objectives, 14]
    assert np.all(np.isfinite(G))
    fd = np.zeros_like(G)
    for i in range(V.N_VARS):
        # h small: the fixed-step distance is smooth only between tiny jumps (where a landing moves to
        # the next step, or the contact root's iteration changes), visible in FD from ~1e-6 of the span
        h = 2e-7 * SPAN[i]
        e = np.zeros(V.N_VARS)
        e[i] = h
        fd[:, i] = (np.asarray(values(x + e)) - np.asarray(values(x - e))) / (2 * h)
    # compare per unit of box span (the scale the optimizer sees)
    Gs, fds = G * SPAN, fd * SPAN
    for k, o in enumerate(objs):
        scale = np.abs(Gs[k]).max()
        assert scale > 1.0, o  # the objective does depend on the design
        np.testing.assert_allclose(Gs[k], fds[k], rtol=0, atol=1e-5 * scale, err_msg=f"{o.name} at design {which}")


def test_refinement_improves_its_objective_keeps_bounds_and_fixed_variables():
    # start with R 0.0007 rev/s below its upper bound, where the distance gradient pushes it
    x0 = V.design(r=6.9993)
    fix = R.fixed_mask(["mass", "w", "d_fca"])
    cfg = R.RefineConfig(
        objective=R.ExpectedLegal(), optimizer=R.Adam(learning_rate=0.05), steps=4, mc_samples=3, t_max=T_MAX
    )
    res = R.refine(x0, config=cfg, fixed=fix)
    h = res.history
    assert h.value.shape == (cfg.steps + 1,) and h.u.shape == (cfg.steps + 1, V.N_VARS)
    assert h.value[res.best_step] < h.value[0] - 0.05  # at least 5 cm of expected legal distance
    assert res.best_step > 0
    assert np.all(np.isfinite(h.value)) and res.nonfinite_steps == 0
    for x in (res.x_end, res.x_last):
        assert np.all(x >= V.GA_LOW) and np.all(x <= V.GA_HIGH)
        # fixed variables bit-identical, free ones moved
        assert x[fix].tobytes() == x0[fix].tobytes()
        assert np.all(x[~fix] != x0[~fix])
    assert np.all(h.u >= 0) and np.all(h.u <= 1)
    assert np.all(h.u[:, fix] == h.u[0, fix])
    assert res.trajectories == (cfg.steps + 1) * (1 + cfg.mc_samples)
    # the SAA set is the one refine_keys(seed) gives
    np.testing.assert_array_equal(res.delta, np.asarray(R.saa_perturbations(R.refine_keys(cfg.seed)[0], 3)))


def test_fresh_evaluation_pairs_designs_and_uses_the_hard_indicator():
    from discus_jax.batch import make_batch_simulator

    sim = make_batch_simulator(solver=InertialLawsonRK4(step=0.01), t_max=T_MAX, dtype=jnp.float64)
    x_out = V.design(chi=-30.0, yaw=-45.0)  # lands outside the sector
    xs = np.stack([V.SWEET_SPOT, V.SWEET_SPOT, x_out])
    fe = R.fresh_evaluation(R.ExpectedLegal(), xs, sim, R.refine_keys(0)[1], n=40, n_boot=200)
    assert fe.trajectories == 3 * 41
    assert fe.objective[0] == fe.objective[1]  # the same fresh throws for every design
    assert fe.gain[1].value == 0.0 and fe.gain[1].se == 0.0
    s = fe.stats[2]
    assert s["in_sector"].value == 0.0
    assert fe.objective[2].value == pytest.approx(-s["expected_legal"].value)
    assert 0 < fe.stats[0]["mean_distance"].se < 1.0
    d = R.Distance()
    fd = R.fresh_evaluation(d, xs[:1], sim, R.refine_keys(0)[1], n=4, n_boot=50)
    assert fd.objective[0].value == pytest.approx(-fd.stats[0]["distance"].value) and fd.objective[0].se == 0.0


def test_cli_refine_writes_json_and_plot(tmp_path, capsys):
    from discus_jax.cli import main

    out = tmp_path / "r"
    args = ["--objective", "distance", "--steps", "2", "--fresh-samples", "8", "--refine-t-max", "6",
            "--dt", "0.01", "--t-max", "6", "--fix", "mass", "w"]  # fmt: skip
    rc = main(["refine", *args, "--out", str(out)])
    assert rc == 0
    doc = json.loads((out / "refine.json").read_text())
    assert (out / "refine.png").stat().st_size > 0
    assert doc["objective"]["name"] == "distance"
    assert len(doc["history"]["objective_m"]) == 3
    assert doc["start"]["design"]["mass"] == doc["end"]["design"]["mass"] == float(V.SWEET_SPOT[V.index("mass")])
    assert doc["gain"]["verdict"]
    assert doc["cost"]["refine_trajectories"] == 3 and doc["cost"]["fresh_trajectories"] == 2 * 9
    assert "step    2/2" in capsys.readouterr().out
    assert doc["settings"]["backend"] == "native"  # auto on a CPU: the kernel's tangents


@pytest.mark.parametrize("name, want", [("auto", "native"), ("native", "native"), ("xla", "xla")])
def test_cli_refine_backend_flag_picks_the_gradient_backend(name, want):
    """--backend reaches RefineConfig (refine, refine --front) as the flag's backend object; the
    refinements on both are compared in experiments/refine_runs.py (the refine results table)."""
    import argparse

    from discus_jax.cli import refine as cli_refine

    sub = argparse.ArgumentParser().add_subparsers()
    cli_refine.register(sub)
    args = sub.choices["refine"].parse_args(["--backend", name])
    cfg = cli_refine.config_from_args(args)
    assert cfg.gradient_backend(default_model(), np.float64).name == want


@pytest.mark.parametrize(
    "argv, text",
    [
        (["--fix", "bogus"], "--fix bogus"),
        (["--roll", "50"], "--roll = 50 deg"),
        (["--objective", "robust"], "--lambda"),
        (["--lambda", "2"], "--lambda = 2"),
        (["--steps", "0"], "--steps = 0"),
        (["--mc-samples", "1"], "--mc-samples = 1"),
        (["--row", "3"], "--row = 3"),
        (["--backend", "native", "--hysteresis"], "--backend native: backend Native(threads=None): the native"),
    ],
)
def test_cli_refine_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, argv, text):
    from discus_jax.cli import main

    out = tmp_path / "r"
    assert main(["refine", "--out", str(out), *argv]) == 2
    assert text in capsys.readouterr().err
    assert not out.exists()


def test_cli_refine_reads_pareto_rows(tmp_path):
    from discus_jax.cli.designs import design_from_file

    head = ",".join(f"{n}_x" for n in V.NAMES) + ",distance_m"
    rows = [",".join(str(v) for v in V.design(gamma=g)) + ",70" for g in (30.0, 40.0)]
    p = tmp_path / "pareto.csv"
    p.write_text("\n".join([head, *rows]) + "\n")
    assert design_from_file(p, row=1)[V.index("gamma")] == 40.0
    assert design_from_file(p)[V.index("gamma")] == 30.0
    j = tmp_path / "s.json"
    j.write_text(json.dumps({"design": V.as_dict(V.design(chi=3.0))}))
    assert design_from_file(j)[V.index("chi")] == 3.0
    # explicit flags override the file (keep); the runner's real column names (r_mr_mm is r_mr, not r)
    assert design_from_file(p, {"gamma": 35.0}, row=1)[V.index("gamma")] == 35.0
    real = tmp_path / "real.csv"
    cols = [f"{v.name}_{v.unit.replace(' ', '').replace('^', '').replace('/', 'per')}" for v in V.VARIABLES]
    x = V.design(r=6.5, r_mr=7.0)
    real.write_text(",".join(cols + ["f2_m"]) + "\n" + ",".join(f"{v:.9g}" for v in x) + ",0.4\n")
    np.testing.assert_allclose(design_from_file(real), x, rtol=1e-8)


def test_cli_refine_from_csv_errors_name_file_row_and_column(tmp_path, capsys):
    from discus_jax.cli import main

    head = ",".join(V.NAMES)
    p = tmp_path / "pareto.csv"
    p.write_text(head + "\n" + ",".join(str(v) for v in V.SWEET_SPOT[:-1]) + ",wide\n")
    assert main(["robustness", "--from", str(p)]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and "row 0" in err and "'w'" in err
    q = tmp_path / "s.json"
    q.write_text(json.dumps({"design": V.as_dict(V.SWEET_SPOT)}))
    assert main(["robustness", "--from", str(q), "--row", "1"]) == 2
    assert "--row = 1: only with a pareto.csv" in capsys.readouterr().err


def _tiny_front(tmp_path):
    """A 3-member pareto.csv in a run folder with a run.json (pop 8, n 3)."""
    run = tmp_path / "run"
    run.mkdir()
    X = np.stack([V.SWEET_SPOT, V.design(r=6.0, gamma=36.0), V.design(p=-0.2, pitch=28.0)])
    (run / "pareto.csv").write_text(
        ",".join(V.NAMES) + ",distance_m\n" + "".join(",".join(f"{v:.9g}" for v in x) + ",70\n" for x in X)
    )
    (run / "run.json").write_text(json.dumps({"config": {"pop": 8, "mc_samples": 3, "generations": 2}}))
    return run / "pareto.csv", X


def test_cli_refine_front_polishes_every_member_and_hypervolume_on_fresh_keys(tmp_path, capsys):
    from discus_jax.batch import make_batch_simulator
    from discus_jax.cli import main

    front, X = _tiny_front(tmp_path)
    out = tmp_path / "polish"
    argv = ["refine", "--front", str(front), "--steps", "2", "--mc-samples", "3", "--fresh-samples", "6",
            "--refine-t-max", "6", "--dt", "0.01", "--t-max", "6", "--fix", "mass", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((out / "polish.json").read_text())
    assert (out / "polish.png").stat().st_size > 0
    assert len(doc["members"]) == 3
    for j, m in enumerate(doc["members"]):
        np.testing.assert_array_equal(list(m["start"]["design"].values()), X[j])
        assert m["end"]["design"]["mass"] == X[j, V.index("mass")]  # --fix applies to every member
        assert 0 < m["weight"] < 1 and len(m["in_sample_objective"]) == 3
        if m["best_step"] == 0:  # not improved in sample: the member itself, bit-identical
            assert m["end"]["design"] == m["start"]["design"]
    assert doc["cost"]["polish_trajectories"] == (2 + 2) * 3 * (1 + 3)
    assert doc["cost"]["fresh_trajectories"] == 2 * 3 * (1 + 6)
    assert doc["cost"]["trajectories_per_generation"] == 8 * 4
    assert doc["cost"]["equivalent_generations"] == pytest.approx(48 / 32)
    hv = doc["hypervolume"]
    assert hv["reference"] == [0.0, 5.0] and hv["before"]["value"] > 0
    assert hv["gain"]["value"] == pytest.approx(hv["after"]["value"] - hv["before"]["value"])
    # the hypervolume is the fresh key's (refine_keys(seed)[1]), not the SAA key's
    sim = make_batch_simulator(solver=InertialLawsonRK4(step=0.01), t_max=6.0, dtype=jnp.float64)
    ends = np.array([list(m["end"]["design"].values()) for m in doc["members"]])
    fronts = np.stack([X, ends])
    saa, fresh = R.refine_keys(0)
    fe = R.fresh_front_evaluation(fronts, sim, fresh, 6, n_boot=20)
    assert fe.hypervolume[0].value == pytest.approx(hv["before"]["value"], rel=1e-9)
    assert fe.hypervolume[1].value == pytest.approx(hv["after"]["value"], rel=1e-9)
    on_saa = R.fresh_front_evaluation(fronts, sim, saa, 6, n_boot=20)
    assert on_saa.hypervolume[0].value != pytest.approx(hv["before"]["value"], rel=1e-9)
    assert "hypervolume before" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, text",
    [
        (["--objective", "robust", "--lambda", "1"], "--objective, --lambda do not apply"),
        (["--gamma", "30"], "--gamma do not apply"),
        (["--optimizer", "lbfgs"], "--optimizer lbfgs"),
        (["--fix", "bogus"], "--fix bogus"),
    ],
)
def test_cli_refine_front_bad_input_writes_nothing(tmp_path, capsys, argv, text):
    from discus_jax.cli import main

    front, _ = _tiny_front(tmp_path)
    out = tmp_path / "p"
    assert main(["refine", "--front", str(front), "--out", str(out), *argv]) == 2
    assert text in capsys.readouterr().err
    assert not out.exists()
