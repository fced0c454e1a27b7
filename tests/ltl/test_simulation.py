"""Direct-simulation reduction keeps the language (random formulas, random lassos)."""

import random

import pytest
from ltl_random import random_formula, random_lasso

from barrierplan.ltl import (
    Not,
    accepts_lasso,
    evaluate,
    explore,
    parse,
    product_is_empty,
    prune,
    to_string,
    translate,
)
from barrierplan.ltl.simulation import reduce_by_simulation


@pytest.mark.parametrize("seed", range(6))
def test_reduced_tgba_matches_the_semantics(seed):
    rng = random.Random(9000 + seed)
    shrunk = 0
    for _ in range(50):
        props = [f"p{i}" for i in range(rng.randint(2, 4))]
        f = random_formula(rng, props, rng.randint(1, 8))
        ex = prune(explore(translate(f)))
        r = reduce_by_simulation(ex)
        assert r.num_states <= ex.num_states
        shrunk += r.num_states < ex.num_states or r.num_edges < ex.num_edges
        assert product_is_empty(r, translate(Not(f), aps=r.aps)), to_string(f)
        for _ in range(30):
            prefix, loop = random_lasso(rng, props)
            assert accepts_lasso(r, prefix, loop) == evaluate(f, prefix, loop), (
                f"{to_string(f)} on prefix={[sorted(x) for x in prefix]} "
                f"loop={[sorted(x) for x in loop]}"
            )
    assert shrunk >= 1  # the reduction does act on random formulas


def test_equivalent_states_merge():
    # p1 M p2 -> p0 U p2 has two states with the same future
    f = parse("G p3 xor (p1 M p2 -> p0 U p2)")
    ex = prune(explore(translate(f)))
    assert reduce_by_simulation(ex).num_states < ex.num_states
