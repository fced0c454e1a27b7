"""The incremental planner on the built-in layout and on missions that must fail, with reasons."""

import numpy as np
import pytest
from abstraction_standin import make_standin, paper_layout

from barrierplan.abstraction.planner import PlannerBudget, plan
from barrierplan.abstraction.regions import Box, Region

W1 = np.ones(3)
MISSION = "G !obstacle & GF t1 & GF t2 & GF t3"
GOALS = {"t1", "t2", "t3"}


def _duration(a, b):
    return 2.0 + float(np.linalg.norm(np.subtract(b, a)))


STANDIN = make_standin({"obstacle"}, GOALS)


def _plan(
    regions=None,
    *,
    synthesize=STANDIN,
    required=GOALS,
    certify=None,
    seed=0,
    budget=None,
    formula=MISSION,
    **kw,
):
    ws, paper, start = paper_layout()
    return plan(
        start,
        ws,
        paper if regions is None else regions,
        formula,
        epsilon=2.0,
        weights=W1,
        forbidden={"obstacle"},
        duration=_duration,
        certify=certify or (lambda a, b, T: True),
        dwell=3.0,
        synthesize=synthesize,
        required=required,
        seed=seed,
        clearance=0.25,
        connection_radius=14.0,
        budget=budget
        or PlannerBudget(
            initial_samples=60, samples_per_round=30, max_waypoints=400, max_rounds=12
        ),
        **kw,
    )


def test_the_paper_layout_is_realizable_and_safe():
    res = _plan()
    assert res.realizable and res.diagnosis is None
    ab, rm = res.abstraction, res.roadmap
    st = res.stats
    assert (st.states, st.transitions, st.waypoints) == (
        ab.n_states,
        ab.n_transitions,
        rm.n_waypoints,
    )
    assert st.rounds >= 1 and st.synthesis_calls >= 1 and st.times["total"] > 0
    # No state may show an obstacle; every target has a certain visit.
    labels = ab.system_dict["labels"]
    assert not any("obstacle" in ls for lsets in labels.values() for ls in lsets)
    for p in GOALS:
        assert any(all(p in ls for ls in lsets) for lsets in labels.values())


def test_planning_is_reproducible():
    a, b = _plan(seed=5), _plan(seed=5)
    assert a.abstraction.to_json() == b.abstraction.to_json()
    np.testing.assert_array_equal(a.roadmap.waypoints, b.roadmap.waypoints)
    assert a.stats.rounds == b.stats.rounds


def test_the_whole_roadmap_abstraction_is_larger_and_also_realizable():
    res = _plan(skeleton=False)
    assert res.realizable and not res.stats.skeleton
    routed = _plan()
    assert routed.stats.skeleton and routed.stats.states < res.stats.states


def test_a_target_too_small_for_the_ball_is_named():
    ws, paper, start = paper_layout()
    small = [r for r in paper if r.name != "t2"] + [
        Region("t2", Box([32, 32, 2], [35, 38, 8]), frozenset({"t2"}))
    ]
    res = _plan(small, budget=PlannerBudget(initial_samples=20, samples_per_round=10, max_rounds=2))
    assert not res.realizable
    assert "no waypoint fits inside t2" in res.diagnosis
    assert "4 x 4 x 4 m" in res.diagnosis and "t2 is 3 x 6 x 6 m" in res.diagnosis
    assert res.stats.rounds == 2


def test_a_walled_in_target_is_reported_as_not_connected():
    ws, paper, start = paper_layout()
    walls = [
        Region("w1", Box([28, 0, 0], [30, 12, 15]), frozenset({"obstacle"})),
        Region("w2", Box([28, 10, 0], [40, 12, 15]), frozenset({"obstacle"})),
    ]
    res = _plan(
        [*paper, *walls],
        budget=PlannerBudget(initial_samples=60, samples_per_round=40, max_rounds=3),
    )
    assert not res.realizable
    assert "t3 is not connected to the start without crossing obstacle" in res.diagnosis
    assert "t1" not in res.diagnosis and "t2" not in res.diagnosis
    assert res.result is not None and res.stats.synthesis_calls == 1  # only the last round


def test_rejected_certificates_are_reported():
    res = _plan(
        certify=lambda a, b, T: False,
        budget=PlannerBudget(initial_samples=40, samples_per_round=10, max_rounds=2),
    )
    assert not res.realizable
    assert "barrier certificate failed" in res.diagnosis
    assert res.abstraction.state_names == ("xi_0_0",)


def test_a_mission_that_needs_only_one_target_ignores_the_others():
    ws, paper, start = paper_layout()
    walls = [
        Region("w1", Box([28, 0, 0], [30, 12, 15]), frozenset({"obstacle"})),
        Region("w2", Box([28, 10, 0], [40, 12, 15]), frozenset({"obstacle"})),
    ]

    def only_t1(system, formula):
        return make_standin({"obstacle"}, {"t1"})(system, formula)

    res = _plan([*paper, *walls], synthesize=only_t1, required=None, formula="G !obstacle & GF t1")
    assert res.realizable


def test_the_real_synthesizer_finds_a_policy_that_passes_the_independent_check():
    pytest.importorskip("barrierplan.discrete.synthesize")
    verify_mod = pytest.importorskip("barrierplan.discrete.verify")
    from barrierplan.discrete.policy import Policy

    res = _plan(synthesize=None, skeleton=True)  # default: barrierplan.discrete's synthesize
    assert res.realizable, res.diagnosis
    ts = res.abstraction.system
    policy = res.result.policy
    check = verify_mod.verify(ts, MISSION, Policy.from_dict(policy.to_dict(), ts))
    assert check.ok, check


class _CountingCertifier:
    def __init__(self, verdict=lambda a, b, T: True):
        self.calls = {}
        self.verdict = verdict

    def __call__(self, a, b, T):
        ok = bool(self.verdict(a, b, T))
        self.calls[(tuple(a), tuple(b))] = ok
        return ok


def test_legs_are_certified_lazily_and_every_abstract_leg_was_certified():
    # Reject every leg that climbs more than 3 m: the planner must route around them.
    cert = _CountingCertifier(lambda a, b, T: b[2] - a[2] <= 3.0)
    res = _plan(certify=cert)
    assert res.realizable
    ab = res.abstraction
    n_legs = 2 * res.stats.edges
    assert res.stats.certified_legs == len(cert.calls) < n_legs / 2  # lazy: few legs checked
    for i, j in zip(ab.leg_from.tolist(), ab.leg_to.tolist(), strict=True):
        if i != j:
            key = (tuple(ab.waypoints[i]), tuple(ab.waypoints[j]))
            assert cert.calls[key] is True
    assert res.stats.rejected_legs == sum(not v for v in cert.calls.values()) > 0


def test_a_target_cut_off_in_the_roadmap_costs_only_route_certificates():
    ws, paper, start = paper_layout()
    walls = [
        Region("w1", Box([28, 0, 0], [30, 12, 15]), frozenset({"obstacle"})),
        Region("w2", Box([28, 10, 0], [40, 12, 15]), frozenset({"obstacle"})),
    ]
    cert = _CountingCertifier()
    res = _plan(
        [*paper, *walls],
        certify=cert,
        budget=PlannerBudget(initial_samples=60, samples_per_round=40, max_rounds=2),
    )
    assert not res.realizable
    # Only the legs on the routes to t1 and t2 were certified, never the whole roadmap.
    assert 0 < len(cert.calls) < res.stats.edges
