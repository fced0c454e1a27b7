"""Lasso semantics and the finite-trace monitor, on hand-computed cases."""

import pytest

from barrierplan.errors import WordError
from barrierplan.ltl import Monitor, Verdict, evaluate, parse

E = []  # the empty letter


@pytest.mark.parametrize(
    "text, prefix, loop, expected",
    [
        ("a", [["a"]], [E], True),
        ("a", [], [E, ["a"]], False),
        ("F a", [E, E], [E, ["a"]], True),
        ("F a", [["a"]], [E], True),
        ("F a", [E], [E], False),
        ("G a", [["a"]], [["a"]], True),
        ("G a", [["a"]], [["a"], E], False),
        ("GF a", [E], [E, E, ["a"]], True),
        ("GF a", [["a"]], [E], False),
        ("FG a", [E, E], [["a"]], True),
        ("FG a", [], [["a"], ["a"], E], False),
        ("a U b", [["a"], ["a"]], [["b"]], True),
        ("a U b", [["a"], E], [["b"]], False),
        ("a U b", [], [["a"]], False),  # strong: b must come
        ("a W b", [], [["a"]], True),  # weak: G a suffices
        ("a W b", [["a"]], [E], False),
        ("a R b", [], [["b"]], True),
        ("a R b", [["b"]], [["a", "b"], E], True),
        ("a R b", [["b"]], [E], False),
        ("a M b", [], [["b"]], False),  # strong: a & b must come
        ("a M b", [["b"]], [["a", "b"], E], True),
        ("a -> b", [E], [E], True),
        ("a <-> F b", [["a"]], [E], False),
        ("a xor F b", [["a"]], [E], True),
        ("a | b xor a", [], [["a"]], True),  # a | (b xor a), as Spot reads it
        ("(a | b) xor a", [], [["a"]], False),
        ("G(a -> F b)", [["a"]], [E, ["b"]], True),
        ("G(a -> F b)", [], [["a"], E], False),
        ("G !o & GF t1 & GF t2", [], [["t1"], E, ["t2"]], True),
        ("G !o & GF t1 & GF t2", [["o"]], [["t1"], ["t2"]], False),
        ("true", [], [E], True),
        ("false", [], [E], False),
    ],
)
def test_evaluate_hand_cases(text, prefix, loop, expected):
    assert evaluate(parse(text), prefix, loop) is expected


def test_props_outside_the_formula_are_ignored():
    assert evaluate(parse("GF a"), [["z"]], [["a", "y"]])


@pytest.mark.parametrize(
    "prefix, loop, fragment",
    [
        ([], [], "loop must be non-empty"),
        ("ab", [E], "prefix must be a list"),
        ([], "a", "loop must be a list"),
        (["a"], [E], "prefix[0] must be a list of proposition names"),
        ([[1]], [E], "not a proposition name"),
        ({}, [E], "prefix must be a list"),  # an object is not a list, even an empty one
        ([], {"a": 1}, "loop must be a list"),
        ([], {frozenset({"a"})}, "loop must be a list"),  # a set has no order
        ([{"a": 1}], [E], "prefix[0] must be a list of proposition names, got dict {'a': 1}"),
        ([], [[-1.0]], "loop[0] contains -1.0, which is not a proposition name"),
    ],
)
def test_bad_words(prefix, loop, fragment):
    with pytest.raises(WordError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        evaluate(parse("a"), prefix, loop)


@pytest.mark.parametrize(
    "text, trace, verdicts",
    [
        ("F t", [E, ["t"], E], ["pending", "satisfied", "satisfied"]),
        ("G !o", [E, E, ["o"], E], ["pending", "pending", "violated", "violated"]),
        ("G !o & F t", [["t"], ["o"]], ["pending", "violated"]),
        ("GF t", [["t"], E, ["t"]], ["pending", "pending", "pending"]),
        ("a U b", [["a"], E], ["pending", "violated"]),
        ("a U b", [["a"], ["b"]], ["pending", "satisfied"]),
        ("G a | F b", [E], ["pending"]),
        ("G(a & !a)", [], []),
        ("F(a & !a)", [E], ["violated"]),
        ("a | !a", [E], ["satisfied"]),
        ("(G a) U b", [["a"], ["a"], ["b"]], ["pending", "pending", "violated"]),
        ("(G a) U b", [["b"]], ["satisfied"]),
    ],
)
def test_monitor_three_valued(text, trace, verdicts):
    m = Monitor(parse(text))
    got = [m.step(x).value for x in trace]
    assert got == verdicts


def test_monitor_initial_and_reset():
    m = Monitor(parse("G(a & !a)"))
    assert m.verdict is Verdict.VIOLATED  # unsatisfiable: violated before any letter
    m2 = Monitor(parse("F t"))
    assert m2.run([E, ["t"]]) is Verdict.SATISFIED
    m2.reset()
    assert m2.verdict is Verdict.PENDING and m2.steps == 0


def test_monitor_refuses_a_mapping_as_letter():
    with pytest.raises(WordError, match="a letter is a collection of proposition names, got dict"):
        Monitor(parse("F t")).step({"t": True})
