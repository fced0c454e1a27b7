r"""Deterministic, complete automata for synthesis.

``determinize`` first translates the formula to a TGBA (:mod:`~barrierplan.ltl.translate`)
and explores it over the letters that matter, removing states with empty language. If that
automaton is already deterministic (the surveillance mission ``G !o & GF t1 & ... & GF tk``
is: one state, one acceptance set per target), it is completed with a rejecting sink and
returned with its generalized Büchi acceptance. Safety and guarantee formulas get a subset
construction; a recurrence chain ``GF(b1 & F(b2 & ... F bn))`` (a patrol) gets an n-state
deterministic Büchi automaton (`recurrence_chain`), and a conjunction whose parts are all of
these kinds gets the product of the parts' automata. Persistence formulas get a co-Büchi
automaton from their negation's, and any other Boolean combination of such Safra-free parts
gets their product with an Emerson–Lei condition (:mod:`~barrierplan.ltl.emerson_lei`; a
conjunction of Streett pairs ``GF a | FG b`` is one state). Otherwise the TGBA is degeneralized to a
transition-based Büchi automaton and determinized with Safra's construction, using
Piterman's naming of tree nodes by age so that the result has a min-even parity condition
directly (N. Piterman, "From nondeterministic Büchi and Streett automata to deterministic
parity automata", LMCS 2007; transition-based variant as in Spot and Redziejowski).

Safra–Piterman step on letter σ, for a tree whose nodes are listed oldest first:

1. every node's label S becomes δ(S, σ); each node whose states have accepting σ-edges gets a
   new youngest child labelled with the targets of those edges;
2. a state kept by an older sibling (or its subtree) is removed from younger ones;
3. nodes with empty labels are removed (*red* event at their rank);
4. a node whose children's labels cover its own label loses all its descendants and
   *flashes* (*green* event at its rank);
5. nodes are renumbered by age.

The edge's priority is ``2r + 1`` for the least rank r with a red event, ``2r + 2`` if the
least event is green, ``2n + 1`` when nothing happened (n bounds the tree size); a run is
accepted iff the least priority seen infinitely often is even. Priorities are compacted at
the end.
"""

from __future__ import annotations

from collections.abc import Iterable

from barrierplan.errors import SpecError

from . import emerson_lei as el
from .automata import (
    MAX_ENUMERATED_APS,
    Acceptance,
    AcceptanceKind,
    Edge,
    ExplicitAutomaton,
    SymbolicAutomaton,
    SymbolicEdge,
    _Numbering,
    all_letters,
    explore,
    explore_symbolic,
    labels_disjoint,
    prune,
)
from .bdd import FALSE as BFALSE
from .bdd import MANAGER
from .bdd import TRUE as BTRUE
from .semantics import evaluate
from .simplify import simplify
from .simulation import reduce_by_simulation
from .syntax import And, Finally, Formula, Globally, Or, negate, to_string
from .translate import translate

__all__ = ["determinize", "is_deterministic_tgba", "minimize"]


def is_deterministic_tgba(aut: ExplicitAutomaton) -> bool:
    """At most one edge per (state, letter) and one initial state (completeness not needed).

    Parameters
    ----------
    aut : ExplicitAutomaton

    Returns
    -------
    bool
    """
    return len(aut.initial) == 1 and all(len(es) <= 1 for row in aut.edges for es in row.values())


def _complete(aut: ExplicitAutomaton) -> ExplicitAutomaton:
    """Add a rejecting sink for the missing edges of a deterministic TGBA."""
    missing = any(len(es) == 0 for row in aut.edges for es in row.values())
    k = aut.acceptance.count
    if not missing:
        return ExplicitAutomaton(
            aut.aps, aut.initial, aut.acceptance, aut.edges, aut.letters, aut.names
        )
    edges = [dict(row) for row in aut.edges]
    acceptance = aut.acceptance
    if k == 0:
        # with no acceptance set every run accepts; mark all old edges so the sink rejects
        acceptance = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, 1)
        edges = [
            {x: tuple(Edge(e.target, frozenset({0})) for e in es) for x, es in row.items()}
            for row in edges
        ]
    sink = len(edges)
    for row in edges:
        for x, es in row.items():
            if not es:
                row[x] = (Edge(sink, frozenset()),)
    edges.append({x: (Edge(sink, frozenset()),) for x in aut.letters})
    names = (list(aut.names) + ["false (sink)"]) if aut.names else None
    return ExplicitAutomaton(aut.aps, aut.initial, acceptance, edges, aut.letters, names)


def _degeneralize(aut: ExplicitAutomaton):
    """Transition-based Büchi automaton: ``succ[q][letter] = [(q', accepting)]``, initial list."""
    k = aut.acceptance.count
    sid = _Numbering()
    order = sid.order

    init = [sid((q, 0)) for q in aut.initial]
    succ: list[dict] = []
    j = 0
    while j < len(order):
        q, level = order[j]
        j += 1
        row = {}
        for letter, es in aut.edges[q].items():
            out = []
            for e in es:
                if k == 0:
                    out.append((sid((e.target, 0)), True))
                    continue
                lv = level
                while lv < k and lv in e.marks:
                    lv += 1
                if lv == k:
                    out.append((sid((e.target, 0)), True))
                else:
                    out.append((sid((e.target, lv)), False))
            row[letter] = out
        succ.append(row)
    return succ, init, order


def _safra_step(tree, letter, succ):
    """One Safra–Piterman step. ``tree`` is a tuple of (parent_rank, label) oldest first.

    Returns (new_tree, priority_event) where the event is (rank, 'red'|'green') or None.
    """
    # 1. labels follow δ; accepting edges spawn new youngest children
    nodes = []  # [parent_index, label(set), old_rank or None]
    spawn = []
    for r, (parent, label) in enumerate(tree):
        nxt: set = set()
        acc: set = set()
        for q in label:
            for t, is_acc in succ[q][letter]:
                nxt.add(t)
                if is_acc:
                    acc.add(t)
        nodes.append([parent, nxt, r])
        if acc:
            spawn.append([r, acc, None])
    nodes.extend(spawn)
    count = len(nodes)
    children: list[list[int]] = [[] for _ in range(count)]
    roots = []
    for i, (parent, _, _) in enumerate(nodes):
        if parent < 0:
            roots.append(i)
        else:
            children[parent].append(i)
    # children are already in age order (old nodes by rank, then spawned ones)
    # 2. horizontal merge: a state stays with the oldest sibling subtree that has it
    alive = [True] * count

    def restrict(i, allowed):
        nodes[i][1] &= allowed
        claimed: set = set()
        for c in children[i]:
            restrict(c, nodes[i][1] - claimed)
            claimed |= nodes[c][1]

    claimed_root: set = set()
    for rt in roots:
        restrict(rt, set(nodes[rt][1]) - claimed_root)
        claimed_root |= nodes[rt][1]
    events = []
    # 3. remove empty nodes (their subtrees are empty too)
    for i in range(count):
        if not nodes[i][1]:
            alive[i] = False
            if nodes[i][2] is not None:
                events.append((nodes[i][2], 1))

    # 4. vertical merge: a node covered by its children flashes and loses its descendants
    def kill_subtree(i):
        for c in children[i]:
            if alive[c]:
                alive[c] = False
                if nodes[c][2] is not None:
                    events.append((nodes[c][2], 1))
            kill_subtree(c)

    def vertical(i):
        live_children = [c for c in children[i] if alive[c]]
        if live_children:
            union: set = set()
            for c in live_children:
                union |= nodes[c][1]
            if union == nodes[i][1]:
                kill_subtree(i)
                if nodes[i][2] is not None:
                    events.append((nodes[i][2], 2))
                return
            for c in live_children:
                vertical(c)

    for rt in roots:
        if alive[rt]:
            vertical(rt)
    # 5. renumber by age
    keep = [i for i in range(count) if alive[i]]
    new_rank = {i: r for r, i in enumerate(keep)}
    new_tree = tuple(
        (new_rank[nodes[i][0]] if nodes[i][0] >= 0 else -1, frozenset(nodes[i][1])) for i in keep
    )
    event = min(events) if events else None
    return new_tree, event


def _safra(succ, init, letters, num_tba_states: int, max_states: int) -> ExplicitAutomaton:
    n = max(1, num_tba_states)
    none_priority = 2 * n + 1
    start = ((-1, frozenset(init)),) if init else ()
    ids = {start: 0}
    order = [start]
    raw_edges: list[dict] = []
    j = 0
    while j < len(order):
        tree = order[j]
        j += 1
        row = {}
        for letter in letters:
            if not tree:
                new_tree, event = (), None
            else:
                new_tree, event = _safra_step(tree, letter, succ)
            if event is None:
                pr = none_priority
            else:
                rank, kind = event
                pr = 2 * rank + 1 if kind == 1 else 2 * rank + 2
            t = ids.get(new_tree)
            if t is None:
                t = ids[new_tree] = len(order)
                order.append(new_tree)
                if len(order) > max_states:
                    raise SpecError(
                        f"the deterministic parity automaton exceeds {max_states} states; "
                        "restrict the letters or simplify the formula"
                    )
            row[letter] = (t, pr)
        raw_edges.append(row)
    # compact priorities, keeping order and parity (min-even semantics is preserved)
    used = sorted({pr for row in raw_edges for _, pr in row.values()})
    remap = {}
    cur = None
    for p in used:
        if cur is None:
            cur = p % 2
        elif (p % 2) != (cur % 2):
            cur += 1
        remap[p] = cur
    edges = [
        {x: (Edge(t, frozenset({remap[pr]})),) for x, (t, pr) in row.items()} for row in raw_edges
    ]
    count = (max(remap.values()) + 1) if remap else 1
    names = [_tree_name(tr) for tr in order]
    return ExplicitAutomaton(
        (), [0], Acceptance(AcceptanceKind.PARITY_MIN_EVEN, count), edges, letters, names
    )


def _tree_name(tree) -> str:
    if not tree:
        return "∅"
    return " ".join(
        f"{r}:{{{','.join(map(str, sorted(label)))}}}" + (f"<{p}" if p >= 0 else "")
        for r, (p, label) in enumerate(tree)
    )


def _powerset(
    aut: ExplicitAutomaton, accepting_state: int | None, max_states: int
) -> ExplicitAutomaton:
    """Subset construction for a TGBA whose acceptance needs no run-level bookkeeping.

    ``accepting_state`` is None for an automaton with no acceptance set (a safety formula:
    a word is accepted iff some run never blocks, i.e. iff the subset never becomes empty);
    otherwise it is the ``true`` state of a guarantee formula's TGBA (a word is accepted iff
    some run reaches it, after which it loops on every letter). The result is deterministic
    Büchi (one acceptance set).
    """
    start = frozenset(aut.initial)
    ids = {start: 0}
    order = [start]
    edges: list[dict] = []
    j = 0
    while j < len(order):
        subset = order[j]
        j += 1
        good = subset != frozenset() if accepting_state is None else accepting_state in subset
        marks = frozenset({0}) if good else frozenset()
        row = {}
        for letter in aut.letters:
            nxt = frozenset(e.target for q in subset for e in aut.edges[q][letter])
            if accepting_state is not None and accepting_state in subset:
                nxt = frozenset((accepting_state,))
            t = ids.get(nxt)
            if t is None:
                t = ids[nxt] = len(order)
                order.append(nxt)
                if len(order) > max_states:
                    raise SpecError(f"the deterministic automaton exceeds {max_states} states")
            row[letter] = (Edge(t, marks),)
        edges.append(row)
    names = None
    if aut.names:
        names = [" | ".join(aut.names[q] for q in sorted(sub)) or "false" for sub in order]
    return ExplicitAutomaton(
        aut.aps, [0], Acceptance(AcceptanceKind.GENERALIZED_BUCHI, 1), edges, aut.letters, names
    )


def recurrence_chain(f: Formula) -> tuple[Formula, ...] | None:
    """``(b1, ..., bn)`` if ``f`` is ``G F(b1 & F(b2 & F(... & F bn)))`` with Boolean ``b_i``.

    This is the patrol shape ``GF(l1 & F(l2 & F(l3 & F l4)))``: visit l1, then l2, ... then
    ln, infinitely often (each ``F`` includes the present, so one letter may serve several
    ``b_i``). Returns None for any other formula.

    Parameters
    ----------
    f : Formula
        A simplified formula.

    Returns
    -------
    tuple of Formula or None
        The Boolean ``b_i`` in order, or None when ``f`` is not of that shape.
    """
    if not (isinstance(f, Globally) and isinstance(f.operand, Finally)):
        return None
    chain = []
    g = f.operand.operand
    while True:
        if g.is_boolean:
            chain.append(g)
            return tuple(chain)
        if not isinstance(g, And):
            return None
        later = [o for o in g.operands if not o.is_boolean]
        if len(later) != 1 or not isinstance(later[0], Finally):
            return None
        now = [o for o in g.operands if o.is_boolean]
        chain.append(now[0] if len(now) == 1 else And(tuple(now)))
        g = later[0].operand


def _chain_automaton(chain, aps, letters) -> ExplicitAutomaton:
    """Deterministic Büchi automaton of ``G F(b1 & F(b2 & ... F bn))`` (``n`` states).

    State i counts the ``b``'s met so far in the current round. On a letter the counter
    advances greedily over every ``b_{i+1}, b_{i+2}, ...`` the letter satisfies; reaching n
    completes the round: the edge is accepting and goes back to 0.

    Correctness. If rounds complete infinitely often, round r's greedy positions
    c1 ≤ c2 ≤ ... ≤ cn (b_m holds at c_m) make ``b1 & F(b2 & ...)`` hold at c1, and c1 grows
    strictly from round to round: the formula holds. Conversely, if the formula holds but
    rounds stopped, the counter stays at some i < n from some position p on; take a position
    j > p where ``b1 & F(...)`` holds, with witnesses j = k1 ≤ k2 ≤ ... ≤ kn: at k_{i+1} the
    counter is i and b_{i+1} holds, so it advances, a contradiction.
    """
    n = len(chain)
    holds = [[evaluate(b, [], [x]) for b in chain] for x in letters]
    edges = []
    for i in range(n):
        row = {}
        for x, h in zip(letters, holds, strict=True):
            j = i
            while j < n and h[j]:
                j += 1
            row[x] = (Edge(0, frozenset({0})),) if j == n else (Edge(j, frozenset()),)
        edges.append(row)
    names = [" then ".join(str(b) for b in chain[i:]) + " (then again)" for i in range(n)]
    return ExplicitAutomaton(
        aps, [0], Acceptance(AcceptanceKind.GENERALIZED_BUCHI, 1), edges, letters, names
    )


def _product(parts, aps, letters, max_states: int) -> ExplicitAutomaton:
    """Synchronous product of deterministic complete automata, every part's marks kept
    (shifted apart, in the order of ``parts``).

    With generalized Büchi parts (the acceptance returned: all marks) a run of the product
    is accepting iff each component's run is, so it accepts the intersection of the
    languages; `_boolean_product` replaces the acceptance for other kinds.
    """
    offsets = []
    k = 0
    for p in parts:
        offsets.append(k)
        k += p.acceptance.count
    start = tuple(p.initial[0] for p in parts)
    ids = {start: 0}
    order = [start]
    edges: list[dict] = []
    j = 0
    while j < len(order):
        qs = order[j]
        j += 1
        row = {}
        rows = [p.edges[q] for p, q in zip(parts, qs, strict=True)]
        seen: dict = {}  # the parts' edges on a letter -> the product's (many letters share)
        for x in letters:
            key = tuple(r[x][0] for r in rows)
            got = seen.get(key)
            if got is None:
                marks: set = set()
                for e, off in zip(key, offsets, strict=True):
                    marks.update(off + m for m in e.marks)
                t = tuple(e.target for e in key)
                i = ids.get(t)
                if i is None:
                    i = ids[t] = len(order)
                    order.append(t)
                    if len(order) > max_states:
                        raise SpecError(f"the deterministic automaton exceeds {max_states} states")
                got = seen[key] = (Edge(i, frozenset(marks)),)
            row[x] = got
        edges.append(row)
    names = None
    if all(p.names for p in parts):
        names = [" & ".join(p.names[q] for p, q in zip(parts, qs, strict=True)) for qs in order]
    return ExplicitAutomaton(
        aps, [0], Acceptance(AcceptanceKind.GENERALIZED_BUCHI, k), edges, letters, names
    )


def _deterministic_buchi(f: Formula, aps, letters, max_states: int):
    """A deterministic complete generalized Büchi automaton for the simplified ``f``, built
    without Safra, or None: a deterministic TGBA, a safety or guarantee formula (subsets), a
    recurrence chain (`recurrence_chain`), or a conjunction of such (their product)."""
    chain = recurrence_chain(f)
    if chain is not None:
        return minimize(_complete(prune(_chain_automaton(chain, aps, letters))))
    if isinstance(f, (And, Or)):
        parts = []
        for o in f.operands:
            p = _deterministic_buchi(o, aps, letters, max_states)
            if p is None:
                return None
            parts.append(p)
        if isinstance(f, Or):
            # a union of deterministic Büchi automata: Inf(m1) | Inf(m2) ≡ Inf(m1 ∪ m2)
            # on the product, once each part has a single mark
            parts = [_to_buchi(p) for p in parts]
            union = _product(parts, aps, letters, max_states)
            return minimize(_complete(prune(_merge_marks(union))))
        return minimize(_complete(prune(_product(parts, aps, letters, max_states))))
    tgba = translate(f, aps=aps)
    explicit = prune(explore(tgba, letters, max_states=max_states))
    if is_deterministic_tgba(explicit):
        return minimize(_complete(explicit))
    if explicit.acceptance.count == 0:
        return minimize(_powerset(explicit, None, max_states))
    if tgba.simplified.is_guarantee:
        true_states = [q for q in range(explicit.num_states) if explicit.names[q] == "true"]
        if true_states:
            return minimize(_powerset(explicit, true_states[0], max_states))
    return None


def _complement_to_cobuchi(aut: ExplicitAutomaton) -> ExplicitAutomaton:
    """A deterministic co-Büchi automaton (min-even parity, priorities 1 and 2) for the
    complement of a deterministic complete generalized Büchi automaton with k ≥ 1 marks.

    The complement of ``Inf(0) & ... & Inf(k-1)`` on the same runs is ``Fin(0) | ... |
    Fin(k-1)``: some mark is seen finitely often. A counter ``i`` watches mark ``i``: an
    edge carrying it is *bad* (priority 1) and moves the watch to the next mark the edge
    does not carry (cyclically; ``i + 1`` if it carries all), any other edge is *good*
    (priority 2). If some mark j is seen finitely often, after its last occurrence the
    watch only moves until it reaches j, then stays: finitely many bad edges. If every
    mark is seen infinitely often, the watched one always comes again: infinitely many bad
    edges. So the run is accepted (least priority seen infinitely often even) iff the
    original run is rejected; ``k`` copies of the states, often fewer after minimization.
    """
    k = aut.acceptance.count
    sid = _Numbering()
    order = sid.order

    start = sid((aut.initial[0], 0))
    edges: list[dict] = []
    j = 0
    while j < len(order):
        q, watch = order[j]
        j += 1
        row = {}
        for x in aut.letters:
            (e,) = aut.edges[q][x]
            if watch in e.marks:
                nxt = next(
                    ((watch + d) % k for d in range(1, k) if (watch + d) % k not in e.marks),
                    (watch + 1) % k,
                )
                row[x] = (Edge(sid((e.target, nxt)), frozenset({1})),)
            else:
                row[x] = (Edge(sid((e.target, watch)), frozenset({2})),)
        edges.append(row)
    names = None
    if aut.names:
        names = [f"not ({aut.names[q]}), watching mark {w}" for q, w in order]
    return ExplicitAutomaton(
        aut.aps, [start], Acceptance(AcceptanceKind.PARITY_MIN_EVEN, 3), edges, aut.letters, names
    )


def _to_buchi(aut: ExplicitAutomaton) -> ExplicitAutomaton:
    """A deterministic complete Büchi automaton (one mark) for a deterministic complete
    generalized Büchi one, by the counter construction: state ``(q, i)`` waits for mark
    ``i``; an edge carrying marks ``i, i+1, ...`` advances the counter, and reaching ``k``
    is the accepting edge (counter back to 0). No mark (every run accepts): all edges marked.
    """
    k = aut.acceptance.count
    buchi = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, 1)
    if k == 1:
        return aut
    if k == 0:
        edges = [
            {x: tuple(Edge(e.target, frozenset({0})) for e in es) for x, es in row.items()}
            for row in aut.edges
        ]
        return ExplicitAutomaton(aut.aps, aut.initial, buchi, edges, aut.letters, aut.names)
    sid = _Numbering()
    order = sid.order

    start = sid((aut.initial[0], 0))
    edges = []
    j = 0
    while j < len(order):
        q, level = order[j]
        j += 1
        row = {}
        for x in aut.letters:
            (e,) = aut.edges[q][x]
            lv = level
            while lv < k and lv in e.marks:
                lv += 1
            if lv == k:
                row[x] = (Edge(sid((e.target, 0)), frozenset({0})),)
            else:
                row[x] = (Edge(sid((e.target, lv)), frozenset()),)
        edges.append(row)
    names = [f"{aut.names[q]} (mark {i} next)" for q, i in order] if aut.names else None
    return ExplicitAutomaton(aut.aps, [start], buchi, edges, aut.letters, names)


def _merge_marks(aut: ExplicitAutomaton) -> ExplicitAutomaton:
    """The same automaton with all its marks merged into mark 0 (Büchi: any mark counts)."""
    edges = [
        {
            x: tuple(Edge(e.target, frozenset({0}) if e.marks else frozenset()) for e in es)
            for x, es in row.items()
        }
        for row in aut.edges
    ]
    acc = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, 1)
    return ExplicitAutomaton(aut.aps, aut.initial, acc, edges, aut.letters, aut.names)


def _mixed_union(f: Formula, aps, letters, max_states: int):
    """A deterministic parity automaton for ``r | p`` or ``r & p`` (``r`` with a
    deterministic Büchi automaton B, ``p`` a persistence formula whose negation has one, so
    that ``p`` has a co-Büchi automaton C), without Safra, or None.

    On the product of B and C, for ``r | p`` an edge gets priority 0 if B's edge is
    accepting, else 1 if C's edge is bad, else 2: the least priority seen infinitely often
    is 0 iff B accepts, else 2 iff C accepts. For ``r & p``: 1 if C's edge is bad, else 2
    if B's edge is accepting, else 3: the least is 2 iff C accepts and B accepts.
    """
    if not isinstance(f, (Or, And)):
        return None
    buchi, cobuchi = [], []
    for o in f.operands:
        p = _deterministic_buchi(o, aps, letters, max_states)
        if p is not None:
            buchi.append(p)
            continue
        if not o.is_persistence:
            return None
        dual = _deterministic_buchi(simplify(negate(o)), aps, letters, max_states)
        if dual is None or dual.acceptance.count == 0:
            return None
        cobuchi.append(minimize(_complement_to_cobuchi(dual)))
    if len(cobuchi) != 1 or not buchi:
        return None
    if len(buchi) == 1:
        b = minimize(_to_buchi(buchi[0]))
    elif isinstance(f, Or):
        union = _product([_to_buchi(p) for p in buchi], aps, letters, max_states)
        b = minimize(_complete(prune(_merge_marks(union))))
    else:
        both = minimize(_complete(prune(_product(buchi, aps, letters, max_states))))
        b = minimize(_to_buchi(both))
    # the product keeps both parts' marks: 0 is B's, 1 + priority is C's
    pair = _product([b, cobuchi[0]], aps, letters, max_states)
    edges = []
    for row in pair.edges:
        out = {}
        for x, ((e,)) in row.items():
            if isinstance(f, Or):
                pr = 0 if 0 in e.marks else (1 if 2 in e.marks else 2)
            else:
                pr = 1 if 2 in e.marks else (2 if 0 in e.marks else 3)
            out[x] = (Edge(e.target, frozenset({pr})),)
        edges.append(out)
    acc = Acceptance(AcceptanceKind.PARITY_MIN_EVEN, 3 if isinstance(f, Or) else 4)
    return minimize(ExplicitAutomaton(aps, pair.initial, acc, edges, letters, pair.names))


def _condition(acc: Acceptance) -> el.Condition:
    """An acceptance as an Emerson–Lei condition over its own marks."""
    if acc.kind is AcceptanceKind.GENERALIZED_BUCHI:
        return el.buchi_condition(acc.count)
    if acc.kind is AcceptanceKind.PARITY_MIN_EVEN:
        return el.parity_condition(acc.count, colored=True)  # one priority per edge here
    return acc.condition


def _safra_free(f: Formula, aps, letters, max_states: int):
    """A deterministic complete automaton for the simplified ``f`` built without Safra, or
    None: the generalized Büchi constructions (`_deterministic_buchi`), the co-Büchi one of
    a persistence formula, the parity one of a recurrence/persistence pair (`_mixed_union`),
    and any Boolean combination of these (`_boolean_product`)."""
    d = _deterministic_buchi(f, aps, letters, max_states)
    if d is not None:
        return d
    if f.is_persistence:
        dual = _deterministic_buchi(simplify(negate(f)), aps, letters, max_states)
        if dual is not None and dual.acceptance.count > 0:
            return minimize(_complement_to_cobuchi(dual))
    mixed = _mixed_union(f, aps, letters, max_states)
    if mixed is not None:
        return mixed
    return _boolean_product(f, aps, letters, max_states)


def _boolean_product(f: Formula, aps, letters, max_states: int):
    """A deterministic Emerson–Lei automaton for a conjunction or disjunction whose parts
    all have Safra-free deterministic automata (`_safra_free`), or None.

    The synchronous product runs every part's automaton at once and keeps each part's
    marks (shifted apart); a run is accepted by a part iff the marks it sees infinitely
    often satisfy that part's condition, so the product accepts the conjunction
    (disjunction) of the parts' conditions — an Emerson–Lei condition
    (:mod:`~barrierplan.ltl.emerson_lei`). ``GF a | FG b`` is one state with
    ``Inf(a) | Fin(¬b)``, a Streett pair; genltl's ``gh-r`` (k such pairs) is one state
    with k pairs, where Safra's construction needs hundreds of states and seconds.
    """
    if not isinstance(f, (And, Or)):
        return None
    parts = []
    for o in f.operands:
        p = _safra_free(o, aps, letters, max_states)
        if p is None:
            return None
        parts.append(p)
    conds, off = [], 0
    for p in parts:
        conds.append(el.rename(_condition(p.acceptance), {m: off + m for m in range(p.acceptance.count)}))
        off += p.acceptance.count
    cond = el.conjunction(conds) if isinstance(f, And) else el.disjunction(conds)
    product = _product(parts, aps, letters, max_states)
    return _emerson_lei_automaton(product, cond)


def _canonical(cond: el.Condition) -> el.Condition:
    """The same condition with each disjunction's ``Fin`` atoms first (a Streett pair then
    reads ``Fin(b) | Inf(a)``, HOA's order)."""
    if isinstance(cond, (el.Inf, el.Fin)):
        return cond
    parts = tuple(_canonical(p) for p in cond.parts)
    if isinstance(cond, el.AnyOf):
        parts = tuple(sorted(parts, key=lambda p: not isinstance(p, el.Fin)))
    return type(cond)(parts)


def _first_marks(cond: el.Condition, out: list) -> list:
    """The marks of ``cond`` in the order its HOA text names them."""
    if isinstance(cond, (el.Inf, el.Fin)):
        if cond.mark not in out:
            out.append(cond.mark)
    else:
        for p in cond.parts:
            _first_marks(p, out)
    return out


def _emerson_lei_automaton(product: ExplicitAutomaton, cond: el.Condition) -> ExplicitAutomaton:
    """``product`` with acceptance ``cond``: marks the condition ignores dropped, the rest
    renumbered in the order the condition names them (``Streett k`` when it is k pairs),
    empty states pruned, completed with a rejecting sink, bisimilar states merged. Marks
    on no edge or on every edge become constants first; a condition that is then plain
    generalized Büchi stays so."""
    seen, always = 0, -1
    for row in product.edges:
        for es in row.values():
            for e in es:
                bits = sum(1 << m for m in e.marks)
                seen |= bits
                always &= bits
    cond = _canonical(el.fix_marks(cond, seen, always if product.edges else 0))
    order = _first_marks(cond, [])
    renum = {m: i for i, m in enumerate(order)}
    cond = el.rename(cond, renum)
    k = len(order)
    edges = [
        {
            x: tuple(Edge(e.target, frozenset(renum[m] for m in e.marks if m in renum)) for e in es)
            for x, es in row.items()
        }
        for row in product.edges
    ]
    if cond == el.buchi_condition(k):
        acc = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, k)
    else:
        acc = Acceptance(AcceptanceKind.EMERSON_LEI, k, cond)
    aut = prune(ExplicitAutomaton(product.aps, product.initial, acc, edges, product.letters, product.names))
    if acc.kind is AcceptanceKind.EMERSON_LEI:
        aut = _complete_emerson_lei(aut)
    else:
        aut = _complete(aut)
    return minimize(aut)


def _complete_emerson_lei(aut: ExplicitAutomaton) -> ExplicitAutomaton:
    """Missing edges go to a sink; its loop carries a fresh mark ``s`` and the condition
    becomes ``cond & Fin(s)`` when a run seeing no mark would otherwise be accepted."""
    if not any(len(es) == 0 for row in aut.edges for es in row.values()):
        return aut
    acc = aut.acceptance
    marks: frozenset = frozenset()
    if el.holds(acc.condition, 0):
        s = acc.count
        acc = Acceptance(AcceptanceKind.EMERSON_LEI, s + 1, el.conjunction((acc.condition, el.Fin(s))))
        marks = frozenset({s})
    sink = aut.num_states
    edges = [
        {x: es if es else (Edge(sink, frozenset()),) for x, es in row.items()} for row in aut.edges
    ]
    edges.append({x: (Edge(sink, marks),) for x in aut.letters})
    names = (list(aut.names) + ["false (sink)"]) if aut.names else None
    return ExplicitAutomaton(aut.aps, aut.initial, acc, edges, aut.letters, names)


def minimize(aut: ExplicitAutomaton) -> ExplicitAutomaton:
    """Merge bisimilar states of a deterministic automaton (Moore partition refinement).

    Two states are merged when, on every letter, their edges carry the same marks and lead
    to merged states; runs of the quotient map to runs with the same marks, so the language
    is unchanged for any transition-based acceptance condition.

    Parameters
    ----------
    aut : ExplicitAutomaton
        Deterministic.

    Returns
    -------
    ExplicitAutomaton
        Bisimilar states merged, BFS order from the initial state.
    """
    n = aut.num_states
    letters = aut.letters
    block = [0] * n
    count = 1
    while True:
        sigs: dict = {}
        new_block = [0] * n
        for q in range(n):
            sig = (block[q],) + tuple(
                (block[e.target], e.marks) for x in letters for e in aut.edges[q][x]
            )
            new_block[q] = sigs.setdefault(sig, len(sigs))
        if len(sigs) == count:
            break
        block, count = new_block, len(sigs)
    if count == n:
        return aut
    # renumber blocks so that the initial state's block is 0 (BFS order)
    rep: dict[int, int] = {}
    for q in range(n):
        rep.setdefault(block[q], q)
    order = []
    ids: dict[int, int] = {}
    for q in aut.initial:
        if block[q] not in ids:
            ids[block[q]] = len(order)
            order.append(block[q])
    k = 0
    while k < len(order):
        q = rep[order[k]]
        k += 1
        for x in letters:
            for e in aut.edges[q][x]:
                if block[e.target] not in ids:
                    ids[block[e.target]] = len(order)
                    order.append(block[e.target])
    edges = [
        {
            x: tuple(Edge(ids[block[e.target]], e.marks) for e in aut.edges[rep[b]][x])
            for x in letters
        }
        for b in order
    ]
    names = [aut.names[rep[b]] for b in order] if aut.names else None
    return ExplicitAutomaton(
        aut.aps, [ids[block[q]] for q in aut.initial], aut.acceptance, edges, letters, names
    )


def _symbolic_deterministic(tgba, max_states: int):
    """The symbolic TGBA completed with a rejecting sink, if it is deterministic; else None."""
    sym = prune(explore_symbolic(tgba, max_states))
    if len(sym.initial) != 1 or not all(labels_disjoint(row) for row in sym.edges):
        return None
    mgr = MANAGER
    k = sym.acceptance.count
    missing = [mgr.neg(mgr.union(e.label for e in row)) for row in sym.edges]
    if all(m == BFALSE for m in missing):
        return sym
    rows = [list(row) for row in sym.edges]
    acceptance = sym.acceptance
    if k == 0:
        # with no acceptance set every run accepts; mark the old edges so the sink rejects
        acceptance = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, 1)
        rows = [[e._replace(marks=(e.label,)) for e in row] for row in rows]
        k = 1
    sink = len(rows)
    for row, m in zip(rows, missing, strict=True):
        if m != BFALSE:
            row.append(SymbolicEdge(m, sink, (BFALSE,) * k))
    rows.append([SymbolicEdge(BTRUE, sink, (BFALSE,) * k)])
    names = (list(sym.names) + ["false (sink)"]) if sym.names else None
    return SymbolicAutomaton(sym.aps, sym.initial, acceptance, rows, names)


def determinize(
    f: Formula,
    letters: Iterable[frozenset[str]] | None = None,
    max_states: int = 100_000,
) -> ExplicitAutomaton:
    r"""Build a deterministic, complete automaton for ``f`` over the given letters.

    Parameters
    ----------
    f : Formula
    letters : iterable of frozenset of str, optional
        The letters the automaton must read (e.g. the label sets a transition system shows);
        names outside the formula's propositions are ignored. Default: all of 2^AP.
    max_states : int
        Give up (``SpecError``) beyond this many states.

    Returns
    -------
    ExplicitAutomaton or SymbolicAutomaton
        ``is_deterministic`` is true: exactly one edge per (state, letter). A
        ``SymbolicAutomaton`` only for more than 16 propositions and no ``letters`` when the
        TGBA is already deterministic (otherwise ``SpecError``: the construction reads the
        2^|AP| letters one by one). Acceptance is
        generalized Büchi when the TGBA of ``f`` is already deterministic (or a Safra-free
        construction gives one), Emerson–Lei for other Boolean combinations of Safra-free
        parts (their product: ``(GF a | FG b) & (GF b | FG c)`` is one state, Streett 2),
        min-even parity otherwise. ``successors`` on a letter outside ``letters`` raises
        ``SpecError``.

    Examples
    --------
    >>> from barrierplan.ltl import parse
    >>> d = determinize(parse("G !o & GF t1 & GF t2 & GF t3"))
    >>> d.acceptance.kind.name, d.acceptance.count, d.num_states
    ('GENERALIZED_BUCHI', 3, 2)
    >>> determinize(parse("FG a")).acceptance.kind.name
    'PARITY_MIN_EVEN'
    """
    tgba = translate(f)
    aps = tgba.aps
    apset = frozenset(aps)
    if letters is None and len(aps) > MAX_ENUMERATED_APS:
        # too many letters to enumerate: only an already deterministic TGBA is handled, by
        # completing its symbolic form
        sym = _symbolic_deterministic(tgba, max_states)
        if sym is not None:
            return sym
        raise SpecError(
            f"determinizing {to_string(f)!r} reads its 2^{len(aps)} letters one by one (at most "
            f"{MAX_ENUMERATED_APS} propositions); pass `letters=` (the label sets the system "
            "shows: `barrierplan synth` does), or split the mission"
        )
    if letters is None:
        alphabet = all_letters(aps)
    else:
        alphabet = tuple(dict.fromkeys(frozenset(x) & apset for x in letters))
        if not alphabet:
            raise SpecError("determinize() needs at least one letter")
    if letters is None and isinstance(tgba.simplified, (And, Or)):
        # a conjunction or union of parts with deterministic automata of their own: their
        # product, without exploring the whole TGBA over every letter (unless the TGBA is
        # deterministic already, which its symbolic form tells cheaply)
        sym = prune(explore_symbolic(tgba, max_states))
        if len(sym.initial) != 1 or not all(labels_disjoint(row) for row in sym.edges):
            direct = _deterministic_buchi(tgba.simplified, aps, alphabet, max_states)
            if direct is None:
                direct = _mixed_union(tgba.simplified, aps, alphabet, max_states)
            if direct is None:
                direct = _boolean_product(tgba.simplified, aps, alphabet, max_states)
            if direct is not None:
                return direct
    explicit = prune(explore(tgba, None if letters is None else alphabet, max_states=max_states))
    if is_deterministic_tgba(explicit):
        return minimize(_complete(explicit))
    if explicit.acceptance.count == 0:
        # no eventuality (a safety formula): subsets of runs that have not blocked
        return minimize(_powerset(explicit, None, max_states))
    if tgba.simplified.is_guarantee:
        # a guarantee formula is satisfied once a run reaches the `true` state
        true_states = [q for q in range(explicit.num_states) if explicit.names[q] == "true"]
        if true_states:
            return minimize(_powerset(explicit, true_states[0], max_states))
    # a patrol chain, or a conjunction of parts each deterministic without Safra
    direct = _deterministic_buchi(tgba.simplified, aps, alphabet, max_states)
    if direct is not None:
        return direct
    # a persistence formula whose negation (a recurrence formula) has a deterministic Büchi
    # automaton without Safra: the same automaton with the acceptance complemented
    if tgba.simplified.is_persistence:
        dual = _deterministic_buchi(simplify(negate(f)), aps, alphabet, max_states)
        if dual is not None and dual.acceptance.count > 0:
            return minimize(_complement_to_cobuchi(dual))
    # a union or conjunction of a recurrence part and a persistence part, without Safra
    mixed = _mixed_union(tgba.simplified, aps, alphabet, max_states)
    if mixed is not None:
        return mixed
    # any other Boolean combination of Safra-free parts: their product, Emerson–Lei
    combined = _boolean_product(tgba.simplified, aps, alphabet, max_states)
    if combined is not None:
        return combined
    # merge simulation-equivalent states and drop dominated edges before Safra
    explicit = reduce_by_simulation(explicit)
    if is_deterministic_tgba(explicit):
        return minimize(_complete(explicit))
    succ, init, order = _degeneralize(explicit)
    dpa = _safra(succ, init, alphabet, len(order), max_states)
    return minimize(
        ExplicitAutomaton(aps, dpa.initial, dpa.acceptance, dpa.edges, alphabet, dpa.names)
    )
