r"""A conservative voxel map of the free ball centres: the proof behind "no route exists".

A centre c is *free* when its ball of radius ρ (ε + clearance, weighted m) misses every
forbidden shape. Every chain of tubes the planner could ever build is a continuous path of free
centres, so if the start and every centre whose ball fits inside a target lie in different
connected components of the free centres, no sampling can join them.

This module decides that without sampling, conservatively. The domain (the workspace) is cut
into voxels; a voxel is *blocked* only when no centre in it can be free or used:

* it lies in the C-obstacle {c : ‖c − B‖_W ≤ ρ} of one forbidden box B. The distance to a box
  is convex, so the voxel lies in it iff its eight corners do; the worst corner is chosen per
  axis, so the test is a sum of three per-axis terms over the whole grid;
* it lies inside one forbidden polytope (all corners inside);
* it lies outside the box of the centres a tube can have (waypoints keep ρ from the workspace
  boundary; the start is where it is, so the box is grown to contain it).

* it is covered by the union of the C-obstacles it meets: an open voxel that meets two or
  more is split into 8 × 8 × 8 cells, and blocked when every cell lies wholly in one of them
  (a door narrower than the tube: the jambs' C-obstacles overlap, neither covers the seam).

Every other voxel *may* hold a free centre. A path of free centres crosses a chain of voxels
that touch at faces, edges or corners, so components are taken with 26-connectivity: two
points in different components of the unblocked voxels are proven disconnected. The converse
does not hold (passages narrower than a refined cell, or unions the refinement does not
resolve, stay open), so "connected here" proves nothing and the planner then reports a
budget, never an impossibility.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .regions import Box, Polytope, Shape

__all__ = ["FreeSpace", "OUTSIDE"]

#: ``blocker`` value of a voxel outside the centres' box (the workspace boundary blocks it).
OUTSIDE = -2
_FREE = -1


@dataclass(frozen=True, eq=False)
class FreeSpace:
    """Voxels of the centres' domain, which are blocked and by what, and the components.

    Build with :meth:`build`.

    Attributes
    ----------
    lower : numpy.ndarray, shape (d,)
        Grid origin (m).
    cell : float
        Voxel edge (m).
    blocker : numpy.ndarray of int32, grid shape
        Index of the forbidden shape that blocks the voxel, ``OUTSIDE`` (the workspace
        boundary), or -1 (may hold a free centre).
    component : numpy.ndarray of int32, grid shape
        26-connected component of the unblocked voxels (1, 2, ...); 0 for blocked ones.
    """

    lower: np.ndarray
    cell: float
    blocker: np.ndarray
    component: np.ndarray

    @classmethod
    def build(cls, shapes, weights, radius: float, workspace: Box, centers: Box | None,
              start, *, max_voxels: int = 2_000_000) -> FreeSpace:
        """Voxelize ``workspace`` for balls of ``radius`` (weighted m) and label the components.

        Parameters
        ----------
        shapes : sequence of Box or Polytope
            Forbidden shapes (m).
        weights : array_like, shape (d,)
        radius : float
            ρ, weighted m.
        workspace : Box
        centers : Box or None
            Where sampled waypoints may lie (the workspace shrunk by ρ); None: nowhere.
        start : array_like, shape (d,)
            The start (m): tube centres may also lie between it and ``centers``.
        max_voxels : int
            Resolution: the voxel edge is the larger of ρ/4 (in the heaviest-weighted axis)
            and the edge that gives this many voxels.

        Returns
        -------
        FreeSpace
            The voxel map, its blockers and its components.
        """
        w = np.asarray(weights, float)
        start = np.asarray(start, float)
        span = workspace.upper - workspace.lower
        rho_m = radius / np.sqrt(w.max())
        h = max(rho_m / 4.0, float(np.prod(span) / max_voxels) ** (1.0 / span.size))
        dims = np.maximum(np.ceil(span / h).astype(np.int64), 1)
        lower = workspace.lower.copy()
        edges = [lower[i] + h * np.arange(dims[i] + 1) for i in range(span.size)]
        blocker = np.full(tuple(dims), _FREE, np.int32)
        # Outside the centres' domain: the bounding box of the waypoint box and the start.
        if centers is None:
            d_lo = d_hi = start
        else:
            d_lo, d_hi = np.minimum(centers.lower, start), np.maximum(centers.upper, start)
        for axis in range(span.size):
            lo_v, hi_v = edges[axis][:-1], edges[axis][1:]
            out = (hi_v < d_lo[axis]) | (lo_v > d_hi[axis])
            index = [slice(None)] * span.size
            index[axis] = out
            blocker[tuple(index)] = OUTSIDE
        meets = np.zeros(tuple(dims), np.uint8)
        for k, shape in enumerate(shapes):
            _mark(blocker, meets, k, shape, edges, w, radius)
        _refine(blocker, meets, shapes, edges, w, radius)
        component, _ = ndimage.label(blocker == _FREE, structure=np.ones((3,) * span.size))
        blocker.setflags(write=False)
        component = component.astype(np.int32)
        component.setflags(write=False)
        return cls(lower, float(h), blocker, component)

    # ------------------------------------------------------------------------------------
    def voxel_of(self, points) -> np.ndarray:
        """Grid index (n, d) of the voxel holding each point (clipped to the grid).

        Parameters
        ----------
        points : array_like, shape (n, d)
            Positions, m.

        Returns
        -------
        numpy.ndarray of int, shape (n, d)
            Voxel indices per axis.
        """
        p = np.atleast_2d(np.asarray(points, float))
        idx = np.floor((p - self.lower) / self.cell).astype(np.int64)
        return np.clip(idx, 0, np.array(self.component.shape) - 1)

    def component_at(self, points) -> np.ndarray:
        """Component of each point's voxel (0: the voxel is blocked).

        Parameters
        ----------
        points : array_like, shape (n, d)
            Positions, m.

        Returns
        -------
        numpy.ndarray of int, shape (n,)
            Component ids (1, 2, …; 0 blocked).
        """
        return self.component[tuple(self.voxel_of(points).T)]

    def _window(self, box: Box) -> tuple[slice, ...]:
        first = self.voxel_of(box.lower)[0]
        last = self.voxel_of(box.upper)[0]
        return tuple(slice(a, b + 1) for a, b in zip(first, last, strict=True))

    def components_meeting(self, box: Box) -> frozenset[int]:
        """Components of the unblocked voxels that meet ``box`` (m).

        Parameters
        ----------
        box : Box
            A window of the workspace, m.

        Returns
        -------
        frozenset of int
            Component ids (1, 2, …).
        """
        ids = np.unique(self.component[self._window(box)])
        return frozenset(int(i) for i in ids if i > 0)

    def blockers_around(self, components, box: Box | None = None) -> frozenset[int]:
        """Blockers of the voxels bordering ``components`` (or, if none, those in ``box``).

        Returns shape indices, and ``OUTSIDE`` when the workspace boundary takes part.

        Parameters
        ----------
        components : iterable of int
            Component ids (1, 2, …); empty: use ``box``.
        box : Box, optional
            A window of the workspace, m.

        Returns
        -------
        frozenset of int
            Indices into the shapes the map was built from, and possibly ``OUTSIDE``.
        """
        if components:
            mask = np.isin(self.component, list(components))
            ring = ndimage.binary_dilation(mask, structure=np.ones((3,) * mask.ndim)) & ~mask
            found = np.unique(self.blocker[ring])
        elif box is not None:
            found = np.unique(self.blocker[self._window(box)])
        else:
            found = np.array([], np.int32)
        return frozenset(int(b) for b in found if b != _FREE)

    @property
    def n_components(self) -> int:
        """The number of connected components of unblocked voxels."""
        return int(self.component.max())


def _mark(blocker: np.ndarray, meets: np.ndarray, k: int, shape: Shape, edges, w: np.ndarray,
          radius: float) -> None:
    """Mark the voxels wholly inside shape k's C-obstacle (only those still unblocked).

    Also counts in ``meets`` the boxes whose C-obstacle a voxel meets (its nearest point is
    within ρ), for :func:`_refine`.
    """
    lo, hi = shape.bounds()
    grow = radius / np.sqrt(w) if isinstance(shape, Box) else np.zeros_like(w)
    window = []
    for axis, e in enumerate(edges):
        a = max(int(np.searchsorted(e, lo[axis] - grow[axis], side="right")) - 1, 0)
        b = min(int(np.searchsorted(e, hi[axis] + grow[axis], side="left")), e.size - 1)
        if b <= a:
            return
        window.append((a, b))
    corners = [(edges[i][a:b], edges[i][a + 1:b + 1]) for i, (a, b) in enumerate(window)]
    match shape:
        case Box():
            far, near = _box_gaps(corners, lo, hi, w)
            inside = far <= radius * radius
            view = meets[tuple(slice(a, b) for a, b in window)]
            view += (near <= radius * radius).astype(np.uint8)
        case Polytope():
            # every corner inside the polytope (a conservative test: ρ is not used)
            inside = np.ones(tuple(b - a for a, b in window), bool)
            for choice in np.ndindex(*(2,) * len(corners)):
                coords = [corners[i][c] for i, c in enumerate(choice)]
                for row, bound in zip(shape.A, shape.b, strict=True):
                    value = row[0] * coords[0]
                    for i in range(1, len(coords)):
                        value = np.add.outer(value, row[i] * coords[i])
                    inside &= value <= bound
        case _:
            raise TypeError(f"unsupported shape {type(shape).__name__}")
    view = blocker[tuple(slice(a, b) for a, b in window)]
    view[(view == _FREE) & inside] = k


def _box_gaps(corners, lo, hi, w):
    """Squared weighted distance from each cell to a box: at its farthest and nearest point.

    ``corners`` are per axis the cells' (lower, upper) coordinates; the distance to a box is
    separable per axis, the farthest point of a cell is one of its corners (convexity), the
    nearest is the clamped box point.
    """
    far = near = 0.0
    for i, (c0, c1) in enumerate(corners):
        g0 = np.maximum(np.maximum(lo[i] - c0, 0.0), c0 - hi[i])
        g1 = np.maximum(np.maximum(lo[i] - c1, 0.0), c1 - hi[i])
        inside_axis = (c0 <= hi[i]) & (c1 >= lo[i])
        f = w[i] * np.maximum(g0, g1) ** 2
        n = np.where(inside_axis, 0.0, w[i] * np.minimum(g0, g1) ** 2)
        far = np.add.outer(far, f) if i else f
        near = np.add.outer(near, n) if i else n
    return far, near


#: Open voxels that meet two or more C-obstacles are split into this many cells per axis.
_SPLIT = 8
#: At most this many voxels are refined (each costs _SPLIT^d cells per box it meets).
_MAX_REFINED = 20_000


def _refine(blocker, meets, shapes, edges, w, radius) -> None:
    """Block the open voxels that the union of two or more C-obstacles covers.

    Where the C-obstacles of two boxes overlap (a door narrower than the tube), no single one
    contains the voxels along the seam. Such a voxel is split into _SPLIT^d cells; if every
    cell lies wholly in the C-obstacle of one of the boxes the voxel meets, so does the voxel.
    """
    todo = np.argwhere((blocker == _FREE) & (meets >= 2))
    if todo.shape[0] == 0 or todo.shape[0] > _MAX_REFINED:
        return
    d = len(edges)
    boxes = [(k, s) for k, s in enumerate(shapes) if isinstance(s, Box)]
    lo_all = np.array([s.lower for _, s in boxes]).reshape(-1, d)
    hi_all = np.array([s.upper for _, s in boxes]).reshape(-1, d)
    r2 = radius * radius
    for v in todo:
        cell_lo = np.array([edges[i][v[i]] for i in range(d)])
        cell_hi = np.array([edges[i][v[i] + 1] for i in range(d)])
        # boxes whose C-obstacle meets this voxel
        gap = np.maximum(np.maximum(lo_all - cell_hi, 0.0), cell_lo - hi_all)
        near = np.flatnonzero(np.sum(w * gap * gap, axis=1) <= r2)
        if near.size < 2:
            continue
        ticks = [np.linspace(cell_lo[i], cell_hi[i], _SPLIT + 1) for i in range(d)]
        corners = [(t[:-1], t[1:]) for t in ticks]
        covered = np.zeros((_SPLIT,) * d, bool)
        for b in near.tolist():
            far, _ = _box_gaps(corners, lo_all[b], hi_all[b], w)
            covered |= far <= r2
            if covered.all():
                blocker[tuple(v)] = boxes[b][0]
                break

