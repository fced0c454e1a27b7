"""report.html: one self-contained page (works offline) for a ``run`` or ``fly`` folder.

It holds the checks, the diagnosis, the comparison with the nominal tracker, the policy's
cycle, the paper's Figs. 5-7 (PNG, embedded as base64), the regions, the summary, and, when
Plotly is installed (``pip install "barrierplan[report]"``), an interactive part: a rotatable
3-D scene and time plots driven by a slider / playback, with Plotly's JavaScript inlined. Without
Plotly the page is the static report and says how to get the interactive one.

Everything shown comes from what ``write_report`` is handed (the scenario's plain data, the
outcome's summary, traces and waypoints); nothing else of barrierplan is imported. Every
name is escaped: a region called ``<script>`` is shown as that text.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from barrierplan.report import geometry as geo
from barrierplan.report import interactive as ia
from barrierplan.report.data import (
    NO_BARRIER_TITLE,
    cycle_period,
    is_no_barrier,
    named_status_counts,
)
from barrierplan.report.figures import (
    BARRIERS_CAPTION,
    INPUTS_CAPTION,
    PLAN_CAPTION,
    TRAJECTORY_CAPTION,
)

FIGURES = (("trajectory", TRAJECTORY_CAPTION), ("barriers", BARRIERS_CAPTION),
           ("inputs", INPUTS_CAPTION), ("plan", PLAN_CAPTION))

STYLE = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:1.5em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0} th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f4f4f4} .ok{color:#2a2} .bad{color:#c22;font-weight:bold} img{max-width:100%}
figure{margin:1.5em 0} figcaption{font-size:.92em;color:#444} .diagnosis{white-space:pre-wrap;overflow-wrap:anywhere}
code{background:#f4f4f4;padding:0 .3em} nav a{margin-right:1em}
.banner{background:#fff3cd;border:2px solid #d9a400;padding:.6em 1em;font-weight:bold;margin:1em 0}
.note{background:#eef4fb;border:1px solid #9bbbe0;padding:.6em 1em;margin:1em 0}
#bp-scene{width:100%;height:620px;border:1px solid #ddd} #bp-plots{width:100%;border:1px solid #ddd;margin-top:.5em}
.controls{display:flex;gap:.8em;align-items:center;margin:.6em 0;flex-wrap:wrap}
#bp-slider{flex:1;min-width:300px} #bp-time{font-variant-numeric:tabular-nums;min-width:9em;font-weight:bold}
#bp-readout td{font-variant-numeric:tabular-nums;min-width:14em}
.swatch{display:inline-block;width:.9em;height:.9em;border-radius:2px;vertical-align:middle;margin-right:.3em}
ol.cycle{columns:3;font-family:monospace}
"""


def _row(name, value, ok=None) -> str:
    mark = "" if ok is None else ("<td class=ok>✔</td>" if ok else "<td class=bad>✘</td>")
    return f"<tr><th>{html.escape(str(name))}</th><td>{html.escape(str(value))}</td>{mark}</tr>"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    if isinstance(v, list) and len(v) > 12:
        return f"{len(v)} items"
    return json.dumps(v) if isinstance(v, (list, bool)) or v is None else str(v)


def _img(folder: Path, name: str) -> str | None:
    """A figure as a data: URI (the page must not depend on files next to it)."""
    path = folder / "figures" / f"{name}.png"
    if not path.exists():
        return None
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _figures_html(folder: Path) -> str:
    out = ""
    for name, caption in FIGURES:
        uri = _img(folder, name)
        if uri:
            out += (f"<figure id='fig-{name}'><img src='{uri}' alt='{name}'>"
                    f"<figcaption>{html.escape(caption)} <span class=file>(the PNG beside this page: "
                    f"<a href='figures/{name}.png'>figures/{name}.png</a>)</span></figcaption></figure>")
    return out


def _cycle_html(cycle) -> str:
    if not cycle:
        return ""
    block, times = cycle_period(cycle)
    items = "".join(f"<li>{html.escape(str(c))}</li>" for c in block)
    rep = (f" The lasso found in the flight goes round it {times} times." if times > 1 else "")
    return (f"<h2 id=cycle>The policy's cycle</h2><p>{len(block)} abstract states, visited in this "
            f"order and then again from the first.{rep}</p><ol class=cycle>{items}</ol>")


def _regions_html(scenario, categories) -> str:
    rows = ""
    for r in scenario.regions:
        cat = categories[r.name]
        color, legend = geo.CATEGORIES[cat]
        if r.kind == "box":
            where = (f"x {r.lower[0]:g}–{r.upper[0]:g}, y {r.lower[1]:g}–{r.upper[1]:g}, "
                     f"z {r.lower[2]:g}–{r.upper[2]:g}")
        else:
            where = f"polytope, {len(r.b)} faces, {geo.z_text(r, scenario.workspace)}"
        rows += (f"<tr><td class=region-name>{html.escape(r.name)}</td>"
                 f"<td>{html.escape(', '.join(r.labels))}</td><td>{html.escape(where)} m</td>"
                 f"<td><span class=swatch style='background:{color}'></span>{html.escape(legend)}</td></tr>")
    return ("<h2 id=regions>Regions</h2><table><tr><th>name</th><th>labels</th><th>where</th>"
            f"<th>drawn as</th></tr>{rows}</table>")


def _mode_names(outcome, summary):
    ab = outcome.abstraction
    if summary.get("command") == "run" and isinstance(ab, dict) and ab.get("states"):
        return [str(s) for s in ab["states"]]
    if summary.get("command") == "fly" and outcome.waypoints is not None:
        k = max(len(outcome.waypoints) - 1, 1)  # legs; mode k is the final hold
        return [f"leg {i}: waypoint {i} → {i + 1}" for i in range(k)] + ["hold at the last waypoint"]
    return None


def _summary_rows(s) -> str:
    rows = ""
    for k, v in s.items():
        if k in ("checks", "policy_cycle", "comparison", "waypoints"):
            continue
        if k == "filter_status_counts":
            v = named_status_counts(v)
        elif k == "spec_on_trace" and isinstance(v, dict):
            v = {kk: vv for kk, vv in v.items() if kk != "cycle_states"}
        rows += _row(k, _fmt(v))
    return rows


def _interactive_html(scenario, categories, outcome, s, no_barrier, js) -> str:
    if js is None:
        return ("<section id=interactive><h2>Interactive view</h2><p class=note id=bp-static-note>"
                "This is the static report. For the interactive one (a rotatable 3-D view of the "
                "flight and time plots with a slider), install Plotly: <code>"
                + html.escape(ia.INSTALL_HINT) + "</code>, then run the command again.</p></section>")
    flight = None
    if outcome.trace is not None:
        flight = ia.flight_data(outcome.trace, scenario, nominal_trace=outcome.nominal_trace,
                                mode_names=_mode_names(outcome, s))
    diag = s.get("diagnosis") or {}
    title = ia.esc(scenario.name) + (f" — {NO_BARRIER_TITLE}" if no_barrier else "")
    data = ia.page_data(scenario, categories, flight=flight,
                        waypoints=None if outcome.waypoints is None else np.asarray(outcome.waypoints),
                        plan_map=outcome.extra.get("plan_map") if outcome.trace is None else None,
                        highlight=tuple(diag.get("regions", ())), no_barrier=no_barrier, title=title)
    controls = ""
    if flight is not None:
        decimated = (f" ({len(flight['t'])} of {flight['n_samples']} samples shown; every dip of h0 "
                     "is kept, the minimum exactly)" if len(flight["t"]) < flight["n_samples"] else "")
        nominal_row = ("<tr><th>h0, nominal only [m²]</th><td id=bp-h0n>–</td></tr>"
                       if flight.get("nominal", {}).get("aligned") else "")
        controls = f"""
<div class=controls><button id=bp-play type=button>▶ play</button>
<label>speed <select id=bp-speed><option value=1>1×</option><option value=5>5×</option>
<option value=10 selected>10×</option><option value=30>30×</option></select></label>
<input id=bp-slider type=range min=0 max=0 value=0 step=1 aria-label="time">
<output id=bp-time>t = 0.00 s</output><button id=bp-min type=button>go to min h0</button></div>
<table id=bp-readout>
<tr><th>h0 [m²]</th><td id=bp-h0>–</td><th>h1 [m²/s]</th><td id=bp-h1>–</td></tr>
<tr><th>‖r − r0‖ [m]</th><td id=bp-dev>–</td><th>wind d [N]</th><td id=bp-wind>–</td></tr>
<tr><th>safety filter</th><td id=bp-filter>–</td><th>mode</th><td id=bp-mode>–</td></tr>
<tr><th>position [m]</th><td id=bp-pos>–</td>{nominal_row.replace('<tr>', '').replace('</tr>', '')}</tr>
</table>
<p class=hint>Drag the slider, press play, or click a time plot to move the vehicle{html.escape(decimated)}.</p>
<div id=bp-plots></div>"""
    return f"""<section id=interactive><h2>Interactive view</h2>
<p class=hint>Drag to rotate, scroll to zoom; click legend entries to hide or show them
(Plotly {html.escape(str(ia.plotly_version()))}, embedded: the page needs no network).</p>
<div id=bp-scene></div>{controls}
<script type="application/json" id="bp-data">{ia.script_json(data)}</script>
<script>{js}</script>
<script>{ia.SCRIPT}</script>
</section>"""


def write_report(folder, scenario, outcome, *, interactive: bool | None = None) -> Path:
    """Write ``folder/report.html`` from the summary, the traces and the figures already written.

    ``interactive``: None (default) adds the interactive view when Plotly is installed; False
    writes the static report only.

    Parameters
    ----------
    folder : path-like
        The run folder (its ``figures/`` already written).
    scenario : Scenario
        The scenario flown or planned.
    outcome : object
        The run's outcome: ``summary`` (the ``summary.json`` dict), ``trace``,
        ``nominal_trace``, ``waypoints`` and ``abstraction`` (each may be None).
    interactive : bool, optional
        None (default): the interactive view when Plotly is installed; False: static only.

    Returns
    -------
    pathlib.Path
        ``folder/report.html``.
    """
    folder = Path(folder)
    s = outcome.summary
    no_barrier = is_no_barrier(s)
    checks = s.get("checks", {})
    targets = tuple(s["target_visits"]) if isinstance(s.get("target_visits"), dict) else \
        geo.mission_targets(scenario.specification)
    categories = geo.categorize(scenario.regions, scenario.specification, targets)
    check_rows = "".join(_row(k, v.get("detail", ""), v.get("ok")) for k, v in checks.items())
    if no_barrier and checks:
        check_rows += ("<tr><td colspan=3>Flown without the barrier: failed checks are the "
                       "expected answer here.</td></tr>")
    comp = s.get("comparison")
    comp_html = ""
    if comp:
        comp_html = ("<h2 id=comparison>With and without the barrier (same wind)</h2><table><tr><th></th>"
                     "<th>barrier</th><th>nominal only (no barrier)</th></tr>")
        for k, (a, b) in comp.items():
            comp_html += f"<tr><th>{html.escape(k)}</th><td>{html.escape(_fmt(a))}</td><td>{html.escape(_fmt(b))}</td></tr>"
        comp_html += "</table>"
    diag = s.get("diagnosis")
    diag_html = ""
    if diag:
        diag_html = (f"<h2 id=diagnosis>Diagnosis: {html.escape(str(diag.get('kind', '')))}</h2>"
                     f"<p class=diagnosis>{html.escape(str(diag.get('message', '')))}</p>")
    status = named_status_counts(s.get("filter_status_counts"))
    status_html = ""
    if status:
        total = sum(status.values()) or 1
        status_html = ("<h2 id=filter>Safety filter</h2><table><tr><th>status</th><th>samples</th><th>share</th></tr>"
                       + "".join(f"<tr><th>{html.escape(k)}</th><td>{v}</td><td>{100 * v / total:.1f} %</td></tr>"
                                 for k, v in status.items()) + "</table>")
    js = ia.plotly_js() if interactive is not False else None
    name = html.escape(scenario.name)
    banner = f"<p class=banner id=bp-no-barrier>{html.escape(NO_BARRIER_TITLE)}</p>" if no_barrier else ""
    title_tail = " — NO BARRIER" if no_barrier else ""
    doc = f"""<!doctype html>
<html lang=en><head><meta charset=utf-8><title>barrierplan — {name}{title_tail}</title>
<meta name=viewport content="width=device-width, initial-scale=1">
<style>{STYLE}</style></head><body>
<h1 id=bp-title>barrierplan — <span class=scenario-name>{name}</span>{title_tail}</h1>
{banner}
<p>Mission: <code id=bp-mission>{html.escape(scenario.specification)}</code></p>
<nav><a href="#interactive">interactive view</a><a href="#figures">figures</a><a href="#checks">checks</a>
<a href="#regions">regions</a><a href="#summary">summary</a></nav>
<h2 id=checks>Checks (re-derived from the raw trace and the regions)</h2>
<table>{check_rows or "<tr><td>none</td></tr>"}</table>
{diag_html}
{_interactive_html(scenario, categories, outcome, s, no_barrier, js)}
{comp_html}
{_cycle_html(s.get("policy_cycle"))}
{status_html}
<section id=figures><h2>Figures</h2>{_figures_html(folder)}</section>
{_regions_html(scenario, categories)}
<h2 id=summary>Summary</h2>
<table>{_summary_rows(s)}</table>
</body></html>
"""
    path = folder / "report.html"
    path.write_text(doc, encoding="utf-8")
    return path
