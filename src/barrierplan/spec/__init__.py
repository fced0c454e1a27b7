r"""spec stage: LTL\X missions — syntax, semantics, automata (see DESIGN.md).

Public API
----------
``parse``, ``to_string``, ``propositions``, ``negate`` and the formula node classes;
``evaluate`` (lasso words) and ``Monitor`` (finite traces); ``translate`` (→ TGBA),
``determinize`` (→ deterministic complete generalized Büchi or parity automaton);
``to_hoa``, ``to_dot``, ``to_json``.
"""

from .parse import parse
from .syntax import (
    FALSE,
    TRUE,
    And,
    Equiv,
    FalseConst,
    Finally,
    Formula,
    Globally,
    Implies,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    TrueConst,
    Until,
    WeakUntil,
    Xor,
    negate,
    propositions,
    to_string,
)

__all__ = [
    "parse",
    "to_string",
    "propositions",
    "negate",
    "Formula",
    "Prop",
    "TrueConst",
    "FalseConst",
    "TRUE",
    "FALSE",
    "Not",
    "And",
    "Or",
    "Implies",
    "Equiv",
    "Xor",
    "Until",
    "WeakUntil",
    "Release",
    "StrongRelease",
    "Finally",
    "Globally",
]
