"""The interactive part of report.html: a rotatable 3-D scene and time plots driven by a slider.

Plotly (optional: ``pip install "barrierplan[report]"``) draws them; its JavaScript bundle is
inlined into the page so that the file works offline. This module builds plain Plotly figure
specifications (dicts) and the page's data from the arrays it is handed; nothing is imported
from the rest of barrierplan.

Names from the scenario (regions, the scenario itself) reach Plotly HTML-escaped: Plotly
renders a small HTML subset in its text, and an escaped name is shown as the text it is.
The data block is JSON inside ``<script type="application/json">`` with ``<``, ``>`` and ``&``
written as ``\\u003c`` etc., so no string can close the script element.
"""

from __future__ import annotations

import functools
import html
import json
import math

import numpy as np

from barrierplan.report import geometry as geo
from barrierplan.report.data import (
    FILTER_STATUS_NAMES,
    NO_BARRIER_TAG,
    decimate,
    interval_max,
    interval_mean,
)

#: The most samples an interactive time series gets (the min h0 instant is always kept).
MAX_POINTS = 3000
INSTALL_HINT = 'pip install "barrierplan[report]"'
PATH = "#1f77b4"
NOMINAL = "#ff7f0e"


@functools.lru_cache(maxsize=1)
def plotly_js() -> str | None:
    """Plotly's bundled JavaScript (minified, no network needed), or None without plotly."""
    try:
        from plotly.offline import get_plotlyjs
    except ImportError:
        return None
    return get_plotlyjs()


def plotly_version() -> str | None:
    """Return the installed Plotly's version, or None when Plotly is not installed.

    Returns
    -------
    str or None
        E.g. ``"5.24.1"``; ``"?"`` when Plotly has no ``__version__``.
    """
    try:
        import plotly
    except ImportError:
        return None
    return getattr(plotly, "__version__", "?")


def script_json(value) -> str:
    """JSON safe to place inside a <script> element (no '<', '>', '&' characters).

    Parameters
    ----------
    value : object
        JSON-able; NaN and inf are refused.

    Returns
    -------
    str
        Compact JSON with '<', '>', '&', U+2028 and U+2029 as ``\\u`` escapes.
    """
    text = json.dumps(value, separators=(",", ":"), allow_nan=False)
    return (text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
            .replace("\u2028", "\\u2028").replace("\u2029", "\\u2029"))


def esc(text) -> str:
    """A name as Plotly's SVG text (titles, legends, hover): Plotly decodes ``&lt; &gt; &amp;``

    Parameters
    ----------
    text : object
        A region or scenario name (any text).

    Returns
    -------
    str
        HTML-escaped, quotes kept.
    """
    return html.escape(str(text), quote=False)


def gl_text(text) -> str:
    """A name as text inside the WebGL 3-D scene: that renderer decodes no entities but still

    Parameters
    ----------
    text : object
        A region or scenario name (any text).

    Returns
    -------
    str
        The text with U+200B after each '<'.
    """
    return str(text).replace("<", "<\u200b")


def _list(a, digits=None):
    """A numpy array as a JSON-able list, non-finite values as null, optionally rounded."""
    a = np.asarray(a, float)
    if digits is not None:
        a = np.round(a, digits)
    out = a.tolist()
    bad = ~np.isfinite(a)
    if bad.any():
        flat = a.reshape(-1)
        res = [None if not math.isfinite(v) else v for v in flat.tolist()]
        return np.asarray(res, object).reshape(a.shape).tolist()
    return out


def _g(v) -> str:
    return "n/a" if v is None else f"{v:.4g}"


# ----------------------------------------------------------------------------- 3-D scene


def _workspace_edges(ws):
    V = geo.box_vertices(ws.lower, ws.upper)
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
    xs, ys, zs = [], [], []
    for a, b in edges:
        for v in (V[a], V[b]):
            xs.append(float(v[0]))
            ys.append(float(v[1]))
            zs.append(float(v[2]))
        xs.append(None)
        ys.append(None)
        zs.append(None)
    return {"type": "scatter3d", "mode": "lines", "x": xs, "y": ys, "z": zs, "name": "workspace",
            "line": {"color": "#999", "width": 2}, "hoverinfo": "skip", "showlegend": False}


def _region_traces(scenario, categories, highlight=()):
    traces, shown = [], set()
    label_x, label_y, label_z, label_t = [], [], [], []
    for r in scenario.regions:
        V, tris = geo.region_mesh(r, scenario.workspace)
        if not len(V) or not len(tris):
            continue
        cat = categories[r.name]
        color, legend = geo.CATEGORIES[cat]
        zr = geo.z_text(r, scenario.workspace)
        hover = f"{esc(r.name)}<br>labels: {esc(', '.join(r.labels))}<br>{r.kind}, {zr} m"
        traces.append({
            "type": "mesh3d", "x": _list(V[:, 0]), "y": _list(V[:, 1]), "z": _list(V[:, 2]),
            "i": tris[:, 0].tolist(), "j": tris[:, 1].tolist(), "k": tris[:, 2].tolist(),
            "color": color, "opacity": 0.28 if cat == "obstacle" else 0.35, "flatshading": True,
            "name": legend, "legendgroup": cat, "showlegend": cat not in shown,
            "hovertext": hover, "hoverinfo": "text",
        })
        shown.add(cat)
        c = geo.region_centre(r, scenario.workspace)
        z = geo.region_z_range(r, scenario.workspace)
        label_x.append(float(c[0]))
        label_y.append(float(c[1]))
        label_z.append(float(z[1]) + 0.4 if z else float(c[2]))
        label_t.append(gl_text(r.name) + (" ★" if r.name in highlight else ""))
        if r.name in highlight:  # the diagnosis is about it: outline its edges
            xs, ys, zs = [], [], []
            if r.kind == "box":
                edges = [(q[i], q[(i + 1) % 4]) for q in geo.BOX_QUADS for i in range(4)]
            else:
                edges = [(t[i], t[(i + 1) % 3]) for t in tris for i in range(3)]
            for a, b in edges:
                xs += [float(V[a, 0]), float(V[b, 0]), None]
                ys += [float(V[a, 1]), float(V[b, 1]), None]
                zs += [float(V[a, 2]), float(V[b, 2]), None]
            traces.append({"type": "scatter3d", "mode": "lines", "x": xs, "y": ys, "z": zs,
                           "line": {"color": "#111", "width": 4}, "name": f"{esc(r.name)} (diagnosis)",
                           "hoverinfo": "skip", "showlegend": False})
    if label_t:
        traces.append({"type": "scatter3d", "mode": "text", "x": label_x, "y": label_y, "z": label_z,
                       "text": label_t, "textfont": {"size": 13, "color": "#111"},
                       "name": "region names", "hoverinfo": "skip", "showlegend": False})
    return traces


def _tube(reference, epsilon, weights, n_along=160, n_around=12):
    """A mesh of radius epsilon around the reference path (resampled by arc length).

    Returns ``(vertices (n_along * n_around, 3), triangles (m, 3))`` or None for a path that
    does not move. A mesh, not a Plotly surface: the scene redraws it on every slider step,
    and a surface is many times slower to update.
    """
    ref = np.asarray(reference, float)
    if len(ref) < 2:
        return None
    seg = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 1e-9:
        return None
    keep = np.concatenate([[True], seg > 1e-9])
    s_u, ref_u = s[keep], ref[keep]
    q = np.linspace(0.0, s[-1], n_along)
    P = np.stack([np.interp(q, s_u, ref_u[:, i]) for i in range(3)], axis=1)
    T = np.gradient(P, axis=0)
    T /= np.maximum(np.linalg.norm(T, axis=1, keepdims=True), 1e-12)
    # rotation-minimising frame: project the previous normal onto the next normal plane
    N = np.zeros_like(P)
    a = np.array([0.0, 0.0, 1.0]) if abs(T[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    N[0] = np.cross(T[0], a)
    N[0] /= np.linalg.norm(N[0])
    for k in range(1, len(P)):
        n = N[k - 1] - np.dot(N[k - 1], T[k]) * T[k]
        norm = np.linalg.norm(n)
        N[k] = n / norm if norm > 1e-9 else N[k - 1]
    B = np.cross(T, N)
    phi = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    scale = epsilon / np.sqrt(np.asarray(weights, float))
    X = P[:, None, :] + (np.cos(phi)[None, :, None] * N[:, None, :]
                         + np.sin(phi)[None, :, None] * B[:, None, :]) * scale
    a_idx = np.arange(n_along - 1)[:, None] * n_around
    b_idx = np.arange(n_around)[None, :]
    p00 = (a_idx + b_idx).ravel()
    p01 = (a_idx + (b_idx + 1) % n_around).ravel()
    p10 = p00 + n_around
    p11 = p01 + n_around
    tris = np.concatenate([np.stack([p00, p10, p01], 1), np.stack([p01, p10, p11], 1)])
    return X.reshape(-1, 3), tris


def _unit_sphere(n_lat=10, n_lon=18):
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat)
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    pts = [[0.0, 0.0, -1.0]]
    for la in lat[1:-1]:
        for lo in lon:
            pts.append([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
    pts.append([0.0, 0.0, 1.0])
    P = np.asarray(pts)
    rings = len(lat) - 2
    tris = []
    for j in range(n_lon):
        tris.append([0, 1 + j, 1 + (j + 1) % n_lon])
    for r in range(rings - 1):
        for j in range(n_lon):
            a = 1 + r * n_lon + j
            b = 1 + r * n_lon + (j + 1) % n_lon
            c = a + n_lon
            d = b + n_lon
            tris += [[a, c, b], [b, c, d]]
    top = len(P) - 1
    base = 1 + (rings - 1) * n_lon
    for j in range(n_lon):
        tris.append([base + j, top, base + (j + 1) % n_lon])
    return P, np.asarray(tris, int)


def scene_figure(scenario, categories, *, flight=None, waypoints=None, plan_map=None, highlight=(),
                 no_barrier=False, title=""):
    """The 3-D scene: workspace, regions, waypoints, the reference and its tube, the flown path.

    Returns ``(figure, dynamic)``, ``dynamic`` naming the trace indices the slider moves.

    Parameters
    ----------
    scenario : Scenario
        Its workspace and regions (m).
    categories : dict of str to str
        Region name to category.
    flight : dict, optional
        :func:`flight_data`'s arrays.
    waypoints : array_like, shape (n, 3), optional
        Waypoints r_i, m.
    plan_map : dict, optional
        A failed plan's roadmap (waypoints m, edges, components).
    highlight : iterable of str
        Region names to outline.
    no_barrier : bool
        Label the flight as the nominal tracker alone.
    title : str
        The figure's title.

    Returns
    -------
    tuple of (dict, dict)
        The Plotly figure (``data``, ``layout``) and ``dynamic``.
    """
    data = [_workspace_edges(scenario.workspace)]
    data += _region_traces(scenario, categories, highlight)
    dynamic = {}
    if plan_map is not None:
        w = np.asarray(plan_map["waypoints"], float).reshape(-1, 3)
        e = np.asarray(plan_map["edges"], int).reshape(-1, 2)
        comp = np.asarray(plan_map["components"])
        for side, name, color in ((True, "roadmap joined to the start", PATH),
                                  (False, "other roadmap components", NOMINAL)):
            sel = e[(comp[e[:, 0]] == comp[0]) == side] if len(e) and len(comp) else e[:0]
            xs, ys, zs = [], [], []
            for a, b in sel:
                xs += [float(w[a, 0]), float(w[b, 0]), None]
                ys += [float(w[a, 1]), float(w[b, 1]), None]
                zs += [float(w[a, 2]), float(w[b, 2]), None]
            if xs:
                data.append({"type": "scatter3d", "mode": "lines", "x": xs, "y": ys, "z": zs,
                             "name": name, "line": {"color": color, "width": 2}, "opacity": 0.6,
                             "hoverinfo": "skip"})
        if len(w):
            main = comp == comp[0] if len(comp) == len(w) else np.ones(len(w), bool)
            data.append({"type": "scatter3d", "mode": "markers", "x": _list(w[main, 0]),
                         "y": _list(w[main, 1]), "z": _list(w[main, 2]), "name": "waypoints joined to the start",
                         "marker": {"size": 2.5, "color": PATH}})
            if (~main).any():
                data.append({"type": "scatter3d", "mode": "markers", "x": _list(w[~main, 0]),
                             "y": _list(w[~main, 1]), "z": _list(w[~main, 2]),
                             "name": "other roadmap waypoints", "marker": {"size": 2.5, "color": NOMINAL}})
            data.append({"type": "scatter3d", "mode": "markers", "x": [float(w[0, 0])], "y": [float(w[0, 1])],
                         "z": [float(w[0, 2])], "name": "start", "marker": {"size": 6, "color": "#000"}})
    if flight is not None:
        eps = float(scenario.barrier.epsilon)
        tube = _tube(flight["ref_full"], eps, scenario.barrier.norm_weights)
        if tube is not None:
            V, tris = tube
            data.append({"type": "mesh3d", "x": _list(V[:, 0], 3), "y": _list(V[:, 1], 3),
                         "z": _list(V[:, 2], 3), "i": tris[:, 0].tolist(), "j": tris[:, 1].tolist(),
                         "k": tris[:, 2].tolist(), "opacity": 0.12, "color": "#6baed6",
                         "hoverinfo": "skip", "name": f"ε-tube around the reference (radius {eps:g} m)",
                         "showlegend": True})
        ref = flight["reference"]
        data.append({"type": "scatter3d", "mode": "lines", "x": ref[0], "y": ref[1], "z": ref[2],
                     "name": "reference r0(t)", "line": {"color": "#444", "width": 3, "dash": "dash"},
                     "hoverinfo": "skip"})
        if flight.get("nominal"):
            nom = flight["nominal"]["position"]
            data.append({"type": "scatter3d", "mode": "lines", "x": nom[0], "y": nom[1], "z": nom[2],
                         "name": "nominal only (no barrier, same wind)",
                         "line": {"color": NOMINAL, "width": 3}, "hoverinfo": "skip"})
        pos = flight["position"]
        flown = f"flown path ({NO_BARRIER_TAG})" if no_barrier else "flown path"
        data.append({"type": "scatter3d", "mode": "lines", "x": pos[0], "y": pos[1], "z": pos[2],
                     "name": flown, "line": {"color": PATH, "width": 4}, "opacity": 0.55,
                     "text": [f"t = {t:.2f} s" for t in flight["t"]], "hoverinfo": "text"})
        if waypoints is not None and len(waypoints):
            w = np.asarray(waypoints, float).reshape(-1, 3)
            data.append({"type": "scatter3d", "mode": "markers", "x": _list(w[:, 0]), "y": _list(w[:, 1]),
                         "z": _list(w[:, 2]), "name": "waypoints",
                         "text": [f"waypoint {i}" for i in range(len(w))], "hoverinfo": "text",
                         "marker": {"size": 2.5, "color": "#222", "opacity": 0.6}})
        k = flight["min_h0_index"]
        data.append({"type": "scatter3d", "mode": "markers", "x": [pos[0][k]], "y": [pos[1][k]],
                     "z": [pos[2][k]], "name": f"min h0 = {_g(flight['h0'][k])} m² (t = {_g(flight['t'][k])} s)",
                     "marker": {"size": 6, "color": "#d62728", "symbol": "diamond"}})
        # the slider moves these
        dynamic["trail"] = len(data)
        data.append({"type": "scatter3d", "mode": "lines", "x": [pos[0][0]], "y": [pos[1][0]],
                     "z": [pos[2][0]], "name": "flown so far", "line": {"color": PATH, "width": 7},
                     "hoverinfo": "skip"})
        sphere, tris = _unit_sphere()
        dynamic["ball"] = len(data)
        scale = (eps / np.sqrt(np.asarray(scenario.barrier.norm_weights, float))).tolist()
        r0 = [ref[0][0], ref[1][0], ref[2][0]]
        data.append({"type": "mesh3d", "x": _list(r0[0] + scale[0] * sphere[:, 0], 4),
                     "y": _list(r0[1] + scale[1] * sphere[:, 1], 4),
                     "z": _list(r0[2] + scale[2] * sphere[:, 2], 4),
                     "i": tris[:, 0].tolist(), "j": tris[:, 1].tolist(), "k": tris[:, 2].tolist(),
                     "color": "#6baed6", "opacity": 0.3, "name": "ε-ball at r0(t) now",
                     "showlegend": True, "hoverinfo": "skip"})
        dynamic["wind"] = len(data)
        data.append({"type": "scatter3d", "mode": "lines", "x": [pos[0][0], pos[0][0]],
                     "y": [pos[1][0], pos[1][0]], "z": [pos[2][0], pos[2][0]],
                     "name": "wind force now (1 m per 10 N)", "line": {"color": "#8c564b", "width": 6},
                     "hoverinfo": "skip"})
        dynamic["vehicle"] = len(data)
        data.append({"type": "scatter3d", "mode": "markers", "x": [pos[0][0]], "y": [pos[1][0]],
                     "z": [pos[2][0]], "name": "vehicle now",
                     "marker": {"size": 9, "color": "#111", "symbol": "circle",
                                "line": {"color": "#ffd700", "width": 3}}, "hoverinfo": "skip"})
        dynamic["sphere"] = _list(sphere, 5)
        dynamic["scale"] = scale
    lo, hi = np.asarray(scenario.workspace.lower, float), np.asarray(scenario.workspace.upper, float)
    ext = hi - lo
    ratio = (ext / ext.max()).tolist()
    axis = lambda i, n: {"range": [float(lo[i]), float(hi[i])], "title": {"text": f"{n} [m]"},  # noqa: E731
                         "backgroundcolor": "#fafafa", "showbackground": True}
    layout = {
        "title": {"text": title, "font": {"size": 14}},
        "margin": {"l": 0, "r": 0, "t": 40, "b": 0},
        "scene": {"xaxis": axis(0, "x"), "yaxis": axis(1, "y"), "zaxis": axis(2, "z"),
                  "aspectmode": "manual", "aspectratio": {"x": ratio[0], "y": ratio[1], "z": ratio[2]},
                  "camera": {"eye": {"x": 1.1, "y": -1.5, "z": 0.9}}},
        "legend": {"x": 0.0, "y": 1.0, "bgcolor": "rgba(255,255,255,0.7)", "font": {"size": 11}},
        "uirevision": "keep",
    }
    return {"data": data, "layout": layout}, dynamic


# ----------------------------------------------------------------------------- flight data


def flight_data(trace, scenario, *, nominal_trace=None, mode_names=None, max_points=MAX_POINTS):
    """The decimated arrays the page plots and the slider reads (plain lists).

    Parameters
    ----------
    trace : Trace
        The flight: t (s), position and reference (m), h0 (m²), h1 (m²/s), inputs, wind (N).
    scenario : Scenario
        Its norm weights W give the deviation ‖r − r0‖_W (m).
    nominal_trace : Trace, optional
        The nominal tracker's flight (same samples) for the nominal h0.
    mode_names : sequence of str, optional
        A name per abstract-state index, shown by the slider.
    max_points : int
        Largest number of samples kept (:func:`~barrierplan.report.data.decimate`).

    Returns
    -------
    dict
        JSON-ready lists keyed by quantity, in the units above.
    """
    t = np.asarray(trace.t, float)
    n = len(t)
    pos = np.asarray(trace.position, float)
    ref = np.asarray(trace.reference, float)
    h0 = np.asarray(trace.h0, float)
    h1 = np.asarray(trace.h1, float)
    w = np.asarray(scenario.barrier.norm_weights, float)
    e = pos - ref
    dev = np.sqrt((w * e * e).sum(axis=1))
    d = np.asarray(getattr(trace, "disturbance", np.zeros((n, 3))), float)
    status = np.asarray(getattr(trace, "filter_status", np.zeros(n, int))).astype(int)
    u, un = np.asarray(trace.u, float), np.asarray(trace.u_nominal, float)
    changed = (np.abs(u - un).max(axis=1) > 1e-9).astype(float)
    mode = np.asarray(getattr(trace, "abstract_state", np.zeros(n, int))).astype(int)
    keep_min = [h0, h1, -dev]
    nom_h0 = None
    if nominal_trace is not None and len(np.asarray(nominal_trace.t)) == n:
        nom_h0 = np.asarray(nominal_trace.h0, float)
        keep_min.append(nom_h0)
    idx = decimate(n, max_points, keep_min=keep_min)
    finite = np.isfinite(h0)
    kmin = int(np.argmin(np.where(finite, h0, np.inf))) if finite.any() else 0
    out = {
        "n_samples": n,
        "t": _list(t[idx]),
        "position": [_list(pos[idx, i], 4) for i in range(3)],
        "reference": [_list(ref[idx, i], 4) for i in range(3)],
        "ref_full": ref,  # for the tube only; removed before writing
        "h0": _list(h0[idx]),
        "h1": _list(h1[idx]),
        "deviation": _list(dev[idx], 6),
        "wind": [_list(d[idx, i], 4) for i in range(3)],
        "wind_norm": _list(np.linalg.norm(d[idx], axis=1), 4),
        "status": status[idx].tolist(),
        "status_max": interval_max(status, idx).astype(int).tolist() if n else [],
        "active_fraction": _list(interval_mean(changed, idx), 4) if n else [],
        "mode": mode[idx].tolist(),
        "mode_names": list(mode_names) if mode_names is not None else None,
        "status_names": {str(k): v for k, v in FILTER_STATUS_NAMES.items()},
        "min_h0_index": int(np.searchsorted(idx, kmin)),
        "min_h0": float(h0[kmin]) if n and finite.any() else None,
        "min_h0_t": float(t[kmin]) if n else None,
        "epsilon": float(scenario.barrier.epsilon),
    }
    if nominal_trace is not None:
        q = np.asarray(nominal_trace.position, float)
        nidx = idx if nom_h0 is not None else decimate(len(q), max_points,
                                                       keep_min=[np.asarray(nominal_trace.h0, float)])
        en = q - np.asarray(nominal_trace.reference, float)
        out["nominal"] = {
            "t": _list(np.asarray(nominal_trace.t, float)[nidx]),
            "position": [_list(q[nidx, i], 4) for i in range(3)],
            "h0": _list(np.asarray(nominal_trace.h0, float)[nidx]),
            "deviation": _list(np.sqrt((w * en * en).sum(axis=1))[nidx], 6),
            "aligned": nom_h0 is not None,
        }
    return out


def _gusts(scenario):
    return [(float(w.start), float(w.end)) for w in scenario.disturbance.wind if w.kind == "gust"]


def timeseries_figure(flight, scenario, *, no_barrier=False):
    """h0, (the nominal's h0), h1, deviation, wind and the filter's activity over time, one x axis.

    Parameters
    ----------
    flight : dict
        :func:`flight_data`'s arrays.
    scenario : Scenario
        Its gust windows (s) are shaded.
    no_barrier : bool
        Label the flight as the nominal tracker alone.

    Returns
    -------
    tuple of (dict, int)
        The Plotly figure (``data``, ``layout``) and the index of the time cursor's shape.
    """
    t = flight["t"]
    nominal = flight.get("nominal")
    tag = f" ({NO_BARRIER_TAG})" if no_barrier else ""
    rows = [("h0", "h0 [m²]"), *([("h0n", "h0 [m²], nominal only")] if nominal else []),
            ("h1", "h1 [m²/s]"), ("dev", "‖r − r0‖ [m]"), ("wind", "wind [N]"), ("filter", "filter")]
    n = len(rows)
    gap = 0.035
    height = (1.0 - gap * (n - 1)) / n
    layout = {"height": 150 * n + 80, "margin": {"l": 70, "r": 20, "t": 30, "b": 40},
              "showlegend": True, "legend": {"orientation": "h", "y": 1.0, "yanchor": "bottom", "x": 0},
              "hovermode": "x", "uirevision": "keep", "shapes": [], "annotations": []}
    axis_of = {}
    for i, (key, label) in enumerate(rows):
        name = "yaxis" if i == 0 else f"yaxis{i + 1}"
        top = 1.0 - i * (height + gap)
        layout[name] = {"domain": [max(top - height, 0.0), top], "title": {"text": label, "font": {"size": 11}},
                        "zeroline": True, "zerolinecolor": "#000", "rangemode": "tozero"}
        axis_of[key] = "y" if i == 0 else f"y{i + 1}"
    layout["xaxis"] = {"anchor": axis_of[rows[-1][0]], "title": {"text": "time [s]"},
                       "range": [t[0], t[-1]] if t else None}
    data = []

    def line(y, key, name, color, **kw):
        data.append({"type": "scatter", "mode": "lines", "x": kw.pop("x", t), "y": y, "name": name,
                     "xaxis": "x", "yaxis": axis_of[key], "line": {"color": color, "width": 1.4}, **kw})

    line(flight["h0"], "h0", "h0" + tag, PATH)
    k = flight["min_h0_index"]
    data.append({"type": "scatter", "mode": "markers", "x": [t[k]], "y": [flight["h0"][k]], "xaxis": "x",
                 "yaxis": axis_of["h0"], "name": f"min h0 = {_g(flight['h0'][k])} m²",
                 "marker": {"color": "#d62728", "size": 9, "symbol": "triangle-down"}})
    layout["annotations"].append({"x": t[k], "y": flight["h0"][k], "xref": "x", "yref": axis_of["h0"],
                                  "text": f"min h0 = {_g(flight['h0'][k])} m² at t = {_g(t[k])} s",
                                  "showarrow": True, "arrowhead": 2, "ax": 40, "ay": -30,
                                  "font": {"size": 11}})
    if nominal:
        line(nominal["h0"], "h0n", "h0, nominal only (no barrier, same wind)", NOMINAL, x=nominal["t"])
    line(flight["h1"], "h1", "h1" + tag, "#9467bd")
    line(flight["deviation"], "dev", "‖r − r0‖" + tag, PATH)
    if nominal:
        line(nominal["deviation"], "dev", "‖r − r0‖, nominal only", NOMINAL, x=nominal["t"])
    eps = flight["epsilon"]
    line([eps, eps], "dev", f"ε = {eps:g} m", "#d62728", x=[t[0], t[-1]] if t else [0, 0])
    data[-1]["line"]["dash"] = "dash"
    line(flight["wind_norm"], "wind", "|d| [N]", "#8c564b")
    for i, (axis, color) in enumerate((("x", "#e377c2"), ("y", "#17becf"), ("z", "#bcbd22"))):
        line(flight["wind"][i], "wind", f"d_{axis} [N]", color, visible="legendonly")
    data.append({"type": "scatter", "mode": "lines", "x": t, "y": flight["active_fraction"], "xaxis": "x",
                 "yaxis": axis_of["filter"], "name": "filter active (share of samples)",
                 "line": {"color": "#ff9896", "width": 1, "shape": "hv"}, "fill": "tozeroy"})
    worst = flight["status_max"]
    bad = [i for i, s in enumerate(worst) if s >= 2]
    if bad:
        data.append({"type": "scatter", "mode": "markers", "x": [t[i] for i in bad], "y": [1.05] * len(bad),
                     "xaxis": "x", "yaxis": axis_of["filter"], "name": "infeasible / degenerate QP",
                     "marker": {"color": "#d62728", "size": 6, "symbol": "x"}})
    layout["yaxis" if axis_of["filter"] == "y" else "yaxis" + axis_of["filter"][1:]]["range"] = [0, 1.15]
    for a, b in _gusts(scenario):
        layout["shapes"].append({"type": "rect", "xref": "x", "yref": "paper", "x0": a, "x1": b, "y0": 0,
                                 "y1": 1, "fillcolor": "#ccc", "opacity": 0.35, "line": {"width": 0},
                                 "layer": "below"})
    layout["shapes"].append({"type": "line", "xref": "x", "yref": "paper", "x0": t[0] if t else 0,
                             "x1": t[0] if t else 0, "y0": 0, "y1": 1, "line": {"color": "#000", "width": 1.5}})
    return {"data": data, "layout": layout}, len(layout["shapes"]) - 1


def page_data(scenario, categories, *, flight=None, waypoints=None, plan_map=None, highlight=(),
              no_barrier=False, title=""):
    """Everything the page's script needs, as one JSON-able dict.

    Parameters
    ----------
    scenario : Scenario
        The scenario flown or planned.
    categories : dict of str to str
        Region name to category (:func:`~barrierplan.report.geometry.categorize`).
    flight : dict, optional
        :func:`flight_data`'s arrays; None for a plan without a flight.
    waypoints : array_like, shape (n, 3), optional
        Waypoints r_i, m.
    plan_map : dict, optional
        A failed plan's roadmap and voxel top view (as for ``plot_plan_map``).
    highlight : iterable of str
        Region names the diagnosis is about.
    no_barrier : bool
        The flight is the nominal tracker alone (labelled so).
    title : str
        The scene's title.

    Returns
    -------
    dict
        ``scene``, ``dynamic`` and, with a flight, ``plots``, ``cursor_shape`` and ``flight``.
    """
    scene, dynamic = scene_figure(scenario, categories, flight=flight, waypoints=waypoints,
                                  plan_map=plan_map, highlight=highlight, no_barrier=no_barrier,
                                  title=title)
    out = {"scene": scene, "dynamic": dynamic}
    if flight is not None:
        plots, cursor = timeseries_figure(flight, scenario, no_barrier=no_barrier)
        out["plots"] = plots
        out["cursor_shape"] = cursor
        out["flight"] = {k: v for k, v in flight.items() if k != "ref_full"}
    return out


SCRIPT = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("bp-data").textContent);
  var scene = document.getElementById("bp-scene");
  var plots = document.getElementById("bp-plots");
  var config = {displaylogo: false, responsive: true, showLink: false,
                modeBarButtonsToRemove: ["sendDataToCloud"]};
  var ready = [Plotly.newPlot(scene, D.scene.data, D.scene.layout, config)];
  var F = D.flight;
  var state = {index: 0, playing: false};
  window.bpReport = {state: state, data: D};
  if (F && plots) {
    ready.push(Plotly.newPlot(plots, D.plots.data, D.plots.layout, config));
  }
  Promise.all(ready).then(function () {
    document.body.setAttribute("data-bp-ready", "1");
  });
  if (!F) { return; }
  var slider = document.getElementById("bp-slider");
  var play = document.getElementById("bp-play");
  var speed = document.getElementById("bp-speed");
  var n = F.t.length;
  slider.max = String(n - 1);
  function fmt(v, d) {
    if (v === null || v === undefined) { return "n/a"; }
    var a = Math.abs(v);
    if (a !== 0 && (a < 1e-3 || a >= 1e5)) { return v.toExponential(d - 1); }
    return v.toPrecision(d);
  }
  function fixed(v) { return (v === null || v === undefined) ? "n/a" : v.toFixed(2); }
  function set(id, text) { document.getElementById(id).textContent = text; }
  function modeName(m) {
    if (m < 0) { return "controller fault in state " + (-m - 1); }
    if (F.mode_names && m < F.mode_names.length) { return F.mode_names[m]; }
    return String(m);
  }
  var dyn = D.dynamic;
  var sph = dyn.sphere, sc = dyn.scale;
  var scheduled = false;
  state.drawn = -1;
  function draw() {
    // one scene update per animation frame, however many steps were asked for meanwhile
    scheduled = false;
    var k = state.index;
    var x = F.position[0][k], y = F.position[1][k], z = F.position[2][k];
    var rx = F.reference[0][k], ry = F.reference[1][k], rz = F.reference[2][k];
    var wx = F.wind[0][k], wy = F.wind[1][k], wz = F.wind[2][k];
    var bx = [], by = [], bz = [];
    for (var i = 0; i < sph.length; i++) {
      bx.push(rx + sc[0] * sph[i][0]); by.push(ry + sc[1] * sph[i][1]); bz.push(rz + sc[2] * sph[i][2]);
    }
    var upd = {};
    upd["shapes[" + D.cursor_shape + "].x0"] = F.t[k];
    upd["shapes[" + D.cursor_shape + "].x1"] = F.t[k];
    Promise.all([
      Plotly.restyle(scene, {
        x: [F.position[0].slice(0, k + 1), bx, [x, x + wx / 10], [x]],
        y: [F.position[1].slice(0, k + 1), by, [y, y + wy / 10], [y]],
        z: [F.position[2].slice(0, k + 1), bz, [z, z + wz / 10], [z]]
      }, [dyn.trail, dyn.ball, dyn.wind, dyn.vehicle]),
      Plotly.relayout(plots, upd)
    ]).then(function () { if (state.index === k) { state.drawn = k; } });
  }
  function show(k) {
    k = Math.max(0, Math.min(n - 1, k | 0));
    state.index = k;
    state.drawn = -1;
    slider.value = String(k);
    var wx = F.wind[0][k], wy = F.wind[1][k], wz = F.wind[2][k];
    set("bp-time", "t = " + fixed(F.t[k]) + " s");
    set("bp-h0", fmt(F.h0[k], 4));
    set("bp-h1", fmt(F.h1[k], 4));
    set("bp-dev", fmt(F.deviation[k], 4) + " (ε = " + F.epsilon + ")");
    set("bp-wind", "|d| = " + fmt(F.wind_norm[k], 3) + "  (" + fmt(wx, 3) + ", " + fmt(wy, 3) + ", " + fmt(wz, 3) + ")");
    var st = F.status_names[String(F.status[k])] || ("unknown (" + F.status[k] + ")");
    set("bp-filter", st + " (changes the input on " + Math.round(100 * F.active_fraction[k]) + " % of the samples until the next plotted one)");
    set("bp-mode", modeName(F.mode[k]));
    set("bp-pos", "(" + fixed(F.position[0][k]) + ", " + fixed(F.position[1][k]) + ", " + fixed(F.position[2][k]) + ")");
    if (F.nominal && F.nominal.aligned) { set("bp-h0n", fmt(F.nominal.h0[k], 4)); }
    if (!scheduled) { scheduled = true; requestAnimationFrame(draw); }
  }
  window.bpReport.show = show;
  slider.addEventListener("input", function () { show(+slider.value); });
  var last = null;
  function tick(ts) {
    if (!state.playing) { return; }
    if (last === null) { last = ts; }
    var seconds = (ts - last) / 1000 * (+speed.value);
    if (seconds > 0) {
      var target = F.t[state.index] + seconds;
      var k = state.index;
      while (k < n - 1 && F.t[k + 1] <= target) { k++; }
      if (k >= n - 1) { state.playing = false; play.textContent = "▶ play"; show(k); return; }
      if (k !== state.index) { last = ts; show(k); }
    }
    requestAnimationFrame(tick);
  }
  play.addEventListener("click", function () {
    state.playing = !state.playing;
    play.textContent = state.playing ? "❚❚ pause" : "▶ play";
    if (state.playing) {
      if (state.index >= n - 1) { show(0); }
      last = null; requestAnimationFrame(tick);
    }
  });
  function nearest(tv) {
    var lo = 0, hi = n - 1;
    while (lo < hi) { var mid = (lo + hi) >> 1; if (F.t[mid] < tv) { lo = mid + 1; } else { hi = mid; } }
    if (lo > 0 && Math.abs(F.t[lo - 1] - tv) < Math.abs(F.t[lo] - tv)) { lo--; }
    return lo;
  }
  window.bpReport.nearest = nearest;
  Promise.all(ready).then(function () {
    plots.on("plotly_click", function (ev) {
      if (ev && ev.points && ev.points.length) { show(nearest(ev.points[0].x)); }
    });
    show(0);
  });
  document.getElementById("bp-min").addEventListener("click", function () { show(F.min_h0_index); });
})();
"""
