r"""Independent check of a policy: model-check the closed loop against the TGBA of ¬φ.

This route shares nothing with the game solver: no product game, no deterministic
automaton, no fixpoint. It builds the closed loop of the transition system and the policy's
memory explicitly — with the environment choosing every non-empty finite label sequence in
:math:`h(\xi)` during a step (eq. (2), stuttering) and every successor — and the product
with the (possibly non-deterministic) transition-based generalized Büchi automaton of
:math:`\neg\varphi` (``ltl.translate``). A counterexample is a reachable cycle, found by
strongly connected components (Emerson–Lei style: one SCC holding every required set), that

- carries every acceptance mark of the TGBA of :math:`\neg\varphi`,
- ends infinitely many steps (a step's label sequence is finite), and
- for each progress group :math:`(U, G)`, infinitely often is outside :math:`G` or uses an
  input outside :math:`U` (a run that eventually stays in :math:`G` using only :math:`U` is
  not a run of the augmented system).

Coverage is checked on the way: every reachable ``(m, s)`` must have a decision whose input
is enabled at ``s``, and every reachable ``(m, L)`` an observation.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from barrierplan.errors import SpecError
from barrierplan.ltl.automata import AbstractAutomaton, AcceptanceKind

from .policy import Policy
from .transition_system import TransitionSystem

__all__ = ["Step", "VerificationResult", "verify"]


@dataclass(frozen=True, slots=True)
class Step:
    """One step of a closed-loop run: in ``state`` with ``memory``, apply ``input`` and observe ``labels``.

    Attributes
    ----------
    state : str
        The transition-system state the step starts in.
    memory : str
        The policy's memory state at the decision.
    input : str
        The input the policy applies.
    labels : tuple of tuple of str
        The label sets read during the step, each sorted.
    """

    state: str
    memory: str
    input: str
    labels: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class VerificationResult:
    """Outcome of :func:`verify`.

    Attributes
    ----------
    ok : bool
        The policy is defined wherever its closed loop goes and every fair run satisfies φ.
    reason : str
        Empty when ``ok``; otherwise what failed, in words.
    prefix, loop : tuple of Step
        A counterexample lasso ``prefix · loop^ω`` (empty when ``ok`` or on a coverage failure).
    closed_loop_nodes : int
        Size of the explored product of closed loop and automaton.
    """

    ok: bool
    reason: str = ""
    prefix: tuple[Step, ...] = field(default=())
    loop: tuple[Step, ...] = field(default=())
    closed_loop_nodes: int = 0

    def __bool__(self) -> bool:
        return self.ok


def _negated_tgba(formula) -> AbstractAutomaton:
    from barrierplan import ltl

    f = ltl.parse(formula) if isinstance(formula, str) else formula
    return ltl.translate(ltl.negate(f))


def verify(
    system: TransitionSystem,
    formula,
    policy: Policy,
    *,
    initial: tuple[int, ...] | None = None,
    negated_automaton: AbstractAutomaton | None = None,
) -> VerificationResult:
    r"""Model-check the closed loop of ``system`` under ``policy`` against ``formula``.

    Parameters
    ----------
    system : TransitionSystem
    formula : str or ltl.Formula
        The mission φ (ignored when ``negated_automaton`` is given).
    policy : Policy
    initial : tuple of int, optional
        Initial states to check from (default: all of ``system.initial``).
    negated_automaton : AbstractAutomaton, optional
        A generalized Büchi automaton of ¬φ to use instead of ``ltl.translate(negate(φ))``.

    Returns
    -------
    VerificationResult
        ``ok`` or the first failure: a coverage gap or a fair counterexample lasso.
    """
    A = negated_automaton if negated_automaton is not None else _negated_tgba(formula)
    if A.acceptance.kind is not AcceptanceKind.GENERALIZED_BUCHI:
        raise SpecError("verify needs a generalized Büchi automaton of the negated formula")
    if policy.states != system.states or policy.inputs != system.inputs:
        raise SpecError("the policy was made for a different transition system (state or input names differ)")
    aps = frozenset(A.aps)
    n_marks = A.acceptance.count
    groups = system.progress_groups
    G = len(groups)
    end_bit = n_marks + G
    required = (1 << (end_bit + 1)) - 1
    lidx = policy.label_index
    cls, outputs = system.label_classes
    sorted_outputs = [sorted(h, key=sorted) for h in outputs]
    labels = [sorted_outputs[c] for c in cls.tolist()]
    starts = system.initial if initial is None else tuple(initial)

    # Node kinds: ("D", s, m) decision point; ("S", s, u, m, started) inside a step.
    nodes: dict[tuple, int] = {}
    info: list[tuple] = []
    src: list[int] = []
    dst: list[int] = []
    bits: list[int] = []
    edge_letter: list[frozenset | None] = []
    parent: list[int] = []  # BFS tree for the prefix
    queue: deque[int] = deque()
    succ_cache: dict[tuple[int, frozenset], tuple] = {}

    def node(key, par) -> int:
        i = nodes.get(key)
        if i is None:
            i = len(info)
            nodes[key] = i
            info.append(key)
            parent.append(par)
            queue.append(i)
        return i

    def edge(a, b, mk, letter=None):
        src.append(a)
        dst.append(b)
        bits.append(mk)
        edge_letter.append(letter)

    def fail(reason):
        return VerificationResult(False, reason, closed_loop_nodes=len(info))

    for s in starts:
        for a in A.initial:
            node((("D", s, policy.initial_memory), a), -1)
    while queue:
        i = queue.popleft()
        cl, a = info[i]
        match cl:
            case ("D", s, m):
                d = policy.decide(m, s)
                if d is None:
                    return fail(
                        f"coverage: the policy has no decision for memory {policy.memory[m]!r} in "
                        f"state {system.states[s]!r}, which its closed loop reaches"
                    )
                u, m1 = d
                if not system.enabled[s, u]:
                    return fail(
                        f"the policy applies input {system.inputs[u]!r} in state "
                        f"{system.states[s]!r}, where it is not enabled"
                    )
                mk = 0
                for g, grp in enumerate(groups):
                    if not (s in grp.states and u in grp.inputs):
                        mk |= 1 << (n_marks + g)
                j = node((("S", s, u, m1, False), a), i)
                edge(i, j, mk)
            case ("S", s, u, m, started):
                for L in labels[s]:
                    m2 = policy.observe(m, L) if L in lidx else None
                    if m2 is None:
                        return fail(
                            f"coverage: the policy has no observation for memory {policy.memory[m]!r} "
                            f"and label set {sorted(L)} (shown by state {system.states[s]!r})"
                        )
                    key = (a, L & aps)
                    if key not in succ_cache:
                        succ_cache[key] = A.successors(a, key[1])
                    for e in succ_cache[key]:
                        mk = 0
                        for b in e.marks:
                            mk |= 1 << b
                        j = node((("S", s, u, m2, True), e.target), i)
                        edge(i, j, mk, L)
                if started:
                    for t in system.successors(s, u):
                        j = node((("D", int(t), m), a), i)
                        edge(i, j, 1 << end_bit)
            case _:
                raise AssertionError(cl)  # pragma: no cover - internal node kinds only

    n = len(info)
    if not src:
        return VerificationResult(True, closed_loop_nodes=n)
    src_a, dst_a, bits_a = np.array(src), np.array(dst), np.array(bits, dtype=np.int64)
    graph = sp.csr_array((np.ones(src_a.size, dtype=np.int8), (src_a, dst_a)), shape=(n, n))
    _, comp = connected_components(graph, directed=True, connection="strong")
    inner = comp[src_a] == comp[dst_a]
    acc = np.zeros(comp.max() + 1, dtype=np.int64)
    np.bitwise_or.at(acc, comp[src_a[inner]], bits_a[inner])
    bad = np.flatnonzero(acc == required)
    if bad.size == 0:
        return VerificationResult(True, closed_loop_nodes=n)
    product = _ProductGraph(src_a, dst_a, bits_a, comp, tuple(parent), tuple(info), tuple(edge_letter))
    return _counterexample(product, int(bad[0]), required, system, policy)


@dataclass(frozen=True, eq=False)
class _ProductGraph:
    """The explored closed loop × TGBA graph that a counterexample is read off.

    ``src[e] → dst[e]`` is edge e, carrying the acceptance bits ``bits[e]`` and the letter
    ``edge_letter[e]`` (None: not a letter edge); ``comp`` is each node's SCC, ``parent`` its
    BFS-tree parent (-1 at an initial node), ``info`` its (closed-loop node, TGBA state) key.
    """

    src: np.ndarray
    dst: np.ndarray
    bits: np.ndarray
    comp: np.ndarray
    parent: tuple[int, ...]
    info: tuple[tuple, ...]
    edge_letter: tuple[frozenset | None, ...]


def _counterexample(graph: _ProductGraph, c: int, required: int, system, policy):
    src, dst, bits, comp = graph.src, graph.dst, graph.bits, graph.comp
    parent, info, edge_letter, n = graph.parent, graph.info, graph.edge_letter, len(graph.info)
    members = comp == c
    inner = np.flatnonzero(members[src] & members[dst])
    out: dict[int, list[int]] = {}
    for e in inner.tolist():
        out.setdefault(int(src[e]), []).append(e)
    entry = int(src[inner[0]])

    def bfs(start, goal_edge_pred):
        prev = {start: None}
        dq = deque([start])
        while dq:
            x = dq.popleft()
            for e in out.get(x, []):
                if goal_edge_pred(e):
                    path = [e]
                    y = x
                    while prev[y] is not None:
                        path.append(prev[y])
                        y = int(src[prev[y]])
                    return path[::-1]
                y = int(dst[e])
                if y not in prev:
                    prev[y] = e
                    dq.append(y)
        raise AssertionError("SCC is not strongly connected")  # pragma: no cover

    loop_edges: list[int] = []
    at, have = entry, 0
    while have != required:
        missing = required & ~have
        path = bfs(at, lambda e, missing=missing: bool(bits[e] & missing))
        loop_edges += path
        for e in path:
            have |= int(bits[e])
        at = int(dst[path[-1]])
    if at != entry:
        loop_edges += bfs(at, lambda e: int(dst[e]) == entry)
    # prefix: BFS-tree path from an initial node to the entry
    chain = []
    x = entry
    while x != -1:
        chain.append(x)
        x = parent[x]
    chain.reverse()
    pre_nodes = chain
    loop_nodes = [entry] + [int(dst[e]) for e in loop_edges]
    letters_of = {}
    for e in loop_edges:
        letters_of[(int(src[e]), int(dst[e]))] = edge_letter[e]
    return VerificationResult(
        False,
        "a fair run of the closed loop violates the formula",
        prefix=_steps(pre_nodes, info, system, policy, None),
        loop=_steps(loop_nodes, info, system, policy, letters_of),
        closed_loop_nodes=n,
    )


def _steps(path, info, system, policy, letters_of):
    """Compress a node path into Steps: a decision node opens a step, letter edges add labels."""
    steps = []
    cur = None
    for k, i in enumerate(path):
        cl, _ = info[i]
        if cl[0] == "D":
            if cur is not None:
                steps.append(Step(cur[0], cur[1], cur[2], tuple(cur[3])))
            d = policy.decide(cl[2], cl[1])
            cur = [system.states[cl[1]], policy.memory[cl[2]], system.inputs[d[0]], []] if d else None
        elif cur is not None and k > 0 and cl[4]:  # entered by reading a letter
            L = letters_of.get((path[k - 1], i)) if letters_of is not None else None
            if L is None:
                L = _letter_between(info[path[k - 1]][0], cl, system, policy)
            cur[3].append(tuple(sorted(L)))
    if cur is not None:
        steps.append(Step(cur[0], cur[1], cur[2], tuple(cur[3])))
    return tuple(steps)


def _letter_between(a, b, system, policy):
    """A label set of the step's state that takes memory ``a[3]`` to ``b[3]``."""
    s, m, m2 = a[1], a[3], b[3]
    for L in sorted(system.labels[s], key=sorted):
        if policy.observe(m, L) == m2:
            return L
    return frozenset()
