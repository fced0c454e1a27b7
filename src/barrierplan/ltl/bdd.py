r"""Reduced ordered binary decision diagrams (ROBDDs) for the automata's edge labels.

An edge label is a Boolean function of the atomic propositions (the set of letters taking the
edge). Labels are built while the tableau unfolds a state (conjunction of literals, union of
alternatives, the difference that drops a dominated alternative), evaluated on one letter by
``successors``, and printed as an irredundant sum of products (Minato–Morreale ISOP). None of
this enumerates the 2^|AP| letters.

Why a small ROBDD of our own rather than ``dd``/CUDD: the labels have a few dozen variables
and a few dozen nodes at most, and the hot operations are hashing a label (it is part of the
tableau's cache keys), evaluating it on one letter and the ISOP; here a label is a plain
``int`` (hashable, comparable, picklable), evaluation is a loop over at most |AP| nodes, and
there is no compiled dependency. ``benchmarks/bench_spec.py`` measures the translator with it.

One process-wide manager (:data:`MANAGER`) holds every node, so labels of different automata
(a product, a simulation, a determinization) combine directly. Variables are proposition
names, ordered by first use. Nodes: ``0`` is false, ``1`` is true; node ``u ≥ 2`` is
``(var, low, high)`` with ``low ≠ high`` and both children below ``var`` in the order.
"""

from __future__ import annotations

__all__ = ["FALSE", "TRUE", "Manager", "MANAGER"]

FALSE = 0
TRUE = 1

# Operation caches are dropped beyond this many entries (the node table is kept: labels in use
# must stay valid); a cache miss only costs recomputation.
_CACHE_LIMIT = 1 << 20


class Manager:
    """A table of ROBDD nodes over proposition names, with memoized operations.

    Attributes
    ----------
    names : list of str
        Variable ``i`` is the proposition ``names[i]`` (order of first use = BDD order).
    """

    def __init__(self):
        self.names: list[str] = []
        self._index: dict[str, int] = {}
        # node u: _var[u], _lo[u], _hi[u]; terminals carry a variable past every real one
        self._var: list[int] = [1 << 30, 1 << 30]
        self._lo: list[int] = [0, 1]
        self._hi: list[int] = [0, 1]
        self._unique: dict[tuple[int, int, int], int] = {}
        self._and: dict[tuple[int, int], int] = {}
        self._not: dict[int, int] = {}
        self._isop: dict[tuple[int, int], tuple] = {}

    def clear_caches(self) -> None:
        """Forget the memoized operations (the nodes stay valid), e.g. before a cold timing.

        Returns
        -------
        None
        """
        self._and.clear()
        self._not.clear()
        self._isop.clear()

    # -- construction ----------------------------------------------------------------
    def _node(self, v: int, lo: int, hi: int) -> int:
        if lo == hi:
            return lo
        key = (v, lo, hi)
        u = self._unique.get(key)
        if u is None:
            u = len(self._var)
            self._var.append(v)
            self._lo.append(lo)
            self._hi.append(hi)
            self._unique[key] = u
        return u

    def variable(self, name: str) -> int:
        """Return the index of proposition ``name`` (registered on first use).

        Parameters
        ----------
        name : str

        Returns
        -------
        int
            The variable's position in the BDD order.
        """
        i = self._index.get(name)
        if i is None:
            i = self._index[name] = len(self.names)
            self.names.append(name)
        return i

    def literal(self, name: str, positive: bool = True) -> int:
        """Return the label ``name`` (or ``!name`` when ``positive`` is false).

        Parameters
        ----------
        name : str
        positive : bool

        Returns
        -------
        int
            A BDD node.
        """
        v = self.variable(name)
        return self._node(v, FALSE, TRUE) if positive else self._node(v, TRUE, FALSE)

    # -- Boolean operations ------------------------------------------------------------
    def neg(self, u: int) -> int:
        """Return the complement of ``u``.

        Parameters
        ----------
        u : int

        Returns
        -------
        int
        """
        if u < 2:
            return 1 - u
        got = self._not.get(u)
        if got is None:
            got = self._node(self._var[u], self.neg(self._lo[u]), self.neg(self._hi[u]))
            self._not[u] = got
            self._not[got] = u
        return got

    def conj(self, u: int, w: int) -> int:
        """Return ``u ∧ w``.

        Parameters
        ----------
        u, w : int

        Returns
        -------
        int
        """
        if u == FALSE or w == FALSE:
            return FALSE
        if u == TRUE or u == w:
            return w
        if w == TRUE:
            return u
        if u > w:
            u, w = w, u
        key = (u, w)
        got = self._and.get(key)
        if got is not None:
            return got
        vu, vw = self._var[u], self._var[w]
        v = min(vu, vw)
        u0, u1 = (self._lo[u], self._hi[u]) if vu == v else (u, u)
        w0, w1 = (self._lo[w], self._hi[w]) if vw == v else (w, w)
        got = self._node(v, self.conj(u0, w0), self.conj(u1, w1))
        if len(self._and) > _CACHE_LIMIT:
            self._and.clear()
        self._and[key] = got
        return got

    def disj(self, u: int, w: int) -> int:
        """Return ``u ∨ w``.

        Parameters
        ----------
        u, w : int

        Returns
        -------
        int
        """
        if u == TRUE or w == TRUE:
            return TRUE
        if u == FALSE:
            return w
        if w == FALSE or u == w:
            return u
        return self.neg(self.conj(self.neg(u), self.neg(w)))

    def diff(self, u: int, w: int) -> int:
        """Return ``u ∧ ¬w``.

        Parameters
        ----------
        u, w : int

        Returns
        -------
        int
        """
        if w == FALSE:
            return u
        return self.conj(u, self.neg(w))

    def implies(self, u: int, w: int) -> bool:
        """Whether every letter of ``u`` is a letter of ``w``.

        Parameters
        ----------
        u, w : int

        Returns
        -------
        bool
        """
        return u == FALSE or w == TRUE or u == w or self.diff(u, w) == FALSE

    def union(self, labels) -> int:
        """Return the disjunction of ``labels`` (an iterable of nodes).

        Parameters
        ----------
        labels : iterable of int

        Returns
        -------
        int
        """
        out = FALSE
        for u in labels:
            out = self.disj(out, u)
            if out == TRUE:
                break
        return out

    def cube(self, literals) -> int:
        """Return the conjunction of ``literals``, pairs ``(name, positive)``.

        Parameters
        ----------
        literals : iterable of (str, bool)

        Returns
        -------
        int
        """
        out = TRUE
        for name, positive in literals:
            out = self.conj(out, self.literal(name, positive))
        return out

    # -- queries -----------------------------------------------------------------------
    def evaluate(self, u: int, letter) -> bool:
        """Whether ``letter`` (a set of true proposition names) satisfies ``u``.

        Parameters
        ----------
        u : int
        letter : set or frozenset of str

        Returns
        -------
        bool
        """
        var, lo, hi, names = self._var, self._lo, self._hi, self.names
        while u > 1:
            u = hi[u] if names[var[u]] in letter else lo[u]
        return u == TRUE

    def truth_tables(self, aps):
        """A function mapping a label to its bit set over the 2^len(aps) letters: bit ``m``
        is letter ``m`` (bit ``i`` of ``m`` set iff ``aps[i]`` is true), as in
        :func:`~barrierplan.ltl.automata.all_letters`.

        Letters become machine words: a conjunction is ``&``, an inclusion one ``&`` and a
        comparison, which is what a refinement over many label pairs needs (simulation).
        The function memoizes the nodes it has seen.

        Parameters
        ----------
        aps : sequence of str
            The propositions the labels may depend on (each bit of a letter's index is one).

        Returns
        -------
        callable
            ``table(u) -> int`` (non-negative, below ``2 ** (2 ** len(aps))``); a label
            depending on another proposition raises ``ValueError``.
        """
        n = 1 << len(aps)
        full = (1 << n) - 1
        memo = {FALSE: 0, TRUE: full}
        masks: dict[int, tuple[int, int]] = {}
        for j, a in enumerate(aps):
            # letters whose bit j is set: runs of 2^j ones every 2^(j+1) positions
            block = ((1 << (1 << j)) - 1) << (1 << j)
            m = 0
            for start in range(0, n, 1 << (j + 1)):
                m |= block << start
            v = self._index.get(a)
            if v is not None:
                masks[v] = (m, full & ~m)
        var, lo, hi = self._var, self._lo, self._hi

        def rec(x: int) -> int:
            got = memo.get(x)
            if got is not None:
                return got
            mh = masks.get(var[x])
            if mh is None:
                raise ValueError(f"label depends on {self.names[var[x]]!r}, not in {tuple(aps)}")
            got = memo[x] = (rec(hi[x]) & mh[0]) | (rec(lo[x]) & mh[1])
            return got

        return rec

    def support(self, u: int) -> frozenset[str]:
        """The proposition names ``u`` depends on.

        Parameters
        ----------
        u : int

        Returns
        -------
        frozenset of str
        """
        seen: set[int] = set()
        todo = [u]
        found: set[str] = set()
        while todo:
            x = todo.pop()
            if x < 2 or x in seen:
                continue
            seen.add(x)
            found.add(self.names[self._var[x]])
            todo.append(self._lo[x])
            todo.append(self._hi[x])
        return frozenset(found)

    def isop(self, u: int) -> tuple[tuple[tuple[str, bool], ...], ...]:
        """An irredundant sum of products for ``u`` (Minato–Morreale).

        Parameters
        ----------
        u : int

        Returns
        -------
        tuple of cubes
            Each cube is a tuple of ``(name, positive)`` literals in BDD order; the empty cube
            is ``true``; no cube for ``false``.
        """
        cubes, _ = self._isop_rec(u, u)
        return tuple(
            tuple((self.names[v], pos) for v, pos in sorted(c)) for c in cubes
        )

    def _isop_rec(self, lower: int, upper: int):
        """ISOP of the interval [lower, upper]: (cubes as tuples of (var, bool), their union)."""
        if lower == FALSE:
            return (), FALSE
        if upper == TRUE:
            return ((),), TRUE
        key = (lower, upper)
        got = self._isop.get(key)
        if got is not None:
            return got
        v = min(self._var[lower], self._var[upper])
        l0, l1 = self._cofactors(lower, v)
        u0, u1 = self._cofactors(upper, v)
        c0, r0 = self._isop_rec(self.diff(l0, u1), u0)
        c1, r1 = self._isop_rec(self.diff(l1, u0), u1)
        rest = self.disj(self.diff(l0, r0), self.diff(l1, r1))
        cs, rs = self._isop_rec(rest, self.conj(u0, u1))
        cover = self.disj(self._node(v, r0, r1), rs)
        cubes = (
            tuple(c + ((v, False),) for c in c0) + tuple(c + ((v, True),) for c in c1) + cs
        )
        if len(self._isop) > _CACHE_LIMIT:
            self._isop.clear()
        self._isop[key] = (cubes, cover)
        return cubes, cover

    def _cofactors(self, u: int, v: int) -> tuple[int, int]:
        if self._var[u] == v:
            return self._lo[u], self._hi[u]
        return u, u

    def to_text(self, u: int, and_sep: str = " & ", or_sep: str = " | ", names=None) -> str:
        """``u`` as a sum of products over proposition names (``true``/``false`` constants).

        Parameters
        ----------
        u : int
        and_sep, or_sep : str
            Separators between literals and between cubes.
        names : dict of str to str, optional
            How to print each proposition (default: its name), e.g. its HOA index.

        Returns
        -------
        str
        """
        if u == TRUE:
            return "true"
        if u == FALSE:
            return "false"
        texts = []
        for c in self.isop(u):
            lits = [("" if pos else "!") + (names[a] if names else a) for a, pos in c]
            texts.append(and_sep.join(lits))
        if len(texts) == 1:
            return texts[0]
        return or_sep.join(f"({t})" if len(t.split(and_sep)) > 1 else t for t in texts)


#: The process-wide manager every label lives in.
MANAGER = Manager()
