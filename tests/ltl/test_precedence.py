"""Operator precedence and associativity, checked against Spot's grammar.

The reference below is not the product's parser: it is a table copied from the precedence
declarations of Spot's ``spot/parsetl/parsetl.yy`` (lowest first)::

    %right OP_IMPLIES OP_EQUIV
    %left OP_OR
    %left OP_XOR
    %left OP_AND OP_SHORT_AND
    %right OP_U OP_R OP_M OP_W
    %precedence OP_F OP_G ...
    %precedence OP_NOT

and a reading of a flat ``operand op operand op ...`` sequence that splits it at its
loosest-binding operator (the leftmost one on a right-associative level, the rightmost one
on a left-associative level; an ``&`` or ``|`` level splits at every occurrence, as both are
n-ary). Unary operators bind tighter than every binary one, so a unary prefix belongs to
the operand it precedes.
"""

import itertools
import re

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from barrierplan.cli import main
from barrierplan.ltl import (
    FALSE,
    TRUE,
    And,
    Equiv,
    Finally,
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
    evaluate,
    parse,
    to_string,
)

# Spot's declarations, lowest precedence first: (associativity, operators).
SPOT_LEVELS = (
    ("right", ("->", "<->")),
    ("left", ("|",)),
    ("left", ("xor",)),
    ("left", ("&",)),
    ("right", ("U", "R", "M", "W")),
)
LEVEL = {op: (i, assoc) for i, (assoc, ops) in enumerate(SPOT_LEVELS) for op in ops}
BINARY = tuple(LEVEL)

# Every spelling Spot's lexer (and docs/formats.md) accepts for each binary operator.
SPELLINGS = {
    "->": ("->", "=>", "-->"),
    "<->": ("<->", "<=>", "<-->"),
    "|": ("|", "||", "\\/"),
    "xor": ("xor", "^"),
    "&": ("&", "&&", "/\\"),
    "U": ("U",),
    "R": ("R", "V"),
    "M": ("M",),
    "W": ("W",),
}
BUILD = {
    "->": Implies,
    "<->": Equiv,
    "xor": Xor,
    "U": Until,
    "W": WeakUntil,
    "R": Release,
    "M": StrongRelease,
}
UNARY = {"!": Not, "~": Not, "F": Finally, "<>": Finally, "G": Globally, "[]": Globally}


def spot_reading(operands, operators):
    """The formula Spot's precedence table gives ``o0 op1 o1 op2 o2 ...`` (operands are formulas)."""
    assert len(operands) == len(operators) + 1
    if not operators:
        return operands[0]
    lowest = min(LEVEL[op][0] for op in operators)
    at = [i for i, op in enumerate(operators) if LEVEL[op][0] == lowest]
    assoc = SPOT_LEVELS[lowest][0]
    op = operators[at[0]]
    if op in ("&", "|"):  # a level of its own, n-ary: split at every occurrence
        bounds = [-1, *at, len(operators)]
        parts = [
            spot_reading(operands[lo + 1 : hi + 1], operators[lo + 1 : hi])
            for lo, hi in itertools.pairwise(bounds)
        ]
        return (And if op == "&" else Or)(tuple(parts))
    k = at[0] if assoc == "right" else at[-1]
    left = spot_reading(operands[: k + 1], operators[:k])
    right = spot_reading(operands[k + 1 :], operators[k + 1 :])
    return BUILD[operators[k]](left, right)


# --------------------------------------------------------------------------- every pair


@pytest.mark.parametrize("op1, op2", list(itertools.product(BINARY, BINARY)))
def test_every_pair_of_binary_operators(op1, op2):
    a, b, c = Prop("a"), Prop("b"), Prop("c")
    expected = spot_reading([a, b, c], [op1, op2])
    for s1, s2 in itertools.product(SPELLINGS[op1], SPELLINGS[op2]):
        text = f"a {s1} b {s2} c"
        assert parse(text) == expected, text
        assert parse(to_string(expected)) == expected


@pytest.mark.parametrize("op", BINARY)
def test_associativity_of_four_operand_chains(op):
    a, b, c, d = (Prop(x) for x in "abcd")
    got = parse(f"a {op} b {op} c {op} d")
    match op:
        case "&":
            assert got == And((a, b, c, d))
        case "|":
            assert got == Or((a, b, c, d))
        case "xor":
            assert got == Xor(Xor(Xor(a, b), c), d)  # %left
        case _:
            build = BUILD[op]
            assert got == build(a, build(b, build(c, d)))  # %right


@pytest.mark.parametrize("unary", list(UNARY))
@pytest.mark.parametrize("op", BINARY)
def test_unary_operators_bind_tighter_than_every_binary_one(unary, op):
    a, b = Prop("a"), Prop("b")
    sep = "" if unary in ("!", "~") else " "
    assert parse(f"{unary}{sep}a {op} b") == spot_reading([UNARY[unary](a), b], [op])
    assert parse(f"a {op} {unary}{sep}b") == spot_reading([a, UNARY[unary](b)], [op])


def test_xor_between_or_and_and_on_a_word():
    # a | (b xor a) holds on (a)^ω; (a | b) xor a would not
    assert evaluate(parse("a | b xor a"), [], [["a"]])
    assert not evaluate(parse("(a | b) xor a"), [], [["a"]])


def test_cli_reads_xor_as_spot_does(tmp_path, capsys):
    word = tmp_path / "w.json"
    word.write_text('{"prefix": [], "loop": [["a"]]}')
    assert main(["ltl", "check", "a | b xor a", "--word", str(word)]) == 0
    assert capsys.readouterr().out == "true\n"


# --------------------------------------------------------------------------- random chains

ATOMS = {"a": Prop("a"), "b": Prop("b"), "c": Prop("c"), "true": TRUE, "false": FALSE}
operand_texts = st.tuples(
    st.lists(st.sampled_from(list(UNARY)), max_size=2), st.sampled_from(list(ATOMS))
)


def _operand(prefixes, atom):
    f = ATOMS[atom]
    for u in reversed(prefixes):
        f = UNARY[u](f)
    return f, " ".join([*prefixes, atom])


@given(
    st.lists(st.tuples(st.sampled_from(BINARY), operand_texts), min_size=1, max_size=6),
    operand_texts,
    st.data(),
)
@settings(max_examples=400, deadline=None)
def test_random_flat_chains_read_as_spot(chain, first, data):
    f0, text = _operand(*first)
    operands, operators = [f0], []
    for op, operand in chain:
        f, t = _operand(*operand)
        spelling = data.draw(st.sampled_from(SPELLINGS[op]))
        text += f" {spelling} {t}"
        operands.append(f)
        operators.append(op)
    assert parse(text) == spot_reading(operands, operators), text


# --------------------------------------------------------------------------- printing

_TOKEN = re.compile(r"\s*(<->|->|xor|true|false|[()&|!FGUWRMabc])")


def spot_read_printed(text):
    """Read ``to_string``'s output over a, b, c with Spot's table (parentheses group)."""
    tokens = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        assert m, f"unexpected text at {pos}: {text!r}"
        tokens.append(m.group(1))
        pos = m.end()
    tokens.append(None)
    i = 0

    def operand():
        nonlocal i
        t = tokens[i]
        i += 1
        if t in UNARY:
            return UNARY[t](operand())
        if t == "(":
            f = sequence()
            assert tokens[i] == ")"
            i += 1
            return f
        return ATOMS[t]

    def sequence():
        nonlocal i
        operands, operators = [operand()], []
        while tokens[i] in LEVEL:
            operators.append(tokens[i])
            i += 1
            operands.append(operand())
        return spot_reading(operands, operators)

    f = sequence()
    assert tokens[i] is None
    return f


def _formulas():
    atoms = st.sampled_from(list(ATOMS.values()))

    def extend(children):
        return st.one_of(
            st.builds(Not, children),
            st.builds(Finally, children),
            st.builds(Globally, children),
            st.builds(lambda xs: And(tuple(xs)), st.lists(children, min_size=2, max_size=3)),
            st.builds(lambda xs: Or(tuple(xs)), st.lists(children, min_size=2, max_size=3)),
            *(st.builds(op, children, children) for op in BUILD.values()),
        )

    return st.recursive(atoms, extend, max_leaves=10)


_a, _b, _c = Prop("a"), Prop("b"), Prop("c")


@given(_formulas())
@example(Xor(Or((_a, _b)), _c))
@example(Xor(_a, Or((_b, _c))))
@example(Or((Xor(_a, _b), _c)))
@example(And((Xor(_a, _b), _c)))
@example(Xor(Xor(_a, _b), Implies(_b, _c)))
@settings(max_examples=400, deadline=None)
def test_printed_formulas_read_back_as_spot_reads_them(f):
    text = to_string(f)
    assert spot_read_printed(text) == f, text
    assert parse(text) == f, text
