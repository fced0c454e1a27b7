"""Formula rewriting before translation (simplify.py's merge rules) keeps the meaning.

The formulas are built from the shapes the rules act on (``F x | F y``, ``GF x | GF y``,
``FG x & FG y``, suspendable operands inside ``F``/``G``), nested and mixed with the other
operators, and compared with the exact lasso semantics before and after rewriting; the
automata built from the rewritten formula are compared too.
"""

import random

import pytest
from ltl_random import random_formula, random_lasso

from barrierplan.ltl import (
    And,
    Finally,
    Globally,
    Not,
    Or,
    accepts_lasso,
    determinize,
    evaluate,
    explore,
    parse,
    product_is_empty,
    prune,
    simplify,
    to_string,
    translate,
)


def _shaped(rng, props, size):
    """A formula rich in F/G/GF/FG operands under | and &."""
    if size <= 0:
        return random_formula(rng, props, rng.randint(0, 1))
    r = rng.random()
    sub = _shaped(rng, props, size - 1)
    if r < 0.15:
        return Globally(Finally(sub))
    if r < 0.3:
        return Finally(Globally(sub))
    if r < 0.4:
        return Finally(sub)
    if r < 0.5:
        return Globally(sub)
    if r < 0.55:
        return Not(sub)
    ops = tuple(_shaped(rng, props, rng.randint(0, size - 1)) for _ in range(rng.randint(2, 4)))
    return (Or if r < 0.8 else And)(ops)


@pytest.mark.parametrize("seed", range(6))
def test_rewriting_preserves_the_semantics(seed):
    rng = random.Random(7000 + seed)
    for _ in range(150):
        props = [f"p{i}" for i in range(rng.randint(1, 3))]
        f = _shaped(rng, props, rng.randint(1, 4))
        g = simplify(f)
        for _ in range(25):
            prefix, loop = random_lasso(rng, props)
            assert evaluate(g, prefix, loop) == evaluate(f, prefix, loop), (
                f"{to_string(f)} rewritten to {to_string(g)} on {prefix} {loop}"
            )


@pytest.mark.parametrize("seed", range(3))
def test_automata_of_rewritten_shapes_match_the_semantics(seed):
    rng = random.Random(7100 + seed)
    for _ in range(25):
        props = [f"p{i}" for i in range(rng.randint(1, 3))]
        f = _shaped(rng, props, rng.randint(1, 3))
        a = translate(f)
        d = determinize(f, max_states=5000)
        assert d.is_deterministic
        assert product_is_empty(a, translate(Not(f), aps=a.aps)), to_string(f)
        for _ in range(20):
            prefix, loop = random_lasso(rng, props)
            want = evaluate(f, prefix, loop)
            assert accepts_lasso(a, prefix, loop) == want, to_string(f)
            assert accepts_lasso(d, prefix, loop) == want, to_string(f)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("GF p1 | GF p2 | GF p3 | GF p4 | GF p5", "GF(p1 | p2 | p3 | p4 | p5)"),
        ("Fa | Fb", "F(a | b)"),
        ("FG a & FG b", "F(Ga & Gb)"),
        ("FG a | FG b", "F(Ga | Gb)"),
        ("GF a & GF b", "GFa & GFb"),
        ("GF(a & GF b)", "GFa & GFb"),
    ],
)
def test_merge_rules(text, expected):
    assert to_string(simplify(parse(text))) == expected


def test_gf_disjunction_is_one_deterministic_state():
    f = parse(" | ".join(f"GF p{i}" for i in range(1, 6)))
    assert prune(explore(translate(f))).num_states == 1
    assert determinize(f).num_states == 1
