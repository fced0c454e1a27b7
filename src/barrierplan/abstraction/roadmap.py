r"""Seeded sampling roadmap (PRM-like) of waypoints r_i in free space (Sections III-D and IV).

A waypoint r_i is admissible when its ball X_i = {r : ‖r − r_i‖_W ≤ ε} grown by ``clearance``
lies inside the workspace box and is disjoint from every forbidden region (a region carrying a
proposition the mission forbids, e.g. ``obstacle`` from ``G !obstacle``). Waypoint 0 is the
start position as given (it is where the robot is): only the forbidden-region test applies to
it. Two waypoints are connected when they are within ``connection_radius`` (weighted norm) and
the tube swept between their balls (grown by ``clearance``) is disjoint from every forbidden
region; since both end balls lie in the convex workspace, so does the tube.

Samples are biased toward the regions the mission needs (``goals``): with probability
``goal_bias`` a sample is drawn from the centres whose ball lies inside a goal region — the only
waypoints that count as a visit — otherwise uniformly from the workspace's admissible centres.
The roadmap is a value: :meth:`Roadmap.extend` returns a new, larger roadmap, and the same seed
gives the same roadmap.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from barrierplan.errors import ScenarioError

from .regions import Box, Region, Relation, Shape, center_box, relations, weighted_norm

__all__ = ["Roadmap", "build_roadmap"]


def _frozen(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Roadmap:
    r"""Waypoints and undirected, forbidden-free edges of the sampling planner.

    Attributes
    ----------
    waypoints : numpy.ndarray, shape (n, d)
        r_i (m); row 0 is the start.
    edges : numpy.ndarray of int, shape (m, 2)
        Undirected edges (i, j), i < j, in the order they were added.
    workspace : Box
    regions : tuple of Region
    forbidden : frozenset of str
        Propositions whose regions waypoints and tubes must avoid.
    goals : frozenset of str
        Propositions whose regions bias the sampling.
    epsilon : float
        Ball radius ε (weighted m).
    weights : numpy.ndarray, shape (d,)
    clearance : float
        Extra margin (weighted m) kept from forbidden regions and the workspace boundary.
    connection_radius : float
        Largest edge length (weighted m).
    max_neighbors : int
        A new waypoint tries at most this many nearest waypoints.
    goal_bias : float
        Probability of sampling inside a goal region.
    min_separation : float
        New waypoints closer than this (weighted m) to an existing one are rejected.
    bridge_bias : float
        Probability of a bridge-test sample (midpoint of two nearby colliding centres), which
        finds narrow passages between forbidden regions.
    rejected_samples : int
        Candidates drawn but not admissible (a diagnostic).
    """

    waypoints: np.ndarray
    edges: np.ndarray
    workspace: Box
    regions: tuple[Region, ...]
    forbidden: frozenset[str]
    goals: frozenset[str]
    epsilon: float
    weights: np.ndarray
    clearance: float
    connection_radius: float
    max_neighbors: int
    goal_bias: float
    min_separation: float
    bridge_bias: float = 0.0
    rejected_samples: int = 0
    _forbidden_shapes: tuple[Shape, ...] = field(default=(), repr=False, compare=False)
    _goal_centers: tuple[Shape, ...] = field(default=(), repr=False, compare=False)
    _free_centers: Box | None = field(default=None, repr=False, compare=False)

    @property
    def n_waypoints(self) -> int:
        return self.waypoints.shape[0]

    # ----------------------------------------------------------------------------------
    def _admissible(self, points: np.ndarray) -> np.ndarray:
        """Return which candidate centres are admissible waypoints (ball + clearance free)."""
        ok = (
            self._free_centers.contains(points)
            if self._free_centers is not None
            else (np.zeros(points.shape[0], bool))
        )
        rho = self.epsilon + self.clearance
        for shape in self._forbidden_shapes:
            if not ok.any():
                break
            ok &= relations(points, points, rho, self.weights, shape) == Relation.DISJOINT
        return ok

    def _tubes_free(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ok = np.ones(a.shape[0], bool)
        rho = self.epsilon + self.clearance
        for shape in self._forbidden_shapes:
            if not ok.any():
                break
            idx = np.flatnonzero(ok)
            ok[idx] = relations(a[idx], b[idx], rho, self.weights, shape) == Relation.DISJOINT
        return ok

    def _collides(self, points: np.ndarray) -> np.ndarray:
        """Return which centres' balls (grown by clearance) meet a forbidden region."""
        hit = np.zeros(points.shape[0], bool)
        rho = self.epsilon + self.clearance
        for shape in self._forbidden_shapes:
            hit |= relations(points, points, rho, self.weights, shape) != Relation.DISJOINT
        return hit

    def _draw(self, rng: np.random.Generator, count: int) -> np.ndarray:
        d = self.workspace.dim
        out = np.empty((count, d))
        kind = rng.random(count)
        goal = kind < self.goal_bias if self._goal_centers else np.zeros(count, bool)
        bridge = ~goal & (kind >= 1.0 - self.bridge_bias)
        which = rng.integers(0, max(len(self._goal_centers), 1), size=count)
        unit = rng.random((count, d))
        offset = rng.normal(0.0, 1.0, (count, d)) * (self.epsilon + self.clearance)
        free = self._free_centers
        for k in range(count):
            if goal[k]:
                lo, hi = self._goal_centers[which[k]].bounds()
            elif free is not None:
                lo, hi = free.lower, free.upper
            else:
                lo, hi = self.workspace.lower, self.workspace.upper
            out[k] = lo + unit[k] * (hi - lo)
        # Bridge test (Hsu et al. 2003): the midpoint of two nearby colliding centres is
        # likely to lie in a narrow passage; otherwise keep the uniform sample.
        idx = np.flatnonzero(bridge)
        if idx.size:
            x1, x2 = out[idx], out[idx] + offset[idx] / np.sqrt(self.weights)
            both = self._collides(x1) & self._collides(x2)
            out[idx[both]] = 0.5 * (x1[both] + x2[both])
        return out

    def extend(self, n_new: int, rng: np.random.Generator, *, max_tries: int = 50) -> Roadmap:
        """Return a roadmap with up to ``n_new`` more admissible waypoints and their edges.

        Parameters
        ----------
        n_new : int
            Waypoints to add.
        rng : numpy.random.Generator
            Source of randomness (the only one: same generator state, same roadmap).
        max_tries : int
            Candidates drawn per requested waypoint before giving up (narrow free space).

        Returns
        -------
        Roadmap
            Fewer than ``n_new`` waypoints are added only when ``n_new * max_tries``
            candidates were not enough.
        """
        if not isinstance(n_new, int | np.integer) or n_new < 0:
            raise ValueError(f"n_new must be a non-negative integer, got {n_new!r}")
        points = [p for p in self.waypoints]
        edges = [tuple(e) for e in self.edges.tolist()]
        rejected = self.rejected_samples
        added = 0
        budget = n_new * max_tries
        batch = max(16, 2 * n_new)
        while added < n_new and budget > 0:
            candidates = self._draw(rng, min(batch, budget))
            budget -= candidates.shape[0]
            ok = self._admissible(candidates)
            for c, good in zip(candidates, ok, strict=True):
                if added >= n_new:
                    break
                if good and self.min_separation > 0:
                    near = weighted_norm(np.asarray(points) - c, self.weights)
                    good = bool(np.min(near) >= self.min_separation)
                if not good:
                    rejected += 1
                    continue
                new = len(points)
                points.append(c)
                added += 1
                edges.extend(self._connect(np.asarray(points), new))
        edge_array = np.array(edges, dtype=np.int64).reshape(-1, 2)
        return replace(
            self,
            waypoints=_frozen(np.asarray(points).reshape(-1, self.workspace.dim)),
            edges=_frozen(edge_array, dtype=np.int64),
            rejected_samples=rejected,
        )

    def add_waypoints(self, points) -> Roadmap:
        """Return a roadmap with the given waypoints appended (in order) and connected.

        Parameters
        ----------
        points : array_like, shape (k, d)

        Raises
        ------
        ScenarioError
            If a point is not admissible (its ball, grown by clearance, leaves the workspace
            or meets a forbidden region).
        """
        new = np.atleast_2d(np.asarray(points, dtype=float))
        if new.shape[1] != self.workspace.dim or not np.all(np.isfinite(new)):
            raise ScenarioError(f"waypoints must be finite {self.workspace.dim}-vectors, got {new}")
        ok = self._admissible(new)
        if not ok.all():
            bad = new[~ok][0].tolist()
            raise ScenarioError(
                f"waypoint {bad}: its ball of radius {self.epsilon + self.clearance:g} leaves the "
                f"workspace or meets a region labelled {sorted(self.forbidden)}; move it"
            )
        pts = np.vstack([self.waypoints, new])
        edges = [tuple(e) for e in self.edges.tolist()]
        for k in range(self.n_waypoints, pts.shape[0]):
            edges.extend(self._connect(pts, k))
        return replace(
            self,
            waypoints=_frozen(pts),
            edges=_frozen(np.array(edges, dtype=np.int64).reshape(-1, 2), dtype=np.int64),
        )

    def _connect(self, points: np.ndarray, new: int) -> list[tuple[int, int]]:
        if new == 0:
            return []
        dist = weighted_norm(points[:new] - points[new], self.weights)
        order = np.argsort(dist, kind="stable")
        order = order[dist[order] <= self.connection_radius][: self.max_neighbors]
        if order.size == 0:
            return []
        a = np.repeat(points[new][None], order.size, axis=0)
        free = self._tubes_free(points[order], a)
        return [(int(i), new) for i in order[free]]

    def with_edges(self, edges) -> Roadmap:
        """Return the same waypoints with only ``edges`` (a subset, as (i, j) pairs, i < j)."""
        e = np.array(sorted({(min(a, b), max(a, b)) for a, b in edges}), dtype=np.int64)
        known = {tuple(x) for x in self.edges.tolist()}
        extra = [tuple(x) for x in e.reshape(-1, 2).tolist() if tuple(x) not in known]
        if extra:
            raise ValueError(f"edges {extra[:3]} are not in the roadmap")
        return replace(self, edges=_frozen(e.reshape(-1, 2), dtype=np.int64))

    # ----------------------------------------------------------------------------------
    def visits(self, proposition: str) -> np.ndarray:
        """Return the indices of waypoints whose ball lies inside a region labelled so.

        Only such waypoints certainly show ``proposition`` while hovering (state ξ_ii).
        """
        hit = np.zeros(self.n_waypoints, bool)
        for region in self.regions:
            if proposition in region.labels:
                rel = relations(
                    self.waypoints, self.waypoints, self.epsilon, self.weights, region.shape
                )
                hit |= rel == Relation.CONTAINED
        return np.flatnonzero(hit)

    def components(self) -> np.ndarray:
        """Return the connected-component index of every waypoint (component of 0 is 0)."""
        parent = np.arange(self.n_waypoints)

        def find(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i, j in self.edges.tolist():
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
        roots = np.array([find(i) for i in range(self.n_waypoints)])
        _, labels = np.unique(roots, return_inverse=True)
        return labels

    def goal_fits(self) -> dict[str, bool]:
        """Return, per goal proposition, whether some region carrying it can hold a ball."""
        fits = {}
        for p in sorted(self.goals):
            fits[p] = any(
                center_box(r.shape, self.epsilon, self.weights) is not None
                for r in self.regions
                if p in r.labels
            )
        return fits


def build_roadmap(
    start,
    workspace: Box,
    regions,
    *,
    epsilon: float,
    weights,
    forbidden,
    goals=None,
    n_samples: int = 0,
    rng: np.random.Generator | int | None = 0,
    clearance: float = 0.0,
    connection_radius: float | None = None,
    max_neighbors: int = 6,
    goal_bias: float = 0.3,
    min_separation: float | None = None,
    bridge_bias: float = 0.3,
) -> Roadmap:
    r"""Return a roadmap with the start as waypoint 0 plus ``n_samples`` sampled waypoints.

    Parameters
    ----------
    start : array_like, shape (d,)
        Start position r_0 (m); its ball must be disjoint from every forbidden region.
    workspace : Box
    regions : sequence of Region
    epsilon : float
        ε of eq. (13) (weighted m).
    weights : array_like, shape (d,)
        The barrier's ``norm_weights``.
    forbidden : iterable of str
        Propositions the mission forbids (``G !p``).
    goals : iterable of str, optional
        Propositions to bias sampling toward; default: every label not forbidden.
    n_samples : int
    rng : numpy.random.Generator or int or None
        Generator or seed.
    clearance : float
        Extra margin kept from forbidden regions and the workspace boundary (sampled
        waypoints only).
    connection_radius : float, optional
        Default ``max(8 ε, 0.3 × workspace diagonal)``.
    max_neighbors : int
    goal_bias : float in [0, 1]
    min_separation : float, optional
        Default ε / 4.
    bridge_bias : float in [0, 1 − goal_bias]
        Share of bridge-test samples (narrow passages).

    Raises
    ------
    ScenarioError
        If the start's ball meets a forbidden region, or an argument is out of range.

    Examples
    --------
    >>> ws = Box([0, 0, 0], [40, 40, 15])
    >>> obstacle = Region("o1", Box([10, 10, 0], [14, 30, 15]), frozenset({"obstacle"}))
    >>> rm = build_roadmap([2, 2, 5], ws, [obstacle], epsilon=2.0, weights=[1, 1, 1],
    ...                    forbidden={"obstacle"}, n_samples=20, rng=1)
    >>> rm.n_waypoints, rm.waypoints[0].tolist()
    (21, [2.0, 2.0, 5.0])
    """
    if not isinstance(workspace, Box):
        raise ScenarioError(f"workspace must be a Box, got {type(workspace).__name__}")
    regions = tuple(regions)
    forbidden = frozenset(forbidden)
    if goals is None:
        goals = frozenset().union(*(r.labels for r in regions)) - forbidden
    goals = frozenset(goals)
    w = np.array(weights, float)
    if w.shape != (workspace.dim,) or np.any(w <= 0):
        raise ScenarioError(f"norm weights must be {workspace.dim} positive numbers, got {weights}")
    w.setflags(write=False)
    if not (np.isfinite(epsilon) and epsilon > 0):
        raise ScenarioError(f"epsilon must be positive, got {epsilon}")
    if not (np.isfinite(clearance) and clearance >= 0):
        raise ScenarioError(f"clearance must be >= 0, got {clearance}")
    if not (0.0 <= goal_bias <= 1.0 and 0.0 <= bridge_bias <= 1.0 - goal_bias):
        raise ScenarioError(
            f"goal_bias {goal_bias} and bridge_bias {bridge_bias} must be >= 0 with sum <= 1"
        )
    if connection_radius is None:
        diag = float(weighted_norm(workspace.upper - workspace.lower, w))
        connection_radius = max(8.0 * epsilon, 0.3 * diag)
    if min_separation is None:
        min_separation = epsilon / 4.0
    r0 = np.array(start, float)
    if r0.shape != (workspace.dim,) or not np.all(np.isfinite(r0)):
        raise ScenarioError(f"start must be {workspace.dim} finite numbers, got {start}")
    forbidden_regions = [r for r in regions if r.labels & forbidden]
    for region in forbidden_regions:
        rel = relations(r0[None], r0[None], epsilon, w, region.shape)[0]
        if rel != Relation.DISJOINT:
            raise ScenarioError(
                f"the start {r0.tolist()}'s ball of radius {epsilon} meets region "
                f"{region.name!r} (labels {sorted(region.labels)}, forbidden); move the start "
                "or the region"
            )
    if not workspace.contains(r0):
        raise ScenarioError(
            f"start {r0.tolist()} lies outside the workspace "
            f"{workspace.lower.tolist()}..{workspace.upper.tolist()}"
        )
    goal_centers = []
    for region in regions:
        if region.labels & goals and not region.labels & forbidden:
            cb = center_box(region.shape, epsilon, w)
            if cb is not None:
                free = center_box(workspace, epsilon + clearance, w)
                # Sample the part of the goal's centres that also lies in the workspace.
                lo, hi = cb.bounds()
                if free is not None:
                    lo, hi = np.maximum(lo, free.lower), np.minimum(hi, free.upper)
                if np.all(lo <= hi):
                    goal_centers.append(Box(lo, hi))
    roadmap = Roadmap(
        waypoints=_frozen(r0[None]),
        edges=_frozen(np.zeros((0, 2), np.int64), dtype=np.int64),
        workspace=workspace,
        regions=regions,
        forbidden=forbidden,
        goals=goals,
        epsilon=float(epsilon),
        weights=w,
        clearance=float(clearance),
        connection_radius=float(connection_radius),
        max_neighbors=int(max_neighbors),
        goal_bias=float(goal_bias),
        min_separation=float(min_separation),
        bridge_bias=float(bridge_bias),
        _forbidden_shapes=tuple(r.shape for r in forbidden_regions),
        _goal_centers=tuple(goal_centers),
        _free_centers=center_box(workspace, epsilon + clearance, w),
    )
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    return roadmap.extend(n_samples, rng) if n_samples else roadmap
