"""Automata on hand-checked cases: the mission's TGBA, the GF family, determinization, HOA."""

import re

import pytest

from barrierplan.errors import SpecError
from barrierplan.ltl import (
    AcceptanceKind,
    Not,
    accepts_lasso,
    all_letters,
    determinize,
    explore,
    parse,
    product_is_empty,
    prune,
    to_dot,
    to_hoa,
    to_json,
    translate,
)

MISSION = "G !obstacle & GF t1 & GF t2 & GF t3"


def test_mission_tgba_is_one_deterministic_state():
    a = translate(parse(MISSION))
    ex = prune(explore(a))
    assert ex.num_states == 1
    assert a.acceptance.kind is AcceptanceKind.GENERALIZED_BUCHI and a.acceptance.count == 3
    q = a.initial[0]
    # each target's edges carry exactly that target's mark; an obstacle blocks
    (e,) = a.successors(q, frozenset({"t1", "t3"}))
    assert e.target == q and len(e.marks) == 2
    assert a.successors(q, frozenset({"obstacle", "t1"})) == ()


def test_mission_determinize_reuses_generalized_buchi():
    d = determinize(parse(MISSION))
    assert d.is_deterministic
    assert d.acceptance.kind is AcceptanceKind.GENERALIZED_BUCHI and d.acceptance.count == 3
    assert d.num_states == 2  # the mission state and a rejecting sink (obstacle)


@pytest.mark.parametrize("k", range(1, 9))
def test_gf_family_is_one_state(k):
    text = "G !o & " + " & ".join(f"GF p{i}" for i in range(1, k + 1))
    a = translate(parse(text))
    ex = prune(explore(a))
    assert ex.num_states == 1 and a.acceptance.count == k


def test_determinize_over_given_letters_only():
    f = parse("FG a | GF b")
    letters = [frozenset(), frozenset({"a"}), frozenset({"a", "b", "zzz"})]
    d = determinize(f, letters)
    assert d.acceptance.kind is AcceptanceKind.PARITY_MIN_EVEN
    assert d.is_deterministic
    assert set(d.letters) == {frozenset(), frozenset({"a"}), frozenset({"a", "b"})}
    with pytest.raises(SpecError, match="outside the alphabet"):
        d.successors(0, frozenset({"b"}))
    # agrees with the semantics on words over those letters
    from barrierplan.ltl import evaluate

    for prefix, loop in [([], [["a"]]), ([["a"]], [[]]), ([], [["a", "b"], []]), ([], [[], ["a"]])]:
        assert accepts_lasso(d, prefix, loop) == evaluate(f, prefix, loop)


@pytest.mark.parametrize("text", ["FG a", "GF a | FG b", "F(a & G b) | GF c", "(a U G b) W c"])
def test_parity_when_not_deterministic(text):
    f = parse(text)
    d = determinize(f)
    assert d.is_deterministic
    ex = prune(explore(translate(f)))
    assert not all(len(es) <= 1 for row in ex.edges for es in row.values())
    assert d.acceptance.kind is AcceptanceKind.PARITY_MIN_EVEN
    # every edge has exactly one priority
    assert all(len(e.marks) == 1 for row in d.edges for es in row.values() for e in es)


def test_complement_products_are_empty_and_language_non_trivial():
    for text in ["GF a -> GF b", "a U (b R c)", "(a W b) M c"]:
        f = parse(text)
        pos = translate(f)
        neg = translate(Not(f), aps=pos.aps)
        assert product_is_empty(pos, neg)
        assert not product_is_empty(pos, pos)


def test_unsatisfiable_and_valid():
    assert prune(explore(translate(parse("G a & F !a")))).edges[0] == {
        x: () for x in all_letters(("a",))
    }
    v = determinize(parse("G a | F !a"))
    assert v.acceptance.kind is AcceptanceKind.GENERALIZED_BUCHI
    assert all(accepts_lasso(v, [], [x]) for x in all_letters(("a",)))


def _hoa_edges(text):
    return re.findall(r"^\[(.*?)\] (\d+)(?: \{([\d ]+)\})?$", text, re.M)


def test_hoa_output():
    hoa = to_hoa(determinize(parse(MISSION)), name=MISSION)
    assert hoa.startswith("HOA: v1\n")
    assert 'AP: 4 "obstacle" "t1" "t2" "t3"' in hoa
    assert "Start: 0" in hoa and "States: 2" in hoa
    assert "acc-name: generalized-Buchi 3" in hoa
    assert "Acceptance: 3 Inf(0)&Inf(1)&Inf(2)" in hoa
    assert "deterministic" in hoa and "complete" in hoa
    assert hoa.rstrip().endswith("--END--")
    edges = _hoa_edges(hoa)
    # state 0: 8 target combinations without the obstacle + the obstacle edge; sink: 1 edge
    assert len(edges) == 10
    assert ("0", "1", "") in edges


def test_hoa_parity_acceptance_and_labels_cover_the_alphabet():
    d = determinize(parse("FG a"))
    hoa = to_hoa(d)
    assert f"acc-name: parity min even {d.acceptance.count}" in hoa
    assert "colored" in hoa
    for _, _, marks in _hoa_edges(hoa):
        assert marks and len(marks.split()) == 1


def test_dot_and_json():
    a = translate(parse("a U b"))
    dot = to_dot(a)
    assert dot.startswith("digraph") and "a & !b" in dot
    js = to_json(a)
    assert js["aps"] == ["a", "b"] and js["acceptance"]["kind"] == "generalized_buchi"
    assert sum(len(s["edges"]) for s in js["states"]) == 3


def test_letters_may_be_any_collection_and_extra_names_are_ignored():
    d = determinize(parse(MISSION))
    a = translate(parse(MISSION))
    for letter in ({"t1", "camera_on"}, ["t1"], ("t1", "t1")):
        (e,) = d.successors(d.initial[0], letter)
        (g,) = a.successors(a.initial[0], letter)
        assert e.marks == g.marks == frozenset({0})
