"""Hand-written automata and small system builders for the discrete-layer tests.

The automata are written by hand from the formula's meaning (they do not come from
barrierplan.ltl), so game/solver tests do not depend on the translator.
"""

from __future__ import annotations

from collections.abc import Callable

from barrierplan.discrete import TransitionSystem
from barrierplan.ltl.automata import AbstractAutomaton, Acceptance, AcceptanceKind, Edge


class FnAutomaton(AbstractAutomaton):
    """An automaton given by a Python function ``(state, letter) -> edges``."""

    def __init__(self, aps, initial, kind, count, fn: Callable, deterministic=True):
        self.aps = tuple(aps)
        self.initial = tuple(initial)
        self.acceptance = Acceptance(kind, count)
        self.is_deterministic = deterministic
        self._fn = fn

    def successors(self, state, letter):
        letter = frozenset(letter) & frozenset(self.aps)
        return tuple(Edge(t, frozenset(m)) for t, m in self._fn(state, letter))


GBA = AcceptanceKind.GENERALIZED_BUCHI
PARITY = AcceptanceKind.PARITY_MIN_EVEN


def safe_gf(avoid: str | None, targets: list[str]) -> FnAutomaton:
    """Deterministic TGBA of ``G !avoid & GF t1 & ... & GF tk`` (one state, blocks on avoid)."""
    aps = ([avoid] if avoid else []) + list(targets)

    def fn(q, L):
        if avoid and avoid in L:
            return []
        return [(0, {i for i, t in enumerate(targets) if t in L})]

    return FnAutomaton(aps, [0], GBA, len(targets), fn)


def safety(avoid: str) -> FnAutomaton:
    """``G !avoid`` as a generalized Büchi automaton with zero marks (blocking)."""
    return FnAutomaton([avoid], [0], GBA, 0, lambda q, L: [] if avoid in L else [(0, set())])


def eventually(p: str) -> FnAutomaton:
    """``F p``: state 0 waits, state 1 accepts forever (mark 0)."""

    def fn(q, L):
        if q == 1 or p in L:
            return [(1, {0})]
        return [(0, set())]

    return FnAutomaton([p], [0], GBA, 1, fn)


def fg(p: str) -> FnAutomaton:
    """``FG p`` as a deterministic min-even parity automaton: priority 2 on p, 1 on !p."""
    return FnAutomaton([p], [0], PARITY, 3, lambda q, L: [(0, {2 if p in L else 1})])


def system(states, initial, inputs, transitions, labels=None, groups=(), durations=None):
    return TransitionSystem.from_edges(states, initial, inputs, transitions, labels, groups, durations)


def not_gf_all(avoid: str | None, targets: list[str]) -> FnAutomaton:
    """Non-deterministic TGBA of ``!(G !avoid & GF t1 & ... & GF tk)``, written by hand.

    State 0 waits (any letter); on ``avoid`` it may jump to the accepting trap 1; for each
    target ``i`` it may jump to state ``2 + i``, which accepts (mark 0) while ``!ti`` holds.
    """
    aps = ([avoid] if avoid else []) + list(targets)

    def fn(q, L):
        if q == 0:
            out = [(0, set())]
            if avoid and avoid in L:
                out.append((1, {0}))
            out += [(2 + i, {0}) for i, t in enumerate(targets) if t not in L]
            return out
        if q == 1:
            return [(1, {0})]
        t = targets[q - 2]
        return [] if t in L else [(q, {0})]

    return FnAutomaton(aps, [0], GBA, 1, fn, deterministic=False)


def winning(ts, aut):
    from barrierplan.discrete import build_game, solve

    return tuple(bool(w) for w in solve(build_game(ts, aut)).winning_initial)
