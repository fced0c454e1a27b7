r"""LTL\X → transition-based generalized Büchi automaton (TGBA), with symbolic edge labels.

The construction is the on-the-fly tableau of Gerth–Peled–Vardi–Wolper with transition-based
acceptance as in Couvreur's and LTL2BA's translators:

- a state is a set of formulas in negation normal form (read as their conjunction);
- on a letter, every formula unfolds one step (``φ U ψ ≡ ψ ∨ (φ ∧ X(φ U ψ))``,
  ``φ R ψ ≡ ψ ∧ (φ ∨ X(φ R ψ))``, ``F``, ``G``, ``W``, ``M`` likewise), giving alternatives
  ``(next obligations, postponed eventualities)``;
- there is one acceptance set per eventuality (``U``, ``F``, ``M`` subformula); an edge is in
  set *i* unless it postponed eventuality *i* (Couvreur's "promises").

Reductions, all language-preserving: the formula is simplified first
(:func:`~barrierplan.ltl.simplify.simplify`); alternatives dominated by another one (fewer
obligations and fewer postponements) are dropped; a next state drops every formula implied by
another member (``G F t`` implies ``F t``, which is what makes ``G !o & GF t1 & ... & GF tk``
a one-state deterministic automaton) and is discarded if two members contradict each other;
parallel edges to the same state merge their marks; an edge to a state ``T2`` is dropped when
another edge on the same letter reaches ``T1 ⊆ T2`` with at least the same marks.

Edges are built symbolically: every alternative carries a label, a BDD over the propositions
(:mod:`~barrierplan.ltl.bdd`) — a literal for ``p``/``!p``, conjunctions through products,
and a dominated alternative loses the letters of the alternatives dominating it — so a state's
edges (``symbolic_edges``) cost what its formulas cost, not 2^|AP| letters; on every letter
the result is exactly the letter-by-letter construction's. States are discovered lazily, when
a state's edges are asked for; ``successors`` evaluates the labels on one letter, so a product
with a transition system reads only the label sets that system can show.
"""

from __future__ import annotations

from barrierplan.errors import SpecError

from .automata import AbstractAutomaton, Acceptance, AcceptanceKind, Edge, SymbolicEdge, edges_on
from .bdd import FALSE as BFALSE
from .bdd import MANAGER
from .bdd import TRUE as BTRUE
from .simplify import implies, simplify
from .syntax import (
    FALSE,
    TRUE,
    And,
    FalseConst,
    Finally,
    Formula,
    Globally,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    TrueConst,
    Until,
    WeakUntil,
    nnf,
    subformulas,
    to_string,
)

__all__ = ["translate", "TableauAutomaton"]


# An alternative of the one-step unfolding is ``(label, next, postponed)``: ``label`` a BDD (the
# letters it applies to), ``next`` a bit mask over the tableau's closure (the obligations of the
# next state) and ``postponed`` a sorted tuple of ``(eventuality index, BDD)``: the letters of
# ``label`` on which that eventuality is postponed (a Couvreur promise). Promises are symbolic
# so that alternatives differing only in them merge: ``GF t1 & ... & GF tk`` unfolds into one
# alternative, not 2^k.


def _restrict(post, lab):
    """``post`` restricted to the letters of ``lab`` (empty entries dropped)."""
    conj = MANAGER.conj
    out = []
    for i, b in post:
        b = conj(b, lab)
        if b != BFALSE:
            out.append((i, b))
    return tuple(out)


def _merge_post(la, pa, lb, pb):
    """Promises of two alternatives with the same next state, merged into one.

    On a letter both apply to, an eventuality is postponed only if both postpone it (the
    parallel edges unite their marks); elsewhere it is as in the one that applies.
    """
    mgr = MANAGER
    da, db = dict(pa), dict(pb)
    out = []
    for i in sorted(da.keys() | db.keys()):
        a = da.get(i, BFALSE)
        b = db.get(i, BFALSE)
        x = mgr.disj(mgr.conj(a, b), mgr.disj(mgr.diff(a, lb), mgr.diff(b, la)))
        if x != BFALSE:
            out.append((i, x))
    return tuple(out)


def _included(pa, pb) -> int:
    """The letters on which every eventuality postponed by ``pa`` is postponed by ``pb``."""
    mgr = MANAGER
    db = dict(pb)
    out = BTRUE
    for i, a in pa:
        out = mgr.diff(out, mgr.diff(a, db.get(i, BFALSE)))
        if out == BFALSE:
            break
    return out


def _merge_by_next(alts) -> dict:
    """``{next: (label, postponed)}``: alternatives with one next state merged."""
    mgr = MANAGER
    merged: dict = {}
    for lab, n, post in alts:
        if lab == BFALSE:
            continue
        old = merged.get(n)
        if old is None:
            merged[n] = (lab, post)
        else:
            ol, op = old
            merged[n] = (mgr.disj(ol, lab), _merge_post(ol, op, lab, post))
    return merged


def _minimal(merged: dict) -> list:
    """Drop, letter by letter, the entries of ``{mask: (label, postponed)}`` dominated by
    another one: a strict subset of its obligations, applying on the letter, with no
    postponed eventuality that it does not postpone too. Dominance is a strict partial
    order (subset masks), so on each letter the minimal entries survive, as in the
    letter-by-letter antichain. Returns ``[(label, mask, postponed)]``."""
    mgr = MANAGER
    items = sorted(merged.items(), key=lambda kv: kv[0].bit_count())
    kept: list = []
    for i, (n, (lab, post)) in enumerate(items):
        over = BFALSE
        for n2, (lab2, post2) in items[:i]:
            if n2 != n and not (n2 & ~n):
                over = mgr.disj(over, mgr.conj(lab2, _included(post2, post)))
        if over != BFALSE:
            lab = mgr.diff(lab, over)
            if lab == BFALSE:
                continue
            post = _restrict(post, lab)
        kept.append((lab, n, post))
    return kept


def _antichain(alts):
    """The alternatives with one next state merged and the dominated letters dropped."""
    if len(alts) <= 1:
        return tuple(a for a in alts if a[0] != BFALSE)
    return tuple(_minimal(_merge_by_next(alts)))


_NOTHING = ((BTRUE, 0, ()),)


def _product(xs, ys, reduce):
    """The alternatives of a conjunction: pairwise unions on the letters both apply to.

    ``reduce`` maps a next-state mask to its reduced form (members implied by others
    dropped) or None (contradictory); reducing here, not only at the end, lets alternatives
    that differ in a redundant member merge early (``GF t`` makes a postponed ``F t``
    redundant), which keeps conjunctions of many such parts linear instead of exponential.
    """
    if not xs or not ys:
        return ()
    if xs == _NOTHING:
        return ys
    if ys == _NOTHING:
        return xs
    mgr = MANAGER
    out = []
    for l1, n1, p1 in xs:
        for l2, n2, p2 in ys:
            lab = mgr.conj(l1, l2)
            if lab == BFALSE:
                continue
            if not p1 or not p2:
                post = _restrict(p1 or p2, lab) if (p1 or p2) else ()
            else:
                d = dict(p1)
                for i, b in p2:
                    d[i] = mgr.disj(d.get(i, BFALSE), b)
                post = _restrict(tuple(sorted(d.items())), lab)
            n = reduce(n1 | n2)
            if n is not None:
                out.append((lab, n, post))
    return _antichain(out)


def _postpone(post, i: int, lab: int):
    """``post`` with eventuality ``i`` also postponed on the letters of ``lab``."""
    d = dict(post)
    d[i] = MANAGER.disj(d.get(i, BFALSE), lab)
    return tuple(sorted(d.items()))


def _bits(x: int):
    while x:
        b = x & -x
        yield b.bit_length() - 1
        x ^= b


class TableauAutomaton(AbstractAutomaton):
    """The TGBA of an LTL\\X formula (see the module docstring); states are explored lazily.

    Attributes
    ----------
    formula : Formula
        The formula as given.
    simplified : Formula
        The simplified negation normal form actually translated.
    eventualities : tuple of Formula
        Acceptance set *i* belongs to ``eventualities[i]``.

    Parameters
    ----------
    formula : Formula
        The LTL\\X formula to translate.
    aps : iterable of str, optional
        The alphabet's propositions (a superset of the formula's); default the formula's.
    """

    def __init__(self, formula: Formula, aps=None):
        if not isinstance(formula, Formula):
            raise TypeError(f"translate() expects a Formula, got {type(formula).__name__}")
        self.formula = formula
        self.simplified = simplify(formula)
        names = set(formula.props) if aps is None else set(aps)
        if not self.simplified.props <= names:
            missing = sorted(self.simplified.props - names)
            raise SpecError(f"propositions {missing} are used by the formula but not in aps")
        self.aps = tuple(sorted(names))
        self._bit = {a: 1 << i for i, a in enumerate(self.aps)}
        subs = list(subformulas(self.simplified))
        ev = [g for g in subs if isinstance(g, (Until, Finally, StrongRelease))]
        self.eventualities = tuple(ev)
        self._ev_index = {g: i for i, g in enumerate(ev)}
        self.acceptance = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, len(ev))
        # the closure: every obligation a next state can hold is one of these
        closure = [
            g
            for g in subs
            if isinstance(g, (Until, Finally, StrongRelease, Release, Globally, WeakUntil))
        ]
        self._closure = tuple(closure)
        self._cbit = {g: 1 << i for i, g in enumerate(closure)}
        self._neg: dict[Formula, Formula] = {}
        self._expand_cache: dict = {}
        self._succ_cache: dict = {}
        self._sym_cache: dict = {}
        self._post_cache: dict = {}
        self._reduce_cache: dict = {}
        self._imp: list[int | None] = [None] * len(closure)
        self._impby: list[int | None] = [None] * len(closure)
        self._contra: list[int | None] = [None] * len(closure)
        self._order = sorted(range(len(closure)), key=lambda i: self._order_key(closure[i]))
        self._states: list[frozenset] = []
        self._state_keys: list = []
        self._index: dict = {}
        f = self.simplified
        init = frozenset(f.operands) if isinstance(f, And) else frozenset((f,))
        init -= {TRUE}  # `true` is the empty obligation set (one state, not two)
        if all(g in self._cbit for g in init):
            n = self._reduce(sum(self._cbit[g] for g in init))
            key = ("false",) if n is None else n
        else:
            key = ("init", init)
        self.initial = (self._state_id(key),)
        self.is_deterministic = False  # not known without exploring; see `explore`

    # -- states ----------------------------------------------------------------
    @property
    def num_states_discovered(self) -> int:
        """The number of states discovered so far."""
        return len(self._states)

    def state_formulas(self, state: int) -> frozenset:
        """The obligations (a set of NNF formulas, read as a conjunction) of ``state``.

        Parameters
        ----------
        state : int

        Returns
        -------
        frozenset of Formula
        """
        return self._states[state]

    def _state_id(self, key) -> int:
        i = self._index.get(key)
        if i is None:
            i = len(self._states)
            self._index[key] = i
            self._state_keys.append(key)
            if isinstance(key, int):
                self._states.append(frozenset(self._closure[b] for b in _bits(key)))
            elif key[0] == "false":
                self._states.append(frozenset((FALSE,)))
            else:
                self._states.append(key[1])
        return i

    def _negation(self, f: Formula) -> Formula:
        g = self._neg.get(f)
        if g is None:
            g = simplify(nnf(f, negated=True))
            self._neg[f] = g
        return g

    @staticmethod
    def _order_key(g: Formula):
        """Larger formulas first, so that a subsumed smaller member is the one dropped."""
        text = to_string(g)
        return (-len(text), text)

    def _implied(self, i: int) -> int:
        """Closure members h ≠ closure[i] with closure[i] ⇒ h (syntactically), as a mask."""
        got = self._imp[i]
        if got is None:
            g = self._closure[i]
            got = 0
            for j, h in enumerate(self._closure):
                # pairs without a common proposition are skipped: a missed implication only
                # costs a reduction, never correctness
                if j != i and g.props & h.props and implies(g, h):
                    got |= 1 << j
            self._imp[i] = got
        return got

    def _implied_by(self, j: int) -> int:
        got = self._impby[j]
        if got is None:
            got = 0
            for i in range(len(self._closure)):
                if self._implied(i) >> j & 1:
                    got |= 1 << i
            self._impby[j] = got
        return got

    def _contradicted(self, i: int) -> int:
        """Closure members h with closure[i] ⇒ ¬h (syntactically), as a mask."""
        got = self._contra[i]
        if got is None:
            g = self._closure[i]
            got = 0
            for j, h in enumerate(self._closure):
                if g.props & h.props and implies(g, self._negation(h)):
                    got |= 1 << j
            self._contra[i] = got
        return got

    def _reduce(self, n: int):
        """Drop members implied by others; None if two members contradict each other."""
        got = self._reduce_cache.get(n, 0)
        if got != 0 or n == 0:
            return got
        key = n
        implied = 0
        contra = 0
        imp, con = self._imp, self._contra
        rest = n
        while rest:
            b = rest & -rest
            rest ^= b
            i = b.bit_length() - 1
            x = imp[i]
            implied |= self._implied(i) if x is None else x
            y = con[i]
            contra |= self._contradicted(i) if y is None else y
        if contra & n:
            result = None
        else:
            candidates = implied & n
            if candidates:
                for i in self._order:
                    if candidates >> i & 1 and self._implied_by(i) & n & ~(1 << i):
                        n &= ~(1 << i)
            result = n
        self._reduce_cache[key] = result
        return result

    # -- one-step unfolding ----------------------------------------------------
    def _expand(self, f: Formula):
        """The alternatives ``(label, next, promises)`` of ``f`` for one step (symbolic)."""
        got = self._expand_cache.get(f)
        if got is not None:
            return got
        mgr = MANAGER
        match f:
            case TrueConst():
                r = _NOTHING
            case FalseConst():
                r = ()
            case Prop(name):
                r = ((mgr.literal(name), 0, ()),)
            case Not(Prop(name)):
                r = ((mgr.literal(name, False), 0, ()),)
            case And(ops):
                r = _NOTHING
                for o in ops:
                    r = _product(r, self._expand(o), self._reduce)
                    if not r:
                        break
            case Or(ops):
                r = _antichain([alt for o in ops for alt in self._expand(o)])
            case Until(a, b):
                i, me = self._ev_index[f], self._cbit[f]
                r = _antichain(
                    list(self._expand(b))
                    + [(lab, n | me, _postpone(p, i, lab)) for lab, n, p in self._expand(a)]
                )
            case Finally(b):
                i = self._ev_index[f]
                r = _antichain(list(self._expand(b)) + [(BTRUE, self._cbit[f], ((i, BTRUE),))])
            case StrongRelease(a, b):
                # a M b ≡ b ∧ (a ∨ X(a M b)), least fixpoint: postponing is a promise
                i = self._ev_index[f]
                stay = list(self._expand(a)) + [(BTRUE, self._cbit[f], ((i, BTRUE),))]
                r = _product(self._expand(b), _antichain(stay), self._reduce)
            case Release(a, b):
                stay = list(self._expand(a)) + [(BTRUE, self._cbit[f], ())]
                r = _product(self._expand(b), _antichain(stay), self._reduce)
            case Globally(b):
                r = _product(self._expand(b), ((BTRUE, self._cbit[f], ()),), self._reduce)
            case WeakUntil(a, b):
                me = self._cbit[f]
                r = _antichain(
                    list(self._expand(b)) + [(lab, n | me, post) for lab, n, post in self._expand(a)]
                )
            case _:
                raise TypeError(f"not a formula in negation normal form: {f!r}")
        r = tuple(r)
        self._expand_cache[f] = r
        return r

    def symbolic_edges(self, state: int) -> tuple[SymbolicEdge, ...]:
        """The edges leaving ``state`` with their labels, computed once without letters.

        Parameters
        ----------
        state : int

        Returns
        -------
        tuple of SymbolicEdge
            Labels and marks are BDDs of :data:`barrierplan.ltl.bdd.MANAGER`; one edge per
            target (false labels left out).
        """
        got = self._sym_cache.get(state)
        if got is not None:
            return got
        if not 0 <= state < len(self._states):
            raise SpecError(f"state {state} does not exist (discovered: {len(self._states)})")
        alts = _NOTHING
        for f in self._states[state]:
            alts = _product(alts, self._expand(f), self._reduce)
            if not alts:
                break
        out = self._edges_of(alts)
        self._sym_cache[state] = out
        return out

    def _edges_of(self, alts) -> tuple[SymbolicEdge, ...]:
        """Turn the alternatives into labelled edges (reduce, merge, drop dominated).

        On every letter this is the letter-by-letter construction: alternatives whose next
        state reduces to the same target merge (their promises intersect), then a target
        ``t`` is dropped when another target ``t2 ⊊ t`` has at least its marks; the edge
        carries mark *i* on the letters where eventuality *i* is not postponed.
        """
        got = self._post_cache.get(alts)
        if got is not None:
            return got
        mgr = MANAGER
        reduced = []
        for lab, n, post in alts:
            t = self._reduce(n)
            if t is not None:
                reduced.append((lab, t, post))
        k = len(self.eventualities)
        out = []
        for lab, t, post in _minimal(_merge_by_next(reduced)):
            d = dict(post)
            marks = tuple(mgr.diff(lab, d.get(i, BFALSE)) for i in range(k))
            out.append(SymbolicEdge(lab, self._state_id(t), marks))
        out.sort(key=lambda e: (e.target, e.label))
        result = tuple(out)
        self._post_cache[alts] = result
        return result

    def letter_mask(self, letter) -> int:
        """The bit mask of ``letter`` over ``aps`` (names outside ``aps`` are ignored).

        Parameters
        ----------
        letter : iterable of str

        Returns
        -------
        int
            Bit ``i`` set iff ``aps[i]`` is in ``letter``.
        """
        m = 0
        bit = self._bit
        for a in letter:
            b = bit.get(a)
            if b is not None:
                m |= b
        return m

    def successors_mask(self, state: int, m: int) -> tuple[Edge, ...]:
        """``successors`` for a letter given as a bit mask over ``aps``.

        Parameters
        ----------
        state : int
        m : int
            Bit ``i`` set iff ``aps[i]`` holds.

        Returns
        -------
        tuple of Edge
        """
        return self.successors(state, frozenset(a for i, a in enumerate(self.aps) if m >> i & 1))

    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        """The edges leaving ``state`` on ``letter`` (its labels evaluated on the letter).

        Parameters
        ----------
        state : int
        letter : frozenset of str
            Names outside ``aps`` are ignored.

        Returns
        -------
        tuple of Edge
        """
        if type(letter) is not frozenset:
            letter = frozenset(letter)
        key = (state, letter)
        got = self._succ_cache.get(key)
        if got is not None:
            return got
        out = edges_on(self.symbolic_edges(state), letter)
        self._succ_cache[key] = out
        return out

    def state_label(self, state: int) -> str:
        """The obligations of ``state`` printed in Spot's syntax (``true`` when none).

        Parameters
        ----------
        state : int

        Returns
        -------
        str
        """
        s = self._states[state]
        return " & ".join(sorted(to_string(g) for g in s)) if s else "true"


def translate(f: Formula, aps=None) -> TableauAutomaton:
    r"""Translate an LTL\X formula into a transition-based generalized Büchi automaton.

    Parameters
    ----------
    f : Formula
    aps : iterable of str, optional
        The alphabet's propositions (default: those of ``f``); a superset is allowed.

    Returns
    -------
    TableauAutomaton
        Accepts exactly the words satisfying ``f`` (paper, Section II-B); explored lazily.

    Examples
    --------
    >>> from barrierplan.ltl import parse
    >>> a = translate(parse("G !o & GF t1 & GF t2"))
    >>> a.acceptance.count, a.successors(a.initial[0], frozenset({"t1"}))
    (2, (Edge(target=0, marks=frozenset({0})),))
    """
    return TableauAutomaton(f, aps)
