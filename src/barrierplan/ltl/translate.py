r"""LTL\X → transition-based generalized Büchi automaton (TGBA), built lazily per letter.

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

Letters are examined only when ``successors`` is asked for them, so a product with a
transition system touches only the label sets that system can show.
"""

from __future__ import annotations

from barrierplan.errors import SpecError

from .automata import AbstractAutomaton, Acceptance, AcceptanceKind, Edge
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


def _antichain(alts):
    """Keep the alternatives not dominated by another (subset obligations and promises).

    An alternative is ``(next, promises)``, both bit masks: ``next`` over the tableau's
    closure, ``promises`` over the eventualities.
    """
    if len(alts) <= 1:
        return alts
    alts = sorted(set(alts), key=lambda a: (a[0].bit_count(), a[1].bit_count()))
    kept: list = []
    for n, p in alts:
        for n2, p2 in kept:
            if not (p2 & ~p) and not (n2 & ~n):
                break
        else:
            kept.append((n, p))
    return kept


_NOTHING = ((0, 0),)


def _product(xs, ys):
    if not xs or not ys:
        return ()
    if xs is _NOTHING or xs == _NOTHING:
        return ys
    if ys == _NOTHING:
        return xs
    if len(xs) == 1 and len(ys) == 1:
        return ((xs[0][0] | ys[0][0], xs[0][1] | ys[0][1]),)
    return tuple(_antichain([(n1 | n2, p1 | p2) for n1, p1 in xs for n2, p2 in ys]))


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
        self._ev_bit = {g: 1 << i for i, g in enumerate(ev)}
        self._all_marks = (1 << len(ev)) - 1
        self.acceptance = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, len(ev))
        # the closure: every obligation a next state can hold is one of these
        closure = [
            g
            for g in subs
            if isinstance(g, (Until, Finally, StrongRelease, Release, Globally, WeakUntil))
        ]
        self._closure = tuple(closure)
        self._cbit = {g: 1 << i for i, g in enumerate(closure)}
        self._mask_of: dict[Formula, int] = {}
        self._neg: dict[Formula, Formula] = {}
        self._expand_cache: dict = {}
        self._succ_cache: dict = {}
        self._members: dict = {}
        self._post_cache: dict = {}
        self._table_cache: dict = {}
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
        return len(self._states)

    def state_formulas(self, state: int) -> frozenset:
        """The obligations (a set of NNF formulas, read as a conjunction) of ``state``."""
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
    def _mask(self, f: Formula) -> int:
        m = self._mask_of.get(f)
        if m is None:
            m = 0
            for a in f.props:
                m |= self._bit[a]
            self._mask_of[f] = m
        return m

    def _expand(self, f: Formula, m: int):
        key = (f, m & self._mask(f))
        got = self._expand_cache.get(key)
        if got is not None:
            return got
        match f:
            case TrueConst():
                r = _NOTHING
            case FalseConst():
                r = ()
            case Prop(name):
                r = _NOTHING if m & self._bit[name] else ()
            case Not(Prop(name)):
                r = () if m & self._bit[name] else _NOTHING
            case And(ops):
                r = _NOTHING
                for o in ops:
                    r = _product(r, self._expand(o, m))
                    if not r:
                        break
            case Or(ops):
                r = _antichain([alt for o in ops for alt in self._expand(o, m)])
            case Until(a, b):
                bit, me = self._ev_bit[f], self._cbit[f]
                r = _antichain(
                    list(self._expand(b, m)) + [(n | me, p | bit) for n, p in self._expand(a, m)]
                )
            case Finally(b):
                r = _antichain(list(self._expand(b, m)) + [(self._cbit[f], self._ev_bit[f])])
            case StrongRelease(a, b):
                # a M b ≡ b ∧ (a ∨ X(a M b)), least fixpoint: postponing is a promise
                stay = list(self._expand(a, m)) + [(self._cbit[f], self._ev_bit[f])]
                r = _product(self._expand(b, m), tuple(_antichain(stay)))
            case Release(a, b):
                stay = list(self._expand(a, m)) + [(self._cbit[f], 0)]
                r = _product(self._expand(b, m), tuple(_antichain(stay)))
            case Globally(b):
                r = _product(self._expand(b, m), ((self._cbit[f], 0),))
            case WeakUntil(a, b):
                me = self._cbit[f]
                r = _antichain(
                    list(self._expand(b, m)) + [(n | me, p) for n, p in self._expand(a, m)]
                )
            case _:
                raise TypeError(f"not a formula in negation normal form: {f!r}")
        r = tuple(r)
        self._expand_cache[key] = r
        return r

    def letter_mask(self, letter) -> int:
        """The bit mask of ``letter`` over ``aps`` (names outside ``aps`` are ignored)."""
        m = 0
        bit = self._bit
        for a in letter:
            b = bit.get(a)
            if b is not None:
                m |= b
        return m

    def successors_mask(self, state: int, m: int) -> tuple[Edge, ...]:
        """``successors`` for a letter given as a bit mask over ``aps``."""
        key = (state, m)
        got = self._succ_cache.get(key)
        if got is not None:
            return got
        members = self._members.get(state)
        if members is None:
            members = self._members[state] = [(f, self._mask(f)) for f in self._states[state]]
        cache = self._expand_cache
        alts = _NOTHING
        for f, fm in members:
            r = cache.get((f, m & fm))
            if r is None:
                r = self._expand(f, m)
            alts = _product(alts, r)
            if not alts:
                break
        out = self._edges_of(alts)
        self._succ_cache[key] = out
        return out

    def _edges_of(self, alts) -> tuple[Edge, ...]:
        """Turn one letter's alternatives into edges (reduce, merge, drop dominated)."""
        got = self._post_cache.get(alts)
        if got is not None:
            return got
        promised: dict[int, int] = {}
        for n, p in alts:
            t = self._reduce(n)
            if t is None:
                continue
            # parallel edges to one state merge: their marks unite (promises intersect)
            promised[t] = promised[t] & p if t in promised else p
        if len(promised) > 1:
            targets = sorted(
                promised.items(), key=lambda kv: (kv[0].bit_count(), kv[1].bit_count())
            )
            kept: list = []
            for t, p in targets:
                for t2, p2 in kept:
                    if not (t2 & ~t) and not (p2 & ~p):
                        break
                else:
                    kept.append((t, p))
        else:
            kept = list(promised.items())
        full = self._all_marks
        edges = []
        for t, p in kept:
            marks = full & ~p
            edges.append(Edge(self._state_id(t), frozenset(_bits(marks))))
        edges.sort()
        out = tuple(edges)
        self._post_cache[alts] = out
        return out

    def successors_table(self, state: int) -> list[tuple[Edge, ...]]:
        """The edges of ``state`` for every letter, indexed by the letter's bit mask.

        The one-step unfoldings are combined formula by formula, splitting the alphabet
        only on the propositions seen so far, so each product is computed once per class
        of letters that the formulas read alike (not once per letter).
        """
        got = self._table_cache.get(state)
        if got is not None:
            return got
        members = self._members.get(state)
        if members is None:
            members = self._members[state] = [(f, self._mask(f)) for f in self._states[state]]
        cache = self._expand_cache
        classes: dict[int, tuple] = {0: _NOTHING}
        cum = 0
        for f, fm in members:
            new = fm & ~cum
            subs = [0]
            for b in _bits(new):
                subs += [x | (1 << b) for x in subs]
            refined: dict[int, tuple] = {}
            for c, alts in classes.items():
                for sub in subs:
                    mm = c | sub
                    if not alts:
                        refined[mm] = ()
                        continue
                    r = cache.get((f, mm & fm))
                    if r is None:
                        r = self._expand(f, mm)
                    refined[mm] = _product(alts, r)
            classes = refined
            cum |= fm
        post = self._edges_of
        table = [post(classes[m & cum]) for m in range(1 << len(self.aps))]
        self._table_cache[state] = table
        return table

    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        if not 0 <= state < len(self._states):
            raise SpecError(f"state {state} does not exist (discovered: {len(self._states)})")
        return self.successors_mask(state, self.letter_mask(letter))

    def state_label(self, state: int) -> str:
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
