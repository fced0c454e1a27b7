"""Plain geometry for drawing the scenario's regions: boxes and polytopes as meshes and outlines.

Everything here works on the data a region carries (``kind``, ``lower``/``upper`` or ``A``/``b``,
``name``, ``labels``); nothing is imported from the rest of barrierplan. Colours and the
region categories that both the PNG figures and the interactive report use live here too, so
that the two always agree with the captions.
"""

from __future__ import annotations

import itertools
import re

import numpy as np

OBSTACLE = "#d62728"  # red
TARGET = "#2ca02c"  # green
MISSION = "#9467bd"  # purple
OTHER = "#7f7f7f"  # grey

#: category -> (colour, legend text); the captions below say the same in words.
CATEGORIES = {
    "obstacle": (OBSTACLE, "obstacle / forbidden region"),
    "target": (TARGET, "mission target"),
    "mission": (MISSION, "other region the mission names"),
    "other": (OTHER, "region the mission does not name"),
}
COLOUR_WORDS = ("red: obstacles and regions the mission forbids (G !p); green: the mission's "
                "targets (its G F p, or without any, every region it names and does not forbid); "
                "purple: other regions the mission names; grey: regions it does not name")

_NAME = r"[A-Za-z_][A-Za-z0-9_.]*"


def mission_propositions(specification: str) -> set[str]:
    """The proposition names a mission text mentions (lexically: quoted strings and names).

    Spot's rule that ``GFa`` reads as ``G F a`` is followed: leading ``F``/``G``/``X`` letters
    that are not followed by a digit are operators. Used only to colour regions.

    Parameters
    ----------
    specification : str or None
        The mission text.

    Returns
    -------
    set of str
        The names.
    """
    out: set[str] = set()
    for quoted, word in re.findall(r'"((?:[^"\\]|\\.)*)"|(' + _NAME + ")", specification or ""):
        if quoted:
            out.add(quoted.replace('\\"', '"').replace("\\\\", "\\"))
            continue
        while word and word[0] in "FGX" and not (len(word) > 1 and word[1].isdigit()):
            word = word[1:]
        if word and word not in ("true", "false", "xor", "U", "W", "R", "V", "M"):
            out.add(word)
    return out


def _top_conjuncts(text: str) -> list[str]:
    out, depth, cur = [], 0, []
    s = text or ""
    i = 0
    while i < len(s):
        c = s[i]
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        if depth == 0 and c == "&":
            out.append("".join(cur))
            cur = []
            i += 2 if s[i:i + 2] == "&&" else 1
            continue
        cur.append(c)
        i += 1
    out.append("".join(cur))
    return [c.strip() for c in out if c.strip()]


def _strip_parens(c: str) -> str:
    c = c.strip()
    while c.startswith("(") and c.endswith(")"):
        depth = 0
        for i, ch in enumerate(c):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0 and i < len(c) - 1:
                return c
        c = c[1:-1].strip()
    return c


def forbidden_propositions(specification: str) -> set[str]:
    """Propositions p with a top-level conjunct ``G !p`` (``[] !p``, ``G(!p)``, ``G ~p``).

    Parameters
    ----------
    specification : str or None
        The mission text (read lexically, no parse).

    Returns
    -------
    set of str
        Empty when nothing is forbidden.
    """
    out = set()
    for c in _top_conjuncts(_strip_parens(specification or "")):
        m = re.fullmatch(r"(?:G|\[\])\s*\(?\s*[!~]\s*(" + _NAME + r'|"[^"]*")\s*\)?', _strip_parens(c))
        if m:
            out.add(m.group(1).strip('"'))
    return out


def recurrence_targets(specification: str) -> tuple[str, ...]:
    """Propositions p with a top-level conjunct ``G F p`` (``GFp``, ``[]<>p``, ``G(F p)``).

    Parameters
    ----------
    specification : str or None
        The mission text.

    Returns
    -------
    tuple of str
        In mission order, without repeats.
    """
    out: list[str] = []
    for c in _top_conjuncts(_strip_parens(specification or "")):
        m = re.fullmatch(r"(?:G|\[\])\s*\(?\s*(?:F|<>)\s*\(?\s*(" + _NAME + r'|"[^"]*")\s*\)?\s*\)?',
                         _strip_parens(c))
        if m:
            name = m.group(1).strip('"')
            if name not in out:
                out.append(name)
    return tuple(out)


def mission_targets(specification: str) -> tuple[str, ...]:
    """The GF targets, else every proposition named and not forbidden (as summary.json counts them).

    Parameters
    ----------
    specification : str or None
        The mission text.

    Returns
    -------
    tuple of str
        In mission order (GF targets) or sorted.
    """
    gf = recurrence_targets(specification)
    if gf:
        return gf
    return tuple(sorted(mission_propositions(specification) - forbidden_propositions(specification)))


def region_category(region, targets=(), named=(), forbidden=()) -> str:
    """Return how a region is drawn: ``"obstacle"``, ``"target"``, ``"mission"`` or ``"other"``.

    Obstacles (labelled ``obstacle`` or forbidden) first, then targets, then regions the mission
    names.

    Parameters
    ----------
    region : RegionConfig
        The region.
    targets : iterable of str
        Target propositions.
    named : iterable of str
        Propositions the mission names.
    forbidden : iterable of str
        Propositions the mission forbids (``G !p``).

    Returns
    -------
    str
        A key of ``CATEGORIES``.
    """
    labels = set(region.labels)
    if "obstacle" in labels or labels & set(forbidden):
        return "obstacle"
    if labels & set(targets):
        return "target"
    if labels & set(named):
        return "mission"
    return "other"


def categorize(regions, specification: str, targets=()) -> dict[str, str]:
    """Region name -> category ("obstacle", "target", "mission", "other").

    Parameters
    ----------
    regions : iterable of RegionConfig
        The scenario's regions.
    specification : str
        The mission text.
    targets : iterable of str
        Propositions to draw as targets.

    Returns
    -------
    dict of str to str
        Per region name, its category (:func:`region_category`).
    """
    named = mission_propositions(specification)
    forbidden = forbidden_propositions(specification)
    return {r.name: region_category(r, targets, named, forbidden) for r in regions}


# ----------------------------------------------------------------------------- shapes


def polytope_vertices(A, b, lower=None, upper=None, tol=1e-9) -> np.ndarray:
    """The vertices of {r : A r <= b} (clipped to the box [lower, upper] when given), (k, 3).

    Parameters
    ----------
    A : array_like, shape (m, 3)
        Face normals.
    b : array_like, shape (m,)
        Offsets, m for unit rows of ``A``.
    lower, upper : array_like, shape (3,), optional
        A clipping box (the workspace), m.
    tol : float
        Relative slack of the feasibility test.

    Returns
    -------
    numpy.ndarray, shape (k, 3)
        Distinct vertices, m.
    """
    A = np.asarray(A, float).reshape(-1, 3)
    b = np.asarray(b, float).reshape(-1)
    if lower is not None and upper is not None:
        eye = np.eye(3)
        A = np.vstack([A, eye, -eye])
        b = np.concatenate([b, np.asarray(upper, float), -np.asarray(lower, float)])
    triples = np.array(list(itertools.combinations(range(len(A)), 3)), int)
    if not len(triples):
        return np.zeros((0, 3))
    M = A[triples]  # (T, 3, 3)
    rhs = b[triples]
    ok = np.abs(np.linalg.det(M)) > 1e-12
    if not ok.any():
        return np.zeros((0, 3))
    V = np.linalg.solve(M[ok], rhs[ok][..., None])[..., 0]
    scale = max(1.0, float(np.abs(b).max()))
    feasible = np.all(V @ A.T <= b + tol * scale * 10, axis=1)
    V = V[feasible]
    if not len(V):
        return V
    _, keep = np.unique(np.round(V / (1e-7 * scale), 0), axis=0, return_index=True)
    return V[np.sort(keep)]


def box_vertices(lower, upper) -> np.ndarray:
    """Return the 8 corners of the box [lower, upper] (m), bottom face first, shape (8, 3).

    Parameters
    ----------
    lower, upper : sequence of 3 float
        Opposite corners, m.

    Returns
    -------
    numpy.ndarray, shape (8, 3)
        Ordered to match ``BOX_QUADS``.
    """
    x0, y0, z0 = lower
    x1, y1, z1 = upper
    return np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                     [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)


BOX_QUADS = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 3, 7, 4]]


def _hull_triangles(V: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull, QhullError

    if len(V) < 4:
        return np.zeros((0, 3), int)
    try:
        return np.asarray(ConvexHull(V).simplices, int)
    except (QhullError, ValueError):
        return np.zeros((0, 3), int)


def region_mesh(region, workspace=None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (k, 3) and triangles (m, 3) of a region's boundary (polytopes clipped to the workspace).

    Parameters
    ----------
    region : RegionConfig
        The region.
    workspace : Workspace, optional
        Clips a polytope.

    Returns
    -------
    tuple of numpy.ndarray
        ``(vertices, triangles)``: positions in m and vertex indices; empty for an unknown kind.
    """
    if region.kind == "box":
        V = box_vertices(region.lower, region.upper)
        tris = [[q[0], q[1], q[2]] for q in BOX_QUADS] + [[q[0], q[2], q[3]] for q in BOX_QUADS]
        return V, np.asarray(tris, int)
    if region.kind == "polytope":
        lo = getattr(workspace, "lower", None)
        hi = getattr(workspace, "upper", None)
        V = polytope_vertices(region.A, region.b, lo, hi)
        return V, _hull_triangles(V)
    return np.zeros((0, 3)), np.zeros((0, 3), int)


def region_faces(region, workspace=None) -> list[np.ndarray]:
    """Polygons (each (k, 3)) bounding a region, for matplotlib's Poly3DCollection.

    Parameters
    ----------
    region : RegionConfig
        The region.
    workspace : Workspace, optional
        Clips a polytope.

    Returns
    -------
    list of numpy.ndarray
        Quads for a box, triangles for a polytope; vertices in m.
    """
    if region.kind == "box":
        V = box_vertices(region.lower, region.upper)
        return [V[q] for q in BOX_QUADS]
    V, tris = region_mesh(region, workspace)
    return [V[t] for t in tris]


def _hull_2d(P: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of points (k, 2) (monotone chain)."""
    P = np.unique(np.round(np.asarray(P, float), 9), axis=0)
    if len(P) <= 2:
        return P
    P = P[np.lexsort((P[:, 1], P[:, 0]))]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in P:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(tuple(p))
    for p in P[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(tuple(p))
    return np.asarray(lower[:-1] + upper[:-1], float)


def region_outline_xy(region, workspace=None) -> np.ndarray:
    """The region's footprint in the top view: a convex polygon (k, 2), counter-clockwise.

    Parameters
    ----------
    region : RegionConfig
        The region.
    workspace : Workspace, optional
        Clips a polytope.

    Returns
    -------
    numpy.ndarray, shape (k, 2)
        (x, y) corners, m.
    """
    if region.kind == "box":
        (x0, y0, _), (x1, y1, _) = region.lower, region.upper
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    V, _ = region_mesh(region, workspace)
    return _hull_2d(V[:, :2]) if len(V) else np.zeros((0, 2))


def region_z_range(region, workspace=None) -> tuple[float, float] | None:
    """Return the region's height range (z_min, z_max) in m, or None for an empty mesh.

    Parameters
    ----------
    region : RegionConfig
        The region.
    workspace : Workspace, optional
        Clips a polytope.

    Returns
    -------
    tuple of (float, float) or None
        Heights, m.
    """
    if region.kind == "box":
        return float(region.lower[2]), float(region.upper[2])
    V, _ = region_mesh(region, workspace)
    return (float(V[:, 2].min()), float(V[:, 2].max())) if len(V) else None


def region_centre(region, workspace=None) -> np.ndarray:
    """Return the centre of a region, m: a box's midpoint, a polytope's mean vertex (NaN if none).

    Parameters
    ----------
    region : RegionConfig
        The region.
    workspace : Workspace, optional
        Clips a polytope.

    Returns
    -------
    numpy.ndarray, shape (3,)
        A position, m.
    """
    if region.kind == "box":
        return (np.asarray(region.lower, float) + np.asarray(region.upper, float)) / 2
    V, _ = region_mesh(region, workspace)
    return V.mean(axis=0) if len(V) else np.full(3, np.nan)


def z_text(region, workspace=None) -> str:
    """Return the region's height range as a label, e.g. ``"z 0–15"`` (m); empty if unknown.

    Parameters
    ----------
    region : RegionConfig
        The region.
    workspace : Workspace, optional
        Clips a polytope.

    Returns
    -------
    str
        The label.
    """
    z = region_z_range(region, workspace)
    return "" if z is None else f"z {_num(z[0])}–{_num(z[1])}"


def _num(v: float) -> str:
    return f"{round(float(v), 6) + 0.0:g}"
