"""TransitionSystem (and policy JSON): round trip, validation messages, dead-end warnings."""

import json
import re

import numpy as np
import pytest

from barrierplan.discrete import DeadEndWarning, Policy, TransitionSystem
from barrierplan.errors import TransitionSystemError

BASE = {
    "states": ["s0", "s1"],
    "initial": ["s0"],
    "inputs": ["go", "stay"],
    "transitions": [["s0", "go", "s1"], ["s1", "stay", "s1"], ["s0", "go", "s0"]],
    "labels": {"s0": [["p"], []], "s1": [["q"]]},
    "progress_groups": [{"inputs": ["go"], "states": ["s0"]}],
}


def test_contract_example_parses_and_round_trips():
    ts = TransitionSystem.from_dict(BASE)
    assert ts.states == ("s0", "s1") and ts.initial == (0,)
    assert ts.labels[0] == frozenset({frozenset({"p"}), frozenset()})
    assert ts.post[0][0, 1] and ts.post[0][0, 0] and not ts.post[1][0, 1]
    assert ts.progress_groups[0].inputs == frozenset({0})
    again = TransitionSystem.from_json(ts.to_json())
    assert again.to_dict() == ts.to_dict()
    assert sorted(map(tuple, ts.to_dict()["transitions"])) == sorted(map(tuple, BASE["transitions"]))


def test_missing_labels_show_only_the_empty_set():
    d = dict(BASE, labels={})
    ts = TransitionSystem.from_dict(d)
    assert ts.labels == (frozenset({frozenset()}),) * 2
    assert "labels" in ts.to_dict() and ts.to_dict()["labels"] == {}


def test_post_is_read_only():
    ts = TransitionSystem.from_dict(BASE)
    with pytest.raises(ValueError):
        ts.post[0].data[0] = False
    with pytest.raises(ValueError):
        ts.enabled[0, 0] = False


def test_durations_round_trip_and_validation():
    d = dict(BASE, durations={"s0": {"go": 2.5}, "s1": {"stay": 1.0}})
    ts = TransitionSystem.from_dict(d)
    assert ts.durations[0, 0] == 2.5 and np.isnan(ts.durations[0, 1])
    assert TransitionSystem.from_dict(ts.to_dict()).to_dict() == ts.to_dict()
    with pytest.raises(TransitionSystemError, match="positive finite"):
        TransitionSystem.from_dict(dict(BASE, durations={"s0": {"go": 2.5}}))
    with pytest.raises(TransitionSystemError, match="positive finite"):
        TransitionSystem.from_dict(dict(BASE, durations={"s0": {"go": -1}, "s1": {"stay": 1}}))


@pytest.mark.parametrize(
    "patch, message",
    [
        ({"transitions": [["s0", "go", "s9"]]}, "unknown state 's9'"),
        ({"transitions": [["s0", "fly", "s1"]]}, "unknown input 'fly'"),
        ({"transitions": [["s0", "go"]]}, "triple"),
        ({"initial": []}, "'initial' is empty"),
        ({"initial": ["nowhere"]}, "initial state 'nowhere'"),
        ({"states": ["s0", "s0"]}, "duplicate name 's0'"),
        ({"inputs": ["go", "go"]}, "duplicate name 'go'"),
        ({"labels": {"s0": "p"}}, "non-empty list of label sets"),
        ({"labels": {"s0": []}}, "non-empty list of label sets"),
        ({"labels": {"s0": ["p"]}}, "each label set must be a list"),
        ({"labels": {"s0": [[1]]}}, "non-empty strings"),
        ({"labels": {"zz": [[]]}}, "unknown state 'zz'"),
        ({"progress_groups": [{"inputs": ["go"]}]}, "exactly the keys"),
        ({"progress_groups": [{"inputs": ["up"], "states": ["s0"]}]}, "unknown input 'up'"),
        ({"progress_groups": [{"inputs": [], "states": ["s0"]}]}, "at least one input"),
        ({"colour": "red"}, "unknown key"),
    ],
)
def test_validation_names_the_problem(patch, message):
    with pytest.raises(TransitionSystemError, match=message):
        TransitionSystem.from_dict(dict(BASE, **patch))


def test_missing_key_and_malformed_json():
    d = dict(BASE)
    del d["inputs"]
    with pytest.raises(TransitionSystemError, match="missing the key 'inputs'"):
        TransitionSystem.from_dict(d)
    with pytest.raises(TransitionSystemError, match="malformed JSON"):
        TransitionSystem.from_json("{\"states\": [")
    with pytest.raises(TransitionSystemError, match="JSON object"):
        TransitionSystem.from_json(json.dumps([1, 2]))


def test_dead_end_warns():
    d = dict(BASE, transitions=[["s0", "go", "s1"]])
    with pytest.warns(DeadEndWarning, match="'s1'"):
        ts = TransitionSystem.from_dict(d)
    assert not ts.enabled[1].any()


def test_numpy_values_in_messages_are_plain_numbers():
    ts = TransitionSystem.from_dict(BASE)
    durations = np.ones((ts.n_states, ts.n_inputs))
    durations[0, 0] = -1.0
    posts = tuple(m.copy() for m in ts.post)
    with pytest.raises(TransitionSystemError) as info:
        TransitionSystem(ts.states, ts.initial, ts.inputs, posts, ts.labels, durations=durations)
    assert "got -1.0;" in str(info.value) and "np.float64" not in str(info.value)


def test_an_integer_duration_beyond_float_is_refused_clearly():
    d = dict(BASE, durations={"s0": {"go": 10**400}, "s1": {"stay": 1}})
    with pytest.raises(TransitionSystemError, match="positive finite number of seconds, got inf;"):
        TransitionSystem.from_dict(d)


def test_long_values_are_cut_in_messages():
    with pytest.raises(TransitionSystemError) as info:
        TransitionSystem.from_dict(dict(BASE, transitions=[["s0", "go", "s1" * 10_000, "x"]]))
    assert len(str(info.value)) < 300


POLICY = {"memory": ["m"], "initial_memory": "m", "decide": [["m", "s0", "go", "m"]], "observe": []}


@pytest.mark.parametrize(
    "patch, message",
    [
        ({"decide": {}}, "'decide' must be a list of entries, got {}"),
        ({"observe": {"m": 1}}, "'observe' must be a list of entries"),
        ({"observe": 5}, "'observe' must be a list of entries, got 5"),
        ({"memory": {"m": 1}}, "'memory' must be a non-empty list of names"),
        ({"initial_memory": ["m"]}, "initial_memory ['m'] is not in 'memory'"),
        ({"decide": [["m", ["s0"], "go", "m"]]}, "must be [memory, state, input, memory]"),
        ({"decide": [{"m": "s0"}]}, "must be [memory, state, input, memory]"),
        ({"observe": [["m", [["p"]], "m"]]}, "must be [memory, [proposition names"),
        ({"observe": [["m", {"p": 1}, "m"]]}, "must be [memory, [proposition names"),
        ({"observe": [[["m"], ["p"], "m"]]}, "must be [memory, [proposition names"),
    ],
)
def test_policy_json_of_the_wrong_shape(patch, message):
    ts = TransitionSystem.from_dict(BASE)
    assert Policy.from_dict(POLICY, ts).decide(0, 0) == (0, 0)
    with pytest.raises(TransitionSystemError, match=re.escape(message)):
        Policy.from_dict(dict(POLICY, **patch), ts)
