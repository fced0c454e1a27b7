r"""Parse LTL\X in Spot's syntax (CONTRACTS.md).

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
>>> from barrierplan.spec import parse, to_string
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
    "the next operator X is not allowed: missions are LTL without next (paper, Section II-B), "
    "because a plan runs in continuous time where there is no 'next' step; "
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
                self.error("unclosed double quote; end the proposition name with '\"'", i)
            name = "".join(buf)
            if not name:
                self.error('an empty quoted proposition "" is not allowed', i)
            self.i = j + 1
            return _Token("prop", name, i, s[i : j + 1])
        for text, kind, value in _SYMBOLS:
            if s.startswith(text, i):
                self.i = i + len(text)
                return _Token(kind, value, i, text)
        m = _NAME.match(s, i)
        if m is None:
            self.error(f"unknown character {c!r}", i)
        word = m.group()
        if self.expect_operand:
            if word[0] == "X" and not (len(word) > 1 and word[1].isdigit()):
                self.error(_NO_NEXT, i)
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
                    f"{word!r} is not a proposition name: names start with a letter or '_'; "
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
            self.error(_NO_NEXT, i)
        self.i = m.end()
        return _Token("word", word, i, word)

    def advance(self) -> None:
        self.tok = self.next_token()

    # --- Pratt parser ---
    def parse(self) -> Formula:
        if not self.text.strip():
            raise SpecSyntaxError(
                "empty formula; write a mission such as 'G !obstacle & GF target'",
                self.text,
                0,
            )
        self.advance()
        f = self.expression(0)
        if self.tok.kind != "end":
            self.unexpected("a binary operator or the end of the formula")
        return f

    def unexpected(self, expected: str):
        t = self.tok
        if t.kind == ")":
            self.error("unbalanced parentheses: this ')' has no matching '('", t.pos)
        if t.kind == "end":
            self.error(f"unexpected end of formula; expected {expected}", t.pos)
        if t.kind == "word" and t.text[0] in "FGX":
            self.error(
                f"unexpected {t.text!r}; expected {expected} "
                "(names starting with F, G or X are read as operators unless quoted)",
                t.pos,
            )
        self.error(f"unexpected {t.text!r}; expected {expected}", t.pos)

    def expression(self, min_prec: int) -> Formula:
        left = self.unary()
        while True:
            t = self.tok
            if t.kind == "word":
                self.unexpected("a binary operator (&, |, ->, <->, xor, U, W, R, M)")
            if t.kind != "bin":
                return left
            prec, right_assoc = _BINARY[t.value]
            if prec < min_prec:
                return left
            op = t.value
            self.expect_operand = True
            self.advance()
            if op in ("&", "|"):
                # n-ary chain of the same operator, flattened (parentheses keep nesting)
                operands = [left, self.expression(prec + 1)]
                while self.tok.kind == "bin" and self.tok.value == op:
                    self.expect_operand = True
                    self.advance()
                    operands.append(self.expression(prec + 1))
                left = (And if op == "&" else Or)(tuple(operands))
                continue
            right = self.expression(prec if right_assoc else prec + 1)
            left = _make_binary(op, left, right)

    def unary(self) -> Formula:
        t = self.tok
        match t.kind:
            case "un":
                self.expect_operand = True
                self.advance()
                operand = self.unary()
                match t.value:
                    case "!":
                        return Not(operand)
                    case "F":
                        return Finally(operand)
                    case "G":
                        return Globally(operand)
                    case _:
                        raise AssertionError(t.value)
            case "(":
                self.expect_operand = True
                self.advance()
                if self.tok.kind == ")":
                    self.error("empty parentheses '()'; put a formula inside", t.pos)
                inner = self.expression(0)
                if self.tok.kind != ")":
                    if self.tok.kind == "end":
                        self.error("unbalanced parentheses: this '(' is never closed", t.pos)
                    self.unexpected("')' or a binary operator")
                self.expect_operand = False
                self.advance()
                return inner
            case "prop":
                self.expect_operand = False
                self.advance()
                return Prop(t.value)
            case "const":
                self.expect_operand = False
                self.advance()
                return t.value
            case "bin":
                self.error(f"operator {t.text!r} is missing its left operand", t.pos)
            case "end":
                self.error("unexpected end of formula; expected an operand", t.pos)
            case ")":
                self.error("unbalanced parentheses: this ')' has no matching '('", t.pos)
            case _:
                self.unexpected("an operand")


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
    barrierplan.errors.SpecSyntaxError: the next operator X is not allowed: ...
      a U X b
          ^
    """
    if not isinstance(text, str):
        raise TypeError(f"parse() expects a string, got {type(text).__name__}")
    return _Parser(text).parse()
