"""Automata out: HOA v1 (Hanoi Omega-Automata format), Graphviz DOT and JSON.

Edges are listed per (source, target, marks) with an explicit label: a disjunction of cubes
over AP indices (``[0&!1 | 2]``) that covers exactly the letters taking that edge. A symbolic
automaton (``translate``'s, or a ``SymbolicAutomaton``) is printed from its BDD labels (an
irredundant sum of products, Minato–Morreale), without enumerating letters; an automaton
stored per letter has each edge's letters turned into a BDD first (Shannon splits, linear in
the letters), then printed the same way.
Acceptance marks are transition-based.
"""

from __future__ import annotations

import json

from barrierplan.errors import SpecError

from .automata import (
    AbstractAutomaton,
    AcceptanceKind,
    ExplicitAutomaton,
    SymbolicAutomaton,
    explore,
    explore_symbolic,
    split_marks,
)
from .bdd import FALSE as BFALSE
from .bdd import MANAGER
from .bdd import TRUE as BTRUE

__all__ = ["to_hoa", "to_dot", "to_json", "acceptance_formula", "acceptance_name"]

#: Most edges printed once acceptance marks are made explicit (HOA lists marks per edge).
MAX_PRINTED_EDGES = 200_000


class _Listing:
    """What the printers need: states, and per state ``(target, marks, cubes)`` edges."""

    def __init__(self, aut, rows, deterministic: bool, complete: bool):
        self.aps = aut.aps
        self.initial = aut.initial
        self.acceptance = aut.acceptance
        self.names = aut.names
        self.num_states = len(rows)
        self.rows = rows
        self.deterministic = deterministic
        self.complete = complete


def _listing(aut: AbstractAutomaton, letters=None) -> _Listing:
    """Explore ``aut`` if it is lazy (symbolically when possible) and group its edges."""
    stored = isinstance(aut, (ExplicitAutomaton, SymbolicAutomaton))
    if letters is None and not stored and hasattr(aut, "symbolic_edges"):
        aut = explore_symbolic(aut)
    elif letters is not None or not stored:
        aut = explore(aut, letters)
    if isinstance(aut, SymbolicAutomaton):
        return _symbolic_listing(aut)
    ex = aut
    n = len(ex.aps)
    index = {a: i for i, a in enumerate(ex.aps)}
    rows = [
        [
            (t, marks, _cubes(_bdd_of_minterms(minterms, ex.aps), index))
            for t, marks, minterms in _grouped_edges(ex, q)
        ]
        for q in range(ex.num_states)
    ]
    deterministic = len(ex.initial) <= 1 and all(
        len(es) <= 1 for row in ex.edges for es in row.values()
    )
    complete = len(ex.letters) == 1 << n and all(
        len(es) >= 1 for row in ex.edges for es in row.values()
    )
    return _Listing(ex, rows, deterministic, complete)


def _cubes(label: int, index: dict) -> list[tuple[int, int]]:
    """The ISOP of a BDD label as ``(care, value)`` masks over AP indices, fewest literals first."""
    cubes = []
    for cube in MANAGER.isop(label):
        care = val = 0
        for a, pos in cube:
            care |= 1 << index[a]
            if pos:
                val |= 1 << index[a]
        cubes.append((care, val))
    return sorted(cubes, key=lambda cv: (cv[0].bit_count(), cv))


def _bdd_of_minterms(minterms, aps) -> int:
    """The BDD of a set of letters given as bit masks over ``aps`` (Shannon splits on each
    proposition in turn: linear in the letters times the propositions)."""
    mgr = MANAGER
    full = 1 << len(aps)

    def build(ms, i):
        if not ms:
            return BFALSE
        if len(ms) == full >> i:  # every letter over the remaining propositions
            return BTRUE
        lo = [m for m in ms if not m >> i & 1]
        hi = [m for m in ms if m >> i & 1]
        x = mgr.literal(aps[i])
        return mgr.disj(mgr.diff(build(lo, i + 1), x), mgr.conj(x, build(hi, i + 1)))

    return build(sorted(set(minterms)), 0)


def _symbolic_listing(aut: SymbolicAutomaton) -> _Listing:
    mgr = MANAGER
    index = {a: i for i, a in enumerate(aut.aps)}
    rows = []
    printed = 0
    deterministic = len(aut.initial) <= 1
    complete = True
    for q in range(aut.num_states):
        groups: dict = {}
        seen = BFALSE
        for e in aut.edges[q]:
            if deterministic and mgr.conj(seen, e.label) != BFALSE:
                deterministic = False
            seen = mgr.disj(seen, e.label)
            pieces = split_marks(e, limit=MAX_PRINTED_EDGES - printed)
            if pieces is None:
                raise SpecError(
                    f"the automaton has more than {MAX_PRINTED_EDGES} edges once its acceptance "
                    "marks are listed per edge (as HOA, DOT and JSON do; "
                    f"{sum(len(r) for r in aut.edges)} edges with symbolic marks); use "
                    "translate() and successors() from Python, or fewer GF/F conjuncts"
                )
            for lab, ms in pieces:
                key = (e.target, tuple(sorted(ms)))
                old = groups.get(key)
                groups[key] = lab if old is None else mgr.disj(old, lab)
            printed += len(pieces)
        complete = complete and seen == BTRUE
        rows.append([(t, marks, _cubes(lab, index)) for (t, marks), lab in sorted(groups.items())])
    return _Listing(aut, rows, deterministic, complete)


def _cube_text(care: int, val: int, names) -> str:
    if care == 0:
        return "t"
    lits = []
    i = 0
    while care >> i:
        if care >> i & 1:
            lits.append(("" if val >> i & 1 else "!") + names[i])
        i += 1
    return "&".join(lits)


def _label(cubes, names, and_sep="&", or_sep=" | ") -> str:
    texts = [_cube_text(c, v, names) for c, v in cubes]
    if and_sep != "&":
        texts = [t.replace("&", and_sep) for t in texts]
    if len(texts) == 1:
        return texts[0]
    return or_sep.join(f"({t})" if (and_sep in t) else t for t in texts)


def _grouped_edges(aut: ExplicitAutomaton, q: int):
    """[(target, marks, set of letter masks)] for state q, in a stable order."""
    index = {a: i for i, a in enumerate(aut.aps)}
    groups: dict = {}
    for letter, es in aut.edges[q].items():
        m = 0
        for a in letter:
            m |= 1 << index[a]
        for e in es:
            groups.setdefault((e.target, tuple(sorted(e.marks))), set()).add(m)
    return [(t, marks, groups[(t, marks)]) for t, marks in sorted(groups)]


def acceptance_name(aut: AbstractAutomaton) -> str:
    """The HOA ``acc-name`` of the automaton's acceptance condition (``""``: none applies).

    Parameters
    ----------
    aut : AbstractAutomaton

    Returns
    -------
    str
    """
    acc = aut.acceptance
    if acc.kind is AcceptanceKind.GENERALIZED_BUCHI:
        if acc.count == 0:
            return "all"
        if acc.count == 1:
            return "Buchi"
        return f"generalized-Buchi {acc.count}"
    if acc.kind is AcceptanceKind.PARITY_MIN_EVEN:
        return f"parity min even {acc.count}"
    if acc.kind is AcceptanceKind.EMERSON_LEI:
        return _emerson_lei_name(acc)
    raise ValueError(f"unknown acceptance {acc}")


def _emerson_lei_name(acc) -> str:
    """HOA's ``Streett k`` when the condition is literally ``(Fin(0) | Inf(1)) & ... &
    (Fin(2k-2) | Inf(2k-1))``, ``Rabin k`` for ``(Fin(0) & Inf(1)) | ...``, else ``""``:
    ``acc-name`` is optional, so ``to_hoa`` then leaves the line out."""
    from .emerson_lei import AllOf, AnyOf, Fin, Inf

    c = acc.condition
    parts = c.parts if isinstance(c, AllOf) else (c,)
    pairs = [p.parts for p in parts if isinstance(p, AnyOf) and len(p.parts) == 2]
    streett = len(pairs) == len(parts) and acc.count == 2 * len(pairs) and all(
        pair == (Fin(2 * i), Inf(2 * i + 1)) for i, pair in enumerate(pairs)
    )
    if streett:
        return f"Streett {len(pairs)}"
    # Rabin k: (Fin(0) & Inf(1)) | ... | (Fin(2k-2) & Inf(2k-1))
    parts = c.parts if isinstance(c, AnyOf) else (c,)
    pairs = [p.parts for p in parts if isinstance(p, AllOf) and len(p.parts) == 2]
    rabin = len(pairs) == len(parts) and acc.count == 2 * len(pairs) and all(
        pair == (Fin(2 * i), Inf(2 * i + 1)) for i, pair in enumerate(pairs)
    )
    return f"Rabin {len(pairs)}" if rabin else ""


def acceptance_formula(aut: AbstractAutomaton) -> str:
    """The HOA ``Acceptance:`` value (number of sets and the condition).

    Parameters
    ----------
    aut : AbstractAutomaton

    Returns
    -------
    str
    """
    acc = aut.acceptance
    k = acc.count
    if acc.kind is AcceptanceKind.GENERALIZED_BUCHI:
        if k == 0:
            return "0 t"
        return f"{k} " + "&".join(f"Inf({i})" for i in range(k))
    if acc.kind is AcceptanceKind.PARITY_MIN_EVEN:
        # Inf(0) | (Fin(1) & (Inf(2) | (Fin(3) & ...)))
        cond = ""
        for i in reversed(range(k)):
            atom = f"Inf({i})" if i % 2 == 0 else f"Fin({i})"
            if not cond:
                cond = atom
            else:
                op = " | " if i % 2 == 0 else " & "
                cond = f"{atom}{op}({cond})" if " " in cond else f"{atom}{op}{cond}"
        return f"{k} {cond or 't'}"
    if acc.kind is AcceptanceKind.EMERSON_LEI:
        from .emerson_lei import to_text

        return f"{k} {to_text(acc.condition)}"
    raise ValueError(f"unknown acceptance {acc}")


def _hoa_quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_hoa(aut: AbstractAutomaton, letters=None, name: str | None = None) -> str:
    """Return the automaton in HOA v1, with explicit labels over AP indices.

    Parameters
    ----------
    aut : AbstractAutomaton
        Explored first (over ``letters``, default all of 2^AP) if it is lazy.
    letters : iterable of frozenset, optional
    name : str, optional
        The ``name:`` header (e.g. the formula).

    Returns
    -------
    str
        The HOA text, newline-terminated.

    Examples
    --------
    >>> from barrierplan.ltl import parse, translate
    >>> print(to_hoa(translate(parse("GF a")), name="GFa"))  # doctest: +NORMALIZE_WHITESPACE
    HOA: v1
    name: "GFa"
    States: 1
    Start: 0
    AP: 1 "a"
    acc-name: Buchi
    Acceptance: 1 Inf(0)
    properties: trans-labels explicit-labels trans-acc complete deterministic
    --BODY--
    State: 0 "GFa"
    [!0] 0
    [0] 0 {0}
    --END--
    """
    ex = _listing(aut, letters)
    n = len(ex.aps)
    idx_names = [str(i) for i in range(n)]
    props = ["trans-labels", "explicit-labels", "trans-acc"]
    if ex.complete:
        props.append("complete")
    if ex.deterministic:
        props.append("deterministic")
    if ex.acceptance.kind is AcceptanceKind.PARITY_MIN_EVEN:
        props.append("colored")
    lines = ["HOA: v1"]
    if name is not None:
        lines.append(f"name: {_hoa_quote(name)}")
    lines.append(f"States: {ex.num_states}")
    for q in ex.initial:
        lines.append(f"Start: {q}")
    lines.append(f"AP: {n}" + "".join(" " + _hoa_quote(a) for a in ex.aps))
    if acceptance_name(ex):
        lines.append(f"acc-name: {acceptance_name(ex)}")
    lines.append(f"Acceptance: {acceptance_formula(ex)}")
    lines.append("properties: " + " ".join(props))
    lines.append("--BODY--")
    for q in range(ex.num_states):
        head = f"State: {q}"
        if ex.names:
            head += " " + _hoa_quote(ex.names[q])
        lines.append(head)
        for t, marks, cubes in ex.rows[q]:
            label = _label(cubes, idx_names)
            acc = (" {" + " ".join(map(str, marks)) + "}") if marks else ""
            lines.append(f"[{label}] {t}{acc}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"


def to_dot(aut: AbstractAutomaton, letters=None, name: str | None = None) -> str:
    """Return a Graphviz DOT drawing (edge labels over proposition names, marks in braces).

    Parameters
    ----------
    aut : AbstractAutomaton
    letters : iterable of frozenset, optional
    name : str, optional

    Returns
    -------
    str
    """
    ex = _listing(aut, letters)
    names = [a for a in ex.aps]
    out = ["digraph automaton {", "  rankdir=LR;", '  node [shape=circle, fontname="Helvetica"];']
    if name is not None:
        out.append(f"  label={json.dumps(name)};")
    out.append('  init [shape=point, label=""];')
    for q in range(ex.num_states):
        lab = str(q) if not ex.names else f"{q}\\n{ex.names[q]}"
        out.append(f"  {q} [label={json.dumps(lab).replace(chr(92) * 2 + 'n', chr(92) + 'n')}];")
    for q in ex.initial:
        out.append(f"  init -> {q};")
    for q in range(ex.num_states):
        for t, marks, cubes in ex.rows[q]:
            label = _label(cubes, names, and_sep=" & ")
            if label == "t":
                label = "true"
            if marks:
                label += " {" + ",".join(map(str, marks)) + "}"
            out.append(f"  {q} -> {t} [label={json.dumps(label)}];")
    out.append("}")
    return "\n".join(out) + "\n"


def to_json(aut: AbstractAutomaton, letters=None, name: str | None = None) -> dict:
    """Return the automaton as a JSON-ready dict (labels as proposition-name formulas).

    Parameters
    ----------
    aut : AbstractAutomaton
    letters : iterable of frozenset, optional
    name : str, optional

    Returns
    -------
    dict
    """
    ex = _listing(aut, letters)
    names = list(ex.aps)
    states = []
    for q in range(ex.num_states):
        edges = []
        for t, marks, cubes in ex.rows[q]:
            label = _label(cubes, names, and_sep=" & ")
            edges.append(
                {"label": "true" if label == "t" else label, "target": t, "marks": list(marks)}
            )
        states.append({"id": q, "name": ex.names[q] if ex.names else str(q), "edges": edges})
    return {
        "name": name,
        "aps": names,
        "initial": list(ex.initial),
        "acceptance": _json_acceptance(ex.acceptance),
        "deterministic": ex.deterministic and ex.complete,
        "states": states,
    }


def _json_acceptance(acc) -> dict:
    """Kind and count; an Emerson–Lei condition also as its HOA text."""
    out = {"kind": acc.kind.value, "count": acc.count}
    if acc.kind is AcceptanceKind.EMERSON_LEI:
        from .emerson_lei import to_text

        out["condition"] = to_text(acc.condition)
    return out
