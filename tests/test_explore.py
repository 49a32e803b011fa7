"""``discus-jax explore`` without a browser: the engine and the JSON API, in-process.

The page's numbers are the command line's: a throw's outputs equal ``discus-jax simulate``'s,
F2 equals ``discus-jax robustness --seed S`` for the seed the page reports, the expected
legal distance equals ``discus-jax robustness``'s on the same throws,
out-of-range values get the command line's message, and malformed requests get JSON
errors while the server keeps answering. (The browser tests are in test_explore_browser.py.)
"""

import http.client
import json
import socket
import threading
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import discus_jax as dj
from discus_jax.cli import main
from discus_jax.explore.engine import RECORD_T_MAX, Engine
from discus_jax.explore.runfolder import load_run
from discus_jax.explore.server import make_server
from discus_jax.variables import InputError

RUN = Path(__file__).parent / "data" / "explore_run"


@pytest.fixture(scope="module")
def server():
    srv = make_server(Engine(sens_n=200, sens_m=20, refine_steps=2, refine_samples=4), load_run(RUN), port=0)
    t = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True)
    t.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def request(srv, method, path, body=None, headers=None, raw=None):
    host, port = srv.server_address[:2]
    conn = http.client.HTTPConnection(host, port, timeout=600)
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    conn.request(method, path, body=data, headers=headers or {"Content-Type": "application/json"})
    r = conn.getresponse()
    text = r.read().decode()
    conn.close()
    assert r.getheader("Content-Type", "").startswith("application/json"), (path, r.status, text[:200])
    assert "Traceback" not in text
    return r.status, json.loads(text)


def design(**kw):
    return {k: float(v) for k, v in dj.as_dict(dj.design(**kw)).items()}


def cli_json(capsys, *argv):
    capsys.readouterr()
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def cli_error(capsys, *argv) -> str:
    capsys.readouterr()
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    prefix = f"discus-jax {argv[0]}: error: "
    assert err.startswith(prefix), err
    return err[len(prefix) :]


def test_throw_is_discus_jax_simulate(server, capsys):
    status, t = request(server, "POST", "/api/throw", {"design": design(gamma=40)})
    assert status == 200
    ref = cli_json(capsys, "simulate", "--gamma", "40")
    for k in ("distance_m", "x_m", "y_m", "flight_time_s", "max_height_m", "release_aoa_deg"):
        assert t[k] == pytest.approx(ref[k], abs=1e-9), k
    assert (t["in_sector"], t["landed"], t["resolved"]) == (ref["in_sector"], ref["landed"], ref["resolved"])
    # the drawn flight ends at the landing point, starts at the release point
    tr = t["trajectory"]
    assert (tr["x"][-1], tr["y"][-1], tr["height"][-1]) == pytest.approx((ref["x_m"], ref["y_m"], 0.0), abs=1e-3)
    assert (tr["x"][0], tr["y"][0], tr["height"][0]) == pytest.approx((1.0, 1.0, 1.6))
    assert t["recorded_t_max_s"] in RECORD_T_MAX


def test_shorter_recording_is_the_same_flight(server):
    """The trajectory recorded with a t_max just past the flight is the default recording's."""
    eng, cond = server.engine, dj.Conditions()
    x = jnp.asarray(dj.design(gamma=40), jnp.float64)
    t_rec = eng._record_t_max(eng._fly(x, cond))
    assert t_rec is not None
    fl_a, pa, va = eng._rec[t_rec](x, cond)
    fl_b, pb, vb = eng._rec[None](x, cond)
    n = int(np.sum(va))
    assert n == int(np.sum(vb)) and n > 50
    np.testing.assert_array_equal(np.asarray(pa)[np.asarray(va)], np.asarray(pb)[np.asarray(vb)])
    assert float(fl_a.distance) == float(fl_b.distance)


def test_conditions_reach_the_throw(server, capsys):
    body = {
        "design": design(),
        "conditions": {"speed": 24, "wind": [-3, 1, 0], "rho": 1.1, "release": [0.5, 0.8, -1.7]},
    }
    status, t = request(server, "POST", "/api/throw", body)
    assert status == 200
    ref = cli_json(
        capsys, "simulate", "--speed", "24", "--wind", "-3", "1", "0", "--rho", "1.1", "--release", "0.5", "0.8", "-1.7"
    )
    assert t["distance_m"] == pytest.approx(ref["distance_m"], abs=1e-9)


@pytest.mark.parametrize(
    "argv,req",
    [
        (["--gamma", "200"], {"design": {"gamma": 200}}),
        (["--mass", "0"], {"design": {"mass": 0}}),
        (["--r", "35"], {"design": {"r": 35}}),  # |R| <= 30 rev/s (spin-stabilised discs)
        (["--speed", "50"], {"conditions": {"speed": 50}}),
        (["--rho", "0"], {"conditions": {"rho": 0}}),
        (["--release", "1", "1", "0.5"], {"conditions": {"release": [1, 1, 0.5]}}),
        (["--wind", "40", "0", "0"], {"conditions": {"wind": [40, 0, 0]}}),
    ],
)
def test_out_of_range_gets_the_command_lines_message(server, capsys, argv, req):
    body = {"design": design() | req.get("design", {}), "conditions": req.get("conditions", {})}
    for path in ("/api/throw", "/api/robustness", "/api/sensitivity"):
        status, r = request(server, "POST", path, body)
        assert status == 422, (path, r)
        assert r["error"] == cli_error(capsys, "simulate", *argv)
    field = {"--release": "release_z", "--wind": "wind_x"}.get(argv[0], argv[0][2:])
    assert r["field"] == field


MALFORMED = [
    ("POST", "/api/throw", b"{not json", 400),
    ("POST", "/api/throw", b"[1, 2]", 400),
    ("POST", "/api/throw", b"\xff\xfe", 400),
    ("POST", "/api/throw", b"{}", 400),
    ("POST", "/api/throw", json.dumps({"design": {"gamma": 40}}).encode(), 400),
    ("POST", "/api/throw", json.dumps({"design": design() | {"spin": 3}}).encode(), 400),
    ("POST", "/api/throw", json.dumps({"design": design() | {"gamma": "forty"}}).encode(), 400),
    ("POST", "/api/throw", json.dumps({"design": design() | {"gamma": True}}).encode(), 400),
    ("POST", "/api/throw", json.dumps({"design": design(), "conditions": {"wind": [1, 2]}}).encode(), 400),
    ("POST", "/api/throw", json.dumps({"design": design(), "conditions": {"gravity": 3}}).encode(), 400),
    ("POST", "/api/throw", json.dumps({"design": design(), "conditions": []}).encode(), 400),
    ("POST", "/api/refine", json.dumps({"design": design(), "fixed": ["spin"]}).encode(), 400),
    ("POST", "/api/throw", json.dumps({"design": design() | {"gamma": 10**400}}).encode(), 400),
    ("POST", "/api/throw", b'{"design": ' + b"[" * 5000 + b"]" * 5000 + b"}", 400),
    ("POST", "/api/nothing", b"{}", 404),
    ("GET", "/api/throw", None, 405),
    ("POST", "/api/meta", b"{}", 405),
    ("PUT", "/api/throw", b"{}", 405),
    ("DELETE", "/", None, 405),
    ("GET", "/static/../server.py", None, 404),
    ("GET", "/static/.hidden", None, 404),
    ("GET", "/api/refine/999", None, 404),
    ("GET", "/nowhere", None, 404),
]


@pytest.mark.parametrize("method,path,raw,code", MALFORMED, ids=[f"{m} {p} {c}" for m, p, _, c in MALFORMED])
def test_malformed_request_gets_a_json_error_and_the_server_goes_on(server, method, path, raw, code):
    status, r = request(server, method, path, raw=raw)
    assert status == code, r
    assert isinstance(r["error"], str) and r["error"]
    status, meta = request(server, "GET", "/api/meta")
    assert status == 200 and len(meta["variables"]) == 14


def test_broken_http_gets_a_json_error(server):
    host, port = server.server_address[:2]
    for raw in (
        b"GARBAGE\r\n\r\n",
        b"POST /api/throw HTTP/1.1\r\nContent-Length: 99999999\r\n\r\n",
        b"POST /api/throw HTTP/1.1\r\n\r\n",
    ):
        with socket.create_connection((host, port), timeout=30) as s:
            s.sendall(raw)
            data = b""
            while chunk := s.recv(65536):
                data += chunk
        head, _, payload = data.partition(b"\r\n\r\n")
        assert head.split()[1] in (b"400", b"411", b"413"), head
        assert b"application/json" in head
        assert "error" in json.loads(payload)
    assert request(server, "GET", "/api/meta")[0] == 200


def test_ipv6_loopback():
    try:
        srv = make_server(Engine(), host="::1", port=0)
    except OSError:
        pytest.skip("no IPv6 loopback here")
    t = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True)
    t.start()
    try:
        assert srv.url.startswith("http://[::1]:")
        conn = http.client.HTTPConnection("::1", srv.server_address[1], timeout=30)
        conn.request("GET", "/api/meta")
        assert conn.getresponse().status == 200
    finally:
        srv.shutdown()
        srv.server_close()


def test_robustness_is_fresh_and_the_command_lines(server, capsys):
    x = design(chi=14)  # near the sector line: some fouls
    _, a = request(server, "POST", "/api/robustness", {"design": x})
    _, b = request(server, "POST", "/api/robustness", {"design": x})
    assert a["seed"] != b["seed"] and a["f2_m"]["value"] != b["f2_m"]["value"]  # fresh throws each time
    assert a["n"] == 1000
    ref = cli_json(capsys, "robustness", "--chi", "14", "--seed", str(a["seed"]))
    assert a["f2_m"]["value"] == pytest.approx(ref["f2_m"], abs=1e-9)
    assert a["mean_distance_m"]["value"] == pytest.approx(ref["mean_distance_m"], abs=1e-9)
    assert a["foul_fraction"]["value"] == pytest.approx(ref["foul_fraction"], abs=1e-12)
    # the expected legal distance (a foul scores 0 m): the command line's too
    assert 0 < a["foul_fraction"]["value"] < 1
    assert a["expected_legal_m"]["value"] == pytest.approx(ref["expected_legal_m"], abs=1e-9)
    assert a["expected_legal_m"]["se"] == pytest.approx(ref["expected_legal_se_m"], abs=1e-9)
    assert a["expected_legal_m"]["value"] < a["mean_distance_m"]["value"]
    assert a["expected_legal_m"]["se"] > 0 and a["f2_m"]["se"] > 0


def test_sensitivity_is_the_librarys(server):
    """The page's table is discus_jax.sensitivity's (the gradient flown with a shorter t_max)."""
    eng, cond = server.engine, dj.Conditions()
    x = dj.design(gamma=40)
    page = eng.sensitivity(x, cond, seed=7)
    lib = dj.sensitivity(x, eng._batch.get(cond), cond, key=jax.random.key(7), n=200, m=20)
    assert page["distance_m"] == pytest.approx(lib.distance, abs=1e-9)
    assert [r["name"] for r in page["rows"]] == [dj.NAMES[i] for i in lib.order]
    for r, i in zip(page["rows"], lib.order):
        assert r["change_minus_m"] == pytest.approx(-lib.loss_minus[i], abs=1e-9)
        assert r["change_plus_m"] == pytest.approx(-lib.loss_plus[i], abs=1e-9)
        assert r["share_linear"] == pytest.approx(lib.share_linear[i], rel=1e-6, abs=1e-12)
    assert page["rows"][0]["label"] == "release angle γ [deg]" or page["rows"][0]["label"].endswith("]")


def test_run_folder_is_the_front(server):
    _, meta = request(server, "GET", "/api/meta")
    run = load_run(RUN)
    members = meta["run"]["members"]
    assert len(members) == len(RUN.joinpath("pareto.csv").read_text().strip().splitlines()) - 1 == 21
    np.testing.assert_allclose([[m["design"][n] for n in dj.NAMES] for m in members], run.designs)
    sweet = json.loads(RUN.joinpath("sweet_spot.json").read_text())
    k = meta["run"]["sweet_index"]
    assert members[k]["sweet_spot"]
    np.testing.assert_allclose(
        [members[k]["design"][n] for n in dj.NAMES], [sweet["design"][n] for n in dj.NAMES], rtol=1e-5
    )
    assert meta["defaults"]["conditions"]["speed"] == 26.0 and meta["run"]["notes"] == []
    labels = {v["name"]: v["label"] for v in meta["variables"]}
    assert labels["gamma"] == "release angle γ [deg]" and labels["i_t"] == "moment of inertia I_T [kg m²]"


def test_run_folder_errors(tmp_path, capsys):
    with pytest.raises(InputError, match="not a folder"):
        load_run(tmp_path / "nope")
    with pytest.raises(InputError, match="no pareto.csv"):
        load_run(tmp_path)
    text = RUN.joinpath("pareto.csv").read_text().splitlines()
    (tmp_path / "pareto.csv").write_text("\n".join([text[0], text[1].replace("41.3361", "x", 1)]))
    with pytest.raises(InputError, match=r"row 0, column 'gamma_deg' = 'x' is not a number"):
        load_run(tmp_path)
    (tmp_path / "pareto.csv").write_text("\n".join([text[0], text[1].replace("1.02385", "-1", 1)]))
    with pytest.raises(InputError, match=r"row 0: mass = -1 kg: valid range"):
        load_run(tmp_path)
    (tmp_path / "empty").mkdir()
    assert "no pareto.csv" in cli_error(capsys, "explore", "--no-browser", "--run", str(tmp_path / "empty"))
    assert "not a folder" in cli_error(capsys, "explore", "--no-browser", "--run", str(tmp_path / "none"))
    assert "--port = 70000" in cli_error(capsys, "explore", "--no-browser", "--port", "70000")


def test_refine_job_shows_before_and_after(server):
    x = design()
    status, r = request(
        server, "POST", "/api/refine", {"design": x, "fixed": ["i_t", "mass", "d_fca", "r_mr", "thk", "w"]}
    )
    assert status == 202
    job = r["job"]
    status, busy = request(server, "POST", "/api/refine", {"design": x})
    assert status == 409 and "running" in busy["error"]
    import time

    t0 = time.time()
    while True:
        _, s = request(server, "GET", f"/api/refine/{job}")
        if s["state"] != "running":
            break
        assert time.time() - t0 < 900
        time.sleep(1)
    assert s["state"] == "done", s
    res = s["result"]
    before, after = res["before"], res["after"]
    assert before["design"] == pytest.approx(x)
    for n in ("i_t", "mass", "d_fca", "r_mr", "thk", "w"):
        assert after["design"][n] == x[n]
    assert {c["name"] for c in res["changed"]} <= {"gamma", "chi", "yaw", "pitch", "roll", "p", "q", "r"}
    # the shown throws are the package's: fly the end again
    _, again = request(server, "POST", "/api/throw", {"design": after["design"]})
    assert after["throw"]["distance_m"] == pytest.approx(again["distance_m"], abs=1e-9)
    # before and after on the same fresh throws (one seed), reported with standard errors
    assert before["robustness"]["seed"] == after["robustness"]["seed"]
    assert after["robustness"]["expected_legal_m"]["se"] > 0
    # a start outside the optimizer's range: refine's own message
    status, r = request(server, "POST", "/api/refine", {"design": design(gamma=70)})
    job = r["job"]
    while (s := request(server, "GET", f"/api/refine/{job}")[1])["state"] == "running":
        time.sleep(0.5)
    assert s["state"] == "failed" and s["error"].startswith("--gamma = 70 deg: refine keeps the design in the GA range")
    assert s["field"] == "gamma"


def test_explore_is_a_command_with_its_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["explore", "--help"])
    out = capsys.readouterr().out
    assert e.value.code == 0 and "usage: discus-jax explore" in out
    for flag in ("--run", "--port", "--host", "--no-browser"):
        assert flag in out
