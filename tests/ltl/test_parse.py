"""Parser and printer: Spot's syntax, precedence, lexing of juxtaposed operators, bad input."""

import pytest

from barrierplan.errors import SpecSyntaxError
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
    parse,
    to_string,
)

a, b, c, d = Prop("a"), Prop("b"), Prop("c"), Prop("d")


@pytest.mark.parametrize(
    "text, expected",
    [
        ("a", a),
        ("true", TRUE),
        ("1", TRUE),
        ("false", FALSE),
        ("0", FALSE),
        ("!a", Not(a)),
        ("~a", Not(a)),
        ("a & b", And((a, b))),
        ("a && b", And((a, b))),
        ("a & b & c", And((a, b, c))),
        ("(a & b) & c", And((And((a, b)), c))),
        ("a | b || c", Or((a, b, c))),
        ("a -> b", Implies(a, b)),
        ("a => b", Implies(a, b)),
        ("a <-> b", Equiv(a, b)),
        ("a <=> b", Equiv(a, b)),
        ("a xor b", Xor(a, b)),
        ("a ^ b", Xor(a, b)),
        ("a U b", Until(a, b)),
        ("a W b", WeakUntil(a, b)),
        ("a R b", Release(a, b)),
        ("a V b", Release(a, b)),
        ("a M b", StrongRelease(a, b)),
        ("F a", Finally(a)),
        ("<> a", Finally(a)),
        ("G a", Globally(a)),
        ("[] a", Globally(a)),
        # precedence, lowest to highest (Spot's): -> <-> < | < xor < & < U W R M < F G < !
        ("a -> b -> c", Implies(a, Implies(b, c))),
        ("a <-> b -> c", Equiv(a, Implies(b, c))),
        ("a xor b xor c", Xor(Xor(a, b), c)),
        ("a | b xor c", Or((a, Xor(b, c)))),
        ("a xor b | c", Or((Xor(a, b), c))),
        ("a xor b & c", Xor(a, And((b, c)))),
        ("a & b | c", Or((And((a, b)), c))),
        ("a | b & c", Or((a, And((b, c))))),
        ("a U b & c", And((Until(a, b), c))),
        ("a U b U c", Until(a, Until(b, c))),
        ("a U b R c", Until(a, Release(b, c))),
        ("a W b M c", WeakUntil(a, StrongRelease(b, c))),
        ("F a U b", Until(Finally(a), b)),
        ("!a U b", Until(Not(a), b)),
        ("G a -> F b", Implies(Globally(a), Finally(b))),
        ("!F a", Not(Finally(a))),
        ("a -> b <-> c xor d", Implies(a, Equiv(b, Xor(c, d)))),
        # Spot's juxtaposed unary operators and lexing of names
        ("GFa", Globally(Finally(a))),
        ("[]<>a", Globally(Finally(a))),
        ("FGa", Finally(Globally(a))),
        ("G!a", Globally(Not(a))),
        ("Fa", Finally(a)),
        ("Foo", Finally(Prop("oo"))),
        ('"Foo"', Prop("Foo")),
        ('"Fa" & F"Ga"', And((Prop("Fa"), Finally(Prop("Ga"))))),
        ("F1", Prop("F1")),
        ("aUb", Prop("aUb")),
        ("a Ub", Until(a, b)),
        ("a Rb", Release(a, b)),
        ("trueish", Prop("trueish")),
        ('"my prop"', Prop("my prop")),
        ("t1 & _x2", And((Prop("t1"), Prop("_x2")))),
    ],
)
def test_parse_hand_cases(text, expected):
    assert parse(text) == expected


@pytest.mark.parametrize(
    "text, printed",
    [
        ("G !obstacle & GF t1 & GF t2 & GF t3", "G!obstacle & GFt1 & GFt2 & GFt3"),
        ("[]<>(a) && (b U c U d)", "GFa & b U (c U d)"),
        ("(a -> b) -> c", "(a -> b) -> c"),
        ("a xor (b xor c)", "a xor (b xor c)"),
        ("(a | b) xor c", "(a | b) xor c"),
        ("a | (b xor c)", "a | b xor c"),
        ('"Foo" | F"x y"', '"Foo" | F"x y"'),
        ("!(a & b)", "!(a & b)"),
        ("F(a U b)", "F(a U b)"),
        ("(a U b) U c", "(a U b) U c"),
    ],
)
def test_print_is_spot_style_and_reparses(text, printed):
    f = parse(text)
    assert to_string(f) == printed
    assert parse(to_string(f)) == f


def test_nodes_are_hashable_frozen_values():
    f, g = parse("G(a -> F b)"), parse("[](a -> <>b)")
    assert f == g and hash(f) == hash(g) and f is not g
    assert len({f, g}) == 1
    with pytest.raises(AttributeError):
        f.operand = a  # frozen
    match f:
        case Globally(Implies(Prop("a"), Finally(Prop("b")))):
            pass
        case _:
            pytest.fail("structural match failed")


@pytest.mark.parametrize(
    "text, position, fragment",
    [
        ("", 0, "empty formula"),
        ("   ", 0, "empty formula"),
        ("(a & b", 0, "unbalanced parentheses"),
        ("a & b)", 5, "unbalanced parentheses"),
        ("((a)", 0, "unbalanced parentheses"),
        ("a U X b", 4, "next operator X is not allowed"),
        ("X a", 0, "next operator X is not allowed"),
        ("Xa", 0, "next operator X is not allowed"),
        ("G(a -> X b)", 7, "continuous time"),
        ("a $ b", 2, "unknown character"),
        ("a % b", 2, "unknown character"),
        ("a b", 2, "expected a binary operator"),
        ("a Fb", 2, "unless quoted"),
        ("a Gb", 2, "unless quoted"),
        ("& a", 0, "missing its left operand"),
        ("a &", 3, "unexpected end of formula"),
        ("a U", 3, "unexpected end of formula"),
        ("()", 0, "empty parentheses"),
        ('"abc', 0, "unclosed double quote"),
        ("a -> -> b", 5, "missing its left operand"),
        ("F", 1, "unexpected end"),
        ("1a", 0, "not a proposition name"),
    ],
)
def test_bad_input_shows_caret(text, position, fragment):
    with pytest.raises(SpecSyntaxError) as info:
        parse(text)
    err = info.value
    assert fragment in str(err)
    assert err.position == position
    if text.strip():
        lines = str(err).split("\n")
        # the formula, then a caret under the offending character
        assert lines[1] == "  " + text
        assert lines[2] == "  " + " " * position + "^"


def test_non_string_is_a_type_error():
    with pytest.raises(TypeError):
        parse(42)


def test_formulas_pickle_across_processes():
    import pickle
    import subprocess
    import sys

    f = parse('G !obstacle & GF "t 1" & (a U b)')
    assert pickle.loads(pickle.dumps(f)) == f
    # another interpreter has another string-hash seed: the cached hash must be rebuilt
    code = (
        "import pickle, sys; from barrierplan.ltl import parse; "
        "g = pickle.loads(sys.stdin.buffer.read()); "
        "f = parse('G !obstacle & GF \"t 1\" & (a U b)'); "
        "assert g == f and hash(g) == hash(f) and {f: 1}[g] == 1"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        input=pickle.dumps(f),
        capture_output=True,
        check=False,
        env={"PYTHONHASHSEED": "12345", "PATH": ""},
    )
    assert proc.returncode == 0, proc.stderr.decode()
