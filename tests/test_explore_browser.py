"""``discus-jax explore`` in a real browser: Debian's chromium, headless, driven by selenium.

The server is the command itself (``python -m discus_jax.cli explore --no-browser --port 0
--run tests/data/explore_run``, a run folder of ``discus-jax optimize --preset quick``);
the browser is /usr/bin/chromium through /usr/bin/chromedriver (apt packages ``chromium``
and ``chromium-driver``; .ci/run installs them), never a downloaded one. Without them the
tests are skipped, except under CI, where they fail.

The tests print the start-up time and the response times (median and 95th percentile of
30 slider moves: input to distance and views drawn, and to the F2 figures). With
``DISCUS_JAX_SCREENSHOTS=DIR`` the screenshots go to DIR (docs/img for the docs), else to
a temporary folder.
"""

import json
import os
import platform
import queue
import re
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from discus_jax.cli import main

CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
RUN = Path(__file__).parent / "data" / "explore_run"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",  # software WebGL for the 3-D view, without the deprecation warning
]


def _why_not():
    for path in (CHROMIUM, DRIVER):
        if not os.access(path, os.X_OK):
            return f"{path} missing (apt-get install -y chromium chromium-driver)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium missing (pip install -e '.[test]')"
    return None


WHY_NOT = _why_not()
pytestmark = pytest.mark.skipif(WHY_NOT is not None and not os.environ.get("CI"), reason=str(WHY_NOT))


@pytest.fixture(scope="module")
def server():
    if WHY_NOT is not None:
        pytest.fail(f"CI installs the browser (.ci/run), but: {WHY_NOT}")
    cmd = [sys.executable, "-m", "discus_jax.cli", "explore", "--no-browser", "--port", "0", "--run", str(RUN)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(s) for s in proc.stdout], daemon=True).start()  # pyright: ignore
    out, url = [], None
    try:
        while url is None:
            try:
                line = lines.get(timeout=max(1.0, 1200 - (time.perf_counter() - t0)))
            except queue.Empty:
                pytest.fail("the server did not say ready in 20 min:\n" + "".join(out))
            out.append(line)
            if m := re.search(r"ready in ([\d.]+) s: (http://\S+)", line):
                url = m.group(2)
            elif proc.poll() is not None:
                pytest.fail("the server stopped:\n" + "".join(out))
        print(f"\nstart-up of discus-jax explore --no-browser until ready: {time.perf_counter() - t0:.1f} s")
        print("".join(out), end="")
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="module")
def driver(server):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    profile = tempfile.TemporaryDirectory()
    for f in FLAGS + [f"--user-data-dir={profile.name}", "--window-size=1500,1300"]:
        opts.add_argument(f)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(DRIVER), options=opts)
    d.set_script_timeout(60)
    d.get(server)
    wait(d, "return document.body.dataset.throwSeq >= 1 && document.body.dataset.robustSeq >= 1", 300)
    yield d
    d.quit()
    profile.cleanup()


CONSOLE: list = []
# Chromium logs every 4xx answer as a network error; these are the ones the tests ask for
# (an out-of-range value: 422; the malformed POST: 400). Anything else is an error of the page.
ASKED_FOR = re.compile(
    r"^http://[\d.:]+/api/(throw|robustness|sensitivity) - Failed to load resource: the server responded with a "
    r"status of (400 \(Bad Request\)|422 \(Unprocessable Entity\))$"
)


def console(d):
    """Browser console errors so far (SEVERE), but for the 4xx answers the tests ask for."""
    for e in d.get_log("browser"):
        if e["level"] == "SEVERE" and not (e.get("source") == "network" and ASKED_FOR.match(e["message"])):
            CONSOLE.append(e)
    return CONSOLE


def wait(d, js, timeout=120.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        v = d.execute_script(js)
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for: {js}")


def settle(d, timeout=300.0):
    """Wait until the page has drawn the answers to its latest input (throw and F2 figures)."""
    js = "const s = window.explore.state.seq, b = document.body.dataset; return +b.throwSeq >= s && +b.robustSeq >= s"
    wait(d, js, timeout)


def type_into(d, element_id, text):
    el = d.find_element("id", element_id)
    el.clear()
    el.send_keys(text)
    settle(d)


def screenshot(d, name, height=1300):
    folder = Path(os.environ.get("DISCUS_JAX_SCREENSHOTS") or tempfile.mkdtemp())
    folder.mkdir(parents=True, exist_ok=True)
    d.set_window_size(1500, height)
    time.sleep(1.0)
    d.save_screenshot(str(folder / name))
    print(f"screenshot {folder / name}")


def cli(capsys, *argv):
    capsys.readouterr()
    rc = main(list(argv))
    return rc, capsys.readouterr()


def views(d):
    return d.execute_script(
        "return JSON.stringify(['view3d', 'view_top', 'view_side'].map(id => document.getElementById(id).data[0]))"
    )


def test_gamma_40_shows_the_distance_of_simulate(driver, capsys):
    rc, out = cli(capsys, "simulate", "--gamma", "40", "--json")
    assert rc == 0
    ref = json.loads(out.out)["distance_m"]
    driver.find_element("id", "reset_table2").click()
    settle(driver)
    type_into(driver, "gamma", "40")
    assert driver.execute_script("return window.explore.state.design.gamma") == 40
    shown = float(driver.find_element("id", "distance").text)
    print(f"\n#distance {shown:.2f} m; discus-jax simulate --gamma 40: {ref:.4f} m")
    assert abs(shown - ref) <= 0.01
    assert float(driver.find_element("id", "f2").text) > 0
    wait(driver, "return document.querySelectorAll('#sensitivity tbody tr .bar').length === 14 * 3", 600)
    screenshot(driver, "explore.png")


def test_out_of_range_shows_the_librarys_message(driver, capsys):
    rc, out = cli(capsys, "simulate", "--gamma", "200")
    assert rc == 2
    message = out.err.strip().splitlines()[-1].removeprefix("discus-jax simulate: error: ")
    type_into(driver, "gamma", "200")
    box = driver.find_element("id", "input_error")
    assert box.is_displayed() and box.text == message
    assert driver.find_element("id", "gamma").get_attribute("aria-invalid") == "true"
    type_into(driver, "gamma", "40")
    assert not box.is_displayed()


def test_front_has_one_mark_per_member(driver):
    rows = len(RUN.joinpath("pareto.csv").read_text().strip().splitlines()) - 1
    marks = driver.find_elements("css selector", "#front [data-member]")
    assert [m.get_attribute("data-member") for m in marks] == [str(k) for k in range(rows)]


def test_clicking_a_member_changes_the_views(driver, server):
    from selenium.webdriver.common.action_chains import ActionChains

    meta = json.load(urllib.request.urlopen(server + "api/meta"))
    members = meta["run"]["members"]
    k = int(np.argmax([m["distance_m"] for m in members]))  # the longest member, far from the shown design
    before, dist_before = views(driver), driver.find_element("id", "distance").text
    mark = driver.find_element("css selector", f'#front [data-member="{k}"]')
    ActionChains(driver).move_to_element(mark).click().perform()
    wait(driver, f"return window.explore.state.selected === {k}", 30)
    settle(driver)
    after = views(driver)
    assert after != before
    assert float(driver.find_element("id", "gamma").get_attribute("value")) == pytest.approx(
        members[k]["design"]["gamma"], abs=0.06
    )
    req = urllib.request.Request(
        server + "api/throw",
        json.dumps({"design": members[k]["design"]}).encode(),
        {"Content-Type": "application/json"},
    )
    ref = json.load(urllib.request.urlopen(req))
    shown = driver.find_element("id", "distance").text
    assert shown != dist_before and float(shown) == pytest.approx(ref["distance_m"], abs=0.006)
    assert driver.find_element("css selector", f'#front [data-member="{k}"]').get_attribute("data-selected") == "true"
    screenshot(driver, "explore_front.png", height=1500)


def test_malformed_post_gets_a_json_error_and_the_server_goes_on(driver):
    js = """const done = arguments[arguments.length - 1];
    fetch('/api/throw', {method: 'POST', headers: {'Content-Type': 'application/json'}, body: '{"design": {'})
      .then(async r => [r.status, r.headers.get('Content-Type'), await r.json()])
      .then(async a => { const m = await fetch('/api/meta'); done([...a, m.status]); })
      .catch(e => done(['failed', String(e)]));"""
    status, ctype, body, meta_status = driver.execute_async_script(js)
    assert status == 400 and ctype.startswith("application/json") and "not JSON" in body["error"]
    assert meta_status == 200


def cpu_model() -> str:
    """The CPU model and its widest vector ISA, from /proc/cpuinfo (for the recorded figures)."""
    model, flags = platform.machine(), set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, val = line.partition(":")
            if key.strip() == "model name" and model == platform.machine():
                model = val.strip()
            elif key.strip() in ("flags", "Features") and not flags:
                flags = set(val.split())
    except OSError:
        pass
    isa = next((i for i in ("avx512f", "avx2", "asimd") if i in flags), "vector ISA unknown")
    return f"{model} ({isa})"


RESPONSE_STARTS = {"table2": "Table 2's design", "member0": "the front's member 0"}


def record_response_times(start: str, row: dict) -> None:
    """With ``DISCUS_JAX_RESPONSE_TIMES=DIR`` set, keep this start's figures in ``DIR/explore_response.json``
    and write the table ``DIR/explore_response.md`` (docs/explore.md includes
    ``benchmarks/results/explore_response.md``)."""
    folder = os.environ.get("DISCUS_JAX_RESPONSE_TIMES")
    if not folder:
        return
    path = Path(folder) / "explore_response.json"
    res = json.loads(path.read_text()) if path.is_file() else {}
    res[start] = row
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(res, indent=2) + "\n")
    lines = [
        "| design, γ 32-44° | load average | slider -> distance and views: median / 95th pct (server) "
        "| slider -> F2 figures: median / 95th pct (server) | machine |",
        "|---|---:|---:|---:|---|",
    ]
    for k in RESPONSE_STARTS:
        if k in res:
            r = res[k]
            lines.append(
                f"| {RESPONSE_STARTS[k]} | {r['load']:.1f} | {r['throw'][0]:.0f} / {r['throw'][1]:.0f} ms "
                f"({r['throw'][2]:.0f} ms) | {r['robust'][0]:.0f} / {r['robust'][1]:.0f} ms ({r['robust'][2]:.0f} ms) "
                f"| {r['machine']}, {r['date']} |"
            )
    lines += [
        "",
        "`DISCUS_JAX_RESPONSE_TIMES=benchmarks/results pytest -s -n0 tests/test_explore_browser.py -k response`",
    ]
    (Path(folder) / "explore_response.md").write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("start", list(RESPONSE_STARTS))
def test_response_times(driver, start):
    """30 slider moves of the release angle from Table 2's design or the front's member 0: input ->
    distance and views drawn, and -> F2 figures."""
    if start == "table2":
        driver.find_element("id", "reset_table2").click()
    else:
        from selenium.webdriver.common.action_chains import ActionChains

        ActionChains(driver).move_to_element(
            driver.find_element("css selector", '#front [data-member="0"]')
        ).click().perform()
        wait(driver, "return window.explore.state.selected === 0", 30)
    settle(driver)
    moves = np.linspace(32.0, 44.0, 30)
    js = """const s = document.getElementById('gamma_slider'); s.value = arguments[0];
    s.dispatchEvent(new Event('input')); return window.explore.state.seq;"""
    # the sensitivity (seconds of work once the design rests 1.5 s) is held back, so that the
    # slider's answers are timed alone; it would share the two cores with them
    driver.execute_script("window.explore.holdSensitivity = true")
    wait(driver, "return !window.explore.chan.sens.busy", 600)
    n0 = driver.execute_script("return [window.explore.stats.throw.length, window.explore.stats.robust.length]")
    for g in moves:
        driver.execute_script(js, float(g))
        settle(driver)
    driver.execute_script("window.explore.holdSensitivity = false")
    stats = driver.execute_script("return window.explore.stats")
    t, r = np.array(stats["throw"][n0[0] :]), np.array(stats["robust"][n0[1] :])
    ts, rs = np.array(stats["server"]["throw"][n0[0] :]), np.array(stats["server"]["robust"][n0[1] :])
    assert len(t) == len(r) == 30
    load = os.getloadavg()[0]
    print(
        f"\nslider -> distance and views drawn: median {np.median(t):.0f} ms, 95th percentile {np.percentile(t, 95):.0f} ms "
        f"(server {np.median(ts):.0f} ms)\nslider -> F2 figures: median {np.median(r):.0f} ms, 95th percentile "
        f"{np.percentile(r, 95):.0f} ms (server {np.median(rs):.0f} ms); 30 moves, load average {load:.2f}"
    )
    pc = lambda a: [float(np.median(a)), float(np.percentile(a, 95))]  # noqa: E731
    record_response_times(
        start,
        {
            "load": load,
            "throw": pc(t) + [float(np.median(ts))],
            "robust": pc(r) + [float(np.median(rs))],
            "machine": f"{cpu_model()}, {os.cpu_count()} cores",
            "date": time.strftime("%Y-%m-%d"),
        },
    )
    # not the 150 / 500 ms targets (they depend on the machine's load), but no recompilation per move
    assert np.median(t) < 2000 and np.median(r) < 4000


def test_refine_button_shows_before_and_after(driver):
    for name in ("i_t", "mass", "d_fca", "r_mr", "thk", "w"):
        driver.find_element("id", f"{name}_fixed").click()
    driver.find_element("id", "refine").click()
    assert driver.find_element("id", "refine").get_attribute("disabled") is not None  # busy
    status = wait(
        driver, "const s = document.getElementById('refine_status').textContent; return s.startsWith('done') && s", 1200
    )
    settle(driver)
    text = driver.find_element("id", "refine_result").text
    print(f"\nrefine: {status}\n{text}")
    for row in ("distance [m]", "expected legal distance [m]", "robustness F2 [m]", "foul fraction [%]", "before"):
        assert row in text
    changed = driver.find_element("id", "refine_changed").text
    assert "release" in changed and "mass" not in changed  # the kept variables did not change
    names = driver.execute_script("return document.getElementById('view_top').data.map(t => t.name)")
    assert "before" in names  # the throw before, dashed, beside the one after
    assert driver.find_element("id", "refine").get_attribute("disabled") is None


def test_no_errors_in_the_browser_console(driver):
    assert console(driver) == []
    assert driver.execute_script("return window.explore.stats.errors") == []
