r"""The forbidden shapes of a map, indexed for the roadmap's tube tests.

A waypoint's ball and a leg's tube must keep ``radius`` (ρ = ε + clearance, weighted metres)
from every forbidden shape. The test itself is :func:`~.regions.segment_box_distance` (exact
for boxes) and :func:`~.regions.relations` (sound for polytopes); what this module adds is the
one performance device of the planner, kept here:

* **a uniform grid over the boxes.** With many obstacles (a forest of 10,000 boxes) testing
  every tube against every box is quadratic. Segments are cut into pieces no longer than one
  cell ``h``; a box is registered in every cell that meets the box grown by ρ + h/2, so a box
  within ρ of a piece is always registered in the cell of the piece's midpoint. Each piece is
  then tested only against its cell's boxes, first by bounding boxes, then exactly.
* **pieces in order, blocked segments dropped.** The pieces of all segments are tested rank by
  rank (the first piece of every segment, then the second, ...); a segment blocked early is not
  tested further, so long blocked legs in a cluttered map cost little.

With few boxes the grid is one cell and a segment is one piece: the same code, the brute-force
test. Everything is done in the scaled coordinates y = √w ⊙ r, where the weighted norm is the
Euclidean one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .regions import TOLERANCE, Box, Polytope, Relation, Shape, relations, segment_box_distance

__all__ = ["ObstacleIndex"]

#: With at most this many boxes the grid is a single cell (brute force is cheaper).
_BRUTE_FORCE_BOXES = 32
#: Pair tests per vectorized batch (bounds the memory of one call).
_CHUNK = 200_000


@dataclass(frozen=True, eq=False)
class ObstacleIndex:
    """Forbidden shapes with a grid index; answers which tubes and balls keep clear of them.

    Build with :meth:`build`. Attributes are read-only arrays in scaled coordinates.

    Attributes
    ----------
    shapes : tuple of Shape
        The forbidden shapes (m), as given.
    weights : numpy.ndarray, shape (d,)
        Norm weights w.
    radius : float
        ρ (weighted m): the clearance every tube keeps.
    cell : float
        Grid cell size h (scaled m); ``inf`` for the single-cell grid.
    """

    shapes: tuple[Shape, ...]
    weights: np.ndarray
    radius: float
    cell: float
    _box_ids: np.ndarray  # (nb,) index into shapes
    _lo: np.ndarray  # (nb, d) scaled
    _hi: np.ndarray
    _polytopes: tuple[int, ...]
    _origin: np.ndarray
    _dims: np.ndarray
    _cell_start: np.ndarray  # CSR over flattened cells
    _cell_boxes: np.ndarray

    @classmethod
    def build(cls, shapes, weights, radius: float, extent: Box) -> ObstacleIndex:
        """Index ``shapes`` for tubes of ``radius`` whose centres stay in ``extent`` (m).

        Parameters
        ----------
        shapes : sequence of Box or Polytope
        weights : array_like, shape (d,)
        radius : float
            ρ, weighted m (> 0).
        extent : Box
            Where tube centres lie (the workspace).

        Returns
        -------
        ObstacleIndex
            The boxes' grid and the polytopes, ready for :meth:`tubes_free`.
        """
        shapes = tuple(shapes)
        w = np.array(weights, float)
        sw = np.sqrt(w)
        d = w.size
        box_ids = np.array([k for k, s in enumerate(shapes) if isinstance(s, Box)], np.int64)
        polys = tuple(k for k, s in enumerate(shapes) if isinstance(s, Polytope))
        lo = np.array([shapes[k].lower * sw for k in box_ids]).reshape(-1, d)
        hi = np.array([shapes[k].upper * sw for k in box_ids]).reshape(-1, d)
        e_lo, e_hi = extent.lower * sw, extent.upper * sw
        if box_ids.size <= _BRUTE_FORCE_BOXES:
            h = math.inf
            dims = np.ones(d, np.int64)
            origin = e_lo
            starts = np.array([0, box_ids.size], np.int64)
            members = np.arange(box_ids.size, dtype=np.int64)
        else:
            span = e_hi - e_lo
            # Two tube radii per cell, coarser if that would make more than 10^6 cells.
            h = max(2.0 * radius, float(np.prod(span) / 1e6) ** (1.0 / d), 1e-6)
            grow = radius + 0.5 * h
            origin = e_lo - grow
            dims = np.maximum(np.ceil((span + 2 * grow) / h).astype(np.int64), 1)
            first = np.clip(np.floor((lo - grow - origin) / h).astype(np.int64), 0, dims - 1)
            last = np.clip(np.floor((hi + grow - origin) / h).astype(np.int64), 0, dims - 1)
            cells, owners = _cells_of_ranges(first, last, dims)
            order = np.argsort(cells, kind="stable")
            cells, members = cells[order], owners[order]
            starts = np.searchsorted(cells, np.arange(int(np.prod(dims)) + 1))
        for a in (lo, hi, origin, dims, starts, members, box_ids, w):
            a.setflags(write=False)
        return cls(shapes, w, float(radius), h, box_ids, lo, hi, polys, origin, dims, starts,
                   members)

    # ------------------------------------------------------------------------------------
    def tubes_free(self, r_from, r_to) -> np.ndarray:
        """Return which tubes [r_from, r_to] (shape (n, d), m) keep ρ from every shape.

        Parameters
        ----------
        r_from, r_to : array_like, shape (n, d)
            End points of the tubes' axes, m.

        Returns
        -------
        numpy.ndarray of bool, shape (n,)
            True where the tube is disjoint from every shape.
        """
        a = np.atleast_2d(np.asarray(r_from, float))
        b = np.atleast_2d(np.asarray(r_to, float))
        free = np.ones(a.shape[0], bool)
        if a.shape[0] == 0:
            return free
        for k in self._polytopes:
            idx = np.flatnonzero(free)
            rel = relations(a[idx], b[idx], self.radius, self.weights, self.shapes[k])
            free[idx] = rel == Relation.DISJOINT
        if self._box_ids.size == 0:
            return free
        sw = np.sqrt(self.weights)
        ya, yb = a * sw, b * sw
        length = np.linalg.norm(yb - ya, axis=1)
        pieces = np.ones(a.shape[0], np.int64)
        if math.isfinite(self.cell):
            pieces = np.maximum(np.ceil(length / self.cell).astype(np.int64), 1)
        for rank in range(int(pieces.max())):
            alive = np.flatnonzero(free & (pieces > rank))
            if alive.size == 0:
                break
            k = pieces[alive]
            p0 = ya[alive] + (rank / k)[:, None] * (yb[alive] - ya[alive])
            p1 = ya[alive] + ((rank + 1) / k)[:, None] * (yb[alive] - ya[alive])
            free[alive] = self._pieces_free(p0, p1)
        return free

    def balls_free(self, centers) -> np.ndarray:
        """Return which balls of radius ρ about ``centers`` (n, d) miss every shape.

        Parameters
        ----------
        centers : array_like, shape (n, d)
            Ball centres, m.

        Returns
        -------
        numpy.ndarray of bool, shape (n,)
            True where the ball is disjoint from every shape.
        """
        c = np.atleast_2d(np.asarray(centers, float))
        return self.tubes_free(c, c)

    def _pieces_free(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Exact test of short segments (scaled coordinates) against their cells' boxes."""
        mid = 0.5 * (p0 + p1)
        cell = np.clip(np.floor((mid - self._origin) / self.cell).astype(np.int64), 0,
                       self._dims - 1) if math.isfinite(self.cell) else np.zeros_like(mid, np.int64)
        flat = np.ravel_multi_index(cell.T, self._dims)
        begin, end = self._cell_start[flat], self._cell_start[flat + 1]
        count = end - begin
        free = np.ones(p0.shape[0], bool)
        # (piece, candidate box) pairs, expanded from the CSR rows without a Python loop
        owner = np.repeat(np.arange(p0.shape[0]), count)
        offset = np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count)
        boxes = self._cell_boxes[np.repeat(begin, count) + offset]
        grow = self.radius + TOLERANCE
        seg_lo = np.minimum(p0, p1) - grow
        seg_hi = np.maximum(p0, p1) + grow
        for s in range(0, owner.size, _CHUNK):
            o, bx = owner[s:s + _CHUNK], boxes[s:s + _CHUNK]
            near = np.all((seg_lo[o] <= self._hi[bx]) & (seg_hi[o] >= self._lo[bx]), axis=1)
            o, bx = o[near], bx[near]
            if o.size == 0:
                continue
            dist = segment_box_distance(p0[o], p1[o], self._lo[bx], self._hi[bx])
            hit = o[dist <= self.radius + TOLERANCE]
            free[hit] = False
        return free


def _cells_of_ranges(first: np.ndarray, last: np.ndarray, dims: np.ndarray):
    """Flattened cell ids of every integer box [first_k, last_k], and which k each belongs to."""
    counts = np.prod(last - first + 1, axis=1)
    owner = np.repeat(np.arange(first.shape[0]), counts)
    local = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
    size = (last - first + 1)[owner]
    coords = np.empty_like(size)
    for axis in range(dims.size - 1, -1, -1):
        coords[:, axis] = local % size[:, axis]
        local = local // size[:, axis]
    coords += first[owner]
    return np.ravel_multi_index(coords.T, dims), owner
