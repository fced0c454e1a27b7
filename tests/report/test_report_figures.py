"""The paper's figures (Figs. 5-7) and the plan map: the flaws a reader hit, each pinned by a test.

The figures are drawn from synthetic traces on small scenarios; ``capture`` keeps the figure
a plotting function would have closed so that its artists can be inspected.
"""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.patches import Polygon, Rectangle
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from report_helpers import mixed_scenario, nominal_of, paper_scenario, synthetic_trace

from barrierplan.report import figures

matplotlib.use("Agg")


@pytest.fixture
def capture(monkeypatch):
    """Figures passed to savefig, kept open (the plotting functions close them)."""
    seen: list[Figure] = []
    real, close = Figure.savefig, figures.plt.close

    def savefig(self, *a, **k):
        seen.append(self)
        return real(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", savefig)
    monkeypatch.setattr(figures.plt, "close", lambda *a, **k: None)
    yield seen
    for f in seen:
        close(f)  # the real one: pyplot.close is still patched until monkeypatch undoes it


def _trajectory(capture, tmp_path, sc=None, **kw):
    sc = sc or mixed_scenario()
    figures.plot_trajectory(tmp_path / "t.png", synthetic_trace(), sc, targets=("t1",), **kw)
    fig = capture[-1]
    fig.canvas.draw()
    ax3d = next(a for a in fig.axes if isinstance(a, Axes3D))
    top = next(a for a in fig.axes if not isinstance(a, Axes3D) and a.get_title() == "top view")
    return fig, ax3d, top


def _label(ax, name):
    hits = [t for t in ax.texts if t.get_text().split("\n")[0] == name]
    assert hits, f"no label for {name!r} in {[t.get_text() for t in ax.texts]}"
    return hits[0]


def test_region_labels_are_drawn_on_top_of_the_path(capture, tmp_path):
    _, _, top = _trajectory(capture, tmp_path)
    others = [a.get_zorder() for a in (*top.lines, *top.collections, *top.patches)]
    for name in ("t1", "home", "o1"):
        text = _label(top, name)
        assert text.get_zorder() > max(others), (name, text.get_zorder(), max(others))
        box = text.get_bbox_patch()
        assert box is not None and box.get_alpha() is not None and box.get_alpha() >= 0.6, \
            "a label needs an opaque background to stay readable over the path"


def test_top_view_legend_is_outside_the_axes(capture, tmp_path):
    fig, _, top = _trajectory(capture, tmp_path)
    legends = [c for c in (*top.get_children(), *fig.legends) if isinstance(c, Legend)]
    assert legends
    r = fig.canvas.get_renderer()
    axes_box = top.get_window_extent(r)
    for leg in legends:
        box = leg.get_window_extent(r)
        assert not box.overlaps(axes_box), "the legend covers part of the map"


def _face(ax, name):
    """The face colour of the top-view patch drawn for region ``name`` (at its label)."""
    x, y = _label(ax, name).get_position()
    for p in ax.patches:
        if isinstance(p, (Rectangle, Polygon)) and p.contains_point(ax.transData.transform((x, y))):
            return to_rgb(p.get_facecolor())
    raise AssertionError(f"no patch under the label of {name}")


def test_regions_are_coloured_as_the_caption_says(capture, tmp_path):
    _, _, top = _trajectory(capture, tmp_path)
    assert _face(top, "t1") == to_rgb(figures.TARGET)
    assert _face(top, "o1") == to_rgb(figures.OBSTACLE)
    assert _face(top, "wedge") == to_rgb(figures.OBSTACLE)
    # "home" is named by the mission (F home) without being a GF target; "parking" is not named
    assert _face(top, "home") == to_rgb(figures.MISSION)
    assert _face(top, "parking") == to_rgb(figures.OTHER)
    assert len({to_rgb(c) for c in (figures.TARGET, figures.OBSTACLE, figures.MISSION, figures.OTHER)}) == 4
    caption = figures.TRAJECTORY_CAPTION.lower()
    for word in ("red", "green", "purple", "grey"):
        assert word in caption
    legend_texts = {t.get_text() for leg in capture[-1].legends for t in leg.get_texts()}
    legend_texts |= {t.get_text() for t in top.get_legend().get_texts()} if top.get_legend() else set()
    assert any("target" in t for t in legend_texts) and any("obstacle" in t for t in legend_texts)


def test_top_view_labels_give_each_box_its_height_range(capture, tmp_path):
    _, _, top = _trajectory(capture, tmp_path)
    assert "z 0–10" in _label(top, "o1").get_text()
    assert "z 2–8" in _label(top, "t1").get_text()
    assert "z 1–4" in _label(top, "home").get_text()
    assert "z 0–6" in _label(top, "wedge").get_text()


def test_3d_axes_are_equal(capture, tmp_path):
    _, ax3d, _ = _trajectory(capture, tmp_path)
    aspect = np.asarray(ax3d.get_box_aspect(), float)
    np.testing.assert_allclose(aspect / aspect[0], np.array([40.0, 30.0, 10.0]) / 40.0, rtol=1e-6)


def test_polytope_regions_are_drawn(capture, tmp_path):
    _, ax3d, top = _trajectory(capture, tmp_path)
    sc = mixed_scenario()
    assert sum(isinstance(c, Poly3DCollection) for c in ax3d.collections) == len(sc.regions)
    wedge = [p for p in top.patches if isinstance(p, Polygon)]
    assert wedge, "the polytope is missing from the top view"
    xy = wedge[0].get_xy()
    np.testing.assert_allclose(sorted(map(tuple, np.round(xy[:3], 6))),
                               sorted([(24.0, 4.0), (32.0, 4.0), (24.0, 12.0)]), atol=1e-6)


def test_plan_map_draws_polytopes_and_heights(capture, tmp_path):
    sc = mixed_scenario()
    grid = np.zeros((8, 6), bool)
    plan_map = {"waypoints": np.array([[5.0, 12.0, 5.0], [20.0, 25.0, 5.0]]), "edges": np.array([[0, 1]]),
                "components": np.array([1, 1]), "voxel_lower": np.zeros(3), "voxel_m": 5.0,
                "reachable_xy": grid, "blocked_xy": grid, "free_xy": grid}
    figures.plot_plan_map(tmp_path / "p.png", sc, plan_map, targets=("t1",), highlight=("t1",))
    ax = capture[-1].axes[0]
    assert any(isinstance(p, Polygon) for p in ax.patches)
    assert "z 0–6" in _label(ax, "wedge").get_text()


def _barriers(capture, tmp_path, nominal=True, **kw):
    tr = synthetic_trace()
    figures.plot_barriers(tmp_path / "b.png", tr, mixed_scenario(),
                          nominal_trace=nominal_of(tr) if nominal else None, **kw)
    fig = capture[-1]
    fig.canvas.draw()
    return fig, tr


def _axes_with(fig, label_part):
    return [a for a in fig.axes if any(label_part in (ln.get_label() or "") for ln in a.lines)]


def test_h0_axis_is_not_scaled_by_the_nominal_flight(capture, tmp_path):
    fig, tr = _barriers(capture, tmp_path)
    (ax,) = [a for a in fig.axes if any(ln.get_label().startswith("$h_0$") and "nominal" not in ln.get_label()
                                        for ln in a.lines)]
    assert not any("nominal" in ln.get_label() for ln in ax.lines), \
        "the nominal flight's h0 (down to -5) squeezes the barrier's h0 onto the zero line"
    # min h0 = 0.0143 > 0 must be visibly above the zero line: 3 % of the panel's height or more
    y0 = ax.transData.transform((0.0, 0.0))[1]
    ymin = ax.transData.transform((0.0, float(np.min(tr.h0))))[1]
    height = ax.get_window_extent().height
    assert (ymin - y0) / height > 0.03, (ymin - y0) / height
    # and the nominal flight is still shown, in a panel of its own
    assert _axes_with(fig, "nominal")


def test_h0_h1_axis_labels_carry_units(capture, tmp_path):
    fig, _ = _barriers(capture, tmp_path, nominal=False)
    labels = [a.get_ylabel() for a in fig.axes]
    assert any("h_0" in s and "[m²]" in s for s in labels), labels
    assert any("h_1" in s and "[m²/s]" in s for s in labels), labels


@pytest.mark.parametrize("summary", [{"use_barrier": False}, {"no_barrier_run": True}])
def test_no_barrier_runs_are_labelled_in_titles_and_legends(capture, tmp_path, summary):
    sc = paper_scenario()
    tr = synthetic_trace(start=(5.0, 5.0, 5.0), end=(25.0, 8.0, 6.0))
    figures.write_figures(tmp_path, tr, sc, waypoints=np.array([[5.0, 5, 5], [25.0, 8, 6]]),
                          targets=("t1", "t2", "t3"), summary=summary)
    assert len(capture) == 3
    for fig in capture:
        title = fig._suptitle.get_text() if fig._suptitle else ""
        assert "no barrier" in title.lower(), title
    traj, bars, _ = capture
    legend = [t.get_text() for a in traj.axes for leg in ([a.get_legend()] if a.get_legend() else [])
              for t in leg.get_texts()] + [t.get_text() for leg in traj.legends for t in leg.get_texts()]
    assert any("flown path" in s and "no barrier" in s for s in legend), legend
    labels = [ln.get_label() for a in bars.axes for ln in a.lines]
    assert any(s.startswith("$h_0$") and "no barrier" in s for s in labels), labels


def test_barrier_runs_are_not_labelled_no_barrier(capture, tmp_path):
    figures.write_figures(tmp_path, synthetic_trace(), mixed_scenario(), targets=("t1",),
                          summary={"use_barrier": True})
    for fig in capture:
        assert "no barrier" not in (fig._suptitle.get_text() if fig._suptitle else "").lower()


def test_waypoint_scatter_is_a_collection(capture, tmp_path):
    """Guard for the label test: waypoints and the start are collections on the top view."""
    _, _, top = _trajectory(capture, tmp_path, waypoints=np.array([[5.0, 12, 5], [33.0, 23, 5]]))
    assert any(isinstance(c, PathCollection) for c in top.collections)


def test_filter_onset_torque_spikes_do_not_set_the_inputs_scale(capture, tmp_path):
    # Three samples of a 40 N m torque spike where the filter switches on must not squash the
    # ±0.03 N m that the rest of the flight shows onto a flat line.
    tr = synthetic_trace()
    tr.u[[500, 501, 502], 1] = 40.0
    figures.plot_inputs(tmp_path / "i.png", tr, paper_scenario())
    fig = capture[-1]
    lo, hi = fig.axes[1].get_ylim()
    assert hi < 1.0 and lo > -1.0, (lo, hi)
    # the ordinary samples still fill a visible part of the panel
    body = np.delete(tr.u[:, 1], [500, 501, 502])
    assert (body.max() - body.min()) / (hi - lo) > 0.3
