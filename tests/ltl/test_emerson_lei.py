"""Emerson–Lei conditions, their Zielonka trees, and the deterministic products that use them.

* the Zielonka tree's children are the maximal subsets of the other acceptance (brute
  force), and its parity automaton accepts a periodic sequence of mark sets iff the
  condition holds for their union (every condition over a few marks, random sequences);
* the DNF the emptiness check uses is the condition (all mark sets);
* ``determinize`` on Boolean combinations of Safra-free parts (``GF``, ``FG``, patrols,
  safety, guarantee, and their Streett-pair disjunctions) gives an Emerson–Lei automaton
  that agrees with the lasso semantics, whose parity form agrees too, and whose language is
  the formula's in both directions: ``A × A_¬φ = ∅`` and ``Ā × A_φ = ∅`` (Ā: the dual
  condition on the same deterministic automaton);
* genltl's gh-r gets its minimal deterministic automaton: one state, ``Streett n``.
"""

from __future__ import annotations

import itertools
import random

import pytest
from ltl_random import random_lasso

from barrierplan.ltl import (
    AcceptanceKind,
    Not,
    accepts_lasso,
    all_letters,
    determinize,
    evaluate,
    parse,
    to_hoa,
    to_string,
    translate,
)
from barrierplan.ltl import emerson_lei as el
from barrierplan.ltl.automata import Acceptance, has_accepting_cycle


def _random_condition(rng, k, depth=3):
    if depth == 0 or rng.random() < 0.3:
        m = rng.randrange(k)
        return el.Inf(m) if rng.random() < 0.5 else el.Fin(m)
    parts = [_random_condition(rng, k, depth - 1) for _ in range(rng.randint(2, 3))]
    return (el.AllOf if rng.random() < 0.5 else el.AnyOf)(tuple(parts))


def _dual(c):
    if isinstance(c, el.Inf):
        return el.Fin(c.mark)
    if isinstance(c, el.Fin):
        return el.Inf(c.mark)
    return (el.AnyOf if isinstance(c, el.AllOf) else el.AllOf)(tuple(_dual(p) for p in c.parts))


def _brute_children(tree, label):
    want = not tree.accepts(label)
    subs = [s for s in range(label) if s & label == s and tree.accepts(s) == want]
    return sorted((s for s in subs if not any(t != s and t & s == s for t in subs)), reverse=True)


@pytest.mark.parametrize("seed", range(4))
def test_zielonka_tree_children_are_the_maximal_opposite_subsets(seed):
    rng = random.Random(70 + seed)
    for _ in range(60):
        k = rng.randint(1, 5)
        cond = _random_condition(rng, k)
        tree = el.ZielonkaTree(cond, range(k))
        search = el.ZielonkaTree(cond, range(k))
        search._terms = {True: None, False: None}  # the subset search used for huge DNFs
        todo = [tree.full]
        while todo:
            label = todo.pop()
            assert list(tree.children(label)) == _brute_children(tree, label)
            assert search.children(label) == tree.children(label)
            todo.extend(tree.children(label))


def _periodic_min_priority(tree, prefix, loop):
    leaf = tree.initial()
    for m in prefix:
        leaf, _ = tree.step(leaf, m)
    seen: dict = {}
    rounds = []
    while leaf not in seen:
        seen[leaf] = len(rounds)
        prios = []
        for m in loop:
            leaf, p = tree.step(leaf, m)
            prios.append(p)
        rounds.append(min(prios))
    return min(rounds[seen[leaf]:])


@pytest.mark.parametrize("seed", range(4))
def test_zielonka_parity_accepts_exactly_the_condition(seed):
    rng = random.Random(170 + seed)
    decided = set()
    for _ in range(150):
        k = rng.randint(1, 5)
        cond = _random_condition(rng, k)
        tree = el.ZielonkaTree(cond, range(k))
        assert tree.max_priority >= 0
        for _ in range(20):
            prefix = [rng.randrange(1 << k) for _ in range(rng.randint(0, 3))]
            loop = [rng.randrange(1 << k) for _ in range(rng.randint(1, 4))]
            inf = 0
            for m in loop:
                inf |= m
            p = _periodic_min_priority(tree, prefix, loop)
            assert p <= tree.max_priority
            assert (p % 2 == 0) == el.holds(cond, inf), (el.to_text(cond), prefix, loop)
            decided.add(el.holds(cond, inf))
    assert decided == {True, False}


@pytest.mark.parametrize("seed", range(3))
def test_dnf_is_the_condition(seed):
    rng = random.Random(270 + seed)
    for _ in range(200):
        k = rng.randint(1, 6)
        cond = _random_condition(rng, k, 4)
        terms = el.dnf(cond)
        co = el.dnf(el.dual(cond))
        for s in range(1 << k):
            assert el.holds(cond, s) == any(not (s & f) and s & i == i for f, i in terms)
            assert el.holds(cond, s) != any(not (s & f) and s & i == i for f, i in co)
        assert el.dnf(cond, limit=0) is None or len(terms) <= 1


def test_parity_and_buchi_conditions_read_as_hoa():
    assert el.to_text(el.parity_condition(4)) == "Inf(0) | (Fin(1) & (Inf(2) | Fin(3)))"
    assert el.to_text(el.parity_condition(3, colored=True)) == "Inf(0) | Fin(1)"
    assert el.to_text(el.buchi_condition(0)) == "t"
    assert el.to_text(el.buchi_condition(2)) == "Inf(0) & Inf(1)"
    rng = random.Random(1)
    for k in range(1, 6):
        # min-even parity over one priority per step: holds iff the least one seen is even
        for least in range(k):
            seen = sum(1 << p for p in range(least, k) if p == least or rng.random() < 0.5)
            assert el.holds(el.parity_condition(k), seen) == (least % 2 == 0)
            # with exactly one priority per edge, k - 1 is seen when nothing below is
            assert el.holds(el.parity_condition(k, colored=True), seen) == (least % 2 == 0)


def _gh_r(n):
    p = [f"p{i}" for i in range(1, n + 2)]
    return " & ".join(f"(GF {a} | FG {b})" for a, b in zip(p, p[1:], strict=False))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_gh_r_is_one_streett_state(n):
    d = determinize(parse(_gh_r(n)))
    assert d.is_deterministic and d.num_states == 1
    if n == 1:  # one pair stays the parity automaton of r | p (3 priorities)
        assert d.acceptance.kind is AcceptanceKind.PARITY_MIN_EVEN
        return
    assert d.acceptance.kind is AcceptanceKind.EMERSON_LEI and d.acceptance.count == 2 * n
    hoa = to_hoa(d)
    assert f"acc-name: Streett {n}\n" in hoa
    assert "Acceptance: " + f"{2 * n} " + " & ".join(
        f"(Fin({2 * i}) | Inf({2 * i + 1}))" for i in range(n)
    ) in hoa


# ------------------------------------------------------------------ languages of the products

PARTS = [
    "GF a", "GF !b", "FG a", "FG !c", "GF (a & F b)", "G (a -> F b)", "F (b & c)",
    "G !c", "GF a | FG b", "GF c | FG !a", "FG (a | b)", "GF b | FG c",
]


def _random_combination(rng):
    def part():
        return f"({rng.choice(PARTS)})"

    k = rng.randint(2, 4)
    if rng.random() < 0.6:
        return " & ".join(part() for _ in range(k))
    left = " & ".join(part() for _ in range(2))
    right = " & ".join(part() for _ in range(k - 1))
    return f"({left}) | ({right})"


def _product_nonempty(det, det_condition, other, letters):
    """Whether det (with ``det_condition``) and the TGBA ``other`` share a word."""
    ka = det.acceptance.count
    kb = other.acceptance.count
    shifted = el.rename(el.buchi_condition(kb), {i: ka + i for i in range(kb)})
    cond = el.conjunction((det_condition, shifted))
    acc = Acceptance(AcceptanceKind.EMERSON_LEI, ka + kb, cond)
    cache: dict = {}

    def edges_of(v):
        got = cache.get(v)
        if got is None:
            p, q = v
            got = []
            for x in letters:
                for e in det.successors(p, x):
                    for f in other.successors(q, x):
                        got.append(((e.target, f.target), e.marks | frozenset(ka + i for i in f.marks)))
            cache[v] = got
        return got

    seen, todo = set(), [(det.initial[0], q) for q in other.initial]
    while todo:
        v = todo.pop()
        if v in seen:
            continue
        seen.add(v)
        todo.extend(t for t, _ in edges_of(v) if t not in seen)
    return has_accepting_cycle(list(seen), edges_of, acc)


@pytest.mark.parametrize("seed", range(4))
def test_boolean_products_have_the_formula_language(seed):
    rng = random.Random(370 + seed)
    emerson_lei = 0
    for _ in range(25):
        f = parse(_random_combination(rng))
        d = determinize(f)
        assert d.is_deterministic, to_string(f)
        props = sorted(d.aps)
        letters = all_letters(d.aps)
        if d.acceptance.kind is not AcceptanceKind.EMERSON_LEI:
            continue
        emerson_lei += 1
        cond = d.acceptance.condition
        parity = el.ZielonkaParity(d)
        for _ in range(25):
            prefix, loop = random_lasso(rng, props)
            want = evaluate(f, prefix, loop)
            assert accepts_lasso(d, prefix, loop) == want, (to_string(f), prefix, loop)
            assert accepts_lasso(parity, prefix, loop) == want, (to_string(f), prefix, loop)
        # L(A) ⊆ L(φ) and L(φ) ⊆ L(A): no common word with the negation, nor with the dual
        assert not _product_nonempty(d, cond, translate(Not(f), aps=d.aps), letters), to_string(f)
        assert not _product_nonempty(d, _dual(cond), translate(f, aps=d.aps), letters), to_string(f)
    assert emerson_lei >= 5  # the generator does reach the new construction


def test_emerson_lei_emptiness_on_small_graphs():
    # has_accepting_cycle (DNF terms, SCCs) against every simple cycle of small random graphs
    rng = random.Random(5)
    for _ in range(150):
        n, k = rng.randint(1, 4), rng.randint(1, 3)
        edges = {
            v: [(rng.randrange(n), frozenset(m for m in range(k) if rng.random() < 0.4))
                for _ in range(rng.randint(0, 3))]
            for v in range(n)
        }
        cond = _random_condition(rng, k, 2)
        want = False
        # any cycle's mark set is a union of simple cycles' sets through one SCC; brute force
        # over edge subsets that form a closed strongly connected walk
        flat = [(v, t, m) for v in edges for t, m in edges[v]]
        for r in range(1, len(flat) + 1):
            for sub in itertools.combinations(flat, r):
                if _strongly_connected_edges(sub):
                    inf = 0
                    for _, _, m in sub:
                        for i in m:
                            inf |= 1 << i
                    want = want or el.holds(cond, inf)
        acc = Acceptance(AcceptanceKind.EMERSON_LEI, k, cond)
        assert has_accepting_cycle(range(n), lambda v, edges=edges: edges[v], acc) == want


def _strongly_connected_edges(sub) -> bool:
    nodes = {v for v, _, _ in sub} | {t for _, t, _ in sub}
    out = {v: set() for v in nodes}
    back = {v: set() for v in nodes}
    for v, t, _ in sub:
        out[v].add(t)
        back[t].add(v)
    start = next(iter(nodes))

    def reach(adj):
        seen, todo = {start}, [start]
        while todo:
            for w in adj[todo.pop()]:
                if w not in seen:
                    seen.add(w)
                    todo.append(w)
        return seen

    return reach(out) == nodes == reach(back)


@pytest.mark.parametrize("seed", range(2))
def test_fixed_marks_keep_the_condition_on_the_runs_that_can_occur(seed):
    rng = random.Random(470 + seed)
    for _ in range(200):
        k = rng.randint(1, 5)
        cond = _random_condition(rng, k, 3)
        seen = rng.randrange(1 << k)
        always = rng.randrange(1 << k) & seen
        fixed = el.fix_marks(cond, seen, always)
        for s in range(1 << k):
            if s & ~seen or s & always != always:
                continue  # a mark set such runs cannot see infinitely often
            assert el.holds(fixed, s) == el.holds(cond, s), (el.to_text(cond), seen, always)


def test_unused_marks_fold_away_and_rabin_is_named():
    # the product of the two r & p parts would carry marks no edge has; they fold to
    # constants, leaving HOA's Rabin 2 on one state
    d = determinize(parse("!(GF p0 <-> GF p1)"))
    assert d.num_states == 1 and d.acceptance.kind is AcceptanceKind.EMERSON_LEI
    hoa = to_hoa(d)
    assert "acc-name: Rabin 2\n" in hoa and "Acceptance: 4 (Fin(0) & Inf(1)) | (Fin(2) & Inf(3))\n" in hoa


def test_cli_prints_the_streett_automaton(capsys):
    import json

    from barrierplan.cli import main

    f = _gh_r(2)
    assert main(["ltl", "translate", "--deterministic", f]) == 0
    hoa = capsys.readouterr().out
    assert "States: 1\n" in hoa and "acc-name: Streett 2\n" in hoa
    assert main(["ltl", "translate", "--deterministic", "--format", "json", f]) == 0
    acc = json.loads(capsys.readouterr().out)["acceptance"]
    assert acc == {"kind": "emerson_lei", "count": 4, "condition": "(Fin(0) | Inf(1)) & (Fin(2) | Inf(3))"}
    assert main(["ltl", "info", f]) == 0
    det = json.loads(capsys.readouterr().out)["deterministic"]
    assert det["states"] == 1 and det["acceptance"] == "emerson_lei" and det["acceptance_sets"] == 4
