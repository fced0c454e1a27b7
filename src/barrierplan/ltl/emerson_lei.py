r"""Emerson–Lei acceptance conditions and their Zielonka trees.

An Emerson–Lei condition is a positive Boolean formula over ``Inf(i)`` ("mark i is seen
infinitely often") and ``Fin(i)`` ("finitely often"), as in HOA v1's ``Acceptance:`` line
(E. A. Emerson, C.-L. Lei, "Modalities for model checking", SCP 1987). It depends only on
the set ``S`` of marks a run sees infinitely often, so it is a Muller condition over the
marks; generalized Büchi (``Inf(0) & ... & Inf(k-1)``), min-even parity and Streett
(``⋀ (Inf(a_i) | Fin(b_i))``) are special cases. The product of deterministic automata for
the parts of a Boolean combination accepts the combination of their conditions, so a
conjunction of Streett pairs (genltl's ``gh-r``) gets a one-state deterministic automaton
instead of Safra's parity automaton.

Games and the rest of the synthesis layer read parity. :class:`ZielonkaTree` turns a
condition into min-even parity with the least memory a transformation that only looks at
the marks can have: the *Zielonka tree* (W. Zielonka, "Infinite games on finitely coloured
graphs with applications to automata on infinite trees", TCS 1998; its leaves are the
optimal memory for Muller games, S. Dziembowski, M. Jurdziński, I. Walukiewicz, "How much
memory is needed to win infinite games?", LICS 1997; the parity automaton over its leaves
is the minimal one built from the condition alone, A. Casares, T. Colcombet, N. Fijalkow,
"Optimal transformations of games and automata using Muller conditions", ICALP 2021).
The root is labelled by all marks; the children of a node labelled ``X`` are the maximal
``Y ⊊ X`` whose acceptance differs from ``X``'s. The tree is built lazily, child lists on
first use, so only the part a game reaches is ever computed.
"""

from __future__ import annotations

from dataclasses import dataclass

from barrierplan.errors import SpecError

from .automata import AbstractAutomaton, Acceptance, AcceptanceKind, Edge, _Numbering

__all__ = [
    "AllOf",
    "AnyOf",
    "Fin",
    "Inf",
    "ZielonkaParity",
    "ZielonkaTree",
    "buchi_condition",
    "conjunction",
    "disjunction",
    "dnf",
    "dual",
    "fin_marks",
    "fix_marks",
    "holds",
    "marks_of",
    "parity_condition",
    "rename",
    "to_text",
]


@dataclass(frozen=True, slots=True)
class Inf:
    """``Inf(mark)``: the mark is seen infinitely often.

    Attributes
    ----------
    mark : int
        The acceptance set's index.
    """

    mark: int


@dataclass(frozen=True, slots=True)
class Fin:
    """``Fin(mark)``: the mark is seen finitely often.

    Attributes
    ----------
    mark : int
        The acceptance set's index.
    """

    mark: int


@dataclass(frozen=True, slots=True)
class AllOf:
    """Conjunction of conditions (``AllOf(())`` is ``t``, every run accepts).

    Attributes
    ----------
    parts : tuple of Condition
    """

    parts: tuple


@dataclass(frozen=True, slots=True)
class AnyOf:
    """Disjunction of conditions (``AnyOf(())`` is ``f``, no run accepts).

    Attributes
    ----------
    parts : tuple of Condition
    """

    parts: tuple


Condition = Inf | Fin | AllOf | AnyOf


def conjunction(parts) -> Condition:
    """The conjunction of ``parts``, flattened, constants folded.

    Parameters
    ----------
    parts : iterable of Condition

    Returns
    -------
    Condition
    """
    return _junction(parts, AllOf, AnyOf(()))


def disjunction(parts) -> Condition:
    """The disjunction of ``parts``, flattened, constants folded.

    Parameters
    ----------
    parts : iterable of Condition

    Returns
    -------
    Condition
    """
    return _junction(parts, AnyOf, AllOf(()))


def _junction(parts, kind, absorbing) -> Condition:
    """``kind`` (AllOf or AnyOf) of ``parts``: nested ones of the same kind flattened, repeats
    dropped, and ``absorbing`` (false for a conjunction, true for a disjunction) wins."""
    out: list = []
    for p in parts:
        if isinstance(p, kind):
            out.extend(x for x in p.parts if x not in out)
        elif p == absorbing:
            return p
        elif p not in out:
            out.append(p)
    return out[0] if len(out) == 1 else kind(tuple(out))


def buchi_condition(k: int) -> Condition:
    """Generalized Büchi with ``k`` marks: ``Inf(0) & ... & Inf(k-1)`` (``t`` for 0).

    Parameters
    ----------
    k : int

    Returns
    -------
    Condition
    """
    return conjunction(Inf(i) for i in range(k))


def parity_condition(k: int, colored: bool = False) -> Condition:
    """Min-even parity over priorities ``0..k-1``, as HOA writes it:
    ``Inf(0) | (Fin(1) & (Inf(2) | (Fin(3) & ...)))``.

    Parameters
    ----------
    k : int
        Number of priorities (at least 1).
    colored : bool
        Every edge carries exactly one priority: then when all priorities below ``k - 1``
        are seen finitely often, ``k - 1`` is seen infinitely often, and its atom is
        replaced by that constant (``Inf(0) | Fin(1)`` for three priorities).

    Returns
    -------
    Condition
    """
    cond = None
    for i in reversed(range(k)):
        atom = Inf(i) if i % 2 == 0 else Fin(i)
        if cond is None:
            cond = (AllOf(()) if i % 2 == 0 else AnyOf(())) if colored else atom
        else:
            cond = disjunction((atom, cond)) if i % 2 == 0 else conjunction((atom, cond))
    return cond if cond is not None else AllOf(())


def holds(c: Condition, inf: int) -> bool:
    """Whether a run whose marks seen infinitely often are the bits of ``inf`` accepts.

    Parameters
    ----------
    c : Condition
    inf : int
        Bit ``i`` set iff mark ``i`` is seen infinitely often.

    Returns
    -------
    bool
    """
    if isinstance(c, Inf):
        return bool(inf >> c.mark & 1)
    if isinstance(c, Fin):
        return not inf >> c.mark & 1
    if isinstance(c, AllOf):
        return all(holds(p, inf) for p in c.parts)
    return any(holds(p, inf) for p in c.parts)


def marks_of(c: Condition) -> frozenset[int]:
    """The marks ``c`` mentions.

    Parameters
    ----------
    c : Condition

    Returns
    -------
    frozenset of int
    """
    if isinstance(c, (Inf, Fin)):
        return frozenset({c.mark})
    return frozenset().union(*(marks_of(p) for p in c.parts))


def fin_marks(c: Condition) -> frozenset[int]:
    """The marks ``c`` mentions under ``Fin``.

    Parameters
    ----------
    c : Condition

    Returns
    -------
    frozenset of int
    """
    if isinstance(c, Fin):
        return frozenset({c.mark})
    if isinstance(c, Inf):
        return frozenset()
    return frozenset().union(*(fin_marks(p) for p in c.parts))


def rename(c: Condition, mapping) -> Condition:
    """``c`` with mark ``i`` replaced by ``mapping[i]``.

    Parameters
    ----------
    c : Condition
    mapping : mapping or sequence of int

    Returns
    -------
    Condition
    """
    if isinstance(c, Inf):
        return Inf(mapping[c.mark])
    if isinstance(c, Fin):
        return Fin(mapping[c.mark])
    return type(c)(tuple(rename(p, mapping) for p in c.parts))


def fix_marks(c: Condition, seen: int, always: int) -> Condition:
    """``c`` on runs that can only see marks of ``seen`` and see those of ``always`` on
    every edge: ``Inf`` of an unseen mark is false and ``Fin`` true, the other way round
    for a mark on every edge; constants folded.

    Parameters
    ----------
    c : Condition
    seen, always : int
        Bit sets of marks.

    Returns
    -------
    Condition
    """
    if isinstance(c, (Inf, Fin)):
        if not seen >> c.mark & 1:
            return AnyOf(()) if isinstance(c, Inf) else AllOf(())
        if always >> c.mark & 1:
            return AllOf(()) if isinstance(c, Inf) else AnyOf(())
        return c
    parts = [fix_marks(p, seen, always) for p in c.parts]
    return conjunction(parts) if isinstance(c, AllOf) else disjunction(parts)


def to_text(c: Condition) -> str:
    """The HOA ``Acceptance:`` condition (after the count): ``Inf(0) & (Fin(1) | Inf(2))``.

    Parameters
    ----------
    c : Condition

    Returns
    -------
    str
    """
    if isinstance(c, Inf):
        return f"Inf({c.mark})"
    if isinstance(c, Fin):
        return f"Fin({c.mark})"
    if not c.parts:
        return "t" if isinstance(c, AllOf) else "f"
    sep = " & " if isinstance(c, AllOf) else " | "
    return sep.join(to_text(p) if isinstance(p, (Inf, Fin)) else f"({to_text(p)})" for p in c.parts)


def dual(c: Condition) -> Condition:
    """The complement: ``Inf`` and ``Fin`` swapped, conjunction and disjunction swapped (a
    run satisfies ``dual(c)`` iff it does not satisfy ``c``).

    Parameters
    ----------
    c : Condition

    Returns
    -------
    Condition
    """
    if isinstance(c, Inf):
        return Fin(c.mark)
    if isinstance(c, Fin):
        return Inf(c.mark)
    parts = [dual(p) for p in c.parts]
    return disjunction(parts) if isinstance(c, AllOf) else conjunction(parts)


def dnf(c: Condition, limit: int | None = None) -> tuple[tuple[int, int], ...] | None:
    """``c`` as a disjunction of ``Fin(F) & Inf(I)`` terms: ``(fin_mask, inf_mask)`` pairs.

    A cycle satisfies ``c`` iff for some term it avoids every mark of ``fin_mask`` and
    meets every mark of ``inf_mask`` (what the emptiness check looks for). Terms implied by
    others are dropped; the count is exponential only in nested disjunctions (a conjunction
    of k Streett pairs has 2^k terms).

    Parameters
    ----------
    c : Condition
    limit : int, optional
        Give up (return None) when an intermediate list exceeds this many terms.

    Returns
    -------
    tuple of (int, int), or None
    """
    if isinstance(c, Inf):
        return ((0, 1 << c.mark),)
    if isinstance(c, Fin):
        return ((1 << c.mark, 0),)
    subs = [dnf(p, limit) for p in c.parts]
    if any(t is None for t in subs):
        return None
    if isinstance(c, AnyOf):
        terms = [t for sub in subs for t in sub]
    else:
        terms = [(0, 0)]
        for sub in subs:
            terms = [(f | g, i | j) for f, i in terms for g, j in sub if not (f | g) & (i | j)]
            # (Fin(m) & Inf(m) is unsatisfiable: dropped above)
            if limit is not None and len(terms) > limit:
                return None
    if limit is not None and len(terms) > limit:
        return None
    # a term whose constraints include another's is redundant
    terms = sorted(set(terms), key=lambda t: (bin(t[0]).count("1") + bin(t[1]).count("1"), t))
    kept: list[tuple[int, int]] = []
    for f, i in terms:
        if not any(f & g == g and i & j == j for g, j in kept):
            kept.append((f, i))
    return tuple(kept)


class ZielonkaTree:
    r"""The Zielonka tree of a condition over its marks, and the parity automaton of its leaves.

    A position is a leaf, named by its path from the root (child indices). Reading an
    edge with marks ``M`` from leaf ``ℓ``: let ``n`` be the deepest node on the path to
    ``ℓ`` whose label contains ``M``; the edge's priority is ``n``'s depth (plus one when
    the root rejects, so that accepting nodes get even priorities), and the next leaf is
    ``ℓ`` itself when ``n = ℓ``, else the leftmost leaf under the next sibling (cyclically)
    of the child of ``n`` towards ``ℓ``. Along a run the least priority seen infinitely
    often is even iff the set of marks seen infinitely often satisfies the condition
    (Zielonka 1998; Casares, Colcombet, Fijalkow 2021, Theorem "ZT-parity"): the deepest
    node visited infinitely often as ``n`` contains that set, and the round robin below it
    makes each of its children fail to contain it infinitely often.

    Parameters
    ----------
    condition : Condition
    marks : iterable of int, optional
        The marks the tree ranges over (default: those ``condition`` mentions; other
        marks on an edge are ignored, they cannot change acceptance).

    Attributes
    ----------
    root_accepts : bool
        Whether the set of all marks satisfies the condition.
    max_priority : int
        An upper bound on every priority (``|marks| + 1``): labels shrink strictly
        down the tree.
    """

    def __init__(self, condition: Condition, marks=None):
        self.condition = condition
        ms = sorted(marks_of(condition) if marks is None else set(marks))
        if len(ms) > 62:
            raise SpecError(f"an Emerson–Lei condition over {len(ms)} marks; at most 62 are supported")
        self._bit = {m: 1 << j for j, m in enumerate(ms)}
        self.full = (1 << len(ms)) - 1
        self._inner = rename(condition, {m: j for j, m in enumerate(ms)})
        self._accepts: dict[int, bool] = {}
        # the DNF of the condition (True) and of its complement (False), when small: the
        # children of a node are read off them; otherwise a search over subsets
        self._terms = {True: dnf(self._inner, 1 << 14), False: dnf(dual(self._inner), 1 << 14)}
        self.root_accepts = holds(self._inner, self.full)
        self.max_priority = len(ms) + 1
        self._children: dict[int, tuple[int, ...]] = {}
        self._steps: dict = {}  # (leaf, marks) -> (leaf, priority): games repeat steps

    def accepts(self, label: int) -> bool:
        """Whether the set ``label`` (bits over the tree's marks) satisfies the condition.

        Parameters
        ----------
        label : int

        Returns
        -------
        bool
        """
        got = self._accepts.get(label)
        if got is None:
            got = self._accepts[label] = holds(self._inner, label)
        return got

    def children(self, label: int) -> tuple[int, ...]:
        """The labels of the children of the node labelled ``label``.

        Parameters
        ----------
        label : int

        Returns
        -------
        tuple of int
            The maximal proper subsets with the other acceptance, largest first.
        """
        got = self._children.get(label)
        if got is not None:
            return got
        want = not self.accepts(label)
        terms = self._terms[want]
        if terms is not None:
            # a set satisfies a term Fin(F) & Inf(I) iff it misses F and contains I, so the
            # largest subsets of the label with acceptance `want` are the label minus F
            # over the terms it can satisfy, the maximal ones among those
            cands = {label & ~f for f, i in terms if i & label & ~f == i}
            cands.discard(label)
            found = [t for t in cands if not any(t != u and t & u == t for u in cands)]
            got = self._children[label] = tuple(sorted(found, reverse=True))
            return got
        found: list[int] = []
        # downward breadth-first over subsets with label's acceptance: the first subsets
        # of the other kind met on each branch are the candidates, maximal unless a
        # larger one found earlier contains them
        level = {label}
        seen = {label}
        while level:
            nxt = set()
            for s in sorted(level, reverse=True):
                bits = s
                while bits:
                    b = bits & -bits
                    bits ^= b
                    t = s & ~b
                    if t in seen:
                        continue
                    seen.add(t)
                    if self.accepts(t) == want:
                        if not any(t & f == t for f in found):
                            found.append(t)
                    else:
                        nxt.add(t)
            # below a child found already, every subset is smaller than it: not maximal
            level = {t for t in nxt if not any(t & f == t for f in found)}
        got = self._children[label] = tuple(sorted(found, reverse=True))
        return got

    def mask(self, marks) -> int:
        """The bits of ``marks`` over the tree's marks (others dropped).

        Parameters
        ----------
        marks : iterable of int

        Returns
        -------
        int
        """
        bit = self._bit
        out = 0
        for m in marks:
            out |= bit.get(m, 0)
        return out

    def leftmost(self, path: tuple[int, ...], label: int) -> tuple[int, ...]:
        """The leftmost leaf below the node at ``path`` (labelled ``label``).

        Parameters
        ----------
        path : tuple of int
        label : int

        Returns
        -------
        tuple of int
        """
        path = list(path)
        while True:
            ch = self.children(label)
            if not ch:
                return tuple(path)
            path.append(0)
            label = ch[0]

    def initial(self) -> tuple[int, ...]:
        """The leftmost leaf of the tree (where a run starts).

        Returns
        -------
        tuple of int
        """
        return self.leftmost((), self.full)

    def step(self, leaf: tuple[int, ...], marks: int) -> tuple[tuple[int, ...], int]:
        """Read an edge with marks ``marks`` (bits, see :meth:`mask`) from ``leaf``.

        Parameters
        ----------
        leaf : tuple of int
        marks : int

        Returns
        -------
        tuple of (tuple of int, int)
            The next leaf and the edge's priority (min-even).
        """
        key = (leaf, marks)
        got = self._steps.get(key)
        if got is None:
            got = self._steps[key] = self._step(leaf, marks)
        return got

    def _step(self, leaf, marks):
        labels = [self.full]
        for c in leaf:
            labels.append(self.children(labels[-1])[c])
        depth = max(d for d, lab in enumerate(labels) if marks & lab == marks)
        priority = depth + (0 if self.root_accepts else 1)
        if depth == len(leaf):
            return leaf, priority
        siblings = self.children(labels[depth])
        nxt = (leaf[depth] + 1) % len(siblings)
        return self.leftmost(leaf[:depth] + (nxt,), siblings[nxt]), priority


class ZielonkaParity(AbstractAutomaton):
    """A deterministic Emerson–Lei automaton as a min-even parity one, built lazily.

    States are pairs (state of ``aut``, leaf of the Zielonka tree of its condition),
    numbered as first reached; an edge of ``aut`` with marks ``M`` becomes the edge to
    ``(target, next leaf)`` with the tree's priority (:meth:`ZielonkaTree.step`). Same
    language; the leaves are the memory the condition needs (``k!`` for ``k`` Streett
    pairs in the worst case), and only the pairs a consumer reaches are built.

    Parameters
    ----------
    aut : AbstractAutomaton
        Deterministic, ``EMERSON_LEI`` acceptance.

    Attributes
    ----------
    base : AbstractAutomaton
        ``aut``.
    tree : ZielonkaTree
    """

    def __init__(self, aut: AbstractAutomaton):
        if aut.acceptance.kind is not AcceptanceKind.EMERSON_LEI:
            raise SpecError(f"ZielonkaParity needs an Emerson–Lei automaton, got {aut.acceptance.kind.value}")
        if len(aut.initial) != 1:
            raise SpecError(f"ZielonkaParity needs one initial state, got {len(aut.initial)}")
        self.base = aut
        self.tree = ZielonkaTree(aut.acceptance.condition)
        self.aps = aut.aps
        self.acceptance = Acceptance(AcceptanceKind.PARITY_MIN_EVEN, self.tree.max_priority + 1)
        self.is_deterministic = aut.is_deterministic
        self._number = _Numbering()
        self.initial = (self._number((aut.initial[0], self.tree.initial())),)
        self._cache: dict = {}

    @property
    def num_states(self) -> int:
        """The number of states reached so far."""
        return len(self._number.order)

    def state_label(self, state: int) -> str:
        """``q`` and the leaf (path from the root of the Zielonka tree).

        Parameters
        ----------
        state : int

        Returns
        -------
        str
        """
        q, leaf = self._number.order[state]
        return f"{q} @ leaf {'.'.join(map(str, leaf)) or 'root'}"

    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        """The edges of ``aut`` from the state's ``q`` on ``letter``, with the tree's step.

        Parameters
        ----------
        state : int
        letter : frozenset of str

        Returns
        -------
        tuple of Edge
            One priority per edge.
        """
        key = (state, letter)
        got = self._cache.get(key)
        if got is None:
            q, leaf = self._number.order[state]
            out = []
            for e in self.base.successors(q, letter):
                leaf2, pr = self.tree.step(leaf, self.tree.mask(e.marks))
                out.append(Edge(self._number((e.target, leaf2)), frozenset({pr})))
            got = self._cache[key] = tuple(out)
        return got
