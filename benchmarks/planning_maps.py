"""The map family of ``bench_planning.py``, and an independent free-space connectivity check.

Every map is a scenario dict in barrierplan's TOML format (``scenario.from_dict(raw)`` builds
it): a workspace box, obstacle boxes labelled ``obstacle`` (all walls and pillars span the
full height unless said otherwise), target boxes named t1, t2, ... (labels [name]) and a start.
Each dict writes ``[barrier] epsilon = 2``, ``norm_weights = [1, 1, 1]`` and
``[planner] clearance`` (0.25, or 0 for the slot) explicitly, so that a map does not depend
on the library's defaults; ``[disturbance] bound = 30`` is the built-in scenario's (the leg
certificates hold against it). With those numbers the tube radius is
rho = (epsilon + clearance) / sqrt(w) = 2.25 m: tubes are 4.5 m wide.

Conventions kept by every generator (and checked by :func:`check_map`):

* every target is a box at least 4.4 m on each side (a ball of radius epsilon fits: its
  "centre box", the target shrunk by epsilon, is non-empty), and its centre box keeps more
  than rho from every obstacle (so the centre of the centre box is a valid goal state);
* the start keeps more than rho from every obstacle and from the workspace boundary.

The maps (``MAPS``; family letters as in the benchmark's brief):

=====================  ======  =========  =======================================================
key                    family  intent     what
=====================  ======  =========  =======================================================
rooms-4.6 ... rooms-8  a       connected  two 20 x 20 x 10 m rooms (40.5 m with the 0.5 m wall),
                                          joined by a doorway 4.6 / 5 / 6 / 8 m wide and 8 m
                                          high (a lintel above); start and t2 in room A, t1 in B
pillars                b       connected  7 x 7 full-height 2 m pillars, 5 m gaps (54 x 54 x 10 m);
                                          three 4.4 m stations in gaps between two pillars
                                          (seeded choice); the corridors leave 0.5 m of room
slot-4.5               c       connected  a full-height wall with a 4.5 m slot, clearance 0
                                          (tubes 4 m wide); t1 beyond, t2 before the wall
maze                   d       connected  a 5 x 5 maze of 6.5 m cells (0.5 m walls and posts,
                                          8 m high), carved by a seeded depth-first search;
                                          three targets in seeded cells
forest                 e       connected  50 seeded boxes (2-6 m footprint, 4-9.5 m high or
                                          full height, on the ground) in 60 x 60 x 15 m, three
                                          5 m targets (see below for the spacing rule)
large                  f       connected  200 x 200 x 30 m, 10 seeded obstacles (15-50 m
                                          footprint, 10-24.5 m high or full height), three 8 m
                                          targets
walled-rooms           g       blocked    rooms-8 with t1 enclosed by four full-height walls
walled-maze            g       blocked    the maze with t3's cell closed on all four sides
door-4.0               g       blocked    rooms with a 4.0 m doorway: the 4.5 m tube cannot pass
=====================  ======  =========  =======================================================

"Seeded" maps draw their geometry from ``numpy.random.default_rng([family_tag, seed])``; the
others ignore the seed for geometry. In every map the scenario's own ``seed`` (the planner's)
is the benchmark seed. The generators are deterministic: same seed, same dict.

Missions (:func:`missions`): surveillance ``G !obstacle & GF t1 & GF t2 (& GF t3)`` and
ordering ``G !obstacle & F(t1 & F(t2 & F t3))`` (``F(t1 & F t2)`` with two targets). Both need
exactly "the start connects to every target's centre box" (the nested-F form was preferred to
``(!t2 U t1)`` because the latter also forbids touching t2 on the way, which a connectivity
check would have to model separately).

The independent check (:func:`free_space`) uses numpy and scipy only, never barrierplan: the
free centres are the workspace shrunk by rho; each obstacle box is replaced by a union of
grown boxes and the arrangement grid of all their faces (cells between consecutive
breakpoints lie wholly inside or outside every box) is flood-filled, connecting face-adjacent
free cells; a target counts as reached when a free cell of the start's component lies in its
centre box. Two bounds:

* outer: each obstacle grown by 7 boxes that together cover the ball of radius rho (grown by
  rho along one axis and rho/2 along the others; by rho sqrt(3)/2 along two and rho/2 along
  the third; by rho/sqrt(2) along all three), a superset of its Minkowski sum with the ball
  and a little tighter than growing by rho in every axis: a cell path found there is a true
  free path, so "connected" is sound;
* inner: each obstacle grown by 7 boxes inside the ball (rho along one axis, rho/sqrt(2)
  along two, rho/sqrt(3) along all three), a subset of the Minkowski sum: a target
  unreachable there is truly unreachable, so "blocked" is sound.

A map whose two bounds disagree is "undecided"; the random generators (forest, large) avoid
passages near the tube's width so that it does not happen: footprints either overlap or lie
more than 2 rho + 0.5 m apart (L-inf), also from the workspace boundary, and a box is either
low enough to be flown over with 1 m to spare or full height (checked on 60 seeds each).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

EPSILON = 2.0
WEIGHTS = (1.0, 1.0, 1.0)
CLEARANCE = 0.25
DISTURBANCE_BOUND = 30.0

Vec = tuple[float, float, float]
BoxT = tuple[str, Vec, Vec]


@dataclass(frozen=True)
class Geometry:
    """One map instance: boxes as (name, lower, upper) in metres."""

    workspace: tuple[Vec, Vec]
    obstacles: tuple[BoxT, ...]
    targets: tuple[BoxT, ...]
    start: Vec
    clearance: float = CLEARANCE


@dataclass(frozen=True)
class MapSpec:
    key: str
    family: str
    intent: str  # "connected" | "blocked"
    seeded: bool
    summary: str
    build: Callable[[int], Geometry]


def _v(*xs) -> Vec:
    return tuple(round(float(x), 6) for x in xs)


def _box(name, lo, hi) -> BoxT:
    return (name, _v(*lo), _v(*hi))


def _rng(tag: int, seed: int) -> np.random.Generator:
    return np.random.default_rng([tag, seed])


def _linf_gap(alo, ahi, blo, bhi) -> float:
    """L-infinity distance between two boxes (0 when they meet); a lower bound of Euclid's."""
    gaps = np.maximum(np.maximum(np.subtract(blo, ahi), np.subtract(alo, bhi)), 0.0)
    return float(np.max(gaps))


# ----------------------------------------------------------------------------- (a) rooms


def _rooms(width: float, walled: bool = False) -> Geometry:
    """Rooms A (x < 20) and B (x > 20.5), 20 m deep, 10 m high; doorway centred at y = 10."""
    y0, y1, door_top = 10.0 - width / 2, 10.0 + width / 2, 8.0
    obstacles = [
        _box("wall_s", (20.0, 0.0, 0.0), (20.5, y0, 10.0)),
        _box("wall_n", (20.0, y1, 0.0), (20.5, 20.0, 10.0)),
        _box("lintel", (20.0, y0, door_top), (20.5, y1, 10.0)),
    ]
    t1 = _box("t1", (32.0, 12.0, 2.0), (38.0, 18.0, 8.0))
    t2 = _box("t2", (12.0, 12.0, 2.0), (18.0, 18.0, 8.0))
    if walled:  # a full-height ring 1 m outside t1, 0.5 m thick
        obstacles += [
            _box("ring_w", (30.5, 10.5, 0.0), (31.0, 19.5, 10.0)),
            _box("ring_e", (39.0, 10.5, 0.0), (39.5, 19.5, 10.0)),
            _box("ring_s", (31.0, 10.5, 0.0), (39.0, 11.0, 10.0)),
            _box("ring_n", (31.0, 19.0, 0.0), (39.0, 19.5, 10.0)),
        ]
    return Geometry(((0, 0, 0), (40.5, 20.0, 10.0)), tuple(obstacles), (t1, t2), _v(4, 4, 5))


# ----------------------------------------------------------------------------- (b) pillars


def _pillars(seed: int) -> Geometry:
    """Pillars [5 + 7i, 7 + 7i]^2, i, j = 0..6; stations centred in gaps between two pillars."""
    n = 7
    obstacles = tuple(
        _box(f"p{i}{j}", (5 + 7 * i, 5 + 7 * j, 0.0), (7 + 7 * i, 7 + 7 * j, 10.0))
        for i in range(n) for j in range(n)
    )
    # gap between pillars (i, j) and (i+1, j) (along x) or (i, j) and (i, j+1) (along y)
    cands = [(7 * i + 9.5, 7 * j + 6.0) for i in range(n - 1) for j in range(n)]
    cands += [(7 * i + 6.0, 7 * j + 9.5) for i in range(n) for j in range(n - 1)]
    rng = _rng(2, seed)
    start = _v(2.5, 2.5, 5.0)
    chosen: list[tuple[float, float]] = []
    for k in rng.permutation(len(cands)):
        c = cands[int(k)]
        if math.dist(c, start[:2]) < 14 or any(math.dist(c, o) < 14 for o in chosen):
            continue
        chosen.append(c)
        if len(chosen) == 3:
            break
    h = 2.2  # stations are 4.4 m cubes: the centre box (0.4 m) sits in the 0.5 m free band
    targets = tuple(
        _box(f"t{k + 1}", (x - h, y - h, 0.5), (x + h, y + h, 0.5 + 2 * h))
        for k, (x, y) in enumerate(chosen)
    )
    return Geometry(((0, 0, 0), (54.0, 54.0, 10.0)), obstacles, targets, start)


# ----------------------------------------------------------------------------- (c) slot


def _slot() -> Geometry:
    w = 4.5
    obstacles = (
        _box("wall_s", (20.0, 0.0, 0.0), (20.5, 15.0 - w / 2, 10.0)),
        _box("wall_n", (20.0, 15.0 + w / 2, 0.0), (20.5, 30.0, 10.0)),
    )
    targets = (
        _box("t1", (32.0, 22.0, 2.0), (38.0, 28.0, 8.0)),
        _box("t2", (10.0, 22.0, 2.0), (16.0, 28.0, 8.0)),
    )
    return Geometry(((0, 0, 0), (40.5, 30.0, 10.0)), obstacles, targets, _v(4, 4, 5),
                    clearance=0.0)


# ----------------------------------------------------------------------------- (d) maze


def _maze(seed: int, walled: bool = False) -> Geometry:
    """A perfect 5 x 5 maze (randomized depth-first search) of 6.5 m cells, 8 m high."""
    n, pitch, half, height = 5, 6.5, 0.25, 8.0
    rng = _rng(4, seed)
    open_edges: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    seen, stack = {(0, 0)}, [(0, 0)]
    while stack:
        i, j = stack[-1]
        nbrs = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < n and 0 <= j + dj < n and (i + di, j + dj) not in seen]
        if not nbrs:
            stack.pop()
            continue
        nxt = nbrs[int(rng.integers(len(nbrs)))]
        open_edges.add(tuple(sorted(((i, j), nxt))))
        seen.add(nxt)
        stack.append(nxt)
    far = [(i, j) for i in range(n) for j in range(n) if i + j >= 3]
    cells = [far[int(k)] for k in rng.permutation(len(far))[:3]]
    if walled:  # close t3's cell on every side
        c = cells[2]
        open_edges = {e for e in open_edges if c not in e}
    obstacles = []
    for i in range(1, n):  # posts at the interior lattice points
        for j in range(1, n):
            x, y = i * pitch, j * pitch
            obstacles.append(_box(f"post{i}{j}", (x - half, y - half, 0), (x + half, y + half, height)))
    for i in range(n):
        for j in range(n):
            if i + 1 < n and ((i, j), (i + 1, j)) not in open_edges:  # wall x = (i+1) pitch
                x = (i + 1) * pitch
                lo_y = j * pitch + (half if j > 0 else 0.0)
                hi_y = (j + 1) * pitch - (half if j + 1 < n else 0.0)
                obstacles.append(_box(f"wx{i}{j}", (x - half, lo_y, 0), (x + half, hi_y, height)))
            if j + 1 < n and ((i, j), (i, j + 1)) not in open_edges:  # wall y = (j+1) pitch
                y = (j + 1) * pitch
                lo_x = i * pitch + (half if i > 0 else 0.0)
                hi_x = (i + 1) * pitch - (half if i + 1 < n else 0.0)
                obstacles.append(_box(f"wy{i}{j}", (lo_x, y - half, 0), (hi_x, y + half, height)))
    h = 2.2
    targets = tuple(
        _box(f"t{k + 1}", ((i + 0.5) * pitch - h, (j + 0.5) * pitch - h, 4 - h),
             ((i + 0.5) * pitch + h, (j + 0.5) * pitch + h, 4 + h))
        for k, (i, j) in enumerate(cells)
    )
    size = n * pitch
    return Geometry(((0, 0, 0), (size, size, height)), tuple(obstacles), targets,
                    _v(pitch / 2, pitch / 2, 4.0))


# ----------------------------------------------------------------------------- (e), (f) random


def _random_field(tag, seed, *, size, height, n_obst, foot, tall, tsize, t_sep, start,
                  keep_off, start_sep) -> Geometry:
    rng = _rng(tag, seed)
    rho = EPSILON + CLEARANCE
    targets: list[BoxT] = []
    while len(targets) < 3:  # target centres pairwise >= t_sep apart, >= start_sep from start
        lo_xy = rng.uniform(2.0, size - 2.0 - tsize, 2)
        lo_z = rng.uniform(1.0, height - rho - tsize + EPSILON)  # centre box below H - rho
        c = np.array([*(lo_xy + tsize / 2), lo_z + tsize / 2])
        if math.dist(c, start) < start_sep or any(
            math.dist(c, np.add(t[1], tsize / 2)) < t_sep for t in targets
        ):
            continue
        targets.append(_box(f"t{len(targets) + 1}", (*lo_xy, lo_z), (*(lo_xy + tsize), lo_z + tsize)))
    # No passage within half a metre of the tube's width, where the check's two bounds could
    # disagree: footprints overlap or are > 2 rho + 0.5 apart (L-inf), also from the boundary,
    # and a box is either flown over with 1 m to spare or full height.
    decisive = 2 * rho + 0.5
    obstacles: list[BoxT] = []
    while len(obstacles) < n_obst:
        w = rng.uniform(*foot, 2)
        h = float(rng.uniform(*tall))
        h = height if h > height - 2 * rho - 1.0 else h
        lo = rng.uniform(0.0, size - w)
        box = ((*lo, 0.0), (*(lo + w), h))
        if any(_linf_gap(*box, t[1], t[2]) < rho + keep_off for t in targets):
            continue
        if _linf_gap(*box, start, start) < rho + keep_off:
            continue
        edge = min(*lo, *(size - lo - w))
        if 0.0 < edge < decisive:
            continue
        if any(0.0 < _linf_gap(lo, lo + w, o[1][:2], o[2][:2]) < decisive for o in obstacles):
            continue
        obstacles.append(_box(f"o{len(obstacles) + 1}", *box))
    return Geometry(((0, 0, 0), (size, size, height)), tuple(obstacles), tuple(targets),
                    _v(*start))


def _forest(seed: int) -> Geometry:
    return _random_field(5, seed, size=60.0, height=15.0, n_obst=50, foot=(2.0, 6.0),
                         tall=(4.0, 15.0), tsize=5.0, t_sep=20.0, start=(4.0, 4.0, 4.0),
                         keep_off=0.5, start_sep=15.0)


def _large(seed: int) -> Geometry:
    return _random_field(6, seed, size=200.0, height=30.0, n_obst=10, foot=(15.0, 50.0),
                         tall=(10.0, 30.0), tsize=8.0, t_sep=60.0, start=(6.0, 6.0, 5.0),
                         keep_off=1.0, start_sep=50.0)


# ----------------------------------------------------------------------------- registry

MAPS: dict[str, MapSpec] = {}


def _register(spec: MapSpec) -> None:
    MAPS[spec.key] = spec


for _w in (4.6, 5.0, 6.0, 8.0):
    _register(MapSpec(f"rooms-{_w:g}", "a", "connected", False,
                      f"two rooms, {_w:g} m doorway", lambda s, w=_w: _rooms(w)))
_register(MapSpec("pillars", "b", "connected", True, "3 stations between pillars, 5 m gaps",
                  _pillars))
_register(MapSpec("slot-4.5", "c", "connected", False, "4.5 m slot, clearance 0",
                  lambda s: _slot()))
_register(MapSpec("maze", "d", "connected", True, "5 x 5 maze, 6 m corridors", _maze))
_register(MapSpec("forest", "e", "connected", True, "50 random boxes, 60 x 60 x 15 m", _forest))
_register(MapSpec("large", "f", "connected", True, "200 x 200 x 30 m, 10 obstacles", _large))
_register(MapSpec("walled-rooms", "g", "blocked", False, "rooms-8 with t1 walled in",
                  lambda s: _rooms(8.0, walled=True)))
_register(MapSpec("walled-maze", "g", "blocked", True, "maze with t3's cell closed",
                  lambda s: _maze(s, walled=True)))
_register(MapSpec("door-4.0", "g", "blocked", False, "two rooms, 4.0 m doorway (< tube)",
                  lambda s: _rooms(4.0)))


def select(spec: str | None) -> list[MapSpec]:
    """Maps named by a comma list of family letters and/or keys (None: all)."""
    if not spec:
        return list(MAPS.values())
    out: list[MapSpec] = []
    for item in (x.strip() for x in spec.split(",") if x.strip()):
        hit = [m for m in MAPS.values() if item in (m.key, m.family)]
        if not hit:
            raise SystemExit(f"--maps: unknown map or family {item!r}; known: "
                             f"{', '.join(sorted({m.family for m in MAPS.values()}))} and "
                             f"{', '.join(MAPS)}")
        out += [m for m in hit if m not in out]
    return out


def missions(n_targets: int) -> dict[str, str]:
    names = [f"t{k + 1}" for k in range(n_targets)]
    surveillance = " & ".join(["G !obstacle"] + [f"GF {t}" for t in names])
    nested = names[-1]
    for t in reversed(names[:-1]):
        nested = f"({t} & F {nested})"
    ordering = f"G !obstacle & F{nested}"
    return {"surveillance": surveillance, "ordering": ordering}


def scenario_dict(geom: Geometry, specification: str, seed: int, *, name: str,
                  time_budget: float | None = None) -> dict:
    """The TOML-format scenario dict of one map instance."""
    planner: dict = {"clearance": geom.clearance}
    if time_budget is not None:
        planner["time_budget"] = time_budget
    regions = [{"name": n, "kind": "box", "lower": list(lo), "upper": list(hi),
                "labels": ["obstacle"]} for n, lo, hi in geom.obstacles]
    regions += [{"name": n, "kind": "box", "lower": list(lo), "upper": list(hi)}
                for n, lo, hi in geom.targets]
    return {
        "name": name,
        "specification": specification,
        "seed": int(seed),
        "workspace": {"lower": list(geom.workspace[0]), "upper": list(geom.workspace[1])},
        "regions": regions,
        "start": {"position": list(geom.start)},
        "barrier": {"epsilon": EPSILON, "norm_weights": list(WEIGHTS)},
        "disturbance": {"bound": DISTURBANCE_BOUND},
        "planner": planner,
    }


# ----------------------------------------------------------------------------- the check


@dataclass(frozen=True)
class FreeSpace:
    """Verdict of :func:`free_space` for one scenario dict."""

    verdict: str  # "connected" | "blocked" | "undecided"
    needed: tuple[str, ...]
    outer_reached: dict[str, bool]
    inner_reached: dict[str, bool]
    goal_points: dict[str, Vec]  # the centre of each target's centre box
    cells: int
    seconds: float


def _tube_params(raw: dict) -> tuple[np.ndarray, np.ndarray]:
    b = raw.get("barrier", {})
    eps = float(b.get("epsilon", EPSILON))
    w = np.asarray(b.get("norm_weights", WEIGHTS), float)
    clearance = float(raw.get("planner", {}).get("clearance", CLEARANCE))
    return (eps + clearance) / np.sqrt(w), eps / np.sqrt(w)


def _reach(domain, boxes, start, goals) -> tuple[list[bool], int]:
    """Flood fill of the arrangement grid: which goal boxes meet start's free component.

    ``domain`` (lo, hi): allowed centres; ``boxes`` (K, 2, 3): closed blocked boxes; ``goals``
    list of (lo, hi) boxes (their faces are breakpoints, so cells lie wholly in or out).
    """
    dlo, dhi = np.asarray(domain[0], float), np.asarray(domain[1], float)
    boxes = np.asarray(boxes, float).reshape(-1, 2, 3)
    axes = []
    for a in range(3):
        pts = [dlo[a], dhi[a], *boxes[:, 0, a], *boxes[:, 1, a]]
        pts += [g[0][a] for g in goals] + [g[1][a] for g in goals]
        axes.append(np.unique(np.clip(pts, dlo[a], dhi[a])))
    shape = tuple(len(x) - 1 for x in axes)
    if min(shape) <= 0:
        return [False] * len(goals), 0
    free = np.ones(shape, bool)
    for lo, hi in boxes:  # a cell (open interval product) lies in the closed box iff its
        sl = []           # interval lies within [lo, hi] on every axis
        for a in range(3):
            i0 = np.searchsorted(axes[a], lo[a], side="left")
            i1 = np.searchsorted(axes[a], hi[a], side="right") - 1
            sl.append(slice(i0, max(i0, i1)))
        free[tuple(sl)] = False
    p = np.asarray(start, float)
    if np.any(p < dlo) or np.any(p > dhi):
        return [False] * len(goals), free.size
    if any(np.all(p >= lo) and np.all(p <= hi) for lo, hi in boxes):
        return [False] * len(goals), free.size
    idx = tuple(int(np.clip(np.searchsorted(axes[a], p[a], side="right") - 1, 0, shape[a] - 1))
                for a in range(3))
    labels, _ = ndimage.label(free, structure=ndimage.generate_binary_structure(3, 1))
    comp = labels[idx]
    if comp == 0:  # the start lies on the shared face of a free and a blocked cell
        return [False] * len(goals), free.size
    mine = labels == comp
    out = []
    for glo, ghi in goals:
        sl = []
        for a in range(3):
            i0 = np.searchsorted(axes[a], max(glo[a], dlo[a]), side="left")
            i1 = np.searchsorted(axes[a], min(ghi[a], dhi[a]), side="right") - 1
            sl.append(slice(i0, max(i0, i1)))
        out.append(bool(mine[tuple(sl)].any()))
    return out, free.size


# Boxes whose union covers the unit ball (each row: half-extents along x, y, z). With
# a = 1/2, b = sqrt(1 - a^2), c = sqrt(1 - 2 a^2): a point of the ball with no coordinate
# above a lies in (c, c, c); with one, in a row (1, a, a); with two, in a row (b, b, a); with
# three, all are at most c. A superset of the ball, so obstacle (+) these covers the obstacle's
# Minkowski sum with the ball, and tighter than the cube (1, 1, 1) near edges and corners.
_A = 0.5
_B, _C = math.sqrt(1 - _A**2), math.sqrt(1 - 2 * _A**2)
_OUTER_COVER = ((1, _A, _A), (_A, 1, _A), (_A, _A, 1), (_B, _B, _A), (_B, _A, _B), (_A, _B, _B),
                (_C, _C, _C))
# Boxes inside the unit ball: a segment along one axis, squares of half-side 1/sqrt(2) in
# two, the cube of half-side 1/sqrt(3): obstacle (+) these lies in the Minkowski sum.
_S2, _S3 = 1 / math.sqrt(2), 1 / math.sqrt(3)
_INNER_PIECES = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (_S2, _S2, 0), (_S2, 0, _S2), (0, _S2, _S2),
                 (_S3, _S3, _S3))


def _inflate(obst: np.ndarray, rho: np.ndarray, pieces) -> np.ndarray:
    """(K * len(pieces), 2, 3): every obstacle box grown by rho * piece (per-axis half-extents)."""
    if not len(obst):
        return obst
    out = [np.stack([obst[:, 0] - rho * np.asarray(p), obst[:, 1] + rho * np.asarray(p)], axis=1)
           for p in pieces]
    return np.concatenate(out)


def needed_targets(raw: dict) -> tuple[str, ...]:
    """Targets (non-obstacle regions) the mission names."""
    words = set(re.findall(r"[a-z_][a-zA-Z0-9_]*", raw["specification"]))
    return tuple(r["name"] for r in raw["regions"]
                 if "obstacle" not in r.get("labels", [r["name"]]) and r["name"] in words)


def free_space(raw: dict) -> FreeSpace:
    """Decide whether the start connects to every needed target's centre box (see module doc)."""
    t0 = time.perf_counter()
    rho, eps = _tube_params(raw)
    wlo = np.asarray(raw["workspace"]["lower"], float)
    whi = np.asarray(raw["workspace"]["upper"], float)
    domain = (wlo + rho, whi - rho)
    obst = np.array([[r["lower"], r["upper"]] for r in raw["regions"]
                     if "obstacle" in r.get("labels", [])], float).reshape(-1, 2, 3)
    names = needed_targets(raw)
    regions = {r["name"]: r for r in raw["regions"]}
    centre = {n: (np.asarray(regions[n]["lower"]) + eps, np.asarray(regions[n]["upper"]) - eps)
              for n in names}
    start = np.asarray(raw["start"]["position"], float)
    outer = _inflate(obst, rho, _OUTER_COVER)
    inner = _inflate(obst, rho, _INNER_PIECES)
    goals = [centre[n] for n in names]
    reached_out, cells = _reach(domain, outer, start, goals)
    reached_in, _ = _reach(domain, inner, start, goals)
    if all(reached_out):
        verdict = "connected"
    elif not all(reached_in):
        verdict = "blocked"
    else:
        verdict = "undecided"
    points = {n: _v(*((centre[n][0] + centre[n][1]) / 2)) for n in names}
    return FreeSpace(verdict, names, dict(zip(names, reached_out)), dict(zip(names, reached_in)),
                     points, cells, time.perf_counter() - t0)


def check_map(spec: MapSpec, geom: Geometry) -> list[str]:
    """The generator's conventions that fail for this instance (empty: all hold)."""
    problems = []
    rho = (EPSILON + geom.clearance) / np.sqrt(np.asarray(WEIGHTS))
    wlo, whi = np.asarray(geom.workspace[0]), np.asarray(geom.workspace[1])
    s = np.asarray(geom.start)
    if np.any(s - rho < wlo) or np.any(s + rho > whi):
        problems.append(f"start {geom.start} is within rho of the workspace boundary")
    for n, lo, hi in geom.obstacles:
        if _linf_gap(s, s, lo, hi) <= float(rho.max()):
            problems.append(f"start {geom.start} is within rho of obstacle {n} (L-inf)")
    eps = EPSILON / np.sqrt(np.asarray(WEIGHTS))
    for n, lo, hi in geom.targets:
        if min(np.subtract(hi, lo)) < 4.2:
            problems.append(f"target {n} is smaller than 4.2 m on some side")
        clo, chi = np.add(lo, eps), np.subtract(hi, eps)
        if np.any(clo < wlo + rho) or np.any(chi > whi - rho):
            problems.append(f"target {n}'s centre box is within rho of the workspace boundary")
        near = [o for o, olo, ohi in geom.obstacles
                if _linf_gap(clo, chi, olo, ohi) <= float(rho.max())]
        if near:
            problems.append(f"target {n}'s centre box is within rho of {', '.join(near)} (L-inf)")
    return problems


__all__ = ["MAPS", "MapSpec", "Geometry", "FreeSpace", "select", "missions", "scenario_dict",
           "free_space", "check_map", "needed_targets"]
