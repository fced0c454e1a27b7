"""The paper's figures, drawn from a trace: Fig. 5 (trajectory), Fig. 6 (barriers), Fig. 7 (inputs).

Algorithms return data; this module only draws it. Every function takes plain arrays (a trace
with the fields of docs/formats.md's ``trace.npz``) and writes a PNG.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from barrierplan.report import geometry as geo  # noqa: E402
from barrierplan.report.data import NO_BARRIER_TAG, NO_BARRIER_TITLE, is_no_barrier  # noqa: E402

OBSTACLE = geo.OBSTACLE
TARGET = geo.TARGET
MISSION = geo.MISSION
OTHER = geo.OTHER
PATH = "#1f77b4"
NOMINAL = "orange"

#: What report.html writes under each figure (the colours said here are the ones drawn).
TRAJECTORY_CAPTION = ("Fig. 5 — the flight in 3-D and from above. Regions: " + geo.COLOUR_WORDS
                      + "; the top view gives each region's height range (z, m). Blue: the flown "
                      "path; dashed: the reference r0(t), the centre of the ε-tube; dots: waypoints.")
BARRIERS_CAPTION = ("Fig. 6 — h0 (m²) and h1 (m²/s) of the barrier on a symmetric-log axis (so that "
                    "a small positive minimum stays visibly above 0), the nominal tracker's h0 in a "
                    "panel of its own, and the deviation ‖r − r0‖ against ε; grey: gusts.")
INPUTS_CAPTION = "Fig. 7 — nominal (dashed) and supervised (solid) inputs; orange: the filter changes the input."
PLAN_CAPTION = ("Why no plan: the free space a tube from the start can reach (blue), the sampled "
                "roadmap, and the regions (" + geo.COLOUR_WORDS + ")")

_LABEL_ZORDER = 20
_LABEL_BOX = dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="none", alpha=0.75)


def _tex(text) -> str:
    """Text for matplotlib: a '$' would start mathtext (and a lone one fails to draw)."""
    return str(text).replace("$", r"\$")


def _gust_windows(scenario):
    return [(w.start, w.end) for w in scenario.disturbance.wind if w.kind == "gust"]


def _draw_regions_top(ax, scenario, categories, *, highlight=(), alpha=0.35):
    """Every region's footprint (boxes and polytopes) with its name and height range on top."""
    for r in scenario.regions:
        color = geo.CATEGORIES[categories[r.name]][0]
        lw = 2.5 if r.name in highlight else 0.8
        if r.kind == "box":
            ax.add_patch(plt.Rectangle(r.lower[:2], r.upper[0] - r.lower[0], r.upper[1] - r.lower[1],
                                       facecolor=color, alpha=alpha, edgecolor=color, lw=lw))
        else:
            xy = geo.region_outline_xy(r, scenario.workspace)
            if len(xy) < 3:
                continue
            ax.add_patch(plt.Polygon(xy, closed=True, facecolor=color, alpha=alpha, edgecolor=color, lw=lw))
        c = geo.region_centre(r, scenario.workspace)
        if r.kind != "box":  # the centroid of the footprint, inside a convex polygon
            c = np.append(geo.region_outline_xy(r, scenario.workspace).mean(axis=0), c[2])
        ax.text(c[0], c[1], f"{_tex(r.name)}\n{geo.z_text(r, scenario.workspace)}", ha="center",
                va="center", fontsize=7, zorder=_LABEL_ZORDER, bbox=_LABEL_BOX)


def _category_handles(categories):
    from matplotlib.patches import Patch

    present = [c for c in geo.CATEGORIES if c in set(categories.values())]
    return [Patch(facecolor=geo.CATEGORIES[c][0], alpha=0.45, label=geo.CATEGORIES[c][1]) for c in present]


def plot_trajectory(path, trace, scenario, *, waypoints=None, targets=(), nominal_trace=None,
                    title=None, summary=None) -> None:
    """Fig. 5: the workspace, the regions (colours: ``TRAJECTORY_CAPTION``), the flown path, the waypoints.

    Parameters
    ----------
    path : path-like
        The PNG to write.
    trace : Trace
        The flight: position and reference r0(t), m.
    scenario : Scenario
        Its workspace, regions (m), mission and ε.
    waypoints : array_like, shape (n, 3), optional
        The roadmap's waypoints r_i, m.
    targets : iterable of str
        Propositions drawn as targets.
    nominal_trace : Trace, optional
        The nominal tracker's flight under the same wind.
    title : str, optional
        Figure title; default the scenario's name and mission.
    summary : dict, optional
        The run's ``summary.json``; marks a ``--no-barrier`` flight.
    """
    no_barrier = is_no_barrier(summary)
    categories = geo.categorize(scenario.regions, scenario.specification, targets)
    fig = plt.figure(figsize=(14, 6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    top = fig.add_subplot(1, 2, 2)
    for r in scenario.regions:
        color = geo.CATEGORIES[categories[r.name]][0]
        faces = geo.region_faces(r, scenario.workspace)
        if not faces:
            continue
        alpha = 0.18 if color == OBSTACLE else 0.22
        ax.add_collection3d(Poly3DCollection(faces, facecolor=color, edgecolor=color, linewidths=0.3,
                                             alpha=alpha))
    _draw_regions_top(top, scenario, categories)
    p = np.asarray(trace.position)
    ref = np.asarray(trace.reference)
    flown = f"flown path ({NO_BARRIER_TAG})" if no_barrier else "flown path"
    eps = scenario.barrier.epsilon
    if nominal_trace is not None:
        q = np.asarray(nominal_trace.position)
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color=NOMINAL, lw=0.8, alpha=0.8, label="nominal only (no barrier)")
        top.plot(q[:, 0], q[:, 1], color=NOMINAL, lw=0.8, alpha=0.8, label="nominal only (no barrier)")
    ref_label = f"reference $r_0(t)$ (tube radius ε = {eps:g} m)"
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], color="k", lw=0.6, ls="--", alpha=0.5, label=ref_label)
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color=PATH, lw=1.2, label=flown)
    top.plot(ref[:, 0], ref[:, 1], color="k", lw=0.6, ls="--", alpha=0.5, label=ref_label)
    top.plot(p[:, 0], p[:, 1], color=PATH, lw=1.2, label=flown)
    if waypoints is not None and len(waypoints):
        w = np.asarray(waypoints)
        ax.scatter(w[:, 0], w[:, 1], w[:, 2], s=6, color="k", alpha=0.5, label="waypoints")
        top.scatter(w[:, 0], w[:, 1], s=6, color="k", alpha=0.5, label="waypoints")
    ax.scatter(*p[0], color="k", marker="o", s=30)
    top.scatter(*p[0, :2], color="k", marker="o", s=30, zorder=5, label="start")
    lo, hi = scenario.workspace.lower, scenario.workspace.upper
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]),
           xlabel="x [m]", ylabel="y [m]", zlabel="z [m]")
    ax.set_box_aspect(tuple(float(b - a) for a, b in zip(lo, hi)))  # metres look like metres
    top.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), xlabel="x [m] (east)", ylabel="y [m] (north)",
            aspect="equal", title="top view")
    handles, _ = top.get_legend_handles_labels()
    top.legend(handles=handles + _category_handles(categories), loc="upper left",
               bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7)
    head = title or f"{_tex(scenario.name)}: {_tex(scenario.specification)}"
    fig.suptitle(f"{head} — {NO_BARRIER_TITLE}" if no_barrier else head)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _symlog(ax, values):
    """A symmetric-log y axis whose linear part ends one decade below |min| (so a small
    positive minimum sits visibly above 0, and a negative one is not spread over decades)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    top = float(np.abs(v).max()) if v.size else 1.0
    ref = abs(float(v.min())) if v.size else 1.0
    ref = max(ref, 1e-6 * top, 1e-12)
    lin = 10.0 ** math.floor(math.log10(ref))
    ax.set_yscale("symlog", linthresh=lin, linscale=0.5)
    return lin


def _mark_min(ax, t, values, unit, color):
    if not np.isfinite(values).any():
        return
    k = int(np.nanargmin(np.where(np.isfinite(values), values, np.nan)))
    ax.plot([t[k]], [values[k]], marker="v", color=color, ms=6, ls="none",
            label=f"min {values[k]:.4g} {unit} at t = {t[k]:.4g} s")


def plot_barriers(path, trace, scenario, *, nominal_trace=None, summary=None) -> None:
    """Fig. 6: h0 and h1 over time (symlog), the nominal flight's h0 apart, and ||r - r0||_W against epsilon.

    Parameters
    ----------
    path : path-like
        The PNG to write.
    trace : Trace
        The flight: t (s), h0 (m²), h1 (m²/s), position and reference r0 (m).
    scenario : Scenario
        Its ε (m) and norm weights W are drawn.
    nominal_trace : Trace, optional
        The nominal tracker's flight under the same wind (a panel of its own).
    summary : dict, optional
        The run's ``summary.json``; marks a ``--no-barrier`` flight in titles and legends.
    """
    no_barrier = is_no_barrier(summary)
    tag = f" ({NO_BARRIER_TAG})" if no_barrier else " (barrier)"
    t = np.asarray(trace.t)
    w = np.asarray(scenario.barrier.norm_weights)
    e = np.asarray(trace.position) - np.asarray(trace.reference)
    dev = np.sqrt((w * e * e).sum(axis=1))
    h0, h1 = np.asarray(trace.h0), np.asarray(trace.h1)
    panels = 4 if nominal_trace is not None else 3
    fig, axes = plt.subplots(panels, 1, figsize=(10, 2.5 * panels), sharex=True)
    ax_h0, ax_h1, ax_dev = axes[0], axes[-2], axes[-1]
    ax_h0.plot(t, h0, color=PATH, lw=1.0, label="$h_0$" + tag)
    _mark_min(ax_h0, t, h0, "m²", PATH)
    _symlog(ax_h0, h0)
    ax_h1.plot(t, h1, color="purple", lw=1.0, label="$h_1$" + tag)
    _mark_min(ax_h1, t, h1, "m²/s", "purple")
    _symlog(ax_h1, h1)
    ax_dev.plot(t, dev, color=PATH, lw=1.0, label=r"$\|r - r_0\|$" + tag)
    if nominal_trace is not None:
        ax_nom = axes[1]
        hn = np.asarray(nominal_trace.h0)
        tn = np.asarray(nominal_trace.t)
        ax_nom.plot(tn, hn, color=NOMINAL, lw=0.9, label="$h_0$ nominal only (no barrier, same wind)")
        _mark_min(ax_nom, tn, hn, "m²", NOMINAL)
        _symlog(ax_nom, hn)
        ax_nom.set_ylabel("$h_0$ [m²]\nnominal only")
        en = np.asarray(nominal_trace.position) - np.asarray(nominal_trace.reference)
        ax_dev.plot(tn, np.sqrt((w * en * en).sum(axis=1)), color=NOMINAL, lw=0.8, alpha=0.8,
                    label="nominal only (no barrier)")
    ax_dev.axhline(scenario.barrier.epsilon, color=OBSTACLE, ls="--", lw=1.0, label=r"$\epsilon$")
    for ax in axes[:-1]:
        ax.axhline(0.0, color="k", lw=0.6)
    for a, b in _gust_windows(scenario):
        for ax in axes:
            ax.axvspan(a, min(b, t[-1]), color="0.85", zorder=0)
    ax_h0.set_ylabel("$h_0$ [m²]")
    ax_h1.set_ylabel("$h_1$ [m²/s]")
    ax_dev.set_ylabel("distance [m]")
    ax_dev.set_xlabel("time [s]  (grey: gust)")
    for ax in axes:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)
    head = "Barrier functions and deviation from the reference (paper Fig. 6)"
    fig.suptitle(f"{head}\n{NO_BARRIER_TITLE}" if no_barrier else head)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def input_labels(scenario, m: int) -> list[str]:
    """The names with units of the m inputs of the scenario's plant (its System's ``input_labels``).

    Parameters
    ----------
    scenario : Scenario
    m : int
        Columns of the trace's ``u``.

    Returns
    -------
    list of str
        The plant's labels, or ``$u_i$`` when they do not name m inputs.
    """
    labels = list(scenario.closed_loop().plant.input_labels)
    return labels if len(labels) == m else [f"$u_{i + 1}$" for i in range(m)]


def plot_inputs(path, trace, scenario, *, summary=None) -> None:
    """Fig. 7: nominal inputs (dashed) and applied inputs after the safety filter (solid).

    Parameters
    ----------
    path : path-like
        The PNG to write.
    trace : Trace
        The flight: t (s), nominal and applied inputs (f_z in N, τ in N m).
    scenario : Scenario
        Its gust windows (s) are shaded.
    summary : dict, optional
        The run's ``summary.json``; marks a ``--no-barrier`` flight.
    """
    no_barrier = is_no_barrier(summary)
    t = np.asarray(trace.t)
    un, u = np.asarray(trace.u_nominal), np.asarray(trace.u)
    names = input_labels(scenario, u.shape[1])
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 2 * len(names)), sharex=True)
    active = np.abs(u - un).max(axis=1) > 1e-9
    applied = f"applied ({NO_BARRIER_TAG})" if no_barrier else "applied"
    for i, ax in enumerate(axes):
        ax.plot(t, u[:, i], color=PATH, lw=1.0, label=applied)
        ax.plot(t, un[:, i], color="k", lw=0.8, ls="--", alpha=0.7, label="nominal")
        ax.set_ylabel(names[i])
        lo, hi = np.percentile(np.concatenate([u[:, i], un[:, i]]), [0.5, 99.5])
        pad = 0.15 * (hi - lo) + 1e-6
        ax.set_ylim(lo - pad, hi + pad)
        ax.fill_between(t, 0, 1, where=active, transform=ax.get_xaxis_transform(), color="#ffbb78",
                        alpha=0.4, lw=0, label="filter active")
        for a, b in _gust_windows(scenario):
            ax.axvspan(a, min(b, t[-1]), color="0.85", zorder=0)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]  (grey: gust, orange: filter overrides the nominal input)")
    head = "Nominal and supervised control inputs (paper Fig. 7)"
    fig.suptitle(f"{head}\n{NO_BARRIER_TITLE}" if no_barrier else head)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(folder, trace, scenario, *, waypoints=None, targets=(), nominal_trace=None,
                  summary=None) -> dict:
    """Write trajectory.png, barriers.png and inputs.png into ``folder/figures``; return paths.

    ``summary`` (the run's summary dict, optional) marks a ``--no-barrier`` flight
    (``use_barrier`` false or ``no_barrier_run`` true): every title and legend then says so.

    Parameters
    ----------
    folder : path-like
        The run folder; ``figures/`` is created in it.
    trace : Trace
        The flight.
    scenario : Scenario
        The scenario flown.
    waypoints : array_like, shape (n, 3), optional
        The roadmap's waypoints r_i, m.
    targets : iterable of str
        Propositions drawn as targets.
    nominal_trace : Trace, optional
        The nominal tracker's flight under the same wind.
    summary : dict, optional
        The run's ``summary.json``.

    Returns
    -------
    dict of str to pathlib.Path
        ``trajectory``, ``barriers`` and ``inputs``.
    """
    figdir = Path(folder) / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    paths = {
        "trajectory": figdir / "trajectory.png",
        "barriers": figdir / "barriers.png",
        "inputs": figdir / "inputs.png",
    }
    plot_trajectory(paths["trajectory"], trace, scenario, waypoints=waypoints, targets=targets,
                    nominal_trace=nominal_trace, summary=summary)
    plot_barriers(paths["barriers"], trace, scenario, nominal_trace=nominal_trace, summary=summary)
    plot_inputs(paths["inputs"], trace, scenario, summary=summary)
    return paths


def plot_plan_map(path, scenario, plan_map, *, targets=(), highlight=()) -> None:
    """Top view of why a plan failed: free space reachable from the start, roadmap, regions.

    ``plan_map`` holds plain arrays: ``waypoints`` (n, 3), ``edges`` (m, 2), ``components``
    (n,) of the roadmap, and the voxel map's top view ``reachable_xy`` / ``free_xy`` /
    ``blocked_xy`` (bool grids, axis 0 = x) with ``voxel_lower`` and ``voxel_m``. ``highlight`` names regions the
    diagnosis is about (outlined).

    Parameters
    ----------
    path : path-like
        The PNG to write.
    scenario : Scenario
        Its regions and mission colour the map.
    plan_map : dict
        The arrays above (positions and ``voxel_m`` in m).
    targets : iterable of str
        Propositions drawn as targets.
    highlight : iterable of str
        Region names to outline.
    """
    fig, ax = plt.subplots(figsize=(8, 8))
    lo = np.asarray(plan_map["voxel_lower"])[:2]
    h = float(plan_map["voxel_m"])
    reach = np.asarray(plan_map["reachable_xy"], float)
    blocked = np.asarray(plan_map["blocked_xy"], float)
    extent = (lo[0], lo[0] + h * reach.shape[0], lo[1], lo[1] + h * reach.shape[1])
    pocket = np.asarray(plan_map.get("free_xy", reach), float)
    shade = np.zeros(reach.shape + (4,))
    shade[pocket > 0] = (1.0, 0.75, 0.3, 0.45)  # free centres no tube from the start reaches
    shade[reach > 0] = (0.55, 0.8, 1.0, 0.45)  # centres a tube from the start may reach
    shade[blocked > 0] = (0.3, 0.3, 0.3, 0.35)  # no free centre at any height
    ax.imshow(np.transpose(shade, (1, 0, 2)), origin="lower", extent=extent, interpolation="nearest")
    categories = geo.categorize(scenario.regions, scenario.specification, targets)
    _draw_regions_top(ax, scenario, categories, highlight=highlight)
    w = np.asarray(plan_map["waypoints"])
    e = np.asarray(plan_map["edges"]).reshape(-1, 2)
    comp = np.asarray(plan_map["components"])
    if e.size:
        segs = np.stack([w[e[:, 0], :2], w[e[:, 1], :2]], axis=1)
        start_side = comp[e[:, 0]] == comp[0]
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segs[start_side], colors=PATH, linewidths=0.3, alpha=0.5))
        ax.add_collection(LineCollection(segs[~start_side], colors="orange", linewidths=0.3,
                                         alpha=0.5))
    if len(w):
        main = comp == comp[0]
        ax.scatter(w[main, 0], w[main, 1], s=5, color=PATH, label="waypoints joined to the start")
        if (~main).any():
            ax.scatter(w[~main, 0], w[~main, 1], s=5, color="orange", label="other roadmap components")
        ax.scatter(w[0, 0], w[0, 1], s=40, color="k", marker="o", zorder=7, label="start")
    ws_lo, ws_hi = scenario.workspace.lower, scenario.workspace.upper
    ax.set(xlim=(ws_lo[0], ws_hi[0]), ylim=(ws_lo[1], ws_hi[1]), xlabel="x [m]", ylabel="y [m]",
           aspect="equal",
           title="Top view: free space reachable from the start (blue),\nfree but cut off from it "
                 "(orange), blocked at every height (grey)")
    ax.title.set_fontsize(9)
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _category_handles(categories), loc="upper left",
              bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
