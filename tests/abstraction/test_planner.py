"""The planner: realizable maps, lazy certification, and the three kinds of "no" with reasons."""

import time

import numpy as np
import pytest
from abstraction_standin import make_standin, paper_layout

from barrierplan.abstraction.planner import (
    DiagnosisKind,
    LegModel,
    PlannerConfig,
    plan,
    planning_problem,
)
from barrierplan.abstraction.regions import Box, Region, Relation, relations

W1 = np.ones(3)
MISSION = "G !obstacle & GF t1 & GF t2 & GF t3"
GOALS = {"t1", "t2", "t3"}
WALLS = [  # close t3's corner of the paper layout (the workspace edges do the rest)
    Region("w1", Box([28, 0, 0], [30, 12, 15]), frozenset({"obstacle"})),
    Region("w2", Box([28, 10, 0], [40, 12, 15]), frozenset({"obstacle"})),
]


def _duration(a, b):
    return 2.0 + float(np.linalg.norm(np.subtract(b, a)))


STANDIN = make_standin({"obstacle"}, GOALS)


def _plan(regions=None, *, formula=MISSION, synthesize=STANDIN, certify=None, seed=0,
          clearance=0.25, **config):
    ws, paper, start = paper_layout()
    problem = planning_problem(start, ws, paper if regions is None else regions, formula,
                               epsilon=2.0, weights=W1, dwell=3.0)
    legs = LegModel(duration=_duration, certify=certify or (lambda a, b, T: True))
    return plan(problem, legs, PlannerConfig(seed=seed, clearance=clearance, **config),
                synthesize=synthesize)


def test_the_paper_layout_is_realizable_and_safe():
    res = _plan()
    assert res.realizable and res.diagnosis is None
    ab, rm = res.abstraction, res.roadmap
    st = res.stats
    assert (st.states, st.transitions, st.waypoints) == (ab.n_states, ab.n_transitions,
                                                         rm.n_waypoints)
    assert st.rounds >= 1 and st.synthesis_calls >= 1 and st.times["total"] > 0
    assert set(res.needed) == GOALS
    labels = ab.system_dict["labels"]
    assert not any("obstacle" in ls for lsets in labels.values() for ls in lsets)
    for p in GOALS:
        assert any(all(p in ls for ls in lsets) for lsets in labels.values())


def test_planning_is_reproducible():
    a, b = _plan(seed=5), _plan(seed=5)
    assert a.abstraction.to_json() == b.abstraction.to_json()
    np.testing.assert_array_equal(a.roadmap.waypoints, b.roadmap.waypoints)
    assert a.stats.rounds == b.stats.rounds


def test_a_target_too_small_for_the_ball_is_a_geometry_answer_before_sampling():
    ws, paper, start = paper_layout()
    small = [r for r in paper if r.name != "t2"] + [
        Region("t2", Box([32, 32, 2], [35, 38, 8]), frozenset({"t2"}))
    ]
    res = _plan(small)
    assert not res.realizable and res.diagnosis.kind is DiagnosisKind.GEOMETRY
    assert "no waypoint fits inside t2" in res.diagnosis.message
    assert "4 x 4 x 4 m" in res.diagnosis.message and "t2 is 3 x 6 x 6 m" in res.diagnosis.message
    assert res.stats.waypoints == 1 and res.stats.synthesis_calls == 0  # decided, not sampled


def test_a_walled_in_target_is_proved_unreachable_naming_it_and_its_walls():
    ws, paper, start = paper_layout()
    res = _plan([*paper, *WALLS])
    d = res.diagnosis
    assert not res.realizable and d.kind is DiagnosisKind.GEOMETRY
    assert d.regions == ("t3",) and "t3" in d.message and "t1" not in d.message
    assert {"w1", "w2"} <= set(d.blockers) and "workspace boundary" in d.blockers
    assert res.stats.waypoints == 1


def test_a_mission_that_needs_only_one_target_ignores_the_walled_in_one():
    ws, paper, start = paper_layout()
    res = _plan([*paper, *WALLS], formula="G !obstacle & GF t1",
                synthesize=make_standin({"obstacle"}, {"t1"}))
    assert res.realizable and res.needed == ("t1",)


def test_an_unsatisfiable_formula_is_a_specification_answer_in_milliseconds():
    t0 = time.process_time()
    res = _plan(formula="G !obstacle & F t1 & G !t1 & GF t2")
    assert time.process_time() - t0 < 2.0
    assert not res.realizable and res.diagnosis.kind is DiagnosisKind.SPECIFICATION
    assert "unsatisfiable" in res.diagnosis.message and res.stats.waypoints == 1


def test_a_formula_the_regions_cannot_show_is_a_specification_answer():
    # t1 and t2 never overlap, so no point shows both
    res = _plan(formula="G !obstacle & F (t1 & t2)")
    assert res.diagnosis.kind is DiagnosisKind.SPECIFICATION
    assert "label sets this map" in res.diagnosis.message


def test_rejected_certificates_are_a_budget_answer_that_says_so():
    res = _plan(certify=lambda a, b, T: False, samples=200, max_rounds=1)
    assert not res.realizable and res.diagnosis.kind is DiagnosisKind.BUDGET
    assert "barrier certificate" in res.diagnosis.message
    assert res.abstraction.state_names == ("xi_0_0",)


def test_a_starved_budget_says_budget_and_names_the_keys():
    ws = Box([0, 0, 0], [20, 40, 10])
    door = [Region("left", Box([0, 19, 0], [7.7, 21, 10]), frozenset({"obstacle"})),
            Region("right", Box([12.3, 19, 0], [20, 21, 10]), frozenset({"obstacle"})),
            Region("t1", Box([2, 32, 2], [18, 38, 8]), frozenset({"t1"}))]
    problem = planning_problem([10, 5, 5], ws, door, "G !obstacle & F t1", epsilon=2.0,
                               weights=W1, dwell=1.0)
    res = plan(problem, LegModel(_duration, lambda a, b, T: True),
               PlannerConfig(samples=3, max_samples=4, clearance=0.25),
               synthesize=make_standin({"obstacle"}, set()))
    assert not res.realizable and res.diagnosis.kind is DiagnosisKind.BUDGET
    assert "max_samples" in res.diagnosis.message and "may still be possible" in res.diagnosis.message
    assert res.stats.waypoints <= 4


class _CountingCertifier:
    def __init__(self, verdict=lambda a, b, T: True, delay=0.0):
        self.calls = {}
        self.verdict = verdict
        self.delay = delay

    def __call__(self, a, b, T):
        # busy, not asleep: the planner's budget is CPU time (a sleeping certifier costs none)
        end = time.process_time() + self.delay
        while time.process_time() < end:
            pass
        ok = bool(self.verdict(a, b, T))
        self.calls[(tuple(a), tuple(b))] = ok
        return ok


def _every_abstract_leg_was_certified(res, cert):
    ab = res.abstraction
    for i, j in zip(ab.leg_from.tolist(), ab.leg_to.tolist(), strict=True):
        if i != j:
            assert cert.calls[(tuple(ab.waypoints[i]), tuple(ab.waypoints[j]))] is True


def test_legs_are_certified_lazily_and_every_abstract_leg_was_certified():
    # Reject every leg that climbs more than 3 m: the planner must route around them.
    cert = _CountingCertifier(lambda a, b, T: b[2] - a[2] <= 3.0)
    res = _plan(certify=cert)
    assert res.realizable
    assert res.stats.certified_legs == len(cert.calls) < res.stats.edges / 4  # lazy
    _every_abstract_leg_was_certified(res, cert)
    assert res.stats.rejected_legs == sum(not v for v in cert.calls.values()) > 0


def test_the_real_synthesizer_on_an_ordering_mission_certifies_only_what_the_policy_uses():
    from barrierplan.discrete.policy import Policy
    from barrierplan.discrete.verify import verify

    formula = "G !obstacle & G(t1 -> F t2) & GF t1 & (!t2 U t1)"
    cert = _CountingCertifier()
    res = _plan(formula=formula, synthesize=None, certify=cert)
    assert res.realizable, res.diagnosis
    ts = res.abstraction.system
    check = verify(ts, formula, Policy.from_dict(res.result.policy.to_dict(), ts))
    assert check.ok, check
    _every_abstract_leg_was_certified(res, cert)
    assert res.stats.certified_legs < res.stats.edges / 4


def test_the_time_budget_is_honoured_inside_a_round():
    cert = _CountingCertifier(delay=0.05)
    res = _plan(certify=cert, time_budget=0.5)
    # at most the legs that fit in the budget (plus the one running when it ran out)
    assert len(cert.calls) <= 0.5 / 0.05 + 1
    if not res.realizable:
        assert res.diagnosis.kind is DiagnosisKind.BUDGET and "time_budget" in res.diagnosis.message


def test_the_time_budget_is_cpu_time_so_other_processes_load_does_not_count():
    # A certifier that waits (for the machine, say) costs no CPU time: the budget is not spent.
    cert = _CountingCertifier()
    slow = lambda a, b, T: (time.sleep(0.02), cert(a, b, T))[1]  # noqa: E731
    res = _plan(certify=slow, time_budget=0.2)
    assert res.realizable, res.diagnosis


def test_every_budget_key_takes_effect():
    cert = _CountingCertifier(lambda a, b, T: False)
    res = _plan(certify=cert, samples=20, max_samples=50, max_rounds=30)
    assert res.stats.waypoints <= 50 and res.stats.samples == 20 and res.stats.max_samples == 50
    res = _plan(certify=cert, samples=20, max_samples=5000, max_rounds=2)
    assert res.stats.rounds == 2


def test_the_start_that_cannot_leave_is_named():
    ws, paper, _ = paper_layout()
    # the start's ball (radius 2) misses o1 at x = 10 but not with 0.25 m of clearance on top
    near = Region("o9", Box([4.1, 11, 0], [6, 13, 15]), frozenset({"obstacle"}))
    problem = planning_problem([2.0, 12.0, 5.0], ws, [*paper, near], MISSION, epsilon=2.0,
                               weights=W1, dwell=1.0)
    res = plan(problem, LegModel(_duration, lambda a, b, T: True), PlannerConfig(clearance=0.25),
               synthesize=STANDIN)
    assert res.diagnosis.kind is DiagnosisKind.GEOMETRY
    assert "no tube can leave the start" in res.diagnosis.message and "o9" in res.diagnosis.message


def _doorway(width):
    ws = Box([0, 0, 0], [20, 40, 10])
    a, b = 10 - width / 2, 10 + width / 2
    regions = [Region("left", Box([0, 19, 0], [a, 21, 10]), frozenset({"obstacle"})),
               Region("right", Box([b, 19, 0], [20, 21, 10]), frozenset({"obstacle"})),
               Region("t1", Box([2, 2, 2], [8, 8, 8]), frozenset({"t1"})),
               Region("t2", Box([12, 32, 2], [18, 38, 8]), frozenset({"t2"}))]
    return regions, planning_problem([10, 10, 5], ws, regions, "G !obstacle & GF t1 & GF t2",
                                     epsilon=2.0, weights=W1, dwell=1.0)


@pytest.mark.parametrize("width", [4.0, 4.4])
def test_a_doorway_narrower_than_the_tube_is_proved_closed(width):
    # the C-obstacles of the two jambs overlap by (4.5 - width) m: no single one covers the
    # seam, their union does (the voxel map refines the voxels both meet)
    _, problem = _doorway(width)
    res = plan(problem, LegModel(_duration, lambda a, b, T: True), PlannerConfig(clearance=0.25),
               synthesize=make_standin({"obstacle"}, {"t1", "t2"}))
    d = res.diagnosis
    assert d.kind is DiagnosisKind.GEOMETRY and d.regions == ("t2",)
    assert {"left", "right"} <= set(d.blockers)


@pytest.mark.parametrize("width", [4.6, 5.0, 6.0, 8.0])
def test_a_doorway_wider_than_the_tube_is_found_with_default_settings(width):
    ws = Box([0, 0, 0], [20, 40, 10])
    a, b = 10 - width / 2, 10 + width / 2
    regions = [Region("left", Box([0, 19, 0], [a, 21, 10]), frozenset({"obstacle"})),
               Region("right", Box([b, 19, 0], [20, 21, 10]), frozenset({"obstacle"})),
               Region("t1", Box([2, 2, 2], [8, 8, 8]), frozenset({"t1"})),
               Region("t2", Box([12, 32, 2], [18, 38, 8]), frozenset({"t2"}))]
    problem = planning_problem([10, 10, 5], ws, regions, "G !obstacle & GF t1 & GF t2",
                               epsilon=2.0, weights=W1, dwell=1.0)
    for seed in range(3):
        res = plan(problem, LegModel(_duration, lambda a, b, T: True),
                   PlannerConfig(clearance=0.25, seed=seed),
                   synthesize=make_standin({"obstacle"}, {"t1", "t2"}))
        assert res.realizable, (seed, res.diagnosis)
        ab = res.abstraction
        for shape in (regions[0].shape, regions[1].shape):
            legs = ab.leg_from != ab.leg_to
            rel = relations(ab.r_from[legs], ab.r_to[legs], 2.25, W1, shape)
            assert np.all(rel == Relation.DISJOINT)


# ------------------------------------------------------------------ random box worlds
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

BIG = Box([0, 0, 0], [40, 40, 12])


def _clutter(rng, n, keep_clear):
    """Random obstacle boxes, none within 2.5 m of the boxes in ``keep_clear``."""
    out = []
    while len(out) < n:
        lo = rng.uniform(BIG.lower, BIG.upper)
        hi = np.minimum(lo + rng.uniform(1.0, 9.0, 3), BIG.upper)
        if all(np.any(lo > c.upper + 2.5) or np.any(hi < c.lower - 2.5) for c in keep_clear):
            out.append(Region(f"o{len(out)}", Box(lo, hi), frozenset({"obstacle"})))
    return out


@settings(max_examples=12)
@given(seed=st.integers(0, 10_000), n=st.integers(5, 40), y=st.floats(8.0, 32.0))
def test_random_worlds_with_a_free_corridor_are_realizable(seed, n, y):
    rng = np.random.default_rng(seed)
    # an L-shaped corridor, 2 (rho + 0.5) wide: start -> along x -> along y to the target
    corridor = [Box([2, 2, 3.5], [38, 8, 8.5]), Box([32, 2, 3.5], [38, y + 4, 8.5])]
    regions = _clutter(rng, n, corridor) + [
        Region("t1", Box([2, 2, 3], [8, 8, 9]), frozenset({"t1"})),
        Region("t2", Box([32, y - 3, 3], [38, y + 3, 9]), frozenset({"t2"})),
    ]
    problem = planning_problem([5, 5, 6], BIG, regions, "G !obstacle & GF t1 & GF t2",
                               epsilon=2.0, weights=W1, dwell=1.0)
    res = plan(problem, LegModel(_duration, lambda a, b, T: True),
               PlannerConfig(clearance=0.25, seed=seed),
               synthesize=make_standin({"obstacle"}, {"t1", "t2"}))
    assert res.realizable, res.diagnosis


@settings(max_examples=12)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 30), corner=st.floats(18.0, 28.0))
def test_random_worlds_with_a_walled_in_target_are_a_geometry_answer_naming_it(seed, n, corner):
    rng = np.random.default_rng(seed)
    c = corner
    shell = [Box([c, c, 0], [c + 10, c + 1, 12]), Box([c, c, 0], [c + 1, c + 10, 12]),
             Box([c + 9, c, 0], [c + 10, c + 10, 12]), Box([c, c + 9, 0], [c + 10, c + 10, 12])]
    inner = Box([c + 2, c + 2, 3], [c + 8, c + 8, 9])
    keep = [Box([2, 2, 2], [8, 8, 8]), Box([c - 1, c - 1, 0], [c + 11, c + 11, 12])]
    regions = ([Region(f"s{k}", b, frozenset({"obstacle"})) for k, b in enumerate(shell)]
               + _clutter(rng, n, keep)
               + [Region("t1", Box([2, 2, 2], [8, 8, 8]), frozenset({"t1"})),
                  Region("t2", inner, frozenset({"t2"}))])
    problem = planning_problem([5, 5, 5], BIG, regions, "G !obstacle & GF t1 & GF t2",
                               epsilon=2.0, weights=W1, dwell=1.0)
    res = plan(problem, LegModel(_duration, lambda a, b, T: True),
               PlannerConfig(clearance=0.25, seed=seed),
               synthesize=make_standin({"obstacle"}, {"t1", "t2"}))
    d = res.diagnosis
    assert d is not None and d.kind is DiagnosisKind.GEOMETRY, d
    assert d.regions == ("t2",) and {"s0", "s1", "s2", "s3"} & set(d.blockers)
