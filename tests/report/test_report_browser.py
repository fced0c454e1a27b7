"""The reports in a real browser: headless Chromium opens the pages the CLI wrote.

Four kinds of folder are made once for the module by the command line itself: the paper's
mission (``run``, 300 s), an unrealizable mission, a ``fly --no-barrier`` flight on a scenario
whose names carry ``<script>`` (one flight for both: each page costs seconds of software
rendering), and a small campaign. Each page must load with no
console error and no network request, draw its 3-D scene and its plots (non-blank
screenshots), let the slider change the displayed time, and show every name as text.

Needs Debian's ``chromium`` and ``chromium-driver``, ``selenium`` and ``plotly``
(``pip install "barrierplan[report]" selenium``); skipped with the reason when one is missing,
or failed instead when ``BARRIERPLAN_REQUIRE_BROWSER=1`` (CI).
Set ``BARRIERPLAN_REPORT_SHOTS=DIR`` to keep the screenshots.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from cli_runner import EXAMPLES, ROOT, run_cli


def _find(names, extra=()):
    for n in names:
        p = shutil.which(n)
        if p:
            return p
    for p in extra:
        if Path(p).exists():
            return p
    return None


CHROMIUM = os.environ.get("BARRIERPLAN_CHROMIUM") or _find(
    ["chromium", "chromium-browser", "google-chrome"], ["/usr/lib/chromium/chromium"])
DRIVER = os.environ.get("BARRIERPLAN_CHROMEDRIVER") or _find(
    ["chromedriver"], ["/usr/lib/chromium/chromedriver"])
#: CI sets BARRIERPLAN_REQUIRE_BROWSER=1 so that a missing browser fails instead of skipping.
REQUIRED = os.environ.get("BARRIERPLAN_REQUIRE_BROWSER", "") not in ("", "0")


def _missing(reason):
    if REQUIRED:
        pytest.fail(f"{reason}; BARRIERPLAN_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


try:
    import selenium  # noqa: F401
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
except ImportError:
    _missing("selenium is not installed (pip install selenium)")
if CHROMIUM is None:
    _missing("no Chromium found (apt-get install chromium)")
if DRIVER is None:
    _missing("no chromedriver found (apt-get install chromium-driver)")
try:
    import plotly  # noqa: F401
except ImportError:
    _missing('plotly is not installed: the interactive report needs it (pip install "barrierplan[report]")')
from PIL import Image  # noqa: E402  (matplotlib's dependency)

# Scenario names are restricted to a safe set (they name the output folder); region names are
# free text, so the markup rides on them.
ESCAPE_TOML = """
name = "escape"
specification = "G !obstacle & GF t1"
duration = 20.0
[workspace]
lower = [0.0, 0.0, 0.0]
upper = [30.0, 30.0, 10.0]
[[regions]]
name = "<img src=x onerror=\\"window.__bp_pwned = 2\\">"
lower = [12.0, 12.0, 0.0]
upper = [16.0, 18.0, 10.0]
labels = ["obstacle"]
[[regions]]
name = "<script>window.__bp_pwned = 3</script>"
lower = [22.0, 22.0, 2.0]
upper = [28.0, 28.0, 8.0]
labels = ["t1"]
[[regions]]
name = "<script>window.__bp_pwned = 1</script><b>bold</b> & \\"quoted\\" $x$"
lower = [2.0, 22.0, 2.0]
upper = [6.0, 26.0, 6.0]
labels = ["zone"]
[start]
position = [3.0, 3.0, 5.0]
"""
ESCAPE_NAME = '<script>window.__bp_pwned = 1</script><b>bold</b> & "quoted" $x$'
ESCAPE_REGIONS = ('<img src=x onerror="window.__bp_pwned = 2">', "<script>window.__bp_pwned = 3</script>")

ALL = ("paper", "unreal", "nob", "camp")


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """The output folders, made by the command line (two commands at a time: 2 cores)."""
    base = tmp_path_factory.mktemp("reports")
    (base / "escape.toml").write_text(ESCAPE_TOML, encoding="utf-8")
    jobs = {
        "paper": (("run", "--out", base / "paper"), (0,)),
        "unreal": (("run", EXAMPLES / "unrealizable.toml", "--out", base / "unreal"), (1,)),
        "nob": (("fly", base / "escape.toml", "--waypoints", "3,3,5;20,8,5;25,25,5", "--duration", "20",
                 "--no-barrier", "--out", base / "nob"), (0,)),
        # 5 s flights are too short to close the mission's cycle: exit 2 is that check's answer
        "camp": (("campaign", "--runs", "4", "--duration", "5", "--falsify", "0", "--workers", "1",
                  "--no-progress", "--out", base / "camp"), (0, 2)),
    }
    timings = {}

    def run(name):
        args, codes = jobs[name]
        t0 = time.perf_counter()
        res = run_cli(*args, timeout=900)
        timings[name] = time.perf_counter() - t0
        assert res.returncode in codes, f"{name}: exit {res.returncode}\n{res.stdout}\n{res.stderr}"
        return name

    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(run, ["paper", "camp", "unreal", "nob"]))
    camp = base / "camp"
    if not (camp / "report.html").exists():  # until `barrierplan campaign` writes it itself
        res = subprocess.run([sys.executable, "-m", "barrierplan.report.campaign", str(camp)],
                             capture_output=True, text=True, cwd=ROOT)
        assert res.returncode == 0, res.stderr
    print("\nCLI wall times [s]:", json.dumps({k: round(v, 1) for k, v in timings.items()}))
    return {name: (camp if name == "camp" else base / name) for name in ALL}


@pytest.fixture(scope="module")
def browser():
    opts = Options()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1300,1000",
              # WebGL for the 3-D scene without a GPU: SwiftShader
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    driver.set_page_load_timeout(120)
    yield driver
    driver.quit()


_LOADED: dict[str, list] = {}


def _open(browser, folder):
    """Show ``folder``'s report (loaded once per folder: loading a page draws its 3-D scene in
    software, seconds on a shared core); the console log of that first load is returned."""
    url = (Path(folder) / "report.html").resolve().as_uri()
    if browser.current_url == url and url in _LOADED:
        return _LOADED[url]
    browser.get(url)
    t0 = time.time()
    while browser.execute_script("return document.body && document.body.getAttribute('data-bp-ready')") != "1":
        assert time.time() - t0 < 60, "the page's plots did not finish drawing in 60 s"
        time.sleep(0.1)
    time.sleep(0.3)
    _LOADED[url] = browser.get_log("browser")
    return _LOADED[url]


def _shot(browser, element_id, name) -> Image.Image:
    el = browser.find_element(By.ID, element_id)
    browser.execute_script("arguments[0].scrollIntoView({block: 'start'})", el)
    time.sleep(0.3)
    png = el.screenshot_as_png
    keep = os.environ.get("BARRIERPLAN_REPORT_SHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        (Path(keep) / f"{name}.png").write_bytes(png)
    return Image.open(io.BytesIO(png)).convert("RGB")


def _non_white(img) -> float:
    a = np.asarray(img, int)
    return float((a.min(axis=2) < 235).mean())


def _reddish(img) -> int:
    a = np.asarray(img, int)
    return int(((a[..., 0] > 150) & (a[..., 1] < 150) & (a[..., 2] < 150) & (a[..., 0] - a[..., 1] > 50)).sum())


def _legend(browser, div):
    return browser.execute_script(
        f"return Array.from(document.querySelectorAll('#{div} .legendtext')).map(function (e) {{ return e.textContent; }})")


# ----------------------------------------------------------------------------- checks


def check_clean_load(browser, folder):
    logs = _open(browser, folder)
    errors = [e for e in logs if e["level"] == "SEVERE"]
    assert not errors, errors
    resources = browser.execute_script(
        "return performance.getEntriesByType('resource').map(function (e) { return e.name; })")
    assert all(r.split(":", 1)[0] in ("file", "data", "blob") for r in resources), resources


def check_scene(browser, folder, name):
    _open(browser, folder)
    size = browser.execute_script(
        "var c = document.querySelector('#bp-scene canvas'); return c ? [c.width, c.height] : null")
    assert size and size[0] > 300 and size[1] > 300, size
    img = _shot(browser, "bp-scene", f"{name}-scene")
    assert _non_white(img) > 0.05, "the 3-D scene is blank"
    assert _reddish(img) > 500, "no obstacle drawn in the 3-D scene"


def check_plots(browser, folder, name):
    _open(browser, folder)
    traces = browser.execute_script("return document.querySelectorAll('#bp-plots .scatterlayer .trace').length")
    assert traces >= 6
    img = _shot(browser, "bp-plots", f"{name}-plots")
    assert _non_white(img) > 0.02, "the time plots are blank"


def _readout(browser):
    return {k: browser.find_element(By.ID, f"bp-{k}").text for k in ("time", "h0", "h1", "dev", "wind", "filter", "mode")}


def _settle(browser, timeout=60):
    """Wait until the scene and the plots show the slider's current step."""
    t0 = time.time()
    while not browser.execute_script("var s = window.bpReport.state; return s.drawn === s.index"):
        assert time.time() - t0 < timeout, "the scene did not catch up with the slider"
        time.sleep(0.05)


def _state(browser):
    return browser.execute_script(
        "var R = window.bpReport, D = R.data, k = R.state.index;"
        "var s = document.getElementById('bp-scene'), p = document.getElementById('bp-plots');"
        "return {k: k, t: D.flight.t[k], n: D.flight.t.length, playing: R.state.playing,"
        "        vehicle_x: s.data[D.dynamic.vehicle].x[0], x: D.flight.position[0][k],"
        "        cursor: p.layout.shapes[D.cursor_shape].x0};")


def check_slider(browser, folder, playback=False):
    _open(browser, folder)
    browser.execute_script("window.bpReport.show(0)")
    _settle(browser)
    slider = browser.find_element(By.ID, "bp-slider")
    before = _readout(browser)
    assert before["time"] == "t = 0.00 s"
    slider.send_keys(Keys.END)
    _settle(browser)
    s = _state(browser)
    assert s["k"] == s["n"] - 1
    end = _readout(browser)
    assert end["time"] == f"t = {s['t']:.2f} s" != before["time"]
    assert s["vehicle_x"] == s["x"] and s["cursor"] == s["t"], s
    slider.send_keys(Keys.HOME)
    for _ in range(3):
        slider.send_keys(Keys.ARROW_RIGHT)
    _settle(browser)
    s = _state(browser)
    assert s["k"] == 3 and _readout(browser)["time"] == f"t = {s['t']:.2f} s"
    assert s["vehicle_x"] == s["x"] and s["cursor"] == s["t"], s
    # "go to min h0" lands on the trace's exact minimum (the decimation keeps it)
    browser.find_element(By.ID, "bp-min").click()
    _settle(browser)
    summary = json.loads((Path(folder) / "summary.json").read_text())
    trace = np.load(Path(folder) / "trace.npz")
    k = int(np.argmin(trace["h0"]))
    shown = _readout(browser)
    assert shown["time"] == f"t = {trace['t'][k]:.2f} s"
    assert float(shown["h0"]) == pytest.approx(summary["min_h0"], rel=1e-3)
    assert shown["mode"] and shown["filter"].split()[0] in ("inactive", "active", "infeasible", "degenerate")
    if not playback:
        return
    # playback moves the time forward, and pauses
    slider.send_keys(Keys.HOME)
    _settle(browser)
    play = browser.find_element(By.ID, "bp-play")
    play.click()
    t0 = time.time()
    while browser.execute_script("return window.bpReport.state.index") == 0:
        assert time.time() - t0 < 30, "playback did not move the time"
        time.sleep(0.2)
    if browser.execute_script("return window.bpReport.state.playing"):
        play.click()
    t0 = time.time()
    while browser.execute_script("return window.bpReport.state.playing"):
        assert time.time() - t0 < 30, "pause did not stop the playback"
        time.sleep(0.2)
    assert play.text.endswith("play")


# ----------------------------------------------------------------------------- the pages, one at a time


def test_paper_page_loads_cleanly_and_offline(browser, outputs):
    check_clean_load(browser, outputs["paper"])


def test_paper_scene_and_plots_are_drawn(browser, outputs):
    check_scene(browser, outputs["paper"], "paper")
    check_plots(browser, outputs["paper"], "paper")


def test_paper_figures_are_embedded_and_shown(browser, outputs):
    _open(browser, outputs["paper"])
    widths = browser.execute_script(
        "return Array.from(document.querySelectorAll('#figures img')).map(function (i) {"
        " return [i.src.slice(0, 22), i.complete && i.naturalWidth]; })")
    assert [w[0] for w in widths] == ["data:image/png;base64,"] * 3
    assert all(w[1] > 500 for w in widths)
    assert any("nominal only" in s for s in _legend(browser, "bp-scene"))
    assert "NO BARRIER" not in browser.title


def test_paper_slider_moves_the_vehicle_and_the_time(browser, outputs):
    check_slider(browser, outputs["paper"])


def test_unrealizable_page(browser, outputs):
    check_clean_load(browser, outputs["unreal"])
    check_scene(browser, outputs["unreal"], "unreal")
    assert "geometry" in browser.find_element(By.ID, "diagnosis").text
    assert "t2" in browser.find_element(By.CSS_SELECTOR, "p.diagnosis").text
    # the diagnosis (one long line) wraps inside the page instead of running off its edge: in
    # a <pre> it was 3,400 px wide in a 1,200 px column
    wide, column, right, page = browser.execute_script(
        "var p = document.querySelector('#diagnosis + *'); var r = p.getBoundingClientRect();"
        " return [p.scrollWidth, p.clientWidth, r.right, document.documentElement.clientWidth]")
    assert wide <= column + 1 and right <= page + 1, (wide, column, right, page)
    assert browser.execute_script(
        "var i = document.querySelector('#fig-plan img'); return i && i.complete && i.naturalWidth") > 500
    assert not browser.find_elements(By.ID, "bp-slider")
    assert "start" in _legend(browser, "bp-scene")


def test_no_barrier_page_loads_and_draws(browser, outputs):
    check_clean_load(browser, outputs["nob"])
    check_scene(browser, outputs["nob"], "nob")
    check_plots(browser, outputs["nob"], "nob")


def test_no_barrier_flight_is_labelled(browser, outputs):
    _open(browser, outputs["nob"])
    assert "NO BARRIER" in browser.title
    assert "nominal tracker alone" in browser.find_element(By.ID, "bp-no-barrier").text
    assert any(s.startswith("flown path") and "no barrier" in s for s in _legend(browser, "bp-scene"))
    assert any(s.startswith("h0") and "no barrier" in s for s in _legend(browser, "bp-plots"))


def test_names_stay_text(browser, outputs):
    _open(browser, outputs["nob"])
    assert browser.execute_script("return window.__bp_pwned") is None
    assert "escape" in browser.title
    assert browser.find_element(By.CSS_SELECTOR, "#bp-title .scenario-name").text == "escape"
    cells = [e.text for e in browser.find_elements(By.CSS_SELECTOR, "td.region-name")]
    assert set(ESCAPE_REGIONS) | {ESCAPE_NAME} <= set(cells), cells
    assert browser.execute_script("return document.querySelectorAll('img[src=\"x\"], #bp-title b').length") == 0
    scene_title = browser.execute_script("return document.querySelector('#bp-scene .gtitle').textContent")
    assert scene_title.startswith("escape — NO BARRIER"), scene_title
    # a region's hover text is its escaped name, which Plotly shows as text
    hovers = browser.execute_script(
        "return document.getElementById('bp-scene').data.filter(function (t) { return t.type === 'mesh3d'; })"
        ".map(function (t) { return t.hovertext || ''; })")
    assert any(h.startswith("&lt;script&gt;window.__bp_pwned = 3") for h in hovers)
    _shot(browser, "bp-title", "nob-title")


def test_no_barrier_slider_and_playback(browser, outputs):
    check_slider(browser, outputs["nob"], playback=True)


def test_campaign_page(browser, outputs):
    check_clean_load(browser, outputs["camp"])
    bars = browser.execute_script("return document.querySelectorAll('.hist .barlayer .point').length")
    assert bars >= 3
    img = _shot(browser, "interactive", "camp-interactive")
    assert _non_white(img) > 0.02
    # a worst run is one click away
    link = browser.find_element(By.CSS_SELECTOR, "#bp-worst a.run-link")
    run = link.get_attribute("data-run")
    summary = json.loads((outputs["camp"] / "campaign.json").read_text())
    assert int(run) == summary["min_h0"]["run"]
    link.click()
    time.sleep(0.3)
    assert browser.execute_script(f"return document.getElementById('run-{run}').open") is True
    assert browser.find_element(By.ID, "bp-run").get_attribute("data-run") == run
    assert f"run {run}" in browser.find_element(By.ID, "bp-run").text
    # clicking a histogram bar lists its runs
    bar = browser.find_element(By.CSS_SELECTOR, "#bp-hist-min_h0 .barlayer .point path")
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", bar)
    time.sleep(0.2)
    ActionChains(browser).move_to_element(bar).click().perform()  # Plotly listens above the bars
    t0 = time.time()
    while not browser.find_elements(By.CSS_SELECTOR, "#bp-bin button"):
        assert time.time() - t0 < 10, "the bar did not list its runs"
        time.sleep(0.1)
