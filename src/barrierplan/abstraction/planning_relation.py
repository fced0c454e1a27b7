r"""The barrier-certified abstraction 𝒯 of Section III-C (Theorem 2, Remark 3, Fig. 4).

Given waypoints r_i with balls X_i and certified legs (i, j) — a reach barrier h_ij^rch of
eq. (9) that steers X_i to X_j in time T_ij — the abstraction has

* states ξ_ii ("xi_i_i": keep X_i invariant, barrier h_i^inv) for every waypoint and ξ_ij
  ("xi_i_j": steering from X_i to X_j) for every certified directed leg;
* inputs μ_j ("mu_j": go to / stay at X_j);
* transitions ξ_ij →(μ_k) ξ_jk for every certified leg (j, k), and ξ_ij →(μ_j) ξ_jj (so
  also ξ_jj →(μ_j) ξ_jj and ξ_jj →(μ_k) ξ_jk). Section III-C's text writes ξ_ki →(μ_j) ξ_kj;
  the proof of Theorem 2 and Fig. 4 show the transition implemented here (docs/design.md);
* the single initial state ξ_00 (the robot starts hovering at waypoint 0, so
  𝒳₀ ⊆ 𝓡⁻¹(ξ_00) as Theorem 2 assumes), and only the part reachable from it (Remark 3);
* labels h_𝕏(ξ) of eq. (11), over-approximated soundly from position space: ξ_ii by the
  ball X_i, ξ_ij by the tube swept by the ball along [r_i, r_j]
  (:func:`~barrierplan.abstraction.regions.label_sets_batch`);
* durations (``"durations"`` in the JSON): the time spent in the state being left — T_ij for
  every input taken in ξ_ij (the reach set h_ij^rch(T_ij) ≥ 0 is reached by t = T_ij, Lemma 2)
  and ``dwell`` for every input taken in ξ_jj (the hybrid controller holds X_j that long
  before it switches; ξ_jj's transitions are enabled at once by (9a), so ``dwell`` is a
  choice, not a bound).

The legs' duration and certificate are injected callables (the control layer's
``barrierplan.barriers.reference.leg_duration`` and ``barrierplan.barriers.verify.certify_leg``),
so that this stage does not depend on how barriers are checked.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from barrierplan.errors import SolverError

from .regions import Region, label_sets_batch
from .roadmap import Roadmap

__all__ = [
    "Abstraction",
    "LegTable",
    "build_abstraction",
    "certify_legs",
    "input_name",
    "state_name",
]

DurationFn = Callable[[np.ndarray, np.ndarray], float]
CertifyFn = Callable[[np.ndarray, np.ndarray, float], bool]


def state_name(i: int, j: int) -> str:
    """Return the name of ξ_ij, e.g. ``state_name(3, 7) == "xi_3_7"``.

    Parameters
    ----------
    i, j : int
        Leg's start and target waypoint indices (i == j: the invariance state).

    Returns
    -------
    str
        ``"xi_<i>_<j>"``.
    """
    return f"xi_{i}_{j}"


def input_name(j: int) -> str:
    """Return the name of μ_j, e.g. ``input_name(7) == "mu_7"``.

    Parameters
    ----------
    j : int
        Target waypoint index.

    Returns
    -------
    str
        ``"mu_<j>"``.
    """
    return f"mu_{j}"


def _frozen(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class LegTable:
    """Duration T_ij and certificate verdict of every directed leg seen so far.

    ``legs[(i, j)] == (T_ij, verdict)`` with verdict True (certified), False (rejected) or
    None (timed but not yet certified: the planner certifies lazily). Waypoint indices are
    stable under :meth:`Roadmap.extend`, so the planner reuses the table across rounds.

    Attributes
    ----------
    legs : Mapping of (int, int) to (float, bool or None)
        Per directed leg (i, j): T_ij in s and the verdict.
    """

    legs: Mapping[tuple[int, int], tuple[float, bool | None]]

    def __post_init__(self):
        object.__setattr__(self, "legs", MappingProxyType(dict(self.legs)))

    def certified(self) -> list[tuple[int, int]]:
        """Return the legs whose certificate holds, sorted.

        Returns
        -------
        list of (int, int)
            Directed legs (i, j).
        """
        return sorted(e for e, (_, ok) in self.legs.items() if ok is True)

    def rejected(self) -> list[tuple[int, int]]:
        """Return the legs whose certificate failed, sorted.

        Returns
        -------
        list of (int, int)
            Directed legs (i, j).
        """
        return sorted(e for e, (_, ok) in self.legs.items() if ok is False)

    def candidates(self) -> list[tuple[int, int]]:
        """Legs not known to fail (certified or not yet decided).

        Returns
        -------
        list of (int, int)
            Sorted directed legs (i, j).
        """
        return sorted(e for e, (_, ok) in self.legs.items() if ok is not False)

    def unknown(self) -> list[tuple[int, int]]:
        """Return the legs timed but not yet certified, sorted.

        Returns
        -------
        list of (int, int)
            Directed legs (i, j).
        """
        return sorted(e for e, (_, ok) in self.legs.items() if ok is None)


def _directed(roadmap: Roadmap) -> list[tuple[int, int]]:
    return [(a, b) for i, j in roadmap.edges.tolist() for a, b in ((i, j), (j, i))]


def certify_legs(
    roadmap: Roadmap,
    *,
    duration: DurationFn,
    certify: CertifyFn | None,
    previous: LegTable | None = None,
    only=None,
) -> LegTable:
    """Return T_ij of both directions of every roadmap edge, certifying the undecided ones.

    Parameters
    ----------
    roadmap : Roadmap
    duration : callable (r_i, r_j) -> float
        T_ij in s (positive, finite).
    certify : callable (r_i, r_j, T_ij) -> bool, or None
        True when a reach barrier satisfying eq. (9) exists for the leg; None only times the
        legs (verdicts stay None).
    previous : LegTable, optional
        Legs already timed or decided (never recomputed).
    only : iterable of (int, int), optional
        Certify only these directed legs (default: every undecided one).

    Returns
    -------
    LegTable
        ``previous``'s legs plus the new ones, the asked-for legs decided.

    Raises
    ------
    SolverError
        If ``duration`` returns a non-positive or non-finite time.
    """
    legs = dict(previous.legs) if previous is not None else {}
    r = roadmap.waypoints
    for a, b in _directed(roadmap):
        if (a, b) in legs:
            continue
        T = float(duration(r[a], r[b]))
        if not (np.isfinite(T) and T > 0):
            raise SolverError(
                f"leg duration for {r[a].tolist()} -> {r[b].tolist()} is {T}; the duration "
                "callable must return a positive, finite time in seconds"
            )
        legs[(a, b)] = (T, None)
    if certify is not None:
        todo = sorted(set(only)) if only is not None else _directed(roadmap)
        for a, b in todo:
            T, verdict = legs[(a, b)]
            if verdict is None:
                legs[(a, b)] = (T, bool(certify(r[a], r[b], T)))
    return LegTable(legs)


@dataclass(frozen=True, eq=False)
class Abstraction:
    r"""The transition system 𝒯 and, per abstract state, the leg the controller runs.

    Every per-state array is aligned with ``state_names`` (index 0 is ξ_00).

    Attributes
    ----------
    state_names : tuple of str
        "xi_i_j", sorted by (i, j).
    input_names : tuple of str
        "mu_j", sorted by j.
    leg_from, leg_to : numpy.ndarray of int, shape (n_states,)
        i and j of ξ_ij (equal for ξ_ii).
    r_from, r_to : numpy.ndarray, shape (n_states, d)
        r_i and r_j (m); the reference r₀(t) of eq. (13) runs from r_from to r_to.
    T : numpy.ndarray, shape (n_states,)
        T_ij (s) for legs; ``dwell`` for ξ_ii.
    input_waypoint : numpy.ndarray of int, shape (n_inputs,)
        j of μ_j.
    transitions : numpy.ndarray of int, shape (n_transitions, 3)
        (state index, input index, successor index).
    waypoints : numpy.ndarray, shape (n_waypoints, d)
        Every roadmap waypoint (also those purged from the abstraction).
    epsilon : float
    weights : numpy.ndarray, shape (d,)
    dwell : float
    rejected_legs : tuple of (int, int)
        Directed roadmap legs whose certificate failed (not in the abstraction).
    label_sets : tuple of frozenset of frozenset of str
        h(ξ) per state: the label sets a position in the state's tube can show.
    """

    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    leg_from: np.ndarray
    leg_to: np.ndarray
    r_from: np.ndarray
    r_to: np.ndarray
    T: np.ndarray
    input_waypoint: np.ndarray
    transitions: np.ndarray
    waypoints: np.ndarray
    epsilon: float
    weights: np.ndarray
    dwell: float
    rejected_legs: tuple[tuple[int, int], ...]
    label_sets: tuple[frozenset[frozenset[str]], ...]
    _json: str = field(repr=False)
    _index: Mapping[str, int] = field(repr=False, compare=False)

    @property
    def n_states(self) -> int:
        """The number of abstract states ξ_ij."""
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        """The number of inputs μ_j."""
        return len(self.input_names)

    @property
    def n_transitions(self) -> int:
        """The number of transitions (state, input, successor)."""
        return self.transitions.shape[0]

    @property
    def system_dict(self) -> dict:
        """The transition system in the JSON format of docs/formats.md, plus ``"durations"``.

        A fresh dict on every access (the abstraction itself is immutable).
        """
        return json.loads(self._json)

    def to_json(self) -> str:
        """Return ``system_dict`` serialized (compact, deterministic).

        Returns
        -------
        str
            The transition system as JSON (docs/formats.md).
        """
        return self._json

    @property
    def system(self):
        """The ``barrierplan.discrete`` TransitionSystem of ``system_dict``."""
        from barrierplan.discrete.transition_system import TransitionSystem

        return TransitionSystem.from_dict(self.system_dict)

    def index(self, name: str) -> int:
        """Return the index of a state name ("xi_i_j").

        Parameters
        ----------
        name : str
            An abstract state's name, ``"xi_i_j"``.

        Returns
        -------
        int
            Its row in every per-state array.

        Raises
        ------
        KeyError
            The state was purged or never built.
        """
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no abstract state {name!r} (purged or never built)") from None

    def successor_table(self) -> np.ndarray:
        """Return ``next[state, input]`` (int, shape (n_states, n_inputs)); -1 where undefined.

        Returns
        -------
        numpy.ndarray of int, shape (n_states, n_inputs)
            The successor's state index.
        """
        table = np.full((self.n_states, self.n_inputs), -1, dtype=np.int64)
        s, u, t = self.transitions.T
        table[s, u] = t
        return table


def build_abstraction(
    roadmap: Roadmap,
    regions=None,
    *,
    duration: DurationFn | None = None,
    certify: CertifyFn | None = None,
    dwell: float,
    legs: LegTable | None = None,
    include_uncertified: bool = False,
    label_cache: dict | None = None,
) -> Abstraction:
    r"""Build the abstraction of Section III-C from a roadmap (Theorem 2).

    Parameters
    ----------
    roadmap : Roadmap
        Waypoints and candidate legs (both directions of every edge are tried).
    regions : sequence of Region, optional
        Regions whose propositions label the states; default ``roadmap.regions``. The balls
        and tubes have the roadmap's ε and weights.
    duration : callable (r_i, r_j) -> float
        T_ij (s), e.g. ``barrierplan.barriers.reference.leg_duration``.
    certify : callable (r_i, r_j, T_ij) -> bool
        Reach-barrier certificate, e.g. ``barrierplan.barriers.verify.certify_leg``.
    dwell : float
        Time (s) the controller holds ξ_jj before acting on the next input.
    legs : LegTable, optional
        Precomputed :func:`certify_legs` (then duration and certify are not called for the
        legs it covers).
    include_uncertified : bool
        Also use the legs of ``legs`` that are timed but not yet certified (verdict None):
        the geometric candidates on which the planner synthesizes before it certifies the
        legs the policy uses (lazy certification). Such an abstraction is not Theorem 2's
        until those legs are certified; the planner never returns one.
    label_cache : dict, optional
        ``{(i, j): label sets}`` filled and reused across calls with the same waypoints,
        regions, ε and weights (the caller keeps them the same).

    Returns
    -------
    Abstraction

    Raises
    ------
    SolverError
        If a leg of the roadmap is not in ``legs`` and the callables are missing, or
        ``dwell`` is not positive.

    Notes
    -----
    |states| = (reachable waypoints) + (certified legs leaving them); |transitions| =
    Σ_states (outdeg(j) + 1) where j is the state's target waypoint (Remark 3: the purge keeps
    only what ξ_00 reaches).

    Examples
    --------
    >>> from barrierplan.abstraction.regions import Box
    >>> from barrierplan.abstraction.roadmap import RoadmapSettings, build_roadmap
    >>> rm = build_roadmap([1, 1, 1], Box([0, 0, 0], [10, 10, 10]), [],
    ...                    RoadmapSettings(0.5, [1, 1, 1], connection_radius=20.0),
    ...                    forbidden=set(), n_samples=2, rng=0)
    >>> ab = build_abstraction(rm, duration=lambda a, b: 1.0, certify=lambda a, b, T: True,
    ...                        dwell=2.0)
    >>> ab.state_names
    ('xi_0_0', 'xi_0_1', 'xi_0_2', 'xi_1_0', 'xi_1_1', 'xi_1_2', 'xi_2_0', 'xi_2_1', 'xi_2_2')
    >>> ab.n_transitions
    27
    """
    regions = tuple(roadmap.regions if regions is None else regions)
    if not all(isinstance(r, Region) for r in regions):
        raise SolverError("regions must be Region values")
    epsilon, w = roadmap.epsilon, roadmap.weights
    if not (np.isfinite(dwell) and dwell > 0):
        raise SolverError(f"dwell must be a positive time in seconds, got {dwell}")
    untimed = legs is None or any(e not in legs.legs for e in _directed(roadmap))
    if untimed and (duration is None or certify is None):
        raise SolverError("build_abstraction needs `duration` and `certify` (or a full `legs`)")
    # Undecided legs are certified here when the callables are given; otherwise (the lazy
    # planner) they are candidates with include_uncertified and left out without it.
    if untimed or (certify is not None and duration is not None and not include_uncertified):
        legs = certify_legs(roadmap, duration=duration, certify=certify, previous=legs)
    n_w = roadmap.n_waypoints
    in_roadmap = {(a, b) for i, j in roadmap.edges.tolist() for a, b in ((i, j), (j, i))}
    usable = legs.candidates() if include_uncertified else legs.certified()
    certified = [e for e in usable if e in in_roadmap]
    out: list[list[int]] = [[] for _ in range(n_w)]
    for a, b in certified:
        out[a].append(b)
    # Remark 3: ξ_ij reaches ξ_jk and ξ_jj, so the states reachable from ξ_00 are the holds
    # and outgoing legs of the waypoints reachable from 0 in the certified directed graph.
    seen = np.zeros(n_w, bool)
    seen[0] = True
    stack = [0]
    while stack:
        j = stack.pop()
        for k in out[j]:
            if not seen[k]:
                seen[k] = True
                stack.append(k)
    pairs = sorted(
        [(i, i) for i in np.flatnonzero(seen).tolist()] + [(a, b) for a, b in certified if seen[a]]
    )
    index = {p: n for n, p in enumerate(pairs)}
    names = tuple(state_name(i, j) for i, j in pairs)
    used_inputs = sorted({b for _, b in pairs})
    input_index = {j: n for n, j in enumerate(used_inputs)}
    trans = []
    for n, (_, j) in enumerate(pairs):
        trans.append((n, input_index[j], index[(j, j)]))
        for k in sorted(out[j]):
            trans.append((n, input_index[k], index[(j, k)]))
    trans_arr = np.array(trans, dtype=np.int64).reshape(-1, 3)
    leg_from = np.array([p[0] for p in pairs], dtype=np.int64)
    leg_to = np.array([p[1] for p in pairs], dtype=np.int64)
    r = roadmap.waypoints
    T = np.array([dwell if i == j else legs.legs[(i, j)][0] for i, j in pairs])
    if label_cache is None:
        labels = label_sets_batch(r[leg_from], r[leg_to], epsilon, w, regions)
    else:  # the planner rebuilds abstractions over the same legs: label each leg once
        todo = [k for k, p in enumerate(pairs) if p not in label_cache]
        if todo:
            fresh = label_sets_batch(r[leg_from[todo]], r[leg_to[todo]], epsilon, w, regions)
            label_cache.update({pairs[k]: ls for k, ls in zip(todo, fresh, strict=True)})
        labels = [label_cache[p] for p in pairs]
    input_names = tuple(input_name(j) for j in used_inputs)
    system = {
        "states": list(names),
        "initial": [state_name(0, 0)],
        "inputs": list(input_names),
        "transitions": [[names[s], input_names[u], names[t]] for s, u, t in trans],
        "labels": {names[n]: sorted(sorted(ls) for ls in labels[n]) for n in range(len(names))},
        "durations": _durations(names, input_names, trans, T),
    }
    return Abstraction(
        state_names=names,
        input_names=input_names,
        leg_from=_frozen(leg_from, np.int64),
        leg_to=_frozen(leg_to, np.int64),
        r_from=_frozen(r[leg_from]),
        r_to=_frozen(r[leg_to]),
        T=_frozen(T),
        input_waypoint=_frozen(used_inputs, np.int64),
        transitions=_frozen(trans_arr, np.int64),
        waypoints=_frozen(r),
        epsilon=float(epsilon),
        weights=_frozen(w),
        dwell=float(dwell),
        rejected_legs=tuple(e for e in legs.rejected() if e in in_roadmap),
        label_sets=tuple(labels),
        _json=json.dumps(system, separators=(",", ":")),
        _index=MappingProxyType({name: n for n, name in enumerate(names)}),
    )


def _durations(names, input_names, trans, T) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {name: {} for name in names}
    for s, u, _ in trans:
        out[names[s]][input_names[u]] = float(T[s])
    return out
