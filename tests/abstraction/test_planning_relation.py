"""Section III-C abstraction: Fig. 4's transition structure, purge, labels, durations, JSON."""

import json

import numpy as np
import pytest

from barrierplan.abstraction.planning_relation import build_abstraction, certify_legs
from barrierplan.abstraction.regions import Box, Region
from barrierplan.abstraction.roadmap import RoadmapSettings, build_roadmap
from barrierplan.errors import SolverError

W1 = np.ones(3)
WS = Box([0, 0, 0], [40, 40, 15])
TARGET = Region("t", Box([16, 0, 0], [24, 8, 10]), frozenset({"t"}))
# Three waypoints, pairwise connected (Fig. 4 with I = {0, 1, 2}); waypoint 2 sits in target t.
POINTS = [[10.0, 4.0, 5.0], [20.0, 4.0, 5.0]]


def _fig4(certify=lambda a, b, T: True, regions=(TARGET,), **kw):
    rm = build_roadmap(
        [2.0, 4.0, 5.0],
        WS,
        regions,
        RoadmapSettings(epsilon=2.0, weights=W1, connection_radius=30.0),
        forbidden=set(),
    )
    rm = rm.add_waypoints(POINTS)
    dur = kw.pop("duration", lambda a, b: float(np.linalg.norm(b - a)))
    return build_abstraction(rm, duration=dur, certify=certify, dwell=5.0, **kw)


def _triples(ab):
    return {tuple(t) for t in ab.system_dict["transitions"]}


def test_fig4_transitions_out_of_the_middle_states():
    ab = _fig4()
    got = _triples(ab)
    # ξ_10: steering from X_1 to X_0. μ_0 stays in X_0, μ_1 steers back, μ_2 steers to X_2.
    for i in (0, 1, 2):
        src = f"xi_1_{i}"
        out = {(u, t) for s, u, t in got if s == src}
        expected = {(f"mu_{i}", f"xi_{i}_{i}")} | {
            (f"mu_{k}", f"xi_{i}_{k}") for k in (0, 1, 2) if k != i
        }
        assert out == expected, (src, out)
    assert len(ab.state_names) == 9 and ab.n_inputs == 3
    assert ab.n_transitions == 9 * 3  # every state: one hold + two legs
    # The hold state keeps itself: ξ_jj -μ_j-> ξ_jj.
    assert ("xi_2_2", "mu_2", "xi_2_2") in got


def test_json_is_exactly_the_contract_format():
    ab = _fig4()
    d = ab.system_dict
    assert set(d) == {"states", "initial", "inputs", "transitions", "labels", "durations"}
    assert d["initial"] == ["xi_0_0"] and d["states"][0] == "xi_0_0"
    assert all(isinstance(s, str) for s in d["states"]) and len(set(d["states"])) == 9
    names, inputs = set(d["states"]), set(d["inputs"])
    assert all(s in names and u in inputs and t in names for s, u, t in d["transitions"])
    assert json.loads(json.dumps(d)) == d == json.loads(ab.to_json())
    assert all(
        isinstance(ls, list) and all(isinstance(x, list) for x in ls) for ls in d["labels"].values()
    )
    d["states"].append("junk")  # a fresh copy every time: the abstraction is immutable
    assert "junk" not in ab.system_dict["states"]


def test_durations_are_the_time_spent_in_the_state_left():
    ab = _fig4()
    dur = ab.system_dict["durations"]
    assert dur["xi_0_1"] == {"mu_1": 8.0, "mu_0": 8.0, "mu_2": 8.0}
    assert dur["xi_1_1"] == {"mu_0": 5.0, "mu_1": 5.0, "mu_2": 5.0}
    k = ab.index("xi_1_2")
    assert ab.T[k] == pytest.approx(10.0) and ab.T[ab.index("xi_2_2")] == 5.0


def test_leg_arrays_are_aligned_with_the_state_order():
    ab = _fig4()
    for n, name in enumerate(ab.state_names):
        _, i, j = name.split("_")
        assert (ab.leg_from[n], ab.leg_to[n]) == (int(i), int(j))
        np.testing.assert_array_equal(ab.r_from[n], ab.waypoints[int(i)])
        np.testing.assert_array_equal(ab.r_to[n], ab.waypoints[int(j)])
    table = ab.successor_table()
    for s, u, t in ab.transitions.tolist():
        assert table[s, u] == t
    assert (table >= 0).sum() == ab.n_transitions
    assert [f"mu_{j}" for j in ab.input_waypoint] == list(ab.input_names)


def test_labels_come_from_the_ball_and_the_tube():
    ab = _fig4()
    lab = ab.system_dict["labels"]
    assert lab["xi_2_2"] == [["t"]]  # X_2 inside the target: a certain visit
    assert lab["xi_0_0"] == [[]]
    assert lab["xi_1_2"] == [[], ["t"]]  # the tube crosses the target's face
    assert lab["xi_1_1"] == [[]]  # X_1 ends at x = 12 < 16


def test_purge_keeps_only_what_xi00_reaches():
    # Waypoint 2 can be left but not entered: ξ_22 and ξ_2k are unreachable (Remark 3).
    ab = _fig4(certify=lambda a, b, T: b[0] != 20.0)
    assert set(ab.state_names) == {"xi_0_0", "xi_0_1", "xi_1_0", "xi_1_1"}
    assert set(ab.rejected_legs) == {(0, 2), (1, 2)}
    assert ab.input_names == ("mu_0", "mu_1")
    # Nothing certified at all: only ξ_00 with its self loop.
    none = _fig4(certify=lambda a, b, T: False)
    assert none.state_names == ("xi_0_0",)
    assert _triples(none) == {("xi_0_0", "mu_0", "xi_0_0")}


def test_certify_sees_the_leg_and_its_duration():
    calls = []

    def certify(a, b, T):
        calls.append((tuple(a), tuple(b), T))
        return True

    _fig4(certify=certify)
    assert len(calls) == 6  # both directions of the three edges, once each
    for a, b, T in calls:
        assert T == pytest.approx(np.linalg.norm(np.subtract(b, a)))


def test_leg_table_is_reused():
    rm = build_roadmap(
        [2.0, 4.0, 5.0], WS, [], RoadmapSettings(2.0, W1, connection_radius=30.0), forbidden=set()
    ).add_waypoints(POINTS)
    legs = certify_legs(rm, duration=lambda a, b: 1.0, certify=lambda a, b, T: True)

    def boom(*args):
        raise RuntimeError("should not be called")

    ab = build_abstraction(rm, duration=boom, certify=boom, dwell=1.0, legs=legs)
    assert ab.n_states == 9


def test_bad_durations_are_reported():
    with pytest.raises(SolverError, match="positive, finite"):
        _fig4(duration=lambda a, b: 0.0)
    rm = build_roadmap([2.0, 4.0, 5.0], WS, [], RoadmapSettings(2.0, W1), forbidden=set())
    with pytest.raises(SolverError, match="dwell"):
        build_abstraction(rm, duration=lambda a, b: 1.0, certify=lambda a, b, T: True, dwell=0)
    with pytest.raises(SolverError, match="needs `duration`"):
        build_abstraction(rm.add_waypoints(POINTS), dwell=1.0)


def test_the_discrete_layer_reads_the_abstraction():
    ts_mod = pytest.importorskip("barrierplan.discrete.transition_system")
    ab = _fig4()
    ts = ab.system
    assert isinstance(ts, ts_mod.TransitionSystem)
    assert ts.n_states == ab.n_states and ts.n_transitions == ab.n_transitions
