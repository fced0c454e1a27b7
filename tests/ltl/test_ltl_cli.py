"""`barrierplan ltl` per docs/formats.md: check (single and batch), translate, info, bad input."""

import json
import subprocess
import sys

import pytest

from barrierplan.cli import main

MISSION = "G !obstacle & GF t1 & GF t2 & GF t3"


@pytest.fixture
def word(tmp_path):
    def make(prefix, loop):
        p = tmp_path / "w.json"
        p.write_text(json.dumps({"prefix": prefix, "loop": loop}))
        return str(p)

    return make


def test_check_true_and_false(word, capsys):
    w = word([["obstacle"]], [["t1"], ["t2", "t3"]])
    assert main(["ltl", "check", "GF t1 & GF t3", "--word", w]) == 0
    assert capsys.readouterr().out == "true\n"
    assert main(["ltl", "check", MISSION, "--word", w]) == 0  # "false" is an answer too
    assert capsys.readouterr().out == "false\n"


@pytest.mark.parametrize(
    "formula, fragment",
    [
        ("a U X b", "next operator X is not allowed"),
        ("(a & b", "unbalanced parentheses"),
        ("a b", "expected a binary operator"),
        ("", "empty formula"),
        ("a # b", "unknown character"),
    ],
)
def test_bad_formula_exits_2_with_caret(word, capsys, formula, fragment):
    assert main(["ltl", "check", formula, "--word", word([], [[]])]) == 2
    err = capsys.readouterr().err
    assert err.startswith("barrierplan: error: ") and fragment in err
    if formula:
        assert "^" in err.splitlines()[-1]


def test_bad_word_exits_2(tmp_path, capsys):
    p = tmp_path / "w.json"
    p.write_text('{"prefix": [], "loop": []}')
    assert main(["ltl", "check", "a", "--word", str(p)]) == 2
    assert "loop must be non-empty" in capsys.readouterr().err
    p.write_text("{not json")
    assert main(["ltl", "check", "a", "--word", str(p)]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    assert main(["ltl", "check", "a", "--word", str(tmp_path / "missing.json")]) == 2


def test_batch_goes_on_after_bad_lines(tmp_path, capsys):
    lines = [
        {"formula": "GF a", "prefix": [], "loop": [["a"], []]},
        "this is not json",
        {"formula": "a U X b", "prefix": [], "loop": [[]]},
        {"formula": "F b", "prefix": [["a"]], "loop": [[]]},
        {"formula": "a", "prefix": [], "loop": []},
        {"formula": "a W b", "prefix": [], "loop": [["a"]]},
    ]
    p = tmp_path / "batch.jsonl"
    p.write_text("\n".join(x if isinstance(x, str) else json.dumps(x) for x in lines) + "\n")
    code = main(["ltl", "check", "--batch", str(p)])
    out = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert len(out) == 6
    assert out[0] == {"holds": True}
    assert "error" in out[1]
    assert "next operator X" in out[2]["error"]
    assert out[3] == {"holds": False}
    assert "loop must be non-empty" in out[4]["error"]
    assert out[5] == {"holds": True}
    assert code == 0  # every line was answered (errors in place), as synth --batch


def test_batch_from_stdin():
    proc = subprocess.run(
        [sys.executable, "-m", "barrierplan", "ltl", "check", "--batch", "-"],
        input=json.dumps({"formula": "G a", "prefix": [], "loop": [["a"]]}) + "\n",
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0 and json.loads(proc.stdout) == {"holds": True}


def test_translate_formats(capsys):
    assert main(["ltl", "translate", MISSION]) == 0
    hoa = capsys.readouterr().out
    assert hoa.startswith("HOA: v1") and "States: 1" in hoa and "generalized-Buchi 3" in hoa
    assert main(["ltl", "translate", MISSION, "--deterministic"]) == 0
    hoa = capsys.readouterr().out
    assert "States: 2" in hoa and "deterministic" in hoa and "complete" in hoa
    assert main(["ltl", "translate", "FG a", "--deterministic", "--format", "json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["deterministic"] and js["acceptance"]["kind"] == "parity_min_even"
    assert main(["ltl", "translate", "a U b", "--format", "dot"]) == 0
    assert capsys.readouterr().out.startswith("digraph")


def test_info(capsys):
    assert main(["ltl", "info", MISSION]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["class"] == "recurrence"
    assert info["propositions"] == ["obstacle", "t1", "t2", "t3"]
    assert info["tgba"]["states"] == 1 and info["tgba"]["deterministic"]
    assert info["deterministic"]["acceptance"] == "generalized_buchi"


def test_ltl_does_not_import_jax():
    code = (
        "import sys; from barrierplan.cli import main; "
        "main(['ltl', 'info', 'G(a -> F b)']); "
        "assert 'jax' not in sys.modules, 'ltl imported jax'"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr


# ---------------------------------------------------------------------- input that breaks things


def _one_line_error(err: str) -> str:
    first = err.splitlines()[0]
    assert first.startswith("barrierplan: error: ") and "internal error" not in err
    return first


def test_word_file_with_bytes_that_are_not_utf8(tmp_path, capsys):
    p = tmp_path / "w.json"
    p.write_bytes(b'{"prefix": [], "loop": [["\xff"]]}')
    assert main(["ltl", "check", "a", "--word", str(p)]) == 2
    first = _one_line_error(capsys.readouterr().err)
    assert str(p) in first and "byte 0xff at byte offset 26" in first


def test_word_file_nested_too_deep(tmp_path, capsys):
    p = tmp_path / "w.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    assert main(["ltl", "check", "a", "--word", str(p)]) == 2
    assert "nests JSON arrays and objects 100000 levels deep" in _one_line_error(capsys.readouterr().err)


@pytest.mark.parametrize(
    "word, fragment",
    [
        ({"prefix": {}, "loop": [["a"]]}, "prefix must be a list of letters"),
        ({"prefix": [], "loop": {"a": 1}}, "loop must be a list of letters"),
        ({"prefix": [{"a": 1}], "loop": [["a"]]}, "prefix[0] must be a list of proposition names"),
        ({"prefix": [], "loop": [[-1.0]]}, "loop[0] contains -1.0"),
        ([["a"]], "expected an object"),
        ({"prefix": [], "loop": [["a"]], "prefx": []}, "unknown keys ['prefx']"),
    ],
)
def test_word_of_the_wrong_shape(tmp_path, capsys, word, fragment):
    p = tmp_path / "w.json"
    p.write_text(json.dumps(word))
    assert main(["ltl", "check", "a", "--word", str(p)]) == 2
    first = _one_line_error(capsys.readouterr().err)
    assert fragment in first and str(p) in first


def test_batch_answers_bad_bytes_deep_json_and_bad_shapes_in_place(tmp_path):
    good = json.dumps({"formula": "G a", "prefix": [], "loop": [["a"]]}).encode()
    lines = [
        good,
        b'{"formula": "a", "loop": [["\xff\xfe"]]}',  # not UTF-8
        b"[" * 5000 + b"]" * 5000,  # nested beyond the JSON reader
        json.dumps({"formula": "a", "prefix": {}, "loop": [["a"]]}).encode(),
        json.dumps({"formula": "!" * 1000 + "a", "loop": [["a"]]}).encode(),  # deep: works
        json.dumps({"formula": " U ".join(["a"] * 1000), "loop": [[]]}).encode(),
        b"[]",
        b"1" * 5000,  # an integer Python refuses to convert
        good,
    ]
    data = b"\n".join(lines) + b"\n"
    (tmp_path / "b.jsonl").write_bytes(data)
    for source, stdin in ((str(tmp_path / "b.jsonl"), None), ("-", data)):
        proc = subprocess.run(
            [sys.executable, "-m", "barrierplan", "ltl", "check", "--batch", source],
            input=stdin,
            capture_output=True,
            check=False,
        )
        assert proc.returncode == 0, proc.stderr
        out = [json.loads(x) for x in proc.stdout.decode().splitlines()]
        assert len(out) == len(lines)
        assert out[0] == out[-1] == {"holds": True}
        offset = len(good) + 1 + data.split(b"\n")[1].index(b"\xff")
        assert out[1]["error"].startswith("line 2 is not UTF-8: byte 0xff")
        assert f"byte offset {offset} of the file" in out[1]["error"]
        assert "nests JSON arrays and objects 5000 levels deep" in out[2]["error"]
        assert out[3]["error"].startswith("line 4: prefix must be a list")
        assert out[4] == {"holds": True}
        assert out[5] == {"holds": False}
        assert "expected {" in out[6]["error"] and "got an array" in out[6]["error"]
        assert out[7]["error"].startswith("line 8") and "internal" not in out[7]["error"]
        assert b"internal error" not in proc.stderr


def test_formula_argument_with_bytes_that_are_not_utf8():
    proc = subprocess.run(
        [sys.executable, "-m", "barrierplan", "ltl", "translate", b'a & "\xff"'],
        capture_output=True,
        check=False,
    )
    assert proc.returncode == 2
    err = proc.stderr.decode()
    assert err.count("\n") == 1 and "not UTF-8: byte 0xff at byte offset 5" in err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["ltl", "check", "a", "--wrd", "w.json"], "unrecognized arguments: --wrd w.json"),
        (["ltl", "translate"], "the following arguments are required: formula"),
        (["ltl", "translate", "a", "--format", "svg"], "invalid choice: 'svg'"),
        (["ltl"], "the following arguments are required: ACTION"),
    ],
)
def test_argument_errors_come_first(argv, fragment, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    first = capsys.readouterr().err.splitlines()[0]
    assert first.startswith("barrierplan") and ": error: " in first and fragment in first
    assert "--help" in first
