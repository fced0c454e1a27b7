"""Geometry of balls, tubes and regions: hand-computed cases and brute-force cross-checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import optimize

from barrierplan.abstraction.regions import (
    TOLERANCE,
    Ball,
    Box,
    Polytope,
    Region,
    Relation,
    Tube,
    center_box,
    intersect_shapes,
    label_sets,
    label_sets_batch,
    relation,
    relations,
    segment_box_distance,
    weighted_norm,
)
from barrierplan.errors import ScenarioError

W1 = np.ones(3)
UNIT = Box([0, 0, 0], [1, 1, 1])


# ------------------------------------------------------------------ hand-computed


def test_weighted_norm_hand_values():
    assert weighted_norm([1.0, 2.0, 2.0], W1) == pytest.approx(3.0)
    assert weighted_norm([1.0, 0.0, 0.0], [4.0, 1.0, 1.0]) == pytest.approx(2.0)
    np.testing.assert_allclose(weighted_norm(np.eye(3), [1.0, 4.0, 9.0]), [1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    "p0, p1, expected",
    [
        ([2, 0.5, 0.5], [3, 0.5, 0.5], 1.0),  # beyond a face, segment pointing away
        ([0.5, 0.5, 0.5], [5, 5, 5], 0.0),  # starts inside
        ([-1, 2, 0.5], [2, 2, 0.5], 1.0),  # parallel to the face y = 1, passing over it
        ([2, 2, 2], [2, 2, 2], np.sqrt(3.0)),  # a point at the corner diagonal
        ([3, 0, 0.5], [0, 3, 0.5], np.sqrt(0.5)),  # passes the edge x = y = 1 diagonally
        ([2, 2, -5], [2, 2, 5], np.sqrt(2.0)),  # passes the vertical edge (1, 1, z)
        ([-1, -1, -1], [2, 2, 2], 0.0),  # through the box along the diagonal
    ],
)
def test_segment_box_distance_hand(p0, p1, expected):
    d = segment_box_distance([p0], [p1], UNIT.lower, UNIT.upper)[0]
    assert d == pytest.approx(expected, abs=1e-12)


def test_segment_box_distance_matches_scalar_minimization():
    rng = np.random.default_rng(3)
    p0 = rng.uniform(-5, 6, (200, 3))
    p1 = rng.uniform(-5, 6, (200, 3))
    lo, hi = np.array([0.0, -1.0, 0.5]), np.array([2.0, 1.5, 3.0])
    ours = segment_box_distance(p0, p1, lo, hi)
    for k in range(200):

        def f(s, k=k):
            q = p0[k] + s * (p1[k] - p0[k])
            g = np.maximum(np.maximum(lo - q, 0), q - hi)
            return float(g @ g)

        grid = np.linspace(0, 1, 2001)[:, None]
        q = p0[k] + grid * (p1[k] - p0[k])
        gaps = np.maximum(np.maximum(lo - q, 0), q - hi)
        s0 = float(grid[np.argmin(np.sum(gaps * gaps, axis=1)), 0])
        res = optimize.minimize_scalar(
            f,
            bounds=(max(0, s0 - 1e-3), min(1, s0 + 1e-3)),
            method="bounded",
            options={"xatol": 1e-12},
        )
        ref = np.sqrt(min(res.fun, f(s0)))
        assert ours[k] <= ref + 1e-9  # the exact minimum is never above a sampled value
        assert ours[k] == pytest.approx(ref, abs=1e-5)


def test_ball_touching_face_is_not_disjoint_and_just_apart_is():
    box = Box([0, 0, 0], [10, 10, 10])
    assert relation(Ball([12.0, 5, 5], 2.0, W1), box) is Relation.INTERSECTS  # touches x = 10
    assert relation(Ball([12.0 + 1e-6, 5, 5], 2.0, W1), box) is Relation.DISJOINT


def test_ball_inside_touching_face_is_not_proven_contained():
    box = Box([0, 0, 0], [4, 4, 4])
    assert relation(Ball([2, 2, 2], 2.0, W1), box) is Relation.INTERSECTS
    assert relation(Ball([2, 2, 2], 2.0 - 1e-6, W1), box) is Relation.CONTAINED


def test_capsule_clipping_a_corner():
    box = Box([0, 0, 0], [1, 1, 10])
    # The segment x + y = 3 at z = 5 passes sqrt(0.5) from the edge (1, 1, z).
    tube = Tube([3, 0, 5], [0, 3, 5], 0.75, W1)
    assert relation(tube, box) is Relation.INTERSECTS
    assert relation(Tube([3, 0, 5], [0, 3, 5], 0.70, W1), box) is Relation.DISJOINT
    # Both ends far from the box: only the middle of the capsule comes close.
    assert relation(Tube([4, -2, 5], [-2, 4, 5], 0.75, W1), box) is Relation.INTERSECTS


def test_capsule_contained_iff_both_end_balls_are():
    box = Box([0, 0, 0], [10, 10, 10])
    assert relation(Tube([2.5, 2.5, 5], [7.5, 7.5, 5], 2.0, W1), box) is Relation.CONTAINED
    assert relation(Tube([2.5, 2.5, 5], [8.5, 7.5, 5], 2.0, W1), box) is Relation.INTERSECTS


def test_weights_change_the_ball_shape():
    # With w = (4, 1, 1) the ball of radius 2 has half-width 1 along x.
    box = Box([0, -10, -10], [3, 10, 10])
    assert relation(Ball([1.5, 0, 0], 2.0, [4, 1, 1]), box) is Relation.CONTAINED
    assert relation(Ball([4.5, 0, 0], 2.0, [4, 1, 1]), box) is Relation.DISJOINT
    assert relation(Ball([4.5, 0, 0], 2.0, W1), box) is Relation.INTERSECTS


def test_center_box_and_the_paper_targets():
    cb = center_box(Box([32, 32, 2], [38, 38, 8]), 2.0, W1)
    np.testing.assert_allclose(cb.lower, [34, 34, 4], atol=1e-8)
    np.testing.assert_allclose(cb.upper, [36, 36, 6], atol=1e-8)
    assert center_box(Box([0, 0, 0], [4, 4, 4]), 2.0, W1) is None  # exactly 4 m: not proven
    centers = np.random.default_rng(0).uniform(cb.lower, cb.upper, (100, 3))
    rel = relations(centers, centers, 2.0, W1, Box([32, 32, 2], [38, 38, 8]))
    assert np.all(rel == Relation.CONTAINED)


def test_intersect_shapes():
    a, b = Box([0, 0, 0], [2, 2, 2]), Box([1, 1, 1], [3, 3, 3])
    c = intersect_shapes(a, b)
    np.testing.assert_array_equal(c.lower, [1, 1, 1])
    np.testing.assert_array_equal(c.upper, [2, 2, 2])
    assert intersect_shapes(a, Box([2.5, 0, 0], [3, 1, 1])) is None
    face = intersect_shapes(a, Box([2, 0, 0], [3, 1, 1]))  # shared face: degenerate box
    assert face.lower[0] == face.upper[0] == 2
    tri = Polytope([[-1, 0, 0], [0, -1, 0], [1, 1, 0], [0, 0, 1], [0, 0, -1]], [0, 0, 1, 1, 0])
    assert isinstance(intersect_shapes(tri, a), Polytope)
    assert intersect_shapes(tri, Box([5, 5, 0], [6, 6, 1])) is None


def test_validation_messages():
    with pytest.raises(ScenarioError, match="below upper"):
        Box([0, 2, 0], [1, 1, 1])
    with pytest.raises(ScenarioError, match="empty"):
        Polytope([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], [0.0, -1.0, 1.0, 1.0])
    with pytest.raises(ScenarioError, match="unbounded"):
        Polytope([[1.0, 0.0], [0.0, 1.0]], [1.0, 1.0])
    with pytest.raises(ScenarioError, match="zero row"):
        Polytope([[0.0, 0.0], [1.0, 0.0]], [1.0, 1.0])
    with pytest.raises(ScenarioError, match="positive"):
        Ball([0, 0, 0], 2.0, [1, 0, 1])
    with pytest.raises(ScenarioError, match="radius"):
        Tube([0, 0, 0], [1, 1, 1], -1.0, W1)
    with pytest.raises(ScenarioError, match="non-empty string"):
        Region("", UNIT, frozenset({"a"}))


# ------------------------------------------------------------------ brute force


def _capsule_samples(rng, a, b, radius, w, n):
    """Points of the capsule: uniform in it (rejection) plus points on its boundary."""
    sw = np.sqrt(w)
    s = rng.random(n)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    rho = radius * rng.random(n) ** (1 / 3)
    rho[: n // 3] = radius  # boundary points
    centers = a + s[:, None] * (b - a)
    return centers + rho[:, None] * direction / sw


def _random_polytope(rng):
    c = rng.uniform(-3, 3, 3)
    normals = rng.normal(size=(8, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = normals @ c + rng.uniform(0.5, 3.0, 8)
    extra = np.vstack([np.eye(3), -np.eye(3)])  # keep it bounded
    return Polytope(np.vstack([normals, extra]), np.concatenate([offsets, extra @ c + 4.0]))


@pytest.mark.parametrize("kind", ["box", "polytope"])
def test_relations_agree_with_samples(kind):
    rng = np.random.default_rng(11 if kind == "box" else 12)
    n = 300 if kind == "box" else 60
    counts = {r: 0 for r in Relation}
    for _ in range(n):
        if kind == "box":
            lo = rng.uniform(-4, 2, 3)
            shape = Box(lo, lo + rng.uniform(0.5, 8, 3))
        else:
            shape = _random_polytope(rng)
        w = rng.uniform(0.3, 3.0, 3)
        slo, shi = shape.bounds()
        cloud = rng.uniform(slo, shi, (400, 3))
        cloud = cloud[shape.contains(cloud)]
        a = cloud[0] + rng.normal(0, 1.5, 3)
        b = a + rng.normal(0, 1.5, 3) * (rng.random() < 0.7)
        radius = float(rng.uniform(0.1, 1.0))
        rel = relation(Tube(a, b, radius, w), shape)
        counts[rel] += 1
        pts = _capsule_samples(rng, a, b, radius, w, 3000)
        inside = shape.contains(pts)
        if rel is Relation.DISJOINT:
            assert not inside.any()
        elif rel is Relation.CONTAINED:
            assert inside.all()
        # The region's own points never lie in a tube proven disjoint.
        lo, hi = shape.bounds()
        region_pts = rng.uniform(lo, hi, (3000, 3))
        region_pts = region_pts[shape.contains(region_pts)]
        if rel is Relation.DISJOINT:
            assert not Tube(a, b, radius, w).contains(region_pts).any()
    assert min(counts.values()) > 0, counts  # every outcome was exercised


def test_box_relations_are_exact_away_from_the_tolerance():
    """A box tube test that says INTERSECTS has a witness point within radius + tolerance."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        lo = rng.uniform(-4, 2, 3)
        box = Box(lo, lo + rng.uniform(0.2, 5, 3))
        a, b = rng.uniform(-8, 8, 3), rng.uniform(-8, 8, 3)
        radius = float(rng.uniform(0.2, 2.5))
        rel = relation(Tube(a, b, radius, W1), box)
        s = np.linspace(0, 1, 4001)[:, None]
        seg = a + s * (b - a)
        closest = np.clip(seg, box.lower, box.upper)
        dmin = np.min(np.linalg.norm(seg - closest, axis=1))
        if rel is Relation.INTERSECTS:
            assert dmin <= radius + 1e-2
            # ... and it is not contained: an end ball leaves the box.
            ends = np.array([a, b])
            assert np.any((ends - radius < box.lower - 1e-12) | (ends + radius > box.upper + 1e-12))


def test_polytope_form_of_a_box_gives_the_same_relations():
    rng = np.random.default_rng(8)
    box = Box([0, 0, 0], [3, 2, 4])
    poly = box.as_polytope()
    a = rng.uniform(-5, 8, (300, 3))
    b = a + rng.normal(0, 3, (300, 3))
    w = np.array([1.0, 2.0, 0.5])
    rb = relations(a, b, 1.0, w, box)
    rp = relations(a, b, 1.0, w, poly)
    sw = np.sqrt(w)
    dist = segment_box_distance(a * sw, b * sw, box.lower * sw, box.upper * sw)
    clear = np.abs(dist - 1.0) > 1e-6  # away from touching, both must agree
    np.testing.assert_array_equal(rb[clear], rp[clear])


# ------------------------------------------------------------------ labels (eq. 11)


def _region(name, lo, hi, labels=None):
    return Region(name, Box(lo, hi), frozenset(labels or [name]))


def _as_lists(sets):
    return sorted(sorted(s) for s in sets)


def test_labels_hand_cases():
    t = _region("t", [0, 0, 0], [6, 6, 6])
    u = _region("u", [4, 0, 0], [10, 6, 6])
    assert _as_lists(label_sets(Ball([2, 3, 3], 1.5, W1), [t, u])) == [["t"]]
    assert _as_lists(label_sets(Ball([3, 3, 3], 2.5, W1), [t, u])) == [["t"], ["t", "u"]]
    # crossing t's boundary into the open: both {t} and {}
    assert _as_lists(label_sets(Tube([3, 3, 3], [3, 20, 3], 2.0, W1), [t, u])) == [
        [],
        ["t"],
        ["t", "u"],
    ]
    far = _region("far", [20, 20, 20], [21, 21, 21])
    assert _as_lists(label_sets(Ball([3, 3, 3], 1.0, W1), [far])) == [[]]


def test_labels_intersection_must_meet_the_tube():
    # Two regions that overlap far from the tube: the tube meets each, not their overlap.
    a = _region("a", [0, 0, 0], [10, 1, 1])
    b = _region("b", [9, 0, 0], [10, 10, 1])
    tube = Tube([0.5, 3, 0.5], [6, 3, 0.5], 2.5, W1)  # meets a (below) but not b
    assert _as_lists(label_sets(tube, [a, b])) == [[], ["a"]]
    tube2 = Tube([2, 3, 0.5], [7, 8, 0.5], 2.5, W1)  # meets a and b, not their corner overlap
    rel = relations([tube2.r_from], [tube2.r_to], 2.5, W1, intersect_shapes(a.shape, b.shape))
    assert rel[0] == Relation.DISJOINT
    assert _as_lists(label_sets(tube2, [a, b])) == [[], ["a"], ["b"]]


def test_labels_are_sound_against_dense_samples():
    rng = np.random.default_rng(21)
    regions = [
        _region("t1", [0, 0, 0], [5, 5, 5]),
        _region("t2", [3, 3, 0], [9, 7, 5]),
        _region("o", [6, -2, 0], [8, 3, 5], ["obstacle", "wall"]),
        Region("p", _random_polytope(rng), frozenset({"p"})),
    ]
    a = rng.uniform(-2, 9, (80, 3))
    b = a + rng.normal(0, 3, (80, 3))
    w = np.array([1.0, 1.5, 0.7])
    radius = 1.2
    sets = label_sets_batch(a, b, radius, w, regions)
    for k in range(80):
        pts = _capsule_samples(rng, a[k], b[k], radius, w, 4000)
        member = np.stack([r.shape.contains(pts) for r in regions], axis=1)
        seen = {
            frozenset().union(*(regions[i].labels for i in np.flatnonzero(row)))
            for row in np.unique(member, axis=0)
        }
        assert seen <= sets[k], (k, seen, sets[k])


def test_tolerance_is_small():
    assert 0 < TOLERANCE < 1e-6


# ------------------------------------------------------------------ properties


_coord = st.floats(-10, 10, allow_nan=False)
_vec = st.tuples(_coord, _coord, _coord)


@settings(max_examples=80, deadline=None)
@given(
    a=_vec,
    b=_vec,
    lo=_vec,
    size=st.tuples(*[st.floats(0.1, 8)] * 3),
    r=st.floats(0.05, 3),
    shrink=st.floats(0.1, 0.99),
)
def test_relations_are_monotone_in_the_radius(a, b, lo, size, r, shrink):
    box = Box(lo, np.add(lo, size))
    big = relation(Tube(a, b, r, W1), box)
    small = relation(Tube(a, b, r * shrink, W1), box)
    if big is Relation.DISJOINT:
        assert small is Relation.DISJOINT
    if big is Relation.CONTAINED:
        assert small is Relation.CONTAINED
    # a tube contains its end balls, so it is never "more contained" than they are
    ends = [relation(Ball(c, r, W1), box) for c in (a, b)]
    if big is Relation.CONTAINED:
        assert ends == [Relation.CONTAINED] * 2
    if big is Relation.DISJOINT:
        assert ends == [Relation.DISJOINT] * 2


def test_the_paper_gap_between_o1_and_o4_is_closed_for_epsilon_2():
    """o1's corner (14, 10) and o4's corner (18, 10) are 4 m apart: no ε = 2 tube passes."""
    o1, o4 = Box([10, 10, 0], [14, 30, 15]), Box([18, 0, 0], [22, 10, 15])
    rng = np.random.default_rng(2)
    x = rng.uniform(14, 18, 500)  # where the segment crosses y = 10
    a = np.stack([x - rng.uniform(-3, 3, 500), np.full(500, 5.0), np.full(500, 5.0)], axis=1)
    b = 2 * np.stack([x, np.full(500, 10.0), np.full(500, 5.0)], axis=1) - a
    hit = (relations(a, b, 2.0, W1, o1) != Relation.DISJOINT) | (
        relations(a, b, 2.0, W1, o4) != Relation.DISJOINT
    )
    assert hit.all()
    assert relation(Ball([16, 10, 5], 2.0 - 1e-6, W1), o1) is Relation.DISJOINT  # narrower: free


def test_subnormal_segment_direction_is_a_point():
    # found by hypothesis: a direction of 1e-308 overflowed the face-crossing quotient
    d = segment_box_distance([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.1125369292536007e-308]], [0, 0, 0], [1, 1, 2])
    assert float(d[0]) == 0.0
    far = segment_box_distance([[3.0, 0.0, 0.0]], [[3.0, 0.0, 1e-308]], [0, 0, 0], [1, 1, 2])
    assert float(far[0]) == 2.0
