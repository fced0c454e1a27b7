r"""Regions of the planning space, weighted-norm balls X_i and the tubes that cover R⁻¹(ξ_ij).

Geometry of Section III-C and Section IV of the paper. Positions r live in the planning space
(R³ for the quadrotor, in metres). Every distance is measured in the weighted Euclidean norm

.. math:: \|e\|_W = \sqrt{\textstyle\sum_i w_i e_i^2},

the norm of the barrier (13). The sets the abstraction needs are

* the ball :math:`X_i = \{r : \|r - r_i\|_W \le \epsilon\}` (:class:`Ball`), which
  over-approximates :math:`\mathcal{R}^{-1}(\xi_{ii})` of eq. (10) projected to positions,
  since :math:`h_0 \ge 0 \Rightarrow \|r - r_0\|_W \le \epsilon` (eq. 13 with a₁ < 1);
* the tube (:class:`Tube`), the set swept by that ball while its centre r₀(t) moves along the
  segment from r_i to r_j — a capsule in the weighted metric — which over-approximates
  :math:`\mathcal{R}^{-1}(\xi_{ij})` because :math:`r_0(t) = r_i(1 - t_p) + t_p r_j` with
  :math:`t_p \in [0, 1]`.

Implementation: with :math:`y = \sqrt{w} \odot r` the weighted norm becomes the Euclidean norm,
a box stays a box and a polytope :math:`A r \le b` becomes :math:`A\,\mathrm{diag}(w)^{-1/2}
y \le b`. Every test below works in these scaled coordinates.

Soundness. :func:`relations` answers DISJOINT only when the tube and the region are proven
disjoint and CONTAINED only when the tube is proven to lie inside the region; otherwise it
answers INTERSECTS. Both proofs keep a margin of ``TOLERANCE`` (1e-9, in scaled metres) on the
safe side, so a ball that exactly touches an obstacle counts as meeting it, and a ball that
exactly touches a target's face from inside does not count as contained. For boxes the tests
are otherwise exact; for polytopes containment is exact (support function of a ball) and
disjointness is proven by a separating hyperplane found from a small QP (see
:func:`_polytope_disjoint`), answering INTERSECTS when no certificate is found.
"""

from __future__ import annotations

import enum
import itertools
from dataclasses import dataclass, field
from typing import TypeAlias

import numpy as np
from scipy import optimize

from barrierplan.errors import ScenarioError

__all__ = [
    "TOLERANCE",
    "Ball",
    "Box",
    "Polytope",
    "Region",
    "Relation",
    "Shape",
    "Tube",
    "center_box",
    "intersect_shapes",
    "label_sets",
    "label_sets_batch",
    "relation",
    "relations",
    "relations_matrix",
    "weighted_norm",
]

TOLERANCE = 1e-9
"""Safety margin of the DISJOINT and CONTAINED proofs, in scaled metres."""


def _frozen_array(values, *, name: str, ndim: int, dtype=float) -> np.ndarray:
    array = np.array(values, dtype=dtype)
    if array.ndim != ndim:
        raise ScenarioError(f"{name} must be a {ndim}-D array, got shape {array.shape}")
    if dtype is float and not np.all(np.isfinite(array)):
        raise ScenarioError(f"{name} must be finite, got {array.tolist()}")
    array.setflags(write=False)
    return array


def _weights(weights, dim: int) -> np.ndarray:
    w = _frozen_array(weights, name="norm weights", ndim=1)
    if w.shape != (dim,):
        raise ScenarioError(f"norm weights must have {dim} entries, got {w.tolist()}")
    if np.any(w <= 0):
        raise ScenarioError(f"norm weights must be positive, got {w.tolist()}")
    return w


def weighted_norm(e, weights) -> np.ndarray:
    r"""Return :math:`\|e\|_W = \sqrt{\sum_i w_i e_i^2}` over the last axis.

    Parameters
    ----------
    e : array_like, shape (..., d)
        Vectors (m).
    weights : array_like, shape (d,)
        Positive weights w_i (the barrier's ``norm_weights``).

    Returns
    -------
    numpy.ndarray, shape (...)

    Examples
    --------
    >>> float(weighted_norm([3.0, 4.0, 0.0], [1.0, 1.0, 1.0]))
    5.0
    >>> float(weighted_norm([1.0, 1.0], [4.0, 0.0 + 5.0]))
    3.0
    """
    e = np.asarray(e, dtype=float)
    w = np.asarray(weights, dtype=float)
    return np.sqrt(np.sum(w * e * e, axis=-1))


class _ArrayValue:
    """Structural equality and hashing for frozen dataclasses whose fields are arrays."""

    def _key(self):
        return tuple(
            (v.shape, v.tobytes()) if isinstance(v, np.ndarray) else v
            for k, v in vars(self).items()
            if not k.startswith("_")
        )

    def __eq__(self, other):
        return type(self) is type(other) and self._key() == other._key()

    def __hash__(self):
        return hash((type(self).__name__, self._key()))


class Relation(enum.IntEnum):
    """How a tube (or ball) relates to a region."""

    DISJOINT = 0
    """No point in common (proven, with margin)."""
    INTERSECTS = 1
    """Not proven disjoint and not proven contained."""
    CONTAINED = 2
    """Every point of the tube lies in the region (proven, with margin)."""


@dataclass(frozen=True, eq=False)
class Box(_ArrayValue):
    """Closed axis-aligned box ``{r : lower <= r <= upper}``.

    Parameters
    ----------
    lower, upper : array_like, shape (d,)
        Corners (m); ``lower <= upper`` in every axis (a degenerate box is a face).

    Examples
    --------
    >>> Box([0, 0, 0], [1, 2, 3]).contains([[0.5, 1.0, 3.0], [2.0, 0.0, 0.0]]).tolist()
    [True, False]
    """

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        lower = _frozen_array(self.lower, name="box lower", ndim=1)
        upper = _frozen_array(self.upper, name="box upper", ndim=1)
        if lower.shape != upper.shape or lower.size == 0:
            raise ScenarioError(
                f"box lower {lower.tolist()} and upper {upper.tolist()} must have the same, "
                "non-zero length"
            )
        if np.any(lower > upper):
            raise ScenarioError(
                f"box lower {lower.tolist()} must be below upper {upper.tolist()} in every axis; "
                "swap the offending coordinates"
            )
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @property
    def dim(self) -> int:
        """The dimension d."""
        return self.lower.size

    def contains(self, points) -> np.ndarray:
        """Return which points (shape (..., d)) lie in the closed box.

        Parameters
        ----------
        points : array_like, shape (..., d)
            Positions, m.

        Returns
        -------
        numpy.ndarray of bool, shape (...)
            True inside or on a face.
        """
        p = np.asarray(points, dtype=float)
        return np.all((p >= self.lower) & (p <= self.upper), axis=-1)

    def as_polytope(self) -> Polytope:
        """Return the same set as a :class:`Polytope`.

        Returns
        -------
        Polytope
            ``[I; −I] r <= [upper; −lower]``.
        """
        eye = np.eye(self.dim)
        return Polytope(np.vstack([eye, -eye]), np.concatenate([self.upper, -self.lower]))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Return (lower, upper) of the smallest enclosing box (the box itself).

        Returns
        -------
        tuple of numpy.ndarray
            ``(lower, upper)``, m.
        """
        return self.lower, self.upper


@dataclass(frozen=True, eq=False)
class Polytope(_ArrayValue):
    r"""Closed convex polytope ``{r : A r <= b}`` (H-representation), bounded and non-empty.

    Parameters
    ----------
    A : array_like, shape (m, d)
        Face normals, one row per face (nonzero).
    b : array_like, shape (m,)
        Offsets, m for unit rows of ``A``.

    Raises
    ------
    ScenarioError
        If the set is empty or unbounded, or a row of A is zero.

    Examples
    --------
    >>> triangle = Polytope([[-1, 0], [0, -1], [1, 1]], [0, 0, 1])
    >>> triangle.contains([[0.2, 0.2], [0.8, 0.8]]).tolist()
    [True, False]
    >>> [round(float(v), 9) for v in triangle.bounds()[1]]
    [1.0, 1.0]
    """

    A: np.ndarray
    b: np.ndarray
    _lower: np.ndarray = field(init=False, repr=False, compare=False)
    _upper: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        A = _frozen_array(self.A, name="polytope A", ndim=2)
        b = _frozen_array(self.b, name="polytope b", ndim=1)
        if A.shape[0] != b.shape[0] or A.shape[1] == 0:
            raise ScenarioError(
                f"polytope A has shape {A.shape} but b has {b.shape[0]} entries; "
                "give one bound per row of A"
            )
        if np.any(np.linalg.norm(A, axis=1) == 0):
            raise ScenarioError("polytope A has a zero row; drop it (0 <= b) or fix the normal")
        bounds = _polytope_bounds(A, b)
        match bounds:
            case "empty":
                raise ScenarioError(
                    f"polytope A r <= b is empty (A = {A.tolist()}, b = {b.tolist()}); "
                    "check the signs of the inequalities"
                )
            case "unbounded":
                raise ScenarioError(
                    f"polytope A r <= b is unbounded (A = {A.tolist()}, b = {b.tolist()}); "
                    "add faces that close it"
                )
            case (lower, upper):
                lower.setflags(write=False)
                upper.setflags(write=False)
            case _:
                raise AssertionError(bounds)  # pragma: no cover - _polytope_bounds returns above
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "_lower", lower)
        object.__setattr__(self, "_upper", upper)

    @property
    def dim(self) -> int:
        """The dimension d."""
        return self.A.shape[1]

    def contains(self, points, tol: float = 0.0) -> np.ndarray:
        """Return which points (shape (..., d)) satisfy ``A r <= b + tol``.

        Parameters
        ----------
        points : array_like, shape (..., d)
            Positions, m.
        tol : float
            Slack added to ``b``, m for unit rows of ``A`` (>= 0).

        Returns
        -------
        numpy.ndarray of bool, shape (...)
            True inside or on a face.
        """
        p = np.asarray(points, dtype=float)
        return np.all(p @ self.A.T <= self.b + tol, axis=-1)

    def as_polytope(self) -> Polytope:
        """Return the polytope itself.

        Returns
        -------
        Polytope
            ``self``.
        """
        return self

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Return (lower, upper) of the smallest enclosing box (from 2d LPs).

        Returns
        -------
        tuple of numpy.ndarray
            ``(lower, upper)``, m.
        """
        return self._lower, self._upper


Shape: TypeAlias = Box | Polytope


def _polytope_bounds(A: np.ndarray, b: np.ndarray):
    """Return ``(lower, upper)`` of {A r <= b}, or "empty" / "unbounded"."""
    d = A.shape[1]
    lower = np.empty(d)
    upper = np.empty(d)
    for axis, sign in itertools.product(range(d), (1.0, -1.0)):
        c = np.zeros(d)
        c[axis] = sign
        res = optimize.linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * d, method="highs")
        match res.status:
            case 0:
                if sign > 0:
                    lower[axis] = res.x[axis]
                else:
                    upper[axis] = res.x[axis]
            case 2:
                return "empty"
            case 3:
                return "unbounded"
            case _:
                raise ScenarioError(f"LP on polytope failed ({res.message}); check A and b")
    return lower, upper


def _is_nonempty_polytope(A: np.ndarray, b: np.ndarray) -> bool:
    d = A.shape[1]
    res = optimize.linprog(np.zeros(d), A_ub=A, b_ub=b, bounds=[(None, None)] * d, method="highs")
    return res.status == 0


def intersect_shapes(a: Shape, b: Shape) -> Shape | None:
    """Return the intersection of two shapes, or None when it is empty.

    Box ∩ box is a (possibly degenerate) box; anything with a polytope is a polytope.

    Parameters
    ----------
    a, b : Box or Polytope
        The shapes, m.

    Returns
    -------
    Box or Polytope or None
        The intersection.
    """
    match a, b:
        case Box(), Box():
            lower = np.maximum(a.lower, b.lower)
            upper = np.minimum(a.upper, b.upper)
            return None if np.any(lower > upper) else Box(lower, upper)
        case (Box() | Polytope(), Box() | Polytope()):
            pa, pb = a.as_polytope(), b.as_polytope()
            A = np.vstack([pa.A, pb.A])
            bb = np.concatenate([pa.b, pb.b])
            return Polytope(A, bb) if _is_nonempty_polytope(A, bb) else None
        case _:
            raise TypeError(f"cannot intersect {type(a).__name__} and {type(b).__name__}")


@dataclass(frozen=True)
class Region:
    """A named region of the planning space carrying the propositions true inside it.

    Parameters
    ----------
    name : str
    shape : Box or Polytope
    labels : frozenset of str
        Propositions true at every point of ``shape`` (h_𝒳 of Section II-C).
    """

    name: str
    shape: Shape
    labels: frozenset[str]

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError(f"region name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.shape, Box | Polytope):
            raise ScenarioError(
                f"region {self.name!r}: shape must be a Box or Polytope, got "
                f"{type(self.shape).__name__}"
            )
        labels = frozenset(self.labels)
        if not all(isinstance(p, str) and p for p in labels):
            raise ScenarioError(f"region {self.name!r}: labels must be non-empty strings")
        object.__setattr__(self, "labels", labels)


@dataclass(frozen=True, eq=False)
class Ball(_ArrayValue):
    r"""The set :math:`X_i = \{r : \|r - r_i\|_W \le \epsilon\}` (Section IV).

    Attributes
    ----------
    center : numpy.ndarray, shape (d,)
        r_i, m.
    radius : float
        ε, weighted m.
    weights : numpy.ndarray, shape (d,)
        W of ‖·‖_W (> 0).
    """

    center: np.ndarray
    radius: float
    weights: np.ndarray

    def __post_init__(self):
        center = _frozen_array(self.center, name="ball center", ndim=1)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "weights", _weights(self.weights, center.size))
        _check_radius(self.radius)

    def contains(self, points) -> np.ndarray:
        """Return which points (shape (..., d)) lie in the closed ball.

        Parameters
        ----------
        points : array_like, shape (..., d)
            Positions, m.

        Returns
        -------
        numpy.ndarray of bool, shape (...)
            True inside or on the sphere.
        """
        return weighted_norm(np.asarray(points, float) - self.center, self.weights) <= self.radius

    def as_tube(self) -> Tube:
        """Return the ball as a tube of zero length (the same set).

        Returns
        -------
        Tube
            From ``center`` to ``center``.
        """
        return Tube(self.center, self.center, self.radius, self.weights)


@dataclass(frozen=True, eq=False)
class Tube(_ArrayValue):
    r"""The capsule swept by the ball of radius ε whose centre moves on [r_from, r_to].

    It over-approximates :math:`\mathcal{R}^{-1}(\xi_{ij})` of eq. (10) in position space.

    Attributes
    ----------
    r_from, r_to : numpy.ndarray, shape (d,)
        The segment's end points r_i and r_j, m.
    radius : float
        ε, weighted m.
    weights : numpy.ndarray, shape (d,)
        W of ‖·‖_W (> 0).
    """

    r_from: np.ndarray
    r_to: np.ndarray
    radius: float
    weights: np.ndarray

    def __post_init__(self):
        r_from = _frozen_array(self.r_from, name="tube r_from", ndim=1)
        r_to = _frozen_array(self.r_to, name="tube r_to", ndim=1)
        if r_from.shape != r_to.shape:
            raise ScenarioError(f"tube ends {r_from.tolist()} and {r_to.tolist()} differ in length")
        object.__setattr__(self, "r_from", r_from)
        object.__setattr__(self, "r_to", r_to)
        object.__setattr__(self, "weights", _weights(self.weights, r_from.size))
        _check_radius(self.radius)

    def contains(self, points) -> np.ndarray:
        """Return which points (shape (..., d)) lie in the closed capsule.

        Parameters
        ----------
        points : array_like, shape (..., d)
            Positions, m.

        Returns
        -------
        numpy.ndarray of bool, shape (...)
            True inside or on the capsule's surface.
        """
        p = np.asarray(points, dtype=float)
        sw = np.sqrt(self.weights)
        a, d = self.r_from * sw, (self.r_to - self.r_from) * sw
        q = p * sw
        dd = float(d @ d)
        s = np.zeros(q.shape[:-1]) if dd == 0 else np.clip(((q - a) @ d) / dd, 0.0, 1.0)
        closest = a + s[..., None] * d
        return np.linalg.norm(q - closest, axis=-1) <= self.radius

    def as_tube(self) -> Tube:
        """Return the tube itself.

        Returns
        -------
        Tube
            ``self``.
        """
        return self


def _check_radius(radius) -> None:
    if not (isinstance(radius, int | float | np.floating) and np.isfinite(radius) and radius > 0):
        raise ScenarioError(f"radius (epsilon) must be a positive number, got {radius!r}")


# --------------------------------------------------------------------------------------------
# Tube vs box: exact distance from a segment to a box (scaled coordinates)


def _point_box_dist_sq(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    gap = np.maximum(np.maximum(lo - q, 0.0), q - hi)
    return np.sum(gap * gap, axis=-1)


def segment_box_distance(p0, p1, lower, upper) -> np.ndarray:
    """Return the Euclidean distance from segments [p0, p1] to the box [lower, upper].

    The squared point–box distance along the segment, f(s) = Σ_i max(lo_i − p_i(s), 0,
    p_i(s) − hi_i)², is convex and piecewise quadratic in s ∈ [0, 1] with breakpoints where a
    coordinate crosses a face; its minimum is at a breakpoint or at the stationary point of
    one piece, so evaluating f at all of them is exact.

    Parameters
    ----------
    p0, p1 : array_like, shape (n, d)
    lower, upper : array_like, shape (d,) or (n, d)
        One box for every segment, or a box per segment.

    Returns
    -------
    numpy.ndarray, shape (n,)

    Examples
    --------
    >>> float(segment_box_distance([[-1.0, 2.0]], [[2.0, 2.0]], [0, 0], [1, 1])[0])
    1.0
    >>> float(segment_box_distance([[2.0, 0.0]], [[0.0, 2.0]], [0, 0], [0.5, 0.5])[0])  # diag
    0.7071067811865476
    """
    p0 = np.atleast_2d(np.asarray(p0, float))
    p1 = np.atleast_2d(np.asarray(p1, float))
    d = p1 - p0
    n = p0.shape[0]
    lo = np.broadcast_to(np.asarray(lower, float), p0.shape)
    hi = np.broadcast_to(np.asarray(upper, float), p0.shape)
    # a subnormal direction overflows the quotient to inf: a face never reached, as for d = 0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        crossings = np.concatenate([(lo - p0) / d, (hi - p0) / d], axis=1)  # (n, 2d)
    crossings = np.where(np.isfinite(crossings), np.clip(crossings, 0.0, 1.0), 0.0)
    knots = np.sort(np.concatenate([np.zeros((n, 1)), crossings, np.ones((n, 1))], axis=1), axis=1)
    left, right = knots[:, :-1], knots[:, 1:]  # pieces (n, k)
    mid = 0.5 * (left + right)
    pm = p0[:, None, :] + mid[..., None] * d[:, None, :]  # (n, k, d)
    lo3, hi3 = lo[:, None, :], hi[:, None, :]
    below, above = pm < lo3, pm > hi3
    active = below | above
    target = np.where(below, lo3, hi3)
    dd = np.where(active, d[:, None, :] ** 2, 0.0).sum(-1)
    num = -np.where(active, d[:, None, :] * (p0[:, None, :] - target), 0.0).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        stationary = np.where(dd > 0, num / dd, mid)
    stationary = np.clip(stationary, left, right)
    candidates = np.concatenate([knots, stationary], axis=1)  # (n, c)
    points = p0[:, None, :] + candidates[..., None] * d[:, None, :]
    return np.sqrt(np.min(_point_box_dist_sq(points, lo3, hi3), axis=1))


# --------------------------------------------------------------------------------------------
# Vectorized relations


def _as_arrays(r_from, r_to, weights):
    a = np.atleast_2d(np.asarray(r_from, float))
    b = np.atleast_2d(np.asarray(r_to, float))
    if a.shape != b.shape:
        raise ScenarioError(f"tube ends have shapes {a.shape} and {b.shape}; they must match")
    w = _weights(weights, a.shape[1])
    return a, b, w


def relations(r_from, r_to, radius: float, weights, shape: Shape) -> np.ndarray:
    """Return the :class:`Relation` codes of many tubes against one shape.

    Parameters
    ----------
    r_from, r_to : array_like, shape (n, d)
        Tube ends (m); a ball is a tube with ``r_from == r_to``.
    radius : float
        ε (weighted metres).
    weights : array_like, shape (d,)
    shape : Box or Polytope

    Returns
    -------
    numpy.ndarray of int8, shape (n,)
        ``Relation`` values (0 DISJOINT, 1 INTERSECTS, 2 CONTAINED).
    """
    _check_radius(radius)
    a, b, w = _as_arrays(r_from, r_to, weights)
    if a.shape[1] != shape.dim:
        raise ScenarioError(f"tubes are {a.shape[1]}-D but the region is {shape.dim}-D")
    sw = np.sqrt(w)
    ya, yb = a * sw, b * sw
    out = np.full(a.shape[0], Relation.INTERSECTS, dtype=np.int8)
    match shape:
        case Box():
            lo, hi = shape.lower * sw, shape.upper * sw
            dist = segment_box_distance(ya, yb, lo, hi)
            disjoint = dist > radius + TOLERANCE
            margin = radius + TOLERANCE
            inside = np.all((ya - margin >= lo) & (ya + margin <= hi), axis=1) & np.all(
                (yb - margin >= lo) & (yb + margin <= hi), axis=1
            )
        case Polytope():
            A = shape.A / sw
            norms = np.linalg.norm(A, axis=1)
            # Ball B(c, ρ) ⊆ {a·y <= b} iff a·c + ρ‖a‖ <= b; a capsule is the hull of its
            # end balls, so it is inside the convex set iff both end balls are.
            slack = radius * norms + TOLERANCE * norms
            inside = np.all(ya @ A.T + slack <= shape.b, axis=1) & np.all(
                yb @ A.T + slack <= shape.b, axis=1
            )
            disjoint = _polytope_disjoint(ya, yb, radius, A, shape.b, shape.bounds(), sw)
        case _:
            raise TypeError(f"unsupported shape {type(shape).__name__}")
    out[disjoint] = Relation.DISJOINT
    out[inside] = Relation.CONTAINED
    return out


def _polytope_disjoint(ya, yb, radius, A, b, bounds, sw) -> np.ndarray:
    """Prove capsule ∩ {A y <= b} = ∅ (scaled coordinates); False where unproven.

    Cheap certificates first (the enclosing box; a facet's half-space that the whole capsule
    lies beyond), then, for the rest, the closest pair found by SLSQP gives a direction u; the
    capsule and the polytope are disjoint if min_capsule u·y > max_polytope u·y (an LP).
    """
    lo, hi = bounds[0] * sw, bounds[1] * sw
    proven = segment_box_distance(ya, yb, lo, hi) > radius + TOLERANCE
    norms = np.linalg.norm(A, axis=1)
    unit, bn = A / norms[:, None], b / norms
    beyond = np.minimum(ya @ unit.T, yb @ unit.T) - radius > bn + TOLERANCE
    proven |= np.any(beyond, axis=1)
    d = ya.shape[1]
    for k in np.flatnonzero(~proven):
        p0, p1 = ya[k], yb[k]
        seg = p1 - p0
        x0 = np.concatenate([[0.5], np.clip(0.5 * (p0 + p1), lo, hi)])

        def objective(z, p0=p0, seg=seg):
            diff = p0 + z[0] * seg - z[1:]
            return float(diff @ diff), np.concatenate([[2 * diff @ seg], -2 * diff])

        res = optimize.minimize(
            objective,
            x0,
            jac=True,
            method="SLSQP",
            bounds=[(0.0, 1.0)] + [(None, None)] * d,
            constraints=[
                {
                    "type": "ineq",
                    "fun": lambda z: b - A @ z[1:],
                    "jac": lambda z: np.hstack([np.zeros((A.shape[0], 1)), -A]),
                }
            ],
            options={"ftol": 1e-14, "maxiter": 200},
        )
        gap = p0 + res.x[0] * seg - res.x[1:]
        norm = float(np.linalg.norm(gap))
        if norm <= radius:
            continue
        u = gap / norm
        lp = optimize.linprog(-u, A_ub=A, b_ub=b, bounds=[(None, None)] * d, method="highs")
        if lp.status != 0:
            continue
        support = -lp.fun
        if min(u @ p0, u @ p1) - radius > support + TOLERANCE:
            proven[k] = True
    return proven


def relation(tube: Tube | Ball, shape: Shape) -> Relation:
    """Return how one tube or ball relates to a shape (see :func:`relations`).

    Parameters
    ----------
    tube : Tube or Ball
        The set swept (m).
    shape : Box or Polytope
        The region's shape, m.

    Returns
    -------
    Relation
        ``CONTAINED``, ``INTERSECTS`` or ``DISJOINT``.

    Examples
    --------
    >>> box = Box([0, 0, 0], [10, 10, 10])
    >>> relation(Ball([5, 5, 5], 2.0, [1, 1, 1]), box).name
    'CONTAINED'
    >>> relation(Tube([5, 5, 5], [20, 5, 5], 2.0, [1, 1, 1]), box).name
    'INTERSECTS'
    >>> relation(Tube([13, 0, 0], [13, 10, 0], 2.0, [1, 1, 1]), box).name
    'DISJOINT'
    """
    t = tube.as_tube()
    return Relation(int(relations(t.r_from, t.r_to, t.radius, t.weights, shape)[0]))


def relations_matrix(r_from, r_to, radius, weights, regions) -> np.ndarray:
    """Return Relation codes, shape (n_tubes, n_regions), of many tubes against regions.

    Parameters
    ----------
    r_from, r_to : array_like, shape (n_tubes, d)
        The tubes' end points, m.
    radius : float
        ε, weighted m.
    weights : array_like, shape (d,)
        W of ‖·‖_W (> 0).
    regions : sequence of Region
        The labelled regions.

    Returns
    -------
    numpy.ndarray of int8, shape (n_tubes, n_regions)
        :class:`Relation` values.
    """
    a = np.atleast_2d(np.asarray(r_from, float))
    out = np.empty((a.shape[0], len(regions)), dtype=np.int8)
    for k, region in enumerate(regions):
        out[:, k] = relations(r_from, r_to, radius, weights, region.shape)
    return out


def center_box(shape: Shape, radius: float, weights) -> Shape | None:
    r"""Return the set of centres c whose ball {‖r − c‖_W ≤ radius} lies in ``shape``.

    For a box it is the box shrunk by radius/√w_i per axis, for a polytope
    ``A c <= b − radius ‖A_k diag(w)^{-1/2}‖``; None when empty. The proof margin
    ``TOLERANCE`` is included, so every centre in the result passes :func:`relations`.

    Parameters
    ----------
    shape : Box or Polytope
        The region, m.
    radius : float
        The ball's radius, weighted m.
    weights : array_like, shape (d,)
        W of ‖·‖_W (> 0).

    Returns
    -------
    Box or Polytope or None
        Same kind as ``shape``.

    Examples
    --------
    >>> cb = center_box(Box([2, 32, 2], [8, 38, 8]), 2.0, [1, 1, 1])
    >>> [round(float(v), 6) for v in cb.lower], [round(float(v), 6) for v in cb.upper]
    ([4.0, 34.0, 4.0], [6.0, 36.0, 6.0])
    >>> center_box(Box([0, 0, 0], [3.9, 10, 10]), 2.0, [1, 1, 1]) is None
    True
    """
    w = np.asarray(weights, float)
    sw = np.sqrt(w)
    margin = 2.0 * TOLERANCE
    match shape:
        case Box():
            delta = (radius + margin) / sw
            lower, upper = shape.lower + delta, shape.upper - delta
            return None if np.any(lower > upper) else Box(lower, upper)
        case Polytope():
            shift = (radius + margin) * np.linalg.norm(shape.A / sw, axis=1)
            bb = shape.b - shift
            return Polytope(shape.A, bb) if _is_nonempty_polytope(shape.A, bb) else None
        case _:
            raise TypeError(f"unsupported shape {type(shape).__name__}")


# --------------------------------------------------------------------------------------------
# Labels h_𝕏(ξ) of eq. (11)


def _meets(shape: Shape, a: np.ndarray, b: np.ndarray, radius: float, w: np.ndarray) -> bool:
    return int(relations(a[None], b[None], radius, w, shape)[0]) != Relation.DISJOINT


def _is_subset(a: Shape, b: Shape) -> bool:
    """Return whether shape a ⊆ shape b (exact: boxes by corners, otherwise by LPs)."""
    match a, b:
        case Box(), Box():
            return bool(np.all(a.lower >= b.lower) and np.all(a.upper <= b.upper))
        case _:
            pa, pb = a.as_polytope(), b.as_polytope()
            d = pa.dim
            for row, bound in zip(pb.A, pb.b, strict=True):
                res = optimize.linprog(
                    -row, A_ub=pa.A, b_ub=pa.b, bounds=[(None, None)] * d, method="highs"
                )
                if res.status != 0 or -res.fun > bound:
                    return False
            return True


def label_sets_batch(
    r_from, r_to, radius: float, weights, regions, rel: np.ndarray | None = None
) -> list[frozenset[frozenset[str]]]:
    r"""Return, per tube, every label set a point of the tube can have (eq. 11, soundly).

    A point x of the tube Z has the label set L(M) = ∪{labels(R) : R ∈ M} where M is the
    set of regions containing x. With S the regions meeting Z and C those containing Z,
    C ⊆ M ⊆ S and x ∈ Z ∩ ⋂M. The result is {L(M) : C ⊆ M ⊆ S, Z ∩ ⋂M ≠ ∅} (⋂∅ = whole
    space), enumerated depth-first (a superset of an M whose intersection misses Z is
    skipped).

    What is over-approximated: the requirement that x lie *outside* the regions of S \ M is
    only enforced when ⋂M ∩ box(Z) (box(Z): the tube's bounding box) lies entirely inside one
    region of S \ M (then M is dropped); so
    L(M) may be listed although every point of Z ∩ ⋂M lies in some other region (e.g. the
    empty set {} for a tube covered by a union of boxes none of which contains it).
    Region tests are the sound ones of :func:`relations`. The result is exact when |S \ C| ≤ 1
    and the shapes are boxes (up to ``TOLERANCE``).

    Parameters
    ----------
    r_from, r_to : array_like, shape (n, d)
    radius : float
    weights : array_like, shape (d,)
    regions : sequence of Region
    rel : numpy.ndarray, shape (n, len(regions)), optional
        Precomputed :func:`relations_matrix`.

    Returns
    -------
    list of frozenset of frozenset of str
    """
    a = np.atleast_2d(np.asarray(r_from, float))
    b = np.atleast_2d(np.asarray(r_to, float))
    w = np.asarray(weights, float)
    regions = tuple(regions)
    if rel is None:
        rel = relations_matrix(a, b, radius, w, regions)
    cache: dict[frozenset[int], Shape | None] = {}

    def common(members: frozenset[int]) -> Shape | None:
        if members not in cache:
            *rest, last = sorted(members)
            base = common(frozenset(rest)) if rest else None
            if rest and base is None:
                cache[members] = None
            else:
                cache[members] = (
                    regions[last].shape if not rest else intersect_shapes(base, regions[last].shape)
                )
        return cache[members]

    def inside(members: frozenset[int], i: int, hull: Box, memo: dict) -> bool:
        """Whether ⋂M ∩ hull ⊆ region i (hull: the tube's bounding box, so Z ⊆ hull)."""
        key = (members, i)
        if key not in memo:
            base = common(members)
            clipped = None if base is None else intersect_shapes(base, hull)
            memo[key] = clipped is not None and _is_subset(clipped, regions[i].shape)
        return memo[key]

    sw = np.sqrt(w)
    out = []
    for k in range(a.shape[0]):
        contained = frozenset(int(i) for i in np.flatnonzero(rel[k] == Relation.CONTAINED))
        meeting = [int(i) for i in np.flatnonzero(rel[k] == Relation.INTERSECTS)]
        found: set[frozenset[str]] = set()
        hull = Box(np.minimum(a[k], b[k]) - radius / sw, np.maximum(a[k], b[k]) + radius / sw)
        memo: dict = {}

        def visit(
            members,
            start,
            k=k,
            meeting=meeting,
            found=found,
            contained=contained,
            hull=hull,
            memo=memo,
        ):
            # M is impossible if Z ∩ ⋂M lies inside a region R ∉ M: its points all belong to R.
            if not members or not any(
                i not in members and inside(members, i, hull, memo) for i in meeting
            ):
                found.add(frozenset().union(*(regions[i].labels for i in members)))
            for pos in range(start, len(meeting)):
                extended = members | {meeting[pos]}
                # One region beyond C meets Z ⊆ ⋂C by definition of S; test only the rest.
                if len(extended - contained) >= 2:
                    shape = common(extended)
                    if shape is None or not _meets(shape, a[k], b[k], radius, w):
                        continue
                visit(extended, pos + 1)

        visit(contained, 0)
        out.append(frozenset(found))
    return out


def label_sets(tube: Tube | Ball, regions) -> frozenset[frozenset[str]]:
    """Return every label set a point of ``tube`` can have (see :func:`label_sets_batch`).

    Parameters
    ----------
    tube : Tube or Ball
        The set swept (m).
    regions : sequence of Region
        The labelled regions.

    Returns
    -------
    frozenset of frozenset of str
        h(ξ): each label set some point of ``tube`` shows.

    Examples
    --------
    >>> t1 = Region("t1", Box([2, 32, 2], [8, 38, 8]), frozenset({"t1"}))
    >>> inside = Ball([5, 35, 5], 2.0, [1, 1, 1])
    >>> sorted(sorted(s) for s in label_sets(inside, [t1]))
    [['t1']]
    >>> crossing = Tube([5, 35, 5], [5, 20, 5], 2.0, [1, 1, 1])
    >>> sorted(sorted(s) for s in label_sets(crossing, [t1]))
    [[], ['t1']]
    """
    t = tube.as_tube()
    return label_sets_batch(t.r_from[None], t.r_to[None], t.radius, t.weights, regions)[0]

