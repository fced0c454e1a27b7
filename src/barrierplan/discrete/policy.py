r"""Finite-memory, label-observing policies (paper, Section II-D; CONTRACTS.md).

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

Synthesized memory (what the indices mean): ``memory_info[m] = (q, j, acc)`` — the
deterministic automaton's state ``q`` (the policy tracks it exactly from the observed
letters), the index ``j`` of the generalized Büchi mark being chased, and the marks ``acc``
seen since the last decision (a bitmask; zero when not needed).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from barrierplan.errors import SolverError, TransitionSystemError

from .game import ProductGame, _ragged_product
from .solvers import AttractorResult, GameSolution
from .transition_system import TransitionSystem

__all__ = ["Policy", "extract_policy"]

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
        ``(q, j, acc)`` per memory state for synthesized policies, ``None`` when read from JSON.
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
        return {L: i for i, L in enumerate(self.label_sets)}

    def decide(self, m: int, s: int) -> tuple[int, int] | None:
        """``(u, m')`` at a decision point, ``None`` if undefined."""
        u = int(self.decide_input[m, s])
        return None if u < 0 else (u, int(self.decide_memory[m, s]))

    def observe(self, m: int, label: frozenset[str]) -> int | None:
        """Memory after observing ``label`` (``None`` if undefined)."""
        li = self.label_index.get(frozenset(label))
        if li is None:
            return None
        m2 = int(self.observe_memory[m, li])
        return None if m2 < 0 else m2

    @property
    def n_memory(self) -> int:
        return len(self.memory)

    def to_dict(self) -> dict:
        """CONTRACTS.md's policy JSON object."""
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
        """Read CONTRACTS.md's policy JSON for ``system`` (names must match it).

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
            raise TransitionSystemError("policy 'memory' must be a non-empty list of names")
        midx = {m: i for i, m in enumerate(mem)}
        if len(midx) != len(mem):
            raise TransitionSystemError("policy 'memory' has duplicate names")
        if data["initial_memory"] not in midx:
            raise TransitionSystemError(f"policy initial_memory {data['initial_memory']!r} is not in 'memory'")
        sidx, uidx = system.state_index, system.input_index
        labels = sorted({L for h in system.labels for L in h}, key=sorted)
        for e in data["observe"]:
            if isinstance(e, list) and len(e) == 3 and isinstance(e[1], list):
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
                raise TransitionSystemError(f"policy {where}: unknown memory {name!r}")
            return midx[name]

        for e in data["decide"]:
            if not isinstance(e, list) or len(e) != 4:
                raise TransitionSystemError(f"policy decide entry {e!r} must be [memory, state, input, memory]")
            m, s, u, m2 = e
            if s not in sidx:
                raise TransitionSystemError(f"policy decide entry {e!r}: unknown state {s!r}")
            if u not in uidx:
                raise TransitionSystemError(f"policy decide entry {e!r}: unknown input {u!r}")
            a, b = mem_of(m, "decide"), mem_of(m2, "decide")
            if di[a, sidx[s]] >= 0 and (di[a, sidx[s]], dm[a, sidx[s]]) != (uidx[u], b):
                raise TransitionSystemError(f"policy decide has conflicting entries for ({m!r}, {s!r})")
            di[a, sidx[s]], dm[a, sidx[s]] = uidx[u], b
        for e in data["observe"]:
            if not isinstance(e, list) or len(e) != 3 or not isinstance(e[1], list):
                raise TransitionSystemError(f"policy observe entry {e!r} must be [memory, [labels...], memory]")
            m, L, m2 = e
            a, b = mem_of(m, "observe"), mem_of(m2, "observe")
            li = lidx[frozenset(L)]
            if om[a, li] >= 0 and om[a, li] != b:
                raise TransitionSystemError(f"policy observe has conflicting entries for ({m!r}, {sorted(L)})")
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

    Value iteration of the min-max shortest-path game (paper, Section III-D, "time-to-reach"):
    :math:`V(p) = \min_c \big(d(c) + \max_{e \in c} [\,0 \text{ if good}(e) \text{ else } V(\mathrm{tgt}(e))]\big)`,
    from :math:`V = \infty`; durations are positive, so it converges in at most as many
    sweeps as the longest optimal path has steps. Vertices added by fairness blocks keep
    their attractor choice (their time is unbounded).
    """
    P = game.n_vertices
    if game.n_choices == 0:
        return att.choice
    ok = att.inside & (att.group < 0) & (np.diff(game.choice_ptr) > 0)
    dur = game.choice_duration
    has = np.diff(game.choice_ptr) > 0
    V = np.full(P, np.inf)
    starts = game.choice_ptr[:-1][has]
    for _ in range(P + 1):
        ev = np.where(good, 0.0, V[game.edge_target])
        cv = dur + np.maximum.reduceat(ev, game.edge_ptr[:-1])
        Vn = np.full(P, np.inf)
        Vn[has] = np.minimum.reduceat(cv, starts)
        Vn[~ok] = np.inf
        if np.array_equal(Vn, V):
            break
        V = Vn
    choice = att.choice.copy()
    fin = np.isfinite(V)
    owners = game.choice_owner
    best = fin[owners] & (cv == V[owners])
    idx = np.flatnonzero(best)
    uo, first = np.unique(owners[idx], return_index=True)
    choice[uo] = idx[first]
    return choice


def extract_policy(solution: GameSolution) -> Policy:
    """Build a policy winning from every winning initial state of ``solution``.

    The memory is ``(q, j, acc)`` (module docstring); only the closed loop's reachable
    ``(m, s)`` and ``(m, L)`` entries are defined. Among winning moves it prefers the one
    that reaches the next acceptance condition in the fewest steps, or in the least worst-case
    time when the system has durations.
    """
    game = solution.game
    system = game.system
    S, Q = system.n_states, game.n_aut
    if solution.kind == "parity":
        k, track = 1, False
        best = solution.parity_choice[None, :]
    else:
        k = len(solution.attractors)
        track = k > 1
        timed = system.durations is not None
        best = np.stack(
            [
                _timed_choice(game, a, g) if timed else a.choice
                for a, g in zip(solution.attractors, solution.good, strict=True)
            ]
        )
    nacc = (1 << k) if track else 1
    NM = Q * k * nacc  # memory codes (q, j, acc)
    Z = solution.winning

    def mcode(q, j, acc):
        return (q * k + j) * nacc + acc

    # Full label classes (observe keys are the actual label sets, not restricted to aps).
    full_index: dict[frozenset, int] = {}
    full_class = np.array([full_index.setdefault(h, len(full_index)) for h in system.labels], np.int64)
    full_sets = list(full_index)
    aps = frozenset(game.automaton.aps)

    # Post of each (state, input) pair, flattened.
    U = system.n_inputs
    rows, cols = [], []
    for u, mat in enumerate(system.post):
        coo = mat.tocoo()
        rows.append(coo.row.astype(np.int64) * U + u)
        cols.append(coo.col.astype(np.int64))
    pr, pc = np.concatenate(rows), np.concatenate(cols)
    o = np.lexsort((pc, pr))
    pr, pc = pr[o], pc[o]
    pair_ptr = np.zeros(S * U + 1, np.int64)
    np.cumsum(np.bincount(pr, minlength=S * U), out=pair_ptr[1:])

    K = len(game.class_letters)
    win_init = [s for s, v in zip(system.initial, game.initial_vertex, strict=True) if Z[v]]
    seen = np.zeros(NM * S, dtype=bool)
    q0 = int(game.vertex_aut[game.initial_vertex[0]]) if game.initial_vertex.size else 0
    frontier = np.unique(np.array([mcode(q0, 0, 0) * S + s for s in win_init], np.int64))
    seen[frontier] = True
    dec_m, dec_s, dec_u, dec_m2 = [], [], [], []
    obs: dict[tuple[int, frozenset], int] = {}
    obs_done: set[tuple[int, int, int]] = set()
    letter_cache: dict[tuple[int, frozenset], tuple[int, int]] = {}
    while frontier.size:
        m, s = frontier // S, frontier % S
        acc = m % nacc
        j = (m // nacc) % k
        q = m // (nacc * k)
        p = game.code_to_vertex[s * Q + q]
        if (p < 0).any():
            raise SolverError("internal error: the closed loop left the product game")
        if track:
            zin = Z[p]
            for _ in range(k):
                adv = zin & (((acc >> j) & 1) == 1)
                j = np.where(adv, (j + 1) % k, j)
        c = best[j, p]
        if (c < 0).any():
            bad = int(np.flatnonzero(c < 0)[0])
            raise SolverError(
                f"internal error: no winning move at state {system.states[int(s[bad])]!r}"
            )
        u = game.choice_input[c]
        m1 = mcode(q, j, 0)
        dec_m.append(m)
        dec_s.append(s)
        dec_u.append(u)
        dec_m2.append(m1)
        # Observation entries, once per (q, j, full label class).
        trip = np.unique(np.stack([q, j, full_class[s]]), axis=1)
        for qq, jj, fc in trip.T.tolist():
            if (qq, jj, fc) in obs_done:
                continue
            obs_done.add((qq, jj, fc))
            stack = [(qq, 0)]
            visited = {(qq, 0)}
            while stack:
                qa, aa = stack.pop()
                for L in full_sets[fc]:
                    key = (qa, L & aps)
                    if key not in letter_cache:
                        letter_cache[key] = game.letter_step(qa, key[1])
                    q2, bits = letter_cache[key]
                    a2 = (aa | bits) if track else 0
                    obs[(mcode(qa, jj, aa), L)] = mcode(q2, jj, a2)
                    if (q2, a2) not in visited:
                        visited.add((q2, a2))
                        stack.append((q2, a2))
        # Next decision points: memories after >= 1 letter x successors.
        pa, pb, own = _ragged_product(pair_ptr, s * U + u, game.clo_ptr, q * K + game.letter_class[s])
        nq = game.clo_q[pb]
        nacc_v = game.clo_acc[pb] if track else np.zeros_like(nq)
        nm = mcode(nq, j[own], nacc_v)
        codes = nm * S + pc[pa]
        codes = codes[~seen[codes]]
        codes = np.unique(codes)
        seen[codes] = True
        frontier = codes

    dm = np.concatenate(dec_m) if dec_m else np.zeros(0, np.int64)
    ds = np.concatenate(dec_s) if dec_s else np.zeros(0, np.int64)
    du = np.concatenate(dec_u) if dec_u else np.zeros(0, np.int64)
    dm2 = np.concatenate(dec_m2) if dec_m2 else np.zeros(0, np.int64)
    om_keys = np.array([k_[0] for k_ in obs], np.int64)
    om_vals = np.array(list(obs.values()), np.int64)
    used = np.unique(np.concatenate([[mcode(q0, 0, 0)], dm, dm2, om_keys, om_vals]))
    renum = {int(c): i for i, c in enumerate(used)}
    M = used.size
    label_sets = tuple(sorted({L for h in system.labels for L in h}, key=sorted))
    lidx = {L: i for i, L in enumerate(label_sets)}
    di = np.full((M, S), -1, np.int32)
    dmem = np.full((M, S), -1, np.int32)
    mi = np.searchsorted(used, dm)
    di[mi, ds] = du
    dmem[mi, ds] = np.searchsorted(used, dm2)
    om = np.full((M, len(label_sets)), -1, np.int32)
    for (mc, L), m2 in obs.items():
        om[renum[mc], lidx[L]] = renum[m2]
    info = []
    for c in used.tolist():
        acc_, rest = c % nacc, c // nacc
        info.append((rest // k, rest % k, acc_))
    names = tuple(f"m{i}" for i in range(M))
    return Policy(
        memory=names,
        initial_memory=renum[mcode(q0, 0, 0)],
        states=system.states,
        inputs=system.inputs,
        label_sets=label_sets,
        decide_input=di,
        decide_memory=dmem,
        observe_memory=om,
        memory_info=tuple(info),
    )

