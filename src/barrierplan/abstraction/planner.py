r"""Incremental, barrier-certified planning: sample → abstract → synthesize → refine.

Section III-D of the paper: "this approach fits well together with incremental sample-based
algorithms such as RRT; for such methods the abstraction can be incrementally refined until
a policy is found". :func:`plan` grows a seeded :class:`~.roadmap.Roadmap`, certifies its legs
(reusing earlier verdicts), builds the abstraction of Section III-C and asks the injected
synthesizer for a policy, until one exists or the budget runs out; then the result carries a
diagnosis naming the part of the mission that failed and why.
"""

from __future__ import annotations

import enum
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from barrierplan.errors import SolverError

from .planning_relation import Abstraction, LegTable, build_abstraction, certify_legs
from .regions import Box, Region, center_box
from .roadmap import Roadmap, build_roadmap

__all__ = [
    "PlanResult",
    "PlanStats",
    "PlannerBudget",
    "plan",
    "is_realizable",
    "diagnose",
    "skeleton_edges",
]

SynthesizeFn = Callable[[dict, Any], Any]


def is_realizable(result) -> bool:
    """Return whether a synthesis result says REALIZABLE (``result.status`` enum or string)."""
    status = result.status
    name = status.name if isinstance(status, enum.Enum) else status
    return str(name).upper() == "REALIZABLE"


def _default_synthesize() -> SynthesizeFn:
    try:
        from barrierplan.discrete.synthesize import UnusedPropositionWarning, synthesize
        from barrierplan.discrete.transition_system import TransitionSystem
    except ImportError as exc:  # the discrete layer is built concurrently
        raise SolverError(
            "no synthesizer: barrierplan.discrete.synthesize is not available; pass "
            "`synthesize=` explicitly"
        ) from exc

    def run(system: dict, formula):
        # Forbidden propositions never label the abstraction (the roadmap avoids them), so the
        # synthesizer's warning about unused propositions is expected here.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnusedPropositionWarning)
            return synthesize(TransitionSystem.from_dict(system), formula)

    return run


@dataclass(frozen=True)
class PlannerBudget:
    """How much the planner may sample and spend.

    Attributes
    ----------
    initial_samples : int
        Waypoints sampled before the first synthesis (besides the start).
    samples_per_round : int
        Waypoints added after each unrealizable round.
    max_waypoints : int
        Stop growing at this many waypoints (start included).
    max_rounds : int
        At most this many synthesis rounds.
    max_seconds : float
        Wall-clock budget (s); checked between rounds.
    """

    initial_samples: int = 60
    samples_per_round: int = 40
    max_waypoints: int = 600
    max_rounds: int = 12
    max_seconds: float = 60.0

    def __post_init__(self):
        for name in ("initial_samples", "samples_per_round", "max_waypoints", "max_rounds"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < (
                0 if name == "initial_samples" else 1
            ):
                raise SolverError(
                    f"planner budget {name} must be a positive integer, got {value!r}"
                )
        if not (np.isfinite(self.max_seconds) and self.max_seconds > 0):
            raise SolverError(
                f"planner budget max_seconds must be positive, got {self.max_seconds}"
            )


@dataclass(frozen=True)
class PlanStats:
    """Sizes and timings of a planning run (times in s, per stage, summed over rounds).

    ``states``, ``inputs`` and ``transitions`` are those of the returned abstraction;
    ``certified_legs`` counts the certificate calls (legs are certified lazily), of which
    ``rejected_legs`` failed;
    ``skeleton`` says whether it is the sparse route abstraction (see :func:`plan`).
    """

    rounds: int
    waypoints: int
    edges: int
    states: int
    inputs: int
    transitions: int
    rejected_legs: int
    certified_legs: int
    synthesis_calls: int
    skeleton: bool
    times: Mapping[str, float]


@dataclass(frozen=True)
class PlanResult:
    """Outcome of :func:`plan`.

    Attributes
    ----------
    realizable : bool
    result : object
        The last synthesizer result (``.status``, ``.policy``, ``.diagnosis``).
    abstraction : Abstraction
        The last abstraction (the one the policy is for when realizable).
    roadmap : Roadmap
    diagnosis : str or None
        Why no policy was found (None when realizable).
    stats : PlanStats
    """

    realizable: bool
    result: Any
    abstraction: Abstraction
    roadmap: Roadmap
    diagnosis: str | None
    stats: PlanStats


def _visit_states(ab: Abstraction, proposition: str) -> np.ndarray:
    """States whose every label set contains ``proposition`` (a visit is certain there)."""
    return np.array(
        [bool(ls) and all(proposition in s for s in ls) for ls in ab.label_sets], dtype=bool
    )


def diagnose(
    roadmap: Roadmap,
    ab: Abstraction,
    propositions,
    result=None,
    *,
    rejected: int | None = None,
) -> str:
    """Explain, per needed proposition, why the mission may have failed.

    Checks, in order: can a ball fit inside a region carrying it; was a waypoint inside one
    sampled; is such a waypoint connected to the start in the roadmap (tubes avoiding the
    forbidden regions); is it reachable through certified legs in the abstraction; can the
    visits return to each other. Falls back to the synthesizer's own diagnosis.
    """
    eps, w = roadmap.epsilon, roadmap.weights
    forbidden = " or ".join(sorted(roadmap.forbidden)) or "a forbidden region"
    comp = roadmap.components()
    reasons = []
    reach_visits = {}
    for p in sorted(propositions):
        carriers = [r for r in roadmap.regions if p in r.labels]
        if not carriers:
            reasons.append(f"no region carries {p}")
            continue
        if all(center_box(r.shape, eps, w) is None for r in carriers):
            need = 2 * eps / np.sqrt(w)
            sizes = "; ".join(_size(r) for r in carriers)
            reasons.append(
                f"no waypoint fits inside {p} (a ball of radius {eps:g} needs a box at least "
                f"{' x '.join(f'{v:g}' for v in need)} m; {sizes}): enlarge the region or "
                "lower epsilon"
            )
            continue
        visits = roadmap.visits(p)
        if visits.size == 0:
            reasons.append(
                f"no admissible waypoint inside {p} was sampled in {roadmap.n_waypoints} "
                f"waypoints (its ball, grown by clearance {roadmap.clearance:g}, may always "
                f"meet {forbidden} or leave the workspace)"
            )
            continue
        if not np.any(comp[visits] == comp[0]):
            reasons.append(
                f"{p} is not connected to the start without crossing {forbidden} (no chain of "
                f"tubes of radius {eps + roadmap.clearance:g} avoiding it was found among "
                f"{roadmap.n_waypoints} waypoints; widen the corridor or add samples)"
            )
            continue
        states = np.flatnonzero(_visit_states(ab, p))
        if states.size == 0:
            reasons.append(
                f"{p} is connected to the start in the roadmap, but only through legs whose "
                f"barrier certificate failed "
                f"({len(ab.rejected_legs) if rejected is None else rejected} legs rejected)"
            )
            continue
        reach_visits[p] = states
    if not reasons and len(reach_visits) > 1:
        back = _reachability(ab)
        for p, sp in reach_visits.items():
            for q, sq in reach_visits.items():
                if p != q and not back[np.ix_(sp, sq)].any():
                    reasons.append(f"no certified route leads from {p} back to {q}")
    if not reasons:
        inner = result.diagnosis if result is not None else None
        return (
            "every needed region is reachable through certified legs, yet no policy was found"
            + (f": {inner}" if inner else "")
        )
    return "; ".join(reasons)


def _size(region: Region) -> str:
    lo, hi = region.shape.bounds()
    return f"{region.name} is {' x '.join(f'{v:g}' for v in hi - lo)} m"


def _reachability(ab: Abstraction) -> np.ndarray:
    """Boolean (n, n): state t reachable from state s (reflexive), by BFS from each state."""
    n = ab.n_states
    succ = [[] for _ in range(n)]
    for s, _, t in ab.transitions.tolist():
        succ[s].append(t)
    out = np.zeros((n, n), bool)
    for s in range(n):
        stack = [s]
        out[s, s] = True
        while stack:
            u = stack.pop()
            for v in succ[u]:
                if not out[s, v]:
                    out[s, v] = True
                    stack.append(v)
    return out


def skeleton_edges(
    roadmap: Roadmap, legs: LegTable, required
) -> tuple[list[tuple[int, int]], frozenset[str]]:
    """Return the roadmap edges on shortest routes between the start and the visits.

    For every required proposition the certain visit (ball inside a region carrying it)
    closest to the start in leg time is chosen; the result is the union of the shortest routes
    (Dijkstra on T_ij) between every ordered pair of the start and these visits (pairs without
    a route are skipped). Routes use every directed leg not known to be rejected, so legs whose
    certificate is still undecided may lie on them (the planner then certifies those and asks
    again).

    Returns
    -------
    edges : list of (int, int)
        Undirected roadmap edges (i < j).
    missing : frozenset of str
        Required propositions without any certain visit reachable from the start.
    """
    n = roadmap.n_waypoints
    usable = [e for e, (_, ok) in legs.legs.items() if ok is not False and max(e) < n]
    if not usable:
        return [], frozenset(required)
    rows, cols = np.array(usable).T
    cost = np.array([legs.legs[e][0] for e in usable])
    graph = csr_matrix((cost, (rows, cols)), shape=(n, n))
    dist0 = dijkstra(graph, indices=0)
    hubs = [0]
    missing = set()
    for p in sorted(required):
        visits = roadmap.visits(p)
        visits = visits[np.isfinite(dist0[visits])]
        if visits.size == 0:
            missing.add(p)
            continue
        best = int(visits[np.argmin(dist0[visits])])
        if best not in hubs:
            hubs.append(best)
    dist, pred = dijkstra(graph, indices=hubs, return_predecessors=True)
    edges: set[tuple[int, int]] = set()
    for a, src in enumerate(hubs):
        for dst in hubs:
            if dst == src or not np.isfinite(dist[a, dst]):
                continue
            v = dst
            while v != src:
                u = int(pred[a, v])
                edges.add((min(u, v), max(u, v)))
                v = u
    return sorted(edges), frozenset(missing)


def _certified_route(roadmap, legs, required, certify, duration):
    """Certify the legs of the route abstraction lazily until its routes are all certified."""
    while True:
        route, missing = skeleton_edges(roadmap, legs, required)
        todo = [e for i, j in route for e in ((i, j), (j, i)) if legs.legs[e][1] is None]
        if not todo:
            return route, missing, legs
        legs = certify_legs(roadmap, duration=duration, certify=certify, previous=legs, only=todo)


def plan(
    start,
    workspace: Box,
    regions,
    formula,
    *,
    epsilon: float,
    weights,
    forbidden,
    duration: Callable[[np.ndarray, np.ndarray], float],
    certify: Callable[[np.ndarray, np.ndarray, float], bool],
    dwell: float,
    goals=None,
    required=None,
    synthesize: SynthesizeFn | None = None,
    seed: int = 0,
    clearance: float = 0.0,
    connection_radius: float | None = None,
    max_neighbors: int = 6,
    goal_bias: float = 0.3,
    budget: PlannerBudget = PlannerBudget(),
    skeleton: bool = True,
) -> PlanResult:
    r"""Add waypoints until the abstraction admits a policy for ``formula`` (or out of budget).

    Parameters
    ----------
    start : array_like, shape (d,)
        Where the robot hovers at t = 0 (waypoint 0, state ξ_00).
    workspace : Box
    regions : sequence of Region
    formula : object
        Passed unchanged to ``synthesize`` (a string or the spec layer's formula).
    epsilon : float
        ε of eq. (13).
    weights : array_like, shape (d,)
    forbidden : iterable of str
        Propositions the mission forbids everywhere (``G !p``): waypoints and tubes avoid them.
    duration, certify : callables
        T_ij and the reach-barrier certificate (see :func:`build_abstraction`).
    dwell : float
        Hold time (s) in ξ_jj.
    goals : iterable of str, optional
        Propositions to bias sampling toward (default: every label not forbidden).
    required : iterable of str, optional
        Propositions the mission certainly must visit (e.g. its GF targets). While one of them
        has no certain visit reachable from ξ_00, synthesis is skipped (except in the last
        round) and sampling goes on. They (default: ``goals``) are the subjects of the
        diagnosis.
    synthesize : callable (system_dict, formula) -> result, optional
        Default: ``barrierplan.discrete.synthesize.synthesize`` on
        ``TransitionSystem.from_dict(system_dict)`` (its UnusedPropositionWarning silenced:
        forbidden propositions never label the abstraction). The result needs ``.status``
        (REALIZABLE / UNREALIZABLE), ``.policy`` and ``.diagnosis``.
    seed : int
        Seeds the sampler: same inputs, same seed → same waypoints, abstraction and result.
    clearance, connection_radius, max_neighbors, goal_bias
        Roadmap parameters (see :func:`build_roadmap`).
    budget : PlannerBudget
    skeleton : bool
        Each round, first try the route abstraction of :func:`skeleton_edges` (shortest
        certified routes between the start and one visit per goal and required proposition);
        only if it admits no policy although every goal is reachable, the abstraction of the
        whole roadmap (certifying all its legs). False: the whole roadmap every round.

    Notes
    -----
    Legs are certified lazily: a round certifies only the legs its route abstraction uses,
    and the rest only when the whole roadmap is abstracted. What is not attempted: while some
    (non-required) goal is unreachable, the whole roadmap is not tried, so a mission that
    needs neither that goal nor anything beyond the routes' abstraction may be missed until
    sampling reaches the goal.

    Returns
    -------
    PlanResult
    """
    synthesize = synthesize if synthesize is not None else _default_synthesize()
    t_start = time.perf_counter()
    times = {"sampling": 0.0, "legs": 0.0, "abstraction": 0.0, "synthesis": 0.0}
    rng = np.random.default_rng(seed)
    t = time.perf_counter()
    roadmap = build_roadmap(
        start,
        workspace,
        regions,
        epsilon=epsilon,
        weights=weights,
        forbidden=forbidden,
        goals=goals,
        n_samples=min(budget.initial_samples, budget.max_waypoints - 1),
        rng=rng,
        clearance=clearance,
        connection_radius=connection_radius,
        max_neighbors=max_neighbors,
        goal_bias=goal_bias,
    )
    times["sampling"] += time.perf_counter() - t
    # Without an explicit `required`, the goals steer the route abstraction and the diagnosis
    # but never stop synthesis (the mission may not need every goal, e.g. F t1 | F t2).
    strict = required is not None
    required = frozenset(roadmap.goals if required is None else required)
    hubs = required | roadmap.goals
    legs: LegTable | None = None
    ab = result = None
    rounds = calls = 0

    def attempt(rm: Roadmap):
        nonlocal calls
        t = time.perf_counter()
        abstraction = build_abstraction(rm, dwell=dwell, legs=legs)
        times["abstraction"] += time.perf_counter() - t
        t = time.perf_counter()
        outcome = synthesize(abstraction.system_dict, formula)
        times["synthesis"] += time.perf_counter() - t
        calls += 1
        return abstraction, outcome

    while True:
        rounds += 1
        last_round = (
            rounds >= budget.max_rounds
            or roadmap.n_waypoints >= budget.max_waypoints
            or time.perf_counter() - t_start >= budget.max_seconds
        )
        t = time.perf_counter()
        # Time every leg (cheap), certify lazily: first only the legs of the shortest routes
        # between the start and the visits, the rest only if the whole roadmap is needed.
        legs = certify_legs(roadmap, duration=duration, certify=None, previous=legs)
        route, missing, legs = _certified_route(roadmap, legs, hubs, certify, duration)
        times["legs"] += time.perf_counter() - t
        hopeless = strict and bool(missing & required)
        realizable = attempted = used_skeleton = False
        if skeleton and not hopeless:
            # A sparse sub-abstraction first: shortest certified routes between the start and
            # one certain visit per goal. Sound (any sub-roadmap gives a valid abstraction),
            # much smaller, and only its legs need certificates.
            ab, result = attempt(roadmap.with_edges(route))
            realizable = used_skeleton = is_realizable(result)
            attempted = True
        if not realizable and not hopeless and (not missing or not skeleton):
            # Every goal is reachable, yet the routes do not suffice: the whole roadmap (all
            # its legs certified). While a goal is unreachable, sampling more is the better
            # use of the certificate budget.
            t = time.perf_counter()
            legs = certify_legs(roadmap, duration=duration, certify=certify, previous=legs)
            times["legs"] += time.perf_counter() - t
            ab, result = attempt(roadmap)
            realizable = is_realizable(result)
            attempted = True
        if not attempted and last_round:
            # A required proposition has no reachable visit, so no sub-abstraction can win;
            # the small route abstraction still gets the synthesizer's own answer.
            ab, result = attempt(roadmap.with_edges(route))
            realizable = is_realizable(result)
        if realizable or last_round:
            break
        t = time.perf_counter()
        roadmap = roadmap.extend(
            min(budget.samples_per_round, budget.max_waypoints - roadmap.n_waypoints), rng
        )
        times["sampling"] += time.perf_counter() - t
    times["total"] = time.perf_counter() - t_start
    diagnosis = None
    if not realizable:
        diagnosis = diagnose(roadmap, ab, required, result, rejected=len(legs.rejected()))
    stats = PlanStats(
        rounds=rounds,
        waypoints=roadmap.n_waypoints,
        edges=int(roadmap.edges.shape[0]),
        states=ab.n_states,
        inputs=ab.n_inputs,
        transitions=ab.n_transitions,
        rejected_legs=len(legs.rejected()),
        certified_legs=len(legs.certified()) + len(legs.rejected()),
        synthesis_calls=calls,
        skeleton=used_skeleton,
        times=MappingProxyType(times),
    )
    return PlanResult(
        realizable=realizable,
        result=result,
        abstraction=ab,
        roadmap=roadmap,
        diagnosis=diagnosis,
        stats=stats,
    )
