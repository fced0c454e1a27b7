"""Hand-computed synthesis cases with hand-written automata (no translator involved).

Each case's answer is worked out by hand from the semantics of Sections II-D/II-E: the
environment picks any non-empty finite sequence of the label sets of the current state and
any successor; progress groups forbid staying in G forever using only inputs from U.
"""

import pytest
from discrete_helpers import (
    eventually,
    fg,
    not_gf_all,
    safe_gf,
    safety,
    system,
    winning,
)

from barrierplan.discrete import DeadEndWarning, build_game, extract_policy, solve, verify


def fig2(labels_x1):
    """Paper Fig. 2: x1 shows Y1 or Y2 (and may stutter between them)."""
    return system(
        ["x0", "x1", "x2"],
        ["x0"],
        ["a", "b"],
        [("x0", "a", "x1"), ("x1", "a", "x0"), ("x0", "b", "x2"), ("x2", "a", "x0")],
        {"x1": labels_x1, "x2": [["Y2"]]},
    )


def test_fig2_nondeterministic_label_is_not_a_visit():
    ts = fig2([["Y1"], ["Y2"]])
    # Y1 only in x1, which may show Y2 instead: a visit to Y1 cannot be forced.
    assert winning(ts, safe_gf(None, ["Y1"])) == (False,)
    assert winning(ts, eventually("Y1")) == (False,)
    # Y2 is certain in x2.
    assert winning(ts, safe_gf(None, ["Y2"])) == (True,)


def test_fig2_with_both_labels_in_one_set_is_a_visit():
    ts = fig2([["Y1", "Y2"]])
    assert winning(ts, safe_gf(None, ["Y1", "Y2"])) == (True,)


def test_stuttering_between_a_target_and_an_obstacle_is_unsafe():
    # x1 may show the target or the obstacle: entering it is unsafe even if the target shows.
    ts = fig2([["t"], ["o"]])
    assert winning(ts, safe_gf("o", ["Y2"])) == (True,)  # avoid x1, visit x2 forever
    assert winning(ts, safe_gf("o", ["t"])) == (False,)


def test_nondeterministic_successor_and_safety():
    ts = system(
        ["s", "good", "bad"],
        ["s"],
        ["risky", "safe"],
        [("s", "risky", "good"), ("s", "risky", "bad"), ("s", "safe", "s"), ("good", "safe", "s"), ("bad", "safe", "s")],
        {"bad": [["o"]], "good": [["t"]]},
    )
    assert winning(ts, safety("o")) == (True,)
    assert winning(ts, safe_gf("o", ["t"])) == (False,)  # t only behind a risky choice
    assert winning(ts, safe_gf(None, ["t"])) == (False,)  # env may always pick "bad"


def progress_system(groups):
    return system(
        ["a", "b"],
        ["a"],
        ["u"],
        [("a", "u", "a"), ("a", "u", "b"), ("b", "u", "a")],
        {"b": [["t"]]},
        groups,
    )


def test_progress_group_makes_leaving_certain():
    assert winning(progress_system(()), safe_gf(None, ["t"])) == (False,)
    assert winning(progress_system([(["u"], ["a"])]), safe_gf(None, ["t"])) == (True,)


def test_progress_group_needs_its_inputs():
    def ts(group_input):
        return system(
            ["a", "b", "c"],
            ["a"],
            ["u", "w"],
            [("a", "u", "a"), ("a", "u", "b"), ("a", "w", "a"), ("a", "w", "c"), ("b", "u", "a"), ("c", "u", "a")],
            {"b": [["t"]], "c": [["o"]]},
            [([group_input], ["a"])],
        )

    # The group forces leaving a only under w, whose exit is the obstacle.
    assert winning(ts("w"), safe_gf("o", ["t"])) == (False,)
    assert winning(ts("u"), safe_gf("o", ["t"])) == (True,)
    # A group whose inputs cannot leave G makes staying impossible: vacuously winning.
    vac = system(["a"], ["a"], ["w"], [("a", "w", "a")], {}, [(["w"], ["a"])])
    assert winning(vac, safe_gf(None, ["t"])) == (True,)


def test_dead_end_is_losing():
    with pytest.warns(DeadEndWarning):
        ts = system(
            ["s", "t", "dead"],
            ["s"],
            ["go"],
            [("s", "go", "t"), ("s", "go", "dead"), ("t", "go", "s")],
            {"t": [["t"]]},
        )
    assert winning(ts, safe_gf(None, ["t"])) == (False,)


def test_parity_fg():
    stay = system(["a", "b"], ["b"], ["u"], [("a", "u", "a"), ("b", "u", "a")], {"a": [["p"]]})
    assert winning(stay, fg("p")) == (True,)
    bounce = system(["a", "b"], ["a"], ["u"], [("a", "u", "a"), ("a", "u", "b"), ("b", "u", "a")], {"a": [["p"]]})
    assert winning(bounce, fg("p")) == (False,)
    # p or not-p while in a: the environment stutters to !p forever.
    flicker = system(["a"], ["a"], ["u"], [("a", "u", "a")], {"a": [["p"], []]})
    assert winning(flicker, fg("p")) == (False,)


def test_two_targets_need_memory_and_policy_verifies():
    # From hub h the system must alternate between t1 and t2: no memoryless policy on
    # states alone would do if h were the only decision point; the automaton memory does.
    ts = system(
        ["h", "x1", "x2"],
        ["h"],
        ["l", "r", "back"],
        [("h", "l", "x1"), ("h", "r", "x2"), ("x1", "back", "h"), ("x2", "back", "h")],
        {"x1": [["t1"]], "x2": [["t2"]]},
    )
    sol = solve(build_game(ts, safe_gf(None, ["t1", "t2"])))
    assert tuple(sol.winning_initial) == (True,)
    pol = extract_policy(sol)
    res = verify(ts, None, pol, negated_automaton=not_gf_all(None, ["t1", "t2"]))
    assert res.ok, res.reason
    # The same hub decision in every memory state is wrong: the checker must find it.
    d = {
        "memory": ["m"],
        "initial_memory": "m",
        "decide": [["m", "h", "l", "m"], ["m", "x1", "back", "m"], ["m", "x2", "back", "m"]],
        "observe": [["m", [], "m"], ["m", ["t1"], "m"], ["m", ["t2"], "m"]],
    }
    bad = type(pol).from_dict(d, ts)
    res = verify(ts, None, bad, negated_automaton=not_gf_all(None, ["t1", "t2"]))
    assert not res.ok and res.loop
    assert all("t2" not in lab for step in res.loop for labs in step.labels for lab in labs)


def test_verify_reports_coverage_gaps():
    ts = system(["a", "b"], ["a"], ["u"], [("a", "u", "b"), ("b", "u", "a")], {"b": [["t"]]})
    pol = extract_policy(solve(build_game(ts, safe_gf(None, ["t"]))))
    d = pol.to_dict()
    d["decide"] = [e for e in d["decide"] if e[1] != "b"]
    res = verify(ts, None, type(pol).from_dict(d, ts), negated_automaton=not_gf_all(None, ["t"]))
    assert not res.ok and "no decision" in res.reason
    d = pol.to_dict()
    d["observe"] = [e for e in d["observe"] if e[1] != ["t"]]
    res = verify(ts, None, type(pol).from_dict(d, ts), negated_automaton=not_gf_all(None, ["t"]))
    assert not res.ok and "no observation" in res.reason
