"""Hypothesis properties: monotonicity of the fixpoints in what the environment may do.

Giving the environment more choice (another label set in some h(s), another successor)
can only shrink the winning initial states; restricting it (a progress group, a removed
successor) can only grow them. The attractor is monotone in its goal edges.
"""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from random_cases import PATTERNS, random_system

from barrierplan.discrete import TransitionSystem, attractor, build_game, synthesize
from barrierplan.ltl import determinize, parse

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True)


def _win(ts, f):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return set(synthesize(ts, f, diagnose=False).winning_initial)


def _case(seed):
    rng = np.random.default_rng(seed)
    ts = random_system(rng, int(rng.integers(2, 6)), int(rng.integers(1, 4)), p_group=0.0)
    return rng, ts, PATTERNS[int(rng.integers(len(PATTERNS)))]


@SETTINGS
@given(st.integers(0, 10**9))
def test_more_label_sets_never_help(seed):
    rng, ts, f = _case(seed)
    d = ts.to_dict()
    s = ts.states[int(rng.integers(ts.n_states))]
    extra = [p for p in ("p", "q", "o") if rng.random() < 0.5]
    d["labels"][s] = sorted(d["labels"].get(s, [[]]) + [extra])
    assert _win(TransitionSystem.from_dict(d), f) <= _win(ts, f)


@SETTINGS
@given(st.integers(0, 10**9))
def test_progress_groups_never_hurt(seed):
    rng, ts, f = _case(seed)
    d = ts.to_dict()
    d["progress_groups"] = [
        {
            "inputs": [u for u in ts.inputs if rng.random() < 0.6] or [ts.inputs[0]],
            "states": [s for s in ts.states if rng.random() < 0.5] or [ts.states[0]],
        }
    ]
    assert _win(TransitionSystem.from_dict(d), f) >= _win(ts, f)


@SETTINGS
@given(st.integers(0, 10**9))
def test_fewer_successors_never_hurt(seed):
    rng, ts, f = _case(seed)
    trans = ts.to_dict()["transitions"]
    pairs = {}
    for i, (a, u, _) in enumerate(trans):
        pairs.setdefault((a, u), []).append(i)
    multi = [v for v in pairs.values() if len(v) > 1]
    if not multi:
        return
    drop = multi[int(rng.integers(len(multi)))][0]
    d = ts.to_dict()
    d["transitions"] = [t for i, t in enumerate(trans) if i != drop]
    assert _win(TransitionSystem.from_dict(d), f) >= _win(ts, f)


@SETTINGS
@given(st.integers(0, 10**9))
def test_attractor_is_monotone_in_its_goal(seed):
    rng, ts, _ = _case(seed)
    f = parse("G !o & GF p & GF q")
    game = build_game(ts, determinize(f, letters=[L & {"o", "p", "q"} for h in ts.labels for L in h]))
    small = rng.random(game.n_edges) < 0.2
    big = small | (rng.random(game.n_edges) < 0.2)
    allowed = np.ones(game.n_vertices, dtype=bool)
    a, b = attractor(game, allowed, small), attractor(game, allowed, big)
    assert not (a.inside & ~b.inside).any()
    # ranks certify the strategy: each chosen move is good or goes strictly down
    for p in np.flatnonzero(a.inside):
        c = a.choice[p]
        for e in range(game.edge_ptr[c], game.edge_ptr[c + 1]):
            t = game.edge_target[e]
            assert small[e] or (a.inside[t] and a.rank[t] < a.rank[p])


def _naive_values(game, ok, good, dur):
    """Plain Bellman iteration of the min-max time-to-reach game (reference)."""
    V = np.full(game.n_vertices, np.inf)
    for _ in range(game.n_vertices + 2):
        new = np.full_like(V, np.inf)
        for c in range(game.n_choices):
            p = game.choice_owner[c]
            if not ok[p]:
                continue
            es = range(game.edge_ptr[c], game.edge_ptr[c + 1])
            worst = max(0.0 if good[e] else V[game.edge_target[e]] for e in es)
            new[p] = min(new[p], dur[c] + worst)
        if np.array_equal(new, V):
            break
        V = new
    return V


@SETTINGS
@given(st.integers(0, 10**9), st.booleans())
def test_time_to_reach_choice_is_optimal(seed, deterministic):
    from barrierplan.discrete.policy import _timed_choice

    rng = np.random.default_rng(seed)
    ts = random_system(rng, int(rng.integers(2, 7)), int(rng.integers(1, 4)), p_group=0.0,
                       p_second=0.0 if deterministic else 0.4)
    d = ts.to_dict()
    d["durations"] = {s: {u: float(rng.integers(1, 9)) for u in row} for s, row in
                      _enabled_names(ts).items()}
    ts = TransitionSystem.from_dict(d)
    f = parse("GF p & GF q")
    game = build_game(ts, determinize(f, letters=[L & {"p", "q"} for h in ts.labels for L in h]))
    bits = game.edge_acc
    for i in range(game.n_marks):
        good = ((bits >> i) & 1).astype(bool)
        att = attractor(game, np.ones(game.n_vertices, bool), good)
        ok = att.inside & (att.group < 0)
        V = _naive_values(game, ok, good, game.choice_duration)
        choice = _timed_choice(game, att, good)
        for p in np.flatnonzero(ok & np.isfinite(V)):
            c = choice[p]
            es = range(game.edge_ptr[c], game.edge_ptr[c + 1])
            val = game.choice_duration[c] + max(0.0 if good[e] else V[game.edge_target[e]] for e in es)
            assert val == V[p]


def _enabled_names(ts):
    return {
        ts.states[s]: [ts.inputs[u] for u in np.flatnonzero(ts.enabled[s])]
        for s in range(ts.n_states)
        if ts.enabled[s].any()
    }


@SETTINGS
@given(st.integers(0, 10**9), st.booleans())
def test_search_attractor_equals_counter_attractor(seed, deterministic):
    rng = np.random.default_rng(seed)
    ts = random_system(rng, int(rng.integers(2, 8)), int(rng.integers(1, 4)), p_group=0.0,
                       p_second=0.0 if deterministic else 0.3, p_nondet_label=0.2)
    f = parse("G !o & GF p & GF q")
    game = build_game(ts, determinize(f, letters=[L & {"o", "p", "q"} for h in ts.labels for L in h]))
    good = rng.random(game.n_edges) < 0.3
    allowed = rng.random(game.n_vertices) < 0.9
    target = rng.random(game.n_vertices) < 0.1
    a = attractor(game, allowed, good, target)
    b = attractor(game, allowed, good, target, method="counters")
    assert np.array_equal(a.inside, b.inside)
    assert np.array_equal(a.rank, b.rank)
    for p in np.flatnonzero(a.inside & ~(target & allowed)):
        c = a.choice[p]
        assert game.choice_owner[c] == p
        for e in range(game.edge_ptr[c], game.edge_ptr[c + 1]):
            t = game.edge_target[e]
            assert good[e] or (a.inside[t] and a.rank[t] < a.rank[p])
