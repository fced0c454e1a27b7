r"""The product game of a transition system and a deterministic automaton.

Semantics (paper, Sections II-D and II-E; docs/formats.md's closed loop). A game vertex is a
pair :math:`(\xi, q)`: the system is at a decision point in state :math:`\xi` and the
deterministic automaton is in :math:`q`. The system picks an enabled input :math:`\mu`.
The environment then picks

1. any non-empty finite word :math:`w \in h(\xi)^+` (the label sets observed during the
   step, eq. (2)); the automaton reads it, :math:`q \xrightarrow{w} q'`, and the step's
   acceptance is the union of the marks met along the way (generalized Büchi) or the least
   priority met (parity, the most significant one), and
2. any successor :math:`\xi'` of :math:`(\xi, \mu)`.

The set of possible ``(q', acc)`` outcomes of one step is a finite closure over pairs,
computed once per ``(q, h(\xi))`` (a stutter loop inside :math:`h(\xi)` may be repeated any
finite number of times; the pair set is finite, so the closure terminates). Missing
automaton edges go to an explicit rejecting sink. Without progress groups, vertices whose
automaton state is a rejecting sink are not expanded (they get no choices, hence lose);
with progress groups they are, since a run stuck in a group wins even there.

The game is built over reachable vertices only, vectorized with NumPy: vertices ``P``,
*choices* (vertex, input) ``C`` and *outcome edges* (choice, target vertex, acc) ``E``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from barrierplan.errors import SolverError
from barrierplan.ltl.automata import AbstractAutomaton, AcceptanceKind
from barrierplan.ltl.emerson_lei import ZielonkaParity

from .transition_system import TransitionSystem

__all__ = ["ProductGame", "build_game", "step_closure", "ragged_gather", "unique_ints", "unique_counts", "unique_first"]

SINK_PRIORITY = 1


def unique_ints(x: np.ndarray) -> np.ndarray:
    """Sorted unique values of an int array (sort-based; NumPy 2's hash path is slow here).

    Parameters
    ----------
    x : numpy.ndarray of int, shape (n,)
        Values.

    Returns
    -------
    numpy.ndarray of int
        Sorted, distinct.
    """
    if x.size < 2:
        return x.copy()
    xs = np.sort(x)
    keep = np.empty(xs.size, dtype=bool)
    keep[0] = True
    np.not_equal(xs[1:], xs[:-1], out=keep[1:])
    return xs[keep]


def unique_counts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique values and their multiplicities.

    Parameters
    ----------
    x : numpy.ndarray, shape (n,)
        Values (ints).

    Returns
    -------
    tuple of numpy.ndarray
        ``(values, counts)``.
    """
    if x.size == 0:
        return x.copy(), np.zeros(0, dtype=np.int64)
    xs = np.sort(x)
    start = np.flatnonzero(np.concatenate(([True], xs[1:] != xs[:-1])))
    return xs[start], np.diff(np.append(start, xs.size))


def unique_first(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique values and the index of each one's first occurrence.

    Parameters
    ----------
    x : numpy.ndarray, shape (n,)
        Values (ints).

    Returns
    -------
    tuple of numpy.ndarray
        ``(values, first_index)``.
    """
    if x.size == 0:
        return x.copy(), np.zeros(0, dtype=np.int64)
    order = np.argsort(x, kind="stable")
    xs = x[order]
    start = np.concatenate(([True], xs[1:] != xs[:-1]))
    return xs[start], order[start]


def ragged_gather(ptr: np.ndarray, rows: np.ndarray, with_owner: bool = False):
    """Positions ``ptr[r]:ptr[r+1]`` for every ``r`` in ``rows``, concatenated.

    Returns ``(positions, owner)`` where ``owner[i]`` is the index into ``rows`` that
    position ``i`` came from (``None`` unless ``with_owner``). Time linear in the output.

    Parameters
    ----------
    ptr : numpy.ndarray of int, shape (R+1,)
        CSR row pointers.
    rows : numpy.ndarray of int
        Rows to gather, in order.
    with_owner : bool
        Also return each position's row.

    Returns
    -------
    tuple of (numpy.ndarray, numpy.ndarray or None)
        ``(positions, owner)``, int64.
    """
    starts = ptr[rows]
    counts = ptr[rows + 1] - starts
    total = int(counts.sum())
    if total == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, (z if with_owner else None)
    offsets = np.cumsum(counts) - counts
    pos = np.arange(total, dtype=np.int64) + np.repeat(starts - offsets, counts)
    owner = np.repeat(np.arange(rows.size, dtype=np.int64), counts) if with_owner else None
    return pos, owner


def _ragged_product(ptr_a, idx_a, ptr_b, idx_b):
    """For each i, all pairs (a, b) with a in ptr_a range idx_a[i], b in ptr_b range idx_b[i].

    Returns ``(pos_a, pos_b, owner)`` positions into the underlying arrays.
    """
    sa, na = ptr_a[idx_a], ptr_a[idx_a + 1] - ptr_a[idx_a]
    sb, nb = ptr_b[idx_b], ptr_b[idx_b + 1] - ptr_b[idx_b]
    n = na * nb
    total = int(n.sum())
    if total == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    owner = np.repeat(np.arange(idx_a.size, dtype=np.int64), n)
    off = np.cumsum(n) - n
    t = np.arange(total, dtype=np.int64) - np.repeat(off, n)
    nb_r = np.repeat(nb, n)
    pos_a = np.repeat(sa, n) + t // nb_r
    pos_b = np.repeat(sb, n) + t % nb_r
    return pos_a, pos_b, owner


def step_closure(
    automaton: AbstractAutomaton, q: int, letters: tuple[frozenset[str], ...], sink: int
) -> tuple[tuple[int, int], ...]:
    r"""Outcomes ``(q', acc)`` of reading any word in ``letters``\ :sup:`+` from ``q``.

    ``acc`` is the bitmask of the marks met (generalized Büchi) or the least priority met
    (parity). Reading a letter on which the automaton has no edge leads to ``sink``
    (rejecting: no marks; priority :data:`SINK_PRIORITY`), which loops on every letter.

    Parameters
    ----------
    automaton : AbstractAutomaton
        Deterministic, parity or generalized Büchi.
    q : int
        Start state as the automaton numbers it.
    letters : tuple of frozenset of str
        The label sets of one transition-system state, h(ξ).
    sink : int
        The index used for the rejecting sink.

    Returns
    -------
    tuple of (int, int)
        Sorted outcomes ``(q', acc)``.
    """
    if automaton.acceptance.kind is AcceptanceKind.EMERSON_LEI:
        raise SolverError("step_closure reads parity or generalized Büchi; wrap an Emerson–Lei automaton in ltl.emerson_lei.ZielonkaParity (build_game does)")
    parity = automaton.acceptance.kind is AcceptanceKind.PARITY_MIN_EVEN

    def step(state, acc):
        out = []
        for L in letters:
            if state == sink:
                out.append((sink, min(acc, SINK_PRIORITY) if parity else acc))
                continue
            edges = automaton.successors(state, L)
            if len(edges) > 1:
                raise SolverError(
                    f"the automaton has {len(edges)} edges from state {state} on letter "
                    f"{sorted(L)}; the game needs a deterministic automaton (use spec.determinize)"
                )
            if not edges:
                out.append((sink, min(acc, SINK_PRIORITY) if parity else acc))
                continue
            e = edges[0]
            if parity:
                if len(e.marks) != 1:
                    raise SolverError(
                        f"parity automaton edge from {state} on {sorted(L)} carries marks "
                        f"{sorted(e.marks)}; exactly one priority per edge is required"
                    )
                (pr,) = e.marks
                out.append((e.target, min(acc, pr)))
            else:
                bits = 0
                for mk in e.marks:
                    bits |= 1 << mk
                out.append((e.target, acc | bits))
        return out

    start_acc = 1 << 62 if parity else 0
    seen: set[tuple[int, int]] = set()
    todo = step(q, start_acc)
    while todo:
        pair = todo.pop()
        if pair in seen:
            continue
        seen.add(pair)
        todo.extend(p for p in step(*pair) if p not in seen)
    return tuple(sorted(seen))


@dataclass(frozen=True, eq=False)
class ProductGame:
    r"""The explicit product game over reachable vertices (see the module docstring).

    Attributes
    ----------
    system : TransitionSystem
    automaton : AbstractAutomaton
        Deterministic, parity or generalized Büchi; its missing edges lead to ``sink``
        (for an Emerson–Lei automaton given to ``build_game``, its ``ZielonkaParity``).
    parity : bool
        ``True`` for parity acceptance (``edge_acc`` is a priority), else generalized Büchi
        (``edge_acc`` is a bitmask over ``n_marks`` marks).
    n_marks : int
        Number of generalized Büchi marks, or of parity priorities (the sink's priority
        :data:`SINK_PRIORITY` included).
    sink : int
        Automaton index of the rejecting sink.
    n_aut : int
        Automaton states indexed ``0..n_aut-1`` (the sink included).
    vertex_state, vertex_aut : (P,) int64
        :math:`\xi` and :math:`q` of each vertex.
    initial_vertex : (len(system.initial),) int64
        The vertex :math:`(\xi_0, q_0)` of each initial state.
    choice_ptr : (P+1,) int64
        The choices of vertex ``p`` are ``choice_ptr[p]:choice_ptr[p+1]``.
    choice_owner, choice_input : (C,) int64
    edge_ptr : (C+1,) int64
        The outcome edges of choice ``c`` are ``edge_ptr[c]:edge_ptr[c+1]``.
    edge_choice, edge_target, edge_acc : (E,) int64
    in_ptr, in_edge : reverse CSR: edges entering ``p`` are ``in_edge[in_ptr[p]:in_ptr[p+1]]``.
    choice_fair : (n_groups, C) bool
        ``choice_fair[g, c]``: choice ``c`` stays inside progress group ``g`` (its state is
        in ``G_g`` and its input in ``U_g``).
    letter_class, class_letters : (S,) int64; tuple of tuple of frozenset
        ``h(\xi)`` restricted to the automaton's propositions: each state's class index, and
        each class's label sets.
    closure : dict
        ``(q, class) -> ((q', acc), ...)``, the step closures.
    aut_ids : dict
        Automaton state (as the automaton numbers it) -> index ``0..n_aut-1``.
    code_to_vertex : (S * n_aut,) int64
        Vertex of code ``state * n_aut + q``, ``-1`` where unreachable.
    clo_ptr, clo_q, clo_acc : int64 arrays
        The closures flattened: outcomes of ``(q, class)`` are positions
        ``clo_ptr[q * n_classes + class]:clo_ptr[q * n_classes + class + 1]``.
    """

    system: TransitionSystem
    automaton: AbstractAutomaton
    parity: bool
    n_marks: int
    sink: int
    n_aut: int
    vertex_state: np.ndarray
    vertex_aut: np.ndarray
    initial_vertex: np.ndarray
    choice_ptr: np.ndarray
    choice_owner: np.ndarray
    choice_input: np.ndarray
    edge_ptr: np.ndarray
    edge_choice: np.ndarray
    edge_target: np.ndarray
    edge_acc: np.ndarray
    in_ptr: np.ndarray
    in_edge: np.ndarray
    choice_fair: np.ndarray
    letter_class: np.ndarray
    class_letters: tuple
    closure: dict
    aut_ids: dict
    code_to_vertex: np.ndarray
    clo_ptr: np.ndarray
    clo_q: np.ndarray
    clo_acc: np.ndarray

    @property
    def n_vertices(self) -> int:
        """The number of reachable vertices P."""
        return int(self.vertex_state.size)

    @property
    def n_choices(self) -> int:
        """The number of choices C (vertex, enabled input)."""
        return int(self.choice_owner.size)

    @property
    def n_edges(self) -> int:
        """The number of outcome edges E."""
        return int(self.edge_target.size)

    @cached_property
    def vertex_code(self) -> np.ndarray:
        """Sorted codes ``state * n_aut + q`` (vertex ``p`` has code ``vertex_code[p]``)."""
        return self.vertex_state * self.n_aut + self.vertex_aut

    def vertex_of(self, state: int, q: int) -> int:
        """The vertex index of ``(state, q)``, or ``-1`` if not reachable.

        Parameters
        ----------
        state : int
            Index ξ of the transition system's state.
        q : int
            Automaton index.

        Returns
        -------
        int
            Vertex index, or -1.
        """
        code = state * self.n_aut + q
        i = int(np.searchsorted(self.vertex_code, code))
        if i < self.vertex_code.size and self.vertex_code[i] == code:
            return i
        return -1

    @cached_property
    def aut_states(self) -> tuple[int, ...]:
        """Inverse of ``aut_ids``: the automaton's own state number per index (-1: the sink)."""
        out = [-1] * self.n_aut
        for q, i in self.aut_ids.items():
            out[i] = q
        return tuple(out)

    def letter_step(self, q: int, letter: frozenset[str]) -> tuple[int, int]:
        """Read one letter from automaton index ``q``: ``(q', marks bitmask or priority)``.

        Parameters
        ----------
        q : int
            Automaton index (``0..n_aut-1``).
        letter : frozenset of str
            A label set.

        Returns
        -------
        tuple of (int, int)
            The successor's index and the marks bitmask (Büchi) or priority (parity) met.
        """
        if q == self.sink:
            return self.sink, (SINK_PRIORITY if self.parity else 0)
        edges = self.automaton.successors(self.aut_states[q], letter)
        if not edges:
            return self.sink, (SINK_PRIORITY if self.parity else 0)
        (e,) = edges
        q2 = self.aut_ids.get(e.target)
        if q2 is None:
            raise SolverError(f"automaton state {e.target} was not explored by the game")
        if self.parity:
            (pr,) = e.marks
            return q2, int(pr)
        bits = 0
        for mk in e.marks:
            bits |= 1 << mk
        return q2, bits

    def choice_min_max(self, values: np.ndarray, fill_min, fill_max) -> tuple[np.ndarray, np.ndarray]:
        """Per choice, min and max of per-edge ``values`` (edges grouped by choice).

        Single-edge choices are read directly; ``reduceat`` (slow per segment) only runs on
        the choices with several outcomes.

        Parameters
        ----------
        values : numpy.ndarray, shape (E,)
            One number per edge.
        fill_min, fill_max : scalar
            Unused: every choice has at least one outcome edge, so no choice needs a fill.

        Returns
        -------
        tuple of numpy.ndarray, shape (C,) each
            ``(min, max)`` per choice.
        """
        lo = values[self.edge_ptr[:-1]].copy()
        hi = lo.copy()
        multi = self.multi_edge_choices
        if multi.size:
            pos, _ = ragged_gather(self.edge_ptr, multi)
            counts = self.edge_ptr[multi + 1] - self.edge_ptr[multi]
            seg = np.cumsum(counts) - counts
            lo[multi] = np.minimum.reduceat(values[pos], seg)
            hi[multi] = np.maximum.reduceat(values[pos], seg)
        return lo, hi

    @cached_property
    def multi_edge_choices(self) -> np.ndarray:
        """Choices with more than one outcome edge."""
        return np.flatnonzero(np.diff(self.edge_ptr) > 1)

    @cached_property
    def choice_duration(self) -> np.ndarray:
        """Seconds per choice (ones when the system has no durations)."""
        d = self.system.durations
        if d is None:
            return np.ones(self.n_choices)
        return d[self.vertex_state[self.choice_owner], self.choice_input]


def _label_classes(system: TransitionSystem, aps: frozenset[str]):
    r"""Per state, the index of :math:`h(\xi)` restricted to ``aps``; and those letter tuples."""
    base, outputs = system.label_classes
    index: dict[tuple[frozenset[str], ...], int] = {}
    remap = np.empty(len(outputs), dtype=np.int64)
    for i, h in enumerate(outputs):
        key = tuple(sorted({L & aps for L in h}, key=sorted))
        remap[i] = index.setdefault(key, len(index))
    letters = tuple(k for k, _ in sorted(index.items(), key=lambda kv: kv[1]))
    return remap[base], letters


def build_game(system: TransitionSystem, automaton: AbstractAutomaton) -> ProductGame:
    """Build the product game over the vertices reachable from the initial states.

    Parameters
    ----------
    system : TransitionSystem
    automaton : AbstractAutomaton
        Deterministic (one edge per state and letter at most; missing edges reject);
        generalized Büchi, parity, or Emerson–Lei (played as the parity automaton of its
        Zielonka tree, :class:`~barrierplan.ltl.emerson_lei.ZielonkaParity`).

    Returns
    -------
    ProductGame

    Raises
    ------
    SolverError
        If the automaton is not deterministic or has more than 62 generalized Büchi marks.
    """
    if len(automaton.initial) != 1:
        raise SolverError(
            f"the game needs a deterministic automaton with one initial state, got {len(automaton.initial)}"
        )
    if automaton.acceptance.kind is AcceptanceKind.EMERSON_LEI:
        # the game reads parity: the automaton times its condition's Zielonka tree
        # (minimal memory for the condition; see ltl.emerson_lei), explored lazily below
        automaton = ZielonkaParity(automaton)
    kind = automaton.acceptance.kind
    match kind:
        case AcceptanceKind.PARITY_MIN_EVEN:
            parity = True
        case AcceptanceKind.GENERALIZED_BUCHI:
            parity = False
        case _:
            raise SolverError(f"unsupported acceptance {kind!r}")
    if not parity and automaton.acceptance.count > 62:
        raise SolverError(f"at most 62 generalized Büchi marks are supported, got {automaton.acceptance.count}")

    S, U = system.n_states, system.n_inputs
    aps = frozenset(automaton.aps)
    letter_class, class_letters = _label_classes(system, aps)
    K = len(class_letters)

    # Phase 1: the automaton states reachable on the letters this system can show
    # (lazy exploration of the automaton; tiny compared with the product).
    SINK = -1  # provisional; renumbered below
    q0 = int(automaton.initial[0])
    present = unique_ints(letter_class)
    closure_raw: dict[tuple[int, int], tuple[tuple[int, int], ...]] = {}
    aut_ids = {q0: 0}
    todo = [q0]
    while todo:
        q = todo.pop()
        for k in present:
            outs = step_closure(automaton, q, class_letters[int(k)], SINK)
            closure_raw[(q, int(k))] = outs
            for q2, _ in outs:
                if q2 not in aut_ids:
                    aut_ids[q2] = len(aut_ids)
                    if q2 != SINK:
                        todo.append(q2)
    if SINK not in aut_ids:
        aut_ids[SINK] = len(aut_ids)
    sink = aut_ids[SINK]
    for k in present:  # the sink loops on every letter with its own acceptance
        closure_raw[(SINK, int(k))] = ((SINK, SINK_PRIORITY if parity else 0),)
    Q = len(aut_ids)
    # Flat closure table indexed by q * K + class.
    counts = np.zeros(Q * K, dtype=np.int64)
    closure: dict[tuple[int, int], tuple[tuple[int, int], ...]] = {}
    for (q, k), outs in closure_raw.items():
        qi = aut_ids[q]
        closure[(qi, k)] = tuple((aut_ids[a], acc) for a, acc in outs)
        counts[qi * K + k] = len(outs)
    clo_ptr = np.zeros(Q * K + 1, dtype=np.int64)
    np.cumsum(counts, out=clo_ptr[1:])
    clo_q = np.empty(clo_ptr[-1], dtype=np.int64)
    clo_acc = np.empty(clo_ptr[-1], dtype=np.int64)
    for (qi, k), outs in closure.items():
        a = clo_ptr[qi * K + k]
        for j, (q2, acc) in enumerate(outs):
            clo_q[a + j] = q2
            clo_acc[a + j] = acc
    if parity:
        n_marks = max(int(automaton.acceptance.count), SINK_PRIORITY + 1)
    else:
        n_marks = int(automaton.acceptance.count)

    # TS successor structure per (state, input) pair and for "any input".
    pair_rows, pair_cols = [], []
    for u, mat in enumerate(system.post):
        coo = mat.tocoo()
        pair_rows.append(coo.row.astype(np.int64) * U + u)
        pair_cols.append(coo.col.astype(np.int64))
    pr = np.concatenate(pair_rows) if pair_rows else np.zeros(0, np.int64)
    pc = np.concatenate(pair_cols) if pair_cols else np.zeros(0, np.int64)
    order = np.argsort(pr, kind="stable")  # columns are already sorted within each CSR row
    pr, pc = pr[order], pc[order]
    pair_ptr = np.zeros(S * U + 1, dtype=np.int64)
    np.cumsum(np.bincount(pr, minlength=S * U), out=pair_ptr[1:])
    any_code = unique_ints((pr // U) * S + pc)
    any_ptr = np.zeros(S + 1, dtype=np.int64)
    np.cumsum(np.bincount(any_code // S, minlength=S), out=any_ptr[1:])
    any_col = any_code % S

    # Rejecting sinks (the explicit one, and any state that only loops without acceptance
    # on every letter the system shows) are losing unless fairness can rescue the run, so
    # without progress groups their vertices are not expanded (they have no choices).
    rejecting = np.zeros(Q, dtype=bool)
    rejecting[sink] = True
    for q, i in aut_ids.items():
        if q == SINK or (not parity and n_marks == 0):
            continue
        outs = [closure[(i, int(k))] for k in present]
        if parity:
            rejecting[i] = all(len(o) == 1 and o[0][0] == i and o[0][1] % 2 == 1 for o in outs)
        else:
            rejecting[i] = all(o == ((i, 0),) for o in outs)
    expand = ~rejecting if not system.progress_groups else np.ones(Q, dtype=bool)

    # Phase 2: vectorized breadth-first search over reachable (state, q) codes.
    visited = np.zeros(S * Q, dtype=bool)
    init_codes = np.array([s * Q + aut_ids[q0] for s in system.initial], dtype=np.int64)
    visited[init_codes] = True
    frontier = unique_ints(init_codes)
    while frontier.size:
        frontier = frontier[expand[frontier % Q]]
        fs, fq = frontier // Q, frontier % Q
        pa, pb, _ = _ragged_product(any_ptr, fs, clo_ptr, fq * K + letter_class[fs])
        codes = any_col[pa] * Q + clo_q[pb]
        codes = codes[~visited[codes]]
        codes = unique_ints(codes)
        visited[codes] = True
        frontier = codes
    vcode = np.flatnonzero(visited).astype(np.int64)
    P = vcode.size
    code_to_vertex = np.full(S * Q, -1, dtype=np.int64)
    code_to_vertex[vcode] = np.arange(P)
    vstate, vaut = vcode // Q, vcode % Q

    # Choices: (vertex, enabled input), grouped by vertex.
    en = system.enabled
    en_v = en[vstate] & expand[vaut][:, None]
    n_ch = en_v.sum(axis=1).astype(np.int64)
    choice_ptr = np.zeros(P + 1, dtype=np.int64)
    np.cumsum(n_ch, out=choice_ptr[1:])
    choice_owner = np.repeat(np.arange(P, dtype=np.int64), n_ch)
    en_rows, en_cols = np.nonzero(en_v)
    choice_input = en_cols.astype(np.int64)  # np.nonzero is row-major: grouped by vertex

    # Outcome edges: successors(state, input) x closure(q, class).
    cs = vstate[choice_owner]
    pa, pb, e_choice = _ragged_product(
        pair_ptr, cs * U + choice_input, clo_ptr, vaut[choice_owner] * K + letter_class[cs]
    )
    edge_target = code_to_vertex[pc[pa] * Q + clo_q[pb]]
    if (edge_target < 0).any():
        raise SolverError("internal error: an outcome edge leaves the reachable product")
    edge_acc = clo_acc[pb]
    edge_ptr = np.zeros(choice_owner.size + 1, dtype=np.int64)
    np.cumsum(np.bincount(e_choice, minlength=choice_owner.size), out=edge_ptr[1:])
    in_edge = np.argsort(edge_target, kind="stable").astype(np.int64)
    in_ptr = np.zeros(P + 1, dtype=np.int64)
    np.cumsum(np.bincount(edge_target, minlength=P), out=in_ptr[1:])

    groups = system.progress_groups
    choice_fair = np.zeros((len(groups), choice_owner.size), dtype=bool)
    for g, grp in enumerate(groups):
        gs = np.zeros(S, dtype=bool)
        gs[list(grp.states)] = True
        gu = np.zeros(U, dtype=bool)
        gu[list(grp.inputs)] = True
        choice_fair[g] = gs[cs] & gu[choice_input]

    init_vertex = code_to_vertex[init_codes]
    for arr in (vstate, vaut, init_vertex, choice_ptr, choice_owner, choice_input, edge_ptr,
                e_choice, edge_target, edge_acc, in_ptr, in_edge, choice_fair, letter_class,
                code_to_vertex, clo_ptr, clo_q, clo_acc):
        arr.flags.writeable = False
    return ProductGame(
        system=system,
        automaton=automaton,
        parity=parity,
        n_marks=n_marks,
        sink=sink,
        n_aut=Q,
        vertex_state=vstate,
        vertex_aut=vaut,
        initial_vertex=init_vertex,
        choice_ptr=choice_ptr,
        choice_owner=choice_owner,
        choice_input=choice_input,
        edge_ptr=edge_ptr,
        edge_choice=e_choice,
        edge_target=edge_target,
        edge_acc=edge_acc,
        in_ptr=in_ptr,
        in_edge=in_edge,
        choice_fair=choice_fair,
        letter_class=letter_class,
        class_letters=class_letters,
        closure=closure,
        aut_ids={q: i for q, i in aut_ids.items() if q != SINK},
        code_to_vertex=code_to_vertex,
        clo_ptr=clo_ptr,
        clo_q=clo_q,
        clo_acc=clo_acc,
    )
