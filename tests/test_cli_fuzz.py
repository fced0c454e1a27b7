"""Fuzz every ``ltl`` and ``synth`` entry point with input that breaks things.

Random bytes, random nesting depths (formulas and JSON) and random JSON shapes (alone, or
put in place of one field of a valid word, system or policy) go to ``ltl check`` (word and
batch, from a file and from stdin), ``ltl translate``, ``ltl info``, ``synth`` (plain,
``--verify``, ``--policy-out``, ``--check-policy``) and ``synth --batch``. Whatever
arrives, the command answers (exit 0 or 1) or exits 2 with the error on the first line of
stderr; it never prints "internal error" or a traceback. A batch answers every line, and
the good lines mixed into it correctly. The search is derandomized: a failure reproduces.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
from unittest import mock

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from barrierplan.cli import main

FUZZ = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

WORD = {"prefix": [["a"]], "loop": [["a", "b"], []]}
SYSTEM = {
    "states": ["s0", "s1"],
    "initial": ["s0"],
    "inputs": ["go"],
    "transitions": [["s0", "go", "s1"], ["s1", "go", "s0"]],
    "labels": {"s1": [["t"]], "s0": [["a"], []]},
    "progress_groups": [{"inputs": ["go"], "states": ["s0"]}],
    "durations": {"s0": {"go": 1.5}, "s1": {"go": 2}},
}
POLICY = {
    "memory": ["m"],
    "initial_memory": "m",
    "decide": [["m", "s0", "go", "m"], ["m", "s1", "go", "m"]],
    "observe": [["m", ["t"], "m"], ["m", ["a"], "m"], ["m", [], "m"]],
}


def run(argv, stdin: bytes | None = None):
    """``main(argv)`` in-process: (exit code, stdout, stderr); stdin as bytes if given."""
    out, err = io.StringIO(), io.StringIO()
    stdin_stream = io.TextIOWrapper(io.BytesIO(stdin or b""), encoding="utf-8")
    with (
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        mock.patch.object(sys, "stdin", stdin_stream),
    ):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def assert_clean(code, out, err):
    assert "internal error" not in err and "Traceback" not in err, err
    assert code in (0, 1, 2), (code, err)
    if code == 2:
        first = err.splitlines()[0] if err else ""
        assert first.startswith("barrierplan") and ": error: " in first, err
        assert len(first) < 2000, first  # one readable line, whatever arrived
    return code


def as_argument(data: bytes) -> str:
    """What Python makes of these bytes as a command-line argument (no NUL in argv)."""
    return os.fsdecode(data.replace(b"\x00", b" "))


# --------------------------------------------------------------------------- strategies

json_leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.just(10**400),  # beyond a float
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["a", "t", "s0", "s1", "go", "m", "", "G a", "a U"]),
)
json_values = st.recursive(
    json_leaves,
    lambda children: st.one_of(
        st.lists(children, max_size=4),
        st.dictionaries(
            st.sampled_from(["prefix", "loop", "formula", "states", "x", "s0", "go", "m"]),
            children,
            max_size=4,
        ),
    ),
    max_leaves=12,
)


@st.composite
def mutated(draw, valid: dict):
    """``valid`` with one field (at any depth) replaced by a random JSON value."""
    doc = json.loads(json.dumps(valid))
    node = doc
    while True:
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        if not keys:
            return doc
        k = draw(st.sampled_from(keys))
        child = node[k]
        if isinstance(child, (dict, list)) and child and draw(st.booleans()):
            node = child
            continue
        node[k] = draw(json_values)
        return doc


def nested_json(depth: int, kind: str) -> bytes:
    if kind == "array":
        return b"[" * depth + b"]" * depth
    return b'{"a": ' * depth + b"1" + b"}" * depth


json_depths = st.sampled_from([3, 50, 499, 900, 1000, 3000, 20000])

documents = st.one_of(
    st.binary(max_size=120),  # random bytes
    st.builds(lambda v: json.dumps(v).encode(), json_values),
    st.builds(nested_json, json_depths, st.sampled_from(["array", "object"])),
    st.builds(  # a valid JSON text with a byte that is not UTF-8 somewhere
        lambda v, i, b: (lambda t: t[: i % (len(t) + 1)] + bytes([b]) + t[i % (len(t) + 1) :])(
            json.dumps(v).encode()
        ),
        json_values,
        st.integers(0, 200),
        st.integers(0x80, 0xFF),
    ),
)

TOKENS = [
    "a", "b", "t", "true", "0", "(", ")", "!", "F", "G", "<>", "[]", "&", "&&", "|", "||",
    "^", "xor", "->", "=>", "<->", "U", "W", "R", "V", "M", "X", '"q r"', '"', "$", "~", " ",
    "Fa", "aUb", "\t", "\n", "é", "\udcff",
]  # fmt: skip


def deep_formula(depth: int, shape: str) -> str:
    match shape:
        case "parens":
            return "(" * depth + "a" + ")" * depth
        case "nots":
            return "!" * depth + "a"
        case "FG":
            return "FG" * (depth // 2) + "a"
        case "unclosed":
            return "(" * depth + "a"
        case _:
            return f" {shape} ".join(["a", "b"] * (depth // 2) + ["a"])


shallow_formulas = st.one_of(
    st.lists(st.sampled_from(TOKENS), max_size=14).map(" ".join),
    st.lists(st.sampled_from(TOKENS), max_size=14).map("".join),
    st.binary(max_size=30).map(as_argument),
)
# Formulas of every depth for `ltl check` (checking a word is linear in the formula); for
# translation only depths that are fast to translate or beyond the limit (a 200-deep
# chain is legal but takes seconds to translate, which is cost, not robustness).
check_formulas = st.one_of(
    shallow_formulas,
    st.builds(
        deep_formula,
        st.sampled_from([1, 10, 199, 200, 201, 500, 1000, 3000]),
        st.sampled_from(["parens", "nots", "FG", "unclosed", "U", "R", "->", "&", "|", "xor"]),
    ),
)
translate_formulas = st.one_of(
    shallow_formulas,
    st.builds(deep_formula, st.sampled_from([1, 4, 9]), st.sampled_from(["nots", "U", "&", "|"])),
    st.builds(
        deep_formula,
        st.sampled_from([201, 1000, 3000]),
        st.sampled_from(["parens", "nots", "FG", "unclosed", "U", "W", "M", "->", "<->", "xor"]),
    ),
)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")

    def write(name: str, data: bytes) -> str:
        path = folder / name
        path.write_bytes(data)
        return str(path)

    write.folder = folder
    return write


# --------------------------------------------------------------------------- ltl


@FUZZ
@given(check_formulas, st.one_of(documents, st.builds(lambda d: json.dumps(d).encode(), mutated(WORD))))
def test_ltl_check(files, formula, word):
    code, out, err = run(["ltl", "check", formula, "--word", files("w.json", word)])
    if assert_clean(code, out, err) == 0:
        assert out in ("true\n", "false\n")


@FUZZ
@given(translate_formulas, st.sampled_from([[], ["--deterministic"], ["--format", "json"], ["--format", "dot"]]))
def test_ltl_translate(formula, options):
    assert_clean(*run(["ltl", "translate", formula, *options]))


@FUZZ
@given(translate_formulas)
def test_ltl_info(formula):
    code, out, err = run(["ltl", "info", formula])
    if assert_clean(code, out, err) == 0:
        assert json.loads(out)["formula"]


GOOD_CHECK = json.dumps({"formula": "G F a", "prefix": [], "loop": [["a"]]}).encode()

check_lines = st.one_of(
    documents,
    st.builds(lambda d: json.dumps(d).encode(), mutated(dict(WORD, formula="a U b"))),
    st.builds(
        lambda f: json.dumps({"formula": f, "loop": [["a"]]}).encode(), check_formulas
    ),
)


@FUZZ
@given(st.lists(check_lines, min_size=1, max_size=5), st.booleans())
def test_ltl_check_batch(files, lines, from_stdin):
    lines = [x.replace(b"\n", b" ") for x in lines]
    data = b"\n".join([GOOD_CHECK, *lines, GOOD_CHECK])
    source = "-" if from_stdin else files("batch.jsonl", data)
    code, out, err = run(["ltl", "check", "--batch", source], stdin=data if from_stdin else None)
    assert code == 0 and "internal error" not in err
    answers = [json.loads(x) for x in out.splitlines()]
    expected = [x for x in data.split(b"\n") if x.strip()]
    assert len(answers) == len(expected)
    assert answers[0] == answers[-1] == {"holds": True}
    for a in answers:
        assert set(a) in ({"holds"}, {"error"})
        if "error" in a:
            assert a["error"].startswith("line ") and "internal" not in a["error"]


# --------------------------------------------------------------------------- synth

systems = st.one_of(documents, st.builds(lambda d: json.dumps(d).encode(), mutated(SYSTEM)))


@FUZZ
@given(systems, st.one_of(translate_formulas, st.sampled_from(["GF t", "G !a & GF t", "F t"])),
       st.sampled_from([[], ["--verify"], ["--policy-out", "P"], ["--policy-out", "DIR"]]))
def test_synth(files, system, formula, options):
    options = [
        {"P": files("p.json", b""), "DIR": str(files.folder)}.get(x, x) for x in options
    ]
    code, out, err = run(["synth", files("sys.json", system), "--formula", formula, *options])
    if assert_clean(code, out, err) in (0, 1):
        assert out.splitlines()[0] in ("REALIZABLE", "UNREALIZABLE")


@FUZZ
@given(systems, st.one_of(documents, st.builds(lambda d: json.dumps(d).encode(), mutated(POLICY))))
def test_synth_check_policy(files, system, policy):
    code, out, err = run(
        ["synth", files("sys.json", system), "--formula", "GF t",
         "--check-policy", files("policy.json", policy)]
    )  # fmt: skip
    if assert_clean(code, out, err) in (0, 1):
        assert out.splitlines()[0] in ("VERIFIED", "REJECTED")


GOOD_SYNTH = json.dumps({"system": SYSTEM, "formula": "GF t"}).encode()

synth_lines = st.one_of(
    documents,
    st.builds(
        lambda s, f: json.dumps({"system": s, "formula": f}).encode(),
        mutated(SYSTEM),
        st.sampled_from(["GF t", "a U", "!" * 1000 + "t"]),
    ),
    st.builds(lambda f: json.dumps({"system": SYSTEM, "formula": f}).encode(), translate_formulas),
)


@FUZZ
@given(st.lists(synth_lines, min_size=1, max_size=4), st.booleans())
def test_synth_batch(files, lines, from_stdin):
    lines = [x.replace(b"\n", b" ") for x in lines]
    data = b"\n".join([GOOD_SYNTH, *lines, GOOD_SYNTH])
    source = "-" if from_stdin else files("batch.jsonl", data)
    code, out, err = run(["synth", "--batch", source], stdin=data if from_stdin else None)
    assert code == 0 and "internal error" not in err
    answers = [json.loads(x) for x in out.splitlines()]
    assert len(answers) == len([x for x in data.split(b"\n") if x.strip()])
    assert answers[0]["realizable"] is True and answers[-1] == answers[0]
    for a in answers:
        assert set(a) in ({"realizable", "winning_initial", "policy"}, {"error"})
        if "error" in a:
            assert a["error"].startswith("line ") and "internal" not in a["error"]


@FUZZ
@given(
    st.sampled_from(["ltl", "synth"]),
    st.lists(
        st.sampled_from(["check", "translate", "info", "--word", "--batch", "--format", "hoa",
                         "x", "--deterministic", "--verify", "-f", "--formula", "--check-policy",
                         "a", "--zzz", "-h", "G a"]),
        max_size=6,
    ),
)  # fmt: skip
def test_argument_errors(command, rest):
    code, out, err = run([command, *rest])
    assert_clean(code, out, err)
