r"""Synthesis entry point: mission + transition system → status, policy and diagnosis.

``synthesize`` determinizes the mission on the letters the system can show
(``ltl.determinize``), builds the product game (non-deterministic labels with stuttering,
paper Sections II-D/II-E), solves it (generalized Büchi fixpoint or Zielonka, both with the
progress-group fairness) and extracts a finite-memory, label-observing policy.
"""

from __future__ import annotations

import itertools
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum

from barrierplan.errors import VerificationError
from barrierplan.ltl.automata import AbstractAutomaton

from .game import build_game
from .policy import Policy, extract_policy
from .solvers import solve
from .transition_system import TransitionSystem

__all__ = ["Status", "SynthesisResult", "UnusedPropositionWarning", "synthesize"]


class UnusedPropositionWarning(UserWarning):
    """The formula uses a proposition that no state of the system ever shows."""


class Status(Enum):
    """The outcome of a synthesis: a policy exists (``REALIZABLE``) or the environment wins."""

    REALIZABLE = "realizable"
    UNREALIZABLE = "unrealizable"


@dataclass(frozen=True)
class SynthesisResult:
    """Outcome of :func:`synthesize`.

    Attributes
    ----------
    status : Status
        ``REALIZABLE`` iff every initial state is winning (docs/formats.md).
    winning_initial, losing_initial : tuple of str
        Initial state names.
    policy : Policy or None
        Winning from every winning initial state; ``None`` when no initial state wins.
    diagnosis : str
        Empty when realizable; otherwise which initial states lose and which part of the
        mission fails.
    stats : Mapping
        Sizes and timings (seconds) of the stages.
    """

    status: Status
    winning_initial: tuple[str, ...]
    losing_initial: tuple[str, ...]
    policy: Policy | None
    diagnosis: str = ""
    stats: Mapping = field(default_factory=dict)

    @property
    def realizable(self) -> bool:
        """True when a winning policy exists (``status`` is ``Status.REALIZABLE``)."""
        return self.status is Status.REALIZABLE


def _letters(system: TransitionSystem, props: frozenset[str]):
    return sorted({L & props for L in system.label_sets}, key=sorted)


def _automaton(f, system: TransitionSystem) -> AbstractAutomaton:
    from barrierplan import ltl

    return ltl.determinize(f, letters=_letters(system, ltl.propositions(f)))


def _winning_initial(system: TransitionSystem, f, automaton=None):
    game = build_game(system, automaton if automaton is not None else _automaton(f, system))
    sol = solve(game)
    return sol.winning_initial


def synthesize(
    system: TransitionSystem,
    formula,
    *,
    automaton: AbstractAutomaton | None = None,
    verify: bool = False,
    diagnose: bool = True,
) -> SynthesisResult:
    r"""Synthesize a policy enforcing ``formula`` on ``system`` (paper, Section II-E).

    Parameters
    ----------
    system : TransitionSystem
    formula : str or ltl.Formula
        An LTL\X mission in Spot's syntax.
    automaton : AbstractAutomaton, optional
        A deterministic automaton for ``formula`` to use instead of ``ltl.determinize``.
    verify : bool
        Model-check the policy with :func:`~barrierplan.discrete.verify.verify` (an
        independent algorithm) before returning; a failure raises ``VerificationError``.
    diagnose : bool
        Explain an unrealizable answer (solves the mission's conjuncts separately).

    Returns
    -------
    SynthesisResult

    Warns
    -----
    UnusedPropositionWarning
        When the formula mentions propositions that no state shows.

    Examples
    --------
    >>> from barrierplan.discrete import TransitionSystem
    >>> ts = TransitionSystem.from_dict({"states": ["a", "b"], "initial": ["a"],
    ...     "inputs": ["go"], "transitions": [["a", "go", "b"], ["b", "go", "a"]],
    ...     "labels": {"b": [["t"]]}})
    >>> synthesize(ts, "GF t").status
    <Status.REALIZABLE: 'realizable'>
    """
    from barrierplan import ltl

    t0 = time.perf_counter()
    f = ltl.parse(formula) if isinstance(formula, str) else formula
    props = ltl.propositions(f)
    unused = sorted(props - system.propositions)
    if unused:
        warnings.warn(
            f"the formula uses proposition(s) {unused} that no state of the system ever shows; "
            "they are false everywhere (check the spelling or the labels)",
            UnusedPropositionWarning,
            stacklevel=2,
        )
    aut = automaton if automaton is not None else _automaton(f, system)
    t1 = time.perf_counter()
    game = build_game(system, aut)
    t2 = time.perf_counter()
    sol = solve(game)
    t3 = time.perf_counter()
    win = sol.winning_initial
    winning = tuple(system.states[s] for s, w in zip(system.initial, win, strict=True) if w)
    losing = tuple(system.states[s] for s, w in zip(system.initial, win, strict=True) if not w)
    policy = extract_policy(sol) if winning else None
    t4 = time.perf_counter()
    if verify and policy is not None:
        from .verify import verify as _verify

        res = _verify(system, f, policy, initial=tuple(s for s, w in zip(system.initial, win, strict=True) if w))
        if not res.ok:
            raise VerificationError(f"the synthesized policy failed the independent check: {res.reason}")
    t5 = time.perf_counter()
    status = Status.UNREALIZABLE if losing else Status.REALIZABLE
    diagnosis = ""
    if losing and diagnose:
        diagnosis = _diagnose(system, f, losing, automaton is None)
    stats = {
        "states": system.n_states,
        "transitions": system.n_transitions,
        "automaton_states": game.n_aut,
        "acceptance": game.automaton.acceptance.kind.value,
        "game_vertices": game.n_vertices,
        "game_choices": game.n_choices,
        "game_edges": game.n_edges,
        "memory": policy.n_memory if policy is not None else 0,
        "time_automaton_s": t1 - t0,
        "time_game_s": t2 - t1,
        "time_solve_s": t3 - t2,
        "time_policy_s": t4 - t3,
        "time_verify_s": t5 - t4,
    }
    return SynthesisResult(status, winning, losing, policy, diagnosis, stats)


def _certainly_visible(system: TransitionSystem, p: str) -> bool:
    return any(all(p in L for L in h) for h in system.label_classes[1])


def _diagnose(system: TransitionSystem, f, losing: tuple[str, ...], can_split: bool) -> str:
    from barrierplan import ltl

    text = ltl.to_string(f)
    lines = [f"initial state(s) {', '.join(losing)} cannot enforce {text}"]
    parts = list(f.operands) if isinstance(f, ltl.And) and can_split else []

    def losers(g):
        win = _winning_initial(system, g)
        return [system.states[s] for s, w in zip(system.initial, win, strict=True) if not w]

    found = False
    culprits = []
    if parts:
        for g in parts:
            bad = losers(g)
            if bad:
                found = True
                culprits.append(g)
                lines.append(f"{ltl.to_string(g)} cannot be satisfied from {', '.join(bad)} (even alone)")
        if not found:
            for g, h in itertools.combinations(parts, 2):
                bad = losers(ltl.And((g, h)))
                if bad:
                    found = True
                    culprits.append(h)
                    lines.append(
                        f"{ltl.to_string(h)} cannot be satisfied from {', '.join(bad)} while "
                        f"{ltl.to_string(g)} holds (each alone is satisfiable)"
                    )
        if not found:
            lines.append("every conjunct and every pair of conjuncts is satisfiable alone; only the whole mission fails")
    suspects = set().union(*(ltl.propositions(g) for g in culprits)) if culprits else ltl.propositions(f)
    for p in sorted(suspects):
        shown = any(p in L for L in system.label_sets)
        if shown and not _certainly_visible(system, p):
            lines.append(
                f"note: {p} is never certainly visible: every state that may show it may also show "
                "a label set without it, so visiting it cannot be forced (stuttering, Section II-D)"
            )
    dead = [system.states[s] for s in range(system.n_states) if not system.enabled[s].any()]
    if dead:
        lines.append(f"note: dead-end state(s) {', '.join(dead[:5])} have no enabled input and are losing")
    return "\n".join(lines)
