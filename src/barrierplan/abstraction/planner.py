r"""Incremental, barrier-certified planning: decide → sample → abstract → synthesize → certify.

Section III-D of the paper: "this approach fits well together with incremental sample-based
algorithms such as RRT; for such methods the abstraction can be incrementally refined until
a policy is found". :func:`plan` does it in four steps and says "no" only with a reason:

1. **Specification** (no sampling, milliseconds): if no word over the label sets the map can
   show satisfies the mission, no map and no controller can fulfil it (``specification``).
   The propositions every satisfying word must visit are *needed*.
2. **Geometry** (no sampling): on the conservative voxel map of the free ball centres
   (:mod:`.freespace`), if no centre whose ball fits inside a region carrying a needed
   proposition lies in the start's component, no chain of tubes of radius ε + clearance can
   ever reach it (``geometry``, naming the region and the obstacles around it).
3. **Sampling** a PRM* roadmap (:mod:`.roadmap`) restricted to the start's component, grown
   geometrically (each round adds half the waypoints it has) toward where a needed connection
   is missing, until a policy exists or a budget key runs out (``budget``: said plainly, with
   the keys that raise it; never a claim that the mission is impossible).
4. **Lazy certification** (LazyPRM's idea): the abstraction of Section III-C is built on the
   roadmap's geometric candidates (legs timed, not yet certified); the synthesizer answers;
   only the legs the policy's closed loop can run are certified (conditions 9a–9c); failures
   are dropped and the synthesis repeats. The answer is then re-synthesized on the
   abstraction of certified legs alone, so **every leg the returned abstraction and policy
   contain was certified** (Theorem 2's premise).

Synthesis runs first on a small route abstraction (shortest routes between the start and one
certain visit per named region), then on a sparse roadmap (each waypoint's nearest edges and a
spanning tree), then, if small enough, on the whole roadmap.
"""

from __future__ import annotations

import enum
import math
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra, minimum_spanning_tree
from scipy.spatial import cKDTree

from barrierplan import ltl
from barrierplan.errors import ScenarioError, SolverError

from .freespace import OUTSIDE
from .mission import needed_propositions, satisfiable, workspace_letters
from .planning_relation import Abstraction, LegTable, build_abstraction, certify_legs
from .regions import Box, Region, Relation, center_box, relations
from .roadmap import FLOOR_RHO, Roadmap, RoadmapSettings, ball_volume, budget_clock, build_roadmap

__all__ = [
    "DiagnosisKind",
    "Diagnosis",
    "LegModel",
    "PlanResult",
    "PlanStats",
    "PlannerConfig",
    "PlanningProblem",
    "SynthesisOutcome",
    "plan",
]

#: Edges per waypoint in the sparse roadmap abstraction (besides a spanning tree).
_SPARSE_NEIGHBOURS = 8
#: The whole roadmap is abstracted only up to this many edges.
_WHOLE_ROADMAP_EDGES = 4000
#: When this many legs were certified and every one failed, the planner stops: the barrier
#: cannot be certified at this speed and disturbance, and sampling more will not change it.
_HOPELESS = 24


class DiagnosisKind(enum.Enum):
    """Why no policy was returned."""

    SPECIFICATION = "specification"
    """The formula has no satisfying word over the label sets the map can show."""
    GEOMETRY = "geometry"
    """Proved without sampling: no tube can join the start to a region the mission needs."""
    BUDGET = "budget"
    """Not found within the planner's budget; not a claim that the mission is impossible."""


@dataclass(frozen=True)
class Diagnosis:
    """A "no" with its kind, a message for people, and the regions it is about.

    Attributes
    ----------
    kind : DiagnosisKind
    message : str
    regions : tuple of str
        Names of the mission's regions that could not be reached (geometry, budget).
    blockers : tuple of str
        Names of the forbidden regions around them (geometry); "workspace boundary" if the
        boundary takes part.
    """

    kind: DiagnosisKind
    message: str
    regions: tuple[str, ...] = ()
    blockers: tuple[str, ...] = ()


@dataclass(frozen=True)
class SynthesisOutcome:
    """What the planner needs from a synthesizer.

    Attributes
    ----------
    realizable : bool
    result : object
        The synthesizer's own result (``policy``, ``diagnosis``).
    used_states : frozenset of str
        Realizable: the abstract states the policy's closed loop can visit.
    diagnosis : str
    """

    realizable: bool
    result: Any
    used_states: frozenset[str] = frozenset()
    diagnosis: str = ""


SynthesizeFn = Callable[[dict, Any], SynthesisOutcome]


@dataclass(frozen=True)
class PlanningProblem:
    """What is planned: the map, the mission and the barrier's geometry.

    Attributes
    ----------
    start : numpy.ndarray, shape (d,)
        Hover position at t = 0 (m): waypoint 0, state ξ_00.
    workspace : Box
    regions : tuple of Region
        Forbidden regions already grown by the vehicle's size.
    formula : spec.Formula
    forbidden : frozenset of str
        Propositions the mission forbids everywhere (``G !p``): waypoints and tubes avoid them.
    epsilon : float
        ε of eq. (13) (weighted m).
    weights : numpy.ndarray, shape (d,)
        The barrier's norm weights.
    dwell : float
        Hold time in ξ_jj (s).
    """

    start: np.ndarray
    workspace: Box
    regions: tuple[Region, ...]
    formula: Any
    forbidden: frozenset[str]
    epsilon: float
    weights: np.ndarray
    dwell: float


@dataclass(frozen=True)
class PlannerConfig:
    """How much the planner samples and spends; every key takes effect.

    Attributes
    ----------
    samples : int or None
        Waypoints of the first round; None: twice the free volume over the volume of a ball
        of radius 6ρ, at least 60 and at most 1000.
    max_samples : int or None
        Stop growing at this many waypoints; None: max(1000, 10 × samples), at most 5000.
    max_rounds : int
        At most this many sampling rounds.
    time_budget : float
        CPU-time budget of this process (s; other processes' load does not count), checked
        inside rounds (between sample batches, certificates and syntheses).
    connection_radius : float or None
        Fixed edge length limit (weighted m); None: PRM*'s r(n).
    clearance : float
        Extra margin (weighted m) kept from forbidden regions and the workspace boundary.
    seed : int
        Same inputs and seed, same waypoints, abstraction and result (the time budget aside).
    """

    samples: int | None = None
    max_samples: int | None = None
    max_rounds: int = 30
    time_budget: float = 60.0
    connection_radius: float | None = None
    clearance: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in ("samples", "max_samples"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int | np.integer) or v < 1):
                raise SolverError(f"planner {name} must be a positive integer, got {v!r}")
        if not isinstance(self.max_rounds, int | np.integer) or self.max_rounds < 1:
            raise SolverError(f"planner max_rounds must be a positive integer, got {self.max_rounds!r}")
        if not (math.isfinite(self.time_budget) and self.time_budget > 0):
            raise SolverError(f"planner time_budget must be positive, got {self.time_budget}")

    def roadmap_settings(self, epsilon: float, weights) -> RoadmapSettings:
        """Return the roadmap's settings for tubes of radius ε under the norm W.

        Parameters
        ----------
        epsilon : float
            ε of eq. (13), the tube radius (weighted m).
        weights : array_like, shape (d,)
            The barrier's norm weights W.

        Returns
        -------
        RoadmapSettings
            This configuration's clearance and connection radius; the sampling shares at
            their defaults.
        """
        return RoadmapSettings(epsilon, weights, clearance=self.clearance,
                               connection_radius=self.connection_radius)


@dataclass(frozen=True)
class LegModel:
    """The legs' duration and certificate, injected so that this stage does not fly barriers.

    Attributes
    ----------
    duration : callable (r_i, r_j) -> float
        T_ij (s).
    certify : callable (r_i, r_j, T_ij) -> bool
        True when a reach barrier satisfying (9a)–(9c) exists for the leg.
    """

    duration: Callable[[np.ndarray, np.ndarray], float]
    certify: Callable[[np.ndarray, np.ndarray, float], bool]


@dataclass(frozen=True)
class PlanStats:
    """Sizes and timings of a planning run (times in s, per stage, summed over rounds).

    ``states``, ``inputs`` and ``transitions`` are those of the returned abstraction;
    ``certified_legs`` counts the certificate calls (legs are certified lazily), of which
    ``rejected_legs`` failed; ``samples`` and ``max_samples`` are the budgets in effect,
    ``connection_radius`` the last r(n) (weighted m); ``voxel_m`` and
    ``free_space_components`` describe the free-space map.

    Attributes
    ----------
    rounds : int
        Sampling rounds run.
    waypoints, edges : int
        Size of the final roadmap.
    states, inputs, transitions : int
        Size of the returned abstraction.
    rejected_legs, certified_legs : int
        Leg certificates that failed, and certificate calls in all (legs are certified lazily).
    synthesis_calls : int
        Games solved.
    samples, max_samples : int
        The sampling budgets in effect, waypoints.
    connection_radius : float
        The last r(n), weighted m.
    voxel_m : float
        Edge of the free-space map's voxels, m.
    free_space_components : int
        Connected components of that map.
    times : Mapping of str to float
        Wall time per stage, s, summed over rounds.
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
    samples: int
    max_samples: int
    connection_radius: float
    voxel_m: float
    free_space_components: int
    times: Mapping[str, float]


@dataclass(frozen=True)
class PlanResult:
    """Outcome of :func:`plan`.

    Attributes
    ----------
    realizable : bool
    result : object
        The last synthesizer result (``.policy``, ``.diagnosis``); None when no synthesis ran.
    abstraction : Abstraction
        The last abstraction (the one the policy is for when realizable; only certified legs).
    roadmap : Roadmap
    diagnosis : Diagnosis or None
        Why no policy was found (None when realizable).
    needed : tuple of str
        Propositions every satisfying word must visit.
    stats : PlanStats
    """

    realizable: bool
    result: Any
    abstraction: Abstraction
    roadmap: Roadmap
    diagnosis: Diagnosis | None
    needed: tuple[str, ...]
    stats: PlanStats

    @property
    def diagnosis_kind(self) -> DiagnosisKind | None:
        """The kind of the diagnosis (specification, geometry or budget); None when realizable."""
        return None if self.diagnosis is None else self.diagnosis.kind


def default_synthesizer(formula) -> SynthesizeFn:
    """barrierplan.discrete's exact synthesis, with the automaton built once for all rounds.

    Parameters
    ----------
    formula : Formula
        The mission; determinized here, once.

    Returns
    -------
    callable (system_dict, formula) -> SynthesisOutcome
        Synthesizes on one abstraction (the formula argument is ignored: it is ``formula``).
    """
    from barrierplan.discrete.policy import reachable_states
    from barrierplan.discrete.synthesize import (
        Status,
        UnusedPropositionWarning,
        synthesize,
    )
    from barrierplan.discrete.transition_system import TransitionSystem

    automaton = ltl.determinize(formula)

    def run(system: dict, _formula) -> SynthesisOutcome:
        ts = TransitionSystem.from_dict(system)
        # Forbidden propositions never label the abstraction (the roadmap avoids them).
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnusedPropositionWarning)
            res = synthesize(ts, formula, automaton=automaton)
        if res.status is not Status.REALIZABLE:
            return SynthesisOutcome(False, res, diagnosis=res.diagnosis)
        used = reachable_states(ts, res.policy)
        return SynthesisOutcome(True, res, frozenset(ts.states[i] for i in np.flatnonzero(used)))

    return run


class _Clock:
    """The time budget, on :func:`~barrierplan.abstraction.roadmap.budget_clock` (CPU s)."""

    def __init__(self, budget: float):
        self.start = budget_clock()
        self.deadline = self.start + budget

    def expired(self) -> bool:
        return budget_clock() >= self.deadline

    def elapsed(self) -> float:
        return budget_clock() - self.start


# -------------------------------------------------------------------------------------------
# steps 1 and 2: decided before any sampling


def _specification(problem: PlanningProblem, letters) -> Diagnosis | None:
    if satisfiable(problem.formula, letters):
        return None
    spec = ltl.to_string(problem.formula)
    if letters is None or not satisfiable(problem.formula, None):
        return Diagnosis(
            DiagnosisKind.SPECIFICATION,
            f"specification: the mission {spec} is unsatisfiable: no word satisfies it (its "
            "automaton accepts nothing), so no map and no controller can fulfil it; fix the "
            "formula",
        )
    shown = ", ".join("{" + ", ".join(sorted(L)) + "}" for L in letters[:12])
    more = f" and {len(letters) - 12} more" if len(letters) > 12 else ""
    return Diagnosis(
        DiagnosisKind.SPECIFICATION,
        f"specification: no word over the label sets this map's regions can show ({shown}{more})"
        f" satisfies {spec}, so no route and no controller can fulfil it here; make the regions "
        "overlap as the mission needs, or fix the formula",
    )


def _visit_boxes(roadmap: Roadmap, p: str) -> list[Box]:
    """Boxes holding every admissible centre whose ball lies inside a region carrying p."""
    free = roadmap._free_centers
    out = []
    for r in roadmap.regions:
        if p in r.labels and not r.labels & roadmap.forbidden:
            cb = center_box(r.shape, roadmap.epsilon, roadmap.weights)
            if cb is None or free is None:
                continue
            lo, hi = cb.bounds()
            lo, hi = np.maximum(lo, free.lower), np.minimum(hi, free.upper)
            if np.all(lo <= hi):
                out.append(Box(lo, hi))
    return out


def _start_visits(roadmap: Roadmap, p: str) -> bool:
    r0 = roadmap.waypoints[:1]
    return any(
        relations(r0, r0, roadmap.epsilon, roadmap.weights, r.shape)[0] == Relation.CONTAINED
        for r in roadmap.regions if p in r.labels and not r.labels & roadmap.forbidden
    )


def _names(roadmap: Roadmap, blockers) -> tuple[str, ...]:
    forbidden = [r for r in roadmap.regions if r.labels & roadmap.forbidden]
    names = sorted(forbidden[b].name for b in blockers if b >= 0)
    return tuple(names + (["workspace boundary"] if OUTSIDE in blockers else []))


def _geometry(roadmap: Roadmap, needed) -> Diagnosis | None:
    """Prove, independently of sampling, that some needed region cannot be reached."""
    space = roadmap.space
    rho = roadmap.rho
    start_comp = int(space.component_at(roadmap.waypoints[:1])[0])
    leaves = bool(roadmap.obstacles.balls_free(roadmap.waypoints[:1])[0])
    reasons, regions, blockers = [], [], set()
    how = (f"proved on a {space.cell:.2g} m voxel map of the centres whose ball of radius "
           f"{rho:g} (epsilon + clearance) misses every forbidden region")
    for p in needed:
        if _start_visits(roadmap, p):
            continue
        carriers = [r for r in roadmap.regions if p in r.labels and not r.labels & roadmap.forbidden]
        boxes = _visit_boxes(roadmap, p)
        if not boxes:
            need = 2 * roadmap.epsilon / np.sqrt(roadmap.weights)
            sizes = "; ".join(
                f"{r.name} is {' x '.join(f'{v:g}' for v in r.shape.bounds()[1] - r.shape.bounds()[0])} m"
                for r in carriers)
            reasons.append(
                f"no waypoint fits inside {p}: a ball of radius {roadmap.epsilon:g} needs a region "
                f"at least {' x '.join(f'{v:g}' for v in need)} m that keeps "
                f"{roadmap.clearance:g} m of clearance from the workspace boundary ({sizes}); "
                "enlarge the region or lower epsilon")
            regions.extend(r.name for r in carriers)
            continue
        if not leaves:
            meet = [k for k, s in enumerate(roadmap.obstacles.shapes)
                    if not _ball_free(roadmap, s)]
            names = _names(roadmap, meet)
            reasons.append(
                f"no tube can leave the start: its ball grown by the clearance (radius {rho:g}) "
                f"meets {', '.join(names)}, so {p} cannot be reached; move the start or lower "
                "planner.clearance")
            blockers.update(names)
            regions.extend(r.name for r in carriers)
            continue
        comps = frozenset().union(*(space.components_meeting(b) for b in boxes))
        if start_comp in comps:
            continue
        around = _names(roadmap, frozenset().union(*(space.blockers_around(comps, b) for b in boxes)))
        blockers.update(around)
        regions.extend(r.name for r in carriers)
        named = [r.name for r in carriers]
        reasons.append(
            f"{p}{'' if named == [p] else ' (' + ', '.join(named) + ')'} is enclosed by "
            f"{', '.join(around) or 'forbidden regions'}: no tube of radius {rho:g} joins it to "
            f"the start ({how}); open a passage at least {2 * rho:g} m wide or lower "
            "epsilon / planner.clearance")
    if not reasons:
        return None
    return Diagnosis(DiagnosisKind.GEOMETRY, "geometry: " + "; ".join(reasons),
                     tuple(dict.fromkeys(regions)), tuple(sorted(blockers)))


def _ball_free(roadmap: Roadmap, shape) -> bool:
    r0 = roadmap.waypoints[:1]
    return relations(r0, r0, roadmap.rho, roadmap.weights, shape)[0] == Relation.DISJOINT


# -------------------------------------------------------------------------------------------
# step 3: candidate graphs over the roadmap


def _lengths(roadmap: Roadmap, edges: np.ndarray) -> np.ndarray:
    d = roadmap.waypoints[edges[:, 1]] - roadmap.waypoints[edges[:, 0]]
    return np.sqrt(np.sum(roadmap.weights * d * d, axis=1)) + 1e-9


def _open_directions(roadmap: Roadmap, legs: LegTable) -> tuple[np.ndarray, np.ndarray]:
    """Per roadmap edge (i, j): whether i → j and j → i are not known to fail (two bools)."""
    e = roadmap.edges.tolist()
    fwd = np.array([legs.legs.get((i, j), (0, None))[1] is not False for i, j in e], bool)
    bwd = np.array([legs.legs.get((j, i), (0, None))[1] is not False for i, j in e], bool)
    return fwd, bwd


def _usable(roadmap: Roadmap, legs: LegTable) -> np.ndarray:
    """Roadmap edges with at least one direction not rejected."""
    fwd, bwd = _open_directions(roadmap, legs)
    return roadmap.edges[fwd | bwd] if roadmap.edges.size else roadmap.edges


def _skeleton(roadmap: Roadmap, legs: LegTable, hubs) -> list[tuple[int, int]]:
    """Edges of the shortest routes (in leg length) between every ordered pair of hubs."""
    n = roadmap.n_waypoints
    e = roadmap.edges
    if e.size == 0:
        return []
    fwd, bwd = _open_directions(roadmap, legs)
    w = _lengths(roadmap, e)
    rows = np.concatenate([e[fwd, 0], e[bwd, 1]])
    cols = np.concatenate([e[fwd, 1], e[bwd, 0]])
    graph = csr_matrix((np.concatenate([w[fwd], w[bwd]]), (rows, cols)), shape=(n, n))
    hubs = list(dict.fromkeys(hubs))
    dist, pred = dijkstra(graph, indices=hubs, return_predecessors=True)
    out: set[tuple[int, int]] = set()
    for a, src in enumerate(hubs):
        for dst in hubs:
            if dst == src or not np.isfinite(dist[a, dst]):
                continue
            v = dst
            while v != src:
                u = int(pred[a, v])
                out.add((min(u, v), max(u, v)))
                v = u
    return sorted(out)


def _sparse(roadmap: Roadmap, legs: LegTable, route) -> list[tuple[int, int]]:
    """Each waypoint's shortest usable edges, a minimum spanning tree, and the routes."""
    e = _usable(roadmap, legs)
    if e.size == 0:
        return list(route)
    n = roadmap.n_waypoints
    w = _lengths(roadmap, e)
    keep = set(map(tuple, route))
    order = np.argsort(w, kind="stable")
    count = np.zeros(n, np.int64)
    for k in order.tolist():
        i, j = e[k]
        if count[i] < _SPARSE_NEIGHBOURS or count[j] < _SPARSE_NEIGHBOURS:
            keep.add((int(i), int(j)))
            count[i] += 1
            count[j] += 1
    mst = minimum_spanning_tree(coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n))).tocoo()
    keep |= {(min(a, b), max(a, b)) for a, b in zip(mst.row.tolist(), mst.col.tolist(), strict=True)}
    return sorted(keep)


def _hubs(roadmap: Roadmap, comp: np.ndarray, props) -> tuple[list[int], list[str]]:
    """Waypoint 0 and, per proposition, its visit nearest the start; and the props without one."""
    hubs, missing = [0], []
    d0 = np.sqrt(np.sum(roadmap.weights * (roadmap.waypoints - roadmap.waypoints[0]) ** 2, axis=1))
    for p in props:
        if _start_visits(roadmap, p):
            continue
        v = roadmap.visits(p)
        v = v[comp[v] == comp[0]]
        if v.size == 0:
            missing.append(p)
            continue
        hubs.append(int(v[np.argmin(d0[v])]))
    return hubs, missing


def _focus(roadmap: Roadmap, comp: np.ndarray, missing) -> np.ndarray | None:
    """Points where the start's component comes closest to the regions it does not reach."""
    pts = roadmap.waypoints
    inside = pts[comp == comp[0]]
    tree = cKDTree(inside * np.sqrt(roadmap.weights))
    out = []
    for p in missing:
        targets = [0.5 * (b.lower + b.upper) for b in _visit_boxes(roadmap, p)]
        v = roadmap.visits(p)
        targets += list(pts[v])
        for t in targets[:8]:
            _, k = tree.query(t * np.sqrt(roadmap.weights))
            a = inside[k]
            out += [a + s * (t - a) for s in np.linspace(0.0, 1.0, 6)]
    others = np.flatnonzero(comp != comp[0])
    if others.size:
        sub = pts[others]
        dist, k = tree.query(sub * np.sqrt(roadmap.weights))
        for idx in np.argsort(dist)[:8].tolist():
            a, b = inside[k[idx]], sub[idx]
            out += [a + s * (b - a) for s in np.linspace(0.0, 1.0, 4)]
    return np.array(out) if out else None


# -------------------------------------------------------------------------------------------
# step 4: lazy certification


@dataclass
class _Run:
    """The mutable bookkeeping of one :func:`plan` call (never leaves it)."""

    problem: PlanningProblem
    legs_model: LegModel
    synthesize: SynthesizeFn
    clock: _Clock
    label_regions: tuple[Region, ...]
    times: dict
    legs: LegTable
    labels: dict
    calls: int = 0
    certificates: int = 0

    @property
    def hopeless(self) -> bool:
        """Every one of the first legs certified failed: more sampling will not help."""
        return self.certificates >= _HOPELESS and len(self.legs.rejected()) == self.certificates

    def timed(self, key: str, t0: float) -> None:
        self.times[key] += time.perf_counter() - t0

    def certify(self, roadmap: Roadmap, todo) -> None:
        t0 = time.perf_counter()
        for e in todo:
            if self.clock.expired():
                break
            self.legs = certify_legs(roadmap, duration=self.legs_model.duration,
                                     certify=self.legs_model.certify, previous=self.legs, only=[e])
            self.certificates += 1
        self.timed("legs", t0)

    def abstract(self, roadmap: Roadmap, uncertified: bool) -> Abstraction:
        t0 = time.perf_counter()
        self.legs = certify_legs(roadmap, duration=self.legs_model.duration, certify=None,
                                 previous=self.legs)
        self.timed("legs", t0)
        t0 = time.perf_counter()
        ab = build_abstraction(roadmap, self.label_regions, dwell=self.problem.dwell,
                               legs=self.legs, include_uncertified=uncertified,
                               label_cache=self.labels)
        self.timed("abstraction", t0)
        return ab

    def solve(self, ab: Abstraction) -> SynthesisOutcome:
        t0 = time.perf_counter()
        out = self.synthesize(ab.system_dict, self.problem.formula)
        self.calls += 1
        self.timed("synthesis", t0)
        return out

    def certify_routes(self, roadmap: Roadmap, hubs) -> None:
        """Certify both directions of the shortest routes between the hubs until they hold.

        Dijkstra is cheap and a policy mostly runs on these routes, so rerouting around a
        failed leg here saves syntheses on the larger graphs.
        """
        while not self.clock.expired() and not self.hopeless:
            self.legs = certify_legs(roadmap, duration=self.legs_model.duration, certify=None,
                                     previous=self.legs)
            route = _skeleton(roadmap, self.legs, hubs)
            todo = sorted({e for i, j in route for e in ((i, j), (j, i))
                           if self.legs.legs[e][1] is None})
            if not todo:
                return
            self.certify(roadmap, todo)

    def lazy(self, roadmap: Roadmap, hubs) -> tuple[Abstraction | None, SynthesisOutcome | None]:
        """Synthesize on the candidates, certify what the policy uses, repeat (LazyPRM)."""
        ab, out = None, None
        self.certify_routes(roadmap, hubs)
        while not self.clock.expired() and not self.hopeless:
            ab = self.abstract(roadmap, uncertified=True)
            out = self.solve(ab)
            if not out.realizable:
                return ab, out
            used = [(int(ab.leg_from[k]), int(ab.leg_to[k]))
                    for k in (ab.index(s) for s in out.used_states)]
            todo = sorted(e for e in used if e[0] != e[1] and self.legs.legs[e][1] is None)
            if todo:
                self.certify(roadmap, todo)
                self.certify_routes(roadmap, hubs)
                continue
            if any(self.legs.legs[(i, j)][1] is None
                   for i, j in zip(ab.leg_from.tolist(), ab.leg_to.tolist(), strict=True) if i != j):
                # Theorem 2's abstraction: the certified legs only. The policy just found lives
                # on them, so the mission stays realizable; the answer is re-synthesized there.
                ab = self.abstract(roadmap, uncertified=False)
                out = self.solve(ab)
            return ab, out
        return ab, None


# -------------------------------------------------------------------------------------------


def _auto_samples(roadmap: Roadmap) -> int:
    ball = ball_volume(FLOOR_RHO * roadmap.rho, roadmap.workspace.dim)
    return int(min(1000, max(60, math.ceil(2.0 * roadmap.free_volume / ball))))


def plan(problem: PlanningProblem, legs: LegModel, config: PlannerConfig = PlannerConfig(),
         synthesize: SynthesizeFn | None = None) -> PlanResult:
    """Find a barrier-certified abstraction with a policy for the mission, or say why not.

    Parameters
    ----------
    problem : PlanningProblem
    legs : LegModel
        T_ij and the reach-barrier certificate of a leg.
    config : PlannerConfig
    synthesize : callable (system_dict, formula) -> SynthesisOutcome, optional
        Default :func:`default_synthesizer` (barrierplan.discrete, exact).

    Returns
    -------
    PlanResult
        Realizable: the abstraction of certified legs and the synthesizer's result for it.
        Otherwise a :class:`Diagnosis` of kind specification, geometry or budget.
    """
    clock, wall = _Clock(config.time_budget), time.perf_counter()
    times = {"specification": 0.0, "geometry": 0.0, "sampling": 0.0, "legs": 0.0,
             "abstraction": 0.0, "synthesis": 0.0}
    formula = problem.formula
    aps = ltl.propositions(formula)
    targets = sorted(aps - problem.forbidden)
    t0 = time.perf_counter()
    letters = workspace_letters(problem.regions, aps, problem.workspace)
    diagnosis = _specification(problem, letters)
    needed = () if diagnosis else needed_propositions(formula, letters, targets)
    times["specification"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    roadmap = build_roadmap(problem.start, problem.workspace, problem.regions,
                            config.roadmap_settings(problem.epsilon, problem.weights),
                            forbidden=problem.forbidden, goals=targets)
    if diagnosis is None:
        diagnosis = _geometry(roadmap, needed)
    times["geometry"] = time.perf_counter() - t0
    run = _Run(problem, legs, synthesize or default_synthesizer(formula), clock,
               tuple(r for r in problem.regions if not r.labels & problem.forbidden), times,
               LegTable({}), {})
    n0 = config.samples or _auto_samples(roadmap)
    n_max = config.max_samples or min(5000, max(1000, 10 * n0))
    rng = np.random.default_rng(config.seed)
    ab, out, rounds = None, None, 0
    if diagnosis is None:
        t0 = time.perf_counter()
        roadmap = roadmap.extend(min(n0, n_max - 1), rng, deadline=clock.deadline)
        run.timed("sampling", t0)
        while True:
            rounds += 1
            comp = roadmap.components()
            hubs, missing = _hubs(roadmap, comp, list(needed) + [p for p in targets if p not in needed])
            if not set(missing) & set(needed):
                route = _skeleton(roadmap, run.legs, hubs)
                graphs = [route, _sparse(roadmap, run.legs, route)]
                if roadmap.edges.shape[0] <= _WHOLE_ROADMAP_EDGES:
                    graphs.append(roadmap.edges.tolist())
                for edges in graphs:
                    tried, out = run.lazy(roadmap.with_edges(edges), hubs)
                    ab = tried or ab
                    if out is not None and out.realizable:
                        break
                if out is not None and out.realizable:
                    break
            if (clock.expired() or rounds >= config.max_rounds or run.hopeless
                    or roadmap.n_waypoints >= n_max):
                break
            t0 = time.perf_counter()
            grow = min(max(n0 // 2, roadmap.n_waypoints // 2), n_max - roadmap.n_waypoints)
            roadmap = roadmap.extend(grow, rng, focus=_focus(roadmap, comp, missing or targets),
                                     deadline=clock.deadline)
            run.timed("sampling", t0)
        realizable = out is not None and out.realizable
        if not realizable:
            diagnosis = _budget(roadmap, run, needed, targets, out, config, n_max, rounds)
    else:
        realizable = False
    if ab is None:
        ab = run.abstract(roadmap.with_edges([]), uncertified=False)
    times["total"] = time.perf_counter() - wall
    stats = PlanStats(
        rounds=rounds, waypoints=roadmap.n_waypoints, edges=int(roadmap.edges.shape[0]),
        states=ab.n_states, inputs=ab.n_inputs, transitions=ab.n_transitions,
        rejected_legs=len(run.legs.rejected()), certified_legs=run.certificates,
        synthesis_calls=run.calls, samples=int(n0), max_samples=int(n_max),
        connection_radius=float(roadmap.radius(roadmap.n_waypoints)),
        voxel_m=float(roadmap.space.cell), free_space_components=roadmap.space.n_components,
        times=MappingProxyType(times),
    )
    return PlanResult(realizable=bool(realizable), result=None if out is None else out.result,
                      abstraction=ab, roadmap=roadmap, diagnosis=None if realizable else diagnosis,
                      needed=tuple(needed), stats=stats)


def _budget(roadmap, run: _Run, needed, targets, out, config: PlannerConfig, n_max: int,
            rounds: int) -> Diagnosis:
    """The honest "not found": what was tried, what is missing, which keys raise the budget."""
    spent = (f"{roadmap.n_waypoints} waypoints (max_samples {n_max}) in {rounds} round"
             f"{'s' if rounds != 1 else ''} (max_rounds {config.max_rounds}), "
             f"{run.clock.elapsed():.1f} s of CPU (time_budget {config.time_budget:g} s)")
    raise_keys = "raise planner.max_samples, planner.max_rounds or planner.time_budget"
    comp = roadmap.components()
    _, missing = _hubs(roadmap, comp, list(needed) + [p for p in targets if p not in needed])
    missing_needed = [p for p in missing if p in needed]
    rejected = len(run.legs.rejected())
    if rejected and rejected >= run.certificates:
        msg = (f"budget: every leg tried failed its barrier certificate ({rejected} of "
               f"{run.certificates}) within {spent}, so the planner stopped; shorter legs "
               "(planner.connection_radius), a "
               "slower reference ([reference] max_speed, max_acceleration) or a smaller "
               "[disturbance] bound help")
        return Diagnosis(DiagnosisKind.BUDGET, msg)
    if missing_needed:
        names = [r.name for r in roadmap.regions for p in missing_needed if p in r.labels]
        msg = (f"budget: no route from the start to {', '.join(missing_needed)} was found within "
               f"{spent}; the free space is not proven to separate them (they are connected on "
               f"the {roadmap.space.cell:.2g} m voxel map), so the mission may still be possible: "
               f"{raise_keys}")
        return Diagnosis(DiagnosisKind.BUDGET, msg, tuple(dict.fromkeys(names)))
    inner = out.diagnosis if out is not None and not out.realizable else ""
    if out is None:
        msg = (f"budget: the time budget ran out while certifying and synthesizing ({spent}); "
               f"{raise_keys}")
    else:
        msg = (f"budget: every region the mission needs is reachable, but no policy was found on "
               f"the abstraction sampled within {spent}"
               + (f" ({rejected} legs failed their barrier certificate)" if rejected else "")
               + (f"; the synthesizer says: {inner}" if inner else "")
               + f"; more waypoints give more routes: {raise_keys}")
    return Diagnosis(DiagnosisKind.BUDGET, msg)


def planning_problem(start, workspace: Box, regions, formula, *, epsilon: float, weights,
                     dwell: float) -> PlanningProblem:
    """Build a :class:`PlanningProblem`, deriving the forbidden propositions from the formula.

    Parameters
    ----------
    start : array_like, shape (d,)
        Hover position at t = 0, m.
    workspace : Box
        The flight box, m.
    regions : iterable of Region
        The labelled regions, forbidden ones already grown by the vehicle's size.
    formula : Formula or str
        The LTL\\X mission.
    epsilon : float
        ε of eq. (13), the tube radius (weighted m).
    weights : array_like, shape (d,)
        The barrier's norm weights W.
    dwell : float
        Hold time in an invariance state ξ_jj, s.

    Returns
    -------
    PlanningProblem
        With ``forbidden`` = :func:`forbidden_propositions` of the formula.

    Raises
    ------
    barrierplan.errors.ScenarioError
        ``start`` has not the workspace's dimension.
    """
    formula = ltl.parse(formula) if isinstance(formula, str) else formula
    start = np.asarray(start, float)
    if start.shape != (workspace.dim,):
        raise ScenarioError(f"start must have {workspace.dim} coordinates, got {start.tolist()}")
    return PlanningProblem(start, workspace, tuple(regions), formula,
                           forbidden_propositions(formula), float(epsilon),
                           np.asarray(weights, float), float(dwell))


def forbidden_propositions(formula) -> frozenset[str]:
    """Propositions p with a top-level conjunct ``G !p`` (or ``G !(p | q)``, ``G(!p & !q)``).

    The planner keeps every waypoint ball and tube away from regions carrying them; the
    synthesis still sees the labels, so this is only a pruning, never a change of meaning.

    Parameters
    ----------
    formula : Formula
        A parsed LTL\\X mission.

    Returns
    -------
    frozenset of str
        Empty when the mission forbids nothing everywhere.
    """
    out: set[str] = set()
    stack = [formula]
    while stack:
        c = stack.pop()
        if isinstance(c, ltl.And):
            stack.extend(c.operands)
            continue
        if not isinstance(c, ltl.Globally):
            continue
        body = [ltl.negate(c.operand)]  # G !p  <=>  G (body is false), body = p | q | ...
        while body:
            g = body.pop()
            if isinstance(g, ltl.Prop):
                out.add(g.name)
            elif isinstance(g, ltl.Or):
                body.extend(g.operands)
    return frozenset(out)
