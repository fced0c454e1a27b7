r"""Exact semantics of LTL\X on lasso words ``prefix · loop^ω`` (paper, Section II-B).

A lasso word has finitely many distinct suffixes: positions ``0 .. n+m-1`` of
``prefix + loop`` with the successor of the last position looping back to ``n``. Each
subformula gets one truth value per position, computed bottom-up; ``U``, ``F``, ``M`` are least
fixpoints and ``R``, ``G``, ``W`` greatest fixpoints of their one-step unfoldings
(``φ U ψ ≡ ψ ∨ (φ ∧ X(φ U ψ))``), solved exactly by two backward sweeps over the loop.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence, Set

from barrierplan.errors import WordError, shown

from .syntax import (
    MAX_DEPTH,
    And,
    Equiv,
    FalseConst,
    Finally,
    Formula,
    Globally,
    Implies,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    TrueConst,
    Until,
    WeakUntil,
    Xor,
    subformulas,
)

__all__ = ["evaluate", "check_word", "Lasso"]

Letter = frozenset


def _is_sequence(value) -> bool:
    return isinstance(value, Iterable) and not isinstance(value, (str, bytes, Mapping, Set))


def _is_letter(value) -> bool:
    return isinstance(value, Iterable) and not isinstance(value, (str, bytes, Mapping))


def check_word(prefix, loop) -> tuple[tuple[frozenset, ...], tuple[frozenset, ...]]:
    """Validate a lasso word and return it as tuples of frozensets.

    ``prefix`` and ``loop`` are sequences (lists, tuples) of letters; a letter is a
    collection of proposition names (a list, tuple or set; not a mapping, not a string).

    Parameters
    ----------
    prefix, loop : sequence of collections of str

    Returns
    -------
    (tuple of frozenset, tuple of frozenset)
        The prefix and the loop.

    Raises
    ------
    WordError
        If ``loop`` is empty, ``prefix`` or ``loop`` is not a sequence, or a letter is not a
        collection of proposition names.
    """
    out = []
    for part, name in ((prefix, "prefix"), (loop, "loop")):
        if not _is_sequence(part):
            raise WordError(
                f"{name} must be a list of letters (lists of propositions) such as "
                f'[["p"], []], got {type(part).__name__} {shown(part)}'
            )
        letters = []
        for k, letter in enumerate(part):
            if not _is_letter(letter):
                raise WordError(
                    f"{name}[{k}] must be a list of proposition names, got "
                    f"{type(letter).__name__} {shown(letter)}; "
                    'write e.g. ["p", "q"] (or [] for the empty letter)'
                )
            items = list(letter)
            for x in items:
                if not isinstance(x, str):
                    raise WordError(
                        f"{name}[{k}] contains {shown(x)}, which is not a proposition name "
                        "(a string)"
                    )
            letters.append(frozenset(items))
        out.append(tuple(letters))
    if not out[1]:
        raise WordError("loop must be non-empty: the word is prefix · loop^ω")
    return out[0], out[1]


class Lasso:
    """The positions of a lasso word and their successor (``succ[n+m-1] = n``).

    Parameters
    ----------
    prefix : sequence of frozenset of str
        The letters read once (may be empty).
    loop : sequence of frozenset of str
        The letters repeated forever (non-empty for a word).
    """

    __slots__ = ("letters", "n", "m")

    def __init__(self, prefix: Sequence[frozenset], loop: Sequence[frozenset]):
        self.letters = tuple(prefix) + tuple(loop)
        self.n = len(prefix)
        self.m = len(loop)


def _lfp(lasso: Lasso, now, stay) -> list[bool]:
    """Least solution of ``v[i] = now[i] or (stay[i] and v[succ(i)])``."""
    n, total = lasso.n, lasso.n + lasso.m
    v = [False] * total
    for _ in range(2):  # two sweeps over the loop reach the fixpoint
        nxt = v[n]
        for i in range(total - 1, n - 1, -1):
            v[i] = now[i] or (stay[i] and nxt)
            nxt = v[i]
    nxt = v[n] if n < total else False
    for i in range(n - 1, -1, -1):
        v[i] = now[i] or (stay[i] and nxt)
        nxt = v[i]
    return v


def _gfp(lasso: Lasso, need, done) -> list[bool]:
    """Greatest solution of ``v[i] = need[i] and (done[i] or v[succ(i)])``."""
    n, total = lasso.n, lasso.n + lasso.m
    v = [True] * total
    for _ in range(2):
        nxt = v[n]
        for i in range(total - 1, n - 1, -1):
            v[i] = need[i] and (done[i] or nxt)
            nxt = v[i]
    nxt = v[n]
    for i in range(n - 1, -1, -1):
        v[i] = need[i] and (done[i] or nxt)
        nxt = v[i]
    return v


def _values(f: Formula, lasso: Lasso, memo: dict) -> list[bool]:
    got = memo.get(f)
    if got is not None:
        return got
    total = lasso.n + lasso.m
    match f:
        case TrueConst():
            v = [True] * total
        case FalseConst():
            v = [False] * total
        case Prop(name):
            v = [name in letter for letter in lasso.letters]
        case Not(o):
            v = [not x for x in _values(o, lasso, memo)]
        case And(ops):
            v = [True] * total
            for o in ops:
                v = [a and b for a, b in zip(v, _values(o, lasso, memo), strict=True)]
        case Or(ops):
            v = [False] * total
            for o in ops:
                v = [a or b for a, b in zip(v, _values(o, lasso, memo), strict=True)]
        case Implies(a, b):
            v = [
                (not x) or y
                for x, y in zip(_values(a, lasso, memo), _values(b, lasso, memo), strict=True)
            ]
        case Equiv(a, b):
            v = [
                x == y
                for x, y in zip(_values(a, lasso, memo), _values(b, lasso, memo), strict=True)
            ]
        case Xor(a, b):
            v = [
                x != y
                for x, y in zip(_values(a, lasso, memo), _values(b, lasso, memo), strict=True)
            ]
        case Until(a, b):
            v = _lfp(lasso, _values(b, lasso, memo), _values(a, lasso, memo))
        case Finally(o):
            v = _lfp(lasso, _values(o, lasso, memo), [True] * total)
        case StrongRelease(a, b):
            # a M b ≡ b ∧ (a ∨ X(a M b)), least
            vb, va = _values(b, lasso, memo), _values(a, lasso, memo)
            v = _lfp(lasso, [x and y for x, y in zip(va, vb, strict=True)], vb)
        case Release(a, b):
            v = _gfp(lasso, _values(b, lasso, memo), _values(a, lasso, memo))
        case Globally(o):
            v = _gfp(lasso, _values(o, lasso, memo), [False] * total)
        case WeakUntil(a, b):
            # a W b ≡ b ∨ (a ∧ X(a W b)), greatest
            va, vb = _values(a, lasso, memo), _values(b, lasso, memo)
            v = _gfp(lasso, [x or y for x, y in zip(va, vb, strict=True)], vb)
        case _:
            raise TypeError(f"not a formula node: {f!r}")
    memo[f] = v
    return v


def evaluate(f: Formula, prefix, loop) -> bool:
    r"""Decide whether the lasso word ``prefix · loop^ω`` satisfies ``f``.

    Parameters
    ----------
    f : Formula
    prefix, loop : list of collections of str
        Letters: the propositions true at that position. ``loop`` must be non-empty.

    Returns
    -------
    bool
        ``(w, 0) ⊨ f`` (paper, Section II-B).

    Raises
    ------
    WordError
        If the word is malformed (empty loop, letters that are not name lists).

    Examples
    --------
    >>> from barrierplan.ltl import parse
    >>> evaluate(parse("GF a & G !b"), [["b"]], [["a"], []])
    False
    >>> evaluate(parse("GF a & G !b"), [], [["a"], []])
    True
    """
    if not isinstance(f, Formula):
        raise TypeError(f"evaluate() expects a Formula, got {type(f).__name__}")
    pre, lp = check_word(prefix, loop)
    lasso, memo = Lasso(pre, lp), {}
    if f.depth > MAX_DEPTH:
        # too deep to recurse from the top: fill the memo operands first, so that no call
        # of _values goes more than one level down
        for g in subformulas(f):
            _values(g, lasso, memo)
    return _values(f, lasso, memo)[0]
