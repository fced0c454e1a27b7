"""Certificates and cross-checks on seeded random cases.

1. Every policy ``synthesize`` returns passes the independent model check ``verify``
   (closed loop x TGBA of the negated mission, fair-cycle search) — on random systems with
   non-deterministic labels, non-deterministic transitions and progress groups, and missions
   from the robotic patterns and random LTL\\X.
2. Every "losing" answer is confirmed by exhaustive search over the policies whose memory is
   the mission's deterministic automaton (positional on the product): for Büchi-type and
   parity missions such policies are complete (the system's objective, with the fairness
   disjunct, is a Rabin condition), so the search decides realizability exactly and both
   directions are checked; for generalized Büchi missions with several marks a losing answer
   must at least have no such policy.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from random_cases import PATTERNS, random_formula, random_system

from barrierplan import ltl
from barrierplan.discrete import Policy, synthesize, verify
from barrierplan.errors import SolverError


def _quiet_synthesize(ts, f):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # propositions no random state shows
        return synthesize(ts, f, diagnose=False)


def _check_policies(seed: int, n: int) -> tuple[int, int]:
    rng = np.random.default_rng(seed)
    checked = realizable = 0
    for i in range(n):
        ts = random_system(rng, int(rng.integers(2, 6)), int(rng.integers(1, 4)))
        f = PATTERNS[i % len(PATTERNS)] if i % 2 else random_formula(rng)
        res = _quiet_synthesize(ts, f)
        if res.policy is None:
            continue
        win = tuple(ts.state_index[s] for s in res.winning_initial)
        v = verify(ts, f, res.policy, initial=win)
        assert v.ok, (f, ts.to_dict(), v.reason, v.prefix, v.loop)
        # the JSON form is the same policy
        again = Policy.from_dict(res.policy.to_dict(), ts)
        assert verify(ts, f, again, initial=win).ok
        checked += 1
        realizable += res.realizable
    return checked, realizable


@pytest.mark.parametrize("seed", range(4))
def test_random_policies_pass_the_independent_check(seed):
    checked, _ = _check_policies(seed, 250)
    assert checked > 50  # the generator must produce plenty of winning cases


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(100, 110))
def test_random_policies_pass_the_independent_check_many(seed):
    _check_policies(seed, 1000)


# ---------------------------------------------------------------------- exhaustive search


def _automaton_memory(ts, f):
    """The deterministic automaton's reachable states on the system's letters, and its moves."""
    f = ltl.parse(f)
    props = ltl.propositions(f)
    letters = sorted({L & props for h in ts.labels for L in h}, key=sorted)
    d = ltl.determinize(f, letters=letters)
    aps = frozenset(d.aps)
    seen, todo, delta = {d.initial[0]}, [d.initial[0]], {}
    labels = sorted({L for h in ts.labels for L in h}, key=sorted)
    while todo:
        q = todo.pop()
        for L in labels:
            (e,) = d.successors(q, L & aps)
            delta[(q, L)] = e.target
            if e.target not in seen:
                seen.add(e.target)
                todo.append(e.target)
    return d, sorted(seen), labels, delta


def _exists_positional_policy(ts, f, s0, limit=400):
    """Search all policies with memory = automaton state; ``None`` if too many."""
    d, qs, labels, delta = _automaton_memory(ts, f)
    slots = [(q, s) for q in qs for s in range(ts.n_states)]
    options = [np.flatnonzero(ts.enabled[s]).tolist() for _, s in slots]
    if np.prod([len(o) for o in options], dtype=float) > limit:
        return None
    name = {q: f"q{q}" for q in qs}
    observe = [[name[q], sorted(L), name[delta[(q, L)]]] for q in qs for L in labels]
    neg = ltl.translate(ltl.negate(ltl.parse(f)))
    for pick in itertools.product(*options):
        pol = Policy.from_dict(
            {
                "memory": [name[q] for q in qs],
                "initial_memory": name[d.initial[0]],
                "decide": [[name[q], ts.states[s], ts.inputs[u], name[q]] for (q, s), u in zip(slots, pick, strict=True)],
                "observe": observe,
            },
            ts,
        )
        if verify(ts, None, pol, initial=(s0,), negated_automaton=neg).ok:
            return True
    return False


def _is_positional_complete(ts, f) -> bool:
    d, *_ = _automaton_memory(ts, f)
    kind = d.acceptance.kind
    return kind is ltl.automata.AcceptanceKind.PARITY_MIN_EVEN or d.acceptance.count <= 1


def _exhaustive(seed: int, n: int):
    rng = np.random.default_rng(seed)
    done = 0
    for i in range(n):
        ts = random_system(rng, int(rng.integers(2, 4)), int(rng.integers(1, 3)), props=("p", "q"), p_group=0.4)
        f = (PATTERNS[i % len(PATTERNS)] if i % 3 else random_formula(rng, props=("p", "q"), depth=2)).replace("o", "q")
        try:
            res = _quiet_synthesize(ts, f)
        except SolverError:
            continue
        exact = _is_positional_complete(ts, f)
        for s0 in ts.initial:
            ours = ts.states[s0] in res.winning_initial
            if ours and not exact:
                continue
            found = _exists_positional_policy(ts, f, s0)
            if found is None:
                continue
            done += 1
            if ours:
                assert found, (f, ts.to_dict(), ts.states[s0])
            else:
                assert not found, ("a policy exists although synthesize says losing", f, ts.to_dict(), ts.states[s0])
    return done


@pytest.mark.parametrize("seed", range(3))
def test_losing_answers_have_no_policy(seed):
    assert _exhaustive(seed, 100) > 60


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(200, 206))
def test_losing_answers_have_no_policy_many(seed):
    _exhaustive(seed, 300)


PARITY_MISSIONS = ["FG p", "FG p | GF q", "FG !o & GF p", "F G (p | q)", "GF p -> FG q", "FG p & G !o"]


@pytest.mark.parametrize("seed", range(2))
def test_parity_with_progress_groups(seed):
    """Parity missions on systems that all have a progress group: policies verify, and losing
    answers are confirmed by the exhaustive positional search (exact for parity)."""
    rng = np.random.default_rng(1000 + seed)
    policies = confirmed = parity = 0
    for i in range(60):
        ts = random_system(rng, int(rng.integers(2, 4)), int(rng.integers(1, 3)), props=("p", "q", "o"), p_group=1.0)
        f = PARITY_MISSIONS[i % len(PARITY_MISSIONS)]
        res = _quiet_synthesize(ts, f)
        parity += res.stats["acceptance"] == "parity_min_even"
        if res.policy is not None:
            win = tuple(ts.state_index[s] for s in res.winning_initial)
            assert verify(ts, f, res.policy, initial=win).ok, (f, ts.to_dict())
            policies += 1
        for s0 in ts.initial:
            found = _exists_positional_policy(ts, f, s0)
            if found is not None:
                assert found == (ts.states[s0] in res.winning_initial), (f, ts.to_dict(), ts.states[s0])
                confirmed += 1
    assert policies > 10 and confirmed > 20 and parity > 30
