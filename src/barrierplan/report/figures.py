"""The paper's figures, drawn from a trace: Fig. 5 (trajectory), Fig. 6 (barriers), Fig. 7 (inputs).

Algorithms return data; this module only draws it. Every function takes plain arrays (a trace
with the fields of docs/formats.md's ``trace.npz``) and writes a PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

OBSTACLE = "#d62728"
TARGET = "#2ca02c"
OTHER = "#7f7f7f"
PATH = "#1f77b4"


def _box_faces(lo, hi):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    idx = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 3, 7, 4]]
    return [v[i] for i in idx]


def _region_color(region, targets) -> str:
    if "obstacle" in region.labels:
        return OBSTACLE
    if set(region.labels) & set(targets):
        return TARGET
    return OTHER


def _gust_windows(scenario):
    return [(w.start, w.end) for w in scenario.disturbance.wind if w.kind == "gust"]


def plot_trajectory(path, trace, scenario, *, waypoints=None, targets=(), nominal_trace=None,
                    title=None) -> None:
    """Fig. 5: the workspace, obstacles (red), targets (green), the flown path, the waypoints."""
    fig = plt.figure(figsize=(13, 6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    top = fig.add_subplot(1, 2, 2)
    for r in scenario.regions:
        if r.kind != "box":
            continue
        color = _region_color(r, targets)
        alpha = 0.18 if color == OBSTACLE else 0.22
        ax.add_collection3d(Poly3DCollection(_box_faces(r.lower, r.upper), facecolor=color,
                                             edgecolor=color, linewidths=0.3, alpha=alpha))
        top.add_patch(plt.Rectangle(r.lower[:2], r.upper[0] - r.lower[0], r.upper[1] - r.lower[1],
                                    facecolor=color, alpha=0.35, edgecolor=color))
        top.text((r.lower[0] + r.upper[0]) / 2, (r.lower[1] + r.upper[1]) / 2, r.name,
                 ha="center", va="center", fontsize=8)
    p = np.asarray(trace.position)
    ref = np.asarray(trace.reference)
    if nominal_trace is not None:
        q = np.asarray(nominal_trace.position)
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color="orange", lw=0.8, alpha=0.8, label="nominal only (no barrier)")
        top.plot(q[:, 0], q[:, 1], color="orange", lw=0.8, alpha=0.8, label="nominal only (no barrier)")
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], color="k", lw=0.6, ls="--", alpha=0.5, label="reference $r_0(t)$")
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color=PATH, lw=1.2, label="flown path")
    top.plot(ref[:, 0], ref[:, 1], color="k", lw=0.6, ls="--", alpha=0.5, label="reference $r_0(t)$")
    top.plot(p[:, 0], p[:, 1], color=PATH, lw=1.2, label="flown path")
    if waypoints is not None and len(waypoints):
        w = np.asarray(waypoints)
        ax.scatter(w[:, 0], w[:, 1], w[:, 2], s=6, color="k", alpha=0.5, label="waypoints")
        top.scatter(w[:, 0], w[:, 1], s=6, color="k", alpha=0.5, label="waypoints")
    ax.scatter(*p[0], color="k", marker="o", s=30)
    top.scatter(*p[0, :2], color="k", marker="o", s=30, zorder=5, label="start")
    lo, hi = scenario.workspace.lower, scenario.workspace.upper
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]),
           xlabel="x [m]", ylabel="y [m]", zlabel="z [m]")
    top.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), xlabel="x [m] (east)", ylabel="y [m] (north)",
            aspect="equal", title="top view")
    top.legend(loc="upper right", fontsize=7)
    fig.suptitle(title or f"{scenario.name}: {scenario.specification}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_barriers(path, trace, scenario, *, nominal_trace=None) -> None:
    """Fig. 6: h0 and h1 over time, and the distance ||r - r0||_W against epsilon."""
    t = np.asarray(trace.t)
    w = np.asarray(scenario.barrier.norm_weights)
    e = np.asarray(trace.position) - np.asarray(trace.reference)
    dev = np.sqrt((w * e * e).sum(axis=1))
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    axes[0].plot(t, trace.h0, color=PATH, lw=1.0, label="$h_0$ (barrier)")
    axes[1].plot(t, trace.h1, color="purple", lw=1.0, label="$h_1$ (barrier)")
    axes[2].plot(t, dev, color=PATH, lw=1.0, label=r"$\|r - r_0\|$ with barrier")
    if nominal_trace is not None:
        en = np.asarray(nominal_trace.position) - np.asarray(nominal_trace.reference)
        axes[0].plot(nominal_trace.t, nominal_trace.h0, color="orange", lw=0.8, alpha=0.8, label="$h_0$ nominal only")
        axes[2].plot(nominal_trace.t, np.sqrt((w * en * en).sum(axis=1)), color="orange", lw=0.8,
                     alpha=0.8, label="nominal only")
    axes[2].axhline(scenario.barrier.epsilon, color=OBSTACLE, ls="--", lw=1.0, label=r"$\epsilon$")
    for ax in axes[:2]:
        ax.axhline(0.0, color="k", lw=0.6)
    for a, b in _gust_windows(scenario):
        for ax in axes:
            ax.axvspan(a, min(b, t[-1]), color="0.85", zorder=0)
    axes[0].set_ylabel("$h_0$")
    axes[1].set_ylabel("$h_1$")
    axes[2].set_ylabel("distance [m]")
    axes[2].set_xlabel("time [s]  (grey: gust)")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle("Barrier functions and deviation from the reference (paper Fig. 6)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_inputs(path, trace, scenario) -> None:
    """Fig. 7: nominal inputs (dashed) and applied inputs after the safety filter (solid)."""
    t = np.asarray(trace.t)
    un, u = np.asarray(trace.u_nominal), np.asarray(trace.u)
    names = ["$f_z$ [N]", r"$\tau_1$ [N m]", r"$\tau_2$ [N m]", r"$\tau_3$ [N m]"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    active = np.abs(u - un).max(axis=1) > 1e-9
    for i, ax in enumerate(axes):
        ax.plot(t, u[:, i], color=PATH, lw=1.0, label="applied")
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
    fig.suptitle("Nominal and supervised control inputs (paper Fig. 7)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(folder, trace, scenario, *, waypoints=None, targets=(), nominal_trace=None) -> dict:
    """Write trajectory.png, barriers.png and inputs.png into ``folder/figures``; return paths."""
    figdir = Path(folder) / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    paths = {
        "trajectory": figdir / "trajectory.png",
        "barriers": figdir / "barriers.png",
        "inputs": figdir / "inputs.png",
    }
    plot_trajectory(paths["trajectory"], trace, scenario, waypoints=waypoints, targets=targets,
                    nominal_trace=nominal_trace)
    plot_barriers(paths["barriers"], trace, scenario, nominal_trace=nominal_trace)
    plot_inputs(paths["inputs"], trace, scenario)
    return paths


def plot_plan_map(path, scenario, plan_map, *, targets=(), highlight=()) -> None:
    """Top view of why a plan failed: free space reachable from the start, roadmap, regions.

    ``plan_map`` holds plain arrays: ``waypoints`` (n, 3), ``edges`` (m, 2), ``components``
    (n,) of the roadmap, and the voxel map's top view ``reachable_xy`` / ``free_xy`` /
    ``blocked_xy`` (bool grids, axis 0 = x) with ``voxel_lower`` and ``voxel_m``. ``highlight`` names regions the
    diagnosis is about (outlined).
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
    for r in scenario.regions:
        if r.kind != "box":
            continue
        color = _region_color(r, targets)
        ax.add_patch(plt.Rectangle(r.lower[:2], r.upper[0] - r.lower[0], r.upper[1] - r.lower[1],
                                   facecolor=color, alpha=0.35, edgecolor=color,
                                   lw=2.5 if r.name in highlight else 0.8))
        ax.text((r.lower[0] + r.upper[0]) / 2, (r.lower[1] + r.upper[1]) / 2,
                f"{r.name}\nz {r.lower[2]:g}–{r.upper[2]:g}", ha="center", va="center", fontsize=7,
                zorder=6)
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
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
