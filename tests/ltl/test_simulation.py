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


@pytest.mark.parametrize("seed", range(4))
def test_bitset_simulation_is_the_bdd_and_the_explicit_relation(seed, monkeypatch):
    # the symbolic simulation runs on letter bit sets for few propositions; the relation must
    # be the one the BDD refinement and the letter-by-letter (explicit) refinement compute
    from barrierplan.ltl import simulation
    from barrierplan.ltl.automata import explore_symbolic

    rng = random.Random(4400 + seed)
    nontrivial = 0
    for _ in range(40):
        props = [f"p{i}" for i in range(rng.randint(1, 4))]
        f = random_formula(rng, props, rng.randint(2, 9))
        sym = prune(explore_symbolic(translate(f)))
        fast = simulation.simulation_relation(sym)
        explicit = simulation.simulation_relation(explore(sym))
        monkeypatch.setattr(simulation, "MAX_BITSET_APS", -1)
        slow = simulation.simulation_relation(sym)
        monkeypatch.undo()
        assert fast == slow == explicit, to_string(f)
        nontrivial += any(len(s) > 1 for s in fast)
    assert nontrivial >= 5  # some pairs survive, so the edge test itself is exercised


def test_truth_tables_agree_with_evaluation():
    from barrierplan.ltl.automata import all_letters
    from barrierplan.ltl.bdd import MANAGER

    aps = ("a", "b", "c")
    m = MANAGER
    u = m.disj(m.conj(m.literal("a"), m.literal("c", False)), m.literal("b"))
    table = m.truth_tables(aps)(u)
    assert [bool(table >> i & 1) for i in range(8)] == [
        m.evaluate(u, x) for x in all_letters(aps)
    ]
    with pytest.raises(ValueError, match="not in"):
        m.truth_tables(("a",))(u)
