"""The obstacle index and the free-space map against brute force, on random box worlds."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from barrierplan.abstraction.freespace import OUTSIDE, FreeSpace
from barrierplan.abstraction.obstacles import ObstacleIndex
from barrierplan.abstraction.regions import (
    Box,
    Region,
    Relation,
    center_box,
    relations,
    segment_box_distance,
)
from barrierplan.abstraction.roadmap import RoadmapSettings, build_roadmap

W1 = np.ones(3)
WS = Box([0, 0, 0], [30, 30, 10])


def _boxes(rng, n, size=(0.3, 3.0)):
    lo = rng.uniform([0, 0, 0], [30, 30, 10], (n, 3))
    hi = lo + rng.uniform(*size, (n, 3))
    return [Box(a, np.minimum(b, [30, 30, 10])) for a, b in zip(lo, hi, strict=True)]


@settings(max_examples=25)
@given(seed=st.integers(0, 10_000), n=st.sampled_from([5, 40, 300]),
       rho=st.floats(0.3, 2.5), w=st.sampled_from([(1, 1, 1), (1, 4, 0.5)]))
def test_the_grid_index_answers_as_the_brute_force_test(seed, n, rho, w):
    rng = np.random.default_rng(seed)
    boxes = _boxes(rng, n)
    index = ObstacleIndex.build(boxes, w, rho, WS)
    a = rng.uniform([0, 0, 0], [30, 30, 10], (400, 3))
    b = a + rng.normal(0, 6, (400, 3))
    b[:50] = a[:50]  # balls
    sw = np.sqrt(np.asarray(w, float))
    brute = np.ones(400, bool)
    for box in boxes:
        brute &= relations(a, b, rho, w, box) == Relation.DISJOINT
    np.testing.assert_array_equal(index.tubes_free(a, b), brute)
    np.testing.assert_array_equal(index.balls_free(a[:50]), brute[:50])
    # the per-segment boxes of segment_box_distance agree with one box at a time
    lo = np.array([boxes[k % n].lower for k in range(400)]) * sw
    hi = np.array([boxes[k % n].upper for k in range(400)]) * sw
    one = [segment_box_distance(a[k:k + 1] * sw, b[k:k + 1] * sw, lo[k], hi[k])[0]
           for k in range(0, 400, 37)]
    np.testing.assert_allclose(segment_box_distance(a * sw, b * sw, lo, hi)[::37], one)


@settings(max_examples=20)
@given(seed=st.integers(0, 10_000), n=st.sampled_from([3, 15, 60]), rho=st.floats(0.5, 2.5))
def test_free_tubes_never_cross_between_free_space_components(seed, n, rho):
    # Soundness of the geometry proof: the two ends of any free tube (a path of free centres)
    # lie in one component of the voxel map.
    rng = np.random.default_rng(seed)
    boxes = _boxes(rng, n, size=(1.0, 12.0))
    free = center_box(WS, rho, W1)
    start = np.array([15.0, 15.0, 5.0])
    space = FreeSpace.build(boxes, W1, rho, WS, free, start)
    index = ObstacleIndex.build(boxes, W1, rho, WS)
    a = rng.uniform(free.lower, free.upper, (3000, 3))
    b = a + rng.normal(0, 5, (3000, 3))
    ok = free.contains(b) & index.tubes_free(a, b)
    ca, cb = space.component_at(a[ok]), space.component_at(b[ok])
    assert np.all(ca > 0) and np.all(ca == cb)


def test_blocked_voxels_are_wholly_inside_a_c_obstacle():
    rng = np.random.default_rng(3)
    boxes = _boxes(rng, 20, size=(1.0, 8.0))
    rho = 1.2
    space = FreeSpace.build(boxes, W1, rho, WS, center_box(WS, rho, W1), [15, 15, 5])
    blocked = np.argwhere(space.blocker >= 0)
    pick = blocked[rng.choice(len(blocked), 200)]
    for idx in pick:
        pts = space.lower + (idx + rng.random((30, 3))) * space.cell
        hit = np.zeros(30, bool)  # refined voxels are covered by several C-obstacles together
        for box in boxes:
            hit |= relations(pts, pts, rho, W1, box) != Relation.DISJOINT
        assert hit.all()  # no free centre in a blocked voxel
    assert np.all(space.blocker[0] == OUTSIDE)  # x < rho: outside the centres' box


def test_the_roadmap_joins_every_pair_within_the_radius():
    # symmetric connection: the edges are exactly the free pairs within r(n)
    walls = [Region("a", Box([0, 14, 0], [12, 16, 10]), frozenset({"obstacle"})),
             Region("b", Box([17, 14, 0], [30, 16, 10]), frozenset({"obstacle"}))]
    rm = build_roadmap([5, 5, 5], WS, walls,
                       RoadmapSettings(2.0, W1, clearance=0.25, connection_radius=9.0),
                       forbidden={"obstacle"}, n_samples=150, rng=2)
    p = rm.waypoints
    i, j = np.triu_indices(rm.n_waypoints, 1)
    near = np.linalg.norm(p[i] - p[j], axis=1) <= 9.0
    free = np.ones(i.size, bool)
    for w in walls:
        free &= relations(p[i], p[j], 2.25, W1, w.shape) == Relation.DISJOINT
    expected = {(int(a), int(b)) for a, b in zip(i[near & free], j[near & free], strict=True)}
    assert {tuple(e) for e in rm.edges.tolist()} == expected
    # the 5 m door is crossed: one component
    assert np.all(rm.components() == 0)
