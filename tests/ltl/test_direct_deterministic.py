"""Deterministic automata built without Safra: recurrence chains and conjunctions of parts.

``GF(b1 & F(b2 & ... F bn))`` (the patrol shape) gets an n-state deterministic Büchi
automaton; a conjunction whose parts each have one (deterministic TGBA, safety, guarantee,
chain) gets their product. Both are compared with the exact lasso semantics on random lassos
over the formula's propositions, and the product with A_¬φ must be empty.
"""

import random

import pytest
from ltl_random import random_formula, random_lasso

from barrierplan.ltl import (
    FALSE,
    TRUE,
    AcceptanceKind,
    And,
    Finally,
    Globally,
    Not,
    Or,
    Prop,
    accepts_lasso,
    all_letters,
    determinize,
    evaluate,
    parse,
    product_is_empty,
    simplify,
    to_string,
    translate,
)
from barrierplan.ltl.determinize import recurrence_chain


def _boolean(rng, props, size):
    if size <= 0:
        r = rng.random()
        if r < 0.05:
            return TRUE
        if r < 0.1:
            return FALSE
        p = Prop(rng.choice(props))
        return Not(p) if rng.random() < 0.3 else p
    if rng.random() < 0.2:
        return Not(_boolean(rng, props, size - 1))
    k = rng.randint(0, size - 1)
    ops = (_boolean(rng, props, k), _boolean(rng, props, size - 1 - k))
    return (And if rng.random() < 0.5 else Or)(ops)


def _chain(rng, props, n):
    bs = [_boolean(rng, props, rng.randint(0, 2)) for _ in range(n)]
    g = bs[-1]
    for b in reversed(bs[:-1]):
        g = And((b, Finally(g)))
    return Globally(Finally(g))


def _check(rng, f, props, lassos=40):
    d = determinize(f)
    assert d.is_deterministic
    aps = tuple(sorted(set(props) | set(d.aps)))
    if d.acceptance.kind is AcceptanceKind.GENERALIZED_BUCHI:
        assert product_is_empty(d, translate(Not(f), aps=aps)), to_string(f)
    for _ in range(lassos):
        prefix, loop = random_lasso(rng, props, max_prefix=5, max_loop=6)
        assert accepts_lasso(d, prefix, loop) == evaluate(f, prefix, loop), (
            f"{to_string(f)} on prefix={[sorted(x) for x in prefix]} "
            f"loop={[sorted(x) for x in loop]}"
        )
    return d


@pytest.mark.parametrize("seed", range(6))
def test_random_chains_match_the_semantics(seed):
    rng = random.Random(8000 + seed)
    for _ in range(40):
        props = [f"l{i}" for i in range(rng.randint(1, 4))]
        _check(rng, _chain(rng, props, rng.randint(1, 5)), props)


@pytest.mark.parametrize("seed", range(4))
def test_random_conjunctions_with_chains_match_the_semantics(seed):
    rng = random.Random(8100 + seed)
    direct = 0
    for _ in range(30):
        props = [f"l{i}" for i in range(rng.randint(2, 4))]
        parts = [_chain(rng, props, rng.randint(1, 4)) for _ in range(rng.randint(1, 2))]
        for _ in range(rng.randint(1, 2)):
            r = rng.random()
            if r < 0.4:
                parts.append(Globally(_boolean(rng, props, 1)))
            elif r < 0.7:
                parts.append(random_formula(rng, props, rng.randint(1, 4)))
            else:
                parts.append(Globally(Finally(_boolean(rng, props, 1))))
        rng.shuffle(parts)
        d = _check(rng, And(tuple(parts)), props)
        direct += d.acceptance.kind is AcceptanceKind.GENERALIZED_BUCHI
    assert direct >= 15  # most of them are built without Safra


def test_patrol_is_four_states_and_exhaustive_on_short_lassos():
    f = parse("GF(l1 & F(l2 & F(l3 & F l4)))")
    assert recurrence_chain(simplify(f)) is not None
    d = determinize(f)
    assert d.num_states == 4
    assert d.acceptance.kind is AcceptanceKind.GENERALIZED_BUCHI
    letters = all_letters(("l1", "l2", "l3", "l4"))
    rng = random.Random(3)
    for _ in range(400):
        prefix = [rng.choice(letters) for _ in range(rng.randint(0, 3))]
        loop = [rng.choice(letters) for _ in range(rng.randint(1, 5))]
        assert accepts_lasso(d, prefix, loop) == evaluate(f, prefix, loop)


def test_patrol_with_an_obstacle_is_small():
    d = determinize(parse("G !o & GF(l1 & F(l2 & F(l3 & F l4)))"))
    assert d.num_states == 5  # four counters and a rejecting sink


@pytest.mark.parametrize(
    "text", ["GF(a & F b) | GF c", "GF(a & (b U c))", "GF(a & G b)", "GF(a & F b & F c)", "FG a"]
)
def test_not_a_chain(text):
    assert recurrence_chain(simplify(parse(text))) is None
