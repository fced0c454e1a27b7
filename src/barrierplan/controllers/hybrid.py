r"""The hybrid controller of Theorem 1: an abstract policy refined into barrier scheduling.

The controller holds the abstract state :math:`\zeta(k) = \xi_{ij}` and the policy's memory
:math:`m`. While in :math:`\xi_{ij}` the safety filter enforces the reach barrier
:math:`h^{rch}_{ij}` (eq. 13 with :math:`r_0` moving from :math:`r_i` to :math:`r_j` in
:math:`T_{ij}`; for :math:`\xi_{jj}` the invariance barrier at :math:`r_j`). At the decision
point on entering a state the policy's ``decide`` picks the input :math:`\mu_k`, which fixes the
successor :math:`\xi_{jk}`; every label set :math:`h_{\mathcal X}(x(t))` observed while the state
lasts is fed to ``observe``. When :math:`t - t_0 = T_{ij}` the reach set
:math:`\{h^{rch}_{ij}(T_{ij}) \ge 0\} \subset R^{-1}(\xi_{jk})` has been reached (eqs. 9b, 9a),
so the controller moves to :math:`\xi_{jk}` and decides again (proof of Theorem 1).

Everything runs inside the jitted simulation loop: the policy and the abstraction are integer
tables, the label of :math:`x(t)` is computed from the region boxes as a bit mask, and mode
switching is table look-up with ``jnp.where`` (no Python per step). The carry holds the
current leg, so between events (a transition completing, the label set changing) a step is
the region tests alone.

The logged mode is the abstract state's index; a fault (the policy does not cover the
reached (memory, state) or (memory, label set) pair, or a label set outside the abstraction's
h(ξ) is observed, which would mean the abstraction is unsound) is logged as ``-(index + 1)``
and the controller then holds the reference where it was at that instant (the invariance
barrier there) for the rest of the flight.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from barrierplan._jax import jax, jnp
from barrierplan.barriers.reference import Leg, reference
from barrierplan.errors import TransitionSystemError

_MARGIN = 1e-9


#: Smallest sizes :meth:`HybridSupervisor.padded` pads the tables to: (abstract states,
#: inputs, policy memory values, label sets), each then the next power of two at or above the
#: plan's own (the paper's mission: 50, 16, 6, 4 -> 64, 16, 8, 8). Padding is inert (no index
#: reaches it) and lets ``run`` compile the flight's loop for these sizes while it plans.
TABLE_SIZES = (64, 16, 8, 8)


def table_sizes(states: int, inputs: int, memory: int, labels: int) -> tuple[int, int, int, int]:
    """The padded sizes of a plan's tables (:data:`TABLE_SIZES` at least, else powers of two).

    Parameters
    ----------
    states, inputs, memory, labels : int
        The plan's abstract states, inputs, policy memory values and label sets.

    Returns
    -------
    tuple of int
        (S, U, M, L).
    """
    return tuple(max(least, 1 << max(n - 1, 0).bit_length())
                 for n, least in zip((states, inputs, memory, labels), TABLE_SIZES))


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class HybridSupervisor:
    """Tables of the abstraction and the policy, as the jitted loop needs them.

    Shapes below: S states, U inputs, M memory values, L label sets, R regions.

    Attributes
    ----------
    r_from, r_to : (S, 3) arrays
        The leg of each abstract state, m.
    duration : (S,) array
        T_ij of each state (the dwell time for an invariance state ξ_jj), s.
    successor : (S, U) int array
        The successor of (state, input), -1 where the input is not enabled.
    decide_input, decide_memory : (M, S) int arrays
        The policy's ``decide`` table, -1 where undefined.
    observe_memory : (M, L) int array
        The policy's ``observe`` table, -1 where undefined.
    allowed : (S, L) bool array
        Which label sets h(ξ) allows in each state (eq. 11); anything else is a fault.
    label_bits : (L,) int array
        Each label set as a bit mask over the propositions.
    region_lower, region_upper : (R, 3) arrays
        Corners of each region's box, m.
    region_bits : (R,) int array
        The propositions true inside each region, as a bit mask.
    initial_state, initial_memory : int scalars
        The abstract state and policy memory the flight starts in.
    """

    r_from: jax.Array
    r_to: jax.Array
    duration: jax.Array
    successor: jax.Array
    decide_input: jax.Array
    decide_memory: jax.Array
    observe_memory: jax.Array
    allowed: jax.Array
    label_bits: jax.Array
    region_lower: jax.Array
    region_upper: jax.Array
    region_bits: jax.Array
    initial_state: jax.Array
    initial_memory: jax.Array

    # -- padded tables: one compiled loop for every plan up to TABLE_SIZES -----------------

    def padded(self) -> HybridSupervisor:
        """The same supervisor with its tables padded to :func:`table_sizes` (the same flight).

        Padded states, inputs and memory values are never indexed (the controller only
        follows successors, decisions and observations of the plan's own): ``successor``,
        ``decide_*`` and ``observe_memory`` hold -1 there (undefined), ``allowed`` False, and
        ``label_bits`` -1, which no position's bit mask equals.

        Returns
        -------
        HybridSupervisor
            Tables as NumPy arrays (an eager ``jnp.pad`` or ``jnp.asarray`` would compile once
            per table shape, in every process).
        """
        (n_s, n_u), (n_m, n_l) = self.successor.shape, self.observe_memory.shape
        S, U, M, L = table_sizes(n_s, n_u, n_m, n_l)

        def pad(a, shape, value):
            a = np.asarray(a)
            return np.pad(a, [(0, want - have) for want, have in zip(shape, a.shape)], constant_values=value)

        return replace(
            self, r_from=pad(self.r_from, (S, 3), 0.0), r_to=pad(self.r_to, (S, 3), 0.0),
            duration=pad(self.duration, (S,), 0.0), successor=pad(self.successor, (S, U), -1),
            decide_input=pad(self.decide_input, (M, S), -1), decide_memory=pad(self.decide_memory, (M, S), -1),
            observe_memory=pad(self.observe_memory, (M, L), -1), allowed=pad(self.allowed, (S, L), False),
            label_bits=pad(self.label_bits, (L,), -1))

    @classmethod
    def shapes(cls, n_regions: int) -> HybridSupervisor:
        """Shapes and dtypes of :meth:`padded`'s tables for the smallest plan (:data:`TABLE_SIZES`).

        Parameters
        ----------
        n_regions : int
            Boxes the controller labels positions with.

        Returns
        -------
        HybridSupervisor
            Leaves are :class:`jax.ShapeDtypeStruct` (the dtypes :func:`build_supervisor` gives).
        """
        S, U, M, L = TABLE_SIZES

        def of(shape, dtype):
            return jax.ShapeDtypeStruct(shape, dtype)

        return cls(
            r_from=of((S, 3), jnp.float64), r_to=of((S, 3), jnp.float64), duration=of((S,), jnp.float64),
            successor=of((S, U), jnp.int32), decide_input=of((M, S), jnp.int32),
            decide_memory=of((M, S), jnp.int32), observe_memory=of((M, L), jnp.int32),
            allowed=of((S, L), jnp.bool_), label_bits=of((L,), jnp.int64),
            region_lower=of((n_regions, 3), jnp.float64), region_upper=of((n_regions, 3), jnp.float64),
            region_bits=of((n_regions,), jnp.int64), initial_state=of((), jnp.int32),
            initial_memory=of((), jnp.int32))

    # -- the supervisor interface of simulation.simulate -----------------------------------

    def loop_form(self) -> HybridSupervisor:
        """The same supervisor with every table split by rows into pieces of at most 512 bytes (for the loop).

        XLA's CPU runtime runs a computation's kernels in sequence only when no buffer they
        touch exceeds 512 bytes (``simulation.simulate._SMALL_BUFFER``); the mission's tables
        (successor 3.2 kB, the legs 1.2 kB each) made the loop's body, which holds the region
        tests and the event's branch, a dependency graph at every control update. A row is
        looked up by selecting among the pieces (an event's few look-ups, rare). Tables whose
        single row is larger stay whole. Values are unchanged.

        Returns
        -------
        HybridSupervisor
            Equal in every look-up; its table fields may hold :class:`_Rows`.
        """
        split = {f.name: _Rows.of(getattr(self, f.name)) for f in fields(self)
                 if f.name in _TABLES}
        return replace(self, **split)

    def init(self):
        """Return the initial carry: the initial state's leg entered at t = 0 s, no label set seen yet.

        Returns
        -------
        dict
            The supervisor's carry (a pytree of arrays), passed to :meth:`step`.
        """
        zero = jnp.asarray(0.0)
        # The first label set is observed at the first step: no bit mask equals -1.
        core = self._enter(self.initial_state, self.initial_memory, zero, jnp.asarray(-1), jnp.asarray(False))
        return self._settle(core, jnp.asarray(-1, jnp.int64), zero, check=False)

    def step(self, carry, t, x):
        """One control update: the leg to fly and the logged mode (see the module docstring).

        Between events the carry holds everything the loop needs, so a step costs the region
        tests; the table look-ups of a decision or an observation run only when a transition
        completes or the label set changes (a ``lax.cond``; in a batch, when some run has an event:
        see :func:`_on_event_batched`).

        Parameters
        ----------
        carry : dict
            The carry from :meth:`init` or the previous step.
        t : scalar array
            Time, s.
        x : array, shape (3,) or longer
            The plant's position (m) first; only x[:3] is read.

        Returns
        -------
        carry : dict
            The updated carry.
        leg : Leg
            The leg the barrier and the tracker follow now.
        mode : int32 scalar
            The abstract state, logged as ``abstract_state``.
        """
        bits = self._bits(x[:3])
        leg, nxt, fault = carry["leg"], carry["nxt"], carry["fault"]
        # XLA may recompute t (= t0 + i dt) and this test in several fusions that round
        # differently; a margin far above rounding (1e-9 s) keeps every fusion's verdict the
        # same when a duration is an exact multiple of dt (e.g. the dwell).
        done = (t - leg.t_start >= leg.duration - _MARGIN) & (nxt >= 0) & ~fault
        changed = (bits != carry["bits"]) & ~fault
        carry = _on_event(self, carry, t, bits, done, changed)
        return carry, carry["leg"], carry["mode"]

    # -- pieces --------------------------------------------------------------------------

    def _event(self, carry, t, bits, done, changed):
        """A transition completed (``done``: enter the successor, decide) or the label set changed (observe)."""
        label = self._label_of(bits)
        state, nxt, memory, t0 = carry["state"], carry["nxt"], carry["memory"], carry["leg"].t_start
        entered = self._enter(jnp.maximum(nxt, 0), memory, t, label, carry["fault"])
        m_new = jnp.where(changed, self._observe(memory, label), memory)
        bad = (label < 0) | (m_new < 0)
        stay = (state, nxt, jnp.where(bad, memory, m_new), t0, label, carry["fault"] | bad)
        core = jax.tree_util.tree_map(lambda a, b: jnp.where(done, a, b), entered, stay)
        return self._settle(core, bits, t)

    def _settle(self, core, bits, t, check=True):
        """The carry for ``core = (state, next, memory, t0, label, fault)``: checks eq. (11), builds the leg.

        ``check``: whether the label set has been observed (not yet at ``init``). A fault (a
        label set h(ξ) does not allow, or a gap in the policy) is final: events stop, and the
        leg becomes the invariance barrier at the reference's position at that instant, held.
        """
        state, nxt, memory, t0, last, fault = core
        if check:
            fault = fault | ~_row(self.allowed, state)[jnp.maximum(last, 0)] | (last < 0)
        leg = Leg(r_from=_row(self.r_from, state), r_to=_row(self.r_to, state),
                  t_start=jnp.asarray(t0, float), duration=_row(self.duration, state))
        frozen = Leg.hold(reference(leg, t), t_start=jnp.asarray(t, float))
        leg = jax.tree_util.tree_map(lambda a, b: jnp.where(fault, a, b), frozen, leg)
        mode = jnp.where(fault, -(state + 1), state).astype(jnp.int32)
        return dict(state=jnp.asarray(state, jnp.int32), nxt=jnp.asarray(nxt, jnp.int32),
                    memory=jnp.asarray(memory, jnp.int32), label=jnp.asarray(last, jnp.int32),
                    bits=jnp.asarray(bits, jnp.int64), fault=jnp.asarray(fault), leg=leg, mode=mode)

    def _enter(self, state, memory, t, label, fault):
        """Decide at a decision point, then read the label set seen on entry (if known)."""
        state = jnp.asarray(state)
        u = _row(self.decide_input, memory)[state]
        m_dec = _row(self.decide_memory, memory)[state]
        ok = (u >= 0) & (m_dec >= 0)
        nxt = jnp.where(ok, _row(self.successor, state)[jnp.maximum(u, 0)], -1)
        m_obs = jnp.where(label >= 0, self._observe(jnp.maximum(m_dec, 0), label), m_dec)
        fault = fault | ~ok | (nxt < 0) | (m_obs < 0)
        return (state, nxt, jnp.where(m_obs < 0, memory, m_obs), jnp.asarray(t, float), label, fault)

    def _observe(self, memory, label):
        return _row(self.observe_memory, jnp.maximum(memory, 0))[jnp.maximum(label, 0)]

    def _bits(self, r):
        """The propositions true at position r, as a bit mask (an OR over the boxes containing r)."""
        inside = jnp.all((r >= self.region_lower) & (r <= self.region_upper), axis=1)
        return jax.lax.reduce(jnp.where(inside, self.region_bits, 0), jnp.int64(0),
                              jax.lax.bitwise_or, (0,))

    def _label_of(self, bits):
        """The index of the label set with this bit mask, or -1 if it is not one of the abstraction's."""
        match = self.label_bits == bits
        return jnp.where(jnp.any(match), jnp.argmax(match), -1)


#: The supervisor's tables read by row in an event (see :meth:`HybridSupervisor.loop_form`).
_TABLES = ("r_from", "r_to", "duration", "successor", "decide_input", "decide_memory",
           "observe_memory", "allowed")

_PIECE_BYTES = 512


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class _Rows:
    """A table split by rows into pieces of at most :data:`_PIECE_BYTES` bytes; ``_row`` reads a row."""

    pieces: tuple
    rows: int = field(metadata=dict(static=True))

    @classmethod
    def of(cls, table):
        """The table in pieces of whole rows, or the table itself when it is small or a row is too large."""
        table = jnp.asarray(table)
        if table.ndim == 0 or table.nbytes <= _PIECE_BYTES:
            return table
        rows = _PIECE_BYTES // max(table[0].nbytes, 1)
        if rows < 1:
            return table
        return cls(pieces=tuple(table[k:k + rows] for k in range(0, table.shape[0], rows)), rows=rows)


def _row(table, i):
    """Row i (a traced int) of a table or of its :class:`_Rows`: the piece holding it, selected."""
    if not isinstance(table, _Rows):
        return jnp.asarray(table)[i]
    piece, offset = i // table.rows, i % table.rows
    out = table.pieces[0][jnp.clip(offset, 0, table.pieces[0].shape[0] - 1)]
    for k, p in enumerate(table.pieces[1:], start=1):
        out = jnp.where(piece == k, p[jnp.clip(offset, 0, p.shape[0] - 1)], out)
    return out


@jax.custom_batching.custom_vmap
def _on_event(sup, carry, t, bits, done, changed):
    """``sup._event`` if a transition completed or the label set changed, else the carry unchanged.

    One branch per combination of the two (done and changed are constants in each): the
    loop then computes one index from the tests, where a predicate ``done | changed`` with
    both passed into the branch cost three kernels per update (57.8 -> 55.8 per update of the
    paper's mission, the same values).
    """
    def event(done, changed):
        return lambda c: sup._event(c, t, bits, done, changed)

    code = jnp.asarray(done, jnp.int32) + 2 * jnp.asarray(changed, jnp.int32)
    return jax.lax.switch(code, [lambda c: c, event(True, False), event(False, True), event(True, True)], carry)


@_on_event.def_vmap
def _on_event_batched(axis_size, in_batched, sup, carry, t, bits, done, changed):
    """Batched: the event's look-ups run only when some run of the batch has an event.

    ``vmap`` of a ``lax.cond`` on a batched predicate evaluates both branches for every run at
    every update; events are rare (a few hundred in a 300 s flight), so this rule asks
    whether any run has one and, only then, computes the event for all and keeps it where a
    run had one (the same values, run by run, as the select vmap would give).
    """
    axes = jax.tree_util.tree_map(lambda b: 0 if b else None, tuple(in_batched))
    carry = jax.tree_util.tree_map(
        lambda a, b: a if b else jnp.broadcast_to(a, (axis_size,) + jnp.shape(a)), carry, in_batched[1])
    pred = jnp.broadcast_to(done | changed, (axis_size,))
    event = jax.vmap(lambda s, c, *a: s._event(c, *a), in_axes=(axes[0], 0) + axes[2:])

    def fire(c):
        new = event(sup, c, t, bits, done, changed)
        return jax.tree_util.tree_map(
            lambda n, o: jnp.where(pred.reshape((axis_size,) + (1,) * (n.ndim - 1)), n, o), new, c)

    out = jax.lax.cond(jnp.any(pred), fire, lambda c: c, carry)
    return out, jax.tree_util.tree_map(lambda _: True, out)


def _array(values, dtype=None, shape=None):
    """``values`` as a device array (of ``dtype`` and ``shape`` when given), made in NumPy.

    ``jnp.asarray`` of a host array and a reshape of a device array are each an operation
    compiled on first use in every process (one per table shape here, up to 1.5 s each when
    the flight's loop compiles beside them); a transfer compiles nothing.
    """
    a = np.asarray(values, dtype)
    return jax.device_put(a if shape is None else a.reshape(shape))


def build_supervisor(abstraction_dict: dict, legs: dict, policy: dict, regions) -> tuple[HybridSupervisor, dict]:
    """Build the jitted tables from the abstraction, its legs and the policy (docs/formats.md JSON).

    Parameters
    ----------
    abstraction_dict : dict
        The transition system in docs/formats.md's JSON form.
    legs : dict
        ``{"r_from": (S, 3), "r_to": (S, 3), "duration": (S,)}`` aligned with
        ``abstraction_dict["states"]``.
    policy : dict
        The policy in docs/formats.md's JSON form.
    regions : sequence of RegionConfig-like objects with ``lower``, ``upper``, ``labels``
        (boxes; the labels of x(t) are computed from them).

    Returns
    -------
    supervisor : HybridSupervisor
    index : dict
        ``states``, ``memory``, ``label_sets``, ``propositions``: the names behind the indices.
    """
    states = list(abstraction_dict["states"])
    sidx = {s: i for i, s in enumerate(states)}
    inputs = list(abstraction_dict["inputs"])
    uidx = {u: i for i, u in enumerate(inputs)}
    memory = list(policy["memory"])
    midx = {m: i for i, m in enumerate(memory)}

    props = sorted({lab for r in regions for lab in r.labels})
    if len(props) > 62:
        raise TransitionSystemError(f"{len(props)} propositions: the controller supports at most 62")
    pbit = {p: 1 << k for k, p in enumerate(props)}

    def bits(labels) -> int:
        b = 0
        for p in labels:
            if p not in pbit:
                return -1
            b |= pbit[p]
        return b

    label_sets: list[frozenset[str]] = []
    lidx: dict[frozenset[str], int] = {}

    def label_index(ls) -> int:
        key = frozenset(ls)
        if key not in lidx:
            lidx[key] = len(label_sets)
            label_sets.append(key)
        return lidx[key]

    S, U, M = len(states), len(inputs), len(memory)
    labels = abstraction_dict.get("labels", {})
    allowed_sets = []
    for s in states:
        sets = labels.get(s, [[]])
        allowed_sets.append([label_index(ls) for ls in sets])
    for _, ls, _ in policy.get("observe", []):
        label_index(ls)
    L = len(label_sets)

    successor = -np.ones((S, U), np.int32)
    for s, u, t in abstraction_dict["transitions"]:
        if successor[sidx[s], uidx[u]] >= 0 and successor[sidx[s], uidx[u]] != sidx[t]:
            raise TransitionSystemError(
                f"state {s!r} input {u!r} has several successors; the hybrid controller needs the "
                f"deterministic transitions of the barrier abstraction (Section III-C)"
            )
        successor[sidx[s], uidx[u]] = sidx[t]
    decide_input = -np.ones((M, S), np.int32)
    decide_memory = -np.ones((M, S), np.int32)
    for m, s, u, m2 in policy.get("decide", []):
        decide_input[midx[m], sidx[s]] = uidx[u]
        decide_memory[midx[m], sidx[s]] = midx[m2]
    observe_memory = -np.ones((M, L), np.int32)
    for m, ls, m2 in policy.get("observe", []):
        observe_memory[midx[m], lidx[frozenset(ls)]] = midx[m2]
    allowed = np.zeros((S, L), bool)
    for i, sets in enumerate(allowed_sets):
        allowed[i, sets] = True

    boxes = [r for r in regions if getattr(r, "kind", "box") == "box"]
    if len(boxes) != len(regions):
        raise TransitionSystemError("the hybrid controller observes labels of box regions only")
    sup = HybridSupervisor(
        r_from=_array(legs["r_from"], float, (S, 3)),
        r_to=_array(legs["r_to"], float, (S, 3)),
        duration=_array(legs["duration"], float, (S,)),
        successor=_array(successor),
        decide_input=_array(decide_input),
        decide_memory=_array(decide_memory),
        observe_memory=_array(observe_memory),
        allowed=_array(allowed),
        label_bits=_array([bits(ls) for ls in label_sets], np.int64, (L,)),
        region_lower=_array([r.lower for r in boxes], float, (-1, 3)),
        region_upper=_array([r.upper for r in boxes], float, (-1, 3)),
        region_bits=_array([bits(r.labels) for r in boxes], np.int64, (len(boxes),)),
        initial_state=_array(sidx[abstraction_dict["initial"][0]], np.int32, ()),
        initial_memory=_array(midx[policy["initial_memory"]], np.int32, ()),
    )
    return sup, {"states": states, "memory": memory, "label_sets": label_sets, "propositions": props}
