"""Syntactic Manna–Pnueli classes, computed as Spot's is_syntactic_* (hand-checked cases)."""

import pytest

from barrierplan.ltl import (
    is_guarantee,
    is_obligation,
    is_persistence,
    is_recurrence,
    is_safety,
    parse,
    propositions,
)

# (formula, safety, guarantee, obligation, recurrence, persistence, smallest class)
CASES = [
    ("a", 1, 1, 1, 1, 1, "bottom"),
    ("a <-> b", 1, 1, 1, 1, 1, "bottom"),
    ("G a", 1, 0, 1, 1, 1, "safety"),
    ("a W b", 1, 0, 1, 1, 1, "safety"),
    ("a R b", 1, 0, 1, 1, 1, "safety"),
    ("F a", 0, 1, 1, 1, 1, "guarantee"),
    ("a U b", 0, 1, 1, 1, 1, "guarantee"),
    ("a M b", 0, 1, 1, 1, 1, "guarantee"),
    ("G a & F b", 0, 0, 1, 1, 1, "obligation"),
    ("(G a) U b", 0, 0, 1, 1, 1, "obligation"),
    ("a <-> F b", 0, 0, 1, 1, 1, "obligation"),
    ("F a -> G b", 1, 0, 1, 1, 1, "safety"),
    ("G a -> F b", 0, 1, 1, 1, 1, "guarantee"),
    ("GF a", 0, 0, 0, 1, 0, "recurrence"),
    ("G(a -> F b)", 0, 0, 0, 1, 0, "recurrence"),
    ("G !obstacle & GF t1 & GF t2 & GF t3", 0, 0, 0, 1, 0, "recurrence"),
    ("FG a", 0, 0, 0, 0, 1, "persistence"),
    ("F(a & G b)", 0, 0, 0, 0, 1, "persistence"),
    ("!GF a", 0, 0, 0, 0, 1, "persistence"),
    ("GF a & FG b", 0, 0, 0, 0, 0, "reactivity"),
    ("GF a -> GF b", 0, 0, 0, 0, 0, "reactivity"),
    ("GF a <-> b", 0, 0, 0, 0, 0, "reactivity"),
]


@pytest.mark.parametrize("text, s, g, o, r, p, cls", CASES)
def test_syntactic_classes(text, s, g, o, r, p, cls):
    f = parse(text)
    assert (
        is_safety(f),
        is_guarantee(f),
        is_obligation(f),
        is_recurrence(f),
        is_persistence(f),
    ) == (
        bool(s),
        bool(g),
        bool(o),
        bool(r),
        bool(p),
    )
    assert f.manna_pnueli_class == cls
    # the hierarchy is consistent: obligation ⊆ recurrence ∩ persistence
    assert not f.is_obligation or (f.is_recurrence and f.is_persistence)
    assert not (f.is_safety or f.is_guarantee) or f.is_obligation


def test_propositions_and_x_free():
    f = parse('G(a -> F "b c") & d U a')
    assert propositions(f) == frozenset({"a", "b c", "d"})
    assert f.is_x_free
