r"""What a mission asks of the map, decided before any sampling.

* :func:`workspace_letters` — the label sets a point of the workspace can show (an
  over-approximation from the arrangement of the regions' boxes);
* :func:`satisfiable` — whether some word over those letters satisfies the formula (its
  generalized Büchi automaton has an accepting lasso); if not, no map with these regions and
  no controller can fulfil the mission: a ``specification`` answer;
* :func:`needed_propositions` — the propositions every satisfying word must visit
  (φ ∧ G ¬p is unsatisfiable): a route to a region carrying each of them must exist, which
  the free-space map can disprove (a ``geometry`` answer).

Over-approximating the letters only ever makes formulas *more* satisfiable, so both answers
stay sound: "unsatisfiable" and "needed" are claimed only when they hold on every word the
workspace could produce.
"""

from __future__ import annotations

import itertools

import numpy as np

from barrierplan import ltl

from .regions import Box

__all__ = ["needed_propositions", "satisfiable", "workspace_letters"]

#: Above this many arrangement points the letters fall back to every subset.
_MAX_POINTS = 300_000
#: Above this many propositions no letter set is enumerated (2^|AP| letters).
_MAX_APS = 14


def workspace_letters(regions, aps, workspace: Box) -> tuple[frozenset[str], ...] | None:
    """Label sets over ``aps`` that some point of ``workspace`` can show (a superset).

    Box regions: every combination of the breakpoints (box faces) and the midpoints between
    them, clipped to the workspace, is a point whose label set is computed exactly; the
    regions are closed, so faces are where touching boxes share a point. A polytope region's
    labels may be on or off anywhere (all subsets). Too many regions or propositions: every
    subset (or None when even that is too many).

    Parameters
    ----------
    regions : sequence of Region
        The labelled regions (m).
    aps : iterable of str
        The propositions that matter (the mission's).
    workspace : Box
        The flight box, m.

    Returns
    -------
    tuple of frozenset of str or None
        The label sets restricted to ``aps``; None when there are too many to list.

    Examples
    --------
    >>> from barrierplan.abstraction.regions import Region
    >>> ws = Box([0, 0, 0], [10, 10, 10])
    >>> a = Region("a", Box([0, 0, 0], [2, 2, 2]), frozenset({"a"}))
    >>> b = Region("b", Box([5, 5, 5], [6, 6, 6]), frozenset({"b"}))
    >>> sorted(sorted(L) for L in workspace_letters([a, b], ["a", "b"], ws))
    [[], ['a'], ['b']]
    """
    aps = tuple(sorted(set(aps)))
    if len(aps) > _MAX_APS:
        return None
    relevant = [r for r in regions if r.labels & set(aps)]
    free = frozenset(p for r in relevant if not isinstance(r.shape, Box) for p in r.labels & set(aps))
    boxes = [r for r in relevant if isinstance(r.shape, Box)]
    axes = []
    for axis in range(workspace.dim):
        cuts = {float(workspace.lower[axis]), float(workspace.upper[axis])}
        for r in boxes:
            for v in (r.shape.lower[axis], r.shape.upper[axis]):
                if workspace.lower[axis] <= v <= workspace.upper[axis]:
                    cuts.add(float(v))
        cuts = np.array(sorted(cuts))
        axes.append(np.unique(np.concatenate([cuts, 0.5 * (cuts[1:] + cuts[:-1])])))
    if np.prod([a.size for a in axes]) > _MAX_POINTS:
        return tuple(frozenset(c) for k in range(len(aps) + 1)
                     for c in itertools.combinations(aps, k))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, workspace.dim)
    bits = np.zeros(grid.shape[0], np.int64)
    index = {p: i for i, p in enumerate(aps)}
    for r in boxes:
        mask = 0
        for p in r.labels & set(aps):
            mask |= 1 << index[p]
        bits[r.shape.contains(grid)] |= mask
    letters = {frozenset(p for p in aps if m >> index[p] & 1) for m in np.unique(bits).tolist()}
    for subset in (frozenset(c) for k in range(len(free) + 1)
                   for c in itertools.combinations(sorted(free), k)):
        letters |= {L | subset for L in letters}
    return tuple(sorted(letters, key=sorted))


def satisfiable(formula, letters) -> bool:
    """Whether some infinite word over ``letters`` satisfies ``formula`` (None: all letters).

    Parameters
    ----------
    formula : Formula or str
        An LTL\\X formula.
    letters : sequence of frozenset of str or None
        The letters a word may use; None: every subset of the formula's propositions.

    Returns
    -------
    bool
        True when an infinite word over ``letters`` satisfies ``formula``.

    Examples
    --------
    >>> satisfiable(ltl.parse("G !a & F a"), None)
    False
    >>> satisfiable(ltl.parse("F (a & b)"), [frozenset(), frozenset({"a"}), frozenset({"b"})])
    False
    """
    formula = ltl.parse(formula) if isinstance(formula, str) else formula
    aut = ltl.explore(ltl.translate(formula), letters)
    live = ltl.live_states(aut)
    return any(q in live for q in aut.initial)


def needed_propositions(formula, letters, candidates) -> tuple[str, ...]:
    """The propositions among ``candidates`` that every word satisfying ``formula`` visits.

    Parameters
    ----------
    formula : Formula or str
        The LTL\\X mission.
    letters : sequence of frozenset of str or None
        The label sets the workspace can show (:func:`workspace_letters`); None: every subset.
    candidates : iterable of str
        Propositions to test (the mission's targets).

    Returns
    -------
    tuple of str
        Sorted; each one ``formula & G !p`` makes unsatisfiable over ``letters``.

    Examples
    --------
    >>> needed_propositions(ltl.parse("G !o & F a & (F b | F c)"), None, ["a", "b", "c"])
    ('a',)
    """
    formula = ltl.parse(formula) if isinstance(formula, str) else formula
    out = []
    for p in sorted(candidates):
        avoid = ltl.And((formula, ltl.Globally(ltl.Not(ltl.Prop(p)))))
        if not satisfiable(avoid, letters):
            out.append(p)
    return tuple(out)

