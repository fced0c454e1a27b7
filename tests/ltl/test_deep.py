"""Deeply nested formulas and the first line of syntax errors.

Parsing, printing, equality and lasso checking use explicit stacks, so any depth works;
translation recurses on the formula and refuses, with a SpecError, formulas nested deeper
than ``MAX_DEPTH`` (and must work at exactly ``MAX_DEPTH``, even from inside pytest).
"""

import pytest

from barrierplan.cli import main
from barrierplan.errors import SpecError, SpecSyntaxError
from barrierplan.ltl import (
    Implies,
    Not,
    Prop,
    Until,
    determinize,
    evaluate,
    negate,
    parse,
    simplify,
    to_string,
    translate,
)
from barrierplan.ltl.syntax import MAX_DEPTH

a = Prop("a")

PARENS = "(" * 500 + "a" + ")" * 500
NOTS = "!" * 1000 + "a"
UNTILS = " U ".join(["a"] * 1000)


def test_500_parentheses_parse_to_the_proposition():
    assert parse(PARENS) == a
    assert parse("(" * 100_000 + "a" + ")" * 100_000) == a


def test_1000_negations_parse_print_compare_and_evaluate():
    f = parse(NOTS)
    assert f.depth == 1001
    g = f
    for _ in range(1000):
        assert isinstance(g, Not)
        g = g.operand
    assert g == a
    assert parse(to_string(f)) == f and hash(parse(to_string(f))) == hash(f)
    assert to_string(f) == NOTS
    assert evaluate(f, [], [["a"]]) is True  # an even number of negations
    assert parse("!" + NOTS) != f


def test_1000_untils_parse_print_and_evaluate():
    f = parse(UNTILS)
    assert f.depth == 1000
    assert isinstance(f, Until) and isinstance(f.right, Until)  # right-associative
    assert parse(to_string(f)) == f
    assert evaluate(f, [], [["a"]]) is True
    assert evaluate(f, [], [[]]) is False


@pytest.mark.parametrize("build", [translate, determinize, simplify, negate])
@pytest.mark.parametrize("text", [NOTS, UNTILS])
def test_translation_refuses_too_deep_formulas_clearly(build, text):
    f = parse(text)
    with pytest.raises(SpecError) as info:
        build(f)
    message = str(info.value)
    assert f"nests {f.depth} levels deep" in message
    assert f"at most {MAX_DEPTH}" in message
    assert "\n" not in message


def _implication_chain(depth):
    names = [Prop(f"p{i % 5}") for i in range(depth)]
    f = names[-1]
    for p in reversed(names[:-1]):
        f = Implies(p, f)
    return f


def test_translation_works_at_exactly_max_depth():
    # the shape that needs the most stack per level (-> becomes | of a negation)
    f = _implication_chain(MAX_DEPTH)
    assert f.depth == MAX_DEPTH
    assert determinize(f).num_states >= 1
    u = parse(" U ".join(f"p{i % 5}" for i in range(MAX_DEPTH)))
    assert u.depth == MAX_DEPTH
    translate(u).successors(0, frozenset())


def test_cli_at_and_beyond_max_depth(capsys, tmp_path):
    text = to_string(_implication_chain(MAX_DEPTH))
    assert main(["ltl", "info", text]) == 0
    capsys.readouterr()
    for action in (["ltl", "translate"], ["ltl", "info"]):
        assert main([*action, UNTILS]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1
        assert err.startswith("barrierplan: error: the formula nests 1000 levels deep;")
    system = tmp_path / "ts.json"
    system.write_text(
        '{"states": ["s"], "initial": ["s"], "inputs": ["u"], '
        '"transitions": [["s", "u", "s"]], "labels": {"s": [["a"]]}}'
    )
    assert main(["synth", str(system), "--formula", NOTS]) == 2
    assert "nests 1001 levels deep" in capsys.readouterr().err


@pytest.mark.parametrize("text", [PARENS, NOTS, UNTILS])
def test_cli_checks_deep_formulas_on_words(text, capsys, tmp_path):
    word = tmp_path / "w.json"
    word.write_text('{"prefix": [], "loop": [["a"]]}')
    assert main(["ltl", "check", text, "--word", str(word)]) == 0
    assert capsys.readouterr().out == "true\n"


# --------------------------------------------------------------------------- error lines


@pytest.mark.parametrize(
    "text",
    [
        "(a & b",
        "a & b)",
        "((a)",
        "a U X b",
        "a $ b",
        "a b",
        "a Fb",
        "& a",
        "()",
        '"abc',
        '""',
        "a -> -> b",
        "1a",
        "(a & )",
        'a "b"',
        '(a "b")',
    ],
)
def test_first_line_of_a_syntax_error_says_where(text):
    with pytest.raises(SpecSyntaxError) as info:
        parse(text)
    err = info.value
    first = str(err).split("\n")[0]
    assert first == err.reason
    assert f"column {err.position + 1}" in first, first
    assert "this" not in first.split(), first  # nothing that needs the caret to make sense


def test_syntax_error_lines_stay_aligned_on_odd_formulas():
    with pytest.raises(SpecSyntaxError) as info:
        parse("a &\n\t& b")
    lines = str(info.value).split("\n")
    assert len(lines) == 3
    assert lines[1] == "  a &  & b" and lines[2] == "  " + " " * 5 + "^"
    long = " & ".join(f"p{i}" for i in range(1000)) + " $"
    with pytest.raises(SpecSyntaxError) as info:
        parse(long)
    first, shown, caret = str(info.value).split("\n")
    assert f"column {len(long)}" in first
    assert len(shown) < 100 and shown[caret.index("^")] == "$"
