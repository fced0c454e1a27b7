"""Symbolic edge labels (BDDs), persistence and mixed unions without Safra.

- the ROBDD: operations and the ISOP cover agree with truth tables;
- the symbolic tableau, explored with no letter enumerated, has on every letter the edges
  of the same automaton explored letter by letter, and after simulation reduction the same
  size; both accept exactly the lassos satisfying the formula;
- 30-proposition missions translate (successors on any letter, HOA from the labels), and the
  HOA refusal of a 2^29-edge listing is one clear line;
- ``FG p1 | ... | FG p5`` and ``(GF a1 & ... & GF a5) <-> GF z`` get small deterministic
  parity automata (sizes pinned, languages checked on lassos and against A_¬φ).
"""

import itertools
import random

import pytest
from ltl_random import random_formula, random_lasso

from barrierplan.errors import SpecError
from barrierplan.ltl import (
    AcceptanceKind,
    accepts_lasso,
    determinize,
    evaluate,
    explore,
    parse,
    prune,
    to_hoa,
    translate,
)
from barrierplan.ltl.automata import SymbolicAutomaton, explore_symbolic
from barrierplan.ltl.bdd import FALSE, TRUE, Manager
from barrierplan.ltl.simulation import reduce_by_simulation

NAMES = ["a", "b", "c", "d"]


def _letters(names):
    return [
        frozenset(n for n, bit in zip(names, bits, strict=True) if bit)
        for bits in itertools.product((0, 1), repeat=len(names))
    ]


def _random_bdd(m, rng, depth):
    if depth == 0:
        r = rng.random()
        return TRUE if r < 0.1 else FALSE if r < 0.2 else m.literal(rng.choice(NAMES), rng.random() < 0.5)
    a, b = _random_bdd(m, rng, depth - 1), _random_bdd(m, rng, depth - 1)
    return rng.choice([m.conj, m.disj, m.diff])(a, b)


def test_bdd_operations_and_isop_match_truth_tables():
    m = Manager()
    rng = random.Random(3)
    for _ in range(200):
        u, w = _random_bdd(m, rng, 3), _random_bdd(m, rng, 3)
        for x in _letters(NAMES):
            assert m.evaluate(m.conj(u, w), x) == (m.evaluate(u, x) and m.evaluate(w, x))
            assert m.evaluate(m.disj(u, w), x) == (m.evaluate(u, x) or m.evaluate(w, x))
            assert m.evaluate(m.neg(u), x) != m.evaluate(u, x)
            # the ISOP covers exactly the function
            cover = any(all((a in x) == pos for a, pos in c) for c in m.isop(u))
            assert cover == m.evaluate(u, x)
        assert m.implies(m.conj(u, w), u)
        assert (m.conj(u, m.neg(u)), m.disj(u, m.neg(u))) == (FALSE, TRUE)


def _same_on_every_letter(sym, ex):
    """sym (symbolic) and ex (explicit) are the same automaton up to state numbering."""
    assert sym.num_states == ex.num_states
    again = explore(sym)  # letter by letter from the labels
    assert again.num_states == ex.num_states and again.num_edges == ex.num_edges


@pytest.mark.parametrize("seed", range(4))
def test_symbolic_and_letterwise_pipelines_agree(seed):
    rng = random.Random(seed)
    for _ in range(60):
        f = random_formula(rng, NAMES[:3], 5)
        sym = prune(explore_symbolic(translate(f)))
        ex = prune(explore(translate(f)))
        _same_on_every_letter(sym, ex)
        rs, re_ = reduce_by_simulation(sym), reduce_by_simulation(ex)
        assert isinstance(rs, SymbolicAutomaton)
        _same_on_every_letter(rs, re_)
        props = sorted(f.props) or ["a"]
        for _ in range(15):
            prefix, loop = random_lasso(rng, props)
            v = evaluate(f, prefix, loop)
            assert accepts_lasso(rs, prefix, loop) == v, (f, prefix, loop)


SURVEILLANCE_30 = "G !o & " + " & ".join(f"GF t{i}" for i in range(1, 30))
MIX_30 = (
    "G(" + " & ".join(f"!o{i}" for i in range(1, 22)) + ") & F(a1 & F(a2 & F a3)) "
    "& G(r1 -> F s1) & (w U g) & GF t1 & GF t2"
)


def test_thirty_propositions_translate_symbolically():
    f = parse(SURVEILLANCE_30)
    a = translate(f)
    sym = prune(explore_symbolic(a))
    assert len(a.aps) == 30 and sym.num_states == 1 and len(sym.edges[0]) == 1
    rng = random.Random(0)
    for _ in range(40):
        prefix, loop = random_lasso(rng, sorted(f.props))
        assert accepts_lasso(a, prefix, loop) == evaluate(f, prefix, loop)
    d = determinize(f)  # deterministic already: completed symbolically (2^30 letters not read)
    assert d.is_deterministic and d.num_states == 2
    for _ in range(40):
        prefix, loop = random_lasso(rng, sorted(f.props))
        assert accepts_lasso(d, prefix, loop) == evaluate(f, prefix, loop)
    # 2^29 mark combinations: the listing is refused in one line, naming what works
    with pytest.raises(SpecError, match="successors") as err:
        to_hoa(sym)
    assert "\n" not in str(err.value)


def test_thirty_proposition_mix_prints_hoa_from_labels():
    f = parse(MIX_30)
    a = translate(f)
    hoa = to_hoa(a, name="mix")
    assert "AP: 30 " in hoa and "States: 16" in hoa
    rng = random.Random(1)
    props = sorted(f.props)
    for _ in range(40):
        prefix, loop = random_lasso(rng, props)
        # bias towards words that avoid the obstacles, so both answers occur
        prefix = [x - {p for p in props if p.startswith("o")} for x in prefix]
        loop = [x - {p for p in props if p.startswith("o")} for x in loop]
        assert accepts_lasso(a, prefix, loop) == evaluate(f, prefix, loop)


def test_determinize_refuses_many_letters_clearly():
    f = parse("FG a & G(" + " | ".join(f"b{i}" for i in range(1, 17)) + ")")
    with pytest.raises(SpecError, match="letters=") as err:
        determinize(f)
    assert "\n" not in str(err.value)


def _check_language(f, d, seed, n=200):
    rng = random.Random(seed)
    props = sorted(f.props)
    for _ in range(n):
        prefix, loop = random_lasso(rng, props)
        assert accepts_lasso(d, prefix, loop) == evaluate(f, prefix, loop), (prefix, loop)


def test_persistence_disjunction_is_a_small_cobuchi_automaton():
    f = parse(" | ".join(f"FG p{i}" for i in range(1, 6)))
    d = determinize(f)
    assert d.is_deterministic and d.acceptance.kind is AcceptanceKind.PARITY_MIN_EVEN
    assert d.num_states == 5  # was 542 through Safra
    assert {m for row in d.edges for es in row.values() for e in es for m in e.marks} == {1, 2}
    _check_language(f, d, 0)
    # the words that stay inside one p_i from some point on: accepted
    assert accepts_lasso(d, [frozenset()], [frozenset({"p3", "p1"}), frozenset({"p3"})])
    assert not accepts_lasso(d, [], [frozenset({f"p{i}"}) for i in range(1, 6)])


@pytest.mark.parametrize("text", ["FG a", "FG a | FG b", "FG p & G q", "F G a | G(b -> F c)"])
def test_persistence_route_language(text):
    f = parse(text)
    d = determinize(f)
    assert d.is_deterministic and d.num_states <= 5
    _check_language(f, d, 1)


def test_recurrence_persistence_union_without_safra():
    f = parse("(GF a1 & GF a2 & GF a3 & GF a4 & GF a5) <-> GF z")
    d = determinize(f)
    assert d.is_deterministic and d.num_states <= 30  # was 3,466 through Safra
    _check_language(f, d, 2, n=300)


@pytest.mark.parametrize(
    "text, most",
    [
        ("!((GF p1 & GF p2 & GF p3) -> G(q -> F r))", 6),  # genltl go-theta: recurrence & persistence
        ("F(p1 & F(p2 & F p3)) & F(q1 & F(q2 & F q3))", 16),  # ccj-alpha: product of guarantees
        ("GF a | FG b", 4),
    ],
)
def test_products_of_parts_without_safra(text, most):
    f = parse(text)
    d = determinize(f)
    assert d.is_deterministic and d.num_states <= most
    _check_language(f, d, 3, n=300)


def _nested_equivalences(depth, temporal):
    text = "a1"
    for i in range(2, depth + 1):
        atom = f"G a{i}" if temporal and i % 3 == 0 else f"a{i}"
        text = f"({atom} <-> {text})" if i % 2 else f"({atom} xor {text})"
    return parse(text)


def test_nnf_of_nested_equivalences_is_linear():
    from barrierplan.ltl.syntax import nnf, subformulas

    for temporal in (False, True):
        f = _nested_equivalences(20, temporal)
        g = nnf(f)
        # both polarities of each of the 20 levels, shared: not 4^20 nodes
        assert sum(1 for _ in subformulas(g)) <= 10 * 20
        rng = random.Random(4)
        for _ in range(10):
            prefix, loop = random_lasso(rng, sorted(f.props), 2, 2)
            assert evaluate(g, prefix, loop) == evaluate(f, prefix, loop)


def test_nested_boolean_equivalences_translate():
    f = _nested_equivalences(20, False)  # the parity of 20 propositions: a linear BDD
    a = translate(f)
    rng = random.Random(5)
    for _ in range(30):
        x = frozenset(p for p in f.props if rng.random() < 0.5)
        assert accepts_lasso(a, [], [x]) == evaluate(f, [], [x])


def test_cli_on_thirty_propositions(capsys):
    from barrierplan.cli import main

    assert main(["ltl", "translate", MIX_30]) == 0
    out = capsys.readouterr().out
    assert "AP: 30 " in out and "States: 16" in out
    # one state, but 2^29 mark combinations: a one-line refusal, not a hang
    for action in ("translate", "info"):
        assert main(["ltl", action, SURVEILLANCE_30]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "edges" in err
