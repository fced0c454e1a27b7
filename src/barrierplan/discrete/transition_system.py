r"""Finite transition systems with non-deterministic labels and progress groups.

A transition system :math:`\mathcal{T} = (\mathbb{X}, \mathbb{X}_0, \mathbb{U}, \to, h_\mathbb{X})`
(paper, Section II-D) has an output map :math:`h_\mathbb{X} : \mathbb{X} \to 2^{2^{AP}}`: while
the system is in :math:`\xi`, any non-empty finite sequence of the label sets in
:math:`h(\xi)` may be observed (non-deterministic labels with stuttering, eq. (2)).

Progress groups :math:`(U, G)` make it an *augmented* finite transition system (paper,
Section II-E, ref. [14]): no run stays in :math:`G` forever while using only inputs from
:math:`U`. Durations (seconds per enabled state-input pair) are the "time-to-reach" weights
of Section III-D.

Orientation, written once: ``post[u][s, t]`` is true iff :math:`s \xrightarrow{u} t`.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from barrierplan.errors import TransitionSystemError, shown

__all__ = [
    "DeadEndWarning",
    "ProgressGroup",
    "TransitionSystem",
]

_KEYS = {"states", "initial", "inputs", "transitions", "labels", "progress_groups", "durations"}
_REQUIRED = ("states", "initial", "inputs", "transitions")


class DeadEndWarning(UserWarning):
    """A state has no enabled input: no run may reach it (it is losing for every mission)."""


@dataclass(frozen=True, slots=True)
class ProgressGroup:
    r"""A progress group :math:`(U, G)`: no run stays in ``states`` forever using only ``inputs``.

    Attributes
    ----------
    inputs : frozenset of int
        Indices into ``TransitionSystem.inputs`` (the set :math:`U`).
    states : frozenset of int
        Indices into ``TransitionSystem.states`` (the set :math:`G`).
    """

    inputs: frozenset[int]
    states: frozenset[int]


def _name_list(value, what: str) -> tuple[str, ...]:
    if not isinstance(value, list | tuple):
        raise TransitionSystemError(
            f"'{what}' must be a list of names, got {type(value).__name__} {shown(value)}"
        )
    names = []
    for v in value:
        if not isinstance(v, str) or not v:
            raise TransitionSystemError(
                f"'{what}' must contain non-empty strings, got {shown(v)}"
            )
        names.append(v)
    return tuple(names)


def _unique(names: tuple[str, ...], what: str) -> dict[str, int]:
    index: dict[str, int] = {}
    for i, n in enumerate(names):
        if n in index:
            raise TransitionSystemError(f"duplicate name {shown(n)} in '{what}'; names must be unique")
        index[n] = i
    return index


def _label_set(value, state: str) -> frozenset[str]:
    if not isinstance(value, list | tuple):
        raise TransitionSystemError(
            f"labels[{shown(state)}]: each label set must be a list of proposition names, "
            f"got {shown(value)} (write [[\"p\"], []] for 'p or nothing')"
        )
    for p in value:
        if not isinstance(p, str) or not p:
            raise TransitionSystemError(
                f"labels[{shown(state)}]: proposition names must be non-empty strings, got {shown(p)}"
            )
    return frozenset(value)


@dataclass(frozen=True, eq=False)
class TransitionSystem:
    r"""A finite transition system with non-deterministic labels (paper, Section II-D).

    Attributes
    ----------
    states : tuple of str
        State names; a state is referred to by its index everywhere else.
    initial : tuple of int
        Indices of the initial states :math:`\mathbb{X}_0` (sorted, non-empty).
    inputs : tuple of str
        Input names :math:`\mathbb{U}`.
    post : tuple of scipy.sparse.csr_array
        One read-only boolean ``(n_states, n_states)`` matrix per input:
        ``post[u][s, t]`` iff :math:`s \xrightarrow{u} t`.
    labels : tuple of frozenset of frozenset of str
        :math:`h(\xi)` per state: the label sets that may be observed while in it.
    progress_groups : tuple of ProgressGroup
        Environment fairness: no run stays in ``G`` forever using only inputs from ``U``.
    durations : numpy.ndarray or None
        ``(n_states, n_inputs)`` seconds for each enabled pair (NaN where disabled), or
        ``None`` (every step costs one unit).

    Notes
    -----
    Build it with :meth:`from_dict` / :meth:`from_json` (docs/formats.md's format) or
    :meth:`from_edges`. A state with no enabled input is a dead end: it triggers a
    :class:`DeadEndWarning` and is losing for every mission.

    Examples
    --------
    >>> ts = TransitionSystem.from_dict({
    ...     "states": ["s0", "s1"], "initial": ["s0"], "inputs": ["go"],
    ...     "transitions": [["s0", "go", "s1"], ["s1", "go", "s0"]],
    ...     "labels": {"s1": [["p"], []]}})
    >>> ts.labels[1] == frozenset({frozenset({"p"}), frozenset()})
    True
    >>> bool(ts.post[0][0, 1])
    True
    """

    states: tuple[str, ...]
    initial: tuple[int, ...]
    inputs: tuple[str, ...]
    post: tuple[sp.csr_array, ...]
    labels: tuple[frozenset[frozenset[str]], ...]
    progress_groups: tuple[ProgressGroup, ...] = ()
    durations: np.ndarray | None = field(default=None)

    def __post_init__(self):
        n, m = len(self.states), len(self.inputs)
        _unique(self.states, "states")
        _unique(self.inputs, "inputs")
        if n == 0:
            raise TransitionSystemError("a transition system needs at least one state")
        if not self.initial:
            raise TransitionSystemError(
                "the set of initial states is empty; list at least one state in 'initial'"
            )
        if any(not (0 <= i < n) for i in self.initial):
            raise TransitionSystemError(f"initial state index out of range 0..{n - 1}")
        if len(self.post) != m:
            raise TransitionSystemError(f"expected one post matrix per input ({m}), got {len(self.post)}")
        posts = []
        for u, mat in enumerate(self.post):
            mat = sp.csr_array(mat, dtype=bool)
            if mat.shape != (n, n):
                raise TransitionSystemError(
                    f"post[{shown(self.inputs[u])}] has shape {mat.shape}, expected ({n}, {n})"
                )
            mat.eliminate_zeros()
            mat.sort_indices()
            for arr in (mat.data, mat.indices, mat.indptr):
                arr.flags.writeable = False
            posts.append(mat)
        object.__setattr__(self, "post", tuple(posts))
        object.__setattr__(self, "initial", tuple(sorted(set(int(i) for i in self.initial))))
        if len(self.labels) != n:
            raise TransitionSystemError(f"expected {n} label entries (one per state), got {len(self.labels)}")
        for s, h in enumerate(self.labels):
            if not isinstance(h, frozenset) or not h or not all(isinstance(L, frozenset) for L in h):
                raise TransitionSystemError(
                    f"labels of state {shown(self.states[s])} must be a non-empty frozenset of "
                    f"frozensets of proposition names, got {shown(h)}"
                )
        for g in self.progress_groups:
            if not g.inputs or not g.states:
                raise TransitionSystemError("a progress group needs at least one input and one state")
            if any(not (0 <= u < m) for u in g.inputs) or any(not (0 <= s < n) for s in g.states):
                raise TransitionSystemError("progress group refers to an input or state out of range")
        if self.durations is not None:
            d = np.array(self.durations, dtype=float)
            if d.shape != (n, m):
                raise TransitionSystemError(f"durations must have shape ({n}, {m}), got {d.shape}")
            en = self.enabled
            bad = en & ~(np.isfinite(d) & (d > 0))
            if bad.any():
                s, u = map(int, np.argwhere(bad)[0])
                raise TransitionSystemError(
                    f"duration of ({shown(self.states[s])}, {shown(self.inputs[u])}) must be a positive "
                    f"finite number of seconds, got {shown(d[s, u])}; give one for every transition's "
                    "state-input pair or omit 'durations'"
                )
            d[~en] = np.nan
            d.flags.writeable = False
            object.__setattr__(self, "durations", d)
        dead = np.flatnonzero(~self.enabled.any(axis=1))
        if dead.size:
            names = ", ".join(repr(self.states[i]) for i in dead[:5])
            more = f" and {dead.size - 5} more" if dead.size > 5 else ""
            warnings.warn(
                f"dead end: state(s) {names}{more} have no enabled input; runs reaching them "
                "are losing",
                DeadEndWarning,
                stacklevel=3,
            )

    # ------------------------------------------------------------------ derived data

    @property
    def n_states(self) -> int:
        """The number of states S."""
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        """The number of inputs."""
        return len(self.inputs)

    @cached_property
    def enabled(self) -> np.ndarray:
        """``(n_states, n_inputs)`` read-only bool mask: input ``u`` is enabled at ``s``."""
        en = np.zeros((self.n_states, self.n_inputs), dtype=bool)
        for u, mat in enumerate(self.post):
            en[:, u] = np.diff(mat.indptr) > 0
        en.flags.writeable = False
        return en

    @cached_property
    def initial_mask(self) -> np.ndarray:
        mask = np.zeros(self.n_states, dtype=bool)
        mask[list(self.initial)] = True
        mask.flags.writeable = False
        return mask

    @cached_property
    def state_index(self) -> Mapping[str, int]:
        return {n: i for i, n in enumerate(self.states)}

    @cached_property
    def input_index(self) -> Mapping[str, int]:
        return {n: i for i, n in enumerate(self.inputs)}

    @cached_property
    def label_classes(self) -> tuple[np.ndarray, tuple[frozenset[frozenset[str]], ...]]:
        r"""``(class, outputs)``: the distinct :math:`h(\xi)` and each state's index into them."""
        index: dict[frozenset[frozenset[str]], int] = {}
        cls = np.fromiter((index.setdefault(h, len(index)) for h in self.labels), np.int64, self.n_states)
        cls.flags.writeable = False
        return cls, tuple(index)

    @cached_property
    def label_sets(self) -> tuple[frozenset[str], ...]:
        """Every label set some state may show, sorted."""
        return tuple(sorted({L for h in self.label_classes[1] for L in h}, key=sorted))

    @cached_property
    def propositions(self) -> frozenset[str]:
        """Every proposition some state may show."""
        return frozenset(p for L in self.label_sets for p in L)

    @cached_property
    def n_transitions(self) -> int:
        return int(sum(m.nnz for m in self.post))

    def successors(self, state: int, inp: int) -> np.ndarray:
        """Indices of the successors of ``state`` under input ``inp``.

        Parameters
        ----------
        state : int
            State index.
        inp : int
            Input index.

        Returns
        -------
        numpy.ndarray of int
            Successor state indices, ascending (empty: input not enabled).
        """
        mat = self.post[inp]
        return mat.indices[mat.indptr[state] : mat.indptr[state + 1]]

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_edges(
        cls,
        states: Sequence[str],
        initial: Iterable[str],
        inputs: Sequence[str],
        transitions: Iterable[tuple[str, str, str]],
        labels: Mapping[str, Iterable[Iterable[str]]] | None = None,
        progress_groups: Iterable[tuple[Iterable[str], Iterable[str]]] = (),
        durations: Mapping[str, Mapping[str, float]] | None = None,
    ) -> TransitionSystem:
        """Build from names; ``progress_groups`` are ``(inputs, states)`` pairs.

        Parameters
        ----------
        states : sequence of str
            State names, in index order.
        initial : iterable of str
            Initial states.
        inputs : sequence of str
            Input names, in index order.
        transitions : iterable of (str, str, str)
            ``(state, input, successor)`` triples.
        labels : Mapping of str to iterable of iterable of str, optional
            h(ξ): each state's possible label sets; default the empty set only.
        progress_groups : iterable of (iterable of str, iterable of str)
            ``(inputs U, states G)``: a fair run does not stay in G using only U forever.
        durations : Mapping of str to Mapping of str to float, optional
            Time of each (state, input) step, s.

        Returns
        -------
        TransitionSystem
            As :meth:`from_dict` builds it.
        """
        d = {
            "states": list(states),
            "initial": list(initial),
            "inputs": list(inputs),
            "transitions": [list(t) for t in transitions],
            "labels": {k: [list(L) for L in v] for k, v in (labels or {}).items()},
            "progress_groups": [
                {"inputs": list(u), "states": list(g)} for u, g in progress_groups
            ],
        }
        if durations is not None:
            d["durations"] = {k: dict(v) for k, v in durations.items()}
        return cls.from_dict(d)

    @classmethod
    def from_dict(cls, data: Mapping) -> TransitionSystem:
        """Build from docs/formats.md's JSON object (already parsed).

        Parameters
        ----------
        data : Mapping
            The parsed JSON object.

        Returns
        -------
        TransitionSystem
            Validated; arrays read-only.

        Raises
        ------
        TransitionSystemError
            On unknown keys, unknown names, duplicate names, an empty initial set or
            malformed labels, progress groups or durations.
        """
        if not isinstance(data, Mapping):
            raise TransitionSystemError(
                f"a transition system is a JSON object, got {type(data).__name__}"
            )
        unknown = set(data) - _KEYS
        if unknown:
            raise TransitionSystemError(
                f"unknown key(s) {shown(sorted(unknown))} in transition system; allowed: {sorted(_KEYS)}"
            )
        for k in _REQUIRED:
            if k not in data:
                raise TransitionSystemError(f"transition system is missing the key '{k}'")
        states = _name_list(data["states"], "states")
        inputs = _name_list(data["inputs"], "inputs")
        sidx = _unique(states, "states")
        uidx = _unique(inputs, "inputs")
        initial = _name_list(data["initial"], "initial")
        if not initial:
            raise TransitionSystemError(
                "'initial' is empty; list at least one state the system may start in"
            )
        for s in initial:
            if s not in sidx:
                raise TransitionSystemError(f"initial state {shown(s)} is not in 'states'")
        n, m = len(states), len(inputs)
        trans = data["transitions"]
        if not isinstance(trans, list | tuple):
            raise TransitionSystemError("'transitions' must be a list of [state, input, state] triples")
        rows = [[] for _ in range(m)]
        cols = [[] for _ in range(m)]
        for t in trans:
            if not isinstance(t, list | tuple) or len(t) != 3 or not all(isinstance(x, str) for x in t):
                raise TransitionSystemError(
                    f"transition {shown(t)} must be a [state, input, state] triple of names"
                )
            a, u, b = t
            if a not in sidx:
                raise TransitionSystemError(f"transition {shown(list(t))}: unknown state {shown(a)}")
            if b not in sidx:
                raise TransitionSystemError(f"transition {shown(list(t))}: unknown state {shown(b)}")
            if u not in uidx:
                raise TransitionSystemError(f"transition {shown(list(t))}: unknown input {shown(u)}")
            rows[uidx[u]].append(sidx[a])
            cols[uidx[u]].append(sidx[b])
        post = tuple(
            sp.csr_array(
                (np.ones(len(rows[u]), dtype=bool), (np.array(rows[u], dtype=np.int64), np.array(cols[u], dtype=np.int64))),
                shape=(n, n),
            )
            for u in range(m)
        )
        raw_labels = data.get("labels", {})
        if not isinstance(raw_labels, Mapping):
            raise TransitionSystemError("'labels' must be an object mapping state names to lists of label sets")
        labels: list[frozenset[frozenset[str]]] = [frozenset({frozenset()})] * n
        for s, h in raw_labels.items():
            if s not in sidx:
                raise TransitionSystemError(f"labels: unknown state {shown(s)}")
            if not isinstance(h, list | tuple) or not h:
                raise TransitionSystemError(
                    f"labels[{shown(s)}] must be a non-empty list of label sets such as [[\"p\"], []], got {shown(h)}"
                )
            labels[sidx[s]] = frozenset(_label_set(L, s) for L in h)
        groups = []
        raw_groups = data.get("progress_groups", [])
        if not isinstance(raw_groups, list | tuple):
            raise TransitionSystemError("'progress_groups' must be a list of {\"inputs\": [...], \"states\": [...]}")
        for i, g in enumerate(raw_groups):
            if not isinstance(g, Mapping) or set(g) != {"inputs", "states"}:
                raise TransitionSystemError(
                    f"progress_groups[{i}] must be an object with exactly the keys 'inputs' and 'states', got {shown(g)}"
                )
            gu = _name_list(g["inputs"], f"progress_groups[{i}].inputs")
            gs = _name_list(g["states"], f"progress_groups[{i}].states")
            for u in gu:
                if u not in uidx:
                    raise TransitionSystemError(f"progress_groups[{i}]: unknown input {shown(u)}")
            for s in gs:
                if s not in sidx:
                    raise TransitionSystemError(f"progress_groups[{i}]: unknown state {shown(s)}")
            if not gu or not gs:
                raise TransitionSystemError(f"progress_groups[{i}] needs at least one input and one state")
            groups.append(ProgressGroup(frozenset(uidx[u] for u in gu), frozenset(sidx[s] for s in gs)))
        durations = None
        if data.get("durations") is not None:
            raw = data["durations"]
            if not isinstance(raw, Mapping):
                raise TransitionSystemError("'durations' must map state names to {input: seconds}")
            durations = np.full((n, m), np.nan)
            for s, row in raw.items():
                if s not in sidx:
                    raise TransitionSystemError(f"durations: unknown state {shown(s)}")
                if not isinstance(row, Mapping):
                    raise TransitionSystemError(f"durations[{shown(s)}] must map input names to seconds")
                for u, val in row.items():
                    if u not in uidx:
                        raise TransitionSystemError(f"durations[{shown(s)}]: unknown input {shown(u)}")
                    if isinstance(val, bool) or not isinstance(val, int | float):
                        raise TransitionSystemError(f"durations[{shown(s)}][{shown(u)}] must be a number of seconds, got {shown(val)}")
                    try:
                        durations[sidx[s], uidx[u]] = float(val)
                    except OverflowError:  # an integer beyond float's range
                        durations[sidx[s], uidx[u]] = np.inf
        return cls(
            states=states,
            initial=tuple(sidx[s] for s in initial),
            inputs=inputs,
            post=post,
            labels=tuple(labels),
            progress_groups=tuple(groups),
            durations=durations,
        )

    @classmethod
    def from_json(cls, text: str) -> TransitionSystem:
        """Parse docs/formats.md's JSON text; malformed JSON raises TransitionSystemError.

        Parameters
        ----------
        text : str
            JSON text.

        Returns
        -------
        TransitionSystem
            As :meth:`from_dict` builds it.
        """
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise TransitionSystemError(
                f"malformed JSON for a transition system: {exc.msg} at line {exc.lineno}, column {exc.colno}"
            ) from None
        except RecursionError:
            raise TransitionSystemError(
                "the JSON of a transition system nests arrays and objects deeper than Python's "
                "JSON reader can follow; the format needs four levels"
            ) from None
        return cls.from_dict(data)

    def to_dict(self) -> dict:
        """docs/formats.md's JSON object; ``from_dict(ts.to_dict())`` rebuilds ``ts``.

        Returns
        -------
        dict
            JSON-ready; states labelled only by the empty set are omitted from ``labels``.
        """
        trans = []
        for s in range(self.n_states):
            for u in range(self.n_inputs):
                for t in self.successors(s, u):
                    trans.append([self.states[s], self.inputs[u], self.states[int(t)]])
        empty = frozenset({frozenset()})
        labels = {
            self.states[s]: sorted(sorted(L) for L in h)
            for s, h in enumerate(self.labels)
            if h != empty
        }
        out = {
            "states": list(self.states),
            "initial": [self.states[i] for i in self.initial],
            "inputs": list(self.inputs),
            "transitions": trans,
            "labels": labels,
        }
        if self.progress_groups:
            out["progress_groups"] = [
                {
                    "inputs": [self.inputs[u] for u in sorted(g.inputs)],
                    "states": [self.states[s] for s in sorted(g.states)],
                }
                for g in self.progress_groups
            ]
        if self.durations is not None:
            en = self.enabled
            out["durations"] = {
                self.states[s]: {
                    self.inputs[u]: float(self.durations[s, u]) for u in range(self.n_inputs) if en[s, u]
                }
                for s in range(self.n_states)
                if en[s].any()
            }
        return out

    def to_json(self, indent: int | None = None) -> str:
        """Return docs/formats.md's JSON text of the system.

        Parameters
        ----------
        indent : int, optional
            Indentation of the JSON; None: one line.

        Returns
        -------
        str
            ``json.dumps`` of :meth:`to_dict`.
        """
        return json.dumps(self.to_dict(), indent=indent)
