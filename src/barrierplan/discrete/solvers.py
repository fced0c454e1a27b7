r"""Game solvers on the product game: attractors, safety, reachability, (generalized) Büchi, parity.

All solvers account for progress groups as *environment fairness* (augmented finite
transition systems, paper Section II-E): a run that eventually stays in :math:`G` while the
system uses only inputs from :math:`U` is not a run of the system, so it counts as winning
for the system. For an objective :math:`\Phi` the system wins
:math:`\Phi \lor \bigvee_g \Diamond\Box(G_g \land U_g)`.

The fair attractor (least fixpoint)

.. math::  Y = \mu Y.\; \mathrm{CPre}(Y) \cup \bigcup_g \nu X.\, (G_g \cap \mathrm{CPre}_{U_g}(X \cup Y))

adds, besides the usual controllable predecessors, every set :math:`X \subseteq G_g` from which
the system can stay in :math:`X` using inputs of :math:`U_g` until it reaches :math:`Y`
(staying forever would violate the progress group). Attractors run breadth-first over
frontiers with per-choice counters, vectorized with NumPy: every edge is touched once, so
time is linear in the number of edges (plus a constant per layer). When no choice has two
distinct targets outside the goal (deterministic transitions, as in gridworlds and barrier
abstractions) and no fairness applies, the attractor is plain backward reachability and
runs as one compiled SciPy breadth-first search.

Generalized Büchi with transition-based marks is the direct nested fixpoint
:math:`\nu Z.\, \bigcap_i \mu Y.\, \mathrm{CPre}(\{e: i \in \mathrm{marks}(e), e \to Z\} \cup Y)`
(with the fairness term inside the attractor): no determinization of the surveillance
mission is needed. Parity uses Zielonka's recursive algorithm on the game with priorities on
landing vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from barrierplan.errors import SolverError

from .game import ProductGame, ragged_gather, unique_counts, unique_first, unique_ints

__all__ = [
    "AttractorResult",
    "GameSolution",
    "attractor",
    "doomed",
    "solve",
    "solve_buchi",
    "solve_generalized_buchi",
    "solve_parity",
    "solve_reachability",
    "solve_safety",
]


@dataclass(frozen=True, eq=False)
class AttractorResult:
    """A (fair) attractor with its layered strategy.

    Attributes
    ----------
    inside : (P,) bool
        Vertices from which the system forces a good edge (or the target) or a
        fairness-violating run.
    rank : (P,) int64
        Layer of each vertex (``-1`` outside): a vertex of rank ``r`` has a choice whose
        every outcome is good or lands at rank ``< r`` — or, for a vertex added by a progress
        group (``group >= 0``), lands in its own fairness block of the same rank.
    choice : (P,) int64
        That choice (``-1`` outside and on target vertices).
    group : (P,) int64
        Progress group whose fairness added the vertex, ``-1`` otherwise.
    """

    inside: np.ndarray
    rank: np.ndarray
    choice: np.ndarray
    group: np.ndarray


@dataclass(frozen=True, eq=False)
class GameSolution:
    """Winning region and strategy data of a solved product game.

    Attributes
    ----------
    game : ProductGame
    winning : (P,) bool
        Vertices from which the system wins.
    kind : str
        ``"generalized_buchi"`` or ``"parity"``.
    attractors : tuple of AttractorResult
        Generalized Büchi: one per mark (mark ``i``'s attractor restricted to ``winning``).
    good : tuple of (E,) bool
        Generalized Büchi: per mark, the edges that make progress on it (marked and into
        ``winning``).
    parity_choice : (P,) int64 or None
        Parity: the positional winning choice of each winning vertex.
    fair_parity : FairParity or None
        Fair parity: the extended arena and its winning choices.
    """

    game: ProductGame
    winning: np.ndarray
    kind: str
    attractors: tuple = ()
    good: tuple = ()
    parity_choice: np.ndarray | None = None
    fair_parity: object | None = None

    @property
    def winning_initial(self) -> np.ndarray:
        """Bool per initial state of the system (in ``system.initial`` order)."""
        return self.winning[self.game.initial_vertex]


# ---------------------------------------------------------------------- attractors


def _fair_block(game: ProductGame, g: int, cand: np.ndarray, inY: np.ndarray, good: np.ndarray):
    r"""Greatest :math:`X \subseteq` ``cand`` with :math:`X \subseteq \mathrm{CPre}_{U_g}(X \cup Y)`.

    Returns ``(X vertices, their choice)``.
    """
    P = game.n_vertices
    ch = np.flatnonzero(game.choice_fair[g] & cand[game.choice_owner])
    if ch.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pos, own = ragged_gather(game.edge_ptr, ch, True)
    tgt = game.edge_target[pos]
    ok = good[pos] | inY[tgt]
    bad = ~ok & ~cand[tgt]
    cnt = np.bincount(own[bad], minlength=ch.size)
    local = np.full(game.n_choices, -1, dtype=np.int64)
    local[ch] = np.arange(ch.size)
    owners = game.choice_owner[ch]
    alive_cnt = np.bincount(owners[cnt == 0], minlength=P)
    inX = cand & (alive_cnt > 0)
    frontier = np.flatnonzero(cand & ~inX)
    while frontier.size:
        p2, _ = ragged_gather(game.in_ptr, frontier)
        e = game.in_edge[p2]
        e = e[~good[e]]
        li = local[game.edge_choice[e]]
        li = li[li >= 0]
        if li.size == 0:
            break
        li, k = unique_counts(li)
        died = li[cnt[li] == 0]
        cnt[li] += k
        if died.size == 0:
            break
        o, k2 = unique_counts(owners[died])
        alive_cnt[o] -= k2
        gone = o[(alive_cnt[o] == 0) & inX[o]]
        inX[gone] = False
        frontier = gone
    X = np.flatnonzero(inX)
    alive = ch[cnt == 0]
    ao = game.choice_owner[alive]
    keep = inX[ao]
    ao, alive = ao[keep], alive[keep]
    uo, first = unique_first(ao)
    xchoice = np.full(P, -1, dtype=np.int64)
    xchoice[uo] = alive[first]
    return X, xchoice[X]


def attractor(
    game: ProductGame,
    allowed: np.ndarray,
    good: np.ndarray,
    target: np.ndarray | None = None,
    *,
    fair: bool = True,
    method: str = "auto",
) -> AttractorResult:
    r"""The system's (fair) attractor inside ``allowed``.

    .. math:: \mu Y.\; T \cup \{p \in A : \exists c \in \mathrm{ch}(p)\;\forall e \in c:\;
              \mathrm{good}(e) \lor \mathrm{tgt}(e) \in Y\} \cup \text{fairness blocks}

    Parameters
    ----------
    game : ProductGame
    allowed : (P,) bool
        Vertices that may join (the current subgame).
    good : (E,) bool
        Outcome edges that count as reaching the goal.
    target : (P,) bool, optional
        Vertices that are goals themselves (rank 0, no choice needed).
    fair : bool
        Apply the progress-group fairness of the system (default ``True``).
    method : {"auto", "counters"}
        ``"auto"`` uses a compiled breadth-first search when no choice has two distinct
        targets outside the goal and fairness is off or there are no progress groups;
        ``"counters"`` always runs the general counter-based loop.

    Returns
    -------
    AttractorResult
    """
    P, C = game.n_vertices, game.n_choices
    match method:
        case "auto" | "counters":
            pass
        case _:
            raise SolverError(f"unknown attractor method {method!r}; use 'auto' or 'counters'")
    if method == "auto" and not (fair and game.choice_fair.shape[0]) and C:
        fast = _attractor_single_target(game, allowed, good, target)
        if fast is not None:
            return fast
    inY = np.zeros(P, dtype=bool)
    rank = np.full(P, -1, dtype=np.int64)
    choice = np.full(P, -1, dtype=np.int64)
    group = np.full(P, -1, dtype=np.int64)
    bad_cnt = np.bincount(game.edge_choice[~good], minlength=C).astype(np.int64)

    def add(zero_choices: np.ndarray, r: int) -> np.ndarray:
        owners = game.choice_owner[zero_choices]
        keep = allowed[owners] & ~inY[owners]
        owners, zc = owners[keep], zero_choices[keep]
        owners, first = unique_first(owners)
        inY[owners] = True
        rank[owners] = r
        choice[owners] = zc[first]
        return owners

    frontier = add(np.flatnonzero(bad_cnt == 0), 0)
    if target is not None:
        t = np.flatnonzero(target & allowed & ~inY)
        inY[t] = True
        rank[t] = 0
        frontier = unique_ints(np.concatenate([frontier, t]))
    r = 0
    groups = range(game.choice_fair.shape[0]) if fair else range(0)
    while True:
        while frontier.size:
            r += 1
            pos, _ = ragged_gather(game.in_ptr, frontier)
            e = game.in_edge[pos]
            e = e[~good[e]]
            if e.size == 0:
                break
            ch, k = unique_counts(game.edge_choice[e])
            bad_cnt[ch] -= k
            frontier = add(ch[bad_cnt[ch] == 0], r)
        added = False
        for g in groups:
            cand = allowed & ~inY
            cand &= np.bincount(
                game.choice_owner[game.choice_fair[g]], minlength=P
            ).astype(bool)
            if not cand.any():
                continue
            X, xc = _fair_block(game, g, cand, inY, good)
            if X.size:
                r += 1
                inY[X] = True
                rank[X] = r
                choice[X] = xc
                group[X] = g
                frontier = X
                added = True
                break
        if not added:
            break
    for arr in (inY, rank, choice, group):
        arr.flags.writeable = False
    return AttractorResult(inside=inY, rank=rank, choice=choice, group=group)


def _attractor_single_target(game: ProductGame, allowed, good, target):
    """Attractor when no choice has two distinct targets outside the goal (else ``None``).

    Then a choice is decided by one vertex, the attractor is backward reachability from the
    goal, and SciPy's compiled breadth-first search computes it in one call; ranks (the
    breadth-first depth) come from the search tree by pointer jumping. Same result as the
    counter-based loop (which handles the general case and fairness).
    """
    P = game.n_vertices
    ng = ~good
    t_min, _ = game.choice_min_max(np.where(ng, game.edge_target, P + 1), 0, 0)
    _, t_max = game.choice_min_max(np.where(ng, game.edge_target, -1), 0, 0)
    has_ng = t_max >= 0
    if (has_ng & (t_min != t_max)).any():
        return None
    owner = game.choice_owner
    live = allowed[owner]
    tgt = np.where(has_ng, t_max, P)  # P is the super-source (the goal)
    use = live & (~has_ng | allowed[np.minimum(tgt, P - 1)])
    src = tgt[use]
    dst = owner[use]
    if target is not None:
        t = np.flatnonzero(target & allowed)
        src = np.concatenate([src, np.full(t.size, P)])
        dst = np.concatenate([dst, t])
    graph = sp.csr_array((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(P + 1, P + 1))
    order, pred = breadth_first_order(graph, P, directed=True, return_predecessors=True)
    inY = np.zeros(P, dtype=bool)
    inY[order[order < P]] = True
    # depth by pointer jumping over the search tree (the super-source has depth 0)
    par = np.append(np.where(inY, pred[:P], P), P)
    depth = np.append(inY.astype(np.int64), 0)  # invariant: depth[v] = hops from v to par[v]
    while (par != P).any():
        depth = depth + depth[par]
        par = par[par]
    rank = np.where(inY, depth[:P] - 1, -1)
    choice = np.full(P, -1, dtype=np.int64)
    tmask = np.zeros(P, dtype=bool) if target is None else (target & allowed)
    cand = np.flatnonzero(use & inY[owner] & ~tmask[owner])
    pp = pred[owner[cand]]
    match = np.where(has_ng[cand], tgt[cand] == pp, pp == P)
    cand = cand[match]  # sorted, hence grouped by owner: keep the first of each run
    o = owner[cand]
    first = np.concatenate(([True], o[1:] != o[:-1])) if o.size else np.zeros(0, bool)
    choice[o[first]] = cand[first]
    group = np.full(P, -1, dtype=np.int64)
    for arr in (inY, rank, choice, group):
        arr.flags.writeable = False
    return AttractorResult(inside=inY, rank=rank, choice=choice, group=group)


def _has_choice(game: ProductGame) -> np.ndarray:
    return np.diff(game.choice_ptr) > 0


def doomed(game: ProductGame) -> np.ndarray:
    """Vertices from which the environment forces a dead vertex (no choice) in finitely many steps.

    A finite run is losing whatever the fairness assumption says, so these vertices lose
    every objective; removing them first saves the fixpoints a round.

    Parameters
    ----------
    game : ProductGame
        The arena.

    Returns
    -------
    numpy.ndarray of bool, shape (P,)
        True for doomed vertices.
    """
    live = np.diff(game.choice_ptr).astype(np.int64)
    bad = live == 0
    spoiled = np.zeros(game.n_choices, dtype=bool)
    frontier = np.flatnonzero(bad)
    while frontier.size:
        pos, _ = ragged_gather(game.in_ptr, frontier)
        ch = unique_ints(game.edge_choice[game.in_edge[pos]])
        ch = ch[~spoiled[ch]]
        spoiled[ch] = True
        o, k = unique_counts(game.choice_owner[ch])
        live[o] -= k
        o = o[(live[o] == 0) & ~bad[o]]
        bad[o] = True
        frontier = o
    return bad


def _mark_bits(game: ProductGame) -> tuple[np.ndarray, int]:
    """Per-edge mark bitmask; with zero marks every edge off the sink carries mark 0."""
    if game.n_marks == 0:
        bits = (game.vertex_aut[game.edge_target] != game.sink).astype(np.int64)
        return bits, 1
    return game.edge_acc, game.n_marks


# ---------------------------------------------------------------------- objectives


def solve_generalized_buchi(game: ProductGame, *, fair: bool = True) -> GameSolution:
    r"""Solve a generalized Büchi game (transition-based marks) by the nested fixpoint.

    .. math:: Z = \nu Z.\, \bigcap_{i} \mu Y.\, \mathrm{CPre}(\{e : i \in M(e),\ \mathrm{tgt}(e)\in Z\} \cup Y)

    with the fairness blocks of the progress groups inside each attractor. Edges into the
    automaton's rejecting sink carry no marks.

    Parameters
    ----------
    game : ProductGame
        A generalized Büchi arena.
    fair : bool
        Honour the system's progress groups.

    Returns
    -------
    GameSolution
        ``kind = "generalized_buchi"``, with one attractor and progress-edge mask per mark.
    """
    if game.parity:
        raise SolverError("solve_generalized_buchi needs a generalized Büchi game, got parity")
    bits, k = _mark_bits(game)
    has = [((bits >> i) & 1).astype(bool) for i in range(k)]
    Z = ~doomed(game)
    while True:
        atts, goods = [], []
        Znew = Z.copy()
        for i in range(k):
            good = has[i] & Z[game.edge_target]
            a = attractor(game, Z, good, fair=fair)
            atts.append(a)
            goods.append(good)
            Znew &= a.inside
            if not Znew.any():
                break
        if np.array_equal(Znew, Z):
            break
        Z = Znew
    Z.flags.writeable = False
    return GameSolution(game=game, winning=Z, kind="generalized_buchi", attractors=tuple(atts), good=tuple(goods))


def solve_buchi(game: ProductGame, *, fair: bool = True) -> GameSolution:
    """Solve a Büchi game (one mark): the generalized Büchi fixpoint with one set.

    Parameters
    ----------
    game : ProductGame
        A generalized Büchi arena with at most one mark.
    fair : bool
        Honour the system's progress groups.

    Returns
    -------
    GameSolution
        As :func:`solve_generalized_buchi`.
    """
    if game.parity or game.n_marks > 1:
        raise SolverError(f"solve_buchi needs at most one Büchi mark, got {game.n_marks}")
    return solve_generalized_buchi(game, fair=fair)


def solve_safety(game: ProductGame, safe: np.ndarray | None = None, *, fair: bool = True) -> np.ndarray:
    r"""Vertices from which the system keeps the run in ``safe`` forever (or violates fairness).

    ``safe`` defaults to the vertices off the automaton's rejecting sink.
    :math:`\nu Z.\, \mu Y.\, \mathrm{CPre}(Z \text{ via any edge}) \cup \ldots` reduces to
    the Büchi fixpoint where every edge into ``safe`` is accepting.

    Parameters
    ----------
    game : ProductGame
        The arena.
    safe : numpy.ndarray of bool, shape (P,), optional
        Vertices to stay in.
    fair : bool
        Honour the system's progress groups.

    Returns
    -------
    numpy.ndarray of bool, shape (P,)
        The winning vertices.
    """
    if safe is None:
        safe = game.vertex_aut != game.sink
    Z = ~doomed(game) & safe
    while True:
        good = Z[game.edge_target]
        a = attractor(game, Z, good, fair=fair)
        Znew = Z & a.inside
        if np.array_equal(Znew, Z):
            return Z
        Z = Znew


def solve_reachability(game: ProductGame, target: np.ndarray, *, fair: bool = True) -> AttractorResult:
    """Vertices from which the system forces a visit to ``target`` vertices (fair attractor).

    Parameters
    ----------
    game : ProductGame
        The arena.
    target : numpy.ndarray of bool, shape (P,)
        Vertices to reach.
    fair : bool
        Honour the system's progress groups.

    Returns
    -------
    AttractorResult
        The attractor, its ranks and its choices.
    """
    no_edges = np.zeros(game.n_edges, dtype=bool)
    return attractor(game, np.ones(game.n_vertices, dtype=bool), no_edges, target=target, fair=fair)


# ---------------------------------------------------------------------- parity (Zielonka)


@dataclass(frozen=True, eq=False)
class _Graph:
    n: int
    succ_ptr: np.ndarray
    succ: np.ndarray
    pred_ptr: np.ndarray
    pred: np.ndarray
    owner: np.ndarray  # 0 system, 1 environment
    prio: np.ndarray


def _parity_graph(P, choice_owner, edge_choice, edge_target, edge_acc, K) -> _Graph:
    """Vertices: P (system), C choices (environment), landing (target, priority) pairs (environment).

    Priorities ``0..K-1`` sit on landing vertices; every play passes one per step, so the
    neutral priority given to the other vertices never decides a play.
    """
    C = choice_owner.size
    lcode = edge_target * K + edge_acc
    ucode, linv = np.unique(lcode, return_inverse=True)
    L = ucode.size
    n = P + C + L
    src = np.concatenate([choice_owner, P + edge_choice, P + C + np.arange(L)])
    dst = np.concatenate([P + np.arange(C), P + C + linv, ucode // K])
    pair = unique_ints(src * n + dst)
    src, dst = pair // n, pair % n
    succ_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=succ_ptr[1:])
    order = np.argsort(dst, kind="stable")
    pred = src[order]
    pred_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(dst, minlength=n), out=pred_ptr[1:])
    owner = np.ones(n, dtype=np.int8)
    owner[:P] = 0
    prio = np.full(n, K + 1, dtype=np.int64)
    prio[P + C :] = ucode % K
    return _Graph(n, succ_ptr, dst, pred_ptr, pred, owner, prio)


@dataclass(frozen=True, eq=False)
class FairParity:
    r"""Parity with progress groups, reduced to parity on an extended arena.

    For each group :math:`g` in turn, :math:`\mathrm{Par} \lor \Diamond\Box B_g` becomes a
    parity condition by remembering :math:`r_g`, the least priority seen since the last step
    outside the group (``top`` = none): a step inside the group emits the even priority
    ``N`` (least significant) and folds its priority into :math:`r_g`; a step outside emits
    :math:`\min(r_g, x)` and resets :math:`r_g`. If the run eventually stays in the group,
    only ``N`` is seen infinitely often (even: winning); otherwise every priority of the
    original run is accounted for at the next step outside the group, so the least one seen
    infinitely often is unchanged. Iterating over the groups handles their disjunction.

    Attributes
    ----------
    N, top : int
        The emitted even priority and the "none" value of :math:`r_g`.
    index : dict
        ``(vertex, r tuple) -> extended vertex``.
    choice : (n_ext,) int64
        Winning choice (an original choice index) per extended vertex, ``-1`` if losing.
    winning : (n_ext,) bool
    """

    N: int
    top: int
    index: dict
    choice: np.ndarray
    winning: np.ndarray

    def update(self, r: tuple, in_group: tuple, x: int) -> tuple[tuple, int]:
        """New ``r`` and the emitted priority after a step of priority ``x``.

        Parameters
        ----------
        r : tuple of int
            The least priority r_g seen per group since its last step outside it (``top``: none).
        in_group : tuple of bool
            Per group, whether the step stays inside it.
        x : int
            The step's priority.

        Returns
        -------
        tuple of (tuple of int, int)
            The new ``r`` and the priority the extended arena emits.
        """
        out = []
        for rg, b in zip(r, in_group, strict=True):
            if b:
                out.append(min(rg, x))
                x = self.N
            else:
                x = min(rg, x)
                out.append(self.top)
        return tuple(out), x


def _solve_fair_parity(game: ProductGame) -> tuple[np.ndarray, FairParity]:
    K = game.n_marks
    N = K + (K % 2)
    top = N + 1
    G = game.choice_fair.shape[0]
    fp = FairParity(N=N, top=top, index={}, choice=np.zeros(0, np.int64), winning=np.zeros(0, bool))  # for update()
    fair_T = game.choice_fair.T
    index: dict[tuple[int, tuple], int] = {}
    ext_p: list[int] = []
    todo: list[int] = []

    def vid(p, r):
        i = index.get((p, r))
        if i is None:
            i = index[(p, r)] = len(ext_p)
            ext_p.append(p)
            todo.append(i)
        return i

    start = (top,) * G
    ext_r: dict[int, tuple] = {}
    for p in game.initial_vertex.tolist():
        ext_r[vid(p, start)] = start
    c_owner, c_orig, e_choice, e_target, e_acc = [], [], [], [], []
    while todo:
        i = todo.pop()
        p, r = ext_p[i], ext_r[i]
        for c in range(int(game.choice_ptr[p]), int(game.choice_ptr[p + 1])):
            b = tuple(bool(x) for x in fair_T[c])
            ci = len(c_owner)
            c_owner.append(i)
            c_orig.append(c)
            for e in range(int(game.edge_ptr[c]), int(game.edge_ptr[c + 1])):
                r2, x = fp.update(r, b, int(game.edge_acc[e]))
                j = vid(int(game.edge_target[e]), r2)
                ext_r.setdefault(j, r2)
                e_choice.append(ci)
                e_target.append(j)
                e_acc.append(x)
    n_ext = len(ext_p)
    co = np.array(c_owner, dtype=np.int64)
    order = np.argsort(co, kind="stable")  # choices grouped by owner
    rank_of = np.empty_like(order)
    rank_of[order] = np.arange(order.size)
    co = co[order]
    corig = np.array(c_orig, dtype=np.int64)[order]
    ec = rank_of[np.array(e_choice, dtype=np.int64)] if e_choice else np.zeros(0, np.int64)
    et = np.array(e_target, dtype=np.int64)
    ea = np.array(e_acc, dtype=np.int64)
    graph = _parity_graph(n_ext, co, ec, et, ea, top)
    has = np.bincount(co, minlength=n_ext) > 0
    dead = np.zeros(graph.n, dtype=bool)
    dead[:n_ext] = ~has
    lose, _ = _attr2(graph, np.ones(graph.n, bool), dead, 1)
    W0, _, s0 = _zielonka(graph, ~lose)
    win = W0[:n_ext].copy()
    choice = np.where(win, s0[:n_ext] - n_ext, -1)
    choice = np.where(choice >= 0, corig[np.maximum(choice, 0)], -1)
    winning = np.zeros(game.n_vertices, dtype=bool)
    for (p, r), i in index.items():
        if r == start and win[i]:
            winning[p] = True
    return winning, FairParity(N=N, top=top, index=dict(index), choice=choice, winning=win)


def _attr2(G: _Graph, sub: np.ndarray, target: np.ndarray, player: int):
    """Attractor of ``player`` to ``target`` inside ``sub``; returns (mask, strategy)."""
    A = target & sub
    strat = np.full(G.n, -1, dtype=np.int64)
    # out-degree inside sub
    src_all = np.repeat(np.arange(G.n), np.diff(G.succ_ptr))
    inside = sub[src_all] & sub[G.succ]
    deg = np.bincount(src_all[inside], minlength=G.n)
    frontier = np.flatnonzero(A)
    while frontier.size:
        pos, own = ragged_gather(G.pred_ptr, frontier, True)
        pv = G.pred[pos]
        tv = frontier[own]
        keep = sub[pv] & ~A[pv]
        pv, tv = pv[keep], tv[keep]
        mine = G.owner[pv] == player
        mv, mt = pv[mine], tv[mine]
        mv, first = unique_first(mv)
        strat[mv] = mt[first]
        ov, k = unique_counts(pv[~mine])
        deg[ov] -= k
        ov = ov[deg[ov] == 0]
        new = unique_ints(np.concatenate([mv, ov]))
        A[new] = True
        frontier = new
    return A, strat


def _zielonka(G: _Graph, sub: np.ndarray):
    """Return (W0, W1, s0): winning regions in ``sub`` and player 0's strategy on W0."""
    s0 = np.full(G.n, -1, dtype=np.int64)
    if not sub.any():
        return np.zeros(G.n, bool), np.zeros(G.n, bool), s0
    d = int(G.prio[sub].min())
    i = d % 2
    T = sub & (G.prio == d)
    A, sA = _attr2(G, sub, T, i)
    W0p, W1p, s0p = _zielonka(G, sub & ~A)
    opp = W1p if i == 0 else W0p
    if not opp.any():
        if i == 0:
            W0 = sub.copy()
            s0 = s0p.copy()
            a_only = A & ~T & (G.owner == 0)
            s0[a_only] = sA[a_only]
            for v in np.flatnonzero(T & (G.owner == 0)):
                nb = G.succ[G.succ_ptr[v] : G.succ_ptr[v + 1]]
                nb = nb[sub[nb]]
                s0[v] = nb[0]
            return W0, np.zeros(G.n, bool), s0
        return np.zeros(G.n, bool), sub.copy(), s0
    B, sB = _attr2(G, sub, opp, 1 - i)
    W0pp, W1pp, s0pp = _zielonka(G, sub & ~B)
    if i == 0:  # the environment wins B
        return W0pp, W1pp | B, s0pp
    s0 = s0pp.copy()
    s0[W0p] = s0p[W0p]
    b_only = B & ~W0p & (G.owner == 0)
    s0[b_only] = sB[b_only]
    return W0pp | B, W1pp, s0


def solve_parity(game: ProductGame, *, fair: bool = True) -> GameSolution:
    """Solve a min-even parity game by Zielonka's algorithm (priorities on landing vertices).

    Parameters
    ----------
    game : ProductGame
        A min-even parity arena.
    fair : bool
        Honour the system's progress groups (then solved on :class:`FairParity`'s arena).

    Returns
    -------
    GameSolution
        ``kind = "parity"`` with ``parity_choice``, or ``"fair_parity"`` with ``fair_parity``.

    Raises
    ------
    SolverError
        If ``game`` is not a parity game.
    """
    if not game.parity:
        raise SolverError("solve_parity needs a parity game")
    if fair and game.choice_fair.shape[0]:
        winning, fp = _solve_fair_parity(game)
        winning.flags.writeable = False
        return GameSolution(game=game, winning=winning, kind="fair_parity", fair_parity=fp)
    P = game.n_vertices
    G = _parity_graph(P, game.choice_owner, game.edge_choice, game.edge_target, game.edge_acc, game.n_marks + 1)
    # Dead system vertices (no choice) lose; so does everything the environment forces there.
    dead = np.zeros(G.n, dtype=bool)
    dead[:P] = ~_has_choice(game)
    lose, _ = _attr2(G, np.ones(G.n, bool), dead, 1)
    W0, _, s0 = _zielonka(G, ~lose)
    winning = W0[:P].copy()
    choice = np.where(winning, s0[:P] - P, -1)
    if (choice[winning] < 0).any():
        raise SolverError("internal error: Zielonka left a winning vertex without a move")
    winning.flags.writeable = False
    choice.flags.writeable = False
    return GameSolution(game=game, winning=winning, kind="parity", parity_choice=choice)


def solve(game: ProductGame, *, fair: bool = True) -> GameSolution:
    """Solve by the game's acceptance: generalized Büchi fixpoint or Zielonka's parity.

    Parameters
    ----------
    game : ProductGame
        The arena.
    fair : bool
        Honour the system's progress groups (the environment must be fair).

    Returns
    -------
    GameSolution
        The winning region and what a policy needs.
    """
    if game.parity:
        return solve_parity(game, fair=fair)
    return solve_generalized_buchi(game, fair=fair)
