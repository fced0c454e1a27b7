"""synthesize / Policy / CLI: statuses, diagnosis, warnings, time-to-reach, tables, JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest
from discrete_helpers import system

from barrierplan.cli import main
from barrierplan.discrete import (
    Policy,
    Status,
    TransitionSystem,
    UnusedPropositionWarning,
    synthesize,
    verify,
)
from barrierplan.errors import TransitionSystemError

MISSION = "G !obstacle & GF t1 & GF t2"


def corridor():
    """s0 - s1 - s2 with t1 at s0, t2 at s2, an obstacle reachable from s1."""
    return system(
        ["s0", "s1", "s2", "o"],
        ["s0"],
        ["left", "right", "crash"],
        [
            ("s0", "right", "s1"),
            ("s1", "right", "s2"),
            ("s1", "left", "s0"),
            ("s2", "left", "s1"),
            ("s1", "crash", "o"),
            ("o", "crash", "o"),
        ],
        {"s0": [["t1"]], "s2": [["t2"]], "o": [["obstacle"]]},
    )


def test_realizable_mission_and_verified_policy():
    ts = corridor()
    res = synthesize(ts, MISSION, verify=True)
    assert res.status is Status.REALIZABLE and res.realizable
    assert res.winning_initial == ("s0",) and res.losing_initial == ()
    assert res.diagnosis == ""
    assert verify(ts, MISSION, res.policy).ok
    assert res.stats["acceptance"] == "generalized_buchi"


def test_unrealizable_diagnosis_names_the_failing_conjunct():
    # t2 is shown only by s2, and only together with the obstacle: unreachable safely.
    ts = system(
        ["s0", "s1", "s2"],
        ["s0"],
        ["go", "back"],
        [("s0", "go", "s1"), ("s1", "go", "s2"), ("s1", "back", "s0"), ("s2", "back", "s1")],
        {"s0": [["t1"]], "s2": [["t2", "obstacle"]]},
    )
    res = synthesize(ts, MISSION)
    assert res.status is Status.UNREALIZABLE and res.policy is None
    assert res.losing_initial == ("s0",)
    lines = res.diagnosis.splitlines()
    assert lines[0].startswith("initial state(s) s0 cannot enforce")
    assert any("cannot be satisfied from s0 while G!obstacle holds" in ln and "t2" in ln for ln in lines), lines
    assert not any("GFt1" in ln and "cannot be satisfied" in ln for ln in lines)


def test_diagnosis_mentions_uncertain_targets():
    ts = system(["s0", "s1"], ["s0"], ["go"], [("s0", "go", "s1"), ("s1", "go", "s0")], {"s1": [["t"], []]})
    res = synthesize(ts, "GF t")
    assert not res.realizable
    assert "t is never certainly visible" in res.diagnosis


def test_unknown_proposition_warns():
    with pytest.warns(UnusedPropositionWarning, match="'t9'"):
        res = synthesize(corridor(), "GF t9")
    assert not res.realizable


def test_partial_winning_gives_a_policy_for_the_winning_initial_states():
    ts = corridor()
    d = ts.to_dict()
    d["initial"] = ["s0", "o"]
    ts2 = TransitionSystem.from_dict(d)
    res = synthesize(ts2, MISSION)
    assert res.status is Status.UNREALIZABLE
    assert res.winning_initial == ("s0",) and res.losing_initial == ("o",)
    assert verify(ts2, MISSION, res.policy, initial=(0,)).ok


def fork(durations):
    """From h to the target t: a short hop via a (slow) or a longer way via b1, b2 (fast)."""
    return system(
        ["h", "a", "b1", "b2", "t"],
        ["h"],
        ["short", "long", "go"],
        [
            ("h", "short", "a"),
            ("a", "go", "t"),
            ("h", "long", "b1"),
            ("b1", "go", "b2"),
            ("b2", "go", "t"),
            ("t", "go", "h"),
        ],
        {"t": [["t"]]},
        durations=durations,
    )


def test_fewest_steps_without_durations():
    res = synthesize(fork(None), "GF t")
    pol = res.policy
    m = pol.initial_memory
    assert pol.inputs[pol.decide(m, 0)[0]] == "short"


def test_least_time_with_durations():
    dur = {"h": {"short": 1.0, "long": 1.0}, "a": {"go": 10.0}, "b1": {"go": 1.0}, "b2": {"go": 1.0}, "t": {"go": 1.0}}
    ts = fork(dur)
    res = synthesize(ts, "GF t", verify=True)
    pol = res.policy
    assert pol.inputs[pol.decide(pol.initial_memory, 0)[0]] == "long"
    assert ts.to_dict()["durations"]["a"] == {"go": 10.0}


def test_policy_tables_and_json_round_trip():
    ts = corridor()
    pol = synthesize(ts, MISSION).policy
    assert pol.decide_input.dtype == np.int32 and pol.decide_input.shape == (pol.n_memory, ts.n_states)
    assert pol.observe_memory.shape == (pol.n_memory, len(pol.label_sets))
    with pytest.raises(ValueError):
        pol.decide_input[0, 0] = 1
    # table and method agree
    for m in range(pol.n_memory):
        for s in range(ts.n_states):
            d = pol.decide(m, s)
            assert (d is None) == (pol.decide_input[m, s] < 0)
    data = json.loads(json.dumps(pol.to_dict()))
    assert set(data) == {"memory", "initial_memory", "decide", "observe"}
    again = Policy.from_dict(data, ts)
    assert np.array_equal(again.decide_input, pol.decide_input)
    assert np.array_equal(again.observe_memory[:, : len(pol.label_sets)], pol.observe_memory)


@pytest.mark.parametrize(
    "patch, message",
    [
        ({"memory": []}, "non-empty list"),
        ({"initial_memory": "zz"}, "not in 'memory'"),
        ({"decide": [["q0_j0", "nowhere", "left", "q0_j0"]]}, "unknown state"),
        ({"decide": [["q0_j0", "s0", "fly", "q0_j0"]]}, "unknown input"),
        ({"extra": 1}, "unknown"),
    ],
)
def test_policy_json_validation(patch, message):
    ts = corridor()
    d = synthesize(ts, MISSION).policy.to_dict()
    d.update(patch)
    with pytest.raises(TransitionSystemError, match=message):
        Policy.from_dict(d, ts)


# ---------------------------------------------------------------------- CLI


def test_cli_realizable_writes_policy(tmp_path, capsys):
    sysf = tmp_path / "sys.json"
    sysf.write_text(corridor().to_json())
    out = tmp_path / "p.json"
    rc = main(["synth", str(sysf), "--formula", MISSION, "--policy-out", str(out), "--verify"])
    lines = capsys.readouterr().out.splitlines()
    assert rc == 0 and lines[0] == "REALIZABLE" and lines[1].startswith("verified")
    pol = Policy.from_dict(json.loads(out.read_text()), corridor())
    assert verify(corridor(), MISSION, pol).ok


def test_cli_unrealizable_exit_1_with_diagnosis(tmp_path, capsys):
    sysf = tmp_path / "sys.json"
    sysf.write_text(corridor().to_json())
    rc = main(["synth", str(sysf), "--formula", "G !obstacle & F (t1 & t2)"])
    lines = capsys.readouterr().out.splitlines()
    assert rc == 1 and lines[0] == "UNREALIZABLE" and "s0" in lines[1]


@pytest.mark.parametrize(
    "content, formula, message",
    [
        ("{\"states\": [", "GF t1", "malformed JSON"),
        (json.dumps({"states": ["a"], "initial": ["b"], "inputs": [], "transitions": []}), "GF t1", "initial state 'b'"),
        (None, "GF (t1", "unbalanced"),
    ],
)
def test_cli_bad_input_exit_2(tmp_path, capsys, content, formula, message):
    sysf = tmp_path / "sys.json"
    sysf.write_text(content if content is not None else corridor().to_json())
    rc = main(["synth", str(sysf), "--formula", formula])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and "Traceback" not in err


def test_cli_missing_file_exit_2(tmp_path, capsys):
    rc = main(["synth", str(tmp_path / "none.json"), "--formula", "GF t1"])
    assert rc == 2 and "cannot read" in capsys.readouterr().err


def test_cli_batch(tmp_path, capsys, monkeypatch):
    good = json.dumps({"system": corridor().to_dict(), "formula": MISSION})
    bad_formula = json.dumps({"system": corridor().to_dict(), "formula": "G ("})
    unreal = json.dumps({"system": corridor().to_dict(), "formula": "F (t1 & t2)"})
    f = tmp_path / "batch.jsonl"
    f.write_text("\n".join([good, "not json", bad_formula, '{"system": {}}', unreal]) + "\n")
    rc = main(["synth", "--batch", str(f)])
    out = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert rc == 0 and len(out) == 5
    assert out[0]["realizable"] is True and out[0]["winning_initial"] == ["s0"]
    assert verify(corridor(), MISSION, Policy.from_dict(out[0]["policy"], corridor())).ok
    assert "error" in out[1] and "error" in out[2] and "error" in out[3]
    assert out[4] == {"realizable": False, "winning_initial": [], "policy": None}


def test_cli_synth_does_not_import_jax(tmp_path):
    import subprocess
    import sys

    sysf = tmp_path / "sys.json"
    sysf.write_text(corridor().to_json())
    code = (
        "import sys; from barrierplan.cli import main; "
        f"rc = main(['synth', {str(sysf)!r}, '--formula', 'GF t1']); "
        "assert 'jax' not in sys.modules, 'synth imported JAX'; sys.exit(rc)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0] == "REALIZABLE"


# ---------------------------------------------------------------------- CLI: input that breaks things


def _first_error_line(err: str) -> str:
    first = err.splitlines()[0]
    assert first.startswith("barrierplan: error: ") and "internal error" not in err
    return first


def test_cli_system_file_not_utf8_or_nested_too_deep(tmp_path, capsys):
    sysf = tmp_path / "sys.json"
    text = corridor().to_json().encode()
    at = text.index(b"s1")
    sysf.write_bytes(text[:at] + b"\xc3\x28" + text[at + 2 :])
    assert main(["synth", str(sysf), "--formula", MISSION]) == 2
    first = _first_error_line(capsys.readouterr().err)
    assert str(sysf) in first and f"byte 0xc3 at byte offset {at}" in first
    sysf.write_text('{"states": ' + "[" * 50_000 + "]" * 50_000 + "}")
    assert main(["synth", str(sysf), "--formula", MISSION]) == 2
    assert "nests JSON arrays and objects 50001 levels deep" in _first_error_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    "patch, fragment",
    [
        ({"decide": {}}, "'decide' must be a list"),
        ({"observe": 5}, "'observe' must be a list"),
        ({"initial_memory": ["q0_j0"]}, "initial_memory ['q0_j0'] is not in 'memory'"),
        ({"decide": [["q0_j0", ["s0"], "left", "q0_j0"]]}, "must be [memory, state, input, memory]"),
        ({"observe": [["q0_j0", [["t1"]], "q0_j0"]]}, "must be [memory, [proposition names...], memory]"),
        ({"observe": [["q0_j0", {"t1": 1}, "q0_j0"]]}, "must be [memory, [proposition names...], memory]"),
    ],
)
def test_cli_check_policy_of_the_wrong_shape(tmp_path, capsys, patch, fragment):
    sysf, polf = tmp_path / "sys.json", tmp_path / "p.json"
    sysf.write_text(corridor().to_json())
    pol = synthesize(corridor(), MISSION).policy.to_dict()
    pol.update(patch)
    polf.write_text(json.dumps(pol))
    assert main(["synth", str(sysf), "--formula", MISSION, "--check-policy", str(polf)]) == 2
    first = _first_error_line(capsys.readouterr().err)
    assert fragment in first and str(polf) in first


@pytest.mark.parametrize(
    "patch, fragment",
    [
        ({"transitions": {}}, "'transitions' must be a list"),
        ({"states": {"s0": 1}}, "'states' must be a list of names, got dict {'s0': 1}"),
        ({"labels": {"s0": {"t1": 1}}}, "non-empty list of label sets"),
        ({"progress_groups": {}}, "'progress_groups' must be a list"),
        ({"durations": {"s0": {"right": -1.0}}}, "got -1.0;"),
        ({"durations": {"s0": {"right": 10**400}}}, "got inf;"),
    ],
)
def test_cli_system_of_the_wrong_shape(tmp_path, capsys, patch, fragment):
    data = corridor().to_dict()
    data.update(patch)
    sysf = tmp_path / "sys.json"
    sysf.write_text(json.dumps(data))
    assert main(["synth", str(sysf), "--formula", MISSION]) == 2
    first = _first_error_line(capsys.readouterr().err)
    assert fragment in first and "np." not in first


@pytest.mark.parametrize("where", ["dir", "no-parent"])
def test_cli_policy_out_is_checked_before_solving(tmp_path, capsys, where):
    sysf = tmp_path / "sys.json"
    sysf.write_text(corridor().to_json())
    out = tmp_path if where == "dir" else tmp_path / "missing" / "p.json"
    assert main(["synth", str(sysf), "--formula", MISSION, "--policy-out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # nothing was solved
    first = _first_error_line(captured.err)
    assert "--policy-out" in first and ("is a directory" in first or "does not exist" in first)


def test_cli_batch_answers_every_line_in_place(tmp_path):
    import subprocess
    import sys

    good = json.dumps({"system": corridor().to_dict(), "formula": MISSION}).encode()
    lines = [
        good,
        b"\xff" + good,  # not UTF-8
        b'{"system": ' + b"[" * 5000 + b"]" * 5000 + b', "formula": "a"}',
        json.dumps({"system": [], "formula": "a"}).encode(),
        json.dumps({"system": corridor().to_dict(), "formula": "!" * 1000 + "t1"}).encode(),
        json.dumps({"system": dict(corridor().to_dict(), transitions={}), "formula": "a"}).encode(),
        good,
    ]
    data = b"\n".join(lines)  # no final newline
    (tmp_path / "b.jsonl").write_bytes(data)
    for source, stdin in ((str(tmp_path / "b.jsonl"), None), ("-", data)):
        proc = subprocess.run(
            [sys.executable, "-m", "barrierplan", "synth", "--batch", source],
            input=stdin,
            capture_output=True,
            check=False,
        )
        assert proc.returncode == 0 and b"internal error" not in proc.stderr, proc.stderr
        out = [json.loads(x) for x in proc.stdout.decode().splitlines()]
        assert len(out) == len(lines)
        assert out[0]["realizable"] is True and out[-1] == out[0]
        assert out[1]["error"].startswith(f"line 2 is not UTF-8: byte 0xff at byte offset {len(good) + 1}")
        assert "nests JSON arrays and objects 5001 levels deep" in out[2]["error"]
        assert out[3]["error"].startswith("line 4: a transition system is a JSON object")
        assert out[4]["error"].startswith("line 5: the formula nests 1001 levels deep")
        assert out[5]["error"].startswith("line 6: 'transitions' must be a list")
