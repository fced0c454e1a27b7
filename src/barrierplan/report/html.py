"""report.html: the figures, the mission, the abstraction, the policy's cycle, the checks."""

from __future__ import annotations

import html
import json
from pathlib import Path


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


def write_report(folder, scenario, outcome) -> Path:
    """Write ``folder/report.html`` from the summary (and the figures already written)."""
    s = outcome.summary
    checks = s.get("checks", {})
    figs = ""
    for name, caption in (("trajectory", "Fig. 5 — trajectory, obstacles (red), targets (green)"),
                          ("barriers", "Fig. 6 — barrier functions and deviation"),
                          ("inputs", "Fig. 7 — nominal (dashed) and supervised (solid) inputs"),
                          ("plan", "Why no plan: the free space a tube from the start can reach "
                                   "(blue), the sampled roadmap, and the regions")):
        if (Path(folder) / "figures" / f"{name}.png").exists():
            figs += (f"<figure><img src='figures/{name}.png' alt='{name}'>"
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    rows = "".join(_row(k, _fmt(v)) for k, v in s.items() if k not in ("checks", "policy_cycle", "comparison", "waypoints"))
    check_rows = "".join(_row(k, v.get("detail", ""), v.get("ok")) for k, v in checks.items())
    cycle = s.get("policy_cycle")
    cycle_html = ""
    if cycle:
        cycle_html = "<h2>The policy's cycle</h2><p>" + " → ".join(html.escape(str(c)) for c in cycle) + "</p>"
    comp = s.get("comparison")
    comp_html = ""
    if comp:
        comp_html = "<h2>With and without the barrier (same wind)</h2><table><tr><th></th><th>barrier</th><th>nominal only</th></tr>"
        for k, (a, b) in comp.items():
            comp_html += f"<tr><th>{html.escape(k)}</th><td>{_fmt(a)}</td><td>{_fmt(b)}</td></tr>"
        comp_html += "</table>"
    diag = s.get("diagnosis")
    diag_html = ""
    if diag:
        diag_html = (f"<h2>Diagnosis: {html.escape(diag['kind'])}</h2>"
                     f"<p class=diagnosis>{html.escape(diag['message'])}</p>")
    doc = f"""<!doctype html>
<html lang=en><head><meta charset=utf-8><title>barrierplan — {html.escape(scenario.name)}</title>
<style>
body{{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}}
table{{border-collapse:collapse;margin:1em 0}} th,td{{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}}
th{{background:#f4f4f4}} .ok{{color:#2a2}} .bad{{color:#c22;font-weight:bold}} img{{max-width:100%}}
figure{{margin:1.5em 0}} .diagnosis{{white-space:pre-wrap;overflow-wrap:anywhere}} code{{background:#f4f4f4;padding:0 .3em}}
</style></head><body>
<h1>barrierplan — {html.escape(scenario.name)}</h1>
<p>Mission: <code>{html.escape(scenario.specification)}</code></p>
<h2>Checks (re-derived from the raw trace and the regions)</h2>
<table>{check_rows or "<tr><td>none</td></tr>"}</table>
{diag_html}
{comp_html}
{cycle_html}
{figs}
<h2>Summary</h2>
<table>{rows}</table>
</body></html>
"""
    path = Path(folder) / "report.html"
    path.write_text(doc, encoding="utf-8")
    return path
