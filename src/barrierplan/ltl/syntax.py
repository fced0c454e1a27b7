r"""LTL\X formulas: a frozen, hashable abstract syntax tree with cached properties.

Every node is a frozen, slotted dataclass; n-ary operands are tuples, so equality and hashing
are structural. Each node caches, when it is built, its hash, the propositions it uses and the
syntactic classes of the Manna–Pnueli hierarchy exactly as Spot computes them (Černá and
Pelánek's grammar; ``spot/tl/formula.cc``). The paper's grammar (Section II-B) is
``true | p | ¬φ | φ ∨ ψ | φ U ψ``; the other operators are the usual abbreviations:
``F φ ≡ true U φ``, ``G φ ≡ ¬F¬φ``, ``φ R ψ ≡ ¬(¬φ U ¬ψ)``, ``φ W ψ ≡ (φ U ψ) ∨ G φ`` and
``φ M ψ ≡ ψ U (φ ∧ ψ)``.

Examples
--------
>>> from barrierplan.ltl import parse, propositions
>>> f = parse("G !obstacle & GF t1")
>>> f.is_recurrence, f.is_safety, sorted(propositions(f))
(True, False, ['obstacle', 't1'])
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields

from barrierplan.errors import SpecError

__all__ = [
    "Formula",
    "Prop",
    "TrueConst",
    "FalseConst",
    "Not",
    "And",
    "Or",
    "Implies",
    "Equiv",
    "Xor",
    "Until",
    "WeakUntil",
    "Release",
    "StrongRelease",
    "Finally",
    "Globally",
    "TRUE",
    "FALSE",
    "propositions",
    "to_string",
    "negate",
    "conjunction",
    "disjunction",
    "subformulas",
    "is_safety",
    "is_guarantee",
    "is_obligation",
    "is_recurrence",
    "is_persistence",
    "MAX_DEPTH",
    "require_depth",
]

# Bit flags cached on every node (Spot's names in comments).
_SAFETY = 1  # is_syntactic_safety
_GUARANTEE = 2  # is_syntactic_guarantee
_OBLIGATION = 4  # is_syntactic_obligation
_RECURRENCE = 8  # is_syntactic_recurrence
_PERSISTENCE = 16  # is_syntactic_persistence
_EVENTUAL = 32  # is_eventual (pure eventuality: F f ≡ f)
_UNIVERSAL = 64  # is_universal (purely universal: G f ≡ f)
_BOOLEAN = 128  # no temporal operator
_CLASSES = _SAFETY | _GUARANTEE | _OBLIGATION | _RECURRENCE | _PERSISTENCE
_ALL = _CLASSES | _EVENTUAL | _UNIVERSAL | _BOOLEAN


class Formula:
    """Base of every LTL\\X node (abstract; build nodes with the concrete classes or `parse`).

    The attributes below are computed once, when a node is built, and are read-only.

    Attributes
    ----------
    is_safety, is_guarantee, is_obligation, is_recurrence, is_persistence : bool
        Syntactic Manna–Pnueli classes, as Spot's ``is_syntactic_*``.
    is_eventual, is_universal : bool
        Pure eventuality (``F φ ≡ φ``) and purely universal (``G φ ≡ φ``), as Spot's.
    is_boolean : bool
        No temporal operator.
    props : frozenset of str
        The atomic propositions used.
    depth : int
        Nesting depth: 1 for a proposition or a constant, one more than the deepest
        operand otherwise (parentheses do not count).
    """

    __slots__ = ()

    # Filled in by every concrete class's __post_init__.
    _flags: int
    _hash: int
    props: frozenset
    depth: int

    @property
    def is_safety(self) -> bool:
        """Syntactically in the Manna–Pnueli class (safety), as Spot's ``is_syntactic_safety``."""
        return bool(self._flags & _SAFETY)

    @property
    def is_guarantee(self) -> bool:
        """Syntactically in the Manna–Pnueli class (guarantee), as Spot's ``is_syntactic_guarantee``."""
        return bool(self._flags & _GUARANTEE)

    @property
    def is_obligation(self) -> bool:
        """Syntactically in the Manna–Pnueli class (obligation), as Spot's ``is_syntactic_obligation``."""
        return bool(self._flags & _OBLIGATION)

    @property
    def is_recurrence(self) -> bool:
        """Syntactically in the Manna–Pnueli class (recurrence), as Spot's ``is_syntactic_recurrence``."""
        return bool(self._flags & _RECURRENCE)

    @property
    def is_persistence(self) -> bool:
        """Syntactically in the Manna–Pnueli class (persistence), as Spot's ``is_syntactic_persistence``."""
        return bool(self._flags & _PERSISTENCE)

    @property
    def is_eventual(self) -> bool:
        """A pure eventuality (``F f ≡ f``)."""
        return bool(self._flags & _EVENTUAL)

    @property
    def is_universal(self) -> bool:
        """Purely universal (``G f ≡ f``)."""
        return bool(self._flags & _UNIVERSAL)

    @property
    def is_boolean(self) -> bool:
        """No temporal operator."""
        return bool(self._flags & _BOOLEAN)

    @property
    def is_x_free(self) -> bool:
        """Always true: the AST has no next operator (``X`` is rejected by the parser)."""
        return True

    @property
    def manna_pnueli_class(self) -> str:
        """The smallest syntactic class: 'bottom' (Boolean), 'safety', 'guarantee',
        'obligation', 'recurrence', 'persistence' or 'reactivity' (Spot's naming)."""
        f = self._flags
        if f & _BOOLEAN:
            return "bottom"
        if f & _SAFETY and f & _GUARANTEE:
            return "bottom"
        if f & _SAFETY:
            return "safety"
        if f & _GUARANTEE:
            return "guarantee"
        if f & _OBLIGATION:
            return "obligation"
        if f & _RECURRENCE:
            return "recurrence"
        if f & _PERSISTENCE:
            return "persistence"
        return "reactivity"

    def __str__(self) -> str:
        return to_string(self)


def _cached_hash(self) -> int:
    return self._hash


def _structurally_equal(f: Formula, g: Formula) -> bool:
    """Compare two formulas node by node with an explicit stack (any depth).

    Comparing the cached hashes first makes unequal formulas cheap to tell apart
    (dictionaries and sets of formulas are everywhere in the tableau).
    """
    todo = [(f, g)]
    compared: set = set()  # pairs already queued: shared subtrees (a DAG) compared once
    while todo:
        x, y = todo.pop()
        if x is y:
            continue
        if type(x) is not type(y) or x._hash != y._hash:
            return False
        pair = (id(x), id(y))
        if pair in compared:
            continue
        compared.add(pair)
        for name in type(x)._compared:
            a, b = getattr(x, name), getattr(y, name)
            if isinstance(a, Formula):
                todo.append((a, b))
            elif isinstance(a, tuple):
                if len(a) != len(b):
                    return False
                todo.extend(zip(a, b, strict=True))
            elif a != b:
                return False
    return True


def _node(cls):
    """Make ``cls`` a frozen slotted dataclass whose hash is computed once.

    Equality stays structural, but is computed without recursion, so that formulas of any
    depth (the parser builds them) can be compared.
    """
    cls = dataclass(frozen=True, slots=True)(cls)
    cls._compared = tuple(f.name for f in fields(cls) if f.compare)
    leaf_eq = cls.__eq__ if cls._compared in ((), ("name",)) else None

    def __eq__(self, other):
        if self is other:
            return True
        if not isinstance(other, Formula):
            return NotImplemented
        if leaf_eq is not None:  # an atom: nothing to recurse into
            return type(other) is type(self) and self._hash == other._hash and leaf_eq(self, other)
        return _structurally_equal(self, other)

    init_fields = tuple(f.name for f in fields(cls) if f.init)

    def __reduce__(self):
        # rebuild from the operands: the cached hash depends on the process's string hashing
        return (type(self), tuple(getattr(self, name) for name in init_fields))

    cls.__eq__ = __eq__
    cls.__hash__ = _cached_hash
    cls.__reduce__ = __reduce__
    return cls


def _set(obj, flags: int, props: frozenset, key) -> None:
    # key: the operand, the tuple of operands, or () / the name for an atom
    if isinstance(key, Formula):
        depth = key.depth + 1
    elif isinstance(key, tuple) and key:
        depth = 0
        for k in key:
            if k.depth > depth:
                depth = k.depth
        depth += 1
    else:
        depth = 1
    object.__setattr__(obj, "_flags", flags)
    object.__setattr__(obj, "props", props)
    object.__setattr__(obj, "depth", depth)
    object.__setattr__(obj, "_hash", hash((type(obj).__name__, key)))


def _check(value, where: str) -> None:
    if not isinstance(value, Formula):
        raise TypeError(f"{where} must be a Formula, got {type(value).__name__}: {value!r}")


# Parsing, printing, equality and `evaluate` work at any depth (they use explicit stacks);
# negation normal form, simplification and the tableau recurse on the formula, so they
# refuse formulas nested deeper than this (measured: they need at most 3 Python frames per
# level, and Python allows 1,000 frames by default).
MAX_DEPTH = 200


def require_depth(f: Formula, stage: str) -> None:
    """Raise `SpecError` if ``f`` nests deeper than `MAX_DEPTH` levels (see ``Formula.depth``).

    Parameters
    ----------
    f : Formula
    stage : str
        Named in the error message.

    Returns
    -------
    None
    """
    if f.depth > MAX_DEPTH:
        raise SpecError(
            f"the formula nests {f.depth} levels deep; {stage} supports at most {MAX_DEPTH} "
            "levels (parentheses do not count): rewrite it with fewer nested operators"
        )


_NOFIELD = dict(init=False, repr=False, compare=False)


@_node
class TrueConst(Formula):
    """The constant ``true`` (also written ``1``).

    Attributes
    ----------
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _set(self, _ALL, frozenset(), ())


@_node
class FalseConst(Formula):
    """The constant ``false`` (also written ``0``).

    Attributes
    ----------
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _set(self, _ALL, frozenset(), ())


TRUE = TrueConst()
FALSE = FalseConst()


@_node
class Prop(Formula):
    """An atomic proposition.

    Attributes
    ----------
    name : str
        The proposition's name.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    name: str
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"a proposition name must be a non-empty string, got {self.name!r}")
        _set(self, _CLASSES | _BOOLEAN, frozenset((self.name,)), self.name)


@_node
class Not(Formula):
    """Negation ``!φ``.

    Attributes
    ----------
    operand : Formula
        The formula the operator applies to.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    operand: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _check(self.operand, "Not.operand")
        c = self.operand._flags
        f = c & (_OBLIGATION | _BOOLEAN)
        if c & _GUARANTEE:
            f |= _SAFETY
        if c & _SAFETY:
            f |= _GUARANTEE
        if c & _PERSISTENCE:
            f |= _RECURRENCE
        if c & _RECURRENCE:
            f |= _PERSISTENCE
        if c & _UNIVERSAL:
            f |= _EVENTUAL
        if c & _EVENTUAL:
            f |= _UNIVERSAL
        _set(self, f, self.operand.props, self.operand)


def _nary_init(self, name: str) -> None:
    ops = self.operands
    if not isinstance(ops, tuple) or len(ops) < 2:
        raise TypeError(f"{name}.operands must be a tuple of at least two formulas, got {ops!r}")
    flags = _ALL
    props: frozenset = frozenset()
    for i, o in enumerate(ops):
        _check(o, f"{name}.operands[{i}]")
        flags &= o._flags
        props |= o.props
    _set(self, flags, props, ops)


@_node
class And(Formula):
    """Conjunction ``φ1 & ... & φn`` (n ≥ 2, operands in the order written).

    Attributes
    ----------
    operands : tuple of Formula
        The operands, in the order written.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    operands: tuple[Formula, ...]
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _nary_init(self, "And")


@_node
class Or(Formula):
    """Disjunction ``φ1 | ... | φn`` (n ≥ 2, operands in the order written).

    Attributes
    ----------
    operands : tuple of Formula
        The operands, in the order written.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    operands: tuple[Formula, ...]
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _nary_init(self, "Or")


def _binary(self, name: str):
    _check(self.left, f"{name}.left")
    _check(self.right, f"{name}.right")
    a, b = self.left._flags, self.right._flags
    return a, b, a & b


def _has(flags: int, bit: int) -> int:
    return bit if flags & bit else 0


@_node
class Implies(Formula):
    """Implication ``φ -> ψ``.

    Attributes
    ----------
    left : Formula
        The left operand.
    right : Formula
        The right operand.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    left: Formula
    right: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        a, b, both = _binary(self, "Implies")
        f = both & (_OBLIGATION | _BOOLEAN)
        f |= _SAFETY if (a & _GUARANTEE and b & _SAFETY) else 0
        f |= _GUARANTEE if (a & _SAFETY and b & _GUARANTEE) else 0
        f |= _PERSISTENCE if (a & _RECURRENCE and b & _PERSISTENCE) else 0
        f |= _RECURRENCE if (a & _PERSISTENCE and b & _RECURRENCE) else 0
        _set(self, f, self.left.props | self.right.props, (self.left, self.right))


def _equiv_flags(both: int) -> int:
    f = both & _BOOLEAN
    if both & _OBLIGATION:
        f |= _OBLIGATION | _RECURRENCE | _PERSISTENCE
        if both & _SAFETY and both & _GUARANTEE:
            f |= _SAFETY | _GUARANTEE
    return f


@_node
class Equiv(Formula):
    """Equivalence ``φ <-> ψ``.

    Attributes
    ----------
    left : Formula
        The left operand.
    right : Formula
        The right operand.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    left: Formula
    right: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _, _, both = _binary(self, "Equiv")
        _set(self, _equiv_flags(both), self.left.props | self.right.props, (self.left, self.right))


@_node
class Xor(Formula):
    """Exclusive or ``φ xor ψ``.

    Attributes
    ----------
    left : Formula
        The left operand.
    right : Formula
        The right operand.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    left: Formula
    right: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _, _, both = _binary(self, "Xor")
        _set(self, _equiv_flags(both), self.left.props | self.right.props, (self.left, self.right))


@_node
class Until(Formula):
    """Strong until ``φ U ψ`` (paper, Section II-B).

    Attributes
    ----------
    left : Formula
        The left operand.
    right : Formula
        The right operand.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    left: Formula
    right: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        a, b, both = _binary(self, "Until")
        f = both & (_GUARANTEE | _PERSISTENCE | _UNIVERSAL)
        f |= _OBLIGATION if (a & _OBLIGATION and b & _GUARANTEE) else 0
        f |= _RECURRENCE if (a & _RECURRENCE and b & _GUARANTEE) else 0
        f |= _EVENTUAL if (b & _EVENTUAL or isinstance(self.left, TrueConst)) else 0
        _set(self, f, self.left.props | self.right.props, (self.left, self.right))


@_node
class WeakUntil(Formula):
    """Weak until ``φ W ψ ≡ (φ U ψ) | G φ``.

    Attributes
    ----------
    left : Formula
        The left operand.
    right : Formula
        The right operand.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    left: Formula
    right: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        a, b, both = _binary(self, "WeakUntil")
        f = both & (_SAFETY | _RECURRENCE | _EVENTUAL | _UNIVERSAL)
        f |= _OBLIGATION if (a & _SAFETY and b & _OBLIGATION) else 0
        f |= _PERSISTENCE if (a & _SAFETY and b & _PERSISTENCE) else 0
        f |= _UNIVERSAL if isinstance(self.right, FalseConst) else 0
        _set(self, f, self.left.props | self.right.props, (self.left, self.right))


@_node
class Release(Formula):
    """Release ``φ R ψ ≡ !(!φ U !ψ)`` (also written ``V``).

    Attributes
    ----------
    left : Formula
        The left operand.
    right : Formula
        The right operand.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    left: Formula
    right: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        a, b, both = _binary(self, "Release")
        f = both & (_SAFETY | _RECURRENCE | _EVENTUAL)
        f |= _OBLIGATION if (a & _OBLIGATION and b & _SAFETY) else 0
        f |= _PERSISTENCE if (a & _PERSISTENCE and b & _SAFETY) else 0
        f |= _UNIVERSAL if (b & _UNIVERSAL or isinstance(self.left, FalseConst)) else 0
        _set(self, f, self.left.props | self.right.props, (self.left, self.right))


@_node
class StrongRelease(Formula):
    """Strong release ``φ M ψ ≡ ψ U (φ & ψ)``.

    Attributes
    ----------
    left : Formula
        The left operand.
    right : Formula
        The right operand.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    left: Formula
    right: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        a, b, both = _binary(self, "StrongRelease")
        f = both & (_GUARANTEE | _PERSISTENCE | _EVENTUAL | _UNIVERSAL)
        f |= _OBLIGATION if (a & _GUARANTEE and b & _OBLIGATION) else 0
        f |= _RECURRENCE if (a & _GUARANTEE and b & _RECURRENCE) else 0
        f |= _EVENTUAL if isinstance(self.right, TrueConst) else 0
        _set(self, f, self.left.props | self.right.props, (self.left, self.right))


@_node
class Finally(Formula):
    """Eventually ``F φ`` (also written ``<>``).

    Attributes
    ----------
    operand : Formula
        The formula the operator applies to.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    operand: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _check(self.operand, "Finally.operand")
        c = self.operand._flags
        f = _EVENTUAL | (c & (_GUARANTEE | _PERSISTENCE | _UNIVERSAL))
        if c & _GUARANTEE:
            f |= _OBLIGATION | _RECURRENCE
        _set(self, f, self.operand.props, self.operand)


@_node
class Globally(Formula):
    """Always ``G φ`` (also written ``[]``).

    Attributes
    ----------
    operand : Formula
        The formula the operator applies to.
    props : frozenset of str
        The atomic propositions used (cached).
    depth : int
        Nesting depth (cached; see :class:`Formula`).
    """

    operand: Formula
    _flags: int = field(**_NOFIELD)
    _hash: int = field(**_NOFIELD)
    props: frozenset = field(**_NOFIELD)
    depth: int = field(**_NOFIELD)

    def __post_init__(self):
        _check(self.operand, "Globally.operand")
        c = self.operand._flags
        f = _UNIVERSAL | (c & (_SAFETY | _RECURRENCE | _EVENTUAL))
        if c & _SAFETY:
            f |= _OBLIGATION | _PERSISTENCE
        _set(self, f, self.operand.props, self.operand)


_BINARY = (Implies, Equiv, Xor, Until, WeakUntil, Release, StrongRelease)
_UNARY = (Not, Finally, Globally)


def propositions(f: Formula) -> frozenset[str]:
    """Return the atomic propositions that occur in ``f``.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    frozenset of str

    Examples
    --------
    >>> from barrierplan.ltl import parse
    >>> sorted(propositions(parse("a U (b R c)")))
    ['a', 'b', 'c']
    """
    _check(f, "propositions(f): f")
    return f.props


def subformulas(f: Formula):
    """Yield every subformula of ``f`` once, children before parents.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    iterator of Formula
    """
    seen: set = set()
    stack = [(f, False)]
    while stack:
        g, done = stack.pop()
        if done:
            if g not in seen:
                seen.add(g)
                yield g
            continue
        if g in seen:
            continue
        stack.append((g, True))
        match g:
            case Not(o) | Finally(o) | Globally(o):
                stack.append((o, False))
            case And(ops) | Or(ops):
                stack.extend((o, False) for o in reversed(ops))
            case _ if isinstance(g, _BINARY):
                stack.append((g.right, False))
                stack.append((g.left, False))
            case Prop() | TrueConst() | FalseConst():
                pass
            case _:
                raise TypeError(f"not a formula node: {g!r}")


def conjunction(operands) -> Formula:
    """Return the conjunction of ``operands`` (``true`` if empty, the operand if single).

    Parameters
    ----------
    operands : iterable of Formula

    Returns
    -------
    Formula
    """
    ops = tuple(operands)
    if not ops:
        return TRUE
    return ops[0] if len(ops) == 1 else And(ops)


def disjunction(operands) -> Formula:
    """Return the disjunction of ``operands`` (``false`` if empty, the operand if single).

    Parameters
    ----------
    operands : iterable of Formula

    Returns
    -------
    Formula
    """
    ops = tuple(operands)
    if not ops:
        return FALSE
    return ops[0] if len(ops) == 1 else Or(ops)


def negate(f: Formula) -> Formula:
    """Return ``!f`` with the negation pushed to the propositions (negation normal form).

    ``->``, ``<->`` and ``xor`` are expanded; the result uses only ``!`` on propositions,
    ``&``, ``|``, ``U``, ``R``, ``W``, ``M``, ``F`` and ``G``, and is equivalent to ``!f``.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    Formula

    Examples
    --------
    >>> from barrierplan.ltl import parse, to_string
    >>> to_string(negate(parse("G(a -> F b)")))
    'F(a & G!b)'
    """
    _check(f, "negate(f): f")
    return nnf(f, negated=True)


def nnf(f: Formula, negated: bool = False) -> Formula:
    """Return the negation normal form of ``f`` (of ``!f`` when ``negated``).

    Raises
    ------
    SpecError
        If ``f`` nests deeper than `MAX_DEPTH` (see `require_depth`).

    Parameters
    ----------
    f : Formula
    negated : bool

    Returns
    -------
    Formula
        Shares equal subformulas (a DAG of linear size for nested ``<->``/``xor``).
    """
    require_depth(f, "translation")
    return _nnf(f, negated, {})


def _nnf(f: Formula, negated: bool, memo: dict) -> Formula:
    """NNF with every (subformula, polarity) converted once: ``<->`` and ``xor`` use both
    polarities of both sides, so without sharing nested ones would cost 4^depth; with it
    the result is a DAG of linear size (equal subtrees are the same objects)."""
    key = (f, negated)
    got = memo.get(key)
    if got is None:
        got = memo[key] = _nnf_node(f, negated, lambda g, neg=False: _nnf(g, neg, memo))
    return got


def _nnf_node(f: Formula, negated: bool, _nnf) -> Formula:
    match f:
        case TrueConst():
            return FALSE if negated else TRUE
        case FalseConst():
            return TRUE if negated else FALSE
        case Prop():
            return Not(f) if negated else f
        case Not(o):
            return _nnf(o, not negated)
        case And(ops):
            parts = tuple(_nnf(o, negated) for o in ops)
            return Or(parts) if negated else And(parts)
        case Or(ops):
            parts = tuple(_nnf(o, negated) for o in ops)
            return And(parts) if negated else Or(parts)
        case Implies(a, b):
            if negated:
                return And((_nnf(a), _nnf(b, True)))
            return Or((_nnf(a, True), _nnf(b)))
        case Equiv(a, b) | Xor(a, b):
            # a <-> b  ≡  (a & b) | (!a & !b);  a xor b ≡ !(a <-> b)
            equiv = isinstance(f, Equiv) != negated
            if equiv:
                return Or((And((_nnf(a), _nnf(b))), And((_nnf(a, True), _nnf(b, True)))))
            return Or((And((_nnf(a), _nnf(b, True))), And((_nnf(a, True), _nnf(b)))))
        case Until(a, b):
            return Release(_nnf(a, True), _nnf(b, True)) if negated else Until(_nnf(a), _nnf(b))
        case Release(a, b):
            return Until(_nnf(a, True), _nnf(b, True)) if negated else Release(_nnf(a), _nnf(b))
        case WeakUntil(a, b):
            # !(a W b) ≡ !b U (!a & !b) ≡ !a M !b
            if negated:
                return StrongRelease(_nnf(a, True), _nnf(b, True))
            return WeakUntil(_nnf(a), _nnf(b))
        case StrongRelease(a, b):
            # !(a M b) ≡ !a W !b
            if negated:
                return WeakUntil(_nnf(a, True), _nnf(b, True))
            return StrongRelease(_nnf(a), _nnf(b))
        case Finally(o):
            return Globally(_nnf(o, True)) if negated else Finally(_nnf(o))
        case Globally(o):
            return Finally(_nnf(o, True)) if negated else Globally(_nnf(o))
        case _:
            raise TypeError(f"not a formula node: {f!r}")


# ----------------------------------------------------------------------------------------
# Printing (Spot's style); the output re-parses to the same AST.

_PLAIN_NAME = re.compile(r"[a-z_][a-zA-Z0-9_]*\Z")
_KEYWORDS = frozenset({"true", "false", "xor"})

_LEVEL = {
    Implies: 1,
    Equiv: 1,
    Or: 2,
    Xor: 3,
    And: 4,
    Until: 5,
    WeakUntil: 5,
    Release: 5,
    StrongRelease: 5,
}
_ATOM_LEVEL = 6
_SYMBOL = {
    Implies: " -> ",
    Equiv: " <-> ",
    Xor: " xor ",
    Or: " | ",
    And: " & ",
    Until: " U ",
    WeakUntil: " W ",
    Release: " R ",
    StrongRelease: " M ",
}
_RIGHT_ASSOC = (Implies, Equiv, Until, WeakUntil, Release, StrongRelease)


def _prop_text(name: str) -> str:
    if _PLAIN_NAME.match(name) and name not in _KEYWORDS:
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _level(f: Formula) -> int:
    return _LEVEL.get(type(f), _ATOM_LEVEL)


def to_string(f: Formula) -> str:
    """Return ``f`` in Spot's syntax; ``parse(to_string(f)) == f``.

    Printing uses an explicit stack, so a formula of any depth prints.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    str

    Examples
    --------
    >>> from barrierplan.ltl import parse
    >>> to_string(parse("[]<>(a) && (b U c U d)"))
    'GFa & b U (c U d)'
    """
    _check(f, "to_string(f): f")
    out: list[str] = []
    todo: list = [f]  # formulas still to print and text to copy, next last
    while todo:
        item = todo.pop()
        if isinstance(item, str):
            out.append(item)
        else:
            _emit(item, out, todo)
    return "".join(out)


def _push_child(g: Formula, todo: list, min_level: int) -> None:
    if _level(g) < min_level:
        todo.extend((")", g, "("))
    else:
        todo.append(g)


def _emit(f: Formula, out: list[str], todo: list) -> None:
    """Print ``f``'s own text to ``out``; push what follows it (operands, symbols) on ``todo``."""
    match f:
        case TrueConst():
            out.append("true")
        case FalseConst():
            out.append("false")
        case Prop(name):
            out.append(_prop_text(name))
        case Not(o):
            out.append("!")
            _push_child(o, todo, _ATOM_LEVEL)
        case Finally(o):
            out.append("F")
            _push_child(o, todo, _ATOM_LEVEL)
        case Globally(o):
            out.append("G")
            _push_child(o, todo, _ATOM_LEVEL)
        case And(ops) | Or(ops):
            lvl = _LEVEL[type(f)]
            sym = _SYMBOL[type(f)]
            for i in range(len(ops) - 1, -1, -1):
                _push_child(ops[i], todo, lvl + 1)
                if i:
                    todo.append(sym)
        case _ if type(f) in _LEVEL:
            lvl = _LEVEL[type(f)]
            # U-family operators are printed with parentheses around nested binary
            # temporal operands, as Spot does, to keep missions readable.
            if lvl == 5:
                left_min = right_min = _ATOM_LEVEL
            elif isinstance(f, _RIGHT_ASSOC):
                left_min, right_min = lvl + 1, lvl
            else:
                left_min, right_min = lvl, lvl + 1
            _push_child(f.right, todo, right_min)
            todo.append(_SYMBOL[type(f)])
            _push_child(f.left, todo, left_min)
        case _:
            raise TypeError(f"not a formula node: {f!r}")


def is_safety(f: Formula) -> bool:
    """Syntactic safety (Spot's ``is_syntactic_safety``); cached on the node.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    bool
    """
    _check(f, "is_safety(f): f")
    return f.is_safety


def is_guarantee(f: Formula) -> bool:
    """Syntactic guarantee (Spot's ``is_syntactic_guarantee``); cached on the node.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    bool
    """
    _check(f, "is_guarantee(f): f")
    return f.is_guarantee


def is_obligation(f: Formula) -> bool:
    """Syntactic obligation (Spot's ``is_syntactic_obligation``); cached on the node.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    bool
    """
    _check(f, "is_obligation(f): f")
    return f.is_obligation


def is_recurrence(f: Formula) -> bool:
    """Syntactic recurrence (Spot's ``is_syntactic_recurrence``); cached on the node.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    bool
    """
    _check(f, "is_recurrence(f): f")
    return f.is_recurrence


def is_persistence(f: Formula) -> bool:
    """Syntactic persistence (Spot's ``is_syntactic_persistence``); cached on the node.

    Parameters
    ----------
    f : Formula

    Returns
    -------
    bool
    """
    _check(f, "is_persistence(f): f")
    return f.is_persistence
