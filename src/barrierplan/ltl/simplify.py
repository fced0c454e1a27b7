r"""Language-preserving rewriting of LTL\X formulas before translation.

``simplify`` returns an equivalent formula in negation normal form (only ``!p``, ``&``, ``|``,
``U``, ``R``, ``W``, ``M``, ``F``, ``G``). It applies Spot's basic identities
(``F F φ ≡ F φ``, ``true U φ ≡ F φ``, ``φ W false ≡ G φ``, ...), the pure-eventuality /
purely-universal rules of Etessami–Holzmann and Somenzi–Bloem (``F φ ≡ φ`` when φ is a pure
eventuality, ``G φ ≡ φ`` when φ is purely universal, ``ψ U φ ≡ φ`` when φ is a pure
eventuality, ``ψ R φ ≡ φ`` when φ is purely universal), flattening, absorption and
syntactic implication (Somenzi–Bloem's rules) inside ``&`` / ``|``, and the merges that
shrink the automata: ``F x | F y ≡ F(x | y)``, ``GF x | GF y ≡ GF(x | y)`` and
``FG x & FG y ≡ F(G x & G y)`` (``GF p1 | … | GF p5`` becomes one deterministic state).
"""

from __future__ import annotations

from functools import lru_cache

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
)

__all__ = ["simplify", "implies"]


def _is_true(f):
    return isinstance(f, TrueConst)


def _is_false(f):
    return isinstance(f, FalseConst)


@lru_cache(maxsize=1 << 16)
def implies(f: Formula, g: Formula) -> bool:
    """Syntactic implication on NNF formulas: True only if ``f ⇒ g`` is valid (sound, incomplete).

    Notes
    -----
    The rules are Somenzi and Bloem's (CAV 2000), as used by Spot's ``syntactic_implication``.
    """
    if f == g or _is_true(g) or _is_false(f):
        return True
    if _is_true(f) or _is_false(g):
        return False
    # decompose the right-hand side first where it is conjunctive, the left where disjunctive
    match g:
        case And(ops):
            if all(implies(f, o) for o in ops):
                return True
        case Or(ops):
            if any(implies(f, o) for o in ops):
                return True
        case Finally(b):
            if implies(f, b):
                return True
            if isinstance(f, Finally) and implies(f.operand, b):
                return True
            if isinstance(f, (Until, StrongRelease)) and implies(f.right, b):
                return True
        case Globally(b):
            if isinstance(f, Globally) and implies(f.operand, b):
                return True
            if isinstance(f, Release) and _is_false(f.left) and implies(f.right, b):
                return True
        case Until(a, b):
            if implies(f, b):
                return True
            if isinstance(f, Until) and implies(f.left, a) and implies(f.right, b):
                return True
            if isinstance(f, StrongRelease) and implies(f.right, a) and implies(f.left, b):
                return True
        case WeakUntil(a, b):
            if implies(f, b):
                return True
            if isinstance(f, (Until, WeakUntil)) and implies(f.left, a) and implies(f.right, b):
                return True
            if isinstance(f, Globally) and implies(f.operand, a):
                return True
        case Release(a, b):
            if implies(f, a) and implies(f, b):
                return True
            if isinstance(f, Globally) and implies(f.operand, b):
                return True
            if (
                isinstance(f, (Release, StrongRelease))
                and implies(f.left, a)
                and implies(f.right, b)
            ):
                return True
        case StrongRelease(a, b):
            if implies(f, a) and implies(f, b):
                return True
            if isinstance(f, StrongRelease) and implies(f.left, a) and implies(f.right, b):
                return True
        case _:
            pass
    match f:
        case And(ops):
            return any(implies(o, g) for o in ops)
        case Or(ops):
            return all(implies(o, g) for o in ops)
        case Globally(a):
            return implies(a, g)
        case Release(a, b) | WeakUntil(b, a):
            # a R b ⇒ b ; for W: (x W y) ⇒ g if x ⇒ g and y ⇒ g
            if isinstance(f, Release):
                return implies(b, g)
            return implies(f.left, g) and implies(f.right, g)
        case Until(a, b):
            return implies(a, g) and implies(b, g)
        case StrongRelease(a, b):
            return implies(b, g)
        case _:
            return False


def _complement(f: Formula) -> Formula:
    return nnf(f, negated=True)


def _merge(flat: list, ors: bool) -> list | None:
    """Merge the operands of one ``|`` (``ors``) or ``&`` that share an outer operator.

    - ``F x | F y ≡ F(x | y)`` (always);
    - ``G e1 | G e2 ≡ G(e1 | e2)`` when every ``e_i`` is a pure eventuality (``F e ≡ e``):
      ``GF a | GF b ≡ GF(a | b)``;
    - ``F u1 & F u2 ≡ F(u1 & u2)`` when every ``u_i`` is purely universal (``G u ≡ u``):
      ``FG a & FG b ≡ F(G a & G b)``.

    ``GF a & GF b`` and ``G x & G y`` are left alone (a tableau state is already a set of
    obligations). Returns the new operand list (flattened), or None for ``false`` (in an
    ``&``) / ``true`` (in an ``|``). Only strictly smaller formulas are rebuilt, so this
    terminates.
    """
    if ors:
        groups = (
            ([o for o in flat if isinstance(o, Finally)], _mk_f),
            ([o for o in flat if isinstance(o, Globally) and o.operand.is_eventual], _mk_g),
        )
        join, absorbing, kind = _mk_or, _is_true, Or
    else:
        groups = (([o for o in flat if isinstance(o, Finally) and o.operand.is_universal], _mk_f),)
        join, absorbing, kind = _mk_and, _is_false, And
    groups = [(g, mk) for g, mk in groups if len(g) >= 2]
    if not groups:
        return flat
    merged = {o for g, _ in groups for o in g}
    out = [o for o in flat if o not in merged]
    for g, mk in groups:
        new = mk(join(tuple(o.operand for o in g)))
        if absorbing(new):
            return None
        out.extend(new.operands if isinstance(new, kind) else (new,))
    return out


def _mk_and(ops) -> Formula:
    flat: list[Formula] = []
    for o in ops:
        if isinstance(o, And):
            flat.extend(o.operands)
        elif _is_false(o):
            return FALSE
        elif not _is_true(o):
            flat.append(o)
    flat = _merge(flat, ors=False)
    if flat is None:
        return FALSE
    flat = [o for o in flat if not _is_true(o)]
    uniq = list(dict.fromkeys(flat))
    kept: list[Formula] = []
    for i, o in enumerate(uniq):
        # drop o if another operand (kept before, or still to come) implies it
        if any(implies(p, o) for j, p in enumerate(uniq) if (j < i and p in kept) or j > i):
            continue
        kept.append(o)
    lits = set(kept)
    for o in kept:
        if _complement(o) in lits:
            return FALSE
    if not kept:
        return TRUE
    return kept[0] if len(kept) == 1 else And(tuple(kept))


def _mk_or(ops) -> Formula:
    flat: list[Formula] = []
    for o in ops:
        if isinstance(o, Or):
            flat.extend(o.operands)
        elif _is_true(o):
            return TRUE
        elif not _is_false(o):
            flat.append(o)
    flat = _merge(flat, ors=True)
    if flat is None:
        return TRUE
    flat = [o for o in flat if not _is_false(o)]
    uniq = list(dict.fromkeys(flat))
    kept: list[Formula] = []
    for i, o in enumerate(uniq):
        # drop o if it implies another operand that is kept (or will be considered later)
        if any(implies(o, p) for j, p in enumerate(uniq) if (j < i and p in kept) or j > i):
            continue
        kept.append(o)
    lits = set(kept)
    for o in kept:
        if _complement(o) in lits:
            return TRUE
    if not kept:
        return FALSE
    return kept[0] if len(kept) == 1 else Or(tuple(kept))


def _suspendable(f: Formula) -> bool:
    return f.is_eventual and f.is_universal


def _mk_f(a: Formula) -> Formula:
    if a.is_eventual:  # includes true/false and F-formulas
        return a
    if isinstance(a, And) and any(_suspendable(o) for o in a.operands):
        # F(φ & s) ≡ F φ & s when s is both eventual and universal (e.g. GF b)
        rest = [o for o in a.operands if not _suspendable(o)]
        sus = [o for o in a.operands if _suspendable(o)]
        return _mk_and((_mk_f(_mk_and(rest)), *sus))
    if isinstance(a, Until):  # F(x U y) ≡ F y
        return _mk_f(a.right)
    if isinstance(a, StrongRelease):  # F(x M y) ≡ F(x & y)
        return _mk_f(_mk_and((a.left, a.right)))
    return Finally(a)


def _mk_g(a: Formula) -> Formula:
    if a.is_universal:
        return a
    if isinstance(a, Or) and any(_suspendable(o) for o in a.operands):
        # G(φ | s) ≡ G φ | s when s is both eventual and universal
        rest = [o for o in a.operands if not _suspendable(o)]
        sus = [o for o in a.operands if _suspendable(o)]
        return _mk_or((_mk_g(_mk_or(rest)), *sus))
    if isinstance(a, Or) and all(o.is_eventual for o in a.operands):
        # G(e1 | e2) ≡ GF(e1 | e2) ≡ GF e1 | GF e2 ≡ G e1 | G e2 for eventual e_i (F e ≡ e);
        # e.g. G(Fa & Fb | Fz) ≡ GFa & GFb | GFz, a union of deterministic Büchi parts
        return _mk_or(tuple(_mk_g(o) for o in a.operands))
    if isinstance(a, Release):  # G(x R y) ≡ G y
        return _mk_g(a.right)
    if isinstance(a, WeakUntil):  # G(x W y) ≡ G(x | y)
        return _mk_g(_mk_or((a.left, a.right)))
    if isinstance(a, And):
        return _mk_and(tuple(_mk_g(o) for o in a.operands))
    return Globally(a)


def _mk_until(a: Formula, b: Formula) -> Formula:
    if _is_true(b) or _is_false(b) or b.is_eventual:
        return b  # a U b ≡ b when b is a pure eventuality
    if _is_false(a) or implies(a, b):
        return b
    if _is_true(a):
        return _mk_f(b)
    return Until(a, b)


def _mk_release(a: Formula, b: Formula) -> Formula:
    if _is_true(b) or _is_false(b) or b.is_universal:
        return b
    if _is_true(a) or implies(b, a):
        return b
    if _is_false(a):
        return _mk_g(b)
    return Release(a, b)


def _mk_weak_until(a: Formula, b: Formula) -> Formula:
    if _is_true(b) or _is_true(a):
        return TRUE
    if _is_false(b):
        return _mk_g(a)
    if _is_false(a) or implies(a, b):
        return b
    return WeakUntil(a, b)


def _mk_strong_release(a: Formula, b: Formula) -> Formula:
    if _is_false(b) or _is_false(a):
        return FALSE
    if _is_true(b):
        return _mk_f(a)
    if _is_true(a) or implies(b, a):
        return b
    return StrongRelease(a, b)


@lru_cache(maxsize=1 << 14)
def _simp(f: Formula) -> Formula:
    match f:
        case TrueConst() | FalseConst() | Prop():
            return f
        case Not(Prop()):
            return f
        case And(ops):
            return _mk_and(tuple(_simp(o) for o in ops))
        case Or(ops):
            return _mk_or(tuple(_simp(o) for o in ops))
        case Until(a, b):
            return _mk_until(_simp(a), _simp(b))
        case Release(a, b):
            return _mk_release(_simp(a), _simp(b))
        case WeakUntil(a, b):
            return _mk_weak_until(_simp(a), _simp(b))
        case StrongRelease(a, b):
            return _mk_strong_release(_simp(a), _simp(b))
        case Finally(a):
            return _mk_f(_simp(a))
        case Globally(a):
            return _mk_g(_simp(a))
        case _:
            raise TypeError(f"simplify expects a formula in negation normal form, got {f!r}")


def simplify(f: Formula) -> Formula:
    """Return an equivalent formula in negation normal form, simplified.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    Formula

    Examples
    --------
    >>> from barrierplan.ltl import parse, to_string
    >>> to_string(simplify(parse("F F a | (true U G F b) | false")))
    'Fa | GFb'
    >>> to_string(simplify(parse("!(a W b)")))
    '!a M !b'
    """
    g = nnf(f)
    # iterate to a fixpoint: a rewrite can enable another one higher up
    for _ in range(8):
        h = _simp(g)
        if h == g:
            return h
        g = h
    return g
