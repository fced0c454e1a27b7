r"""ltl stage: LTL\X missions — syntax, semantics, automata (see docs/design.md).

Public API
----------
- syntax: ``parse``, ``to_string``, ``propositions``, ``negate``, ``simplify``, the node classes
  (``Prop``, ``TrueConst``, ``FalseConst``, ``Not``, ``And``, ``Or``, ``Implies``, ``Equiv``,
  ``Xor``, ``Until``, ``WeakUntil``, ``Release``, ``StrongRelease``, ``Finally``,
  ``Globally``) and the cached classes ``is_safety``, ``is_guarantee``, ``is_obligation``,
  ``is_recurrence``, ``is_persistence`` (also properties of every formula);
- semantics: ``evaluate`` (lasso words), ``Monitor`` / ``Verdict`` (finite traces);
- automata: ``translate`` (→ TGBA, lazy), ``determinize`` (→ deterministic complete
  generalized Büchi or parity automaton), ``explore``, ``accepts_lasso``,
  ``product_is_empty``; output ``to_hoa``, ``to_dot``, ``to_json``.
"""

from .automata import (
    AbstractAutomaton,
    Acceptance,
    AcceptanceKind,
    Edge,
    ExplicitAutomaton,
    accepts_lasso,
    all_letters,
    explore,
    live_states,
    product_is_empty,
    prune,
)
from .determinize import determinize
from .hoa import to_dot, to_hoa, to_json
from .monitor import Monitor, Verdict
from .parse import parse
from .semantics import evaluate
from .simplify import simplify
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
    is_guarantee,
    is_obligation,
    is_persistence,
    is_recurrence,
    is_safety,
    negate,
    propositions,
    to_string,
)
from .translate import TableauAutomaton, translate

__all__ = [
    "parse",
    "to_string",
    "propositions",
    "negate",
    "simplify",
    "is_safety",
    "is_guarantee",
    "is_obligation",
    "is_recurrence",
    "is_persistence",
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
    "evaluate",
    "Monitor",
    "Verdict",
    "translate",
    "TableauAutomaton",
    "determinize",
    "explore",
    "prune",
    "live_states",
    "all_letters",
    "accepts_lasso",
    "product_is_empty",
    "to_hoa",
    "to_dot",
    "to_json",
    "AbstractAutomaton",
    "ExplicitAutomaton",
    "Acceptance",
    "AcceptanceKind",
    "Edge",
]
