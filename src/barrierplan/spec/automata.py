"""Automata over the alphabet 2^AP: the interface the synthesis layer consumes.

An automaton reads letters (``frozenset`` of proposition names; names outside ``aps`` are
ignored) and moves along edges that carry acceptance marks. Transitions are built lazily:
``successors`` explores on demand, so a product with a transition system only ever touches
the letters that system can show.

Acceptance (transition-based, as in HOA v1):

- ``GENERALIZED_BUCHI`` with ``count = k``: an edge's marks are indices in ``0..k-1``; a run
  is accepting iff every index is seen infinitely often (``k = 0``: every infinite run is
  accepting; rejection then comes only from missing edges, i.e. the run blocks).
- ``PARITY_MIN_EVEN`` with ``count = k``: every edge carries exactly one mark, its priority in
  ``0..k-1``; a run is accepting iff the least priority seen infinitely often is even.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple


class AcceptanceKind(Enum):
    GENERALIZED_BUCHI = "generalized_buchi"
    PARITY_MIN_EVEN = "parity_min_even"


@dataclass(frozen=True, slots=True)
class Acceptance:
    kind: AcceptanceKind
    count: int


class Edge(NamedTuple):
    target: int
    marks: frozenset[int]


class AbstractAutomaton(ABC):
    """A (lazily explored) ω-automaton with transition-based acceptance.

    Attributes
    ----------
    aps : tuple of str
        The atomic propositions, in the index order used by HOA output.
    initial : tuple of int
        Initial states (exactly one when ``is_deterministic``).
    acceptance : Acceptance
    is_deterministic : bool
        At most one edge per (state, letter); a deterministic automaton here is also
        complete (exactly one edge per letter).
    """

    aps: tuple[str, ...]
    initial: tuple[int, ...]
    acceptance: Acceptance
    is_deterministic: bool

    @abstractmethod
    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        """Return the edges leaving ``state`` on ``letter`` (restricted to ``aps``)."""
