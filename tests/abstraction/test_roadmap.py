"""The sampling roadmap: admissible waypoints and edges, reproducibility, incremental growth."""

import numpy as np
import pytest
from abstraction_standin import paper_layout

from barrierplan.abstraction.regions import Box, Region, Relation, Tube, relations
from barrierplan.abstraction.roadmap import RoadmapSettings, build_roadmap
from barrierplan.errors import ScenarioError

W1 = np.ones(3)


def _paper_roadmap(n=80, seed=0, clearance=0.25):
    ws, regions, start = paper_layout()
    return build_roadmap(
        start,
        ws,
        regions,
        RoadmapSettings(epsilon=2.0, weights=W1, clearance=clearance, connection_radius=14.0),
        forbidden={"obstacle"},
        n_samples=n,
        rng=seed,
    )


def test_waypoints_and_tubes_avoid_forbidden_regions_and_stay_in_the_workspace():
    rm = _paper_roadmap()
    ws, regions, start = paper_layout()
    obstacles = [r for r in regions if "obstacle" in r.labels]
    np.testing.assert_array_equal(rm.waypoints[0], start)
    sampled = rm.waypoints[1:]
    rho = 2.0 + 0.25
    assert np.all(sampled - rho >= ws.lower) and np.all(sampled + rho <= ws.upper)
    a, b = rm.waypoints[rm.edges[:, 0]], rm.waypoints[rm.edges[:, 1]]
    rng = np.random.default_rng(0)
    for o in obstacles:
        assert np.all(relations(rm.waypoints, rm.waypoints, rho, W1, o.shape) == Relation.DISJOINT)
        assert np.all(relations(a, b, rho, W1, o.shape) == Relation.DISJOINT)
        # brute force: points of the obstacle never lie in any edge's tube
        pts = rng.uniform(o.shape.lower, o.shape.upper, (400, 3))
        for i, j in rm.edges[:50]:
            assert not Tube(rm.waypoints[i], rm.waypoints[j], rho, W1).contains(pts).any()


def test_edges_are_short_and_valid():
    rm = _paper_roadmap()
    assert rm.edges.shape[1] == 2 and len(rm.edges) > rm.n_waypoints
    assert np.all(rm.edges[:, 0] < rm.edges[:, 1])
    lengths = np.linalg.norm(rm.waypoints[rm.edges[:, 0]] - rm.waypoints[rm.edges[:, 1]], axis=1)
    assert np.all(lengths <= 14.0 + 1e-12)
    assert len({tuple(e) for e in rm.edges.tolist()}) == len(rm.edges)


def test_seeded_reproducibility_and_extension():
    a, b, c = _paper_roadmap(seed=3), _paper_roadmap(seed=3), _paper_roadmap(seed=4)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    np.testing.assert_array_equal(a.edges, b.edges)
    assert a.waypoints.shape != c.waypoints.shape or not np.array_equal(a.waypoints, c.waypoints)
    rng1, rng2 = np.random.default_rng(9), np.random.default_rng(9)
    e1, e2 = a.extend(25, rng1), a.extend(25, rng2)
    np.testing.assert_array_equal(e1.waypoints, e2.waypoints)
    assert e1.n_waypoints == a.n_waypoints + 25
    np.testing.assert_array_equal(e1.waypoints[: a.n_waypoints], a.waypoints)  # indices stable
    old = {tuple(e) for e in a.edges.tolist()}
    assert old <= {tuple(e) for e in e1.edges.tolist()}
    assert a.n_waypoints == 81  # the original value is unchanged


def test_goal_bias_places_visits_inside_every_target():
    rm = _paper_roadmap(n=60)
    for p in ("t1", "t2", "t3"):
        visits = rm.visits(p)
        assert visits.size > 0
        lo, hi = {
            "t1": ([4, 34, 4], [6, 36, 6]),
            "t2": ([34, 34, 4], [36, 36, 6]),
            "t3": ([34, 4, 4], [36, 6, 6]),
        }[p]
        assert np.all((rm.waypoints[visits] >= lo) & (rm.waypoints[visits] <= hi))


def test_the_paper_layout_connects_every_target_to_the_start():
    rm = _paper_roadmap(n=150, seed=1)
    comp = rm.components()
    for p in ("t1", "t2", "t3"):
        assert np.any(comp[rm.visits(p)] == comp[0]), p


def test_a_walled_in_target_is_never_sampled_nor_connected():
    ws = Box([0, 0, 0], [40, 40, 15])
    walls = [
        Region(f"w{k}", Box(lo, hi), frozenset({"obstacle"}))
        for k, (lo, hi) in enumerate(
            [
                ([26, 26, 0], [28, 40, 15]),
                ([26, 26, 0], [40, 28, 15]),
            ]
        )
    ]
    target = Region("t", Box([30, 30, 2], [38, 38, 8]), frozenset({"t"}))
    rm = build_roadmap(
        [2, 2, 5],
        ws,
        [*walls, target],
        RoadmapSettings(epsilon=2.0, weights=W1, connection_radius=14.0),
        forbidden={"obstacle"},
        n_samples=120,
        rng=0,
    )
    # nothing is sampled where no tube from the start can go: the enclosed corner stays empty
    assert rm.visits("t").size == 0
    assert not np.any(np.all(rm.waypoints[1:] >= [26, 26, 0], axis=1))
    assert rm.space.component_at([[34.0, 34.0, 5.0]])[0] != rm.space.component_at([[2, 2, 5]])[0]


def test_start_inside_an_obstacle_is_rejected():
    ws, regions, _ = paper_layout()
    with pytest.raises(ScenarioError, match="o1"):
        build_roadmap([12, 20, 5], ws, regions, RoadmapSettings(2.0, W1), forbidden={"obstacle"})
    with pytest.raises(ScenarioError, match="outside the workspace"):
        build_roadmap([50, 20, 5], ws, regions, RoadmapSettings(2.0, W1), forbidden={"obstacle"})


def test_goal_fits_reports_a_target_too_small_for_the_ball():
    ws = Box([0, 0, 0], [40, 40, 15])
    small = Region("t2", Box([30, 30, 2], [33.9, 38, 8]), frozenset({"t2"}))
    rm = build_roadmap([2, 2, 5], ws, [small], RoadmapSettings(2.0, W1), forbidden=set())
    assert rm.goal_fits() == {"t2": False}
    assert rm.visits("t2").size == 0
