"""The campaign's report.html from a synthetic campaign folder (no flight, no browser)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from barrierplan.report import campaign as rc
from barrierplan.report import interactive as ia


def make_campaign(folder, n=40, *, parquet=False, replay=True):
    rng = np.random.default_rng(0)
    fam = np.where(np.arange(n) % 2, "worst_case", "random")
    min_h0 = np.where(fam == "worst_case", 0.0143 + 0.2 * rng.random(n), 1 + 2 * rng.random(n))
    min_h0[13] = 0.0143
    cols = {
        "run": np.arange(n), "family": fam, "min_h0": min_h0, "t_min_h0": 60 + rng.random(n),
        "min_h1": min_h0 * 1.3, "final_h0": min_h0 + 3, "max_deviation": 2 - min_h0 / 4,
        "clearance": 5 + rng.random(n), "obstacle_samples": np.zeros(n, np.int64),
        "faults": np.zeros(n, np.int64), "all_finite": np.ones(n, bool), "max_disturbance": np.full(n, 30.0),
        "wind_peak": np.full(n, 30.0), "barrier_active_fraction": rng.random(n), "max_slack": np.zeros(n),
        "samples": np.full(n, 30001), "status_counts": np.tile([20000, 10001, 0, 0], (n, 1)),
        "entries": np.tile([3, 3, 3, 0], (n, 1)), "ev_bits": -np.ones((n, 4096), np.int64),
        "wind_gust_amplitude": 30 * rng.random(n), "wind_gust_direction_x": -np.ones(n),
        **{f"x0_{j}": rng.random(n) for j in range(12)},
    }
    cols["clearance"][7] = 0.42
    if parquet:
        pa = pytest.importorskip("pyarrow")
        import pyarrow.parquet as pq

        (folder / "runs.parquet").mkdir(parents=True)
        arrays = {k: (pa.array(v.tolist()) if v.ndim == 2 else pa.array(v)) for k, v in cols.items()}
        pq.write_table(pa.table(arrays), folder / "runs.parquet" / "chunk-00000.parquet")
    else:
        (folder / "runs.npz").mkdir(parents=True)
        half = n // 2  # two chunks, written out of order on purpose
        np.savez(folder / "runs.npz" / "chunk-00001.npz", **{k: v[half:] for k, v in cols.items()})
        np.savez(folder / "runs.npz" / "chunk-00000.npz", **{k: v[:half] for k, v in cols.items()})
    summary = {
        "command": "campaign", "scenario": "<script>window.__bp_pwned=1</script>", "specification": "G !obstacle & GF t1",
        "runs_requested": n, "runs": n, "complete": True, "wind": "both", "duration_s": 300.0,
        "min_h0": {"value": 0.0143, "run": 13, "family": "worst_case", "t_s": 61.2}, "min_h1": "inf",
        "max_deviation_m": 1.957, "epsilon": 2.0, "min_clearance_m": 0.42,
        "obstacle_hits": {"runs": 0, "samples": 0, "runs_list": []},
        "mission": {"holds": n, "violations": 0, "undecided_too_short": 0, "violating_runs": []},
        "qp": {"status_counts": {"inactive": 800000, "active": 400040, "infeasible": 0, "degenerate": 0}},
        "checks": {"no_obstacle_hits": {"ok": True, "detail": "0 runs"}}, "ok": True,
    }
    if replay:
        summary["falsification"] = {"method": "cma", "evaluations": 16, "min_h0": 1.79, "t_min_h0": 62.0,
                                    "replay": {"exit_code": 0, "min_h0": 1.8, "failed_checks": []}}
        (folder / "worst_case").mkdir(parents=True)
        (folder / "worst_case" / "report.html").write_text("<!doctype html><title>replay</title>")
    (folder / "campaign.json").write_text(json.dumps(summary))
    return cols


def _data(doc):
    m = re.search(r'<script type="application/json" id="bp-data">(.*?)</script>', doc, re.S)
    return json.loads(m.group(1)) if m else None


def test_read_runs_joins_chunks_in_run_order_without_the_event_columns(tmp_path):
    make_campaign(tmp_path)
    cols = rc.read_runs(tmp_path)
    assert cols["run"].tolist() == list(range(40))
    assert not any(k.startswith("ev_") for k in cols)
    assert cols["status_counts"].shape == (40, 4)


def test_read_runs_reads_parquet(tmp_path):
    make_campaign(tmp_path, parquet=True)
    cols = rc.read_runs(tmp_path)
    assert cols["run"].tolist() == list(range(40)) and cols["entries"].shape == (40, 4)
    assert not any(k.startswith("ev_") for k in cols)


def test_worst_runs_are_one_click_away(tmp_path):
    make_campaign(tmp_path)
    doc = rc.write_campaign_report(tmp_path).read_text()
    table = doc[doc.index("id=bp-worst"):]
    # the lowest min h0 (run 13) comes first; the least clearance (run 7) is listed too
    links = re.findall(r"<a href='#run-(\d+)'", table)
    assert links[0] == "13" and "7" in links
    for run in links:
        assert f"<details id='run-{run}'>" in doc  # the link opens the run's parameters
    details = doc[doc.index("<details id='run-13'>"):]
    details = details[:details.index("</details>")]
    assert "x0" in details and "gust_amplitude" in details and "inactive" in details
    assert "href='worst_case/report.html'" in doc
    assert "<script>window.__bp_pwned" not in doc and "&lt;script&gt;window.__bp_pwned" in doc
    assert re.search(r"<img src='data:image/png;base64,", doc) is None  # no figure in this folder


def test_interactive_part_has_histograms_with_their_runs(tmp_path):
    if ia.plotly_js() is None:
        pytest.skip("plotly is not installed (pip install 'barrierplan[report]')")
    make_campaign(tmp_path)
    d = _data(rc.write_campaign_report(tmp_path).read_text())
    hist = d["hist"]["min_h0"]
    assert sum(sum(f["counts"]) for f in hist["families"]) == 40
    first = [f for f in hist["families"] if f["family"] == "worst_case"][0]
    assert first["runs"][0][0] == 13  # the worst run of the lowest bar first
    assert len(d["runs"]) == 40 and d["runs"][13]["min_h0"] == pytest.approx(0.0143)
    assert d["runs"][13]["qp_status"] == {"inactive": 20000, "active": 10001, "infeasible": 0, "degenerate": 0}


def test_static_campaign_report_without_plotly(tmp_path, monkeypatch):
    monkeypatch.setattr(ia, "plotly_js", lambda: None)
    make_campaign(tmp_path, replay=False)
    doc = rc.write_campaign_report(tmp_path).read_text()
    assert "id=bp-static-note" in doc and "barrierplan[report]" in doc and _data(doc) is None
    assert "<details id='run-13'>" in doc and "worst_case/report.html" not in doc


def test_command_line_entry_point(tmp_path):
    make_campaign(tmp_path, n=20)
    out = subprocess.run([sys.executable, "-m", "barrierplan.report.campaign", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "report.html").exists()
    bad = subprocess.run([sys.executable, "-m", "barrierplan.report.campaign", str(tmp_path / "nope")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "campaign.json" in bad.stderr
