r"""Seeded sampling roadmap (PRM*) of waypoints r_i in free space (Sections III-D and IV).

A waypoint r_i is admissible when its ball X_i = {r : ‖r − r_i‖_W ≤ ε} grown by ``clearance``
(radius ρ = ε + clearance) lies inside the workspace box and misses every forbidden region (a
region carrying a proposition the mission forbids, e.g. ``obstacle`` from ``G !obstacle``).
Waypoint 0 is the start as given (it is where the robot is): only the forbidden-region test
with radius ε applies to it. Two waypoints are joined when the tube of radius ρ swept between
them misses every forbidden region; since both end balls lie in the convex workspace, so does
the tube.

**Connection** is symmetric, as in PRM* (Karaman & Frazzoli 2011): every new waypoint is
tried against *every* waypoint within the connection radius r(n), earlier ones included, so
the roadmap's components are those of the free space at that sampling and radius — no
nearest-k cap can split a connected space. By default

.. math:: r(n) = \max\!\big(6\rho,\; \gamma\,(\log n / n)^{1/d}\big),\qquad
          \gamma = 1.1 \cdot 2 (1 + 1/d)^{1/d} (\mu_{free} / \zeta_d)^{1/d},

with μ_free the volume of the free centres reachable from the start (from the voxel map of
:mod:`.freespace`) and ζ_d the unit ball's volume; the floor keeps legs several tubes long.

**Sampling** mixes, per candidate:

* *coverage*: uniform over the voxels that may hold a free centre **in the start's component**
  of the free space (nothing is sampled where no tube from the start can go);
* *goals* (``goal_bias``): inside the centres whose ball lies in a region the mission names —
  the only waypoints that count as a visit;
* *gaps* (``gap_bias``): on the medial plane between two forbidden boxes (or a box and the
  workspace boundary) that face each other across a gap a tube fits through, extended beyond
  the gap's ends — doorways, slots and the space between pillars, however narrow;
* *bridges* (``bridge_bias``): the midpoint of two nearby blocked centres (Hsu et al. 2003);
* *focus* (when the planner asks): Gaussian around points where two roadmap components came
  closest, i.e. at the region that blocks a needed connection.

The roadmap is a value: :meth:`Roadmap.extend` returns a new, larger roadmap, and the same seed
gives the same roadmap.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from barrierplan.errors import ScenarioError

from .freespace import FreeSpace
from .obstacles import ObstacleIndex
from .regions import Box, Region, Relation, Shape, center_box, relations

__all__ = ["Roadmap", "RoadmapSettings", "budget_clock", "build_roadmap", "prm_star_radius"]

#: Volume of the unit ball in 1, 2 and 3 dimensions (ζ_d of PRM*'s bound).
_UNIT_BALL = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}
#: Legs are never shorter than this many tube radii ρ: r(n) is floored at FLOOR_RHO · ρ.
FLOOR_RHO = 6.0


def budget_clock() -> float:
    """Return this process's CPU time, s: the clock the planner's ``time_budget`` is read on.

    CPU time, not wall time, so that other processes' load does not change the planner's
    answer: on a machine shared by ten jobs the same scenario plans as on a quiet one, only
    slower. It is the whole process's: XLA compiles on threads of its own (the leg
    certifier's compile on an empty cache is ~4 of 5.6 CPU s of the built-in plan, outside
    the planning thread), and ``run`` compiles the flight's loop beside the planner, so on
    an empty compilation cache those compiles count toward the budget too.

    Returns
    -------
    float
        ``time.process_time()``, s (all threads of this process).
    """
    return time.process_time()


def ball_volume(radius: float, dim: int) -> float:
    """Volume of a ball of ``radius`` in ``dim`` dimensions (m^dim).

    Parameters
    ----------
    radius : float
        The ball's radius, m.
    dim : int
        1, 2 or 3.

    Returns
    -------
    float
        ζ_d · radius^d, m^dim.
    """
    return _UNIT_BALL[dim] * radius ** dim


def _frozen(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


def prm_star_radius(n: int, free_volume: float, dim: int, floor: float) -> float:
    r"""PRM*'s connection radius for ``n`` waypoints, never below ``floor`` (weighted m).

    :math:`\max(\text{floor}, \gamma (\log n / n)^{1/d})` with γ 10% above Karaman and
    Frazzoli's bound :math:`2(1 + 1/d)^{1/d}(\mu_{free}/\zeta_d)^{1/d}`.

    Parameters
    ----------
    n : int
        Number of waypoints (at least 2 is used).
    free_volume : float
        μ_free, the volume of the free centres, m^dim.
    dim : int
        The dimension d (1, 2 or 3).
    floor : float
        Smallest radius returned, weighted m.

    Returns
    -------
    float
        r(n), weighted m.

    Examples
    --------
    >>> round(prm_star_radius(100, 20000.0, 3, 0.0), 2)
    14.61
    """
    n = max(int(n), 2)
    gamma = 1.1 * 2.0 * (1.0 + 1.0 / dim) ** (1.0 / dim) * (free_volume / _UNIT_BALL[dim]) ** (
        1.0 / dim)
    return max(float(floor), gamma * (math.log(n) / n) ** (1.0 / dim))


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
    connection_radius : float or None
        Fixed largest edge length (weighted m); None: PRM*'s r(n) (:func:`prm_star_radius`).
    goal_bias, gap_bias, bridge_bias : float
        Shares of goal, gap and bridge samples (the rest is coverage).
    min_separation : float
        New waypoints closer than this (weighted m) to an existing one are rejected.
    space : FreeSpace
        The conservative voxel map of the free centres (components, what blocks them).
    rejected_samples : int
        Candidates drawn but not admissible (a diagnostic).
    obstacles : ObstacleIndex
        The forbidden shapes indexed for tubes of radius ρ = ε + clearance.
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
    connection_radius: float | None
    goal_bias: float
    gap_bias: float
    bridge_bias: float
    min_separation: float
    space: FreeSpace
    obstacles: ObstacleIndex = field(repr=False)
    rejected_samples: int = 0
    _goal_centers: tuple[Box, ...] = field(default=(), repr=False)
    _gaps: tuple[Box, ...] = field(default=(), repr=False)
    _free_centers: Box | None = field(default=None, repr=False)
    _voxels: np.ndarray = field(default=None, repr=False)  # flat ids of start-component voxels

    @property
    def n_waypoints(self) -> int:
        """The number of waypoints, the start included."""
        return self.waypoints.shape[0]

    @property
    def rho(self) -> float:
        """ρ = ε + clearance (weighted m): what waypoint balls and tubes keep from obstacles."""
        return self.epsilon + self.clearance

    @property
    def free_volume(self) -> float:
        """Volume of the voxels reachable from the start (weighted m^d), for r(n)."""
        return float(self._voxels.size * self.space.cell ** self.workspace.dim
                     * np.sqrt(np.prod(self.weights)))

    def radius(self, n: int) -> float:
        """The connection radius (weighted m) when the roadmap has ``n`` waypoints.

        Parameters
        ----------
        n : int
            Number of waypoints.

        Returns
        -------
        float
            ``connection_radius`` if fixed, else PRM*'s r(n) floored at ``FLOOR_RHO`` · ρ.
        """
        if self.connection_radius is not None:
            return self.connection_radius
        return prm_star_radius(n, self.free_volume, self.workspace.dim, FLOOR_RHO * self.rho)

    # ----------------------------------------------------------------------------------
    def _admissible(self, points: np.ndarray) -> np.ndarray:
        """Which candidate centres are admissible waypoints (ball + clearance free)."""
        if self._free_centers is None:
            return np.zeros(points.shape[0], bool)
        ok = self._free_centers.contains(points)
        ok &= self.space.component_at(points) == self._start_component
        idx = np.flatnonzero(ok)
        ok[idx] = self.obstacles.balls_free(points[idx])
        return ok

    @property
    def _start_component(self) -> int:
        return int(self.space.component_at(self.waypoints[:1])[0])

    def _draw(self, rng: np.random.Generator, count: int, focus: np.ndarray | None) -> np.ndarray:
        d = self.workspace.dim
        kind = rng.random(count)
        unit = rng.random((count, d))
        out = np.empty((count, d))
        # coverage: a random voxel of the start's component, then uniform inside it
        vox = np.array(np.unravel_index(rng.choice(self._voxels, count), self.space.component.shape)).T
        out[:] = self.space.lower + (vox + unit) * self.space.cell
        edges = np.cumsum([self.goal_bias if self._goal_centers else 0.0,
                           self.gap_bias if self._gaps else 0.0,
                           self.bridge_bias,
                           0.25 if focus is not None and len(focus) else 0.0])
        goal = kind < edges[0]
        gap = (kind >= edges[0]) & (kind < edges[1])
        bridge = (kind >= edges[1]) & (kind < edges[2])
        near = (kind >= edges[2]) & (kind < edges[3])
        for mask, boxes in ((goal, self._goal_centers), (gap, self._gaps)):
            idx = np.flatnonzero(mask)
            if idx.size:
                pick = rng.integers(0, len(boxes), idx.size)
                lo = np.array([boxes[k].lower for k in pick])
                hi = np.array([boxes[k].upper for k in pick])
                out[idx] = lo + unit[idx] * (hi - lo)
        sigma = self.rho / np.sqrt(self.weights)
        idx = np.flatnonzero(near)
        if idx.size:
            centre = focus[rng.integers(0, len(focus), idx.size)]
            out[idx] = centre + rng.normal(0.0, 1.0, (idx.size, d)) * sigma
        # Bridge test: the midpoint of two nearby blocked centres lies in a narrow passage.
        idx = np.flatnonzero(bridge)
        if idx.size:
            x1 = out[idx]
            x2 = x1 + rng.normal(0.0, 1.0, (idx.size, d)) * sigma
            both = ~self.obstacles.balls_free(x1) & ~self.obstacles.balls_free(x2)
            out[idx[both]] = 0.5 * (x1[both] + x2[both])
        return out

    def extend(self, n_new: int, rng: np.random.Generator, *, focus=None,
               deadline: float | None = None, max_tries: int = 50) -> Roadmap:
        """Return a roadmap with up to ``n_new`` more admissible waypoints and their edges.

        Parameters
        ----------
        n_new : int
            Waypoints to add.
        rng : numpy.random.Generator
            Source of randomness (the only one: same generator state, same roadmap).
        focus : array_like, shape (k, d), optional
            Points to sample around (where the planner needs a connection).
        deadline : float, optional
            :func:`budget_clock` value (CPU s) after which no more candidates are drawn.
        max_tries : int
            Candidates drawn per requested waypoint before giving up (narrow free space).

        Returns
        -------
        Roadmap
            Fewer than ``n_new`` waypoints are added only when the tries or the time ran out.
        """
        if not isinstance(n_new, int | np.integer) or n_new < 0:
            raise ValueError(f"n_new must be a non-negative integer, got {n_new!r}")
        focus = None if focus is None else np.atleast_2d(np.asarray(focus, float))
        points = self.waypoints
        rejected = self.rejected_samples
        sw = np.sqrt(self.weights)
        budget = n_new * max_tries
        added = 0
        while added < n_new and budget > 0 and (deadline is None or budget_clock() < deadline):
            want = n_new - added
            batch = min(max(32, 2 * want), budget)
            budget -= batch
            cand = self._draw(rng, batch, focus)
            ok = self._admissible(cand)
            cand = cand[ok]
            rejected += batch - cand.shape[0]
            keep = _separated(cand * sw, points * sw, self.min_separation)[:want]
            rejected += cand.shape[0] - keep.size
            points = np.vstack([points, cand[keep]])
            added += keep.size
        new_edges = self._connect(points, self.n_waypoints)
        return replace(
            self,
            waypoints=_frozen(points),
            edges=_frozen(np.vstack([self.edges, new_edges]), dtype=np.int64),
            rejected_samples=rejected,
        )

    def add_waypoints(self, points) -> Roadmap:
        """Return a roadmap with the given waypoints appended (in order) and connected.

        Parameters
        ----------
        points : array_like, shape (k, d)
            New waypoints, m; each ball (grown by the clearance) must be free.

        Returns
        -------
        Roadmap
            A new roadmap; ``self`` is unchanged.

        Raises
        ------
        ScenarioError
            If a point is not admissible (its ball, grown by clearance, leaves the workspace
            or meets a forbidden region).
        """
        new = np.atleast_2d(np.asarray(points, dtype=float))
        if new.shape[1] != self.workspace.dim or not np.all(np.isfinite(new)):
            raise ScenarioError(f"waypoints must be finite {self.workspace.dim}-vectors, got {new}")
        ok = (self._free_centers.contains(new) if self._free_centers is not None
              else np.zeros(new.shape[0], bool)) & self.obstacles.balls_free(new)
        if not ok.all():
            bad = new[~ok][0].tolist()
            raise ScenarioError(
                f"waypoint {bad}: its ball of radius {self.rho:g} leaves the workspace or meets "
                f"a region labelled {sorted(self.forbidden)}; move it"
            )
        pts = np.vstack([self.waypoints, new])
        edges = np.vstack([self.edges, self._connect(pts, self.n_waypoints)])
        return replace(self, waypoints=_frozen(pts), edges=_frozen(edges, dtype=np.int64))

    def _connect(self, points: np.ndarray, first_new: int) -> np.ndarray:
        """Edges (i, j), i < j, j >= first_new, within r(n) whose tube is free."""
        n = points.shape[0]
        if n <= first_new or n < 2:
            return np.zeros((0, 2), np.int64)
        y = points * np.sqrt(self.weights)
        tree = cKDTree(y)
        pairs = tree.query_ball_point(y[first_new:], self.radius(n), return_sorted=True)
        rows = [np.asarray(p, np.int64) for p in pairs]
        j = np.repeat(np.arange(first_new, n), [r.size for r in rows])
        i = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        keep = i < j
        i, j = i[keep], j[keep]
        free = self.obstacles.tubes_free(points[i], points[j])
        order = np.lexsort((i[free], j[free]))
        return np.stack([i[free][order], j[free][order]], axis=1).astype(np.int64)

    def with_edges(self, edges) -> Roadmap:
        """Return the same waypoints with only ``edges`` (a subset, as (i, j) pairs, i < j).

        Parameters
        ----------
        edges : iterable of (int, int)
            Edges of this roadmap, either orientation.

        Returns
        -------
        Roadmap
            Same waypoints, only those edges.

        Raises
        ------
        ValueError
            An edge is not in this roadmap.
        """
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

        Parameters
        ----------
        proposition : str
            A label of some region.

        Returns
        -------
        numpy.ndarray of int
            Waypoint indices, ascending.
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
        """Return the connected-component index of every waypoint (component of 0 is 0).

        Returns
        -------
        numpy.ndarray of int, shape (n,)
            Component ids numbered by first appearance.
        """
        n = self.n_waypoints
        e = self.edges
        graph = coo_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(n, n))
        _, labels = connected_components(graph, directed=False)
        # renumber by first appearance so that waypoint 0's component is 0
        _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
        rank = np.argsort(np.argsort(first))
        return rank[inverse]

    def goal_fits(self) -> dict[str, bool]:
        """Return, per goal proposition, whether some region carrying it can hold a ball.

        Returns
        -------
        dict of str to bool
            Sorted by proposition; False: no region of it holds an ε-ball.
        """
        return {
            p: any(center_box(r.shape, self.epsilon, self.weights) is not None
                   for r in self.regions if p in r.labels)
            for p in sorted(self.goals)
        }


def _separated(cand: np.ndarray, old: np.ndarray, gap: float) -> np.ndarray:
    """Indices of candidates (in order) at least ``gap`` from ``old`` and from each other."""
    if cand.shape[0] == 0:
        return np.zeros(0, np.int64)
    if gap <= 0:
        return np.arange(cand.shape[0])
    dist, _ = cKDTree(old).query(cand, k=1)
    idx = np.flatnonzero(dist >= gap)
    keep: list[int] = []
    if idx.size:
        pairs = cKDTree(cand[idx]).query_pairs(gap, output_type="ndarray")
        clash: dict[int, list[int]] = {}
        for a, b in pairs.tolist():
            clash.setdefault(max(a, b), []).append(min(a, b))
        taken = np.zeros(idx.size, bool)
        for k in range(idx.size):
            if not any(taken[m] for m in clash.get(k, ())):
                taken[k] = True
                keep.append(int(idx[k]))
    return np.asarray(keep, np.int64)


def _gap_regions(boxes: list[Box], workspace: Box, rho_m: np.ndarray,
                 free: Box | None, limit: int = 20_000) -> tuple[Box, ...]:
    """Medial-plane sample boxes of the gaps a tube fits through between facing boxes.

    Two boxes face each other along axis k when their extents overlap on every other axis
    and a gap g separates them on k; a tube fits when g > 2ρ_k. Only gaps up to 8ρ_k wide
    are kept (wider ones are found by coverage sampling), the narrowest first. The region is
    the plane midway in the gap, over the overlap grown by 2ρ on each side so that it reaches
    past the gap's ends. The workspace's faces count as boxes (a passage between a wall and
    the boundary).
    """
    if free is None:
        return ()
    d = workspace.dim
    span = workspace.upper - workspace.lower
    lo_list = [b.lower for b in boxes]
    hi_list = [b.upper for b in boxes]
    for axis in range(d):  # the six faces of the workspace, as thick boxes outside it
        lo, hi = workspace.lower - span, workspace.upper + span
        lo_list.append(lo)
        hi_list.append(np.where(np.arange(d) == axis, workspace.lower, hi))
        lo_list.append(np.where(np.arange(d) == axis, workspace.upper, lo))
        hi_list.append(hi)
    lo = np.array(lo_list).reshape(-1, d)
    hi = np.array(hi_list).reshape(-1, d)
    n_obs = len(boxes)
    reach = 8.0 * float(rho_m.max())
    a, b = _near_pairs(lo, hi, reach)
    a, b = a[(a < n_obs) | (b < n_obs)], b[(a < n_obs) | (b < n_obs)]
    ov_lo, ov_hi = np.maximum(lo[a], lo[b]), np.minimum(hi[a], hi[b])
    out_g, out_lo, out_hi = [], [], []
    for k in range(d):
        others = np.arange(d) != k
        facing = np.all(ov_lo[:, others] <= ov_hi[:, others], axis=1)
        first_below = hi[a, k] <= lo[b, k]
        low = np.where(first_below, a, b)
        high = np.where(first_below, b, a)
        g = lo[high, k] - hi[low, k]
        ok = facing & (g > 2.0 * rho_m[k]) & (g <= 8.0 * rho_m[k])
        mid = 0.5 * (lo[high, k] + hi[low, k])
        ok &= (mid >= free.lower[k]) & (mid <= free.upper[k])
        r_lo = np.maximum(ov_lo[ok] - 2.0 * rho_m, free.lower)
        r_hi = np.minimum(ov_hi[ok] + 2.0 * rho_m, free.upper)
        r_lo[:, k] = r_hi[:, k] = mid[ok]
        fine = np.all(r_lo <= r_hi, axis=1)
        out_g.append(g[ok][fine])
        out_lo.append(r_lo[fine])
        out_hi.append(r_hi[fine])
    g = np.concatenate(out_g)
    order = np.argsort(g, kind="stable")[:limit]
    r_lo, r_hi = np.concatenate(out_lo)[order], np.concatenate(out_hi)[order]
    return tuple(Box(x, y) for x, y in zip(r_lo, r_hi, strict=True))


def _near_pairs(lo: np.ndarray, hi: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a < b) of boxes whose bounding boxes come within ``reach`` of each other.

    Small boxes are paired through a k-d tree of their centres (radius: reach plus both half
    diagonals), large ones against all boxes at once; both are then filtered exactly.
    """
    n = lo.shape[0]
    centre, half = 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo, axis=1)
    small = np.flatnonzero(half <= reach)
    large = np.flatnonzero(half > reach)
    pairs = []
    if small.size > 1:
        p = cKDTree(centre[small]).query_pairs(reach + 2.0 * half[small].max(), output_type="ndarray")
        pairs.append(small[p])
    for k in large.tolist():
        others = np.arange(n)
        pairs.append(np.stack([np.full(n, k), others], axis=1)[(others != k)
                                                               & ((half[others] <= reach) | (others > k))])
    if not pairs:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pr = np.concatenate(pairs).reshape(-1, 2)
    a, b = np.minimum(pr[:, 0], pr[:, 1]), np.maximum(pr[:, 0], pr[:, 1])
    near = np.all((lo[b] <= hi[a] + reach) & (hi[b] >= lo[a] - reach), axis=1)
    return a[near], b[near]


@dataclass(frozen=True, eq=False)
class RoadmapSettings:
    """How a roadmap's tubes are sized and its samples drawn; one value for every round.

    :func:`build_roadmap` checks the values against the workspace (the norm's dimension) and
    raises :class:`~barrierplan.errors.ScenarioError` on one out of range.

    Attributes
    ----------
    epsilon : float
        ε of eq. (13), the tube radius (weighted m, > 0).
    weights : array_like, shape (d,)
        The barrier's ``norm_weights`` W (> 0) of ‖·‖_W.
    clearance : float
        Extra margin (weighted m, >= 0) kept from forbidden regions and the workspace boundary;
        the tubes' radius is ρ = ε + clearance. Default 0.
    connection_radius : float or None
        Fixed largest edge length (weighted m); None (default): PRM*'s r(n) (module docstring).
    goal_bias, gap_bias, bridge_bias : float
        Shares in [0, 1] (sum <= 0.75) of goal, gap and bridge samples; defaults 0.25, 0.2,
        0.1.
    min_separation : float or None
        Smallest weighted distance (m) between two waypoints; None (default): ε / 4.
    """

    epsilon: float
    weights: object
    clearance: float = 0.0
    connection_radius: float | None = None
    goal_bias: float = 0.25
    gap_bias: float = 0.2
    bridge_bias: float = 0.1
    min_separation: float | None = None


def build_roadmap(
    start,
    workspace: Box,
    regions,
    settings: RoadmapSettings,
    *,
    forbidden,
    goals=None,
    n_samples: int = 0,
    rng: np.random.Generator | int | None = 0,
) -> Roadmap:
    r"""Return a roadmap with the start as waypoint 0 plus ``n_samples`` sampled waypoints.

    Parameters
    ----------
    start : array_like, shape (d,)
        Start position r_0 (m); its ball must be disjoint from every forbidden region.
    workspace : Box
    regions : sequence of Region
        Forbidden ones already grown by the vehicle's size
        (:attr:`barrierplan.scenario.Scenario.body_regions`).
    settings : RoadmapSettings
        Tube radius, norm, clearance, connection radius and sampling shares.
    forbidden : iterable of str
        Propositions the mission forbids (``G !p``).
    goals : iterable of str, optional
        Propositions to bias sampling toward; default: every label not forbidden.
    n_samples : int
        Waypoints sampled after the start (0: the start alone).
    rng : numpy.random.Generator or int or None
        Generator or seed.

    Returns
    -------
    Roadmap
        Waypoint 0 at ``start`` plus the accepted samples, joined by every free tube.

    Raises
    ------
    ScenarioError
        If the start's ball meets a forbidden region, or an argument is out of range.

    Examples
    --------
    >>> ws = Box([0, 0, 0], [40, 40, 15])
    >>> obstacle = Region("o1", Box([10, 10, 0], [14, 30, 15]), frozenset({"obstacle"}))
    >>> rm = build_roadmap([2, 2, 5], ws, [obstacle], RoadmapSettings(2.0, [1, 1, 1]),
    ...                    forbidden={"obstacle"}, n_samples=20, rng=1)
    >>> rm.n_waypoints, rm.waypoints[0].tolist()
    (21, [2.0, 2.0, 5.0])
    """
    if not isinstance(workspace, Box):
        raise ScenarioError(f"workspace must be a Box, got {type(workspace).__name__}")
    if not isinstance(settings, RoadmapSettings):
        raise ScenarioError(f"settings must be a RoadmapSettings, got {type(settings).__name__}")
    epsilon, weights, clearance = settings.epsilon, settings.weights, settings.clearance
    connection_radius, min_separation = settings.connection_radius, settings.min_separation
    goal_bias, gap_bias, bridge_bias = settings.goal_bias, settings.gap_bias, settings.bridge_bias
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
    biases = (goal_bias, gap_bias, bridge_bias)
    if not (all(0.0 <= b <= 1.0 for b in biases) and sum(biases) <= 0.75):
        raise ScenarioError(
            f"goal_bias, gap_bias and bridge_bias {biases} must be >= 0 with sum <= 0.75"
        )
    if connection_radius is not None and not (np.isfinite(connection_radius) and connection_radius > 0):
        raise ScenarioError(f"connection_radius must be positive, got {connection_radius}")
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
    rho = epsilon + clearance
    shapes: tuple[Shape, ...] = tuple(r.shape for r in forbidden_regions)
    free = center_box(workspace, rho, w)
    space = FreeSpace.build(shapes, w, rho, workspace, free, r0)
    start_comp = int(space.component_at(r0[None])[0])
    voxels = np.flatnonzero(space.component.ravel() == start_comp) if start_comp else np.zeros(0, np.int64)
    if voxels.size == 0:  # the start's own voxel is blocked: sample nowhere else
        voxels = np.ravel_multi_index(space.voxel_of(r0[None]).T, space.component.shape)
    goal_centers = []
    for region in regions:
        if region.labels & goals and not region.labels & forbidden:
            cb = center_box(region.shape, epsilon, w)
            if cb is not None and free is not None:
                lo, hi = cb.bounds()
                lo, hi = np.maximum(lo, free.lower), np.minimum(hi, free.upper)
                if np.all(lo <= hi):
                    goal_centers.append(Box(lo, hi))
    boxes = [s for s in shapes if isinstance(s, Box)]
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
        connection_radius=None if connection_radius is None else float(connection_radius),
        goal_bias=float(goal_bias),
        gap_bias=float(gap_bias),
        bridge_bias=float(bridge_bias),
        min_separation=float(min_separation),
        space=space,
        obstacles=ObstacleIndex.build(shapes, w, rho, workspace),
        _goal_centers=tuple(goal_centers),
        _gaps=_gap_regions(boxes, workspace, rho / np.sqrt(w), free),
        _free_centers=free,
        _voxels=_frozen(voxels, np.int64),
    )
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    return roadmap.extend(n_samples, rng) if n_samples else roadmap
