"""Automata over the alphabet 2^AP: the interface the synthesis layer consumes.

An automaton reads letters (``frozenset`` of proposition names; names outside ``aps`` are
ignored) and moves along edges that carry acceptance marks. Transitions are built lazily:
``successors`` explores on demand, so a product with a transition system only ever touches
the letters that system can show.

Acceptance (transition-based, as in HOA v1):

- ``GENERALIZED_BUCHI`` with ``count = k``: an edge's marks are indices in ``0..k-1``; a run
  is accepting iff every index is seen infinitely often (``k = 0``: every infinite run is
  accepting; rejection then comes only from missing edges, i.e. the run blocks).
- ``PARITY_MIN_EVEN`` with ``count = k``: every edge carries exactly one mark, its priority in
  ``0..k-1``; a run is accepting iff the least priority seen infinitely often is even.
- ``EMERSON_LEI`` with ``count = k`` and a ``condition`` (:mod:`~barrierplan.ltl.emerson_lei`):
  edges carry any marks in ``0..k-1``; a run is accepting iff the set of marks it sees
  infinitely often satisfies the condition (a Boolean formula over ``Inf(i)``/``Fin(i)``,
  HOA's ``Acceptance:``), e.g. a conjunction of Streett pairs.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple

from .bdd import FALSE as BFALSE
from .bdd import MANAGER
from .bdd import TRUE as BTRUE


class AcceptanceKind(Enum):
    """How an automaton's acceptance marks are read.

    ``GENERALIZED_BUCHI``: a run is accepting when it visits every set infinitely often;
    ``PARITY_MIN_EVEN``: when the least set visited infinitely often has an even index;
    ``EMERSON_LEI``: when the sets visited infinitely often satisfy the condition.
    """

    GENERALIZED_BUCHI = "generalized_buchi"
    PARITY_MIN_EVEN = "parity_min_even"
    EMERSON_LEI = "emerson_lei"


@dataclass(frozen=True, slots=True)
class Acceptance:
    """An acceptance condition: its kind and its number of mark sets.

    Attributes
    ----------
    kind : AcceptanceKind
        How the marks are read.
    count : int
        Number of acceptance sets (marks 0 .. count - 1).
    condition : emerson_lei.Condition or None
        The Boolean condition over ``Inf``/``Fin`` of the marks (``EMERSON_LEI`` only).
    """

    kind: AcceptanceKind
    count: int
    condition: object | None = None

    def __post_init__(self):
        if (self.kind is AcceptanceKind.EMERSON_LEI) != (self.condition is not None):
            raise ValueError("an Emerson–Lei acceptance needs a condition, the others none")


class Edge(NamedTuple):
    """An edge taken on one letter: its target state and its acceptance marks."""

    target: int
    marks: frozenset[int]


class SymbolicEdge(NamedTuple):
    """An edge with symbolic letters: BDDs of :data:`barrierplan.ltl.bdd.MANAGER`.

    ``label`` is the set of letters taking the edge; ``marks[i]`` (one entry per acceptance
    set, each a subset of ``label``) the letters on which the edge carries mark *i*. On a
    letter of ``label`` the edge is ``Edge(target, {i : the letter is in marks[i]})``.
    """

    label: int
    target: int
    marks: tuple[int, ...]


def edges_on(row, letter) -> tuple[Edge, ...]:
    """The edges of ``row`` (symbolic edges) taken on ``letter``.

    Parameters
    ----------
    row : iterable of SymbolicEdge
    letter : set of str
        The true propositions (others are false).

    Returns
    -------
    tuple of Edge
        Sorted, distinct.
    """
    ev = MANAGER.evaluate
    out = set()
    for e in row:
        if ev(e.label, letter):
            out.add(Edge(e.target, frozenset(i for i, m in enumerate(e.marks) if ev(m, letter))))
    return tuple(sorted(out))


def possible_marks(e: SymbolicEdge) -> frozenset[int]:
    """The marks ``e`` carries on at least one letter.

    Parameters
    ----------
    e : SymbolicEdge

    Returns
    -------
    frozenset of int
    """
    return frozenset(i for i, m in enumerate(e.marks) if m != BFALSE)


def split_marks(e: SymbolicEdge, limit: int | None = None):
    """``e`` as ``(label, marks)`` pieces with constant marks (disjoint labels, union ``e.label``).

    Parameters
    ----------
    e : SymbolicEdge
    limit : int, optional
        Give up (return None) when the pieces could exceed this many (2^m for m marks
        that hold on some but not all letters of the label).

    Returns
    -------
    list of (int, frozenset of int), or None
        Exponential only in the marks whose letters genuinely differ (``GF t1 & ... & GF tk``:
        2^k pieces), hence ``limit``.
    """
    mgr = MANAGER
    varying = sum(1 for m in e.marks if m not in (BFALSE, e.label))
    if limit is not None and varying < 62 and 1 << varying > limit:
        return None  # the bound 2^varying is what the listing may cost; refuse it up front
    parts = [(e.label, frozenset())]
    for i, m in enumerate(e.marks):
        if m == BFALSE:
            continue
        if m == e.label:
            parts = [(lab, ms | {i}) for lab, ms in parts]
            continue
        new = []
        for lab, ms in parts:
            a = mgr.conj(lab, m)
            if a != BFALSE:
                new.append((a, ms | {i}))
            b = mgr.diff(lab, m)
            if b != BFALSE:
                new.append((b, ms))
        parts = new
        if limit is not None and len(parts) > limit:
            return None
    return parts


class AbstractAutomaton(ABC):
    """A (lazily explored) ω-automaton with transition-based acceptance.

    Attributes
    ----------
    aps : tuple of str
        The atomic propositions, in the index order used by HOA output.
    initial : tuple of int
        Initial states (exactly one when ``is_deterministic``).
    acceptance : Acceptance
    is_deterministic : bool
        At most one edge per (state, letter); a deterministic automaton here is also
        complete (exactly one edge per letter).
    """

    aps: tuple[str, ...]
    initial: tuple[int, ...]
    acceptance: Acceptance
    is_deterministic: bool

    @abstractmethod
    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        """Return the edges leaving ``state`` on ``letter`` (restricted to ``aps``).

        Parameters
        ----------
        state : int
        letter : frozenset of str
            The true propositions; names outside ``aps`` are ignored.

        Returns
        -------
        tuple of Edge
        """


# ----------------------------------------------------------------------------------------
# Concrete automata and the algorithms every consumer needs (exploration, emptiness, lassos).


#: Most edges ``SymbolicAutomaton.num_edges`` counts (with acceptance marks made explicit).
MAX_COUNTED_EDGES = 200_000

#: Most propositions whose 2^|AP| letters are enumerated one by one (explicit automata).
MAX_ENUMERATED_APS = 16


def all_letters(aps) -> tuple[frozenset[str], ...]:
    """Return the 2^|aps| letters over ``aps``, in bit-mask order (bit i = ``aps[i]``).

    Parameters
    ----------
    aps : iterable of str
        At most :data:`MAX_ENUMERATED_APS` names (the letters are enumerated one by one).

    Returns
    -------
    tuple of frozenset of str
    """
    aps = tuple(aps)
    if len(aps) > MAX_ENUMERATED_APS:
        from barrierplan.errors import SpecError

        raise SpecError(
            f"{len(aps)} propositions give 2^{len(aps)} letters, too many to enumerate one by "
            f"one (at most {MAX_ENUMERATED_APS} propositions); pass `letters=` (the label sets "
            "the system can show, as synthesis does) or use the symbolic form "
            "(explore_symbolic)"
        )
    return tuple(
        frozenset(a for i, a in enumerate(aps) if m >> i & 1) for m in range(1 << len(aps))
    )


class ExplicitAutomaton(AbstractAutomaton):
    """A finite automaton whose edges are stored for a fixed set of letters.

    Parameters
    ----------
    aps : tuple of str
    initial : tuple of int
    acceptance : Acceptance
    edges : list of dict
        ``edges[q][letter]`` is the tuple of edges leaving ``q`` on ``letter`` (a frozenset
        over ``aps``); every state has an entry for every letter of ``letters``.
    letters : tuple of frozenset
        The alphabet the automaton was built over (projected to ``aps``).
    names : list of str, optional
        A human-readable description of each state (for DOT/HOA output).
    """

    def __init__(self, aps, initial, acceptance, edges, letters, names=None):
        self.aps = tuple(aps)
        self.initial = tuple(initial)
        self.acceptance = acceptance
        self.edges = edges
        self.letters = tuple(letters)
        self.names = names
        self._apset = frozenset(self.aps)
        self.is_deterministic = (
            len(self.initial) == 1
            and all(len(es) == 1 for row in edges for es in row.values())
            and all(len(row) == len(self.letters) for row in edges)
        )

    @property
    def num_states(self) -> int:
        """The number of states."""
        return len(self.edges)

    @property
    def num_edges(self) -> int:
        """Edges counted as (source, target, marks) triples, letters merged."""
        return sum(len({e for es in row.values() for e in es}) for row in self.edges)

    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        """Return the edges leaving ``state`` on ``letter``.

        Parameters
        ----------
        state : int
        letter : frozenset of str
            Projected to ``aps``; it must be one of ``letters``.

        Returns
        -------
        tuple of Edge
        """
        if type(letter) is frozenset and letter <= self._apset:
            key = letter
        else:
            key = frozenset(letter).intersection(self._apset)
        row = self.edges[state]
        got = row.get(key)
        if got is None:
            if key not in set(self.letters):
                from barrierplan.errors import SpecError

                raise SpecError(
                    f"letter {sorted(key)} is outside the alphabet this automaton was built "
                    f"over ({len(self.letters)} letters); pass it in `letters`"
                )
            return ()
        return got


class _Numbering:
    """States numbered in the order they are first reached: ``number(q)`` is q's number, and
    a new q is appended to ``order`` (the breadth-first worklist of every construction that
    renumbers an automaton's states).

    ``max_states`` (None: no limit) refuses, with ``hint`` as the fix, a state past it.
    """

    def __init__(self, initial=(), max_states: int | None = None, hint: str = "simplify the formula"):
        self.ids: dict = {}
        self.order: list = []
        self.max_states, self.hint = max_states, hint
        for q in initial:
            self(q)

    def __call__(self, q) -> int:
        i = self.ids.get(q)
        if i is None:
            i = self.ids[q] = len(self.order)
            self.order.append(q)
            if self.max_states is not None and len(self.order) > self.max_states:
                from barrierplan.errors import SpecError

                raise SpecError(f"the automaton has more than {self.max_states} states; {self.hint}")
        return i


def explore(aut: AbstractAutomaton, letters=None, max_states: int = 200_000) -> ExplicitAutomaton:
    """Explore the states of ``aut`` reachable over ``letters`` (default: all of 2^aps).

    Returns
    -------
    ExplicitAutomaton
        States renumbered in breadth-first order from the initial states.

    Parameters
    ----------
    aut : AbstractAutomaton
    letters : iterable of frozenset of str, optional
        Default: all of 2^aps (at most 16 propositions; a symbolic automaton's labels are
        expanded cube by cube).
    max_states : int
        Give up (``SpecError``) beyond this many states.
    """

    apset = frozenset(aut.aps)
    if letters is None:
        alphabet = all_letters(aut.aps)
    else:
        alphabet = tuple(dict.fromkeys(frozenset(x) & apset for x in letters))
    number = _Numbering(aut.initial, max_states, "simplify the formula or restrict the letters")
    ids, order = number.ids, number.order
    edges: list[dict] = []

    # a symbolic automaton gives each edge's letters at once (its label's minterms)
    sym_of = getattr(aut, "symbolic_edges", None)
    k = 0
    while k < len(order):
        q = order[k]
        k += 1
        row = {}
        if sym_of is not None:
            rows: dict = {x: [] for x in alphabet}
            for e in sym_of(q):
                on = _letters_of(e.label, aut.aps, alphabet, letters is None)
                if not on:
                    continue
                t = number(e.target)
                ev = MANAGER.evaluate
                for x in on:
                    rows[x].append(Edge(t, frozenset(i for i, m in enumerate(e.marks) if ev(m, x))))
            edges.append({x: tuple(sorted(set(es))) for x, es in rows.items()})
            continue
        for letter in alphabet:
            out = []
            for e in aut.successors(q, letter):
                out.append(Edge(number(e.target), e.marks))
            row[letter] = tuple(sorted(set(out)))
        edges.append(row)
    names = None
    label = getattr(aut, "state_label", None)
    if label is not None:
        names = [label(q) for q in order]
    return ExplicitAutomaton(
        aut.aps, [ids[q] for q in aut.initial], aut.acceptance, edges, alphabet, names
    )


def _letters_of(label: int, aps, alphabet, full: bool) -> list:
    """The letters of ``alphabet`` satisfying ``label`` (``full``: alphabet is all of 2^aps,
    so the label's cubes are expanded instead of testing every letter)."""
    if not full:
        ev = MANAGER.evaluate
        return [x for x in alphabet if ev(label, x)]
    apset = frozenset(aps)
    found: set = set()
    for cube in MANAGER.isop(label):
        fixed = {a: pos for a, pos in cube if a in apset}
        free = [a for a in aps if a not in fixed]
        base = frozenset(a for a, pos in fixed.items() if pos)
        subsets = [base]
        for a in free:
            subsets += [x | {a} for x in subsets]
        found.update(subsets)
    return [x for x in alphabet if x in found]


class SymbolicAutomaton(AbstractAutomaton):
    """A finite automaton whose edges carry symbolic labels (BDDs over ``aps``).

    Parameters
    ----------
    aps : tuple of str
    initial : tuple of int
    acceptance : Acceptance
    edges : list of tuple
        ``edges[q]`` lists the ``SymbolicEdge`` values leaving ``q`` (labels never false).
    names : list of str, optional
        A human-readable description of each state.

    Attributes
    ----------
    is_deterministic : bool
        One initial state and, in every state, pairwise disjoint labels covering every letter
        (deterministic and complete, as ``ExplicitAutomaton``).
    """

    def __init__(self, aps, initial, acceptance, edges, names=None):
        self.aps = tuple(aps)
        self.initial = tuple(initial)
        self.acceptance = acceptance
        self.edges = [tuple(row) for row in edges]
        self.names = names
        self.is_deterministic = len(self.initial) == 1 and all(
            _partition(row) for row in self.edges
        )

    @property
    def num_states(self) -> int:
        """The number of states."""
        return len(self.edges)

    @property
    def num_edges(self) -> int:
        """Edges counted as (source, target, marks) triples, letters merged.

        Raises ``SpecError`` beyond :data:`MAX_COUNTED_EDGES` (marks varying over 2^m
        combinations on one edge make the count itself exponential).
        """
        total = 0
        for row in self.edges:
            seen = set()
            for e in row:
                pieces = split_marks(e, limit=MAX_COUNTED_EDGES)
                if pieces is None:
                    from barrierplan.errors import SpecError

                    raise SpecError(
                        f"the automaton has more than {MAX_COUNTED_EDGES} edges once its "
                        "acceptance marks are listed per edge (as `ltl info` counts them); from Python, "
                        "count symbolic_edges() instead"
                    )
                seen.update((e.target, ms) for _, ms in pieces)
            total += len(seen)
        return total

    def symbolic_edges(self, state: int) -> tuple:
        """The symbolic edges leaving ``state``.

        Parameters
        ----------
        state : int

        Returns
        -------
        tuple of SymbolicEdge
        """
        return self.edges[state]

    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        """The edges leaving ``state`` whose labels ``letter`` satisfies.

        Parameters
        ----------
        state : int
        letter : frozenset of str

        Returns
        -------
        tuple of Edge
        """
        return edges_on(self.edges[state], letter)


def labels_disjoint(row) -> bool:
    """Whether the symbolic edges of ``row`` have pairwise disjoint labels (at most one edge
    per letter).

    Parameters
    ----------
    row : iterable of SymbolicEdge

    Returns
    -------
    bool
    """
    mgr = MANAGER
    seen = BFALSE
    for e in row:
        if mgr.conj(seen, e.label) != BFALSE:
            return False
        seen = mgr.disj(seen, e.label)
    return True


def _partition(row) -> bool:
    """Whether the labels of ``row`` are pairwise disjoint and cover every letter."""
    mgr = MANAGER
    seen = BFALSE
    for e in row:
        lab = e.label
        if mgr.conj(seen, lab) != BFALSE:
            return False
        seen = mgr.disj(seen, lab)
    return seen == BTRUE


def explore_symbolic(aut: AbstractAutomaton, max_states: int = 200_000) -> SymbolicAutomaton:
    """Explore the states of a symbolic automaton reachable on some letter.

    Parameters
    ----------
    aut : AbstractAutomaton
        It must offer ``symbolic_edges(state)`` (as ``translate``'s automaton does).
    max_states : int
        Give up (``SpecError``) beyond this many states.

    Returns
    -------
    SymbolicAutomaton
        States renumbered in breadth-first order; no letter is enumerated.
    """
    from barrierplan.errors import SpecError

    sym_of = getattr(aut, "symbolic_edges", None)
    if sym_of is None:
        raise SpecError(f"{type(aut).__name__} has no symbolic edges; use explore() with letters")
    number = _Numbering(aut.initial, max_states)
    ids, order = number.ids, number.order
    edges: list[tuple] = []
    k = 0
    while k < len(order):
        q = order[k]
        k += 1
        row = []
        for e in sym_of(q):
            row.append(e._replace(target=number(e.target)))
        edges.append(tuple(row))
    label = getattr(aut, "state_label", None)
    names = [label(q) for q in order] if label is not None else None
    return SymbolicAutomaton(aut.aps, [ids[q] for q in aut.initial], aut.acceptance, edges, names)


def _sccs(nodes, succ):
    """Tarjan's algorithm, iterative; ``succ(v)`` yields successor nodes. Returns a list of lists."""
    index: dict = {}
    low: dict = {}
    on: set = set()
    stack: list = []
    out: list = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(succ(root)))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(succ(w))))
                    advanced = True
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                out.append(comp)
    return out


def has_accepting_cycle(nodes, edges_of, acceptance: Acceptance) -> bool:
    """Decide whether the graph has a cycle satisfying ``acceptance``.

    Parameters
    ----------
    nodes : iterable
        The nodes to consider (edges leaving this set are ignored).
    edges_of : callable
        ``edges_of(v)`` returns ``(target, marks)`` pairs.

    acceptance : Acceptance

    Returns
    -------
    bool
    """
    nodes = list(nodes)
    allowed = set(nodes)
    k = acceptance.count

    def succ(v):
        return [t for t, _ in edges_of(v) if t in allowed]

    for comp in _sccs(nodes, succ):
        cs = set(comp)
        inner = [(v, t, m) for v in comp for t, m in edges_of(v) if t in cs]
        if not inner:
            continue
        if acceptance.kind is AcceptanceKind.GENERALIZED_BUCHI:
            seen = set()
            for _, _, m in inner:
                seen |= m
            if len(seen & set(range(k))) == k:
                return True
        elif acceptance.kind is AcceptanceKind.PARITY_MIN_EVEN:
            if _parity_cycle(comp, inner):
                return True
        elif acceptance.kind is AcceptanceKind.EMERSON_LEI:
            if _emerson_lei_cycle(inner, acceptance.condition):
                return True
        else:
            raise ValueError(f"unknown acceptance {acceptance}")
    return False


def _parity_cycle(comp, inner) -> bool:
    """A cycle inside an SCC whose least priority is even (Emerson–Lei style recursion)."""
    least = min(min(m) for _, _, m in inner)
    if least % 2 == 0:
        return True
    rest = [(v, t, m) for v, t, m in inner if min(m) != least]
    if not rest:
        return False
    adj: dict = {}
    for v, t, m in rest:
        adj.setdefault(v, []).append((t, m))
    sub_nodes = list({v for v, _, _ in rest} | {t for _, t, _ in rest})
    for sub in _sccs(sub_nodes, lambda v: [t for t, _ in adj.get(v, ())]):
        ss = set(sub)
        sub_inner = [(v, t, m) for v in sub for t, m in adj.get(v, ()) if t in ss]
        if sub_inner and _parity_cycle(sub, sub_inner):
            return True
    return False


def _emerson_lei_cycle(inner, condition) -> bool:
    """A cycle among the edges ``inner`` (one SCC) satisfying an Emerson–Lei condition.

    The cycle through every edge of the SCC sees all their marks M: if M satisfies the
    condition, done. Otherwise only a cycle seeing fewer marks can help, which matters
    only for a ``Fin(m)`` of the condition (``Inf`` atoms are monotone): split on one,
    m seen (the condition with ``Inf(m)`` true and ``Fin(m)`` false, and ``Inf(m)``
    required, on the same SCC) or m avoided (its edges removed, the condition with
    ``Inf(m)`` false and ``Fin(m)`` true, on each SCC of the rest). Each split removes a
    ``Fin`` mark, so the recursion ends; exact (Spot's generic emptiness check is the
    same idea), and it never expands the condition's normal form.
    """
    from .emerson_lei import AllOf, AnyOf, Inf, conjunction, fin_marks, fix_marks, holds

    def bits(m):
        out = 0
        for i in m:
            out |= 1 << i
        return out

    def search(edges, cond) -> bool:
        seen, always = 0, -1
        for _, _, b in edges:
            seen |= b
            always &= b
        cond = fix_marks(cond, seen, always)
        if cond == AllOf(()) or holds(cond, seen):
            return True
        fins = sorted(fin_marks(cond))
        if cond == AnyOf(()) or not fins:
            return False
        m = fins[0]
        bit = 1 << m
        if search(edges, conjunction((Inf(m), fix_marks(cond, seen, bit)))):
            return True
        rest = [(v, t, b) for v, t, b in edges if not b & bit]
        avoid = fix_marks(cond, seen & ~bit, 0)
        adj: dict = {}
        for v, t, b in rest:
            adj.setdefault(v, []).append((t, b))
        for sub in _sccs(list(adj), lambda v, adj=adj: [t for t, _ in adj.get(v, ())]):
            ss = set(sub)
            inner_sub = [(v, t, b) for v in sub for t, b in adj.get(v, ()) if t in ss]
            if inner_sub and search(inner_sub, avoid):
                return True
        return False

    return search([(v, t, bits(m)) for v, t, m in inner], condition)


def accepts_lasso(aut: AbstractAutomaton, prefix, loop) -> bool:
    """Decide whether ``aut`` accepts the lasso word ``prefix · loop^ω``.

    The product of the automaton with the lasso (positions of ``prefix + loop``, the last
    looping back to the first of ``loop``) is explored from the initial states; the word is
    accepted iff some reachable cycle satisfies the acceptance condition.

    Parameters
    ----------
    aut : AbstractAutomaton
    prefix, loop : sequence of set of str
        The word's letters (``loop`` non-empty).

    Returns
    -------
    bool
    """
    letters = [frozenset(x) for x in prefix] + [frozenset(x) for x in loop]
    n, total = len(prefix), len(letters)
    if len(loop) == 0:
        raise ValueError("loop must be non-empty")

    def nxt(i):
        return i + 1 if i + 1 < total else n

    cache: dict = {}

    def edges_of(v):
        got = cache.get(v)
        if got is None:
            q, i = v
            j = nxt(i)
            got = [((e.target, j), e.marks) for e in aut.successors(q, letters[i])]
            cache[v] = got
        return got

    seen = set()
    todo = [(q, 0) for q in aut.initial]
    while todo:
        v = todo.pop()
        if v in seen:
            continue
        seen.add(v)
        for t, _ in edges_of(v):
            if t not in seen:
                todo.append(t)
    return has_accepting_cycle([v for v in seen if v[1] >= n], edges_of, aut.acceptance)


def product_is_empty(a: AbstractAutomaton, b: AbstractAutomaton, letters=None) -> bool:
    """Decide whether two generalized Büchi automata accept no common word.

    ``letters`` defaults to all letters over the union of both alphabets.

    Parameters
    ----------
    a, b : AbstractAutomaton
        Generalized Büchi automata.
    letters : iterable of frozenset of str, optional

    Returns
    -------
    bool
        True iff no word is accepted by both.
    """
    for x in (a, b):
        if x.acceptance.kind is not AcceptanceKind.GENERALIZED_BUCHI:
            raise ValueError("product_is_empty needs generalized Büchi automata")
    aps = tuple(sorted(set(a.aps) | set(b.aps)))
    alphabet = all_letters(aps) if letters is None else tuple(frozenset(x) for x in letters)
    ka = a.acceptance.count
    acc = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, ka + b.acceptance.count)
    cache: dict = {}

    def edges_of(v):
        got = cache.get(v)
        if got is None:
            p, q = v
            got = []
            for letter in alphabet:
                for e in a.successors(p, letter):
                    for f in b.successors(q, letter):
                        got.append(
                            ((e.target, f.target), e.marks | frozenset(ka + i for i in f.marks))
                        )
            cache[v] = got
        return got

    seen = set()
    todo = [(p, q) for p in a.initial for q in b.initial]
    while todo:
        v = todo.pop()
        if v in seen:
            continue
        seen.add(v)
        for t, _ in edges_of(v):
            if t not in seen:
                todo.append(t)
    return not has_accepting_cycle(list(seen), edges_of, acc)


def _plain_edges(aut, v):
    """The ``Edge`` values leaving state ``v`` of an explicit or symbolic automaton."""
    if isinstance(aut, SymbolicAutomaton):
        return [Edge(e.target, possible_marks(e)) for e in aut.edges[v]]
    return [e for es in aut.edges[v].values() for e in es]


def live_states(aut) -> frozenset[int]:
    """States from which some word is accepted (non-empty language).

    Parameters
    ----------
    aut : ExplicitAutomaton or SymbolicAutomaton

    Returns
    -------
    frozenset of int
    """

    def edges_of(v):
        return [(e.target, e.marks) for e in _plain_edges(aut, v)]

    nodes = range(aut.num_states)
    good: set = set()
    succ_map = {v: {t for t, _ in edges_of(v)} for v in nodes}
    for comp in _sccs(list(nodes), lambda v: succ_map[v]):
        if has_accepting_cycle(comp, edges_of, aut.acceptance):
            good.update(comp)
    # backward closure: states that reach an accepting SCC
    pred: dict = {v: set() for v in nodes}
    for v in nodes:
        for t in succ_map[v]:
            pred[t].add(v)
    todo = list(good)
    while todo:
        v = todo.pop()
        for u in pred[v]:
            if u not in good:
                good.add(u)
                todo.append(u)
    return frozenset(good)


def prune(aut):
    """Remove the states with empty language (and edges into them); keep the initial states.

    Parameters
    ----------
    aut : ExplicitAutomaton or SymbolicAutomaton

    Returns
    -------
    ExplicitAutomaton or SymbolicAutomaton
        Of the same kind, states renumbered in breadth-first order.
    """
    live = live_states(aut)
    # renumber in BFS order from the initial states over live states
    order: list[int] = []
    ids: dict[int, int] = {}
    for q in aut.initial:
        if q not in ids:
            ids[q] = len(order)
            order.append(q)
    k = 0
    while k < len(order):
        q = order[k]
        k += 1
        for e in _plain_edges(aut, q):
            if e.target in live and e.target not in ids:
                ids[e.target] = len(order)
                order.append(e.target)
    names = [aut.names[q] for q in order] if aut.names else None
    if isinstance(aut, SymbolicAutomaton):
        rows = [
            [e._replace(target=ids[e.target]) for e in aut.edges[q] if e.target in live]
            for q in order
        ]
        return SymbolicAutomaton(
            aut.aps, [ids[q] for q in aut.initial], aut.acceptance, rows, names
        )
    edges = []
    for q in order:
        row = {}
        for letter, es in aut.edges[q].items():
            row[letter] = tuple(Edge(ids[e.target], e.marks) for e in es if e.target in live)
        edges.append(row)
    return ExplicitAutomaton(
        aut.aps, [ids[q] for q in aut.initial], aut.acceptance, edges, aut.letters, names
    )
