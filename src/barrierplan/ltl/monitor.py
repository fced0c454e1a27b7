r"""Monitoring LTL\X on finite traces (e.g. the labels observed along a simulated flight).

After a finite prefix u the verdict is

- ``SATISFIED`` if every infinite continuation of u satisfies φ,
- ``VIOLATED`` if no infinite continuation of u satisfies φ,
- ``PENDING`` otherwise.

Both are decided with the automata of φ and of ¬φ (:func:`~barrierplan.ltl.translate`):
u is VIOLATED iff the states of A_φ reachable on u all have an empty language, and SATISFIED
iff those of A_¬φ do (Bauer, Leucker and Schallhart's three-valued LTL semantics).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from enum import Enum

from barrierplan.errors import WordError, shown

from .automata import ExplicitAutomaton, explore, live_states
from .syntax import Formula, Not
from .translate import translate

__all__ = ["Verdict", "Monitor"]


class Verdict(Enum):
    """Three-valued verdict of a finite trace."""

    SATISFIED = "satisfied"
    VIOLATED = "violated"
    PENDING = "pending"


class _Tracker:
    def __init__(self, aut: ExplicitAutomaton):
        self.aut = aut
        self.live = live_states(aut)
        self.apset = frozenset(aut.aps)
        self.reset()

    def reset(self):
        self.current = frozenset(q for q in self.aut.initial if q in self.live)

    def step(self, letter: frozenset):
        key = letter & self.apset
        nxt = set()
        for q in self.current:
            for e in self.aut.edges[q][key]:
                if e.target in self.live:
                    nxt.add(e.target)
        self.current = frozenset(nxt)


class Monitor:
    """A three-valued monitor for an LTL\\X formula.

    Parameters
    ----------
    formula : Formula

    Examples
    --------
    >>> from barrierplan.ltl import parse
    >>> m = Monitor(parse("G !o & F t"))
    >>> m.step({"a"}), m.step({"t"}), m.step({"o"})
    (<Verdict.PENDING: 'pending'>, <Verdict.PENDING: 'pending'>, <Verdict.VIOLATED: 'violated'>)
    """

    def __init__(self, formula: Formula):
        if not isinstance(formula, Formula):
            raise TypeError(f"Monitor expects a Formula, got {type(formula).__name__}")
        self.formula = formula
        pos = translate(formula)
        neg = translate(Not(formula), aps=pos.aps)
        self._pos = _Tracker(explore(pos))
        self._neg = _Tracker(explore(neg))
        self.steps = 0

    def reset(self) -> None:
        """Forget the trace read so far.

        Returns
        -------
        None
        """
        self._pos.reset()
        self._neg.reset()
        self.steps = 0

    @property
    def verdict(self) -> Verdict:
        """The verdict of the trace read so far."""
        if not self._pos.current:
            return Verdict.VIOLATED
        if not self._neg.current:
            return Verdict.SATISFIED
        return Verdict.PENDING

    def step(self, letter: Iterable[str]) -> Verdict:
        """Read one letter (the propositions true now; others are ignored); return the verdict.

        Parameters
        ----------
        letter : iterable of str

        Returns
        -------
        Verdict
        """
        if isinstance(letter, (str, bytes, Mapping)) or not isinstance(letter, Iterable):
            raise WordError(
                f"a letter is a collection of proposition names, got {type(letter).__name__} "
                f"{shown(letter)}; write e.g. {{'p', 'q'}} (or set() for the empty letter)"
            )
        fs = frozenset(letter)
        self._pos.step(fs)
        self._neg.step(fs)
        self.steps += 1
        return self.verdict

    def run(self, trace: Iterable[Iterable[str]]) -> Verdict:
        """Read every letter of ``trace`` and return the final verdict.

        Parameters
        ----------
        trace : iterable of iterable of str

        Returns
        -------
        Verdict
        """
        for letter in trace:
            self.step(letter)
        return self.verdict
