"""Games on Emerson–Lei automata (Streett missions such as genltl's gh-r).

``determinize`` gives ``(GF p1 | FG p2) & (GF p2 | FG p3) & ...`` a one-state automaton with
a Streett condition; ``build_game`` plays it as the parity automaton of the condition's
Zielonka tree. Cross-checks on seeded random systems (non-deterministic labels and
transitions, progress groups):

* the realizability answer equals the one from Safra's parity automaton for the same
  mission (a different automaton, a different game: only the answer is shared);
* every policy passes the independent model check ``verify`` (closed loop × TGBA of ¬φ);
* a losing answer has no policy whose memory is the automaton's state (exhaustive).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from random_cases import random_system
from test_cross_check import _exists_positional_policy

from barrierplan import ltl
from barrierplan.discrete import build_game, synthesize, verify
from barrierplan.ltl.automata import AcceptanceKind, ExplicitAutomaton, explore, prune
from barrierplan.ltl.determinize import _degeneralize, _safra, minimize
from barrierplan.ltl.emerson_lei import ZielonkaParity
from barrierplan.ltl.simulation import reduce_by_simulation

MISSIONS = [
    "(GF p | FG q) & (GF q | FG o)",
    "(GF p | FG q) & (GF q | FG o) & (GF o | FG p)",
    "(GF p | FG !q) & (GF q | FG !p)",
    "(GF p | FG q) & (GF o | FG !q) & G !(p & o)",
    "(GF p | FG q) & GF o",
    "((GF p | FG q) & (GF q | FG p)) | FG o",
]


def _letters(ts, f):
    props = ltl.propositions(f)
    return sorted({L & props for h in ts.labels for L in h}, key=sorted)


def _safra_dpa(f, letters):
    """Safra–Piterman's parity automaton for ``f`` (the path determinize took before)."""
    tgba = ltl.translate(f)
    alphabet = tuple(dict.fromkeys(frozenset(x) & frozenset(tgba.aps) for x in letters))
    ex = reduce_by_simulation(prune(explore(tgba, alphabet)))
    succ, init, order = _degeneralize(ex)
    dpa = _safra(succ, init, alphabet, len(order), 100_000)
    return minimize(ExplicitAutomaton(tgba.aps, dpa.initial, dpa.acceptance, dpa.edges, alphabet, dpa.names))


def _quiet(ts, f, automaton=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # propositions no random state shows
        return synthesize(ts, f, automaton=automaton, diagnose=False)


@pytest.mark.parametrize("seed", range(3))
def test_streett_games_agree_with_safra_and_verify(seed):
    rng = np.random.default_rng(4200 + seed)
    el_games = realizable = losing = confirmed = 0
    for i in range(45):
        ts = random_system(rng, int(rng.integers(2, 6)), int(rng.integers(1, 4)), props=("p", "q", "o"))
        f = ltl.parse(MISSIONS[i % len(MISSIONS)])
        letters = _letters(ts, f)
        d = ltl.determinize(f, letters=letters)
        el_games += d.acceptance.kind is AcceptanceKind.EMERSON_LEI
        ours = _quiet(ts, f)
        safra = _quiet(ts, f, automaton=_safra_dpa(f, letters))
        assert ours.winning_initial == safra.winning_initial, (MISSIONS[i % len(MISSIONS)], ts.to_dict())
        if ours.policy is not None:
            win = tuple(ts.state_index[s] for s in ours.winning_initial)
            v = verify(ts, f, ours.policy, initial=win)
            assert v.ok, (MISSIONS[i % len(MISSIONS)], ts.to_dict(), v.reason)
            realizable += 1
        for s0 in ts.initial:
            if ts.states[s0] in ours.winning_initial:
                continue
            losing += 1
            found = _exists_positional_policy(ts, ltl.to_string(f), s0, limit=200)
            if found is not None:
                assert not found, (MISSIONS[i % len(MISSIONS)], ts.to_dict(), ts.states[s0])
                confirmed += 1
    assert el_games > 20 and realizable > 5 and losing > 5 and confirmed > 3


def test_the_game_plays_the_zielonka_parity_automaton():
    ts = random_system(np.random.default_rng(3), 4, 2, props=("p", "q", "o"), p_group=0.0)
    f = ltl.parse(MISSIONS[1])
    d = ltl.determinize(f, letters=_letters(ts, f))
    assert d.acceptance.kind is AcceptanceKind.EMERSON_LEI and d.num_states == 1
    game = build_game(ts, d)
    assert isinstance(game.automaton, ZielonkaParity) and game.parity
    assert game.automaton.base is d
    assert game.n_marks <= game.automaton.tree.max_priority + 1
