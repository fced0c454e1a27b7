"""Campaign figures and page: histograms of min h0 (eq. 13) and clearance, the worst runs.

Algorithms return data; this module only draws it from the per-run columns of a campaign
(``plot_campaign``) and writes the folder's self-contained ``report.html`` from
``campaign.json`` and the runs table (``write_campaign_report``; also
``python -m barrierplan.report.campaign DIR``).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_COLORS = {"random": "#1f77b4", "worst_case": "#d62728"}


def plot_campaign(path, min_h0, clearance, family, *, title: str = "") -> Path:
    """Write a two-panel PNG: histograms of min h0 and of the min clearance to obstacles, per wind family.

    Parameters
    ----------
    path : path-like
        The PNG to write.
    min_h0, clearance : arrays (N,)
        Per run: the smallest logged h0 and the smallest distance to an obstacle region, m.
    family : array (N,) of str
        The wind family of each run ("random", "worst_case").
    title : str
        The figure's title (none when empty).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    min_h0, clearance, family = np.asarray(min_h0, float), np.asarray(clearance, float), np.asarray(family)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, values, label in ((axes[0], min_h0, r"min$_t\, h_0$ per run"),
                              (axes[1], clearance, "min clearance to obstacles per run [m]")):
        finite = values[np.isfinite(values)]
        bins = np.linspace(finite.min(), finite.max(), 41) if finite.size and np.ptp(finite) > 0 else 20
        for fam in sorted(set(family.tolist())):
            v = values[(family == fam) & np.isfinite(values)]
            if v.size:
                ax.hist(v, bins=bins, alpha=0.6, color=_COLORS.get(fam, "#7f7f7f"),
                        label=f"{fam} ({v.size} runs)")
        ax.axvline(0.0, color="k", lw=1.0, ls="--")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- the campaign's page

#: Per-run columns the page shows (docs/formats.md section 12); vector columns are expanded.
RUN_SCALARS = ("run", "family", "min_h0", "t_min_h0", "min_h1", "final_h0", "max_deviation", "clearance",
               "obstacle_samples", "faults", "all_finite", "max_disturbance", "wind_peak",
               "barrier_active_fraction", "max_slack", "samples")
#: How many runs at most the page carries in full (the worst by each measure are always among them).
MAX_RUNS_ON_PAGE = 5000
WORST = 10


def _chunks(folder: Path):
    pq = sorted((folder / "runs.parquet").glob("chunk-*.parquet"))
    if pq:
        return "parquet", pq
    return "npz", sorted((folder / "runs.npz").glob("chunk-*.npz"))


def read_runs(folder) -> dict[str, np.ndarray]:
    """The per-run table of a campaign folder without the event columns (``ev_*``).

    Reads ``runs.parquet/`` (needs pyarrow) or ``runs.npz/``; returns column -> array, rows
    sorted by ``run``; vector columns are (N, k) arrays.

    Parameters
    ----------
    folder : path-like
        A ``barrierplan campaign`` folder.

    Returns
    -------
    dict of str to numpy.ndarray
        Column name to values, one row per run.
    """
    folder = Path(folder)
    kind, files = _chunks(folder)
    parts: list[dict] = []
    for f in files:
        if kind == "parquet":
            import pyarrow.parquet as pq

            schema = pq.read_schema(f)
            cols = [c for c in schema.names if not c.startswith("ev_")]
            table = pq.read_table(f, columns=cols)
            part = {}
            for c in cols:
                col = table.column(c)
                values = col.to_pylist()
                part[c] = np.asarray(values) if values and isinstance(values[0], list) else col.to_numpy()
            parts.append(part)
        else:
            with np.load(f, allow_pickle=False) as z:
                parts.append({k: z[k] for k in z.files if not k.startswith("ev_")})
    if not parts:
        return {}
    keys = [k for k in parts[0] if all(k in p for p in parts)]
    out = {k: np.concatenate([np.asarray(p[k]) for p in parts]) for k in keys}
    if "run" in out:
        order = np.argsort(out["run"], kind="stable")
        out = {k: v[order] for k, v in out.items()}
    return out


def _num(v):
    """campaign.json writes inf/nan as strings; give them back as floats (None if not a number)."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return None
    return v


def _f(v, d=4) -> str:
    v = _num(v)
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.{d}g}"
    return str(v)


def _plain(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


def run_record(cols: dict, i: int) -> dict:
    """Run ``i``'s row as plain values: scalars, the initial state, the wind's parameters, QP statuses.

    Parameters
    ----------
    cols : dict of str to numpy.ndarray
        The runs table (:func:`read_runs`).
    i : int
        Row index.

    Returns
    -------
    dict
        JSON-ready: the run's scalars (h0 dimensionless, distances in m, times in s), ``x0``,
        ``wind``, ``qp_status`` and ``entries`` when present.
    """
    from barrierplan.report.data import FILTER_STATUS_NAMES

    rec = {}
    for k in RUN_SCALARS:
        if k in cols:
            rec[k] = _plain(np.asarray(cols[k])[i])
    x0 = [c for c in (f"x0_{j}" for j in range(12)) if c in cols]
    if x0:
        rec["x0"] = [_plain(np.asarray(cols[c])[i]) for c in x0]
    rec["wind"] = {k[5:]: _plain(np.asarray(cols[k])[i]) for k in cols
                   if k.startswith("wind_") and k != "wind_peak" and np.asarray(cols[k]).ndim == 1}
    if "status_counts" in cols:
        counts = np.asarray(cols["status_counts"])[i].reshape(-1)
        rec["qp_status"] = {FILTER_STATUS_NAMES.get(j, str(j)): int(c) for j, c in enumerate(counts)}
    if "entries" in cols:
        rec["entries"] = [int(v) for v in np.asarray(cols["entries"])[i].reshape(-1)]
    return rec


def _worst(cols, n):
    """Indices of the worst runs by each measure: {measure: [row indices]}."""
    out = {}
    for key, sign, what in (("min_h0", 1, "lowest min h0"), ("clearance", 1, "least clearance"),
                            ("max_deviation", -1, "largest deviation")):
        if key in cols:
            v = np.asarray(cols[key], float)
            v = np.where(np.isnan(v), -np.inf if sign > 0 else np.inf, v)
            out[what] = np.argsort(sign * v, kind="stable")[:n].tolist()
    return out


def _histograms(cols, bins=40):
    """Per measure and family: bar centres, counts, and the runs in each bar (worst first, <= 50)."""
    fam = np.asarray(cols.get("family", np.array(["all"] * len(cols.get("run", [])))), str)
    runs = np.asarray(cols["run"])
    out = {}
    for key, label in (("min_h0", "min h0 per run [m²]"), ("clearance", "min clearance to obstacles [m]"),
                       ("max_deviation", "max ‖r − r0‖ per run [m]")):
        if key not in cols:
            continue
        v = np.asarray(cols[key], float)
        ok = np.isfinite(v)
        if not ok.any():
            continue
        lo, hi = float(v[ok].min()), float(v[ok].max())
        if hi <= lo:
            lo, hi = lo - 0.5 * max(abs(lo), 1e-3), hi + 0.5 * max(abs(hi), 1e-3)
        edges = np.linspace(lo, hi, bins + 1)
        per = []
        for f in sorted(set(fam.tolist())):
            m = (fam == f) & ok
            which = np.clip(np.searchsorted(edges, v[m], side="right") - 1, 0, bins - 1)
            counts = np.bincount(which, minlength=bins)
            members = []
            for b in range(bins):
                sel = np.flatnonzero(which == b)
                order = np.argsort(v[m][sel]) if key != "max_deviation" else np.argsort(-v[m][sel])
                members.append([int(r) for r in runs[m][sel][order][:50]])
            per.append({"family": f, "counts": counts.tolist(), "runs": members})
        out[key] = {"label": label, "edges": edges.tolist(),
                    "centres": ((edges[:-1] + edges[1:]) / 2).tolist(), "families": per}
    return out


_FAMILY_COLOURS = {"random": "#1f77b4", "worst_case": "#d62728"}

CAMPAIGN_SCRIPT = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("bp-data").textContent);
  var byRun = {};
  D.runs.forEach(function (r) { byRun[r.run] = r; });
  var panel = document.getElementById("bp-run");
  function cell(tr, text, th) {
    var c = document.createElement(th ? "th" : "td"); c.textContent = text; tr.appendChild(c);
  }
  function fmt(v) {
    if (typeof v === "number") { return Math.abs(v) >= 1e5 || (v !== 0 && Math.abs(v) < 1e-3) ? v.toExponential(3) : +v.toPrecision(5) + ""; }
    if (v && typeof v === "object") { return Array.isArray(v) ? "[" + v.map(fmt).join(", ") + "]" : Object.keys(v).map(function (k) { return k + ": " + fmt(v[k]); }).join(", "); }
    return String(v);
  }
  function showRun(run) {
    var r = byRun[run];
    panel.textContent = "";
    var h = document.createElement("h3");
    h.textContent = r ? ("run " + run + " (" + r.family + ")") : ("run " + run + " is not on this page (only the " + D.runs.length + " worst runs are)");
    panel.appendChild(h);
    if (r) {
      var t = document.createElement("table");
      Object.keys(r).forEach(function (k) { var tr = document.createElement("tr"); cell(tr, k, true); cell(tr, fmt(r[k])); t.appendChild(tr); });
      panel.appendChild(t);
    }
    panel.setAttribute("data-run", String(run));
    var d = document.getElementById("run-" + run);
    if (d && d.tagName === "DETAILS") { d.open = true; }
    panel.scrollIntoView({block: "nearest"});
  }
  function showBin(key, fam, bin) {
    var H = D.hist[key], F = H.families[fam];
    var box = document.getElementById("bp-bin");
    box.textContent = "";
    var p = document.createElement("p");
    p.textContent = F.family + ", " + H.label + " in [" + fmt(H.edges[bin]) + ", " + fmt(H.edges[bin + 1]) + "]: " + F.counts[bin] + " runs" + (F.counts[bin] > F.runs[bin].length ? " (the " + F.runs[bin].length + " worst listed)" : "");
    box.appendChild(p);
    F.runs[bin].forEach(function (run) {
      var b = document.createElement("button"); b.type = "button"; b.textContent = "run " + run;
      b.addEventListener("click", function () { showRun(run); }); box.appendChild(b);
    });
    if (F.runs[bin].length) { showRun(F.runs[bin][0]); }
  }
  var config = {displaylogo: false, responsive: true};
  var ready = [];
  var keys = Object.keys(D.hist);
  keys.forEach(function (key, i) {
    var H = D.hist[key];
    var traces = H.families.map(function (F, j) {
      return {type: "bar", x: H.centres, y: F.counts, name: F.family, opacity: 0.65,
              marker: {color: D.colours[F.family] || "#7f7f7f"}, customdata: H.centres.map(function (_, b) { return [j, b]; }),
              hovertemplate: F.family + ": %{y} runs at %{x:.4g}<extra></extra>"};
    });
    var div = document.getElementById("bp-hist-" + key);
    ready.push(Plotly.newPlot(div, traces, {barmode: "overlay", bargap: 0.02, height: 300,
      margin: {l: 50, r: 10, t: 30, b: 45}, title: {text: H.label, font: {size: 13}},
      xaxis: {title: {text: H.label}}, yaxis: {title: {text: "runs"}},
      shapes: key === "min_h0" ? [{type: "line", xref: "x", yref: "paper", x0: 0, x1: 0, y0: 0, y1: 1, line: {dash: "dash"}}] : []}, config).then(function () {
      div.on("plotly_click", function (ev) { var c = ev.points[0].customdata; showBin(key, c[0], c[1]); });
    }));
  });
  var S = D.scatter;
  if (S) {
    var div = document.getElementById("bp-scatter");
    var fams = {};
    S.run.forEach(function (run, i) { var f = S.family[i]; (fams[f] = fams[f] || {x: [], y: [], run: []}); fams[f].x.push(S.x[i]); fams[f].y.push(S.y[i]); fams[f].run.push(run); });
    var traces = Object.keys(fams).map(function (f) {
      return {type: "scatter", mode: "markers", x: fams[f].x, y: fams[f].y, customdata: fams[f].run, name: f,
              marker: {color: D.colours[f] || "#7f7f7f", size: 7, opacity: 0.7}, hovertemplate: "run %{customdata}: min h0 %{x:.4g}, clearance %{y:.4g} m<extra></extra>"};
    });
    ready.push(Plotly.newPlot(div, traces, {height: 380, margin: {l: 60, r: 10, t: 30, b: 45},
      title: {text: "each run: min h0 against clearance (click a run)", font: {size: 13}},
      xaxis: {title: {text: "min h0 [m²]"}}, yaxis: {title: {text: "min clearance to obstacles [m]"}}}, config).then(function () {
      div.on("plotly_click", function (ev) { showRun(ev.points[0].customdata); });
    }));
  }
  function fromHash() {
    var m = /^#run-(-?\d+)$/.exec(location.hash);
    if (m) { showRun(+m[1]); }
  }
  window.addEventListener("hashchange", fromHash);
  window.bpCampaign = {showRun: showRun, showBin: showBin, data: D};
  Promise.all(ready).then(function () { fromHash(); document.body.setAttribute("data-bp-ready", "1"); });
})();
"""


def write_campaign_report(folder, *, interactive: bool | None = None) -> Path:
    """Write ``folder/report.html`` for a campaign folder (campaign.json, runs table, figure).

    Self-contained: the histogram PNG is embedded, and with Plotly installed the page has
    clickable histograms (a bar lists its runs) and a per-run scatter; the worst runs are one
    click away (a table of links, each opening that run's parameters), and the falsification's
    replay links to ``worst_case/report.html``.

    Parameters
    ----------
    folder : path-like
        A ``barrierplan campaign`` folder.
    interactive : bool, optional
        Force the Plotly page on or off; default: on when Plotly is installed.

    Returns
    -------
    pathlib.Path
        ``folder/report.html``.
    """
    import base64
    import html
    import json

    from barrierplan.report import interactive as ia
    from barrierplan.report.data import named_status_counts

    folder = Path(folder)
    s = json.loads((folder / "campaign.json").read_text(encoding="utf-8"))
    cols = read_runs(folder)
    n = len(cols.get("run", []))
    esc = html.escape
    name = esc(str(s.get("scenario", "campaign")))
    worst = _worst(cols, WORST) if n else {}
    worst_rows = sorted({i for idx in worst.values() for i in idx})
    # the rows the page carries: all runs if few, else the worst by every measure
    if n <= MAX_RUNS_ON_PAGE:
        page_rows = list(range(n))
    else:
        page_rows = sorted({i for idx in _worst(cols, MAX_RUNS_ON_PAGE // 3).values() for i in idx})
    records = [run_record(cols, i) for i in page_rows]

    checks = s.get("checks", {})
    check_rows = "".join(
        f"<tr><th>{esc(str(k))}</th><td>{esc(str(v.get('detail', '')))}</td>"
        f"{'<td class=ok>✔</td>' if v.get('ok') else '<td class=bad>✘</td>'}</tr>" for k, v in checks.items())
    mh = s.get("min_h0", {}) or {}
    qp = named_status_counts({str(i): v for i, v in enumerate((s.get("qp", {}) or {}).get("status_counts", {}).values())})
    mission = s.get("mission", {}) or {}
    facts = [
        ("runs", f"{s.get('runs')} of {s.get('runs_requested')} ({'complete' if s.get('complete') else 'incomplete'}), "
                 f"wind {s.get('wind')}, {_f(s.get('duration_s'))} s each"),
        ("min h0 [m²]", f"{_f(mh.get('value'))} (run {mh.get('run')}, {mh.get('family')}, t = {_f(mh.get('t_s'))} s)"),
        ("min h1 [m²/s]", _f(s.get("min_h1"))),
        ("max ‖r − r0‖ [m]", f"{_f(s.get('max_deviation_m'))} (ε = {_f(s.get('epsilon'))})"),
        ("min clearance [m]", _f(s.get("min_clearance_m"))),
        ("obstacle hits", f"{(s.get('obstacle_hits') or {}).get('runs')} runs, {(s.get('obstacle_hits') or {}).get('samples')} samples"),
        ("mission on observed labels", f"{mission.get('holds')} hold, {mission.get('violations')} violated, "
                                       f"{mission.get('undecided_too_short')} too short to decide"),
        ("QP status (logged samples)", ", ".join(f"{k}: {v}" for k, v in qp.items())),
    ]
    fact_rows = "".join(f"<tr><th>{esc(k)}</th><td>{esc(str(v))}</td></tr>" for k, v in facts)

    def rec_of(i):
        return run_record(cols, i)

    worst_html = ""
    if worst_rows:
        head = ("<tr><th>run</th><th>family</th><th>min h0 [m²]</th><th>t [s]</th><th>min h1</th>"
                "<th>max ‖r − r0‖ [m]</th><th>clearance [m]</th><th>obstacle samples</th><th>worst by</th></tr>")
        body = ""
        details = ""
        for i in sorted(worst_rows, key=lambda i: float(np.asarray(cols["min_h0"], float)[i])
                        if "min_h0" in cols else 0.0):
            r = rec_of(i)
            why = ", ".join(w for w, idx in worst.items() if i in idx)
            run = r.get("run")
            body += (f"<tr><td><a href='#run-{run}' class=run-link data-run='{run}'>run {run}</a></td>"
                     f"<td>{esc(str(r.get('family')))}</td><td>{_f(r.get('min_h0'))}</td><td>{_f(r.get('t_min_h0'))}</td>"
                     f"<td>{_f(r.get('min_h1'))}</td><td>{_f(r.get('max_deviation'))}</td><td>{_f(r.get('clearance'))}</td>"
                     f"<td>{r.get('obstacle_samples')}</td><td>{esc(why)}</td></tr>")
            rows = "".join(f"<tr><th>{esc(str(k))}</th><td>{esc(json.dumps(v) if isinstance(v, (dict, list)) else _f(v, 6))}</td></tr>"
                           for k, v in r.items())
            details += f"<details id='run-{run}'><summary>run {run}: {esc(str(r.get('family')))}, min h0 {_f(r.get('min_h0'))}</summary><table>{rows}</table></details>"
        worst_html = (f"<h2 id=worst>Worst runs</h2><p>The {WORST} worst by min h0, by clearance and by "
                      f"deviation; click a run for its initial state, wind and QP statuses.</p>"
                      f"<table id=bp-worst>{head}{body}</table>{details}")
    fals = s.get("falsification")
    fals_html = ""
    if fals:
        replay = fals.get("replay") or {}
        link = ""
        if (folder / "worst_case" / "report.html").exists():
            link = "<p><a id=bp-replay href='worst_case/report.html'>The worst wind found, replayed as a full run (its report)</a></p>"
        fals_html = (f"<h2 id=falsification>Falsification</h2><table>"
                     f"<tr><th>method</th><td>{esc(str(fals.get('method')))}</td></tr>"
                     f"<tr><th>flights</th><td>{esc(str(fals.get('evaluations')))}</td></tr>"
                     f"<tr><th>worst min h0 [m²]</th><td>{_f(fals.get('min_h0'))} at t = {_f(fals.get('t_min_h0'))} s</td></tr>"
                     f"<tr><th>replay</th><td>exit {esc(str(replay.get('exit_code')))}, min h0 {_f(replay.get('min_h0'))}, "
                     f"failed checks: {esc(', '.join(replay.get('failed_checks', [])) or 'none')}</td></tr></table>{link}")
    png = folder / "figures" / "campaign.png"
    img = ""
    if png.exists():
        img = (f"<figure><img src='data:image/png;base64,{base64.b64encode(png.read_bytes()).decode('ascii')}' "
               f"alt='campaign histograms'><figcaption>Histograms of min h0 (m²) and of the clearance to "
               f"obstacles (m) over the runs, per wind family.</figcaption></figure>")
    js = ia.plotly_js() if interactive is not False else None
    if js is not None and n:
        hist = _histograms(cols)
        keep = np.asarray(page_rows, int)
        scatter = None
        if "min_h0" in cols and "clearance" in cols:
            scatter = {"run": [int(v) for v in np.asarray(cols["run"])[keep]],
                       "family": [str(v) for v in np.asarray(cols.get("family", np.array(["all"] * n)))[keep]],
                       "x": ia._list(np.asarray(cols["min_h0"], float)[keep]),
                       "y": ia._list(np.asarray(cols["clearance"], float)[keep])}
        data = {"hist": hist, "scatter": scatter, "runs": [{k: v for k, v in r.items()} for r in records],
                "colours": _FAMILY_COLOURS}
        divs = "".join(f"<div id='bp-hist-{k}' class=hist></div>" for k in hist)
        interactive_html = f"""<section id=interactive><h2>Interactive view</h2>
<p class=hint>Click a bar to list its runs, or a point to see that run (Plotly {esc(str(ia.plotly_version()))}, embedded).</p>
{divs}<div id=bp-bin></div><div id=bp-scatter></div><div id=bp-run class=run-panel></div>
<script type="application/json" id="bp-data">{ia.script_json(_jsonable(data))}</script>
<script>{js}</script><script>{CAMPAIGN_SCRIPT}</script></section>"""
    elif js is None:
        interactive_html = ("<section id=interactive><h2>Interactive view</h2><p class=note id=bp-static-note>"
                            "This is the static report. For clickable histograms, install Plotly: <code>"
                            + esc(ia.INSTALL_HINT) + "</code>, then write the page again with <code>python -m "
                            "barrierplan.report.campaign DIR</code>.</p></section>")
    else:
        interactive_html = ""
    open_details = ("<script>(function(){function f(){var m=/^#run-(-?\\d+)$/.exec(location.hash);"
                    "if(m){var d=document.getElementById('run-'+m[1]);if(d&&d.tagName==='DETAILS'){d.open=true;}}}"
                    "window.addEventListener('hashchange',f);f();})();</script>")
    ok = s.get("ok")
    doc = f"""<!doctype html>
<html lang=en><head><meta charset=utf-8><title>barrierplan campaign — {name}</title>
<style>{_STYLE}</style></head><body>
<h1 id=bp-title>barrierplan campaign — <span class=scenario-name>{name}</span> {'<span class=ok>✔</span>' if ok else '<span class=bad>✘</span>'}</h1>
<p>Mission: <code>{esc(str(s.get('specification', '')))}</code></p>
<nav><a href="#interactive">interactive view</a><a href="#worst">worst runs</a><a href="#checks">checks</a><a href="#falsification">falsification</a></nav>
<table>{fact_rows}</table>
<h2 id=checks>Checks</h2><table>{check_rows or '<tr><td>none</td></tr>'}</table>
{interactive_html}
{worst_html}
{fals_html}
{img}
{open_details}
</body></html>
"""
    path = folder / "report.html"
    path.write_text(doc, encoding="utf-8")
    return path


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    return o


_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:1.5em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0} th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f4f4f4} .ok{color:#2a2} .bad{color:#c22;font-weight:bold} img{max-width:100%}
code{background:#f4f4f4;padding:0 .3em} nav a{margin-right:1em}
.note{background:#eef4fb;border:1px solid #9bbbe0;padding:.6em 1em;margin:1em 0}
.hist{width:100%;border:1px solid #ddd;margin:.4em 0} #bp-scatter{width:100%;border:1px solid #ddd}
#bp-bin button{margin:.15em} .run-panel{margin:1em 0} details{margin:.3em 0}
"""


def main(argv=None) -> int:
    """``python -m barrierplan.report.campaign DIR``: (re)write DIR/report.html.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (one campaign folder); default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit code: 0 written, 2 usage error or no ``campaign.json``.
    """
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1 or args[0] in ("-h", "--help"):
        print("usage: python -m barrierplan.report.campaign DIR  (a `barrierplan campaign` folder)",
              file=sys.stderr)
        return 2
    folder = Path(args[0])
    if not (folder / "campaign.json").exists():
        print(f"barrierplan: error: {folder / 'campaign.json'} not found: give a campaign folder",
              file=sys.stderr)
        return 2
    print(write_campaign_report(folder))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
