r"""Direct-simulation reduction of explicit generalized Büchi automata (language-preserving).

State r *directly simulates* q (q ≤ r) when for every edge q -σ,M-> q' there is an edge
r -σ,M'-> r' with M ⊆ M' and q' ≤ r'. The largest such relation is computed by refinement
from all pairs. Then:

1. states that simulate each other are merged (the quotient by direct-simulation
   equivalence accepts the same language);
2. an edge q -σ,M-> q1 is dropped when another edge q -σ,M'-> q2 on the same letter has
   M ⊆ M' and q1 ≤ q2 ("little brothers"), and an initial state is dropped when another
   initial state simulates it.

Why 2 is safe: dominance between distinct edges of the quotient is a strict partial order, so
every dropped edge is dominated by a kept one. Given an accepting run of the original
automaton, build a run of the reduced one that keeps the invariant "the original run's
state ≤ ours": the original edge q -σ,M-> q' is matched (q ≤ r) by some r -σ,M'-> r' with
M ⊆ M', q' ≤ r', and that edge by a kept one with even more marks and a larger target; by
transitivity the invariant holds, and the marks seen are a superset at every step, so the
new run is accepting. Nothing is added, so no word is gained.
"""

from __future__ import annotations

from .automata import AcceptanceKind, Edge, ExplicitAutomaton, SymbolicAutomaton
from .bdd import FALSE as BFALSE
from .bdd import MANAGER
from .bdd import TRUE as BTRUE

__all__ = ["simulation_relation", "reduce_by_simulation"]


def _marks_within(e, f) -> int:
    """The letters on which every mark of symbolic edge ``e`` is also a mark of ``f``."""
    mgr = MANAGER
    out = BTRUE
    for me, mf in zip(e.marks, f.marks, strict=True):
        if me != BFALSE:
            out = mgr.diff(out, mgr.diff(me, mf))
            if out == BFALSE:
                break
    return out


#: Most propositions for which the symbolic simulation runs on letter bit sets (2^|AP| bits
#: per label) instead of BDD operations.
MAX_BITSET_APS = 12


def _bitset_simulation(aut: SymbolicAutomaton) -> list[set[int]]:
    """`_symbolic_simulation` with labels and marks as bit sets over the 2^|AP| letters.

    The same greatest fixpoint (the refinement removes exactly the pairs the BDD version
    removes, by the same test on the same letters), but each test is a few integer
    operations instead of a dozen BDD ones: gh-r n = 5 (244 states, 10 marks) goes from
    1.4 s to a small fraction of it. Two necessary conditions refute most pairs before any
    edge is compared: r must have an edge on every letter q has one on, and every mark q
    can carry on a letter, r must carry on that letter too.
    """
    tt = MANAGER.truth_tables(aut.aps)
    n = aut.num_states
    full = (1 << (1 << len(aut.aps))) - 1
    edges = []
    for row in aut.edges:
        out = []
        for e in row:
            marks = tuple(tt(m) for m in e.marks)
            # the letters where e carries mark i but f does not are e.M_i & ~f.M_i
            out.append((tt(e.label), e.target, tuple((i, m) for i, m in enumerate(marks) if m), marks))
        edges.append(out)
    k = aut.acceptance.count
    dom = [0] * n
    reach = [[0] * k for _ in range(n)]
    for q, row in enumerate(edges):
        for lab, _, _, marks in row:
            dom[q] |= lab
            for i in range(k):
                reach[q][i] |= marks[i]

    def may_simulate(q, r):
        if dom[q] & ~dom[r]:
            return False
        return all(not (a & ~b) for a, b in zip(reach[q], reach[r], strict=True))

    sim = [{r for r in range(n) if r == q or may_simulate(q, r)} for q in range(n)]

    def covers(r, e) -> bool:
        lab, target, em, _ = e
        covered = 0
        within = sim[target]
        for flab, ft, _, fmarks in edges[r]:
            if ft not in within:
                continue
            w = flab & lab
            for i, m in em:
                w &= ~m | fmarks[i]
            covered |= w
        return not (lab & ~covered & full)

    changed = True
    while changed:
        changed = False
        for q in range(n):
            for r in list(sim[q]):
                if r != q and not all(covers(r, e) for e in edges[q]):
                    sim[q].discard(r)
                    changed = True
    return sim


def _symbolic_simulation(aut: SymbolicAutomaton) -> list[set[int]]:
    """Direct simulation of a symbolic automaton: r simulates q iff every letter of every
    edge of q is, with no fewer marks, a letter of an edge of r into a simulating state."""
    if len(aut.aps) <= MAX_BITSET_APS:
        try:
            return _bitset_simulation(aut)
        except ValueError:
            pass  # a label over a proposition outside aps: the BDD refinement below
    mgr = MANAGER
    n = aut.num_states
    edges = aut.edges
    sim = [set(range(n)) for _ in range(n)]
    changed = True
    while changed:
        changed = False
        for q in range(n):
            for r in list(sim[q]):
                if r == q:
                    continue
                for e in edges[q]:
                    covered = mgr.union(
                        mgr.conj(f.label, _marks_within(e, f))
                        for f in edges[r]
                        if f.target in sim[e.target]
                    )
                    if not mgr.implies(e.label, covered):
                        sim[q].discard(r)
                        changed = True
                        break
    return sim


def simulation_relation(aut) -> list[set[int]]:
    """``sim[q]``: the states r with q ≤ r (direct simulation, marks as sets).

    Parameters
    ----------
    aut : ExplicitAutomaton or SymbolicAutomaton

    Returns
    -------
    list of set of int
    """
    if isinstance(aut, SymbolicAutomaton):
        return _symbolic_simulation(aut)
    n = aut.num_states
    letters = aut.letters
    edges = aut.edges
    sim = [set(range(n)) for _ in range(n)]
    changed = True
    while changed:
        changed = False
        for q in range(n):
            for r in list(sim[q]):
                if r == q:
                    continue
                for x in letters:
                    rs = edges[r][x]
                    if not all(
                        any(e.marks <= f.marks and f.target in sim[e.target] for f in rs)
                        for e in edges[q][x]
                    ):
                        sim[q].discard(r)
                        changed = True
                        break
    return sim


def reduce_by_simulation(aut, max_states: int = 400):
    """Merge simulation-equivalent states and drop dominated edges (see the module docstring).

    Parameters
    ----------
    aut : ExplicitAutomaton or SymbolicAutomaton
    max_states : int
        Automata with more states (or not generalized Büchi) are returned unchanged: the
        refinement is quadratic in the states.

    Returns
    -------
    ExplicitAutomaton or SymbolicAutomaton
        Of the same kind, with the same language.
    """
    if aut.acceptance.kind is not AcceptanceKind.GENERALIZED_BUCHI or aut.num_states > max_states:
        return aut
    sim = simulation_relation(aut)
    if isinstance(aut, SymbolicAutomaton):
        return _symbolic_quotient(aut, sim)
    n = aut.num_states
    # 1. quotient by mutual simulation; the class of q is named by its least member
    cls = [min(r for r in sim[q] if q in sim[r]) for q in range(n)]
    reps = sorted(set(cls))
    # 2. edges of the quotient: every member's edges, then the dominated ones dropped
    rows = []
    for c in reps:
        row = {}
        for x in aut.letters:
            es = {
                Edge(cls[e.target], e.marks)
                for q in range(n)
                if cls[q] == c
                for e in aut.edges[q][x]
            }
            kept = [
                e
                for e in es
                if not any(f != e and e.marks <= f.marks and f.target in sim[e.target] for f in es)
            ]
            row[x] = tuple(sorted(kept))
        rows.append(row)
    init = sorted({cls[q] for q in aut.initial})
    init = [
        q for q in init if not any(r != q and r in sim[q] for r in init)
    ]  # classes: r ∈ sim[q] and q ∈ sim[r] would mean r == q
    # renumber in BFS order from the initial states
    ids: dict[int, int] = {}
    order: list[int] = []
    for q in init:
        ids[q] = len(order)
        order.append(q)
    pos = {c: i for i, c in enumerate(reps)}
    k = 0
    while k < len(order):
        c = order[k]
        k += 1
        for es in rows[pos[c]].values():
            for e in es:
                if e.target not in ids:
                    ids[e.target] = len(order)
                    order.append(e.target)
    edges = [
        {
            x: tuple(sorted(Edge(ids[e.target], e.marks) for e in es))
            for x, es in rows[pos[c]].items()
        }
        for c in order
    ]
    names = [aut.names[c] for c in order] if aut.names else None
    return ExplicitAutomaton(
        aut.aps, [ids[q] for q in init], aut.acceptance, edges, aut.letters, names
    )


def _symbolic_quotient(aut: SymbolicAutomaton, sim) -> SymbolicAutomaton:
    """The quotient by mutual simulation with dominated letters of edges dropped.

    On every letter this is the explicit construction: an edge loses the letters on which
    another edge into a simulating state has at least its marks; between two edges equal on
    a letter (same target, same marks there) the first one listed keeps it.
    """
    mgr = MANAGER
    n = aut.num_states
    cls = [min(r for r in sim[q] if q in sim[r]) for q in range(n)]
    reps = sorted(set(cls))
    rows: dict[int, list] = {}
    for c in reps:
        es = list(
            dict.fromkeys(
                e._replace(target=cls[e.target]) for q in range(n) if cls[q] == c for e in aut.edges[q]
            )
        )
        kept = []
        for i, e in enumerate(es):
            over = BFALSE
            for j, f in enumerate(es):
                if j == i or f.target not in sim[e.target]:
                    continue
                d = mgr.conj(f.label, _marks_within(e, f))
                if f.target == e.target and j > i:
                    d = mgr.diff(d, _marks_within(f, e))  # equal here: the earlier one stays
                over = mgr.disj(over, d)
            lab = mgr.diff(e.label, over)
            if lab != BFALSE:
                kept.append(e._replace(label=lab, marks=tuple(mgr.conj(m, lab) for m in e.marks)))
        rows[c] = kept
    init = sorted({cls[q] for q in aut.initial})
    init = [q for q in init if not any(r != q and r in sim[q] for r in init)]
    ids: dict[int, int] = {}
    order: list[int] = []
    for q in init:
        ids[q] = len(order)
        order.append(q)
    k = 0
    while k < len(order):
        c = order[k]
        k += 1
        for e in rows[c]:
            if e.target not in ids:
                ids[e.target] = len(order)
                order.append(e.target)
    edges = [[e._replace(target=ids[e.target]) for e in rows[c]] for c in order]
    names = [aut.names[c] for c in order] if aut.names else None
    return SymbolicAutomaton(aut.aps, [ids[q] for q in init], aut.acceptance, edges, names)
