"""report.html without a browser: what the page says, that it is self-contained, escaped and fast."""

from __future__ import annotations

import json
import re
import time
from types import SimpleNamespace

import numpy as np
import pytest
from report_helpers import mixed_scenario, nominal_of, synthetic_trace

from barrierplan.controllers.safety_filter import FilterStatus
from barrierplan.report import data as rdata
from barrierplan.report import figures, html
from barrierplan.report import interactive as ia

CYCLE = ["xi_77_22", "xi_22_59", "xi_59_16", "xi_16_16", "xi_16_59", "xi_59_6"]


def _outcome(trace=None, summary=None, nominal=None, waypoints=None, abstraction=None, extra=None):
    return SimpleNamespace(summary=summary or {}, trace=trace, nominal_trace=nominal,
                           waypoints=waypoints, abstraction=abstraction, extra=extra or {})


def _summary(**kw):
    s = {"command": "run", "scenario": "mixed", "realizable": True, "min_h0": 0.0143,
         "target_visits": {"t1": 2}, "filter_status_counts": {"0": 1700, "1": 300, "3": 1},
         "policy_cycle": CYCLE * 3, "checks": {"min_h0_nonnegative": {"ok": True, "detail": "min h0 = 0.0143"}}}
    s.update(kw)
    return s


def _write(tmp_path, *, sc=None, trace=True, interactive=None, **kw):
    sc = sc or mixed_scenario()
    tr = synthetic_trace() if trace is True else trace
    kw.setdefault("summary", _summary())
    if tr is not None:
        figures.write_figures(tmp_path, tr, sc, targets=("t1",), summary=kw["summary"])
    path = html.write_report(tmp_path, sc, _outcome(trace=tr, **kw), interactive=interactive)
    return path.read_text(encoding="utf-8")


def _page_data(doc):
    m = re.search(r'<script type="application/json" id="bp-data">(.*?)</script>', doc, re.S)
    assert m, "no data block"
    return json.loads(m.group(1))


def test_filter_status_names_match_the_controllers_enum():
    assert rdata.FILTER_STATUS_NAMES == {int(s): s.name.lower() for s in FilterStatus}


def test_filter_status_counts_are_shown_by_name(tmp_path):
    doc = _write(tmp_path, interactive=False)
    section = doc[doc.index("id=filter"):doc.index("id=figures")]
    for name, count in (("inactive", 1700), ("active", 300), ("degenerate", 1)):
        assert re.search(rf"<th>{name}</th><td>{count}</td>", section), name
    summary = doc[doc.index("id=summary"):]
    assert "inactive: 1700" in summary and '"0"' not in summary and "0: 1700" not in summary


def test_the_policy_cycle_is_shown_once(tmp_path):
    doc = _write(tmp_path, interactive=False)
    section = doc[doc.index("id=cycle"):doc.index("id=filter")]
    for state in CYCLE:
        assert section.count(state) == 1, state
    assert "3 times" in section


def test_cycle_period():
    assert rdata.cycle_period(list("abcabcabc")) == (list("abc"), 3)
    assert rdata.cycle_period(list("abcab")) == (list("abcab"), 1)
    assert rdata.cycle_period([]) == ([], 1)


@pytest.mark.parametrize("flag", [{"use_barrier": False}, {"no_barrier_run": True}])
def test_no_barrier_runs_are_labelled_on_the_page(tmp_path, flag):
    if ia.plotly_js() is None:
        pytest.skip("plotly is not installed (pip install 'barrierplan[report]')")
    doc = _write(tmp_path, summary=_summary(**flag))
    assert re.search(r"<title>[^<]*NO BARRIER</title>", doc)
    assert "id=bp-no-barrier" in doc
    d = _page_data(doc)
    names = [t.get("name", "") for t in d["scene"]["data"]] + [t.get("name", "") for t in d["plots"]["data"]]
    assert any(n.startswith("flown path") and "no barrier" in n for n in names), names
    assert any(n.startswith("h0") and "no barrier" in n for n in names), names


def test_barrier_runs_are_not_labelled_no_barrier(tmp_path):
    doc = _write(tmp_path, interactive=False, summary=_summary(use_barrier=True))
    assert "NO BARRIER" not in doc


def test_the_page_is_self_contained(tmp_path):
    doc = _write(tmp_path)
    for tag in re.findall(r"<(?:img|script|link|iframe)\b[^>]*>", doc):
        m = re.search(r"\b(?:src|href)\s*=\s*['\"]?([^'\" >]+)", tag)
        if m:
            assert m.group(1).startswith("data:"), f"external resource in {tag[:120]}"
    assert doc.count("<img src='data:image/png;base64,") == 3  # Figs. 5-7
    assert "src='figures/" not in doc


def test_static_report_without_plotly_says_how_to_get_the_interactive_one(tmp_path, monkeypatch):
    monkeypatch.setattr(ia, "plotly_js", lambda: None)
    doc = _write(tmp_path)
    assert 'pip install "barrierplan[report]"' in html_unescape(doc)
    assert "id=bp-static-note" in doc and "bp-data" not in doc and "Plotly.newPlot" not in doc
    assert doc.count("<img src='data:image/png;base64,") == 3


def html_unescape(s):
    import html as _h

    return _h.unescape(s)


def test_decimation_keeps_every_dip_and_the_minimum_exactly():
    rng = np.random.default_rng(1)
    n = 30_001
    h0 = 3 + 0.1 * rng.standard_normal(n)
    dips = np.sort(rng.choice(n, 60, replace=False))
    dips = dips[np.diff(dips, prepend=-100) > 20]  # one dip per neighbourhood
    h0[dips] = -1.0 - rng.random(len(dips))
    idx = rdata.decimate(n, 3000, keep_min=[h0])
    assert len(idx) <= 3000 and idx[0] == 0 and idx[-1] == n - 1
    assert np.all(np.diff(idx) > 0)
    assert int(np.argmin(h0)) in idx
    assert set(dips.tolist()) <= set(idx.tolist()), "a dip of h0 was dropped"
    assert len(rdata.decimate(500, 3000, keep_min=[h0[:500]])) == 500


def test_a_300_s_trace_is_decimated_and_written_fast(tmp_path):
    tr = synthetic_trace(n=30_001, duration=300.0, dip_at=0.6173)
    k = int(np.argmin(tr.h0))
    flight = ia.flight_data(tr, mixed_scenario(), nominal_trace=nominal_of(tr))
    assert len(flight["t"]) <= ia.MAX_POINTS
    j = flight["min_h0_index"]
    assert flight["h0"][j] == float(tr.h0[k]) and flight["t"][j] == float(tr.t[k])
    t0 = time.perf_counter()
    doc = html.write_report(tmp_path, mixed_scenario(), _outcome(trace=tr, nominal=nominal_of(tr),
                                                                  summary=_summary())).read_text()
    assert time.perf_counter() - t0 < 5.0
    if ia.plotly_js() is not None:
        d = _page_data(doc)
        assert len(d["flight"]["t"]) <= ia.MAX_POINTS
        assert d["flight"]["min_h0"] == float(tr.h0[k])


EVIL = "<script>window.__bp_pwned = 1</script><b>bold</b> & \"q\""


def test_names_are_escaped_everywhere(tmp_path):
    raw = dict(__import__("tomllib").loads(__import__("report_helpers").MIXED_TOML))
    raw["regions"][1]["name"] = EVIL  # scenario names are a safe set; region names are text
    raw["regions"][2]["name"] = "<img src=x onerror=alert(1)>"
    raw["regions"][2]["labels"] = ["t1"]
    from barrierplan import scenario as scenario_mod

    sc = scenario_mod.from_dict(raw, source="evil")
    doc = _write(tmp_path, sc=sc)
    assert "<script>window.__bp_pwned" not in doc
    assert "<img src=x" not in doc
    assert "&lt;script&gt;window.__bp_pwned = 1&lt;/script&gt;" in doc
    if ia.plotly_js() is not None:
        d = _page_data(doc)
        names = [t for tr in d["scene"]["data"] for t in (tr.get("text") or []) if isinstance(t, str)]
        assert any("<\u200bimg src=x" in t for t in names), "3-D labels must break tags, not escape"
        hovers = [tr.get("hovertext", "") for tr in d["scene"]["data"] if tr.get("type") == "mesh3d"]
        assert any(h.startswith("&lt;img src=x") for h in hovers)


def test_script_json_cannot_close_its_script_element():
    text = ia.script_json({"a": "</script><script>alert(1)</script>", "b": "&amp;"})
    assert "<" not in text and ">" not in text and "&" not in text
    assert json.loads(text) == {"a": "</script><script>alert(1)</script>", "b": "&amp;"}


def test_scene_draws_polytopes_and_the_tube(tmp_path):
    sc = mixed_scenario()
    cats = {r.name: "other" for r in sc.regions}
    flight = ia.flight_data(synthetic_trace(), sc)
    fig, dyn = ia.scene_figure(sc, cats, flight=flight)
    meshes = [t for t in fig["data"] if t["type"] == "mesh3d" and "labels:" in t.get("hovertext", "")]
    assert len(meshes) == len(sc.regions)
    wedge = next(t for t in meshes if t["hovertext"].startswith("wedge"))
    assert len(wedge["x"]) == 6 and len(wedge["i"]) == 8  # a triangular prism
    assert any(t["type"] == "mesh3d" and "tube" in t["name"] for t in fig["data"])
    assert {"vehicle", "ball", "wind", "trail"} <= set(dyn)
    ratio = fig["layout"]["scene"]["aspectratio"]
    assert (ratio["x"], ratio["y"], ratio["z"]) == pytest.approx((1.0, 0.75, 0.25))


def test_unrealizable_page_shows_the_diagnosis_and_the_map(tmp_path):
    sc = mixed_scenario()
    grid = np.zeros((8, 6), bool)
    plan_map = {"waypoints": np.array([[5.0, 12.0, 5.0], [20.0, 25.0, 5.0], [30.0, 5.0, 5.0]]),
                "edges": np.array([[0, 1]]), "components": np.array([1, 1, 2]), "voxel_lower": np.zeros(3),
                "voxel_m": 5.0, "reachable_xy": grid, "blocked_xy": grid, "free_xy": grid}
    figures.plot_plan_map(tmp_path / "figures" / "plan.png" if (tmp_path / "figures").mkdir() is None else None,
                          sc, plan_map, targets=("t1",), highlight=("t1",))
    s = {"command": "run", "realizable": False,
         "diagnosis": {"kind": "geometry", "message": "geometry: t1 is <enclosed>", "regions": ["t1"], "blockers": []}}
    doc = html.write_report(tmp_path, sc, _outcome(summary=s, extra={"plan_map": plan_map},
                                                   waypoints=plan_map["waypoints"])).read_text()
    assert "Diagnosis: geometry" in doc and "t1 is &lt;enclosed&gt;" in doc
    assert doc.count("<img src='data:image/png;base64,") == 1
    if ia.plotly_js() is not None:
        d = _page_data(doc)
        names = [t.get("name", "") for t in d["scene"]["data"]]
        assert "roadmap joined to the start" in names and "other roadmap waypoints" in names
        assert "flight" not in d


def test_the_report_imports_nothing_else_of_barrierplan():
    """The report draws the plain data it is handed; it must not reach into the pipeline."""
    import ast
    from pathlib import Path

    root = Path(html.__file__).parent
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("barrierplan"):
                assert node.module.startswith("barrierplan.report"), (path.name, node.module)
            elif isinstance(node, ast.ImportFrom) and node.level:
                assert node.level == 1, (path.name, node.module)
            elif isinstance(node, ast.Import):
                for a in node.names:
                    assert not a.name.startswith("barrierplan") or a.name.startswith("barrierplan.report"), \
                        (path.name, a.name)


def test_a_diverged_flight_with_nan_still_gets_a_report(tmp_path):
    tr = synthetic_trace()
    for name in ("position", "h0", "h1"):
        a = np.asarray(getattr(tr, name), float).copy()
        a[1500:] = np.nan
        setattr(tr, name, a)
    doc = _write(tmp_path, trace=tr)
    if ia.plotly_js() is not None:
        d = _page_data(doc)  # strict JSON: NaN became null
        assert d["flight"]["h0"][-1] is None and d["flight"]["min_h0"] == pytest.approx(0.0143)
    tr.h0[:] = np.nan
    _write(tmp_path, trace=tr)
