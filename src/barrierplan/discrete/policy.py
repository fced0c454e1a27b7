r"""Finite-memory, label-observing policies (paper, Section II-D; docs/formats.md).

A policy :math:`\pi = (\pi_\mathbb{U}, \pi_\mathbb{M}, \mathbb{M}, m_0)` here also observes
the label sets that actually occur (the hybrid controller of Theorem 1 sees
:math:`x(t)`, hence the labels): ``decide`` maps ``(m, s)`` to ``(u, m')`` at each decision
point, ``observe`` maps ``(m, L)`` to ``m'`` for each label set ``L`` seen during a step.

Table form (for a jitted controller)
------------------------------------
With ``M`` memory states, ``S`` system states and the indexed label sets ``label_sets``:

- ``decide_input[m, s]`` : int32, the input index to apply (``-1``: undefined),
- ``decide_memory[m, s]`` : int32, the memory after deciding (``-1``: undefined),
- ``observe_memory[m, l]`` : int32, the memory after observing ``label_sets[l]``
  (``-1``: undefined).

All three are read-only; memory ``initial_memory`` starts every run.

Synthesized memory (what the indices mean): memory ``m = q * k + j`` (``memory_info[m] =
(q, j, 0)``) — the deterministic automaton's state ``q`` (the policy tracks it exactly from
the observed letters) and the index ``j`` of the generalized Büchi mark being chased
(``k`` marks; ``k = 1`` for Büchi and parity). ``decide`` never changes the memory;
``observe`` reads a letter and advances ``j`` past the marks that letter carries.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from barrierplan.errors import SolverError, TransitionSystemError, shown

from .game import ProductGame, ragged_gather, unique_ints
from .solvers import AttractorResult, GameSolution
from .transition_system import TransitionSystem

__all__ = ["Policy", "extract_policy", "reachable_states"]

_KEYS = {"memory", "initial_memory", "decide", "observe"}


@dataclass(frozen=True, eq=False)
class Policy:
    """A finite-memory policy that observes label sets (see the module docstring).

    Attributes
    ----------
    memory : tuple of str
        Memory state names.
    initial_memory : int
    states, inputs : tuple of str
        The transition system's names (indices of the tables refer to them).
    label_sets : tuple of frozenset of str
        The indexed label sets of ``observe_memory``'s second axis.
    decide_input, decide_memory : (M, S) int32
    observe_memory : (M, len(label_sets)) int32
    memory_info : tuple or None
        ``(q, j, 0)`` per memory state for synthesized policies, ``None`` when read from JSON.
    """

    memory: tuple[str, ...]
    initial_memory: int
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    label_sets: tuple[frozenset[str], ...]
    decide_input: np.ndarray
    decide_memory: np.ndarray
    observe_memory: np.ndarray
    memory_info: tuple | None = None

    def __post_init__(self):
        M, S, NL = len(self.memory), len(self.states), len(self.label_sets)
        for name, arr, shape in (
            ("decide_input", self.decide_input, (M, S)),
            ("decide_memory", self.decide_memory, (M, S)),
            ("observe_memory", self.observe_memory, (M, NL)),
        ):
            a = np.array(arr, dtype=np.int32)
            if a.shape != shape:
                raise TransitionSystemError(f"policy table {name} has shape {a.shape}, expected {shape}")
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        if not (0 <= self.initial_memory < M):
            raise TransitionSystemError("policy initial memory out of range")

    @property
    def label_index(self) -> Mapping[frozenset[str], int]:
        """Map from each indexed label set to its column of ``observe_memory``."""
        return {L: i for i, L in enumerate(self.label_sets)}

    def decide(self, m: int, s: int) -> tuple[int, int] | None:
        """``(u, m')`` at a decision point, ``None`` if undefined.

        Parameters
        ----------
        m : int
            Memory state index.
        s : int
            Transition-system state index (a decision point).

        Returns
        -------
        tuple of (int, int) or None
            Input index u and the next memory index m'.
        """
        u = int(self.decide_input[m, s])
        return None if u < 0 else (u, int(self.decide_memory[m, s]))

    def observe(self, m: int, label: frozenset[str]) -> int | None:
        """Memory after observing ``label`` (``None`` if undefined).

        Parameters
        ----------
        m : int
            Memory state index.
        label : frozenset of str
            The label set observed.

        Returns
        -------
        int or None
            The next memory index.
        """
        li = self.label_index.get(frozenset(label))
        if li is None:
            return None
        m2 = int(self.observe_memory[m, li])
        return None if m2 < 0 else m2

    @property
    def n_memory(self) -> int:
        """The number of memory states M."""
        return len(self.memory)

    def to_dict(self) -> dict:
        """docs/formats.md's policy JSON object.

        Returns
        -------
        dict
            ``memory``, ``initial_memory``, ``decide`` and ``observe``, by name.
        """
        decide = [
            [self.memory[m], self.states[s], self.inputs[int(self.decide_input[m, s])], self.memory[int(self.decide_memory[m, s])]]
            for m, s in zip(*np.nonzero(self.decide_input >= 0), strict=True)
        ]
        observe = [
            [self.memory[m], sorted(self.label_sets[li]), self.memory[int(self.observe_memory[m, li])]]
            for m, li in zip(*np.nonzero(self.observe_memory >= 0), strict=True)
        ]
        return {
            "memory": list(self.memory),
            "initial_memory": self.memory[self.initial_memory],
            "decide": decide,
            "observe": observe,
        }

    @classmethod
    def from_dict(cls, data: Mapping, system: TransitionSystem) -> Policy:
        """Read docs/formats.md's policy JSON for ``system`` (names must match it).

        Parameters
        ----------
        data : Mapping
            The parsed JSON object.
        system : TransitionSystem
            The system the policy is for; its state, input and label names index the tables.

        Returns
        -------
        Policy
            With ``memory_info`` None.

        Raises
        ------
        TransitionSystemError
            On unknown keys, names, duplicate or conflicting entries.
        """
        if not isinstance(data, Mapping):
            raise TransitionSystemError(f"a policy is a JSON object, got {type(data).__name__}")
        unknown = set(data) - _KEYS
        missing = _KEYS - set(data)
        if unknown or missing:
            raise TransitionSystemError(
                f"policy keys must be exactly {sorted(_KEYS)}; unknown {sorted(unknown)}, missing {sorted(missing)}"
            )
        mem = data["memory"]
        if not isinstance(mem, list) or not mem or not all(isinstance(m, str) for m in mem):
            raise TransitionSystemError(
                f"policy 'memory' must be a non-empty list of names, got {shown(mem)}"
            )
        midx = {m: i for i, m in enumerate(mem)}
        if len(midx) != len(mem):
            raise TransitionSystemError("policy 'memory' has duplicate names")
        if not isinstance(data["initial_memory"], str) or data["initial_memory"] not in midx:
            raise TransitionSystemError(
                f"policy initial_memory {shown(data['initial_memory'])} is not in 'memory'"
            )
        for key in ("decide", "observe"):
            if not isinstance(data[key], list):
                raise TransitionSystemError(
                    f"policy '{key}' must be a list of entries, got {shown(data[key])}"
                )
        for e in data["decide"]:
            if not (isinstance(e, list) and len(e) == 4 and all(isinstance(x, str) for x in e)):
                raise TransitionSystemError(
                    f"policy decide entry {shown(e)} must be [memory, state, input, memory] (names)"
                )
        for e in data["observe"]:
            if not (
                isinstance(e, list)
                and len(e) == 3
                and isinstance(e[0], str)
                and isinstance(e[2], str)
                and isinstance(e[1], list)
                and all(isinstance(p, str) for p in e[1])
            ):
                raise TransitionSystemError(
                    f"policy observe entry {shown(e)} must be [memory, [proposition names...], memory]"
                )
        sidx, uidx = system.state_index, system.input_index
        labels = list(system.label_sets)
        for e in data["observe"]:
            L = frozenset(e[1])
            if L not in labels:
                labels.append(L)
        lidx = {L: i for i, L in enumerate(labels)}
        M, S = len(mem), system.n_states
        di = np.full((M, S), -1, np.int32)
        dm = np.full((M, S), -1, np.int32)
        om = np.full((M, len(labels)), -1, np.int32)

        def mem_of(name, where):
            if name not in midx:
                raise TransitionSystemError(f"policy {where}: unknown memory {shown(name)}")
            return midx[name]

        for e in data["decide"]:
            m, s, u, m2 = e
            if s not in sidx:
                raise TransitionSystemError(f"policy decide entry {shown(e)}: unknown state {shown(s)}")
            if u not in uidx:
                raise TransitionSystemError(f"policy decide entry {shown(e)}: unknown input {shown(u)}")
            a, b = mem_of(m, "decide"), mem_of(m2, "decide")
            if di[a, sidx[s]] >= 0 and (di[a, sidx[s]], dm[a, sidx[s]]) != (uidx[u], b):
                raise TransitionSystemError(f"policy decide has conflicting entries for ({shown(m)}, {shown(s)})")
            di[a, sidx[s]], dm[a, sidx[s]] = uidx[u], b
        for e in data["observe"]:
            m, L, m2 = e
            a, b = mem_of(m, "observe"), mem_of(m2, "observe")
            li = lidx[frozenset(L)]
            if om[a, li] >= 0 and om[a, li] != b:
                raise TransitionSystemError(f"policy observe has conflicting entries for ({shown(m)}, {shown(sorted(L))})")
            om[a, li] = b
        return cls(
            memory=tuple(mem),
            initial_memory=midx[data["initial_memory"]],
            states=system.states,
            inputs=system.inputs,
            label_sets=tuple(labels),
            decide_input=di,
            decide_memory=dm,
            observe_memory=om,
        )


# ---------------------------------------------------------------------- extraction


def _timed_choice(game: ProductGame, att: AttractorResult, good: np.ndarray) -> np.ndarray:
    r"""Per vertex, the choice minimizing the worst-case time to the next good edge.

    The min-max shortest-path game of the paper's Section III-D ("time-to-reach"):
    :math:`V(p) = \min_c \big(d(c) + \max_{e \in c} [\,0 \text{ if good}(e) \text{ else } V(\mathrm{tgt}(e))]\big)`,
    solved by label-correcting value iteration from :math:`V = \infty` that only revisits
    the choices entering vertices whose value just dropped (durations are positive, so it
    converges). Vertices added by fairness blocks keep their attractor choice (their time
    is unbounded), and so does every vertex whose value stays infinite.
    """
    P = game.n_vertices
    if game.n_choices == 0:
        return att.choice
    ok = att.inside & (att.group < 0)
    dur = game.choice_duration
    fast = _timed_choice_dijkstra(game, ok, good, dur, att.choice)
    if fast is not None:
        return fast
    V = np.full(P, np.inf)
    best = att.choice.copy()

    def relax(ch):  # ch: sorted unique choices, hence grouped by owner
        pos, _ = ragged_gather(game.edge_ptr, ch)
        counts = game.edge_ptr[ch + 1] - game.edge_ptr[ch]
        ev = np.where(good[pos], 0.0, V[game.edge_target[pos]])
        cv = dur[ch] + np.maximum.reduceat(ev, np.cumsum(counts) - counts)
        owners = game.choice_owner[ch]
        keep = ok[owners] & np.isfinite(cv)
        ch, cv, owners = ch[keep], cv[keep], owners[keep]
        if ch.size == 0:
            return ch
        seg = np.flatnonzero(np.concatenate(([True], owners[1:] != owners[:-1])))
        segmin = np.minimum.reduceat(cv, seg)
        seg_len = np.diff(np.append(seg, ch.size))
        idx = np.flatnonzero(cv == np.repeat(segmin, seg_len))
        sid = np.repeat(np.arange(seg.size), seg_len)[idx]
        first = idx[np.concatenate(([True], sid[1:] != sid[:-1]))]
        o = owners[first]
        better = cv[first] < V[o]
        o, first = o[better], first[better]
        V[o] = cv[first]
        best[o] = ch[first]
        return o

    # Start from the choices with a good edge.
    start = unique_ints(game.edge_choice[np.flatnonzero(good)])
    changed = relax(start)
    while changed.size:
        pos, _ = ragged_gather(game.in_ptr, changed)
        e = game.in_edge[pos]
        changed = relax(unique_ints(game.edge_choice[e[~good[e]]]))
    return best


def _timed_choice_dijkstra(game, ok, good, dur, fallback):
    """Fast path of the time-to-reach game when no choice has two distinct non-good targets.

    Then the environment has no real choice in timing (max over one value) and the game
    is a shortest-path problem towards the good edges: Dijkstra (SciPy, compiled) on the
    reversed graph from a super-source. Returns ``None`` when the condition fails.
    """
    P = game.n_vertices
    ng = ~good
    t_min, _ = game.choice_min_max(np.where(ng, game.edge_target, P + 1), 0, 0)
    _, t_max = game.choice_min_max(np.where(ng, game.edge_target, -1), 0, 0)
    has_ng = t_max >= 0
    if (has_ng & (t_min != t_max)).any():
        return None
    owner = game.choice_owner
    live = ok[owner]
    # reversed edges target -> owner (weight: duration); super-source P -> owner for all-good choices
    tgt = np.where(has_ng, t_max, P)
    step = live & ok[np.minimum(tgt, P - 1)] & has_ng | (live & ~has_ng)
    if not step.any():
        return fallback
    # rows by owner (choices are grouped by owner, so no sort), columns the targets
    own_s, tgt_s, w = owner[step], tgt[step], dur[step]
    # one super-source edge per owner: the quickest of its all-good choices
    direct = tgt_s == P
    if direct.any():
        od, wd = own_s[direct], w[direct]
        runs = np.flatnonzero(np.concatenate(([True], od[1:] != od[:-1])))
        wd = np.minimum.reduceat(wd, runs)
        keep = ~direct
        keep[np.flatnonzero(direct)[runs]] = True
        w = w.copy()
        w[np.flatnonzero(direct)[runs]] = wd
        own_s, tgt_s, w = own_s[keep], tgt_s[keep], w[keep]
    indptr = np.zeros(P + 2, dtype=np.int64)
    np.cumsum(np.bincount(own_s, minlength=P + 1), out=indptr[1:])
    fwd = sp.csr_array((w, tgt_s, indptr), shape=(P + 1, P + 1))
    fwd.sort_indices()
    ind = fwd.indices
    row_of = np.repeat(np.arange(P + 1), np.diff(fwd.indptr))
    if ((ind[1:] == ind[:-1]) & (row_of[1:] == row_of[:-1])).any():
        # parallel choices to the same target: keep the shortest (SciPy would add them)
        key = tgt_s * (P + 1) + own_s
        order = np.argsort(key)
        key, w = key[order], w[order]
        first = np.flatnonzero(np.concatenate(([True], key[1:] != key[:-1])))
        wmin = np.minimum.reduceat(w, first)
        key = key[first]
        graph = sp.csr_array((wmin, (key // (P + 1), key % (P + 1))), shape=(P + 1, P + 1))
    else:
        graph = fwd.T.tocsr()
    V = dijkstra(graph, directed=True, indices=P)[:P]
    cv = np.where(has_ng, V[np.where(has_ng, t_max, 0)], 0.0) + dur
    cv[~live] = np.inf
    best = fallback.copy()
    # V(p) is the least choice value (Bellman); take the first optimal choice of each owner
    hit = np.flatnonzero(np.isfinite(cv) & (cv == V[owner]))
    o = owner[hit]
    first = np.concatenate(([True], o[1:] != o[:-1])) if o.size else np.zeros(0, bool)
    best[o[first]] = hit[first]
    return best


def extract_policy(solution: GameSolution) -> Policy:
    """Build a policy winning from every winning state of ``solution``.

    Memory is ``(q, j)``: the deterministic automaton's state (tracked exactly through
    ``observe``) and the index of the generalized Büchi mark being chased, advanced by
    ``observe`` as soon as a letter carries that mark. Decisions are defined for every
    winning vertex and every ``j`` (the attractors are computed inside the winning region,
    so each equals it and the closed loop never leaves it). Among winning moves the policy
    takes the one that reaches the next acceptance mark in the fewest steps, or in the least
    worst-case time when the system has durations (paper, Section III-D).

    Parameters
    ----------
    solution : GameSolution
        A solved product game (generalized Büchi, parity or fair parity).

    Returns
    -------
    Policy
        Memory states named by (q, j), ``memory_info`` set.
    """
    game = solution.game
    system = game.system
    S, Q = system.n_states, game.n_aut
    if solution.kind == "fair_parity":
        return _fair_parity_policy(solution)
    if solution.kind == "parity":
        k = 1
        best = solution.parity_choice[None, :]
    else:
        k = len(solution.attractors)
        timed = system.durations is not None
        best = np.stack(
            [
                _timed_choice(game, a, g) if timed else a.choice
                for a, g in zip(solution.attractors, solution.good, strict=True)
            ]
        )
    Z = solution.winning
    M = Q * k  # memory index q * k + j

    di = np.full((M, S), -1, np.int32)
    p = np.flatnonzero(Z)
    c = best[:, p]  # (k, |Z|)
    if (c < 0).any():
        raise SolverError("internal error: a winning vertex has no winning move")
    q, s = game.vertex_aut[p], game.vertex_state[p]
    for j in range(k):
        di[q * k + j, s] = game.choice_input[c[j]]
    dmem = np.where(di >= 0, np.arange(M, dtype=np.int32)[:, None], -1).astype(np.int32)

    label_sets = system.label_sets
    aps = frozenset(game.automaton.aps)
    om = np.full((M, len(label_sets)), -1, np.int32)
    for qq in range(Q):
        for li, L in enumerate(label_sets):
            q2, acc = game.letter_step(qq, L & aps)
            for j in range(k):
                j2 = j
                if solution.kind != "parity":
                    bits = acc if game.n_marks else int(q2 != game.sink)
                    for _ in range(k):
                        if (bits >> j2) & 1:
                            j2 = (j2 + 1) % k
                        else:
                            break
                om[qq * k + j, li] = q2 * k + j2
    q0 = int(game.vertex_aut[game.initial_vertex[0]]) if game.initial_vertex.size else 0
    return Policy(
        memory=tuple(f"q{qq}_j{j}" for qq in range(Q) for j in range(k)),
        initial_memory=q0 * k,
        states=system.states,
        inputs=system.inputs,
        label_sets=label_sets,
        decide_input=di,
        decide_memory=dmem,
        observe_memory=om,
        memory_info=tuple((qq, j, 0) for qq in range(Q) for j in range(k)),
    )


def _fair_parity_policy(solution: GameSolution) -> Policy:
    """Policy for parity with progress groups (solvers.FairParity): memory ``(q, r, b, x)``.

    ``r`` are the per-group least priorities since leaving the group, ``b`` whether the
    current step's choice stays inside each group, ``x`` the least priority read so far in
    the current step (``None`` before the first letter of a run). ``decide`` folds the last
    step into ``r`` and looks up the extended arena's winning choice; ``observe`` tracks the
    automaton and ``x``. Built by exploring the closed loop from the winning initial states.
    """
    game = solution.game
    system = game.system
    fp = solution.fair_parity
    aps = frozenset(game.automaton.aps)
    G = game.choice_fair.shape[0]
    start_r = (fp.top,) * G
    q0 = int(game.vertex_aut[game.initial_vertex[0]])
    m0 = (q0, start_r, (False,) * G, None)
    mem: dict[tuple, int] = {m0: 0}
    decide: dict[tuple[int, int], tuple[int, int]] = {}
    observe: dict[tuple[int, frozenset], int] = {}
    letters: dict[tuple[int, frozenset], tuple[int, int]] = {}

    def mid(m):
        return mem.setdefault(m, len(mem))

    todo = [(m0, s) for s, v in zip(system.initial, game.initial_vertex, strict=True) if solution.winning[v]]
    seen = set(todo)
    while todo:
        m, s = todo.pop()
        q, r, b, x = m
        r2 = r if x is None else fp.update(r, b, x)[0]
        p = game.vertex_of(s, q)
        i = fp.index.get((p, r2), -1)
        if i < 0 or not fp.winning[i]:
            raise SolverError("internal error: the closed loop left the fair parity winning region")
        c = int(fp.choice[i])
        u = int(game.choice_input[c])
        m1 = (q, r2, tuple(bool(v) for v in game.choice_fair[:, c]), fp.top)
        decide[(mid(m), s)] = (u, mid(m1))
        stack, inside, after = [m1], {m1}, set()
        while stack:
            mm = stack.pop()
            for L in system.labels[s]:
                key = (mm[0], L & aps)
                if key not in letters:
                    letters[key] = game.letter_step(*key)
                q2, pr = letters[key]
                m2 = (q2, mm[1], mm[2], min(mm[3], pr))
                observe[(mid(mm), L)] = mid(m2)
                after.add(m2)
                if m2 not in inside:
                    inside.add(m2)
                    stack.append(m2)
        for t in system.successors(s, u).tolist():
            for m2 in after:
                if (m2, t) not in seen:
                    seen.add((m2, t))
                    todo.append((m2, t))
    M = len(mem)
    label_sets = system.label_sets
    lidx = {L: i for i, L in enumerate(label_sets)}
    di = np.full((M, system.n_states), -1, np.int32)
    dm = np.full((M, system.n_states), -1, np.int32)
    for (a, s), (u, b) in decide.items():
        di[a, s], dm[a, s] = u, b
    om = np.full((M, len(label_sets)), -1, np.int32)
    for (a, L), b in observe.items():
        om[a, lidx[L]] = b
    info = [None] * M
    for m, i in mem.items():
        info[i] = (m[0], 0, 0)
    return Policy(
        memory=tuple(f"m{i}" for i in range(M)),
        initial_memory=0,
        states=system.states,
        inputs=system.inputs,
        label_sets=label_sets,
        decide_input=di,
        decide_memory=dm,
        observe_memory=om,
        memory_info=tuple(info),
    )


def reachable_states(system: TransitionSystem, policy: Policy) -> np.ndarray:
    """Return which states the closed loop of ``policy`` on ``system`` can visit (bool, (S,)).

    The closed loop of docs/formats.md: from each initial state with the initial memory, a
    decision gives (u, m'); while the step runs, any non-empty sequence of the state's label
    sets updates the memory through ``observe``; then any successor of (s, u) is reached.
    Undefined table entries end a branch (the independent model check reports them). This is
    what a controller refining the policy can ever run: the planner certifies exactly these
    states' legs.

    Parameters
    ----------
    system : TransitionSystem
        The abstraction.
    policy : Policy
        A policy for it.

    Returns
    -------
    numpy.ndarray of bool, shape (S,)
        True for the states the closed loop can visit.
    """
    labels = [tuple(ls) for ls in system.labels]
    seen_decision: set[tuple[int, int]] = set()
    todo = [(s, policy.initial_memory) for s in system.initial]
    visited = np.zeros(system.n_states, bool)
    while todo:
        s, m = todo.pop()
        if (s, m) in seen_decision:
            continue
        seen_decision.add((s, m))
        visited[s] = True
        d = policy.decide(m, s)
        if d is None:
            continue
        u, m1 = d
        # memories after one or more observations of the state's label sets
        after: set[int] = set()
        frontier = [m1]
        while frontier:
            nxt = []
            for mm in frontier:
                for L in labels[s]:
                    m2 = policy.observe(mm, L)
                    if m2 is not None and m2 not in after:
                        after.add(m2)
                        nxt.append(m2)
            frontier = nxt
        for t in system.successors(s, u).tolist():
            for m2 in after:
                if (int(t), m2) not in seen_decision:
                    todo.append((int(t), m2))
    return visited
