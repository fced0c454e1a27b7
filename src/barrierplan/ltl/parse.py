r"""Parse LTL\X in Spot's syntax (docs/formats.md).

Precedence, lowest to highest, as Spot's grammar declares it: ``->`` ``=>`` ``<->`` ``<=>``
(right-associative) < ``|`` ``||`` < ``xor`` ``^`` < ``&`` ``&&`` < ``U`` ``W`` ``R`` ``V`` ``M``
(right-associative) < ``F`` ``<>`` ``G`` ``[]`` < ``!`` ``~``; so ``a | b xor c`` is
``a | (b xor c)``. Constants ``true``/``1`` and ``false``/``0``.

Propositions follow Spot's lexer: where an operand is expected, a name is any run of
``[a-zA-Z0-9_.]`` that does not start with a digit nor with ``F``, ``G`` or ``X`` (unless that
letter is followed by a digit, as in ``F1``), so ``GFa`` is ``G F a`` and ``Fa`` is ``F a``;
a double-quoted string (``"Fa"``, ``"my prop"``) is always a proposition. Where an operator is
expected, a word starting with ``U``, ``W``, ``R``, ``V`` or ``M`` is that binary operator
followed by the rest (``aUb`` is one proposition, ``a Ub`` is ``a U b``).

``X`` (next) is rejected: the paper's plans run in continuous time, where "the next
letter" has no meaning (Section II-B restricts missions to LTL\X).

Examples
--------
>>> from barrierplan.ltl import parse, to_string
>>> to_string(parse("[]<>t1 && []!obstacle"))
'GFt1 & G!obstacle'
>>> to_string(parse("a -> b -> c")), to_string(parse("a U b R c"))  # right-associative
('a -> b -> c', 'a U (b R c)')
>>> parse("a | b xor c") == parse("a | (b xor c)")  # | binds looser than xor, as in Spot
True
"""

from __future__ import annotations

import re

from barrierplan.errors import SpecSyntaxError

from .syntax import (
    FALSE,
    TRUE,
    And,
    Equiv,
    Finally,
    Formula,
    Globally,
    Implies,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
    Xor,
)

__all__ = ["parse"]

_NO_NEXT = (
    "the next operator X is not allowed (column {column}): missions are LTL without next "
    "(paper, Section II-B), because a plan runs in continuous time where there is no 'next' step; "
    'rewrite the property with F, G, U, W, R or M (or quote "X..." if it is a proposition)'
)

_SYMBOLS = [
    # (text, kind, value); longest first where prefixes overlap.
    ("<-->", "bin", "<->"),
    ("<->", "bin", "<->"),
    ("<=>", "bin", "<->"),
    ("-->", "bin", "->"),
    ("->", "bin", "->"),
    ("=>", "bin", "->"),
    ("&&", "bin", "&"),
    ("/\\", "bin", "&"),
    ("&", "bin", "&"),
    ("||", "bin", "|"),
    ("\\/", "bin", "|"),
    ("|", "bin", "|"),
    ("^", "bin", "xor"),
    ("<>", "un", "F"),
    ("[]", "un", "G"),
    ("!", "un", "!"),
    ("~", "un", "!"),
    ("(", "(", "("),
    (")", ")", ")"),
]

_NAME = re.compile(r"[a-zA-Z0-9_.]+")
_OPERAND_NAME = re.compile(r"(?:[a-zA-EH-WYZ_.]|[FGX][0-9])[a-zA-Z0-9_.]*")

# binary operator -> (precedence, right associative)
_BINARY = {
    "->": (1, True),
    "<->": (1, True),
    "|": (2, False),
    "xor": (3, False),
    "&": (4, False),
    "U": (5, True),
    "W": (5, True),
    "R": (5, True),
    "M": (5, True),
}
_LETTER_OPS = {"U": "U", "W": "W", "R": "R", "V": "R", "M": "M"}


class _Token:
    __slots__ = ("kind", "value", "pos", "text")

    def __init__(self, kind: str, value, pos: int, text: str):
        self.kind = kind  # 'bin', 'un', '(', ')', 'prop', 'const', 'end'
        self.value = value
        self.pos = pos
        self.text = text


class _Parser:
    def __init__(self, text: str):
        self.text = text
        self.i = 0
        self.tok: _Token | None = None
        self.expect_operand = True

    def error(self, message: str, pos: int):
        raise SpecSyntaxError(message, self.text, pos)

    # --- lexer: context-sensitive, as Spot's (operand vs operator position) ---
    def next_token(self) -> _Token:
        s, i = self.text, self.i
        while i < len(s) and s[i] in " \t\r\n":
            i += 1
        if i >= len(s):
            self.i = i
            return _Token("end", None, i, "end of formula")
        c = s[i]
        if c == '"':
            j = i + 1
            buf = []
            while j < len(s) and s[j] != '"':
                if s[j] == "\\" and j + 1 < len(s):
                    j += 1
                buf.append(s[j])
                j += 1
            if j >= len(s):
                self.error(
                    f"unclosed double quote at column {i + 1}; end the proposition name with '\"'",
                    i,
                )
            name = "".join(buf)
            if not name:
                self.error(
                    f'an empty quoted proposition "" (column {i + 1}) is not allowed; '
                    "put the name between the quotes",
                    i,
                )
            self.i = j + 1
            return _Token("prop", name, i, s[i : j + 1])
        for text, kind, value in _SYMBOLS:
            if s.startswith(text, i):
                self.i = i + len(text)
                return _Token(kind, value, i, text)
        m = _NAME.match(s, i)
        if m is None:
            self.error(f"unknown character {c!r} at column {i + 1}", i)
        word = m.group()
        if self.expect_operand:
            if word[0] == "X" and not (len(word) > 1 and word[1].isdigit()):
                self.error(_NO_NEXT.format(column=i + 1), i)
            if word[0] in "FG" and not (len(word) > 1 and word[1].isdigit()):
                self.i = i + 1
                return _Token("un", word[0], i, word[0])
            if word in ("true", "1"):
                self.i = m.end()
                return _Token("const", TRUE, i, word)
            if word in ("false", "0"):
                self.i = m.end()
                return _Token("const", FALSE, i, word)
            if word in _LETTER_OPS or word == "xor":
                # a lone operator letter where an operand belongs
                self.i = m.end()
                value = "xor" if word == "xor" else _LETTER_OPS[word]
                return _Token("bin", value, i, word)
            om = _OPERAND_NAME.match(s, i)
            if om is None:
                self.error(
                    f"{word!r} (column {i + 1}) is not a proposition name: names start with a "
                    "letter or '_'; "
                    f'quote it ("{word}") to use it as a proposition',
                    i,
                )
            self.i = om.end()
            return _Token("prop", om.group(), i, om.group())
        # operator position
        if word == "xor":
            self.i = m.end()
            return _Token("bin", "xor", i, word)
        if word[0] in _LETTER_OPS:
            self.i = i + 1
            return _Token("bin", _LETTER_OPS[word[0]], i, word[0])
        if word[0] == "X":
            self.error(_NO_NEXT.format(column=i + 1), i)
        self.i = m.end()
        return _Token("word", word, i, word)

    def advance(self) -> None:
        self.tok = self.next_token()

    # --- operator-precedence parser with explicit stacks (no recursion: any depth parses) ---
    def parse(self) -> Formula:
        if not self.text.strip():
            raise SpecSyntaxError(
                "empty formula; write a mission such as 'G !obstacle & GF target'",
                self.text,
                0,
            )
        operands: list[Formula] = []
        # pending operators, innermost last: _Open ('('), _Unary or _Binary
        pending: list = []
        self.expect_operand = True
        self.advance()
        while True:
            self.operand(pending, operands)
            # operator position: close parentheses, then a binary operator or the end
            while True:
                t = self.tok
                match t.kind:
                    case ")":
                        self.reduce(pending, operands)
                        if not pending:
                            self.error(
                                "unbalanced parentheses: the ')' at column "
                                f"{t.pos + 1} has no matching '('; remove it or add a '('",
                                t.pos,
                            )
                        pending.pop()  # the matching '('
                        self.expect_operand = False
                        self.advance()
                        self.apply_unary(pending, operands)
                    case "bin":
                        self.push_binary(t, pending, operands)
                        self.expect_operand = True
                        self.advance()
                        break
                    case "end":
                        self.reduce(pending, operands)
                        if pending:
                            opened = pending[-1].token.pos
                            self.error(
                                f"unbalanced parentheses: the '(' at column {opened + 1} is "
                                "never closed; add a ')'",
                                opened,
                            )
                        (f,) = operands
                        return f
                    case "word":
                        self.unexpected("a binary operator (&, |, ->, <->, xor, U, W, R, M)")
                    case _:
                        inside = any(isinstance(p, _Open) for p in pending)
                        self.unexpected(
                            "')' or a binary operator"
                            if inside
                            else "a binary operator or the end of the formula"
                        )

    def operand(self, pending: list, operands: list) -> None:
        """Read unary operators and '(' up to an atom; push the atom (with its prefixes applied)."""
        while True:
            t = self.tok
            match t.kind:
                case "un":
                    pending.append(_Unary(t))
                    self.expect_operand = True
                    self.advance()
                case "(":
                    pending.append(_Open(t))
                    self.expect_operand = True
                    self.advance()
                    if self.tok.kind == ")":
                        self.error(
                            f"empty parentheses '()' at column {t.pos + 1}; put a formula inside",
                            t.pos,
                        )
                case "prop" | "const":
                    operands.append(Prop(t.value) if t.kind == "prop" else t.value)
                    self.expect_operand = False
                    self.advance()
                    self.apply_unary(pending, operands)
                    return
                case "bin":
                    self.error(
                        f"operator {t.text!r} at column {t.pos + 1} is missing its left operand",
                        t.pos,
                    )
                case "end":
                    self.error("unexpected end of formula; expected an operand", t.pos)
                case ")":
                    if any(isinstance(p, _Open) for p in pending):
                        self.error(
                            f"unexpected ')' at column {t.pos + 1}; expected an operand", t.pos
                        )
                    self.error(
                        f"unbalanced parentheses: the ')' at column {t.pos + 1} has no "
                        "matching '('; remove it or add a '('",
                        t.pos,
                    )
                case _:
                    self.unexpected("an operand")

    @staticmethod
    def apply_unary(pending: list, operands: list) -> None:
        # unary operators bind tighter than every binary one: apply them as soon as their
        # operand is complete
        while pending and isinstance(pending[-1], _Unary):
            op = pending.pop().token.value
            operands[-1] = _UNARY_NODE[op](operands[-1])

    @staticmethod
    def push_binary(t: _Token, pending: list, operands: list) -> None:
        prec, right_assoc = _BINARY[t.value]
        while pending and isinstance(pending[-1], _Binary):
            top = pending[-1]
            if top.prec < prec or (top.prec == prec and right_assoc):
                break
            if top.prec == prec and top.op == t.value and t.value in _NARY:
                top.count += 1  # one more operand of the same n-ary chain
                return
            _Parser.reduce_top(pending, operands)
        pending.append(_Binary(t.value, prec, t))

    @staticmethod
    def reduce(pending: list, operands: list) -> None:
        """Build the pending binary operators down to the innermost '(' (or all of them)."""
        while pending and isinstance(pending[-1], _Binary):
            _Parser.reduce_top(pending, operands)

    @staticmethod
    def reduce_top(pending: list, operands: list) -> None:
        top = pending.pop()
        k = top.count + 1
        args = operands[-k:]
        del operands[-k:]
        if top.op in _NARY:
            operands.append(_NARY[top.op](tuple(args)))
        else:
            operands.append(_make_binary(top.op, *args))

    def unexpected(self, expected: str):
        t = self.tok
        if t.kind == ")":
            self.error(
                f"unbalanced parentheses: the ')' at column {t.pos + 1} has no matching '('; "
                "remove it or add a '('",
                t.pos,
            )
        if t.kind == "end":
            self.error(f"unexpected end of formula; expected {expected}", t.pos)
        if t.kind == "word" and t.text[0] in "FGX":
            self.error(
                f"unexpected {t.text!r} at column {t.pos + 1}; expected {expected} "
                "(names starting with F, G or X are read as operators unless quoted)",
                t.pos,
            )
        self.error(f"unexpected {t.text!r} at column {t.pos + 1}; expected {expected}", t.pos)


class _Open:
    """A pending '('."""

    __slots__ = ("token",)

    def __init__(self, token: _Token):
        self.token = token


class _Unary:
    """A pending prefix operator (! F G): applied as soon as its operand is complete."""

    __slots__ = ("token",)

    def __init__(self, token: _Token):
        self.token = token


class _Binary:
    """A pending binary operator; ``count`` operators of one n-ary chain (& or |) merged."""

    __slots__ = ("op", "prec", "token", "count")

    def __init__(self, op: str, prec: int, token: _Token):
        self.op = op
        self.prec = prec
        self.token = token
        self.count = 1


_NARY = {"&": And, "|": Or}
_UNARY_NODE = {"!": Not, "F": Finally, "G": Globally}


def _make_binary(op: str, left: Formula, right: Formula) -> Formula:
    match op:
        case "->":
            return Implies(left, right)
        case "<->":
            return Equiv(left, right)
        case "xor":
            return Xor(left, right)
        case "U":
            return Until(left, right)
        case "W":
            return WeakUntil(left, right)
        case "R":
            return Release(left, right)
        case "M":
            return StrongRelease(left, right)
        case _:
            raise AssertionError(op)


def parse(text: str) -> Formula:
    """Parse an LTL\\X formula written in Spot's syntax.

    Parameters
    ----------
    text : str
        The formula, e.g. ``"G !obstacle & GF t1 & GF t2"``.

    Returns
    -------
    Formula
        The abstract syntax tree; chains of ``&`` (or ``|``) become one n-ary node.

    Raises
    ------
    SpecSyntaxError
        On any syntax error, with the formula and a caret under the offending token;
        also for ``X``, which LTL\\X does not have.

    Examples
    --------
    >>> parse("GFa")
    Globally(operand=Finally(operand=Prop(name='a')))
    >>> parse("a U X b")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    barrierplan.errors.SpecSyntaxError: the next operator X is not allowed (column 5): ...
      a U X b
          ^
    """
    if not isinstance(text, str):
        raise TypeError(f"parse() expects a string, got {type(text).__name__}")
    return _Parser(text).parse()
